"""The authors' counting conventions and robot as switches, and the two experiment presets (docs/paper_setup.md §10).

Each switch is pinned on a small case computed by hand; the default of each is today's behaviour.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from dataclasses import asdict, replace

import numpy as np
import pandas as pd
import pytest

from hrl_teach.deep import OptionCriticTrainer, PPOConfig, preset
from hrl_teach.deep.ppo import ppo_preset
from hrl_teach.errors import UserError
from hrl_teach.experiments import exp2_critic_subgoals as exp2
from hrl_teach.experiments.base import Scale, default_results_dir
from hrl_teach.experiments.presets import FAIRIS_PPO_CAP_FACTOR, preset_config, preset_switches
from hrl_teach.experiments.runner import train_resumable
from hrl_teach.metrics import OptionCriticStopping, convergence_time, mean_option_length, option_durations, path_length

# --- option length as logged ------------------------------------------------------------------------


def test_option_length_completed_and_as_logged_on_a_hand_made_episode():
    # options 0 0 0 | 1 1 | 2 2 2 2 2 (cut off by the episode's end): completed 3 and 2
    options = [0, 0, 0, 1, 1, 2, 2, 2, 2, 2]
    ended = [False, False, True, False, True, False, False, False, False, False]
    durations = option_durations(options, ended)
    assert durations.tolist() == [3, 2]
    assert mean_option_length(durations) == 2.5  # (3 + 2) / 2
    assert mean_option_length(durations, "logged") == pytest.approx(5 / 3)  # np.mean([0, 3, 2]) = m·d/(m+1)
    # an episode whose one option runs to the end: no completed option
    none = option_durations([1, 1, 1, 1], [False] * 4)
    assert none.size == 0
    assert math.isnan(mean_option_length(none))
    assert mean_option_length(none, "logged") == 0.0
    with pytest.raises(UserError, match="measure must be one of"):
        mean_option_length(durations, "median")


# --- stopping on points ---------------------------------------------------------------------------


def test_stopping_in_steps_and_in_points_fire_at_different_episodes():
    # the best, 40 steps, at episode 0; five of 45, one of exactly 50 steps (51 points), then 45s
    lengths = [40] + [45] * 5 + [50] + [45] * 30
    # steps: 50 does not exceed 50, so episodes 1… are all quiet; the 21st after the best (episode 21) fires
    steps_rule = OptionCriticStopping()
    total, converged = convergence_time(lengths, steps_rule)
    assert converged and total == sum(lengths[:22]) and steps_rule.quiet_episodes == 21
    # points: 51 > 50 resets at episode 6; counting restarts and reaches 21 at episode 27
    points_rule = OptionCriticStopping(counting="points")
    total, converged = convergence_time(lengths, points_rule)
    assert converged and total == sum(lengths[:28])
    # without a reset the points rule fires on the 20th episode after the best (the best counts itself)
    calm = [48] + [49] * 30  # best 48 steps = 49 points < 50: the points rule may fire
    assert convergence_time(calm, OptionCriticStopping(counting="points")) == (sum(calm[:21]), True)
    assert convergence_time(calm, OptionCriticStopping()) == (sum(calm[:22]), True)
    # a best of 49 steps is 50 points: not under the threshold, so the points rule never fires
    assert convergence_time([49] * 40, OptionCriticStopping(counting="points")) == (49 * 40, False)
    assert convergence_time([49] * 40, OptionCriticStopping())[1]
    with pytest.raises(UserError, match="counting must be one of"):
        OptionCriticStopping(counting="metres")


def test_path_as_points():
    assert path_length(24) == 24
    assert path_length(24, "points") == 25
    with pytest.raises(UserError):
        path_length(24, "metres")


def _cfg(**overrides):
    return preset("paper", **{"maze": "one_room_small_obstacles", "step_cap": 1200, **overrides})


def test_the_trainer_reports_paths_as_points_and_option_lengths_as_logged():
    base = OptionCriticTrainer([_cfg(seed=s) for s in (0, 1)]).advance(1200).results(maps=False)
    switched = OptionCriticTrainer(
        [_cfg(seed=s, path_counting="points", option_length_measure="logged") for s in (0, 1)]
    ).advance(1200)
    res = switched.results(maps=False)
    assert len(base.episodes) > 2
    pd.testing.assert_series_equal(base.episodes["length"], res.episodes["length"])  # the same run
    assert (res.episodes["best_length"] == base.episodes["best_length"] + 1).all()
    assert (res.agents["best_length"] == base.agents["best_length"] + 1).all()
    m = base.episodes["options_completed"]
    expected = (m * base.episodes["mean_option_length"].fillna(0.0) / (m + 1)).to_numpy()
    np.testing.assert_allclose(res.episodes["mean_option_length"].to_numpy(), expected, rtol=1e-12)


# --- ε decay per maze, hand-set cap, step length -------------------------------------------------------


def test_epsilon_decay_is_chosen_per_maze():
    assert _cfg().decay == 50_000.0  # default: the paper's table on every maze
    assert preset("fairis", maze="one_room_small_obstacles").decay == 100_000.0
    assert preset("fairis", maze="one_room_large_obstacle").decay == 100_000.0
    assert preset("fairis", maze="four_rooms").decay == 50_000.0
    trainer = OptionCriticTrainer(preset("fairis", maze="one_room_large_obstacle", step_cap=100))
    assert trainer.coef.epsilon_decay.tolist() == [100_000.0]
    with pytest.raises(UserError, match="one_room_epsilon_decay"):
        _cfg(one_room_epsilon_decay=-1.0)


def test_hand_set_cap():
    handset = preset("paper", termination="handset", handset_step_cap=350_000)
    assert handset.cap == 350_000 and replace(handset, step_cap=40_000).cap == 40_000  # the smaller of the two
    assert preset("paper", handset_step_cap=350_000).cap == 500_000  # learned terminations keep step_cap
    assert preset("paper", termination="handset").cap == 500_000  # default: no hand-set cap
    assert preset("fairis", termination="handset").cap == 350_000
    # a tiny cap stops a hand-set agent after the first episode that reaches it
    trainer = OptionCriticTrainer(
        preset("paper", termination="handset", step_cap=5_000, handset_step_cap=300, max_episode_steps=200)
    )
    assert trainer.stopping[0].step_cap == 300
    agents = trainer.advance(5_000).results(maps=False).agents
    assert trainer.finished and 300 <= agents["convergence_steps"][0] < 300 + 200


def test_step_length_reaches_the_env():
    for step, cfg in ((0.42, _cfg(step_length=0.42)), (0.5, _cfg())):
        trainer = OptionCriticTrainer([replace(cfg, seed=s) for s in range(8)])
        env = trainer.env
        start = trainer.pose[:, :2].copy()
        _, _, _, _, info = env.step(np.arange(8))  # one robot per compass heading
        moved = np.linalg.norm(info["position"] - start, axis=1)
        assert moved.max() == pytest.approx(step, abs=1e-9)  # free space: the whole step
        assert (moved <= step + 1e-9).all()
    with pytest.raises(UserError, match="step_length"):
        _cfg(step_length=0.0)


# --- presets --------------------------------------------------------------------------------------


def test_fairis_preset_sets_every_switch_and_default_none():
    fairis, paper = preset("fairis"), preset("paper")
    assert (fairis.reward, fairis.max_episode_steps, fairis.step_length) == ("fairis", 1001, 0.42)
    assert (fairis.option_length_measure, fairis.stop_counting, fairis.path_counting) == ("logged", "points", "points")
    assert (fairis.handset_step_cap, fairis.one_room_epsilon_decay) == (350_000, 100_000.0)
    assert fairis.handset_option_choice == "epsilon_greedy" and fairis.step_cap == 500_000
    assert (paper.option_length_measure, paper.stop_counting, paper.path_counting) == ("completed", "steps", "steps")
    assert (paper.handset_step_cap, paper.one_room_epsilon_decay, paper.step_length) == (None, None, 0.5)
    assert paper.handset_option_choice == "room"


def test_preset_config_applies_to_both_agents_and_is_idempotent():
    oc = preset("paper", maze="four_rooms", seed=3, xi=0.05, step_cap=40_000)
    assert preset_config(oc, step_cap=40_000) == oc  # default: unchanged
    fairis = preset_config(oc, "fairis", step_cap=40_000)
    assert fairis == preset("fairis", maze="four_rooms", seed=3, xi=0.05, step_cap=40_000)
    assert preset_config(fairis, "fairis", step_cap=40_000) == fairis
    ppo = PPOConfig(maze="four_rooms", seed=2, step_cap=40_000, hidden=(64, 64))
    ppo_fairis = preset_config(ppo, "fairis", step_cap=40_000)
    assert ppo_fairis == ppo_preset("fairis", maze="four_rooms", seed=2, hidden=(64, 64), step_cap=80_000)
    assert ppo_fairis.step_cap == FAIRIS_PPO_CAP_FACTOR * 40_000
    assert preset_config(ppo, step_length=0.42, step_cap=40_000).step_length == 0.42
    assert preset_config(oc, "fairis", step_length=0.45, step_cap=40_000).step_length == 0.45
    assert "step_cap" not in preset_switches("option_critic") and "memory" in preset_switches("ppo")


def test_scale_takes_a_preset_and_names_its_folders_by_it(tmp_path):
    assert Scale.paper().tag == "paper"
    assert default_results_dir("exp1_ppo_vs_oc", Scale(preset="fairis"), tmp_path).name == "exp1_ppo_vs_oc-paper-fairis"
    assert Scale(step_length=0.42).tag == "paper-step0.42"
    assert replace(Scale.fast(), preset="fairis", step_length=0.45).tag == "fast-fairis-step0.45"
    with pytest.raises(UserError, match="unknown preset 'webots'; choose one of default, fairis"):
        Scale(preset="webots")
    with pytest.raises(UserError, match="step_length"):
        Scale(step_length=-0.4)


def _job(folder):
    return json.loads((folder / "job.json").read_text(encoding="utf-8"))


def test_a_folder_written_before_the_switches_existed_still_resumes(tmp_path):
    config = _cfg(step_cap=100)
    new_fields = ("step_length", "stop_counting", "path_counting", "option_length_measure", "handset_step_cap")
    old = {k: v for k, v in asdict(config).items() if k not in (*new_fields, "one_room_epsilon_decay")}
    (tmp_path / "job.json").write_text(json.dumps({"kind": "option_critic", "configs": [old]}), encoding="utf-8")
    assert train_resumable([config], tmp_path, max_steps=50, progress=False).steps == 50
    with pytest.raises(FileExistsError, match="another run"):  # a switch set otherwise is another job
        train_resumable([replace(config, stop_counting="points")], tmp_path, max_steps=50, progress=False)


def test_experiment_2_runs_and_resumes_under_fairis(tmp_path):
    scale = Scale(seeds=(0,), step_cap=1_500, name="tiny", preset="fairis")
    folder = default_results_dir(exp2.NAME, scale, tmp_path)
    first = exp2.run(scale, folder, progress=False)
    assert folder.name == "exp2_critic_subgoals-tiny-fairis"
    for condition in ("learned-four_rooms", "every_step-four_rooms"):
        (config,) = _job(folder / condition)["configs"]
        assert config["reward"] == "fairis" and config["step_length"] == 0.42
        assert (config["stop_counting"], config["path_counting"], config["option_length_measure"]) == (
            "points",
            "points",
            "logged",
        )
        assert config["step_cap"] == 1_500
    assert json.loads((folder / "scale.json").read_text(encoding="utf-8"))["preset"] == "fairis"
    for table in ("agents.csv", "claims.csv", "paper_table.csv"):
        assert (folder / table).exists()
    again = exp2.run(scale, folder, progress=False)  # resumes: reads the finished conditions back
    pd.testing.assert_frame_equal(first.agents, again.agents)
    # the logged measure never gives NaN: an episode without a completed option scores 0
    assert first.data["episodes"]["mean_option_length"].notna().all()


def test_cli_experiment_preset_and_step_length(tmp_path):
    run = [sys.executable, "-m", "hrl_teach.cli", "experiment", "2", "--quiet", "--out", str(tmp_path)]
    bad = subprocess.run([*run, "--preset", "webots"], capture_output=True, text=True)
    assert bad.returncode == 2 and "unknown preset 'webots'; choose one of default, fairis" in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1
    tiny = ["--seeds", "0", "--step-cap", "600", "--preset", "fairis", "--step-length", "0.45"]
    done = subprocess.run([*run, *tiny], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    folder = tmp_path / "exp2_critic_subgoals-paper-custom-fairis-step0.45"
    (config,) = _job(folder / "learned-four_rooms")["configs"]
    assert config["step_length"] == 0.45 and config["stop_counting"] == "points"
