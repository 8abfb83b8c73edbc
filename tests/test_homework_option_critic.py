"""The exercises of notebook 04 (tabular Option-Critic): each check accepts the reference and correct solutions
written differently, names each known mistake with its own message, and the references, called in the order of
Algorithm 1, are the library's algorithm."""

from __future__ import annotations

import numpy as np
import pytest
from homework_helpers import assert_registered, case_tags, cases_twice

from hrl_teach import homework as hw
from hrl_teach.envs.grid import GridMaze
from hrl_teach.homework.exercises import option_critic as ex
from hrl_teach.tabular import option_critic as oc
from hrl_teach.tabular.model import grid_model, sample_start, sample_step

NAMES = ["utility_upon_arrival", "critic_update", "termination_update", "intra_option_policy_update"]


def test_registered_with_checkers_and_the_notebook():
    assert_registered(NAMES, ex, "notebooks/04_tabular_option_critic.ipynb")


def test_the_optional_exercise_is_the_library_function_itself():
    assert hw.reference("utility_upon_arrival") is oc.utility_upon_arrival


def test_the_diagnostics_asked_for_are_there():
    names = {n: {d.name for d in hw.get_exercise(n).diagnostics} for n in NAMES}
    assert {"q_omega_only", "v_omega_only", "bootstrapped_terminal", "u_at_s_tm1", "updated_s_t"} <= names[
        "critic_update"
    ]
    assert {"wrong_sign", "at_s_tm1", "no_xi", "no_sigmoid_derivative"} <= names["termination_update"]
    assert {"no_temperature", "pi_at_taken_action", "q_omega_signal", "baseline"} <= names["intra_option_policy_update"]
    at_s = next(d for d in hw.get_exercise("termination_update").diagnostics if d.name == "at_s_tm1")
    assert "Weitkamp" in at_s.message  # the published deep code that takes the step at s is named
    baseline = next(d for d in hw.get_exercise("intra_option_policy_update").diagnostics if d.name == "baseline")
    assert "'paper'" in baseline.message and "'bacon_code'" in baseline.message


@pytest.mark.parametrize("name", NAMES)
def test_cases_are_tiny_deterministic_and_include_the_edge_cases(name):
    for case in cases_twice(name):
        tables = [v for v in case.kwargs.values() if isinstance(v, np.ndarray) and v.ndim >= 2]
        assert all(t.shape[0] <= 5 and t.shape[1] <= 3 for t in tables), (name, case.label)
    tags = case_tags(name)
    wanted = {
        "utility_upon_arrival": {"β = 0", "β = 1", "greedy option"},
        "critic_update": {"terminal", "self-loop", "β = 0", "β = 1", "greedy option"},
        "termination_update": {"self-loop", "greedy option", "no change"},
        "intra_option_policy_update": {"τ = 1", "τ = 0.001", "zero signal"},
    }[name]
    assert wanted <= tags, (name, tags)


def test_policy_cases_hold_consistent_tables():
    """pi is softmax(θ/τ) in every case, as in the library's params."""
    exercise = hw.get_exercise("intra_option_policy_update")
    for case in exercise.make_cases(np.random.default_rng(exercise.seed)):
        theta, pi, tau = case.kwargs["theta"], case.kwargs["pi"], case.kwargs["temperature"]
        z = np.exp((theta - theta.max(axis=2, keepdims=True)) / tau)
        np.testing.assert_allclose(pi, z / z.sum(axis=2, keepdims=True), rtol=1e-12)


