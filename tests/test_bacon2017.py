"""Tests of Bacon et al.'s code dynamics and the goal-switch experiment (hrl_teach.experiments.classic_bacon2017)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from numba import njit
from scipy.stats import chi2

from hrl_teach.envs.grid import BACON_GOAL_SWITCH_CELLS, CLASSIC_GOALS, GridMaze
from hrl_teach.experiments.classic_bacon2017 import (
    GOAL_SWITCH_CLAIM,
    LEARNERS,
    TERMINATION_CLAIM,
    _new_goal,
    _run_rng,
    figure_goal_switch,
    figure_termination_maps,
    goal_switch_models,
    hallway_termination_test,
    recovery_test,
    run_goal_switch,
)
from hrl_teach.tabular.model import grid_model, sample_step
from hrl_teach.tabular.option_critic import bacon_code_dynamics, init_params, option_critic_config, train_option_critic
from hrl_teach.verdict import Verdict

E, N, W, S = 0, 1, 2, 3


@pytest.fixture(scope="module")
def env() -> GridMaze:
    return GridMaze.classic_four_rooms(goal="east_hallway")


# =========================================================================== dynamics
def _free(env, r, c):
    return 0 <= r < env.free.shape[0] and 0 <= c < env.free.shape[1] and bool(env.free[r, c])


def _neighbours(env, r, c):
    """Free neighbours of (r, c), one per direction in which the neighbour is free (E, N, W, S)."""
    out = []
    for d_east, d_north in env.action_vectors.astype(int):
        rr, cc = r - d_north, c + d_east
        if _free(env, rr, cc):
            out.append((rr, cc))
    return out


def reference_probs(env, s, a, dynamics):
    """Destination distribution {state: probability}, written from the descriptions, not from the library."""
    r, c = (int(x) for x in env.cells[s])
    d_east, d_north = env.action_vectors[a].astype(int)
    intended = (r - d_north, c + d_east)
    out: dict[int, float] = {}

    def add(cell, p):
        key = env.state_of(*cell)
        out[key] = out.get(key, 0.0) + p

    if dynamics == "sutton1999":
        for d, (de, dn) in enumerate(env.action_vectors.astype(int)):
            target = (r - dn, c + de)
            add(target if _free(env, *target) else (r, c), 2 / 3 if d == a else 1 / 9)
        return out
    if not _free(env, *intended):
        return {s: 1.0}
    add(intended, 2 / 3)
    around = _neighbours(env, r, c) if dynamics == "port" else _neighbours(env, *intended)
    for cell in around:
        add(cell, 1 / 3 / len(around))
    return out


def model_probs(model, s, a):
    p = np.diff(np.concatenate([[0.0], model.direction_cdf[s, a]]))
    out: dict[int, float] = {}
    for d in np.flatnonzero(p > 0):
        key = int(model.move_to[s, d])
        out[key] = out.get(key, 0.0) + float(p[d])
    return out


@pytest.mark.parametrize("variant", ["authors", "port"])
def test_bacon_code_dynamics_equal_the_description_everywhere(env, variant):
    model = bacon_code_dynamics(grid_model(env), variant)
    assert np.all(model.direction_cdf[:, :, -1] == 1.0)
    assert np.all(np.diff(model.direction_cdf, axis=2) >= 0)
    for s in range(env.n_states):
        for a in range(4):
            ref = reference_probs(env, s, a, variant)
            got = model_probs(model, s, a)
            assert got.keys() == ref.keys(), (s, a)
            for key in ref:
                assert got[key] == pytest.approx(ref[key], abs=1e-12), (s, a, key)


def test_the_1999_model_equals_its_description(env):
    model = grid_model(env)
    for s in range(0, env.n_states, 7):
        for a in range(4):
            ref = reference_probs(env, s, a, "sutton1999")
            got = model_probs(model, s, a)
            assert got.keys() == ref.keys()
            assert all(got[k] == pytest.approx(ref[k]) for k in ref)


def test_authors_dynamics_end_the_episode_only_on_the_final_cell(env):
    model = bacon_code_dynamics(grid_model(env), "authors")
    s = env.state_of(6, 9)  # north of the goal, the east hallway (7, 9); S leads into it
    goal = env.state_of(*CLASSIC_GOALS["east_hallway"])
    assert model.move_to[s, S] == goal and model.reward[s, S] == 1.0
    slips = 4 + 4 * S + np.arange(4)  # moved into the goal, then slipped on: the episode goes on
    probs = np.diff(model.direction_cdf[s, S])
    assert probs[slips - 1].sum() == pytest.approx(1 / 3)
    possible = slips[probs[slips - 1] > 0]
    assert sorted(model.move_to[s, possible].tolist()) == sorted([s, env.state_of(8, 9)])  # back, or on south
    for d in possible:
        assert not model.is_goal[model.move_to[s, d]]
        assert model.reward[s, d] == 0.0


@njit
def _sample_destinations(model, s, a, n, rng):
    out = np.empty(n, dtype=np.int64)
    for i in range(n):
        out[i] = sample_step(model, s, a, 0, rng)[0]
    return out


def _chi2_pvalue(samples: dict[tuple[int, int], np.ndarray], env, dynamics) -> float:
    """Pooled chi-square goodness of fit over (s, a) pairs; 0 if an impossible destination was seen."""
    stat, dof = 0.0, 0
    for (s, a), dest in samples.items():
        probs = reference_probs(env, s, a, dynamics)
        counts = np.bincount(dest, minlength=env.n_states)
        if counts[[k for k in range(env.n_states) if k not in probs]].sum() > 0:
            return 0.0
        keys = sorted(probs)
        expected = np.array([probs[k] for k in keys]) * len(dest)
        stat += float((((counts[keys] - expected) ** 2) / expected).sum())
        dof += len(keys) - 1
    return float(chi2.sf(stat, dof)) if dof else 1.0


@pytest.mark.parametrize("truth", ["authors", "port", "sutton1999"])
def test_monte_carlo_accepts_the_right_dynamics_and_rejects_the_others(env, truth):
    base = grid_model(env)
    model = base if truth == "sutton1999" else bacon_code_dynamics(base, truth)
    # an open-room cell, a cell whose intended move hits a wall, a hallway, a corner
    pairs = [(env.state_of(2, 2), E), (env.state_of(1, 1), N), (env.state_of(3, 6), E), (env.state_of(11, 11), W)]
    samples = {
        (s, a): _sample_destinations(model, s, a, 4000, np.random.default_rng(100 + i))
        for i, (s, a) in enumerate(pairs)
    }
    assert _chi2_pvalue(samples, env, truth) > 1e-3
    for other in {"authors", "port", "sutton1999"} - {truth}:
        assert _chi2_pvalue(samples, env, other) < 1e-6, other
    if truth != "authors":
        # in the open room both put mass on the same 4 neighbours (2/3 + 1/12 vs 2/3 + 0 on the intended
        # cell, 1/12 vs 1/9 on the others): the chi-square statistic itself must tell them apart
        open_room = {pairs[0]: samples[pairs[0]]}
        other = "port" if truth == "sutton1999" else "sutton1999"
        assert reference_probs(env, *pairs[0], other).keys() == reference_probs(env, *pairs[0], truth).keys()
        assert _chi2_pvalue(open_room, env, truth) > 1e-3
        assert 0.0 < _chi2_pvalue(open_room, env, other) < 1e-6


def test_bacon_code_dynamics_rejects_bad_input(env):
    with pytest.raises(ValueError, match="unknown variant"):
        bacon_code_dynamics(env, "nope")
    with pytest.raises(ValueError, match="D = A"):
        bacon_code_dynamics(bacon_code_dynamics(env, "authors"))


# =========================================================================== the experiment's set-up
def test_goal_switch_models_and_start_states():
    cell = (9, 8)
    before, after = goal_switch_models(cell)
    env = GridMaze.classic_four_rooms()
    assert np.flatnonzero(before.is_goal).tolist() == [62]
    assert np.flatnonzero(after.is_goal).tolist() == [env.state_of(*cell)]
    assert env.state_of(*cell) not in after.start_states and 62 in after.start_states
    _, code_after = goal_switch_models(cell, dynamics="bacon_authors", starts_after_switch="code")
    assert env.state_of(*cell) in code_after.start_states and 62 not in code_after.start_states
    assert code_after.move_to.shape[1] == 20
    with pytest.raises(ValueError, match="unknown dynamics"):
        goal_switch_models(cell, dynamics="nope")


def test_new_goal_is_drawn_per_run_from_bacons_cells():
    goals = [_new_goal(run, 0, "random") for run in range(60)]
    assert set(goals) <= set(BACON_GOAL_SWITCH_CELLS)
    assert len(set(goals)) > 10
    assert goals == [_new_goal(run, 0, "random") for run in range(60)]
    assert _new_goal(3, 0, "lower_right") == CLASSIC_GOALS["lower_right"]


def test_runs_do_not_depend_on_batching_and_share_the_goal():
    kwargs = {"n_episodes": 30, "switch_at": 15, "seed": 3}
    for learner in LEARNERS:
        full = run_goal_switch(learner, n_runs=4, **kwargs)
        part = run_goal_switch(learner, runs=[3, 1], **kwargs)
        np.testing.assert_array_equal(part["steps"], full["steps"][[3, 1]])
        np.testing.assert_array_equal(part["goals"], full["goals"][[3, 1]])
    goals = {learner: run_goal_switch(learner, n_runs=3, **kwargs)["goals"].tolist() for learner in LEARNERS}
    assert len({str(g) for g in goals.values()}) == 1


def test_option_critic_keeps_its_parameters_across_the_switch():
    out = run_goal_switch("OC 4 options", runs=[2], n_episodes=40, switch_at=25, seed=1)
    before, after = goal_switch_models(out["goals"][0])
    cfg = option_critic_config(n_options=4)
    params = init_params(104, 4, 4)
    rng = _run_rng(1, 2, LEARNERS["OC 4 options"])
    first = train_option_critic(before, params, cfg, 25, rng)[0]
    second = train_option_critic(after, params, cfg, 15, rng)[0]
    np.testing.assert_array_equal(out["steps"][0], np.concatenate([first, second]))


def test_option_critic_recovers_after_the_goal_switch():
    # measured over 10 runs: mean steps 115 in episodes 1001–1100, 57 in 1901–2000
    out = run_goal_switch("OC 4 options", n_runs=3)
    steps = out["steps"]
    after_switch, late = steps[:, 1000:1100].mean(), steps[:, 1900:].mean()
    assert late < 0.75 * after_switch
    assert late < 100
    assert np.all(out["option_lengths"] >= 1.0)


# =========================================================================== the claims, measured
def _synthetic(oc_steps: float, base_steps: float, n_runs: int = 8) -> pd.DataFrame:
    rows = []
    for learner in LEARNERS:
        level = oc_steps if learner.startswith("OC") else base_steps
        for run in range(n_runs):
            rng = np.random.default_rng(run)  # the same noise for every learner
            for episode in range(1001, 1101):
                rows.append((learner, run, episode, level * rng.uniform(0.8, 1.2)))
    return pd.DataFrame(rows, columns=["learner", "run", "episode", "steps"])


def test_recovery_test_verdicts():
    table, verdict, reason = recovery_test(_synthetic(20, 200))
    assert verdict is Verdict.AGREES and reason == "agrees" and len(table) == 4 and table["significant"].all()
    assert recovery_test(_synthetic(200, 20))[1:] == (Verdict.DIFFERS, "does not agree")
    _, verdict, reason = recovery_test(_synthetic(50, 50))
    assert verdict is Verdict.INCONCLUSIVE and reason.startswith("inconclusive")
    _, verdict, reason = recovery_test(_synthetic(20, 200, n_runs=2))  # too few runs
    assert verdict is Verdict.INCONCLUSIVE and reason.startswith("inconclusive")
    partly = _synthetic(20, 200)
    sarsa = partly["learner"] == "SARSA(0)"
    partly.loc[sarsa, "steps"] = partly.loc[sarsa, "steps"] / 10  # SARSA as fast as OC: two pairs of four fail
    table, verdict, reason = recovery_test(partly)
    assert verdict is Verdict.SAME_DIRECTION_NOT_SIGNIFICANT and reason == "partly agrees (2 of 4 pairs)"
    assert table["significant"].sum() == 2


def test_hallway_termination_test(env):
    betas = np.full((6, env.n_states, 4), 0.2)
    for cell in ((3, 6), (6, 2), (10, 6)):
        betas[:, env.state_of(*cell), :] = 0.9
    assert hallway_termination_test(betas, env)["verdict"] is Verdict.AGREES
    assert hallway_termination_test(betas, env)["reason"] == "agrees"
    assert hallway_termination_test(1.0 - betas, env)["verdict"] is Verdict.DIFFERS
    flat = np.random.default_rng(0).uniform(0.4, 0.6, (6, env.n_states, 4))
    assert hallway_termination_test(flat, env)["verdict"] is Verdict.INCONCLUSIVE
    jitter = np.random.default_rng(1).uniform(0.0, 0.001, betas.shape)
    tiny = 0.5 + 0.05 * (betas - 0.2) + jitter  # 0.535 at the hallways vs 0.5 around them
    weak = hallway_termination_test(tiny, env)
    assert weak["verdict"] is Verdict.AGREES and weak["reason"].startswith("agrees weakly")


def test_figures_write_pngs_and_return_tidy_data(tmp_path):
    result = figure_goal_switch(tmp_path, n_runs=3, n_episodes=40, switch_at=20, seed=0)
    assert result.path == tmp_path / "goal_switch_paper.png" and result.path.stat().st_size > 10_000
    data = result.data
    assert list(data.columns[:4]) == ["learner", "run", "episode", "steps"]
    assert len(data) == 4 * 3 * 40
    assert result.claim == GOAL_SWITCH_CLAIM == data.attrs["claim"]
    assert isinstance(result.verdict, Verdict) and result.name == "bacon2017_goal_switch_paper"
    assert result.agrees == (result.verdict is Verdict.AGREES)
    assert result.reason.split(" (")[0] in {"agrees", "partly agrees", "does not agree", "inconclusive"}
    assert len(result.details["tests"]) == 4 and result.details["window"] == (21, 40)
    maps = figure_termination_maps(tmp_path, n_runs=2, n_episodes=20)
    assert maps.path == tmp_path / "termination_maps_paper.png" and maps.path.stat().st_size > 10_000
    assert len(maps.data) == (4 + 8) * 2 * 104
    assert maps.data["beta"].between(0, 1).all()
    assert maps.claim == TERMINATION_CLAIM and set(maps.details["tests"]) == {4, 8}


_NO_JIT_SCRIPT = """
import json
from hrl_teach.envs.grid import GridMaze
from hrl_teach.tabular import td
from hrl_teach.experiments.classic_bacon2017 import LEARNERS, run_goal_switch
out = {name: run_goal_switch(name, runs=[3], n_episodes=4, switch_at=2)["steps"].tolist() for name in LEARNERS}
env = GridMaze.classic_four_rooms()
out["Q-learning"] = td.q_learning(env, 4, alpha=0.5, seed=3).q.tolist()
out["SARSA eps"] = td.sarsa(env, 4, alpha=0.5, seed=3).q.tolist()
print(json.dumps(out))
"""


def test_goal_switch_learners_compiled_and_interpreted_agree():
    """Every learner of the figure (and the ε-greedy TD learners) gives the same numbers under NUMBA_DISABLE_JIT."""
    results = {}
    for flag in ("0", "1"):
        env = dict(os.environ, NUMBA_DISABLE_JIT=flag)
        proc = subprocess.run(
            [sys.executable, "-c", _NO_JIT_SCRIPT], check=True, env=env, timeout=600, capture_output=True, text=True
        )
        results[flag] = json.loads(proc.stdout.strip().splitlines()[-1])
    assert results["0"] == results["1"]
    assert sum(results["0"]["SARSA(0)"][0]) > 4 * 20
