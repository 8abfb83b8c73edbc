"""Tests of SMDP Q-learning and intra-option learning (hrl_teach.tabular.smdp, hrl_teach.tabular.intra_option)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from hrl_teach.envs.grid import GridMaze
from hrl_teach.tabular import intra_option, model, smdp
from hrl_teach.tabular.intra_option import (
    _intra_option_model_step,
    _intra_option_q_step,
    intra_option_model_learning,
    intra_option_model_update,
    intra_option_q_learning,
    intra_option_q_update,
)
from hrl_teach.tabular.model import grid_model
from hrl_teach.tabular.options import (
    CLASSIC_HALLWAYS,
    Option,
    hallway_options,
    option_arrays,
    option_models,
    primitive_options,
    synchronous_value_iteration,
)
from hrl_teach.tabular.smdp import (
    epsilon_greedy_available,
    max_available,
    run_option,
    smdp_q_learning,
    smdp_q_learning_update,
)

GAMMA = 0.9


@pytest.fixture(scope="module")
def rooms() -> GridMaze:
    return GridMaze.classic_four_rooms(max_episode_steps=None)


@pytest.fixture(scope="module")
def truth(rooms):
    """Exact Q*_O from SVI over the option models, for A and for H."""
    out = {}
    for name, opts in (("A", primitive_options(rooms)), ("H", hallway_options(rooms))):
        arrays = option_arrays(opts)
        models = option_models(rooms.P, rooms.R, GAMMA, opts)
        out[name] = (opts, arrays, models, synchronous_value_iteration(models, arrays.initiation))
    return out


def non_goal(env: GridMaze) -> np.ndarray:
    return ~np.isin(np.arange(env.n_states), env.goal_states)


def polyak(learn, q0, n_chunks: int, keep: int, rng) -> np.ndarray:
    """Run ``learn(q_init, rng) -> result`` ``n_chunks`` times, chaining the table; average the last ``keep`` tables."""
    q, total = q0, 0.0
    for chunk in range(n_chunks):
        q = learn(q, rng).q
        if chunk >= n_chunks - keep:
            total = total + q
    return total / keep


def corridor() -> GridMaze:
    """Four cells in a row, goal at the east end, deterministic: 0 → 1 → 2 → 3 (goal)."""
    return GridMaze.from_ascii("S  G", slip=0.0, max_episode_steps=None)


# --------------------------------------------------------------------------- pure updates by hand
def test_smdp_update_changes_one_entry_by_hand():
    q = np.zeros((3, 3))
    q[0, 1] = 0.1
    q[2] = [5.0, 0.5, 0.2]
    available = np.array([False, True, True])  # the 5.0 of option 0 is not available in s2
    before = q.copy()
    td = smdp_q_learning_update(q, 0, 1, 0.3, 0.81, 2, available, 0.5)
    assert td == pytest.approx(0.3 + 0.81 * 0.5 - 0.1)
    assert q[0, 1] == pytest.approx(0.1 + 0.5 * td)
    changed = np.argwhere(q != before)
    assert changed.tolist() == [[0, 1]]
    # a terminal transition (discount 0) does not bootstrap
    td = smdp_q_learning_update(q, 1, 0, 1.0, 0.0, 2, available, 0.5)
    assert td == 1.0 and q[1, 0] == 0.5
    assert max_available(np.array([3.0, 1.0]), np.array([False, False])) == 0.0


def test_intra_option_q_update_by_hand():
    # 3 states, 3 options, 2 actions; the step is (s=0, a=0, r=1, s'=1) with γ = 0.9
    action = np.array([[0, 0, -1], [1, 0, -1], [0, -1, -1]])  # options 0 and 2 take action 0 in s0
    termination = np.array([[0.0, 0.0, 1.0], [0.0, 0.5, 1.0], [0.0, 0.5, 1.0]])
    initiation = np.array([[True, True, False], [True, True, False], [True, False, False]])
    q = np.zeros((3, 3))
    q[0] = [0.0, 0.0, 1.0]
    q[1] = [0.4, 0.2, 9.0]  # option 2 is not available in s1: max over O_s1 = 0.4
    before = q.copy()
    n = intra_option_q_update(q, 0, 0, 1.0, 0.9, 1, initiation, action, termination, 0.5)
    assert n == 2
    u0 = 1.0 * 0.4 + 0.0 * 0.4  # β_0(s1) = 0: option 0 goes on
    u2 = 0.5 * 9.0 + 0.5 * 0.4  # β_2(s1) = ½: half goes on, half stops and picks the best available
    assert q[0, 0] == pytest.approx(0.5 * (1.0 + 0.9 * u0))
    assert q[0, 2] == pytest.approx(1.0 + 0.5 * (1.0 + 0.9 * u2 - 1.0))
    assert np.argwhere(q != before).tolist() == [[0, 0], [0, 2]]  # option 1 took action 1: untouched


def test_intra_option_q_update_uses_the_table_before_the_step():
    """A blocked move (s' = s): every target uses max Q(s, ·) from before any entry changed."""
    q = np.array([[1.0, 2.0, 0.5]])
    n = intra_option_q_update(
        q, 0, 0, 0.0, 0.9, 0, np.ones((3, 1), bool), np.zeros((3, 1), np.int64), np.ones((3, 1)), 0.5
    )
    assert n == 3
    np.testing.assert_allclose(q[0], [1.0 + 0.5 * (1.8 - 1.0), 2.0 + 0.5 * (1.8 - 2.0), 0.5 + 0.5 * (1.8 - 0.5)])


def test_intra_option_with_primitive_options_is_q_learning(rooms):
    arrays = option_arrays(primitive_options(rooms))
    rng = np.random.default_rng(0)
    q = rng.random((rooms.n_states, 4))
    expected = q.copy()
    s, a, r, s_next = 5, 2, 0.3, 6
    expected[s, a] += 0.25 * (r + GAMMA * q[s_next].max() - q[s, a])
    assert intra_option_q_update(q, s, a, r, GAMMA, s_next, arrays.initiation, arrays.action, arrays.termination, 0.25)
    np.testing.assert_allclose(q, expected)


def test_intra_option_model_update_by_hand():
    r_model = np.array([[0.0, 0.2, 0.0]])
    p_model = np.zeros((1, 3, 3))
    p_model[0, 1] = [0.1, 0.0, 0.3]
    action = np.array([[0, 0, -1]])
    termination = np.array([[0.0, 0.25, 1.0]])
    before_p = p_model.copy()
    n = intra_option_model_update(r_model, p_model, 0, 0, 0.5, 0.9, 1, action, termination, 0.5)
    assert n == 1
    go_on = 0.9 * 0.75
    assert r_model[0, 0] == pytest.approx(0.5 * (0.5 + go_on * 0.2))
    np.testing.assert_allclose(p_model[0, 0], 0.5 * (go_on * np.array([0.1, 0.0, 0.3]) + [0.0, 0.9 * 0.25, 0.0]))
    np.testing.assert_array_equal(p_model[0, 1:], before_p[0, 1:])
    assert r_model[0, 1] == 0.2
    assert intra_option_model_update(r_model, p_model, 0, 1, 0.5, 0.9, 1, action, termination, 0.5) == 0


def test_run_option_on_a_corridor():
    env = corridor()
    model = grid_model(env)
    east = Option.from_actions(np.ones(4, bool), [0, 0, 0, 0], [0.0, 0.0, 0.0, 1.0], n_actions=4)
    to_two = Option.from_actions(np.ones(4, bool), [0, 0, 0, 0], [0.0, 0.0, 1.0, 1.0], n_actions=4)
    arrays = option_arrays([east, to_two])
    rng = np.random.default_rng(0)
    s, reward, discount, k, terminated, truncated = run_option(model, arrays, 0, 0, 0, 0.8, rng)
    assert (s, k, terminated, truncated) == (3, 3, True, False)
    assert reward == pytest.approx(0.8**2) and discount == pytest.approx(0.8**3)
    s, reward, discount, k, terminated, _ = run_option(model, arrays, 1, 0, 0, 0.8, rng)
    assert (s, k, terminated, reward) == (2, 2, False, 0.0) and discount == pytest.approx(0.64)


def test_epsilon_greedy_never_picks_an_unavailable_option():
    rng = np.random.default_rng(1)
    q_row = np.array([9.0, 1.0, 1.0, 0.0])
    available = np.array([False, True, True, True])
    greedy = [epsilon_greedy_available(q_row, available, 0.0, rng) for _ in range(400)]
    assert set(greedy) == {1, 2}  # ties among the best available, broken at random
    assert 150 < greedy.count(1) < 250
    explore = [epsilon_greedy_available(q_row, available, 1.0, rng) for _ in range(900)]
    counts = np.bincount(explore, minlength=4)
    assert counts[0] == 0 and np.all(np.abs(counts[1:] - 300) < 60)


# --------------------------------------------------------------------------- SMDP Q-learning converges
def test_smdp_q_learning_with_primitives_converges_to_the_optimal_values(rooms, truth):
    opts, arrays, _, svi = truth["A"]
    q = polyak(
        lambda q0, rng: smdp_q_learning(rooms, arrays, 100, alpha=0.1, epsilon=1.0, seed=rng, q_init=q0),
        0.0,
        40,
        20,
        np.random.default_rng(3),
    )
    err = np.abs(q - svi.q)[non_goal(rooms)]
    assert err.mean() < 0.02 and err.max() < 0.06


def test_smdp_q_learning_with_hallway_options_converges_at_the_decision_points(rooms, truth):
    """With H the agent decides in the hallways (and the start): there Q(s, o) must match SVI over H."""
    _, arrays, _, svi = truth["H"]
    q = polyak(
        lambda q0, rng: smdp_q_learning(rooms, arrays, 100, alpha=0.1, epsilon=1.0, seed=rng, q_init=q0),
        0.0,
        40,
        20,
        np.random.default_rng(3),
    )
    halls = [rooms.state_of(*c) for name, c in CLASSIC_HALLWAYS.items() if name != "east"]  # east is G1
    avail = arrays.initiation.T[halls]
    err = np.abs(q[halls] - svi.q[halls])[avail]
    assert err.max() < 0.02
    # the values are those of *options* (γ^k discounting over several steps), far from a one-step reading
    assert np.abs(svi.q[halls][avail] - GAMMA * svi.v[halls].max()).max() > 0.1


def test_smdp_learning_is_deterministic_for_a_seed(rooms):
    opts = primitive_options(rooms) + hallway_options(rooms)
    a = smdp_q_learning(rooms, opts, 30, seed=7)
    b = smdp_q_learning(rooms, opts, 30, seed=7)
    c = smdp_q_learning(rooms, opts, 30, seed=8)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.steps, b.steps)
    assert not np.array_equal(a.steps, c.steps)
    assert np.all(a.decisions <= a.steps) and np.all(a.decisions >= 1)


