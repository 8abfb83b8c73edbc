"""The exercises of notebooks 02 and 03 (option models, SMDP and intra-option updates): each check accepts the
reference and correct solutions written differently, and names each known mistake with its own message."""

from __future__ import annotations

import numpy as np
import pytest
from homework_helpers import assert_registered, case_tags, cases_twice

from hrl_teach import homework as hw
from hrl_teach.envs.grid import GridMaze
from hrl_teach.homework.exercises import options as ex
from hrl_teach.tabular import intra_option, smdp
from hrl_teach.tabular.options import hallway_options, option_arrays, option_model

NAMES = ["option_model", "smdp_q_update", "intra_option_q_update", "intra_option_model_update"]


def test_registered_with_checkers_and_notebooks():
    assert_registered(NAMES, ex)


@pytest.mark.parametrize("name", NAMES)
def test_cases_are_tiny_deterministic_and_include_the_edge_cases(name):
    first = cases_twice(name)
    tags = case_tags(name)
    assert tags & {"terminal", "goal"}, f"{name} has no terminal case"
    for case in first:
        kw = case.kwargs
        n_states = kw["P"].shape[0] if "P" in kw else kw["q"].shape[0] if "q" in kw else kw["r_model"].shape[1]
        assert 3 <= n_states <= 6, (name, case.label)


# =========================================================================== the references are the library's
def test_option_model_reference_is_the_library_on_a_hallway_option():
    env = GridMaze.classic_four_rooms()
    option = hallway_options(env)[2]
    r, p = hw.reference("option_model")(env.P, env.R, 0.9, option.policy, option.termination)
    r_lib, p_lib = option_model(env.P, env.R, 0.9, option)
    np.testing.assert_array_equal(r, r_lib)
    np.testing.assert_array_equal(p, p_lib)


def test_smdp_reference_discounts_like_the_library():
    q = np.arange(12.0).reshape(3, 4) / 10
    lib = q.copy()
    available = np.array([True, False, True, False])
    rewards = np.array([0.5, -1.0, 2.0])
    delta = hw.reference("smdp_q_update")(q, 0, 1, rewards, 0.9, False, 2, available, 0.5)
    r = 0.5 - 0.9 + 0.81 * 2.0
    assert delta == pytest.approx(smdp.smdp_q_learning_update(lib, 0, 1, r, 0.9**3, 2, available, 0.5))
    np.testing.assert_allclose(q, lib)
    assert delta == pytest.approx(r + 0.729 * 1.0 - 0.1)  # max over the available options 0 and 2 of q[2] is 1.0


def test_intra_option_reference_is_the_library_on_the_hallway_options():
    env = GridMaze.classic_four_rooms()
    arrays = option_arrays(hallway_options(env))
    rng = np.random.default_rng(1)
    q = rng.normal(size=(env.n_states, 8))
    lib = q.copy()
    s, s_next = env.state_of(2, 2), env.state_of(2, 3)
    masks = (arrays.initiation, arrays.action, arrays.termination)
    n = hw.reference("intra_option_q_update")(q, s, -1, 0, 0.0, 0.9, s_next, *masks, 0.5)
    n_lib = intra_option.intra_option_q_update(lib, s, 0, 0.0, 0.9, s_next, *masks, 0.5)
    assert n == n_lib >= 1
    np.testing.assert_array_equal(q, lib)


# =========================================================================== solutions as students write them
def option_model_matrices(P, R, gamma, policy, termination):
    n = P.shape[0]
    P_pi = np.einsum("sa,sat->st", policy, P)
    r_pi = (policy * R).sum(axis=1)
    system = np.eye(n) - gamma * P_pi @ np.diag(1 - termination)
    return np.linalg.solve(system, r_pi), np.linalg.solve(system, gamma * P_pi @ np.diag(termination))


def option_model_iterated(P, R, gamma, policy, termination):
    P_pi = np.einsum("sa,sat->st", policy, P)
    r_pi = (policy * R).sum(axis=1)
    r, p = np.zeros(P.shape[0]), np.zeros(P.shape[:1] * 2)
    for _ in range(3000):
        r = r_pi + gamma * P_pi @ ((1 - termination) * r)
        p = gamma * P_pi @ (np.diag(termination) + (1 - termination)[:, None] * p)
    return r, p


def smdp_q_update_loops(q, s_tm1, o_tm1, rewards, gamma, terminated, s_t, available_t, alpha):
    r = 0.0
    for i, reward in enumerate(rewards):
        r += gamma**i * reward
    best = max((q[s_t, o] for o in range(q.shape[1]) if available_t[o]), default=0.0)
    target = r if terminated else r + gamma ** len(rewards) * best
    delta = target - q[s_tm1, o_tm1]
    q[s_tm1, o_tm1] += alpha * delta
    return delta


