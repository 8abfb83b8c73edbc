"""The README's measured-ablations block is generated from the committed tables (no number typed by hand)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _script():
    spec = importlib.util.spec_from_file_location(
        "update_readme_ablations", ROOT / "scripts" / "update_readme_ablations.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_readme_shows_exactly_the_committed_ablation_tables():
    script = _script()
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    blocks = list(script.BLOCK.finditer(text))
    assert blocks, "README.md lost its <!-- ablations:begin ... --> block"
    for block in blocks:
        for stem in block["stems"].split():
            assert (ROOT / f"{stem}.csv").is_file() and (ROOT / f"{stem}.json").is_file(), stem
    assert script.updated(text) == text, "README.md is out of date: run python scripts/update_readme_ablations.py"


def test_a_changed_number_is_caught(tmp_path):
    script = _script()
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = next(script.BLOCK.finditer(text))
    body = block["body"]
    first_cell = body.index("| `default` | ") + len("| `default` | ")
    tampered = text.replace(body, body[:first_cell] + "9" + body[first_cell:], 1)
    assert script.updated(tampered) == text and tampered != text
    with pytest.raises(AssertionError):
        assert script.updated(tampered) == tampered
