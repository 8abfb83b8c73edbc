"""Rewrite the README's measured-ablations block from the committed tables in ``chapters/ablations/``.

The block sits between ``<!-- ablations:begin STEM STEM ... -->`` and ``<!-- ablations:end -->``; the stems
(paths without suffix, relative to the checkout) say which ablations it shows, in order. Run it after
committing a new ablation's files; ``tests/test_readme_ablations.py`` fails while the README is out of date.

    python scripts/update_readme_ablations.py
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

from hrl_teach.experiments.ablations import readme_block

ROOT = Path(__file__).resolve().parent.parent
BLOCK = re.compile(r"(<!-- ablations:begin (?P<stems>[^>]*?) -->\n)(?P<body>.*?)(<!-- ablations:end -->)", re.S)


def updated(text: str) -> str:
    """``text`` with every ablations block regenerated."""

    def fill(match: re.Match) -> str:
        stems = [ROOT / s for s in match["stems"].split()]
        return match.group(1) + readme_block(stems) + match.group(4)

    return BLOCK.sub(fill, text)


if __name__ == "__main__":
    readme = ROOT / "README.md"
    text = readme.read_text(encoding="utf-8")
    new = updated(text)
    if not BLOCK.search(text):
        sys.exit("README.md has no <!-- ablations:begin ... --> block")
    readme.write_text(new, encoding="utf-8")
    print("README.md: ablations block", "updated" if new != text else "already up to date")
