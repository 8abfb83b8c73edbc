"""The exercises of notebook 06 (function approximation): each check passes the reference and correct solutions written
differently, rejects every known-wrong version with its own message (for the DQN loss, gradient mistakes too), and the
references compute what their equations say."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from hrl_teach import homework as hw
from hrl_teach.homework.exercises import function_approximation as ex

NAMES = ["linear_epsilon_greedy", "semi_gradient_q_update", "dqn_loss"]


def _variants():
    return [(name, d.name) for name in NAMES for d in hw.get_exercise(name).diagnostics]


# =========================================================================== the registry
def test_registered_with_checkers_and_the_notebook():
    for name in NAMES:
        exercise = hw.get_exercise(name)
        assert exercise.notebook == "notebooks/06_function_approximation.ipynb"
        assert len(exercise.diagnostics) >= 6, name
        assert getattr(hw, f"check_{name}")(hw.reference(name)).passed
        assert getattr(ex, f"check_{name}")(hw.reference(name)).passed
        assert hw.reference(name).__name__ == name  # the notebook's `hw.check(fn)` finds it by its name


@pytest.mark.parametrize("name", NAMES)
def test_reference_passes(name):
    result = hw.check(hw.reference(name), name)
    assert result.passed and result.message.startswith("passed all"), repr(result)


@pytest.mark.parametrize(("name", "diagnostic"), _variants())
def test_each_wrong_version_is_rejected_with_its_own_message(name, diagnostic):
    diag = next(d for d in hw.get_exercise(name).diagnostics if d.name == diagnostic)
    result = hw.check(diag.variant, name)
    assert not result.passed and result.status == "failed"
    assert result.diagnostic == diagnostic, (result.diagnostic, result.message)
    assert result.message == diag.message


def test_the_wrong_versions_asked_for_are_there():
    names = {n: {d.name for d in hw.get_exercise(n).diagnostics} for n in NAMES}
    assert {"never_explores", "ties_first", "explores_non_greedy_only", "largest_weight"} <= names[
        "linear_epsilon_greedy"
    ]
    assert {"residual_gradient", "no_features", "updates_every_action", "no_discount", "same_action_next"} <= names[
        "semi_gradient_q_update"
    ]
    assert {"target_not_detached", "bootstrapped_terminal", "same_action_next", "max_for_prediction"} <= names[
        "dqn_loss"
    ]


@pytest.mark.parametrize("name", NAMES)
def test_cases_are_deterministic_small_and_cover_the_edge_cases(name):
    exercise = hw.get_exercise(name)
    first = exercise.make_cases(np.random.default_rng(exercise.seed))
    again = exercise.make_cases(np.random.default_rng(exercise.seed))
    for a, b in zip(first, again, strict=True):
        assert a.label == b.label
        for key, value in a.kwargs.items():
            if isinstance(value, torch.Tensor):
                assert torch.equal(value, b.kwargs[key]) and value.shape[0] <= 6, (name, key)
            elif isinstance(value, np.ndarray):
                assert np.array_equal(value, b.kwargs[key]) and value.size <= 90, (name, key)
            else:
                assert value == b.kwargs[key]
    tags = set().union(*(c.tags for c in first))
    wanted = {
        "linear_epsilon_greedy": {"ties", "ε = 0", "ε = 1", "φ = 0", "F = 1", "A = 1"},
        "semi_gradient_q_update": {"costs", "terminal", "truncated", "blocked", "φ′ = 0", "greedy next", "w = 0"},
        "dqn_loss": {"costs", "terminal", "truncated", "ties", "greedy next", "B = 1"},
    }[name]
    assert wanted <= tags, (name, tags)


def test_semi_gradient_cases_include_all_costs_with_gamma_near_one():
    """The issue's hard kind: no reward but costs, no terminal state, γ near 1 (values near −1/(1 − γ))."""
    exercise = hw.get_exercise("semi_gradient_q_update")
    cases = exercise.make_cases(np.random.default_rng(exercise.seed))
    hard = [c for c in cases if c.kwargs["r_t"] < 0 and c.kwargs["discount_t"] >= 0.999]
    assert hard and np.abs(hard[0].kwargs["w"]).max() > 10


# =========================================================================== the references, by hand
def test_linear_epsilon_greedy_by_hand():
    w = np.array([[1.0, 0.0], [0.0, 2.0], [0.5, 0.5]])
    probs = hw.reference("linear_epsilon_greedy")(w, np.array([0.5, 1.0]), 0.3)  # Q = [0.5, 2.0, 0.75]
    np.testing.assert_allclose(probs, [0.1, 0.8, 0.1])
    tied = hw.reference("linear_epsilon_greedy")(np.zeros((4, 2)), np.array([0.2, 0.7]), 0.2)
    np.testing.assert_allclose(tied, [0.25] * 4)