# =========================================================================== the references, by hand
def test_critic_reference_by_hand():
    q_u = np.zeros((3, 2, 2))
    q_u[0, 1, 0] = 0.2
    q_omega = np.array([[0.0, 0.0], [0.0, 0.0], [0.4, 1.0]])
    beta = np.full((3, 2), 0.5)
    beta[2, 0] = 0.25
    delta = hw.reference("critic_update")(q_u, q_omega, beta, 0, 0, 1, 0.5, 0.9, False, 2, 0.5)
    u = 0.75 * 0.4 + 0.25 * 1.0  # (1 − β) Q_Ω(s′, ω) + β max Q_Ω(s′, ·)
    assert delta == pytest.approx(0.5 + 0.9 * u)
    assert q_u[0, 0, 1] == pytest.approx(0.5 * delta)
    assert np.count_nonzero(q_u) == 2  # only Q_U(s, ω, a) changed (and the untouched 0.2)
    terminal = hw.reference("critic_update")(q_u.copy(), q_omega, beta, 0, 1, 0, 1.0, 0.9, True, 2, 0.5)
    assert terminal == pytest.approx(1.0 - 0.2)


def test_termination_reference_by_hand():
    vartheta = np.zeros((2, 2))
    q_omega = np.array([[5.0, -5.0], [0.2, 1.0]])
    new_beta = hw.reference("termination_update")(vartheta, q_omega, 0, 0, 1, 0.1, 0.5)
    step = -0.5 * 0.25 * (0.2 - 1.0 + 0.1)  # −α σ′(0) (A + ξ), σ′(0) = 1/4
    assert vartheta[1, 0] == pytest.approx(step)
    assert new_beta == pytest.approx(1 / (1 + np.exp(-step)))
    assert np.count_nonzero(vartheta) == 1


def test_policy_reference_by_hand():
    theta = np.zeros((1, 1, 3))
    pi = np.full((1, 1, 3), 1 / 3)
    q_u = np.array([[[0.0, 0.6, 0.0]]])
    row = hw.reference("intra_option_policy_update")(theta, pi, q_u, 0, 0, 1, 0.5, 2.0)
    expected_theta = 0.5 * 0.6 * (np.array([0.0, 1.0, 0.0]) - 1 / 3) / 2.0
    np.testing.assert_allclose(theta[0, 0], expected_theta)
    z = np.exp(expected_theta / 2.0)
    np.testing.assert_allclose(row, z / z.sum())
    np.testing.assert_allclose(pi[0, 0], row)


# =========================================================================== the references are Algorithm 1
def _algorithm_1(model, n_episodes, config, seed, critic, termination, policy):
    """Algorithm 1 from the three exercise functions, drawing random numbers as the library's loop (notebook 04)."""
    rng = np.random.default_rng(seed)
    n_states, n_actions = model.direction_cdf.shape[:2]
    params = oc.init_params(n_states, config.n_options, n_actions)
    theta, vartheta, q_u, q_omega, pi = params
    beta = 1.0 / (1.0 + np.exp(-vartheta))
    steps = np.zeros(n_episodes, dtype=np.int64)
    for episode in range(n_episodes):
        s = sample_start(model, rng)
        w = oc.choose_option(q_omega[s], 0, config.epsilon, config.temperature, rng)
        t = 0
        while True:
            a = oc.sample_from_probs(pi[s, w], rng)
            s_next, r, terminated, truncated = sample_step(model, s, a, t, rng)
            t += 1
            critic(q_u, q_omega, beta, s, w, a, r, config.gamma, terminated, s_next, config.lr_critic)
            q_omega[s, w] = oc.option_value(pi[s, w], q_u[s, w])
            policy(theta, pi, q_u, s, w, a, config.lr_intra, config.temperature)
            q_omega[s, w] = oc.option_value(pi[s, w], q_u[s, w])
            if not terminated:
                beta[s_next, w] = termination(vartheta, q_omega, s, w, s_next, config.xi, config.lr_term)
            if terminated or truncated:
                break
            if beta[s_next, w] > 0.0 and rng.random() < beta[s_next, w]:
                w = oc.choose_option(q_omega[s_next], 0, config.epsilon, config.temperature, rng)
            s = s_next
        steps[episode] = t
    return params, steps


