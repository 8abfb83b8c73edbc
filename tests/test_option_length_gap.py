"""The option-length reductions of scripts/investigate_option_length.py, on hand-made episodes."""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "investigate_option_length.py"


@pytest.fixture(scope="module")
def gap():
    spec = importlib.util.spec_from_file_location("investigate_option_length", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# One episode of 7 steps: option 2 for 1 step, re-chosen for 2 more, then option 1 for 3, then option 0 (cut off).
OPTIONS = np.array([2, 2, 2, 1, 1, 1, 0])
ENDED = np.array([True, False, True, False, False, True, False])


def test_switch_durations_merge_a_re_chosen_option_and_drop_the_last_run(gap):
    assert gap.switch_durations(OPTIONS).tolist() == [3, 3]
    assert gap.switch_durations(np.array([1, 1, 1])).tolist() == []


def test_authors_max_length_is_the_episode_when_no_option_completed(gap):
    assert gap.authors_max_length(np.array([1, 2, 3]), 7) == 3
    assert gap.authors_max_length(np.zeros(0, dtype=int), 7) == 7


def test_authors_per_option_means_put_the_leading_zero_in_option_zero(gap):
    # option 0: [0] (its own run is cut off); option 1: [3]; option 2: [1, 2]
    assert gap.authors_per_option_means(OPTIONS, ENDED, 4) == [0.0, 3.0, 1.5]


def test_reductions_of_one_episode(gap):
    r = gap.reductions([(OPTIONS, ENDED)], n_options=4)
    assert r["ours_completed"] == pytest.approx(2.0)  # completed options 1, 2, 3
    assert r["logged_leading0"] == pytest.approx(1.5)  # mean of [0, 1, 2, 3]
    assert r["every_run"] == pytest.approx(7 / 4)
    assert r["between_switches"] == pytest.approx(3.0)
    assert r["max_per_episode_authors"] == 3
    assert r["per_option_authors"] == pytest.approx(1.5)
    assert not math.isnan(r["pooled_completed"]) and r["pooled_completed"] == pytest.approx(2.0)
