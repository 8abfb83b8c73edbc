"""Batch invariance of PPO: an agent's run is the same bytes alone, in any batch, and split across workers.

With stacked parameters and one ``torch.baddbmm`` per layer, the parameters of seed 1 alone and
beside seeds 0 and 2 already differed after the first update (max |Δθ| 3e-8 on a 16-16 network,
2.6e-3 on the paper's V4 after one update of the default settings; 2-core dev VM, 2026-12-20),
and a long run amplified it into other episodes. These tests ask for equality of bytes.
"""

from __future__ import annotations

from dataclasses import replace

import pandas as pd
import pytest
import torch

from hrl_teach.deep.ppo import PPOConfig, PPOTrainer, ppo_preset

SMALL = PPOConfig(
    maze="one_room_small_obstacles", hidden=(32, 32), n_steps=128, batch_size=16, n_epochs=2, max_episode_steps=60
)


def _same_bytes(alone: PPOTrainer, batch: PPOTrainer, k: int) -> None:
    for name, p in alone.net.agent_parameters(0).items():
        assert torch.equal(p, batch.net.agent_parameters(k)[name]), name
    r1, rk = alone.results(), batch.results()
    for table in ("episodes", "updates"):
        t1 = r1.episodes if table == "episodes" else r1.extras["updates"]
        tk = rk.episodes if table == "episodes" else rk.extras["updates"]
        t1 = t1.drop(columns="agent").reset_index(drop=True)
        tk = tk[tk.agent == k].drop(columns="agent").reset_index(drop=True)
        pd.testing.assert_frame_equal(t1, tk, check_exact=True)
    assert len(r1.episodes) > 20


@pytest.mark.parametrize("others", [(0, 2), (0, 2, 3, 4)])
def test_an_agent_alone_and_in_a_batch_is_the_same_bytes(others):
    """Seed 1 alone, beside two and beside four others (one with other settings): parameters, episodes, updates."""
    n_iterations = 10
    alone = PPOTrainer(replace(SMALL, seed=1))
    configs = [replace(SMALL, seed=s, clip_range=0.1 if s == 0 else 0.2) for s in others]
    configs.insert(1, replace(SMALL, seed=1))
    batch = PPOTrainer(configs)
    alone.advance(n_iterations * SMALL.n_steps)
    batch.advance(n_iterations * SMALL.n_steps)
    _same_bytes(alone, batch, 1)
    assert not torch.equal(  # and the agents of the batch are different runs
        batch.net.agent_parameters(0)["actor.layers.0.weight"], batch.net.agent_parameters(1)["actor.layers.0.weight"]
    )


def test_split_across_workers_is_the_same_bytes():
    """A batch of four split in two halves (as the engine splits a condition): each half is the batch's bytes."""
    configs = [replace(SMALL, seed=s) for s in (0, 1, 2, 3)]
    whole = PPOTrainer(configs).advance(6 * SMALL.n_steps)
    halves = [PPOTrainer(configs[:2]).advance(6 * SMALL.n_steps), PPOTrainer(configs[2:]).advance(6 * SMALL.n_steps)]
    for k in range(4):
        half = halves[k // 2]
        for name, p in whole.net.agent_parameters(k).items():
            assert torch.equal(p, half.net.agent_parameters(k % 2)[name]), name
        e = whole.results().episodes
        h = half.results().episodes
        pd.testing.assert_frame_equal(
            e[e.agent == k].drop(columns="agent").reset_index(drop=True),
            h[h.agent == k % 2].drop(columns="agent").reset_index(drop=True),
            check_exact=True,
        )


def test_the_authors_windowed_memory_is_batch_invariant_too():
    """memory="windows" (preset fairis): each agent's memory on its own, no padding to the longest."""
    cfg = replace(ppo_preset("fairis"), maze="one_room_small_obstacles", hidden=(16, 16), max_episode_steps=60)
    alone = PPOTrainer(replace(cfg, seed=1))
    batch = PPOTrainer([replace(cfg, seed=s) for s in (0, 1, 2)])
    alone.advance(120 * cfg.n_steps)
    batch.advance(120 * cfg.n_steps)
    for name, p in alone.net.agent_parameters(0).items():
        assert torch.equal(p, batch.net.agent_parameters(1)[name]), name
    e1, e3 = alone.results().episodes, batch.results().episodes
    assert len(e1) >= 3
    pd.testing.assert_frame_equal(
        e1.drop(columns="agent").reset_index(drop=True),
        e3[e3.agent == 1].drop(columns="agent").reset_index(drop=True),
        check_exact=True,
    )


def test_the_trainer_declares_batch_invariance():
    assert PPOTrainer.batch_invariant is True