def test_smdp_refuses_option_sets_that_leave_states_without_options(rooms):
    with pytest.raises(ValueError, match="no option is available"):
        smdp_q_learning(rooms, hallway_options(rooms)[:2], 5)
    with pytest.raises(ValueError, match="alpha"):
        smdp_q_learning(rooms, primitive_options(rooms), 5, alpha=2.0)


# --------------------------------------------------------------------------- intra-option learning converges
def test_intra_option_q_learning_from_random_actions_learns_every_option(rooms, truth):
    """The paper's Fig. 10 setting: options never executed, yet all Q(s, o) converge to Q*_H."""
    _, arrays, _, svi = truth["H"]
    q = polyak(
        lambda q0, rng: intra_option_q_learning(rooms, arrays, 100, alpha=0.1, seed=rng, q_init=q0),
        0.0,
        20,
        10,
        np.random.default_rng(3),
    )
    pairs = arrays.initiation.T & non_goal(rooms)[:, None]
    err = np.abs(q - svi.q)[pairs]
    assert err.mean() < 0.01 and err.max() < 0.05


def test_intra_option_q_learning_while_executing_options(rooms, truth):
    _, arrays, _, svi = truth["H"]
    res = intra_option_q_learning(rooms, arrays, 600, alpha=0.1, behaviour="options", epsilon=0.1, seed=2)
    assert res.steps[-100:].mean() < 40  # executing good options reaches G1 quickly (random actions: ~500)
    halls = [rooms.state_of(*c) for name, c in CLASSIC_HALLWAYS.items() if name != "east"]
    assert np.abs(res.v[halls] - svi.v[halls]).max() < 0.1