@pytest.mark.parametrize("xi", [0.0, 0.05])
def test_the_references_in_algorithm_1_order_replay_the_library_bit_for_bit(xi):
    model = grid_model(GridMaze.classic_four_rooms(max_episode_steps=200))
    config = oc.option_critic_config("paper", n_options=3, xi=xi)
    pieces = [hw.reference(n) for n in ("critic_update", "termination_update", "intra_option_policy_update")]
    params, steps = _algorithm_1(model, 8, config, 5, *pieces)
    library = oc.option_critic(model, 8, n_options=3, xi=xi, seed=5)
    np.testing.assert_array_equal(steps, library.steps)
    for mine, theirs in zip(params, library.params, strict=True):
        np.testing.assert_array_equal(mine, theirs)


# =========================================================================== as students write them
def critic_update_loops(q_u, q_omega, beta, s_tm1, w_tm1, a_tm1, r_t, gamma, terminated, s_t, alpha):
    v = max(q_omega[s_t, o] for o in range(q_omega.shape[1]))
    u = (1 - beta[s_t, w_tm1]) * q_omega[s_t, w_tm1] + beta[s_t, w_tm1] * v
    target = r_t if terminated else r_t + gamma * u
    delta = target - q_u[s_tm1, w_tm1, a_tm1]
    q_u[s_tm1, w_tm1, a_tm1] = q_u[s_tm1, w_tm1, a_tm1] + alpha * delta
    return delta


def termination_update_numpy(vartheta, q_omega, s_tm1, w_tm1, s_t, xi, alpha):
    b = 1 / (1 + np.exp(-vartheta[s_t, w_tm1]))
    vartheta[s_t, w_tm1] -= alpha * b * (1 - b) * (q_omega[s_t, w_tm1] - np.max(q_omega[s_t]) + xi)
    return 1 / (1 + np.exp(-vartheta[s_t, w_tm1]))


def intra_option_policy_update_numpy(theta, pi, q_u, s_tm1, w_tm1, a_tm1, alpha, temperature):
    grad = -pi[s_tm1, w_tm1].copy()
    grad[a_tm1] += 1.0
    theta[s_tm1, w_tm1] += alpha * q_u[s_tm1, w_tm1, a_tm1] * grad / temperature
    h = theta[s_tm1, w_tm1] / temperature
    e = np.exp(h - h.max())
    pi[s_tm1, w_tm1] = e / e.sum()
    return pi[s_tm1, w_tm1]


def test_correct_solutions_written_differently_pass():
    assert hw.check(critic_update_loops, "critic_update").passed
    assert hw.check(termination_update_numpy, "termination_update").passed
    assert hw.check(intra_option_policy_update_numpy, "intra_option_policy_update").passed


def test_student_pieces_replay_the_library_too():
    """Pieces written differently (loops, NumPy) in Algorithm 1's order give the library's run: the same episode
    lengths, and parameters equal up to rounding (a loop adds in another order than NumPy)."""
    model = grid_model(GridMaze.classic_four_rooms(max_episode_steps=200))
    config = oc.option_critic_config("paper", n_options=3, xi=0.05)
    pieces = (critic_update_loops, termination_update_numpy, intra_option_policy_update_numpy)
    params, steps = _algorithm_1(model, 8, config, 5, *pieces)
    library = oc.option_critic(model, 8, n_options=3, xi=0.05, seed=5)
    np.testing.assert_array_equal(steps, library.steps)
    for mine, theirs in zip(params, library.params, strict=True):
        np.testing.assert_allclose(mine, theirs, rtol=0, atol=1e-12)


def test_termination_at_s_written_naturally():
    def termination_update(vartheta, q_omega, s_tm1, w_tm1, s_t, xi, alpha):
        b = 1 / (1 + np.exp(-vartheta[s_tm1, w_tm1]))  # the deep code's choice: the state of the action
        vartheta[s_tm1, w_tm1] -= alpha * b * (1 - b) * (q_omega[s_tm1, w_tm1] - q_omega[s_tm1].max() + xi)
        return 1 / (1 + np.exp(-vartheta[s_tm1, w_tm1]))

    result = hw.check(termination_update)
    assert result.diagnostic == "at_s_tm1"
    assert result.message.startswith("Took the termination step at s instead of s′.")


