"""The exercises of notebook 07 (deep Option-Critic): each check accepts the reference and correct solutions written
differently, names each known mistake with its own message (gradient mistakes included, which the values alone
cannot show), and the references are the library's losses."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from homework_helpers import assert_registered, case_tags, cases_twice

from hrl_teach import homework as hw
from hrl_teach.deep import oc_losses as L
from hrl_teach.homework import core
from hrl_teach.homework.exercises import deep_option_critic as ex

NAMES = ["oc_critic_target", "oc_termination_loss", "oc_policy_loss"]


def test_registered_with_checkers_and_the_notebook():
    assert_registered(NAMES, ex, "notebooks/07_deep_option_critic.ipynb")
    for name in NAMES:
        assert hw.reference(name).__name__ == name  # the notebook's `hw.check(fn)` finds it by its name


def test_the_diagnostics_asked_for_are_there():
    names = {n: {d.name for d in hw.get_exercise(n).diagnostics} for n in NAMES}
    assert {"bootstrapped_terminal", "max_for_continuing", "swapped_beta", "running_option_only"} <= names[
        "oc_critic_target"
    ]
    assert {"no_xi", "no_terminal_mask", "advantage_not_detached", "beta_detached", "reversed_advantage"} <= names[
        "oc_termination_loss"
    ]
    assert {"no_temperature", "entropy_sign", "advantage_not_detached", "probability_not_log"} <= names[
        "oc_policy_loss"
    ]


@pytest.mark.parametrize("name", NAMES)
def test_cases_are_small_deterministic_and_include_the_edge_cases(name):
    for case in cases_twice(name):
        for key, value in case.kwargs.items():
            if isinstance(value, torch.Tensor):
                assert value.dtype in (torch.float64, torch.int64), (name, key)
                assert value.shape[0] <= 6, (name, case.label)  # a small minibatch: messages print the inputs
    tags = case_tags(name)
    wanted = {
        "oc_critic_target": {"terminal", "β = 0", "β = 1", "ties", "greedy option", "B = 1"},
        "oc_termination_loss": {"terminal", "ξ = 0", "greedy option", "ties", "β ∈ {0, 1}", "B = 1"},
        "oc_policy_loss": {"T ≠ 1", "η = 0", "zero advantage", "B = 1"},
    }[name]
    assert wanted <= tags, (name, tags)


def test_the_loss_cases_require_grad_where_the_network_would():
    """β and Q come out of the network with gradient; so does the advantage g − Q(s, ω): detaching is the point."""
    for name, with_grad in [
        ("oc_termination_loss", {"beta_tm1", "q_tm1"}),
        ("oc_policy_loss", {"logits_tm1", "advantage"}),
    ]:
        exercise = hw.get_exercise(name)
        for case in exercise.make_cases(np.random.default_rng(exercise.seed)):
            grads = {k for k, v in case.kwargs.items() if isinstance(v, torch.Tensor) and v.requires_grad}
            assert grads == with_grad, (name, case.label)


# =========================================================================== the references, by hand and as the library
def test_critic_target_by_hand():
    q_t = torch.tensor([[1.0, 3.0, 2.0], [0.5, -1.0, 4.0]], dtype=torch.float64)
    g = hw.reference("oc_critic_target")(
        torch.tensor([-0.5, 10.0], dtype=torch.float64),
        torch.tensor([0.0, 1.0], dtype=torch.float64),
        q_t,
        torch.tensor([0.25, 0.5], dtype=torch.float64),
        torch.tensor([0, 1]),
        0.9,
    )
    u = 0.75 * 1.0 + 0.25 * 3.0  # (1 − β) Q′(s′, ω) + β max Q′(s′, ·)
    torch.testing.assert_close(g, torch.tensor([-0.5 + 0.9 * u, 10.0], dtype=torch.float64))


def test_termination_loss_and_its_gradient_by_hand():
    beta = torch.tensor([[0.2, 0.6], [0.5, 0.5]], dtype=torch.float64, requires_grad=True)
    q = torch.tensor([[1.0, 3.0], [2.0, 0.0]], dtype=torch.float64, requires_grad=True)
    loss = hw.reference("oc_termination_loss")(beta, q, torch.tensor([0, 0]), 0.1, torch.tensor([1.0, 0.0]))
    torch.testing.assert_close(loss, torch.tensor([0.2 * (1.0 - 3.0 + 0.1), 0.0], dtype=torch.float64))
    loss.sum().backward()
    torch.testing.assert_close(beta.grad, torch.tensor([[-1.9, 0.0], [0.0, 0.0]], dtype=torch.float64))
    assert q.grad is None  # Q is detached: the termination loss does not train the critic


def test_policy_loss_by_hand():
    logits = torch.zeros(1, 8, dtype=torch.float64, requires_grad=True)
    loss = hw.reference("oc_policy_loss")(logits, torch.tensor([3]), torch.tensor([2.0], dtype=torch.float64), 0.1, 1.0)
    torch.testing.assert_close(loss, torch.tensor([2.0 * np.log(8) - 0.1 * np.log(8)], dtype=torch.float64))


def test_references_are_the_librarys_losses():
    rng = np.random.default_rng(3)
    b, o = 7, 4
    r = torch.tensor(rng.normal(size=b))
    terminated = torch.tensor(rng.integers(0, 2, size=b), dtype=torch.float64)
    q = torch.tensor(rng.normal(size=(b, o)))
    beta = torch.tensor(rng.uniform(size=(b, o)))
    option = torch.tensor(rng.integers(0, o, size=b))
    g = hw.reference("oc_critic_target")(r, terminated, q, beta[:, 0], option, 0.99)
    torch.testing.assert_close(g, L.option_value_target(r, 0.99 * (1 - terminated), q, beta[:, 0], option))
    loss = hw.reference("oc_termination_loss")(beta, q, option, 0.01, 1 - terminated)
    torch.testing.assert_close(loss, L.termination_loss(beta, q, option, 0.01, 1 - terminated))
    logits = torch.tensor(rng.normal(size=(b, 8)))
    action = torch.tensor(rng.integers(0, 8, size=b))
    adv = torch.tensor(rng.normal(size=b))
    torch.testing.assert_close(
        hw.reference("oc_policy_loss")(logits, action, adv, 0.01, 2.0),
        L.intra_option_policy_loss(logits, action, adv, 0.01, 2.0)[0],
    )


# =========================================================================== as students write them
def oc_critic_target_loops(r_t, terminated_t, q_t, beta_t, option_tm1, gamma):
    out = torch.zeros(len(r_t), dtype=torch.float32)  # float32, as a student may well write it
    for i in range(len(r_t)):
        u = (1 - beta_t[i]) * q_t[i, option_tm1[i]] + beta_t[i] * q_t[i].max()
        out[i] = r_t[i] if terminated_t[i] else r_t[i] + gamma * u
    return out


def oc_critic_target_where(r_t, terminated_t, q_t, beta_t, option_tm1, gamma):
    rows = torch.arange(q_t.shape[0])
    u = q_t[rows, option_tm1] + beta_t * (q_t.max(dim=1).values - q_t[rows, option_tm1])
    return torch.where(terminated_t.bool(), r_t, r_t + gamma * u)


def oc_termination_loss_indexing(beta_tm1, q_tm1, option_tm1, xi, not_terminal):
    q = q_tm1.detach()
    rows = torch.arange(len(option_tm1))
    return beta_tm1[rows, option_tm1] * (q[rows, option_tm1] - q.max(dim=1).values + xi) * not_terminal


def oc_policy_loss_by_hand(logits_tm1, a_tm1, advantage, entropy_reg, temperature):
    z = logits_tm1 / temperature
    p = torch.exp(z - z.max(dim=-1, keepdim=True).values)
    p = p / p.sum(dim=-1, keepdim=True)
    log_p = torch.log(p)
    entropy = -(p * log_p).sum(dim=-1)
    return -log_p[torch.arange(len(a_tm1)), a_tm1] * advantage.detach() - entropy_reg * entropy


def test_correct_solutions_written_differently_pass():
    assert hw.check(oc_critic_target_loops, "oc_critic_target").passed
    assert hw.check(oc_critic_target_where, "oc_critic_target").passed
    assert hw.check(oc_termination_loss_indexing, "oc_termination_loss").passed
    assert hw.check(oc_policy_loss_by_hand, "oc_policy_loss").passed


def test_a_stub_is_not_implemented_yet():
    def oc_termination_loss(beta_tm1, q_tm1, option_tm1, xi, not_terminal):
        raise NotImplementedError

    result = hw.check(oc_termination_loss)
    assert result.status == "not_implemented" and not result.passed
    assert result.yours_or_reference() is hw.reference("oc_termination_loss")


def test_a_target_that_ignores_terminated():
    def oc_critic_target(r_t, terminated_t, q_t, beta_t, option_tm1, gamma):
        rows = torch.arange(q_t.shape[0])
        return r_t + gamma * ((1 - beta_t) * q_t[rows, option_tm1] + beta_t * q_t.max(dim=1).values)

    result = hw.check(oc_critic_target)
    assert result.diagnostic == "bootstrapped_terminal"
    assert result.message.startswith("Bootstrapped from a terminal state.")


def test_q_learning_over_options_is_named():
    def oc_critic_target(r_t, terminated_t, q_t, beta_t, option_tm1, gamma):
        return r_t + gamma * (1 - terminated_t) * q_t.max(dim=1).values

    assert hw.check(oc_critic_target).diagnostic == "max_for_continuing"


def test_termination_loss_without_detach_is_caught_by_its_gradient():
    """The values are exactly right; only the gradient into Q shows the mistake (with max(), not amax(), too)."""

    def oc_termination_loss(beta_tm1, q_tm1, option_tm1, xi, not_terminal):
        rows = torch.arange(len(option_tm1))
        return beta_tm1[rows, option_tm1] * (q_tm1[rows, option_tm1] - q_tm1.max(dim=1).values + xi) * not_terminal

    result = hw.check(oc_termination_loss)
    assert result.diagnostic == "advantage_not_detached"
    assert result.message.startswith("Let the gradient into Q.")


def test_termination_loss_in_numpy_has_no_gradient():
    def oc_termination_loss(beta_tm1, q_tm1, option_tm1, xi, not_terminal):
        b, q, o = beta_tm1.detach().numpy(), q_tm1.detach().numpy(), option_tm1.numpy()
        rows = np.arange(len(o))
        return torch.from_numpy(b[rows, o] * (q[rows, o] - q.max(axis=1) + xi) * not_terminal.numpy())

    result = hw.check(oc_termination_loss)
    assert result.diagnostic == "beta_detached"
    assert result.message.startswith("Cut the gradient to β.")


def test_a_half_detached_advantage_gets_the_gradient_explanation():
    def oc_termination_loss(beta_tm1, q_tm1, option_tm1, xi, not_terminal):
        rows = torch.arange(len(option_tm1))
        advantage = q_tm1.detach()[rows, option_tm1] - q_tm1.max(dim=1).values  # the max still carries gradient
        return beta_tm1[rows, option_tm1] * (advantage + xi) * not_terminal

    result = hw.check(oc_termination_loss)
    assert result.status == "failed" and result.diagnostic is None
    assert result.message.startswith("Right values, wrong gradient.")
    assert "`q_tm1` gets a gradient it must not get" in result.message


def test_a_wrong_value_gets_the_generic_message_with_the_inputs():
    def oc_termination_loss(beta_tm1, q_tm1, option_tm1, xi, not_terminal):
        q = q_tm1.detach()
        rows = torch.arange(len(option_tm1))
        return beta_tm1[rows, option_tm1] * (q[rows, option_tm1] - q.mean(dim=1) + xi) * not_terminal

    result = hw.check(oc_termination_loss)
    assert result.status == "failed" and result.diagnostic is None
    assert result.message.startswith("Wrong values on")
    assert "Inputs: beta_tm1: (5, 4)" in result.message


def test_policy_loss_without_temperature_written_naturally():
    def oc_policy_loss(logits_tm1, a_tm1, advantage, entropy_reg, temperature):
        log_p = torch.log_softmax(logits_tm1, dim=-1)
        entropy = -(log_p.exp() * log_p).sum(dim=-1)
        return -log_p.gather(1, a_tm1[:, None])[:, 0] * advantage.detach() - entropy_reg * entropy

    result = hw.check(oc_policy_loss)
    assert result.diagnostic == "no_temperature"


def test_policy_loss_that_trains_the_critic_through_the_advantage():
    def oc_policy_loss(logits_tm1, a_tm1, advantage, entropy_reg, temperature):
        log_p = torch.log_softmax(logits_tm1 / temperature, dim=-1)
        entropy = -(log_p.exp() * log_p).sum(dim=-1)
        return -log_p.gather(1, a_tm1[:, None])[:, 0] * advantage - entropy_reg * entropy

    assert hw.check(oc_policy_loss).diagnostic == "advantage_not_detached"


def test_gradients_at_tied_maxima_do_not_depend_on_the_subgradient():
    q = torch.tensor([[2.0, 1.0, 2.0], [0.0, 3.0, 1.0]])
    grad = torch.tensor([[-1.0, 0.5, 0.0], [0.2, -0.3, 0.1]])
    np.testing.assert_allclose(core._tie_invariant(grad, q).numpy(), [[-0.5, 0.5, -0.5], [0.2, -0.3, 0.1]])
    assert hw.get_exercise("oc_termination_loss").tie_invariant == ("q_tm1",)