def test_intra_option_model_learning_approaches_the_exact_models(rooms, truth):
    _, arrays, models, svi = truth["H"]
    res = intra_option_model_learning(rooms, arrays, 2000, alpha=0.05, seed=0)
    rows = arrays.initiation & non_goal(rooms)[None, :]
    assert np.abs(res.reward - models.reward)[rows].mean() < 0.012
    stop_discount = np.abs(res.transition.sum(axis=2) - models.transition.sum(axis=2))[rows]
    assert stop_discount.mean() < 0.03
    q_learned = res.reward + res.transition @ svi.v
    q_exact = models.reward + models.transition @ svi.v
    assert np.abs(q_learned - q_exact)[rows].mean() < 0.015


def test_intra_option_checkpoints_and_refusals(rooms):
    arrays = option_arrays(hallway_options(rooms))
    res = intra_option_q_learning(rooms, arrays, 5, seed=0, checkpoints=[1, 3, 5])
    assert res.q_history.shape == (3, rooms.n_states, 8)
    np.testing.assert_array_equal(res.q_history[-1], res.q)
    assert not np.array_equal(res.q_history[0], res.q_history[-1])
    with pytest.raises(ValueError, match="checkpoints"):
        intra_option_q_learning(rooms, arrays, 5, checkpoints=[3, 2])
    stochastic = Option(np.ones(rooms.n_states, bool), np.full((rooms.n_states, 4), 0.25), np.ones(rooms.n_states))
    with pytest.raises(ValueError, match="deterministic"):
        intra_option_q_learning(rooms, [*primitive_options(rooms), stochastic], 5)
    with pytest.raises(ValueError, match="behaviour"):
        intra_option_q_learning(rooms, arrays, 5, behaviour="greedy")


