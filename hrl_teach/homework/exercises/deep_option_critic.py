r"""Exercises of notebook 07 (deep Option-Critic): the losses of the authors' agent, on minibatches of tensors.

===========================  ==========================================================================
``oc_critic_target``         ``g = r + γ(1 − terminated)[(1 − β(s′,ω)) Q′(s′,ω) + β(s′,ω) max_ω′ Q′(s′,ω′)]``
``oc_termination_loss``      ``ℓ_β = β(s,ω)(Q(s,ω) − max_ω′ Q(s,ω′) + ξ)(1 − terminated)``, Q detached
``oc_policy_loss``           ``ℓ_π = −log π(a|s,ω)·A − η H(π(·|s,ω))``, ``π = softmax(logits/T)``, A detached
                             (optional)
===========================  ==========================================================================

Shapes follow :mod:`hrl_teach.deep.oc_losses` with one leading axis, a minibatch of B
transitions: ``q_t``, ``q_tm1``, ``beta_tm1`` ``(B, n_options)``; ``logits_tm1 (B, 8)``;
``r_t``, ``terminated_t``, ``beta_t``, ``option_tm1``, ``a_tm1``, ``advantage``,
``not_terminal`` ``(B,)``. Tensors are float64 (options and actions int64) so that a
student's float32 arithmetic still passes at the tolerance; ``terminated_t`` and
``not_terminal`` hold 0.0 and 1.0.

The references are the library's (:mod:`hrl_teach.deep.oc_losses`):
``oc_termination_loss`` calls :func:`~hrl_teach.deep.oc_losses.termination_loss` (with its
default ``V_Ω = max``); ``oc_critic_target`` is
:func:`~hrl_teach.deep.oc_losses.option_value_target` with ``discount_t = γ(1 − terminated)``
computed as the trainer does (the student gets γ and the flag, so that bootstrapping from a
terminal state is a mistake one can make); ``oc_policy_loss`` is the loss part of
:func:`~hrl_teach.deep.oc_losses.intra_option_policy_loss`.

Gradients are checked too
-------------------------
A loss is only right if autograd gets the right gradient from it. The two loss exercises
therefore give the inputs that come out of the network with ``requires_grad=True`` (β and Q,
the logits, the advantage ``g − Q(s, ω)`` with Q's graph attached) and name them in the
exercise's ``gradients``: the check (:func:`hrl_teach.homework.core.run_with_gradients`)
compares ∂(Σ loss)/∂input with the reference's as well as the values. That is how it tells
"forgot to detach Q in the advantage" (the critic head would be trained by the termination
loss: a gradient on ``q_tm1``) or "detached β" (no gradient at all) from a correct loss: the
values are the same in all three. The termination loss takes a max over ``q_tm1``, so its
gradient there is compared averaged over tied maxima (``tie_invariant``): ``q.max(-1)`` and
``q.amax(-1)`` split a tie differently and are both right.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from hrl_teach.deep import oc_losses as L
from hrl_teach.homework.core import Case, Diagnostic, Exercise, make_checker, register

__all__ = [
    "OC_CRITIC_TARGET",
    "OC_POLICY_LOSS",
    "OC_TERMINATION_LOSS",
    "check_oc_critic_target",
    "check_oc_policy_loss",
    "check_oc_termination_loss",
    "oc_critic_target",
    "oc_policy_loss",
    "oc_termination_loss",
]

_NOTEBOOK = "notebooks/07_deep_option_critic.ipynb"
_RTOL, _ATOL = 1e-5, 1e-6  # float32 arithmetic by the student still passes
_N_ACTIONS = 8


# =========================================================================== references
def oc_critic_target(
    r_t: torch.Tensor,
    terminated_t: torch.Tensor,
    q_t: torch.Tensor,
    beta_t: torch.Tensor,
    option_tm1: torch.Tensor,
    gamma: float,
) -> torch.Tensor:
    """``g = r + γ(1 − terminated)[(1 − β) Q′(s′, ω) + β max_ω′ Q′(s′, ω′)]`` for a minibatch, ``(B,)``.

    The library's :func:`~hrl_teach.deep.oc_losses.option_value_target` with the discount
    ``γ·(1 − terminated)`` the trainer passes it.
    """
    return L.option_value_target(r_t, gamma * (1.0 - terminated_t), q_t, beta_t, option_tm1)


def oc_termination_loss(
    beta_tm1: torch.Tensor,
    q_tm1: torch.Tensor,
    option_tm1: torch.Tensor,
    xi: float,
    not_terminal: torch.Tensor,
) -> torch.Tensor:
    """``ℓ_β = β(s, ω)(Q(s, ω) − max_ω′ Q(s, ω′) + ξ)(1 − terminated)``, Q detached, ``(B,)``.

    The library's :func:`~hrl_teach.deep.oc_losses.termination_loss` with its default ``V_Ω(s) = max_ω Q(s, ω)``.
    """
    return L.termination_loss(beta_tm1, q_tm1, option_tm1, xi, not_terminal)


def oc_policy_loss(
    logits_tm1: torch.Tensor,
    a_tm1: torch.Tensor,
    advantage: torch.Tensor,
    entropy_reg: float,
    temperature: float,
) -> torch.Tensor:
    """``ℓ_π = −log π(a|s, ω)·A − η H(π(·|s, ω))`` with ``π = softmax(logits/T)`` and A detached, ``(B,)``.

    The loss of :func:`~hrl_teach.deep.oc_losses.intra_option_policy_loss` (which also returns the entropy).
    """
    loss, _ = L.intra_option_policy_loss(logits_tm1, a_tm1, advantage, entropy_reg, temperature)
    return loss


# =========================================================================== helpers
def _f(values: Any, grad: bool = False) -> torch.Tensor:
    return torch.tensor(np.asarray(values, dtype=np.float64), dtype=torch.float64, requires_grad=grad)


def _i(values: Any) -> torch.Tensor:
    return torch.tensor(np.asarray(values, dtype=np.int64), dtype=torch.int64)


def _q(rng: np.random.Generator, b: int, o: int) -> np.ndarray:
    """Option values like the network's on the paper's rewards (−0.5 a step): around −5, two decimals, no ties."""
    while True:
        q = np.round(rng.normal(-5.0, 3.0, size=(b, o)), 2)
        if all(len(np.unique(row)) == o for row in q):
            return q


def _not_greedy(rng: np.random.Generator, q: np.ndarray) -> np.ndarray:
    """Per row an option that is not the (strict) maximum."""
    return np.array([int(rng.choice(np.flatnonzero(row < row.max()))) for row in q])


def _pick(q: torch.Tensor, option: torch.Tensor) -> torch.Tensor:
    return q.gather(-1, option.unsqueeze(-1)).squeeze(-1)


# =========================================================================== critic target
_TARGET_KEYS = ("r_t", "terminated_t", "q_t", "beta_t", "option_tm1", "gamma")


def _target_cases(rng: np.random.Generator) -> list[Case]:
    cases = []

    def add(r, terminated, q, beta, w, gamma, label, *tags) -> None:
        values = (_f(r), _f(terminated), _f(q), _f(beta), _i(w), float(gamma))
        cases.append(Case(dict(zip(_TARGET_KEYS, values, strict=True)), label, frozenset(tags)))

    def betas(b: int) -> np.ndarray:
        return np.round(rng.uniform(0.1, 0.9, size=b), 2)

    def steps(b: int) -> np.ndarray:
        return rng.choice([-0.5, -1.0], size=b)  # the paper's step and blocked-move rewards

    q = _q(rng, 5, 4)
    add(steps(5), np.zeros(5), q, betas(5), _not_greedy(rng, q), 0.99, "5 ordinary transitions, 4 options, γ = 0.99")
    q = _q(rng, 4, 3)
    add(steps(4), np.zeros(4), q, betas(4), _not_greedy(rng, q), 0.9, "4 ordinary transitions, 3 options, γ = 0.9")
    q = _q(rng, 6, 4)
    r = steps(6)
    r[[1, 4]] = 10.0  # the goal pays +10 and ends the episode
    add(r, [0, 1, 0, 0, 1, 0], q, betas(6), _not_greedy(rng, q), 0.99, "two of six reach the goal", "terminal")
    q = _q(rng, 3, 4)
    add([10.0, 10.0, -0.5], np.ones(3), q, betas(3), _not_greedy(rng, q), 0.99, "terminal only: g = r", "terminal")
    q = _q(rng, 4, 4)
    add(steps(4), np.zeros(4), q, np.zeros(4), _not_greedy(rng, q), 0.99, "β(s′, ω) = 0: ω goes on", "β = 0")
    q = _q(rng, 4, 4)
    add(steps(4), np.zeros(4), q, np.ones(4), _not_greedy(rng, q), 0.99, "β(s′, ω) = 1: ω ends", "β = 1")
    q = _q(rng, 4, 3)
    add(steps(4), np.zeros(4), q, betas(4), q.argmax(axis=1), 0.99, "ω is the greedy option at s′", "greedy option")
    q = _q(rng, 3, 4)
    q[:, 2] = q[:, 1] = q.max(axis=1) + 0.5  # options 1 and 2 tie for the maximum
    add(steps(3), np.zeros(3), q, betas(3), [1, 2, 0], 0.99, "two options tie for max Q′(s′, ·)", "ties")
    q = _q(rng, 1, 2)
    add([-0.5], [0.0], q, [0.35], _not_greedy(rng, q), 0.99, "a single transition, 2 options", "B = 1")
    q = _q(rng, 2, 4)
    add(
        [-0.5, -1.0], [0.0, 0.0], q, betas(2), _not_greedy(rng, q), 0.99,
        "truncated by the time limit (terminated_t = 0): it bootstraps", "truncated",
    )  # fmt: skip
    return cases


def _target_parts(r_t, terminated_t, q_t, beta_t, option_tm1, gamma):
    return _pick(q_t, option_tm1), q_t.amax(dim=-1), gamma * (1.0 - terminated_t)


def _bootstrapped_terminal(r_t, terminated_t, q_t, beta_t, option_tm1, gamma):
    cont, switch, _ = _target_parts(r_t, terminated_t, q_t, beta_t, option_tm1, gamma)
    return r_t + gamma * ((1 - beta_t) * cont + beta_t * switch)


def _terminal_zero(r_t, terminated_t, q_t, beta_t, option_tm1, gamma):
    cont, switch, _ = _target_parts(r_t, terminated_t, q_t, beta_t, option_tm1, gamma)
    return (1.0 - terminated_t) * (r_t + gamma * ((1 - beta_t) * cont + beta_t * switch))


def _max_for_continuing(r_t, terminated_t, q_t, beta_t, option_tm1, gamma):
    _, switch, discount = _target_parts(r_t, terminated_t, q_t, beta_t, option_tm1, gamma)
    return r_t + discount * switch


def _running_option_only(r_t, terminated_t, q_t, beta_t, option_tm1, gamma):
    cont, _, discount = _target_parts(r_t, terminated_t, q_t, beta_t, option_tm1, gamma)
    return r_t + discount * cont


def _swapped_beta(r_t, terminated_t, q_t, beta_t, option_tm1, gamma):
    cont, switch, discount = _target_parts(r_t, terminated_t, q_t, beta_t, option_tm1, gamma)
    return r_t + discount * (beta_t * cont + (1 - beta_t) * switch)


_TARGET_MISTAKES = [
    Diagnostic(
        "bootstrapped_terminal",
        _bootstrapped_terminal,
        "Bootstrapped from a terminal state. Where terminated_t = 1 the robot reached the goal and the episode is "
        "over: nothing comes after s′, so g = r there. Multiply the bootstrap by γ(1 − terminated_t). (A transition "
        "cut by the time limit is not terminal and does bootstrap.)",
    ),
    Diagnostic(
        "terminal_zero",
        _terminal_zero,
        "Dropped the reward of terminal transitions. Your g is 0 where terminated_t = 1, but the last reward (+10 "
        "at the goal) was still received: g = r there; only the bootstrap term γ[...] is multiplied by "
        "(1 − terminated_t).",
    ),
    Diagnostic(
        "max_for_continuing",
        _max_for_continuing,
        "Used max_ω′ Q′(s′, ω′) for the continuing branch too. That is Q-learning over options, as if every option "
        "ended at s′. With probability 1 − β(s′, ω) the running option ω goes on, worth Q′(s′, ω) (pick it with "
        "q_t.gather(-1, option_tm1.unsqueeze(-1)) or q_t[torch.arange(B), option_tm1]); only when it ends is the best "
        "option chosen, worth max_ω′ Q′(s′, ω′).",
    ),
    Diagnostic(
        "running_option_only",
        _running_option_only,
        "Left out the termination branch. You bootstrap from Q′(s′, ω) alone, as if ω never ended; with probability "
        "β(s′, ω) it ends and the policy over options picks the best option, worth max_ω′ Q′(s′, ω′): "
        "U = (1 − β) Q′(s′, ω) + β max_ω′ Q′(s′, ω′).",
    ),
    Diagnostic(
        "swapped_beta",
        _swapped_beta,
        "Swapped β and 1 − β. β(s′, ω) is the probability that ω ends at s′, so it weighs max_ω′ Q′(s′, ω′) (a new "
        "choice), and 1 − β weighs Q′(s′, ω) (ω goes on).",
    ),
]


# =========================================================================== termination loss
_TERM_KEYS = ("beta_tm1", "q_tm1", "option_tm1", "xi", "not_terminal")


def _termination_cases(rng: np.random.Generator) -> list[Case]:
    cases = []

    def add(beta, q, w, xi, not_terminal, label, *tags) -> None:
        values = (_f(beta, grad=True), _f(q, grad=True), _i(w), float(xi), _f(not_terminal))
        cases.append(Case(dict(zip(_TERM_KEYS, values, strict=True)), label, frozenset(tags)))

    def betas(b: int, o: int) -> np.ndarray:
        return np.round(rng.uniform(0.05, 0.95, size=(b, o)), 2)

    q = _q(rng, 5, 4)
    add(betas(5, 4), q, _not_greedy(rng, q), 0.01, np.ones(5), "5 transitions, 4 options, ξ = 0.01 (the paper's)")
    q = _q(rng, 4, 3)
    add(betas(4, 3), q, _not_greedy(rng, q), 0.1, np.ones(4), "4 transitions, 3 options, ξ = 0.1")
    q = _q(rng, 4, 4)
    add(betas(4, 4), q, _not_greedy(rng, q), 0.0, np.ones(4), "ξ = 0", "ξ = 0")
    q = _q(rng, 4, 4)
    add(betas(4, 4), q, q.argmax(axis=1), 0.05, np.ones(4), "ω is the greedy option: A = 0, only ξ", "greedy option")
    q = _q(rng, 5, 4)
    add(betas(5, 4), q, _not_greedy(rng, q), 0.01, [1, 0, 1, 1, 0], "two of five end the episode", "terminal")
    q = _q(rng, 4, 3)
    beta = betas(4, 3)
    w = _not_greedy(rng, q)
    beta[np.arange(4), w] = [0.0, 1.0, 0.0, 1.0]
    add(beta, q, w, 0.02, np.ones(4), "β(s, ω) ∈ {0, 1}", "β ∈ {0, 1}")
    q = _q(rng, 3, 4)
    q[:, 0] = q[:, 3] = q.max(axis=1) + 0.5  # options 0 and 3 tie for the maximum
    add(betas(3, 4), q, [0, 3, 1], 0.01, np.ones(3), "two options tie for max Q(s, ·)", "ties")
    q = _q(rng, 1, 2)
    add(betas(1, 2), q, _not_greedy(rng, q), 0.01, [1.0], "a single transition, 2 options", "B = 1")
    return cases


def _advantage(q, option, detach=True):
    q = q.detach() if detach else q
    return _pick(q, option) - q.amax(dim=-1)


def _no_xi(beta_tm1, q_tm1, option_tm1, xi, not_terminal):
    return _pick(beta_tm1, option_tm1) * _advantage(q_tm1, option_tm1) * not_terminal


def _minus_xi(beta_tm1, q_tm1, option_tm1, xi, not_terminal):
    return _pick(beta_tm1, option_tm1) * (_advantage(q_tm1, option_tm1) - xi) * not_terminal


def _reversed_advantage(beta_tm1, q_tm1, option_tm1, xi, not_terminal):
    return _pick(beta_tm1, option_tm1) * (-_advantage(q_tm1, option_tm1) + xi) * not_terminal


def _no_terminal_mask(beta_tm1, q_tm1, option_tm1, xi, not_terminal):
    return _pick(beta_tm1, option_tm1) * (_advantage(q_tm1, option_tm1) + xi)


def _all_options(beta_tm1, q_tm1, option_tm1, xi, not_terminal):
    q = q_tm1.detach()
    return (beta_tm1 * (q - q.amax(dim=-1, keepdim=True) + xi)).sum(dim=-1) * not_terminal


def _advantage_not_detached(beta_tm1, q_tm1, option_tm1, xi, not_terminal):
    return _pick(beta_tm1, option_tm1) * (_advantage(q_tm1, option_tm1, detach=False) + xi) * not_terminal


def _beta_detached(beta_tm1, q_tm1, option_tm1, xi, not_terminal):
    return L.termination_loss(beta_tm1.detach(), q_tm1, option_tm1, xi, not_terminal)


_TERMINATION_MISTAKES = [
    Diagnostic(
        "no_xi",
        _no_xi,
        "Left out ξ. The loss is β(s, ω)(A(s, ω) + ξ): without the margin ξ the advantage A = Q(s, ω) − max Q(s, ·) "
        "is never positive, so β can only rise and the options degenerate to one step (section 6 of the notebook).",
    ),
    Diagnostic(
        "minus_xi",
        _minus_xi,
        "Subtracted ξ instead of adding it. The loss is β(A + ξ): ξ makes ending cost something, so β is pushed "
        "down wherever ω is within ξ of the best option. With A − ξ every option would end sooner, not later.",
    ),
    Diagnostic(
        "reversed_advantage",
        _reversed_advantage,
        "Reversed the advantage. You use max_ω′ Q(s, ω′) − Q(s, ω); the advantage of going on with ω is "
        "A = Q(s, ω) − max_ω′ Q(s, ω′) ≤ 0. Descending β·(A + ξ) then raises β where ω is clearly worse than the "
        "best option: there it should stop.",
    ),
    Diagnostic(
        "no_terminal_mask",
        _no_terminal_mask,
        "Forgot the terminal mask. Where the episode ended (not_terminal = 0) there is no next decision, so the "
        "termination loss must be 0 there: multiply by not_terminal.",
    ),
    Diagnostic(
        "all_options",
        _all_options,
        "Summed over every option. Only the option that was running, option_tm1, decides whether to stop: take "
        "β(s, ω) and Q(s, ω) of that option (beta_tm1.gather(-1, option_tm1.unsqueeze(-1)).squeeze(-1)), not a sum "
        "over all of them.",
    ),
    Diagnostic(
        "advantage_not_detached",
        _advantage_not_detached,
        "Let the gradient into Q. Your values are right, but autograd sends a gradient from ℓ_β into q_tm1: the "
        "termination loss would also train the critic head (towards making every option look like the best one). "
        "The advantage is a fixed weight for β: use q_tm1.detach() (the library detaches it).",
    ),
    Diagnostic(
        "beta_detached",
        _beta_detached,
        "Cut the gradient to β. Your values are right, but no gradient reaches beta_tm1, so the termination head "
        "would never learn: compute the loss from beta_tm1 itself with torch operations (no .detach(), .item(), "
        "NumPy or torch.no_grad() on β).",
    ),
]


# =========================================================================== intra-option policy loss (optional)
_POLICY_KEYS = ("logits_tm1", "a_tm1", "advantage", "entropy_reg", "temperature")


def _policy_cases(rng: np.random.Generator) -> list[Case]:
    cases = []

    def add(logits, a, adv, eta, tau, label, *tags) -> None:
        values = (_f(logits, grad=True), _i(a), _f(adv, grad=True), float(eta), float(tau))
        cases.append(Case(dict(zip(_POLICY_KEYS, values, strict=True)), label, frozenset(tags)))

    def logits(b: int, scale: float = 1.5) -> np.ndarray:
        return np.round(rng.normal(0.0, scale, size=(b, _N_ACTIONS)), 2)

    def actions(b: int) -> np.ndarray:
        return rng.integers(0, _N_ACTIONS, size=b)

    def advantages(b: int) -> np.ndarray:
        return np.round(rng.normal(0.0, 2.0, size=b), 2)

    add(logits(4), actions(4), advantages(4), 0.01, 1.0, "4 transitions, η = 0.01, T = 1 (the paper's)")
    add(logits(3), actions(3), advantages(3), 0.1, 1.0, "η = 0.1")
    add(logits(3), actions(3), advantages(3), 0.01, 0.5, "temperature T = 0.5", "T ≠ 1")
    add(logits(3), actions(3), advantages(3), 0.05, 2.0, "temperature T = 2", "T ≠ 1")
    add(logits(3), actions(3), advantages(3), 0.0, 1.0, "η = 0: no entropy bonus", "η = 0")
    add(np.zeros((3, _N_ACTIONS)), actions(3), advantages(3), 0.01, 1.0, "zero logits: π uniform, as at the start")
    add(logits(3), actions(3), np.zeros(3), 0.01, 1.0, "advantage 0: only the entropy term", "zero advantage")
    add(logits(2, scale=12.0), actions(2), advantages(2), 0.01, 0.5, "peaked policies (large logits, T = 0.5)")
    add(logits(1), actions(1), advantages(1), 0.01, 1.0, "a single transition", "B = 1")
    return cases


def _policy_terms(logits_tm1, a_tm1, temperature):
    log_probs = torch.log_softmax(logits_tm1 / temperature, dim=-1)
    entropy = -(log_probs.exp() * log_probs).sum(dim=-1)
    return _pick(log_probs, a_tm1), entropy


def _no_temperature(logits_tm1, a_tm1, advantage, entropy_reg, temperature):
    log_pi, entropy = _policy_terms(logits_tm1, a_tm1, 1.0)
    return -log_pi * advantage.detach() - entropy_reg * entropy


def _entropy_sign(logits_tm1, a_tm1, advantage, entropy_reg, temperature):
    log_pi, entropy = _policy_terms(logits_tm1, a_tm1, temperature)
    return -log_pi * advantage.detach() + entropy_reg * entropy


def _no_entropy(logits_tm1, a_tm1, advantage, entropy_reg, temperature):
    log_pi, _ = _policy_terms(logits_tm1, a_tm1, temperature)
    return -log_pi * advantage.detach()


def _probability_not_log(logits_tm1, a_tm1, advantage, entropy_reg, temperature):
    log_pi, entropy = _policy_terms(logits_tm1, a_tm1, temperature)
    return -log_pi.exp() * advantage.detach() - entropy_reg * entropy


def _policy_advantage_not_detached(logits_tm1, a_tm1, advantage, entropy_reg, temperature):
    log_pi, entropy = _policy_terms(logits_tm1, a_tm1, temperature)
    return -log_pi * advantage - entropy_reg * entropy


_POLICY_MISTAKES = [
    Diagnostic(
        "no_temperature",
        _no_temperature,
        "Left out the temperature. π(·|s, ω) = softmax(logits / T): divide the logits by T before the softmax (the "
        "log-probabilities and the entropy both use it). Your loss is right only where T = 1.",
    ),
    Diagnostic(
        "entropy_sign",
        _entropy_sign,
        "Added the entropy with the wrong sign. The loss is minimised, and the bonus should keep policies from "
        "collapsing: ℓ_π = −log π(a|s, ω)·A − η H. With + η H descending the loss lowers the entropy.",
    ),
    Diagnostic(
        "no_entropy",
        _no_entropy,
        "Left out the entropy bonus. ℓ_π = −log π(a|s, ω)·A − η H(π(·|s, ω)) with H = −Σ_b π(b) log π(b); your "
        "loss is right only where η = 0.",
    ),
    Diagnostic(
        "probability_not_log",
        _probability_not_log,
        "Used π(a|s, ω) instead of log π(a|s, ω). The policy gradient is ∇ log π(a|s, ω)·A (the likelihood-ratio "
        "trick): use torch.log_softmax(logits / T, dim=-1) and pick the taken action.",
    ),
    Diagnostic(
        "advantage_not_detached",
        _policy_advantage_not_detached,
        "Let the gradient into the advantage. Your values are right, but autograd sends a gradient from ℓ_π into "
        "the advantage g − Q(s, ω), i.e. into the critic: the advantage is a fixed weight, use advantage.detach().",
    ),
]


# =========================================================================== registration
OC_CRITIC_TARGET = register(
    Exercise(
        name="oc_critic_target",
        signature="oc_critic_target(r_t, terminated_t, q_t, beta_t, option_tm1, gamma) -> g",
        summary="g = r + γ(1 − terminated)[(1 − β(s′,ω)) Q′(s′,ω) + β(s′,ω) max_ω′ Q′(s′,ω′)], one per transition",
        reference=oc_critic_target,
        make_cases=_target_cases,
        diagnostics=_TARGET_MISTAKES,
        returns="the target g",
        rtol=_RTOL,
        atol=_ATOL,
        tag_hints={
            "terminal": "Where terminated_t = 1 the episode is over: g = r, no bootstrap.",
            "β = 0": "β = 0: ω goes on for sure, so g = r + γ Q′(s′, ω).",
            "β = 1": "β = 1: ω ends for sure, so g = r + γ max_ω′ Q′(s′, ω′).",
            "ties": "With ties max_ω′ Q′ is still the largest value; pick the running option's Q′ by its index.",
        },
        notebook=_NOTEBOOK,
    )
)

OC_TERMINATION_LOSS = register(
    Exercise(
        name="oc_termination_loss",
        signature="oc_termination_loss(beta_tm1, q_tm1, option_tm1, xi, not_terminal) -> loss",
        summary="ℓ_β = β(s,ω)(Q(s,ω) − max_ω′ Q(s,ω′) + ξ)(1 − terminated) per transition, Q detached",
        reference=oc_termination_loss,
        make_cases=_termination_cases,
        diagnostics=_TERMINATION_MISTAKES,
        returns="ℓ_β",
        rtol=_RTOL,
        atol=_ATOL,
        tag_hints={
            "terminal": "Where not_terminal = 0 the loss (and its gradient) must be 0.",
            "greedy option": "For the greedy option A = 0, so the loss is β·ξ.",
            "ξ = 0": "With ξ = 0 the loss is β·A.",
            "ties": "With ties the running option may be one of the maxima: then A = 0.",
        },
        gradients=("beta_tm1", "q_tm1"),
        tie_invariant=("q_tm1",),
        notebook=_NOTEBOOK,
    )
)

OC_POLICY_LOSS = register(
    Exercise(
        name="oc_policy_loss",
        signature="oc_policy_loss(logits_tm1, a_tm1, advantage, entropy_reg, temperature) -> loss",
        summary="ℓ_π = −log π(a|s,ω)·A − η H(π(·|s,ω)), π = softmax(logits/T), A detached; one per transition",
        reference=oc_policy_loss,
        make_cases=_policy_cases,
        diagnostics=_POLICY_MISTAKES,
        returns="ℓ_π",
        rtol=_RTOL,
        atol=_ATOL,
        tag_hints={
            "T ≠ 1": "π = softmax(logits / T): divide by the temperature first.",
            "η = 0": "With η = 0 the loss is −log π(a|s, ω)·A.",
            "zero advantage": "With A = 0 the loss is −η H.",
        },
        gradients=("logits_tm1", "advantage"),
        notebook=_NOTEBOOK,
    )
)

check_oc_critic_target = make_checker(OC_CRITIC_TARGET)
check_oc_termination_loss = make_checker(OC_TERMINATION_LOSS)
check_oc_policy_loss = make_checker(OC_POLICY_LOSS)
