"""Tests of tabular Option-Critic (hrl_teach.tabular.option_critic) and AC-PG (hrl_teach.tabular.actor_critic).

Hand-computed fixtures for every update, an independent plain-Python Algorithm 1 the jitted
loop must match number for number, learning bounds that a broken learner fails, the ξ
regulariser's effect on option length, and determinism (seeds, JIT vs NUMBA_DISABLE_JIT).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from hrl_teach.envs.grid import GridMaze
from hrl_teach.tabular import actor_critic as actor_critic_module
from hrl_teach.tabular import model as model_module
from hrl_teach.tabular import option_critic as option_critic_module
from hrl_teach.tabular import td
from hrl_teach.tabular.actor_critic import actor_critic
from hrl_teach.tabular.model import grid_model, sample_start, sample_step
from hrl_teach.tabular.option_critic import (
    OPTION_CRITIC_PRESETS,
    OptionCriticConfig,
    bacon_code_dynamics,
    boltzmann_probs,
    choose_option,
    critic_update,
    init_params,
    intra_option_policy_update,
    option_critic,
    option_critic_config,
    option_value,
    q_omega_update,
    sigmoid,
    state_value,
    termination_update,
    utility_upon_arrival,
)

MAX, EXPECTED = 0, 1
EPS_GREEDY, SOFTMAX = 0, 1


@pytest.fixture(scope="module")
def model():
    return grid_model(GridMaze.classic_four_rooms(goal="east_hallway"))


def _sig(x: float) -> float:
    return 1.0 / (1.0 + math.exp(-x))


# =========================================================================== hand-computed updates
def test_option_value_and_utility_upon_arrival_by_hand():
    assert option_value(np.array([0.25, 0.75]), np.array([2.0, 4.0])) == pytest.approx(0.25 * 2 + 0.75 * 4)  # 3.5
    # U = (1 − β) Q_Ω(s′, ω) + β V_Ω(s′) = 0.75·1 + 0.25·3 = 1.5
    assert utility_upon_arrival(np.array([1.0, 3.0]), 0, 0.25, 3.0) == pytest.approx(1.5)
    assert utility_upon_arrival(np.array([1.0, 3.0]), 1, 1.0, 7.0) == pytest.approx(7.0)  # β = 1: only V counts


def test_state_value_choices_by_hand():
    q = np.array([1.0, 3.0, 2.0, 2.0])
    assert state_value(q, MAX, EPS_GREEDY, 0.1, 1.0) == 3.0
    # ε-greedy expectation: (1 − ε)·max + ε·mean = 0.9·3 + 0.1·2 = 2.9
    assert state_value(q, EXPECTED, EPS_GREEDY, 0.1, 1.0) == pytest.approx(2.9)
    assert state_value(q, EXPECTED, EPS_GREEDY, 0.0, 1.0) == pytest.approx(3.0)
    # softmax over options, τ = 1, two options [0, 1]: p = (1, e)/(1 + e), V = e/(1 + e)
    assert state_value(np.array([0.0, 1.0]), EXPECTED, SOFTMAX, 0.1, 1.0) == pytest.approx(math.e / (1 + math.e))


def test_critic_update_changes_one_entry_by_alpha_delta():
    q_u = np.zeros((3, 2, 4))
    q_u[2, 1, 3] = 0.5
    before = q_u.copy()
    delta = critic_update(q_u, 2, 1, 3, 1.0, 0.9, 2.0, 0.5)  # δ = 1 + 0.9·2 − 0.5 = 2.3
    assert delta == pytest.approx(2.3)
    assert q_u[2, 1, 3] == pytest.approx(0.5 + 0.5 * 2.3)
    changed = np.argwhere(q_u != before)
    assert changed.tolist() == [[2, 1, 3]]
    # terminal transition: discount 0, no bootstrap
    q_u = np.zeros((3, 2, 4))
    assert critic_update(q_u, 0, 0, 0, 1.0, 0.0, 100.0, 0.5) == pytest.approx(1.0)
    assert q_u[0, 0, 0] == pytest.approx(0.5)


def test_q_omega_update_by_hand():
    q_omega = np.zeros((2, 3))
    q_omega[1, 2] = 1.0
    delta = q_omega_update(q_omega, 1, 2, 0.0, 0.99, 2.0, 0.25)  # δ = 0.99·2 − 1 = 0.98
    assert delta == pytest.approx(0.98)
    assert q_omega[1, 2] == pytest.approx(1.0 + 0.25 * 0.98)
    assert np.count_nonzero(q_omega) == 1


def test_policy_gradient_on_two_action_softmax_by_hand():
    theta = np.zeros((2, 2, 2))
    pi = np.full((2, 2, 2), 0.5)
    # τ = 1: θ += α·signal·(1[a=b] − π_b) = 0.1·2·(+0.5, −0.5) = (+0.1, −0.1)
    intra_option_policy_update(theta[1, 0], pi[1, 0], 0, 2.0, 0.1, 1.0)
    np.testing.assert_allclose(theta[1, 0], [0.1, -0.1])
    np.testing.assert_allclose(pi[1, 0], [_sig(0.2), 1 - _sig(0.2)])  # softmax of (0.1, −0.1)
    assert np.count_nonzero(theta) == 2  # only row (s=1, ω=0) changed
    np.testing.assert_array_equal(pi[0], 0.5)
    np.testing.assert_array_equal(pi[1, 1], 0.5)
    # τ = 0.5: the exact gradient carries 1/τ: θ = ±0.1·2·0.5/0.5 = ±0.2, π(0) = σ((0.2 + 0.2)/0.5) = σ(0.8)
    theta = np.zeros(2)
    pi = np.full(2, 0.5)
    intra_option_policy_update(theta, pi, 0, 2.0, 0.1, 0.5)
    np.testing.assert_allclose(theta, [0.2, -0.2])
    assert pi[0] == pytest.approx(_sig(0.8))
    # a negative signal (baseline above Q_U) lowers the action's preference
    theta = np.zeros(2)
    pi = np.full(2, 0.5)
    intra_option_policy_update(theta, pi, 1, -1.0, 0.1, 1.0)
    np.testing.assert_allclose(theta, [0.05, -0.05])


def test_saturated_policy_does_not_move():
    theta = np.array([1000.0, 0.0])
    pi = boltzmann_probs(theta, 1e-3, np.empty(2))
    assert pi.tolist() == [1.0, 0.0]
    intra_option_policy_update(theta, pi, 0, 5.0, 0.25, 1e-3)
    assert theta.tolist() == [1000.0, 0.0]


def test_termination_gradient_with_xi_by_hand():
    vartheta = np.zeros((3, 2))
    # β = σ(0) = 1/2, ∂β/∂ϑ = 1/4; A = −0.4, ξ = 0.1: ϑ −= 0.5·0.25·(−0.3) → +0.0375
    beta = termination_update(vartheta, 2, 1, -0.4, 0.1, 0.5)
    assert vartheta[2, 1] == pytest.approx(0.0375)
    assert beta == pytest.approx(_sig(0.0375))
    assert np.count_nonzero(vartheta) == 1
    # the best option (A = 0) with ξ > 0 lowers its termination: options get longer
    vartheta = np.zeros((1, 1))
    termination_update(vartheta, 0, 0, 0.0, 0.2, 1.0)
    assert vartheta[0, 0] == pytest.approx(-0.05)
    # with ξ = 0 the best option's termination does not move
    vartheta = np.zeros((1, 1))
    termination_update(vartheta, 0, 0, 0.0, 0.0, 1.0)
    assert vartheta[0, 0] == 0.0


def test_sigmoid_limits():
    assert sigmoid(0.0) == 0.5
    assert sigmoid(-math.inf) == 0.0
    assert sigmoid(math.inf) == 1.0
    assert sigmoid(-800.0) == pytest.approx(0.0, abs=1e-300)
    assert sigmoid(3.0) == pytest.approx(_sig(3.0))


def test_choose_option_single_option_draws_nothing():
    rng = np.random.default_rng(5)
    state = rng.bit_generator.state
    assert choose_option(np.array([0.3]), EPS_GREEDY, 0.5, 1.0, rng) == 0
    assert rng.bit_generator.state == state
    # ε = 0: greedy
    assert choose_option(np.array([0.0, 2.0, 1.0]), EPS_GREEDY, 0.0, 1.0, rng) == 1


# =========================================================================== configuration
def test_presets_and_validation():
    paper = option_critic_config()
    assert paper == OptionCriticConfig()
    assert (paper.temperature, paper.baseline, paper.update_order) == (1e-3, False, "paper")
    code = option_critic_config("bacon_code")
    for key, value in OPTION_CRITIC_PRESETS["bacon_code"].items():
        assert getattr(code, key) == value
    # the code's gradient omits 1/τ: an effective step lr·τ
    assert code.settings().lr_intra == pytest.approx(0.25 * 1e-2)
    assert paper.settings().lr_intra == 0.25
    with pytest.raises(ValueError, match="unknown preset"):
        option_critic_config("nope")
    with pytest.raises(ValueError, match="unknown Option-Critic setting"):
        option_critic_config(lr=0.1)
    with pytest.raises(ValueError, match="v_omega must be one of"):
        OptionCriticConfig(v_omega="mean")
    with pytest.raises(ValueError, match="temperature"):
        OptionCriticConfig(temperature=0.0)
    with pytest.raises(ValueError, match="n_options"):
        OptionCriticConfig(n_options=0)


# ================================================================= the loop against a plain-Python Algorithm 1
def _softmax(prefs, tau):
    top = prefs[0]
    for x in prefs[1:]:
        top = max(top, x)
    e = [math.exp((x - top) / tau) for x in prefs]
    total = 0.0
    for x in e:
        total += x
    return np.array([x / total for x in e])


def _dot(p, q):
    total = 0.0
    for i in range(len(p)):
        total += p[i] * q[i]
    return total


def _sigmoid(x):
    if x >= 0:
        return 1.0 / (1.0 + math.exp(-x))
    z = math.exp(x)
    return z / (1.0 + z)


def reference_option_critic(model, cfg: OptionCriticConfig, n_episodes, rng):
    """Algorithm 1 (or the code's order) written out in plain Python, independently of the kernels.

    Environment sampling and the policy over options come from the library (tested elsewhere);
    every update is computed here.
    """
    n_s, n_a = model.direction_cdf.shape[:2]
    n_o = cfg.n_options
    tau, eps, gamma = cfg.temperature, cfg.epsilon, cfg.gamma
    lr_q, lr_term = cfg.lr_critic, cfg.lr_term
    lr_pi = cfg.lr_intra * (tau if cfg.intra_gradient == "code" else 1.0)
    choose_mode = 1 if cfg.policy_over_options == "softmax" else 0
    theta = np.zeros((n_s, n_o, n_a))
    vartheta = np.zeros((n_s, n_o))
    q_u = np.zeros((n_s, n_o, n_a))
    q_om = np.zeros((n_s, n_o))
    learned = cfg.q_omega == "learned"

    def pi(s, w):
        return _softmax(theta[s, w], tau)

    def refresh(s, w):
        if not learned:
            q_om[s, w] = _dot(pi(s, w), q_u[s, w])

    def v(s):
        top = max(q_om[s])
        if cfg.v_omega == "max":
            return top
        if choose_mode == 1:
            return _dot(_softmax(q_om[s], tau), q_om[s])
        total = 0.0
        for x in q_om[s]:
            total += x
        return (1 - eps) * top + eps * total / n_o

    def act(s, w):
        probs, u, acc = pi(s, w), rng.random(), 0.0
        for i in range(n_a):
            acc += probs[i]
            if u < acc:
                return i
        return n_a - 1

    def pg(s, w, a):
        signal = q_u[s, w, a] - (q_om[s, w] if cfg.baseline else 0.0)
        probs = pi(s, w)
        new = [theta[s, w, b] + lr_pi * signal / tau * ((1.0 if b == a else 0.0) - probs[b]) for b in range(n_a)]
        theta[s, w] = new
        refresh(s, w)

    def term(s, w):
        beta = _sigmoid(vartheta[s, w])
        vartheta[s, w] -= lr_term * beta * (1 - beta) * (q_om[s, w] - v(s) + cfg.xi)
        return _sigmoid(vartheta[s, w])

    steps = []
    for _ in range(n_episodes):
        s = int(sample_start(model, rng))
        w = int(choose_option(q_om[s], choose_mode, eps, tau, rng))
        a = act(s, w) if cfg.update_order == "code" else None
        t = 0
        while True:
            if cfg.update_order == "paper":
                a = act(s, w)
            s2, r, terminated, truncated = sample_step(model, s, a, t, rng)
            s2 = int(s2)
            t += 1
            disc = 0.0 if terminated else gamma
            beta = _sigmoid(vartheta[s2, w])
            if cfg.update_order == "paper":
                u = (1 - beta) * q_om[s2, w] + beta * v(s2)
                if learned:
                    q_om[s, w] += lr_q * (r + disc * u - q_om[s, w])
                q_u[s, w, a] += lr_q * (r + disc * u - q_u[s, w, a])
                refresh(s, w)
                pg(s, w, a)
                if not terminated:
                    beta = term(s2, w)
                if terminated or truncated:
                    break
                if beta > 0 and rng.random() < beta:
                    w = int(choose_option(q_om[s2], choose_mode, eps, tau, rng))
                s = s2
            else:
                w_old = w
                if not terminated:
                    if beta > 0 and rng.random() < beta:
                        w = int(choose_option(q_om[s2], choose_mode, eps, tau, rng))
                    a2 = act(s2, w)
                u = (1 - beta) * q_om[s2, w_old] + beta * v(s2)
                if learned:
                    q_om[s, w_old] += lr_q * (r + disc * u - q_om[s, w_old])
                    u = (1 - beta) * q_om[s2, w_old] + beta * v(s2)
                q_u[s, w_old, a] += lr_q * (r + disc * u - q_u[s, w_old, a])
                refresh(s, w_old)
                if terminated:
                    break
                pg(s2, w, a2)
                term(s2, w)
                if truncated:
                    break
                s, a = s2, a2
        steps.append(t)
    return np.array(steps), theta, vartheta, q_u, q_om


@pytest.mark.parametrize(
    "overrides",
    [
        {},
        {"baseline": True, "v_omega": "expected", "xi": 0.01, "temperature": 0.05},
        {"q_omega": "learned", "policy_over_options": "softmax", "temperature": 0.05},
        {"preset": "bacon_code"},
        {"preset": "bacon_code", "q_omega": "from_q_u", "v_omega": "expected", "policy_over_options": "epsilon_greedy"},
    ],
)
def test_jitted_loop_matches_plain_python_algorithm(model, overrides):
    short = model._replace(max_steps=150)  # short episodes keep the plain-Python reference quick
    overrides = dict(overrides)
    preset = overrides.pop("preset", "paper")
    cfg = option_critic_config(preset, n_options=3, **overrides)
    result = option_critic(short, 12, seed=7, preset=preset, n_options=3, **overrides)
    ref_steps, theta, vartheta, q_u, q_om = reference_option_critic(short, cfg, 12, np.random.default_rng(7))
    np.testing.assert_array_equal(result.steps, ref_steps)
    assert result.steps.sum() > 12 * 20  # something happened
    np.testing.assert_allclose(result.params.theta, theta, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(result.params.vartheta, vartheta, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(result.params.q_u, q_u, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(result.params.q_omega, q_om, rtol=1e-12, atol=1e-12)
    assert np.any(q_u != 0) and np.any(vartheta != 0)


def test_q_omega_stays_the_policy_average_of_q_u(model):
    result = option_critic(model, 50, seed=3)
    p = result.params
    np.testing.assert_allclose(p.q_omega, np.einsum("soa,soa->so", p.pi, p.q_u), rtol=1e-10, atol=1e-14)
    theta_probs = np.exp((p.theta - p.theta.max(-1, keepdims=True)) / 1e-3)
    np.testing.assert_allclose(p.pi, theta_probs / theta_probs.sum(-1, keepdims=True), atol=1e-12)


def test_actor_critic_is_option_critic_with_one_option_that_never_terminates(model):
    ac = actor_critic(model, 40, seed=11, baseline=True)
    params = init_params(model.direction_cdf.shape[0], 1, 4, vartheta=-math.inf)
    oc = option_critic(model, 40, n_options=1, seed=11, params=params, baseline=True)
    np.testing.assert_array_equal(ac.steps, oc.steps)
    np.testing.assert_array_equal(ac.q, oc.params.q_u)
    np.testing.assert_array_equal(ac.theta, oc.params.theta)
    assert oc.terminations.sum() == 0
    np.testing.assert_array_equal(oc.termination_probs, 0.0)


# =========================================================================== learning
def _late_mean(results, lo=900, hi=1000):
    return float(np.mean([r.steps[lo:hi].mean() for r in results]))


def test_option_critic_learns_the_four_rooms_and_broken_learners_fail(model):
    # A uniformly random policy (no learning) needs ~400 steps; the 1999 dynamics' optimum is ~15.
    # Measured with these seeds: the paper preset 65.7 in episodes 901–1000; with the termination
    # gradient's sign flipped 107.9, without a critic update 394.
    paper = [option_critic(model, 1000, seed=s) for s in range(6)]
    assert _late_mean(paper) < 85
    assert _late_mean(paper) < 0.25 * _late_mean([option_critic(model, 1000, seed=s, lr_critic=0.0) for s in range(6)])
    # Bacon et al.'s code on its own dynamics: near the shortest-path scale (optimum ≈ 8.4 steps).
    # Measured: 14.4; with the termination gradient's sign flipped 25.4; without the critic 460.
    code_model = bacon_code_dynamics(model)
    code = [option_critic(code_model, 1000, seed=s, preset="bacon_code") for s in range(6)]
    assert _late_mean(code) < 20
    broken = [option_critic(code_model, 1000, seed=s, preset="bacon_code", lr_critic=0.0) for s in range(6)]
    assert _late_mean(broken) > 100


def test_larger_xi_gives_longer_options(model):
    # mean option duration over episodes 501–1000, measured 1.64 (ξ = 0) vs 5–12 (ξ = 0.05) per seed
    lengths = {
        xi: np.array([option_critic(model, 1000, seed=s, xi=xi).option_lengths[500:].mean() for s in range(3)])
        for xi in (0.0, 0.05)
    }
    assert np.all(lengths[0.05] > 1.5 * lengths[0.0])
    assert lengths[0.0].max() < 2.5


def test_result_properties(model):
    result = option_critic(model, 30, seed=2, n_options=2)
    np.testing.assert_allclose(result.option_lengths, result.steps / (1 + result.terminations))
    assert result.termination_probs.shape == (model.direction_cdf.shape[0], 2)
    assert np.all((result.termination_probs > 0) & (result.termination_probs < 1))
    assert set(result.as_dict()) == {"steps", "returns", "terminations", "config"}
    np.testing.assert_array_equal(result.returns, (result.steps < 1000).astype(float))  # +1 iff the goal was reached


# =========================================================================== determinism
def test_same_seed_same_result_and_continuation(model):
    a = option_critic(model, 80, seed=4)
    b = option_critic(model, 80, seed=4)
    np.testing.assert_array_equal(a.steps, b.steps)
    for x, y in zip(a.params, b.params, strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a.steps, option_critic(model, 80, seed=5).steps)
    # 50 + 30 episodes with the same generator and tables equal 80 at once
    rng = np.random.default_rng(4)
    first = option_critic(model, 50, seed=rng)
    second = option_critic(model, 30, seed=rng, params=first.params)
    np.testing.assert_array_equal(np.concatenate([first.steps, second.steps]), a.steps)


_NO_JIT_SCRIPT = """
import json, numpy as np
from hrl_teach.envs.grid import GridMaze
from hrl_teach.tabular.model import grid_model
from hrl_teach.tabular.option_critic import option_critic, bacon_code_dynamics
from hrl_teach.tabular.actor_critic import actor_critic
m = grid_model(GridMaze.classic_four_rooms())._replace(max_steps=200)
out = {}
for name, mm, kw in [("paper", m, {}), ("code", bacon_code_dynamics(m), {"preset": "bacon_code", "xi": 0.01}),
                     ("expected", m, {"v_omega": "expected", "baseline": True})]:
    r = option_critic(mm, 6, seed=9, **kw)
    out[name] = [r.steps.tolist(), r.terminations.tolist(), [float(np.sum(x * np.arange(x.size).reshape(x.shape)))
                                                               for x in r.params]]
a = actor_critic(m, 6, seed=9)
out["ac"] = [a.steps.tolist(), float(np.sum(a.q))]
print(json.dumps(out))
"""


def test_jit_and_numba_disable_jit_agree():
    results = {}
    for flag in ("0", "1"):
        env = dict(os.environ, NUMBA_DISABLE_JIT=flag)
        proc = subprocess.run(
            [sys.executable, "-c", _NO_JIT_SCRIPT], check=True, env=env, timeout=300, capture_output=True, text=True
        )
        results[flag] = json.loads(proc.stdout.strip().splitlines()[-1])
    assert results["0"] == results["1"]
    assert sum(results["0"]["paper"][0]) > 6 * 20


@pytest.mark.parametrize(
    "loop",
    [
        option_critic_module._episodes_paper_order,
        option_critic_module._episodes_code_order,
        actor_critic_module.run_actor_critic_episodes,
        td.run_td_episodes,
    ],
    ids=lambda f: f.py_func.__name__,
)
def test_the_episode_loops_compile_without_reference_counting(loop):
    # the speed of the loops (benchmarks/README.md): numba's reference counting took most of a step
    if not model_module._NO_REFCOUNT:
        pytest.skip("this numba has no _nrt option")
    assert loop.targetoptions["_nrt"] is False