def intra_option_q_update_vectorised(
    q, s_tm1, o_tm1, a_tm1, r_t, discount_t, s_t, initiation, action, termination, alpha
):
    consistent = np.flatnonzero(action[:, s_tm1] == a_tm1)
    best = q[s_t][initiation[:, s_t]].max() if initiation[:, s_t].any() else 0.0
    beta = termination[consistent, s_t]
    u = (1 - beta) * q[s_t, consistent] + beta * best
    q[s_tm1, consistent] += alpha * (r_t + discount_t * u - q[s_tm1, consistent])
    return len(consistent)


def intra_option_model_update_loops(r_model, p_model, s_tm1, a_tm1, r_t, gamma, s_t, action, termination, alpha):
    n = 0
    for o in range(r_model.shape[0]):
        if action[o, s_tm1] != a_tm1:
            continue
        beta = termination[o, s_t]
        r_target = r_t + gamma * (1 - beta) * r_model[o, s_t]
        p_target = gamma * (1 - beta) * p_model[o, s_t]
        p_target[s_t] += gamma * beta
        r_model[o, s_tm1] += alpha * (r_target - r_model[o, s_tm1])
        p_model[o, s_tm1] += alpha * (p_target - p_model[o, s_tm1])
        n += 1
    return n


@pytest.mark.parametrize(
    "fn",
    [
        option_model_matrices,
        option_model_iterated,
        smdp_q_update_loops,
        intra_option_q_update_vectorised,
        intra_option_model_update_loops,
    ],
)
def test_correct_solutions_written_differently_pass(fn):
    name = fn.__name__.rsplit("_", 1)[0]
    assert hw.check(fn, name).passed, repr(hw.check(fn, name))


def test_row_scaled_continuation_is_named():
    """diag(1 − β) @ P_π instead of P_π @ diag(1 − β): β of the state the step leaves."""

    def option_model(P, R, gamma, policy, termination):
        P_pi = np.einsum("sa,sat->st", policy, P)
        system = np.eye(P.shape[0]) - gamma * np.diag(1 - termination) @ P_pi
        r = np.linalg.solve(system, (policy * R).sum(axis=1))
        return r, np.linalg.solve(system, gamma * np.diag(termination) @ P_pi)

    result = hw.check(option_model)
    assert result.diagnostic == "beta_of_departure_state"
    assert result.message.startswith("Used β of the state the step starts from.")


def test_probability_of_stopping_without_discount_is_named():
    def option_model(P, R, gamma, policy, termination):
        P_pi = np.einsum("sa,sat->st", policy, P)
        n = P.shape[0]
        r = np.linalg.solve(np.eye(n) - gamma * P_pi * (1 - termination), (policy * R).sum(axis=1))
        return r, np.linalg.solve(np.eye(n) - P_pi * (1 - termination), P_pi * termination)

    assert hw.check(option_model).message.startswith("Forgot the discount inside p^o.")


def test_smdp_update_with_one_step_discount_is_named():
    def smdp_q_update(q, s_tm1, o_tm1, rewards, gamma, terminated, s_t, available_t, alpha):
        r = sum(gamma**i * x for i, x in enumerate(rewards))
        target = r + (0.0 if terminated else gamma * q[s_t][available_t].max())
        delta = target - q[s_tm1, o_tm1]
        q[s_tm1, o_tm1] += alpha * delta
        return delta

    result = hw.check(smdp_q_update)
    assert result.diagnostic == "gamma_not_gamma_k" and result.message.startswith("Used γ instead of γ^k.")


def test_smdp_update_with_max_over_the_whole_row_is_named():
    def smdp_q_update(q, s_tm1, o_tm1, rewards, gamma, terminated, s_t, available_t, alpha):
        r = sum(gamma**i * x for i, x in enumerate(rewards))
        target = r if terminated else r + gamma ** len(rewards) * np.max(q[s_t])
        delta = target - q[s_tm1, o_tm1]
        q[s_tm1, o_tm1] += alpha * delta
        return delta

    assert hw.check(smdp_q_update).diagnostic == "max_over_all_options"


def test_intra_option_update_in_one_loop_fails_only_on_the_self_loop():
    def intra_option_q_update(q, s_tm1, o_tm1, a_tm1, r_t, discount_t, s_t, initiation, action, termination, alpha):
        n = 0
        for o in range(q.shape[1]):
            if action[o, s_tm1] == a_tm1:
                beta = termination[o, s_t]
                u = (1 - beta) * q[s_t, o] + beta * q[s_t][initiation[:, s_t]].max()
                q[s_tm1, o] += alpha * (r_t + discount_t * u - q[s_tm1, o])
                n += 1
        return n

    result = hw.check(intra_option_q_update)
    assert result.diagnostic == "targets_after_updates"
    assert result.details["n_failed"] == 1 and result.details["case"].startswith("a self-loop")


