"""Resumable training runs: an interrupted run resumed from its folder ends where the uninterrupted one does."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from hrl_teach.deep import PPOConfig, preset
from hrl_teach.errors import UserError
from hrl_teach.experiments.runner import train_resumable

OC = [preset(maze="one_room_small_obstacles", seed=s, max_episode_steps=200) for s in (3, 4)]
PPO = [
    PPOConfig(
        maze="one_room_large_obstacle",
        hidden=(16, 16),
        n_steps=64,
        batch_size=16,
        n_epochs=2,
        max_episode_steps=25,
        learning_rate=1e-3,
        seed=s,
    )
    for s in (0, 1)
]


def _same(a: pd.DataFrame, b: pd.DataFrame) -> None:
    pd.testing.assert_frame_equal(a.reset_index(drop=True), b.reset_index(drop=True))


@pytest.mark.parametrize(("configs", "steps", "every"), [(OC, 900, 300), (PPO, 640, 128)], ids=["oc", "ppo"])
def test_interrupted_and_resumed_equals_uninterrupted(tmp_path, configs, steps, every):
    whole = train_resumable(configs, tmp_path / "whole", checkpoint_every=every, max_steps=steps, progress=False)
    part = train_resumable(configs, tmp_path / "part", checkpoint_every=every, max_steps=steps // 2, progress=False)
    assert not part.finished and part.resumed_from_step == 0 and 0 < part.steps < steps
    assert (tmp_path / "part" / "checkpoint.pt").exists()
    rest = train_resumable(configs, tmp_path / "part", checkpoint_every=every, max_steps=steps, progress=False)
    assert rest.resumed_from_step == part.steps
    assert rest.steps == whole.steps
    assert len(whole.episodes) > len(part.episodes) > 0
    _same(whole.episodes, rest.episodes)
    _same(whole.agents, rest.agents)
    for name in ("episodes.csv", "agents.csv"):
        _same(pd.read_csv(tmp_path / "whole" / name), pd.read_csv(tmp_path / "part" / name))
    assert not list((tmp_path / "part").glob("*.partial"))


def test_option_critic_run_writes_its_maps(tmp_path):
    out = train_resumable(OC[:1], tmp_path, checkpoint_every=200, max_steps=400, progress=False)
    maps = np.load(tmp_path / "maps.npz")
    assert {"x", "y", "free", "greedy_option", "q", "termination", "greedy_action"} <= set(maps.files)
    n_options = OC[0].n_options
    assert maps["termination"].shape == (1, n_options, len(maps["y"]), len(maps["x"]))
    assert ((maps["termination"] >= 0) & (maps["termination"] <= 1)).all()
    assert out.kind == "option_critic" and json.loads((tmp_path / "job.json").read_text())["kind"] == "option_critic"


def test_a_finished_run_is_not_trained_again(tmp_path):
    cfg = [preset(maze="one_room_small_obstacles", seed=0, step_cap=300, max_episode_steps=100)]
    first = train_resumable(cfg, tmp_path, checkpoint_every=1000, progress=False)
    assert first.finished
    again = train_resumable(cfg, tmp_path, checkpoint_every=1000, progress=False)
    assert again.finished and again.resumed_from_step == first.steps == again.steps
    _same(first.episodes, again.episodes)


def test_a_folder_of_another_job_is_refused(tmp_path):
    train_resumable(OC[:1], tmp_path, checkpoint_every=100, max_steps=100, progress=False)
    with pytest.raises(FileExistsError, match="another run"):
        train_resumable(OC[1:], tmp_path, checkpoint_every=100, max_steps=100, progress=False)
    with pytest.raises(FileExistsError, match="another run"):
        train_resumable(PPO[:1], tmp_path, checkpoint_every=100, max_steps=100, progress=False)


def test_a_damaged_or_foreign_checkpoint_is_a_one_line_error(tmp_path):
    train_resumable(OC[:1], tmp_path / "a", checkpoint_every=100, max_steps=100, progress=False)
    train_resumable(OC[1:], tmp_path / "b", checkpoint_every=100, max_steps=100, progress=False)
    checkpoint = tmp_path / "a" / "checkpoint.pt"
    good = checkpoint.read_bytes()
    checkpoint.write_bytes(good[:1000])  # truncated
    with pytest.raises(UserError, match="checkpoint.pt is not a readable checkpoint.*--fresh"):
        train_resumable(OC[:1], tmp_path / "a", checkpoint_every=100, max_steps=200, progress=False)
    checkpoint.write_bytes((tmp_path / "b" / "checkpoint.pt").read_bytes())  # another job's checkpoint
    with pytest.raises(UserError, match="other settings than .*job.json; delete it or use --fresh"):
        train_resumable(OC[:1], tmp_path / "a", checkpoint_every=100, max_steps=200, progress=False)


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"configs": []}, ValueError, "configs is empty"),
        ({"configs": [OC[0], PPO[0]]}, UserError, "OptionCriticConfig or all PPOConfig"),
        ({"checkpoint_every": 0}, ValueError, "checkpoint_every"),
    ],
)
def test_bad_arguments(tmp_path, kwargs, error, message):
    args = {"configs": OC[:1], "out_dir": tmp_path, "checkpoint_every": 100, **kwargs}
    with pytest.raises(error, match=message):
        train_resumable(**args)


def test_learning_curves_one_line_per_agent_and_clear_errors():
    import matplotlib

    matplotlib.use("Agg")
    from hrl_teach.experiments.plots import plot_learning_curves

    episodes = pd.DataFrame(
        {"agent": [0, 0, 0, 1, 1], "steps": [100, 250, 300, 120, 200], "length": [100, 150, 50, 120, 80]}
    )
    ax = plot_learning_curves(episodes, window=2)
    lines = ax.get_lines()
    assert [line.get_label() for line in lines] == ["agent 0", "agent 1", "50 steps"]
    np.testing.assert_array_equal(lines[0].get_ydata(), [100, 125, 100])  # running median of 2
    np.testing.assert_array_equal(lines[1].get_xdata(), [120, 200])
    with pytest.raises(ValueError, match="label 'xi' is not a column"):
        plot_learning_curves(episodes, label="xi")
    with pytest.raises(ValueError, match="neither a 'steps'"):
        plot_learning_curves(episodes.rename(columns={"steps": "t"}))
