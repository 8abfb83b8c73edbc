"""Judge every committed measurement again with today's statistics, without training.

For a change of the tests (e.g. capped runs judged by a log-rank test) to reach the committed tables:
``chapters/full_size*/<experiment>/claims.csv`` from their ``agents.csv``
(:func:`hrl_teach.experiments.measured.judge_again`) and ``chapters/ablations/<name>.csv`` and ``.md`` from
``<name>-agents.csv`` (:func:`hrl_teach.experiments.ablations.retabulate`). Then ``python scripts/update_readme.py``.

    python scripts/judge_again.py
"""

from __future__ import annotations

from pathlib import Path

from hrl_teach.experiments.ablations import retabulate
from hrl_teach.experiments.measured import judge_again

CHAPTERS = Path(__file__).resolve().parent.parent / "chapters"


def main() -> None:
    for folder in sorted(CHAPTERS.glob("full_size*/exp*")):
        judge_again(folder)
        print(f"judged again: {folder.relative_to(CHAPTERS)}/claims.csv")
    for about in sorted((CHAPTERS / "ablations").glob("*.json")):
        stem = about.with_suffix("")
        retabulate(stem)
        print(f"judged again: {stem.relative_to(CHAPTERS)}.csv, .md")


if __name__ == "__main__":
    main()
