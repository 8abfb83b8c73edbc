"""The committed tables are judged by today's statistics: re-judging their agents changes nothing."""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd
import pytest

from hrl_teach.experiments.ablations import retabulate
from hrl_teach.experiments.measured import judge_again
from hrl_teach.stats import _fmt_p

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


def test_the_readme_states_experiment_4s_permutation_p_from_the_committed_tables():
    """The README's sentence on the k-group permutation p: its numbers are those of the committed claims."""
    full = {
        name: pd.read_csv(CHAPTERS / name / "exp4_termination_sweep" / "claims.csv").logrank_exact_p[0]
        for name in ("full_size", "full_size_fairis")
    }
    rows = pd.read_csv(CHAPTERS / "ablations" / "exp4-option-length.csv")
    conv = rows[rows.claim == "ξ changes the convergence time"]
    perm = list(conv.logrank_exact_p)
    readme = " ".join((CHAPTERS.parent / "README.md").read_text(encoding="utf-8").split())
    assert f"{full['full_size']:.1e} with today's defaults and {full['full_size_fairis']:.1e} under `fairis`" in readme
    assert f"give {min(perm):.2g}–{max(perm):.2g} where the χ² gives" in readme
    assert f"χ² gives {conv.p_value.min():.2g}–{conv.p_value.max():.2g}, so their convergence ✓" in readme
    assert max(perm) > 0.05 > conv.p_value.max()  # what "does not survive" says
    # The column is the number the verdict's words give (the words are what the chapters show).
    for reason, p in zip(conv.reason, perm, strict=True):
        assert f"p = {_fmt_p(p)})" in reason