def test_intra_option_update_of_the_running_option_only_is_named():
    def intra_option_q_update(q, s_tm1, o_tm1, a_tm1, r_t, discount_t, s_t, initiation, action, termination, alpha):
        if o_tm1 < 0:
            return 0
        beta = termination[o_tm1, s_t]
        u = (1 - beta) * q[s_t, o_tm1] + beta * q[s_t][initiation[:, s_t]].max()
        q[s_tm1, o_tm1] += alpha * (r_t + discount_t * u - q[s_tm1, o_tm1])
        return 1

    result = hw.check(intra_option_q_update)
    assert result.message.startswith("Updated only the option being executed.")


def test_stubs_are_not_implemented_yet():
    def smdp_q_update(q, s_tm1, o_tm1, rewards, gamma, terminated, s_t, available_t, alpha):
        raise NotImplementedError

    result = hw.check(smdp_q_update)
    assert result.status == "not_implemented" and result.yours_or_reference() is ex.smdp_q_update


# =========================================================================== cases where shortcuts go wrong
def _smdp_with_best(best_of):
    """An SMDP update, correct but for how the best available option's value is found."""

    def smdp_q_update(q, s_tm1, o_tm1, rewards, gamma, terminated, s_t, available_t, alpha):
        r = sum(gamma**i * x for i, x in enumerate(rewards))
        target = r if terminated else r + gamma ** len(rewards) * best_of(q[s_t], available_t)
        delta = target - q[s_tm1, o_tm1]
        q[s_tm1, o_tm1] += alpha * delta
        return delta

    return smdp_q_update


def _best_from_zero(row, available):
    best = 0.0
    for o in range(row.shape[0]):
        if available[o] and row[o] > best:
            best = row[o]
    return best


def test_smdp_max_started_at_zero_or_masked_with_zero_is_named_on_costs():
    result = hw.check(_smdp_with_best(_best_from_zero), "smdp_q_update")
    assert result.diagnostic == "max_from_zero" and result.summary == "Started the maximum at 0."
    masked = hw.check(_smdp_with_best(lambda row, available: np.where(available, row, 0.0).max()), "smdp_q_update")
    assert masked.diagnostic == "unavailable_as_zero" and "-np.inf" in masked.message
    inf_mask = _smdp_with_best(lambda row, available: np.where(available, row, -np.inf).max() if available.any() else 0)
    assert hw.check(inf_mask, "smdp_q_update").passed  # masking with −∞ is right
    assert "all costs" in case_tags("smdp_q_update")


def test_smdp_discount_one_power_short_is_named():
    def smdp_q_update(q, s_tm1, o_tm1, rewards, gamma, terminated, s_t, available_t, alpha):
        r, discount = 0.0, 1.0
        for i, x in enumerate(rewards):  # γ^k counted alongside the rewards: one power short at the end
            discount = gamma**i
            r += discount * x
        target = r if terminated else r + discount * q[s_t][available_t].max()
        delta = target - q[s_tm1, o_tm1]
        q[s_tm1, o_tm1] += alpha * delta
        return delta

    result = hw.check(smdp_q_update)
    assert result.diagnostic == "gamma_k_minus_1" and result.summary == "Used γ^(k−1) instead of γ^k."


def _intra_with_best(best_of):
    def intra_option_q_update(q, s_tm1, o_tm1, a_tm1, r_t, discount_t, s_t, initiation, action, termination, alpha):
        consistent = np.flatnonzero(action[:, s_tm1] == a_tm1)
        best = best_of(q[s_t], initiation[:, s_t])
        beta = termination[consistent, s_t]
        u = (1 - beta) * q[s_t, consistent] + beta * best
        q[s_tm1, consistent] += alpha * (r_t + discount_t * u - q[s_tm1, consistent])
        return len(consistent)

    return intra_option_q_update


def test_intra_option_max_started_at_zero_or_masked_with_zero_is_named_on_costs():
    result = hw.check(_intra_with_best(_best_from_zero), "intra_option_q_update")
    assert result.diagnostic == "max_from_zero" and "every reward is a cost" in result.message
    masked = _intra_with_best(lambda row, available: np.where(available, row, 0.0).max())
    assert hw.check(masked, "intra_option_q_update").diagnostic == "unavailable_as_zero"
    assert "all costs" in case_tags("intra_option_q_update")


def test_option_model_cut_after_a_fixed_number_of_steps_fails_on_the_long_option():
    def option_model(P, R, gamma, policy, termination):
        P_pi = np.einsum("sa,sat->st", policy, P)
        r_pi = (policy * R).sum(axis=1)
        r, p = np.zeros(P.shape[0]), np.zeros(P.shape[:1] * 2)
        for _ in range(100):  # enough for short options, not for one that runs ~50 steps at γ = 0.995
            r = r_pi + gamma * P_pi @ ((1 - termination) * r)
            p = gamma * P_pi @ (np.diag(termination) + (1 - termination)[:, None] * p)
        return r, p

    result = hw.check(option_model)
    assert not result.passed and result.details["n_failed"] == 1
    assert "exactly the long horizon cases" in result.message and "np.linalg.solve" in result.message
    assert hw.check(option_model_iterated, "option_model").passed  # iterated long enough, it is right