def test_critic_that_ignores_terminated():
    def critic_update(q_u, q_omega, beta, s_tm1, w_tm1, a_tm1, r_t, gamma, terminated, s_t, alpha):
        b = beta[s_t, w_tm1]
        u = (1 - b) * q_omega[s_t, w_tm1] + b * q_omega[s_t].max()
        delta = r_t + gamma * u - q_u[s_tm1, w_tm1, a_tm1]
        q_u[s_tm1, w_tm1, a_tm1] += alpha * delta
        return delta

    result = hw.check(critic_update)
    assert result.diagnostic == "bootstrapped_terminal"
    assert result.message.startswith("Bootstrapped from a terminal state.")


def test_softmax_without_the_max_overflows_on_the_papers_temperature():
    def intra_option_policy_update(theta, pi, q_u, s_tm1, w_tm1, a_tm1, alpha, temperature):
        grad = -pi[s_tm1, w_tm1]
        grad[a_tm1] += 1.0
        theta[s_tm1, w_tm1] += alpha * q_u[s_tm1, w_tm1, a_tm1] * grad / temperature
        e = np.exp(theta[s_tm1, w_tm1] / temperature)  # overflows at τ = 0.001
        pi[s_tm1, w_tm1] = e / e.sum()
        return pi[s_tm1, w_tm1]

    with np.errstate(over="ignore", invalid="ignore"):
        result = hw.check(intra_option_policy_update)
    assert result.status == "failed" and result.diagnostic is None
    assert "exactly the τ = 0.001 cases" in result.message and "subtract max θ first" in result.message


def test_a_critic_that_changes_beta_is_told_so():
    def critic_update(q_u, q_omega, beta, s_tm1, w_tm1, a_tm1, r_t, gamma, terminated, s_t, alpha):
        beta[s_t] = np.clip(beta[s_t], 0, 1)  # harmless-looking, but writes into an input
        beta[s_t, w_tm1] += 0.0 if terminated else 1e-3
        return critic_update_loops(q_u, q_omega, beta, s_tm1, w_tm1, a_tm1, r_t, gamma, terminated, s_t, alpha)

    result = hw.check(critic_update)
    assert not result.passed and "you changed `beta`" in result.message


def _max_from_zero(row):
    best = 0.0
    for x in row:
        best = max(best, x)
    return best


def test_a_max_started_at_zero_is_named_on_costs():
    def critic_update(q_u, q_omega, beta, s_tm1, w_tm1, a_tm1, r_t, gamma, terminated, s_t, alpha):
        b = beta[s_t, w_tm1]
        u = (1 - b) * q_omega[s_t, w_tm1] + b * _max_from_zero(q_omega[s_t])
        delta = r_t + (0.0 if terminated else gamma) * u - q_u[s_tm1, w_tm1, a_tm1]
        q_u[s_tm1, w_tm1, a_tm1] += alpha * delta
        return delta

    def termination_update(vartheta, q_omega, s_tm1, w_tm1, s_t, xi, alpha):
        beta = 1 / (1 + np.exp(-vartheta[s_t, w_tm1]))
        advantage = q_omega[s_t, w_tm1] - _max_from_zero(q_omega[s_t])
        vartheta[s_t, w_tm1] -= alpha * beta * (1 - beta) * (advantage + xi)
        return 1 / (1 + np.exp(-vartheta[s_t, w_tm1]))

    for fn in (critic_update, termination_update):
        result = hw.check(fn)
        assert result.diagnostic == "max_from_zero" and result.summary == "Started the maximum at 0.", fn.__name__
        assert "all costs" in case_tags(fn.__name__)
