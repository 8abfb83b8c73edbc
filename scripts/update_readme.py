"""Rewrite the README's generated tables from the committed files, so that no number in them is typed by hand.

Two kinds of block, each between a begin and an end comment whose begin names the folders or stems it shows:

- ``<!-- ablations:begin STEM STEM ... -->`` … ``<!-- ablations:end -->``: the measured ablations
  (``chapters/ablations/<stem>.csv`` and ``.json``; :func:`hrl_teach.experiments.ablations.readme_block`);
- ``<!-- claims:begin FOLDER FOLDER ... -->`` … ``<!-- claims:end -->``: the claims at the paper's scale
  (``chapters/full_size/<experiment>/``; :func:`hrl_teach.experiments.measured.readme_claims_block`).

Run it after committing new files; ``tests/test_readme_tables.py`` fails while the README is out of date.

    python scripts/update_readme.py
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

from hrl_teach.experiments.ablations import readme_block
from hrl_teach.experiments.measured import readme_claims_block

ROOT = Path(__file__).resolve().parent.parent
BLOCK = re.compile(r"(<!-- ablations:begin (?P<stems>[^>]*?) -->\n)(?P<body>.*?)(<!-- ablations:end -->)", re.S)
CLAIMS = re.compile(r"(<!-- claims:begin (?P<stems>[^>]*?) -->\n)(?P<body>.*?)(<!-- claims:end -->)", re.S)
BLOCKS = {"ablations": (BLOCK, readme_block), "claims": (CLAIMS, readme_claims_block)}


def updated(text: str) -> str:
    """``text`` with every generated block regenerated."""
    for pattern, write in BLOCKS.values():

        def fill(match: re.Match, write=write) -> str:
            stems = [ROOT / s for s in match["stems"].split()]
            return match.group(1) + write(stems) + match.group(4)

        text = pattern.sub(fill, text)
    return text


if __name__ == "__main__":
    readme = ROOT / "README.md"
    text = readme.read_text(encoding="utf-8")
    missing = [name for name, (pattern, _) in BLOCKS.items() if not pattern.search(text)]
    if missing:
        sys.exit(f"README.md lacks a generated block: {', '.join(missing)}")
    new = updated(text)
    readme.write_text(new, encoding="utf-8")
    print("README.md: generated tables", "updated" if new != text else "already up to date")
