"""Float32 subnormals flushed while the trainers compute (hrl_teach.subnormals): faster, and no weight changes.

Each trainer is run twice from the same seeds, once keeping IEEE subnormals and once flushing
them: the parameters and episode tables must be the same bytes, while the optimisers' running
averages must hold subnormals in the first run and none in the second (so the flush happened,
and it is the only difference).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import torch

from hrl_teach.deep import OptionCriticTrainer, preset
from hrl_teach.deep.ppo import PPOConfig, PPOTrainer
from hrl_teach.subnormals import KEEP_VARIABLE, flushing_now, flushing_subnormals

TINY = np.finfo(np.float32).tiny


def _subnormals(arrays) -> int:
    total = 0
    for a in arrays:
        a = a.detach().numpy() if isinstance(a, torch.Tensor) else np.asarray(a)
        if a.dtype == np.float32:
            total += int(np.count_nonzero((a != 0) & (np.abs(a) < TINY)))
    return total


def _twice(monkeypatch, train):
    monkeypatch.setenv(KEEP_VARIABLE, "1")
    kept = train()
    monkeypatch.delenv(KEEP_VARIABLE)
    flushed = train()
    assert not flushing_now()  # the process default is back after each run
    return kept, flushed


def test_option_critic_flushing_changes_no_weight_and_no_episode(monkeypatch):
    def train():
        trainer = OptionCriticTrainer([preset("paper", maze="four_rooms", seed=s) for s in (0, 1)])
        return trainer.advance(1_500)

    kept, flushed = _twice(monkeypatch, train)
    a, b = kept.state_dict(), flushed.state_dict()
    for name in ("params", "target"):
        for x, y in zip(a[name], b[name], strict=True):
            assert torch.equal(x, y), name
    pd.testing.assert_frame_equal(kept.results().episodes, flushed.results().episodes, check_exact=True)
    averages = lambda sd: [*sd["optimiser"]["square_avg"], sd["optimiser"]["w1_square_avg"]]  # noqa: E731
    assert _subnormals(averages(a)) > 100  # RMSprop's averages went subnormal with IEEE arithmetic ...
    assert _subnormals(averages(b)) == 0  # ... and were flushed to zero otherwise


@pytest.fixture
def one_thread():
    """One torch thread, as every experiment worker runs: the flag belongs to the thread that sets it."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def test_ppo_flushing_changes_no_weight_and_no_episode(monkeypatch, one_thread):
    config = PPOConfig(maze="four_rooms", hidden=(32, 32), n_steps=256, batch_size=32, n_epochs=2)

    def train():
        return PPOTrainer([config]).advance(4 * 256)

    kept, flushed = _twice(monkeypatch, train)
    for name, p in kept.net.agent_parameters(0).items():
        assert torch.equal(p, flushed.net.agent_parameters(0)[name]), name
    pd.testing.assert_frame_equal(kept.results().episodes, flushed.results().episodes, check_exact=True)
    moments = lambda t: list(_tensors(t.state_dict()["optimizer"]))  # noqa: E731
    assert _subnormals(moments(kept)) > 0
    assert _subnormals(moments(flushed)) == 0


def _tensors(obj):
    if isinstance(obj, torch.Tensor):
        yield obj
    elif isinstance(obj, dict):
        for v in obj.values():
            yield from _tensors(v)
    elif isinstance(obj, (list, tuple)):
        for v in obj:
            yield from _tensors(v)


def test_the_setting_found_is_restored_and_nesting_is_cheap():
    assert not flushing_now()
    with flushing_subnormals() as outer:
        assert outer and flushing_now()
        with flushing_subnormals() as inner:
            assert inner and flushing_now()
        assert flushing_now()  # the inner block left it on for the outer one
    assert not flushing_now()
    torch.set_flush_denormal(True)  # a caller who flushes already keeps flushing afterwards
    try:
        with flushing_subnormals():
            assert flushing_now()
        assert flushing_now()
    finally:
        torch.set_flush_denormal(False)


def test_keep_variable_turns_flushing_off_even_for_a_caller_who_flushes(monkeypatch):
    monkeypatch.setenv(KEEP_VARIABLE, "yes")
    torch.set_flush_denormal(True)
    try:
        with flushing_subnormals() as flushing:
            assert not flushing and not flushing_now()
        assert flushing_now()
    finally:
        torch.set_flush_denormal(False)


@pytest.mark.parametrize("value", ["0", "", "no"])
def test_other_values_of_the_keep_variable_flush(monkeypatch, value):
    monkeypatch.setenv(KEEP_VARIABLE, value)
    with flushing_subnormals() as flushing:
        assert flushing and flushing_now()
