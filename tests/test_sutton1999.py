"""Tests of the figure functions of Sutton, Precup & Singh (1999) (hrl_teach.experiments.classic_sutton1999)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import hrl_teach
from hrl_teach.experiments import classic_sutton1999 as paper
from hrl_teach.verdict import Verdict


def test_default_outdir_is_the_repository_figures_folder():
    from hrl_teach.figures import default_figures_dir

    assert default_figures_dir() == Path(hrl_teach.__file__).resolve().parents[1] / "figures"


def test_paper_constants():
    assert paper.G1 == (7, 9) and paper.GAMMA == 0.9 and paper.EPSILON == 0.1
    assert paper.ALPHAS_FIG6[("G1", "H")] == 1 / 16 and paper.ALPHAS_FIG6[("G2", "A∪H")] == 1 / 4
    assert sum(a == 1 / 8 for a in paper.ALPHAS_FIG6.values()) == 4
    env = paper.rooms_env(paper.G2)
    assert env.cell_of(int(env.goal_states[0])) == paper.G2 and env.max_episode_steps is None


def test_smoothed_learning_curve_by_hand():
    steps = np.arange(1, 131, dtype=float)  # episodes 1..130
    x, y = paper.smoothed_learning_curve(steps)
    assert x.size == 100 + 3
    np.testing.assert_array_equal(y[:100], steps[:100])
    np.testing.assert_allclose(y[100:], [steps[100:110].mean(), steps[110:120].mean(), steps[120:130].mean()])
    np.testing.assert_allclose(x[100:], [105.5, 115.5, 125.5])


def test_figure_4_svi(tmp_path):
    res = paper.figure_4_svi_primitive_vs_hallway(tmp_path)
    assert res.path.exists() and res.path.parent == tmp_path and res.path.stat().st_size > 10_000
    assert res.agrees, res.data["checks"]
    assert res.verdict is Verdict.AGREES and res.reason == "agrees" and res.name == "sutton1999_fig4"
    assert "Paper:" in res.claim and "agrees" in res.claim
    prim, hall, dist = res.data["primitive_history"], res.data["hallway_history"], res.data["distance_to_goal"]
    for k in (1, 2, 3):  # one cell per iteration
        np.testing.assert_array_equal(prim[k] > 0, (dist >= 1) & (dist <= k))
    assert (hall[2] > 0).sum() == (dist > 0).sum()
    det = res.data["deterministic_hallway_history"]
    np.testing.assert_allclose(det[2], det[-1], atol=1e-12)


def test_figure_5_svi_goal_in_room(tmp_path):
    res = paper.figure_5_svi_goal_in_room(tmp_path)
    assert res.path.exists() and res.agrees, res.data["checks"]
    reach_a, reach_ah = res.data["reach_primitive"], res.data["reach_union"]
    assert reach_ah[2] > 3 * reach_a[2]  # sweep 3: room-to-room planning takes over


def test_figure_6_smdp_in_fast_mode(monkeypatch, tmp_path):
    monkeypatch.setenv("HRL_TEACH_FAST", "1")
    res = paper.figure_6_smdp_q_learning(tmp_path, n_runs=3, seed=1)
    assert res.path.exists()
    curves = res.data["curves"]
    assert set(curves) == {(g, s) for g in ("G1", "G2") for s in ("A", "H", "A∪H")}
    assert all(c.shape == (300,) and np.all(c >= 1) for c in curves.values())  # fast mode: 300 episodes
    # the first claim already shows in a short run: options reach the goal far sooner at first
    assert res.data["checks"]["options faster at first (G1)"]
    assert res.data["checks"]["options faster at first (G2)"]
    # and learning helps: later episodes are shorter than the first ones with primitive actions
    assert curves[("G1", "A")][-50:].mean() < 0.3 * curves[("G1", "A")][:10].mean()
    assert ("agrees" in res.claim) == res.agrees
    assert res.verdict is (Verdict.AGREES if res.agrees else Verdict.DIFFERS)
    failed = [name for name, ok in res.data["checks"].items() if not ok]
    assert all(name in res.reason for name in failed)


def test_figure_10_intra_option_in_fast_mode(monkeypatch, tmp_path):
    monkeypatch.setenv("HRL_TEACH_FAST", "1")
    res = paper.figure_10_intra_option_values(tmp_path, n_runs=2, seed=1)
    assert res.path.exists() and res.data["episodes"][-1] == 300  # fast mode: 300 episodes
    rms = res.data["rms_error"]
    assert rms[-1] < rms[0] / 5
    assert res.data["greedy_value"][-1] > 0.97 * res.data["optimal_value"]
    true = res.data["g2_true"]
    assert true[0] > true[1] > 0  # from G2 the hallway that is the goal is worth more
    np.testing.assert_allclose(res.data["g2_values"][-1], true, atol=0.08)


def test_figures_are_deterministic(tmp_path):
    a = paper.figure_10_intra_option_values(tmp_path / "a", n_runs=1, n_episodes=20, seed=3)
    b = paper.figure_10_intra_option_values(tmp_path / "b", n_runs=1, n_episodes=20, seed=3)
    np.testing.assert_array_equal(a.data["rms_error"], b.data["rms_error"])
    assert a.claim == b.claim