# --------------------------------------------------------------------------- the loops' allocation-free updates
def test_the_loops_in_place_updates_equal_the_library_updates_bit_for_bit():
    """The episode loops call one-pass twins of the two updates (they must not allocate): same numbers, to the bit.

    Half of the steps are blocked moves (s′ = s), where a one-pass update could read an entry it already changed.
    """
    rng = np.random.default_rng(0)
    n_states, n_options, n_actions = 6, 5, 3
    for i in range(200):
        initiation = rng.random((n_options, n_states)) < 0.6
        action = rng.integers(-1, n_actions, size=(n_options, n_states))
        termination = rng.random((n_options, n_states))
        termination[:, 0] = 1.0
        s_tm1 = int(rng.integers(n_states))
        s_t = s_tm1 if i % 2 else int(rng.integers(n_states))
        a, r, discount = int(rng.integers(n_actions)), float(rng.normal()), 0.0 if i % 3 == 0 else 0.9
        q = rng.normal(size=(n_states, n_options))
        twin = q.copy()
        n = intra_option_q_update(q, s_tm1, a, r, discount, s_t, initiation, action, termination, 0.3)
        assert _intra_option_q_step(twin, s_tm1, a, r, discount, s_t, initiation, action, termination, 0.3) == n
        assert twin.tobytes() == q.tobytes()
        r_model, p_model = rng.normal(size=(n_options, n_states)), rng.random((n_options, n_states, n_states))
        r_twin, p_twin = r_model.copy(), p_model.copy()
        n = intra_option_model_update(r_model, p_model, s_tm1, a, r, 0.9, s_t, action, termination, 0.3)
        assert _intra_option_model_step(r_twin, p_twin, s_tm1, a, r, 0.9, s_t, action, termination, 0.3) == n
        assert r_twin.tobytes() == r_model.tobytes() and p_twin.tobytes() == p_model.tobytes()


@pytest.mark.parametrize(
    "loop",
    [smdp.run_smdp_episodes, intra_option.run_intra_option_episodes, intra_option.run_intra_option_model_episodes],
    ids=lambda f: f.py_func.__name__,
)
def test_the_episode_loops_compile_without_reference_counting(loop):
    # the speed of the loops (benchmarks/README.md): numba's reference counting took most of a step
    if not model._NO_REFCOUNT:
        pytest.skip("this numba has no _nrt option")
    assert loop.targetoptions["_nrt"] is False


# --------------------------------------------------------------------------- compiled == interpreted
_SCRIPT = """
import json, numpy as np
from hrl_teach.envs.grid import GridMaze
from hrl_teach.tabular.options import primitive_options, hallway_options
from hrl_teach.tabular.smdp import smdp_q_learning
from hrl_teach.tabular.intra_option import intra_option_q_learning, intra_option_model_learning
env = GridMaze.classic_four_rooms(max_episode_steps=None)
opts = primitive_options(env) + hallway_options(env)
a = smdp_q_learning(env, opts, 15, seed=4)
b = intra_option_q_learning(env, hallway_options(env), 2, seed=4, behaviour="random")
c = intra_option_q_learning(env, hallway_options(env), 3, seed=4, behaviour="options")
d = intra_option_model_learning(env, hallway_options(env), 1, seed=4)
print(json.dumps({"a": a.q.tolist(), "sa": a.steps.tolist(), "b": b.q.tolist(), "c": c.q.tolist(),
                  "sc": c.steps.tolist(), "d": d.reward.tolist()}))
"""


def test_jit_and_numba_disable_jit_agree():
    outs = []
    for flag in ("0", "1"):
        env = {**os.environ, "NUMBA_DISABLE_JIT": flag}
        run = subprocess.run([sys.executable, "-c", _SCRIPT], env=env, capture_output=True, text=True, check=True)
        outs.append(json.loads(run.stdout))
    jit, plain = outs
    assert jit["sa"] == plain["sa"] and jit["sc"] == plain["sc"]
    for key in ("a", "b", "c", "d"):
        np.testing.assert_allclose(np.array(jit[key]), np.array(plain[key]), rtol=1e-12, atol=1e-14)