def test_semi_gradient_update_by_hand():
    w = np.array([[1.0, 0.0], [0.0, 1.0]])
    phi, phi_next = np.array([1.0, 0.5]), np.array([0.0, 2.0])
    delta = hw.reference("semi_gradient_q_update")(w, phi, 0, -0.5, 0.9, phi_next, 0.1)
    # Q(s, 0) = 1; max_b Q(s′, b) = 2 (action 1); δ = −0.5 + 0.9·2 − 1 = 0.3
    assert delta == pytest.approx(0.3)
    np.testing.assert_allclose(w, [[1.03, 0.015], [0.0, 1.0]])  # only row 0 moves, along φ(s)


def test_semi_gradient_update_learns_a_linear_value():
    """Repeated on one terminal transition, Q(s, a) converges to the reward; features shared with s′ generalise."""
    w = np.zeros((2, 3))
    phi = np.array([1.0, 0.5, 0.0])
    for _ in range(200):
        hw.reference("semi_gradient_q_update")(w, phi, 1, 10.0, 0.0, phi, 0.2)
    assert w[1] @ phi == pytest.approx(10.0, abs=1e-6)
    assert w[0] @ phi == 0.0 and w[1] @ np.array([0.0, 1.0, 0.0]) > 0  # a neighbour sharing cell 1 gained value


def test_dqn_loss_and_its_gradients_by_hand():
    q = torch.tensor([[1.0, 3.0], [2.0, 0.0]], dtype=torch.float64, requires_grad=True)
    q_next = torch.tensor([[4.0, 2.0], [1.0, 5.0]], dtype=torch.float64, requires_grad=True)
    loss = hw.reference("dqn_loss")(
        q, torch.tensor([0, 1]), torch.tensor([-0.5, 10.0], dtype=torch.float64),
        torch.tensor([0.0, 1.0], dtype=torch.float64), q_next, 0.9,
    )  # fmt: skip
    y = torch.tensor([-0.5 + 0.9 * 4.0, 10.0], dtype=torch.float64)
    torch.testing.assert_close(loss, 0.5 * (y - torch.tensor([1.0, 0.0], dtype=torch.float64)) ** 2)
    loss.sum().backward()
    torch.testing.assert_close(q.grad, torch.tensor([[-(3.1 - 1.0), 0.0], [0.0, -10.0]], dtype=torch.float64))
    assert q_next.grad is None  # the target network gets no gradient


# =========================================================================== as students write them
def linear_epsilon_greedy_loop(w, phi, epsilon):
    q = [sum(w[a, i] * phi[i] for i in range(len(phi))) for a in range(len(w))]
    best = max(q)
    n_best = sum(1 for v in q if v == best)
    return np.array([epsilon / len(q) + ((1 - epsilon) / n_best if v == best else 0.0) for v in q])


def semi_gradient_q_update_float32(w, phi_tm1, a_tm1, r_t, discount_t, phi_t, alpha):
    w32 = w.astype(np.float32)
    target = np.float32(r_t) + np.float32(discount_t) * (w32 @ phi_t.astype(np.float32)).max()
    delta = target - w32[a_tm1] @ phi_tm1.astype(np.float32)
    w[a_tm1] = w[a_tm1] + alpha * float(delta) * phi_tm1
    return delta


def dqn_loss_no_grad_target(q_tm1, a_tm1, r_t, terminated_t, q_t, gamma):
    with torch.no_grad():
        y = r_t + gamma * (1 - terminated_t) * q_t.max(dim=1).values
    return (q_tm1[torch.arange(len(a_tm1)), a_tm1] - y).pow(2) / 2


@pytest.mark.parametrize(
    ("fn", "name"),
    [
        (linear_epsilon_greedy_loop, "linear_epsilon_greedy"),
        (semi_gradient_q_update_float32, "semi_gradient_q_update"),
        (dqn_loss_no_grad_target, "dqn_loss"),
    ],
)
def test_correct_solutions_written_differently_pass(fn, name):
    result = hw.check(fn, name)
    assert result.passed, repr(result)


def test_a_loss_in_numpy_is_told_it_has_no_gradient():
    def dqn_loss_numpy(q_tm1, a_tm1, r_t, terminated_t, q_t, gamma):
        q, qn = q_tm1.detach().numpy(), q_t.detach().numpy()
        y = r_t.numpy() + gamma * (1 - terminated_t.numpy()) * qn.max(axis=1)
        return 0.5 * (y - q[np.arange(len(q)), a_tm1.numpy()]) ** 2

    result = hw.check(dqn_loss_numpy, "dqn_loss")
    assert not result.passed and "without a gradient" in result.message


def test_a_stub_is_not_implemented():
    def semi_gradient_q_update(w, phi_tm1, a_tm1, r_t, discount_t, phi_t, alpha):
        raise NotImplementedError

    result = hw.check(semi_gradient_q_update)
    assert result.status == "not_implemented"
