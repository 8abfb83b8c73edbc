"""The committed tables are judged by today's statistics: re-judging their agents changes nothing."""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd
import pytest

from hrl_teach.experiments.ablations import retabulate
from hrl_teach.experiments.measured import judge_again

CHAPTERS = Path(__file__).resolve().parent.parent / "chapters"
FULL_SIZE = sorted(CHAPTERS.glob("full_size*/exp*"))
ABLATIONS = sorted(p.with_suffix("") for p in (CHAPTERS / "ablations").glob("*.json"))


@pytest.mark.parametrize("folder", FULL_SIZE, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_committed_claims_are_todays_verdicts(folder, tmp_path):
    copy = tmp_path / folder.name
    shutil.copytree(folder, copy)
    (copy / "claims.csv").write_text("claim,metric,paper,ours,paper_p,p_value,verdict\n", encoding="utf-8")  # stale
    judge_again(copy)
    pd.testing.assert_frame_equal(pd.read_csv(copy / "claims.csv"), pd.read_csv(folder / "claims.csv"))


@pytest.mark.parametrize("stem", ABLATIONS, ids=lambda p: p.name)
def test_committed_ablations_are_todays_verdicts(stem, tmp_path):
    for file in stem.parent.glob(stem.name + "*"):
        if file.name in {f"{stem.name}{s}" for s in (".csv", ".md", ".json", "-agents.csv", "-tables.csv")}:
            shutil.copy(file, tmp_path / file.name)
    copy = tmp_path / stem.name
    stale = pd.read_csv(copy.with_suffix(".csv")).assign(verdict="?", p_value=0.5)
    stale.to_csv(copy.with_suffix(".csv"), index=False)
    retabulate(copy)
    pd.testing.assert_frame_equal(pd.read_csv(copy.with_suffix(".csv")), pd.read_csv(stem.with_suffix(".csv")))
    assert copy.with_suffix(".md").read_text(encoding="utf-8") == stem.with_suffix(".md").read_text(encoding="utf-8")


def test_there_is_something_to_judge():
    assert len(FULL_SIZE) >= 4 and len(ABLATIONS) >= 6
