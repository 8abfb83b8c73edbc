r"""Exercises of notebook 06 (function approximation): Q-learning with a linear function of the place cells, and DQN.

===========================  ==========================================================================
``linear_epsilon_greedy``    ``π(a|s) = ε/A + (1 − ε)·1[a ∈ argmax_b w_b·φ(s)]/#argmax`` (the probabilities)
``semi_gradient_q_update``   ``δ = r + γ_t max_b w_b·φ′ − w_a·φ``; ``w_a += α δ φ`` in place; returns δ
``dqn_loss``                 ``½(y − Q(s, a))²`` per transition, ``y = r + γ(1 − terminated) max_b Q′(s′, b)``,
                             y held fixed (no gradient into the target network's ``q_t``)
===========================  ==========================================================================

A linear Q-function over features φ(s) (the robot's place-cell activations) has one weight
vector per action: ``w (A, F)``, ``Q(s, a) = w[a] @ φ(s)``, so ``∇_w Q(s, a)`` is φ(s) in row
``a`` and zero elsewhere (Sutton & Barto 2018, §10.1, semi-gradient Q-learning). The
references are written here, in the library's naming (``_tm1`` at the state of the transition,
``_t`` at the next state); notebook 06 trains the robot with the student's versions.

The cases use small place-cell-like feature vectors (non-negative, a few entries large, most
near 0), rewards that are all costs (the paper's −0.5 a step, −1 a blocked move) as well as the
goal's +10, γ near 1, transitions that end at the goal (``discount_t = 0`` / ``terminated_t = 1``)
and transitions cut by the time limit (which bootstrap), a blocked move (φ′ = φ: the robot did
not move), a next state far from every place cell (φ′ ≈ 0), ties (w = 0 at the start), and a
single feature or action. ``dqn_loss`` gives ``q_tm1`` and ``q_t`` with ``requires_grad=True``
and compares gradients too: a target that is not detached sends gradient into ``q_t``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from hrl_teach.homework.core import Case, Diagnostic, Exercise, make_checker, register

__all__ = [
    "DQN_LOSS",
    "LINEAR_EPSILON_GREEDY",
    "SEMI_GRADIENT_Q_UPDATE",
    "check_dqn_loss",
    "check_linear_epsilon_greedy",
    "check_semi_gradient_q_update",
    "dqn_loss",
    "linear_epsilon_greedy",
    "semi_gradient_q_update",
]

_NOTEBOOK = "notebooks/06_function_approximation.ipynb"
_RTOL, _ATOL = 1e-5, 1e-6  # float32 arithmetic by the student still passes


# =========================================================================== references
def linear_epsilon_greedy(w: np.ndarray, phi: np.ndarray, epsilon: float) -> np.ndarray:
    """ε-greedy probabilities over ``Q(s, ·) = w @ φ(s)``: ``ε/A`` each, plus ``1 − ε`` shared by the greedy actions.

    ``w (A, F)`` one weight row per action, ``phi (F,)`` the features of the state; returns ``(A,)``.
    """
    q = w @ phi
    greedy = q == q.max()
    return epsilon / q.size + (1.0 - epsilon) * greedy / greedy.sum()


def semi_gradient_q_update(
    w: np.ndarray,
    phi_tm1: np.ndarray,
    a_tm1: int,
    r_t: float,
    discount_t: float,
    phi_t: np.ndarray,
    alpha: float,
) -> float:
    """Semi-gradient Q-learning on a linear Q (Sutton & Barto 2018, §10.1): ``w[a] += α δ φ(s)`` in place; returns δ.

    ``δ = r + γ_t max_b w[b]·φ(s′) − w[a]·φ(s)``; the target is held fixed, so only ``∇_w Q(s, a) = φ(s)``
    (row ``a``) enters the step.
    """
    delta = r_t + discount_t * np.max(w @ phi_t) - w[a_tm1] @ phi_tm1
    w[a_tm1] += alpha * delta * phi_tm1
    return float(delta)


def dqn_loss(
    q_tm1: torch.Tensor,
    a_tm1: torch.Tensor,
    r_t: torch.Tensor,
    terminated_t: torch.Tensor,
    q_t: torch.Tensor,
    gamma: float,
) -> torch.Tensor:
    """DQN's loss per transition (Mnih et al. 2015, squared error): ``½(y − Q(s, a))²``, ``(B,)``.

    ``y = r + γ(1 − terminated) max_b Q′(s′, b)`` from the target network's ``q_t``, detached: the target is a
    number to regress on, not something to move.
    """
    target = r_t + gamma * (1.0 - terminated_t) * q_t.detach().amax(dim=-1)
    prediction = q_tm1.gather(-1, a_tm1.unsqueeze(-1)).squeeze(-1)
    return 0.5 * (target - prediction) ** 2


# =========================================================================== features like place cells
def _features(rng: np.random.Generator, n: int) -> np.ndarray:
    """A place-cell-like vector: non-negative, two or three large entries, the rest small (two decimals)."""
    phi = np.round(rng.uniform(0.0, 0.05, size=n), 2)
    hot = rng.choice(n, size=min(n, int(rng.integers(2, 4))), replace=False)
    phi[hot] = np.round(rng.uniform(0.3, 1.0, size=hot.size), 2)
    return phi


def _weights(rng: np.random.Generator, a: int, f: int, scale: float = 3.0) -> np.ndarray:
    """Weights whose Q values are around the paper's returns (negative, a few units), two decimals."""
    return np.round(rng.normal(-scale, scale, size=(a, f)), 2)


# =========================================================================== ε-greedy over a linear Q
_EG_KEYS = ("w", "phi", "epsilon")


def _eg_cases(rng: np.random.Generator) -> list[Case]:
    cases: list[Case] = []

    def add(w, phi, epsilon, label, *tags) -> None:
        cases.append(Case(dict(zip(_EG_KEYS, (w, phi, float(epsilon)), strict=True)), label, frozenset(tags)))

    def distinct(a: int, f: int) -> tuple[np.ndarray, np.ndarray]:
        while True:
            w, phi = _weights(rng, a, f), _features(rng, f)
            q = w @ phi
            if len(np.unique(np.round(q, 9))) == a:
                return w, phi

    add(*distinct(8, 9), 0.1, "8 actions, 9 features, ε = 0.1")
    add(*distinct(4, 6), 0.3, "4 actions, 6 features, ε = 0.3")
    w, phi = distinct(3, 5)
    add(w, phi, 0.0, "ε = 0: greedy", "ε = 0")
    add(*distinct(5, 4), 1.0, "ε = 1: uniform", "ε = 1")
    add(np.zeros((4, 7)), _features(rng, 7), 0.2, "w = 0 (the start): every action ties", "ties")
    w, phi = distinct(5, 6)
    w[3] = w[int(np.argmax(w @ phi))]  # two rows alike: actions tie for the maximum
    add(w, phi, 0.25, "two actions tie for the largest Q", "ties")
    w, phi = distinct(4, 6)
    add(w, np.zeros(6), 0.1, "far from every place cell: φ = 0, all Q = 0", "ties", "φ = 0")
    add(*distinct(6, 1), 0.2, "a single feature", "F = 1")
    add(_weights(rng, 1, 5), _features(rng, 5), 0.4, "a single action", "A = 1")
    w, phi = distinct(4, 8)
    add(np.abs(w), phi, 0.15, "positive values (near the goal)")
    return cases


def _greedy_share(q: np.ndarray, pick: str = "uniform") -> np.ndarray:
    greedy = q == q.max()
    out = np.zeros(q.size)
    if pick == "first":
        out[np.flatnonzero(greedy)[0]] = 1.0
    else:
        out[greedy] = 1.0 / greedy.sum()
    return out


def _eg_never_explores(w, phi, epsilon):
    return _greedy_share(w @ phi)


def _eg_epsilon_swapped(w, phi, epsilon):
    return linear_epsilon_greedy(w, phi, 1.0 - epsilon)


def _eg_explores_others_only(w, phi, epsilon):
    greedy = _greedy_share(w @ phi)
    others = greedy == 0
    if not others.any():
        return greedy
    return (1.0 - epsilon) * greedy + epsilon * others / others.sum()


def _eg_ties_first(w, phi, epsilon):
    q = w @ phi
    return epsilon / q.size + (1.0 - epsilon) * _greedy_share(q, "first")


def _eg_argmin(w, phi, epsilon):
    q = -(w @ phi)
    return epsilon / q.size + (1.0 - epsilon) * _greedy_share(q)


def _eg_epsilon_not_shared(w, phi, epsilon):
    q = w @ phi
    return epsilon + (1.0 - epsilon) * _greedy_share(q)


def _eg_softmax(w, phi, epsilon):
    q = w @ phi
    e = np.exp(q - q.max())
    return e / e.sum()


def _eg_largest_weight(w, phi, epsilon):
    return epsilon / w.shape[0] + (1.0 - epsilon) * _greedy_share(w.max(axis=1))


_EG_MISTAKES = [
    Diagnostic(
        "never_explores",
        _eg_never_explores,
        "Never explores. Your probabilities put everything on the greedy actions; with probability ε the agent "
        "takes a uniformly random action, so every action gets at least ε/A.",
    ),
    Diagnostic(
        "epsilon_swapped",
        _eg_epsilon_swapped,
        "Explores with probability 1 − ε. ε is the probability of the random action: each action gets ε/A from "
        "exploring, and the greedy actions share the remaining 1 − ε.",
    ),
    Diagnostic(
        "explores_non_greedy_only",
        _eg_explores_others_only,
        "Explores among the non-greedy actions only. The random action is drawn from all A actions, the greedy one "
        "included: the greedy action has probability 1 − ε + ε/A and each other ε/A.",
    ),
    Diagnostic(
        "ties_first",
        _eg_ties_first,
        "Breaks ties toward the first greedy action. np.argmax returns the first maximum, so with w = 0 (every Q "
        "equal, as at the start of training) the agent always prefers action 0; share 1 − ε equally among all "
        "actions whose Q equals the maximum (q == q.max()).",
    ),
    Diagnostic(
        "greedy_is_argmin",
        _eg_argmin,
        "Acts greedily toward the smallest Q. The greedy action maximises Q(s, a) = w[a] @ φ: argmax, not argmin.",
    ),
    Diagnostic(
        "epsilon_not_divided",
        _eg_epsilon_not_shared,
        "Gave every action ε instead of ε/A. The probabilities must sum to 1: exploring picks one of the A actions "
        "uniformly, ε/A each.",
    ),
    Diagnostic(
        "softmax",
        _eg_softmax,
        "Returned a softmax of Q. That is a Boltzmann policy (and it ignores ε); ε-greedy gives ε/A to every action "
        "and 1 − ε more to the greedy ones.",
    ),
    Diagnostic(
        "largest_weight",
        _eg_largest_weight,
        "Picked the action with the largest single weight. The value of action a in this state is the dot product "
        "Q(s, a) = w[a] @ φ(s) (q = w @ phi, one number per action); a large weight on a place cell that is not "
        "active here says nothing about this state.",
    ),
]

LINEAR_EPSILON_GREEDY = register(
    Exercise(
        name="linear_epsilon_greedy",
        signature="linear_epsilon_greedy(w, phi, epsilon) -> probs (A,)",
        summary="ε-greedy action probabilities over the linear Q(s, ·) = w @ φ(s), ties shared",
        reference=linear_epsilon_greedy,
        make_cases=_eg_cases,
        diagnostics=_EG_MISTAKES,
        returns="the probabilities π(·|s)",
        rtol=_RTOL,
        atol=_ATOL,
        tag_hints={
            "ties": "When several actions share the largest Q, the greedy share 1 − ε is split equally among them.",
            "ε = 0": "With ε = 0 the policy is greedy.",
            "ε = 1": "With ε = 1 every action has probability 1/A.",
        },
        notebook=_NOTEBOOK,
    )
)


# =========================================================================== semi-gradient Q-learning
_SG_KEYS = ("w", "phi_tm1", "a_tm1", "r_t", "discount_t", "phi_t", "alpha")


def _sg_cases(rng: np.random.Generator) -> list[Case]:
    cases: list[Case] = []

    def add(w, phi, a, r, discount, phi_next, alpha, label, *tags) -> None:
        values = (w, phi, int(a), float(r), float(discount), phi_next, float(alpha))
        cases.append(Case(dict(zip(_SG_KEYS, values, strict=True)), label, frozenset(tags)))

    def not_greedy_next(w: np.ndarray, phi_next: np.ndarray) -> int:
        q = w @ phi_next
        return int(rng.choice(np.flatnonzero(q < q.max())))

    w, phi, nxt = _weights(rng, 8, 9), _features(rng, 9), _features(rng, 9)
    add(w, phi, not_greedy_next(w, nxt), -0.5, 0.99, nxt, 0.1, "an ordinary step, 8 actions, γ = 0.99", "costs")
    w, phi, nxt = _weights(rng, 4, 6), _features(rng, 6), _features(rng, 6)
    add(w, phi, not_greedy_next(w, nxt), -1.0, 0.9, nxt, 0.25, "4 actions, γ = 0.9, a blocked move's −1", "costs")
    w, phi, nxt = _weights(rng, 4, 6), _features(rng, 6), _features(rng, 6)
    add(w, phi, not_greedy_next(w, nxt), 10.0, 0.0, nxt, 0.5, "reached the goal: discount_t = 0", "terminal")
    w, phi, nxt = _weights(rng, 3, 7), _features(rng, 7), _features(rng, 7)
    add(w, phi, not_greedy_next(w, nxt), -0.5, 0.99, nxt, 0.1, "cut by the time limit: it bootstraps", "truncated")
    w, phi = _weights(rng, 4, 6), _features(rng, 6)
    add(w, phi, not_greedy_next(w, phi), -1.0, 0.99, phi.copy(), 0.2, "a blocked move: φ(s′) = φ(s)", "blocked")
    w, phi = _weights(rng, 5, 6), _features(rng, 6)
    add(w, phi, 2, -0.5, 0.99, np.zeros(6), 0.3, "s′ far from every place cell: φ(s′) = 0", "φ′ = 0")
    w, phi, nxt = _weights(rng, 4, 5), _features(rng, 5), _features(rng, 5)
    add(w, phi, int(np.argmax(w @ nxt)), -0.5, 0.95, nxt, 0.1, "a_tm1 is the greedy action at s′", "greedy next")
    phi, nxt = _features(rng, 6), _features(rng, 6)
    add(np.zeros((4, 6)), phi, 1, -0.5, 0.99, nxt, 0.5, "w = 0 (the start): δ = r", "w = 0")
    w, phi, nxt = _weights(rng, 6, 1), _features(rng, 1), _features(rng, 1)
    add(w, phi, not_greedy_next(w, nxt), -0.5, 0.99, nxt, 0.1, "a single feature", "F = 1")
    w, phi, nxt = _weights(rng, 4, 8, scale=20.0), _features(rng, 8), _features(rng, 8)
    add(w, phi, not_greedy_next(w, nxt), -0.5, 0.999, nxt, 0.05, "γ = 0.999, values near −1/(1 − γ)", "costs")
    return cases


def _sg_parts(w, phi_tm1, a_tm1, phi_t):
    return w[a_tm1] @ phi_tm1, w @ phi_t


def _sg_residual(w, phi_tm1, a_tm1, r_t, discount_t, phi_t, alpha):
    q, q_next = _sg_parts(w, phi_tm1, a_tm1, phi_t)
    best = int(np.argmax(q_next))
    delta = r_t + discount_t * q_next[best] - q
    w[a_tm1] += alpha * delta * phi_tm1
    w[best] -= alpha * delta * discount_t * phi_t
    return float(delta)


def _sg_no_features(w, phi_tm1, a_tm1, r_t, discount_t, phi_t, alpha):
    q, q_next = _sg_parts(w, phi_tm1, a_tm1, phi_t)
    delta = r_t + discount_t * q_next.max() - q
    w[a_tm1] += alpha * delta
    return float(delta)


def _sg_every_action(w, phi_tm1, a_tm1, r_t, discount_t, phi_t, alpha):
    q, q_next = _sg_parts(w, phi_tm1, a_tm1, phi_t)
    delta = r_t + discount_t * q_next.max() - q
    w += alpha * delta * phi_tm1
    return float(delta)


def _sg_next_features(w, phi_tm1, a_tm1, r_t, discount_t, phi_t, alpha):
    q, q_next = _sg_parts(w, phi_tm1, a_tm1, phi_t)
    delta = r_t + discount_t * q_next.max() - q
    w[a_tm1] += alpha * delta * phi_t
    return float(delta)


def _sg_no_discount(w, phi_tm1, a_tm1, r_t, discount_t, phi_t, alpha):
    q, q_next = _sg_parts(w, phi_tm1, a_tm1, phi_t)
    delta = r_t + q_next.max() - q
    w[a_tm1] += alpha * delta * phi_tm1
    return float(delta)


def _sg_same_action(w, phi_tm1, a_tm1, r_t, discount_t, phi_t, alpha):
    q, q_next = _sg_parts(w, phi_tm1, a_tm1, phi_t)
    delta = r_t + discount_t * q_next[a_tm1] - q
    w[a_tm1] += alpha * delta * phi_tm1
    return float(delta)


def _sg_max_at_current(w, phi_tm1, a_tm1, r_t, discount_t, phi_t, alpha):
    q = w[a_tm1] @ phi_tm1
    delta = r_t + discount_t * np.max(w @ phi_tm1) - q
    w[a_tm1] += alpha * delta * phi_tm1
    return float(delta)


def _sg_wrong_sign(w, phi_tm1, a_tm1, r_t, discount_t, phi_t, alpha):
    q, q_next = _sg_parts(w, phi_tm1, a_tm1, phi_t)
    delta = r_t + discount_t * q_next.max() - q
    w[a_tm1] -= alpha * delta * phi_tm1
    return float(delta)


def _sg_delta_after(w, phi_tm1, a_tm1, r_t, discount_t, phi_t, alpha):
    semi_gradient_q_update(w, phi_tm1, a_tm1, r_t, discount_t, phi_t, alpha)
    return float(r_t + discount_t * np.max(w @ phi_t) - w[a_tm1] @ phi_tm1)


_SG_MISTAKES = [
    Diagnostic(
        "residual_gradient",
        _sg_residual,
        "Took the gradient of the target too. You also move w[a*] of the next state's best action by −α δ γ φ(s′) "
        "(the full gradient of ½δ²: a residual-gradient method). Semi-gradient TD holds the target r + γ max Q(s′, ·) "
        "fixed, like a label: only ∇_w Q(s, a) = φ(s) in row a enters the step.",
    ),
    Diagnostic(
        "no_features",
        _sg_no_features,
        "Left out the features. You add α δ to every weight of w[a]; the gradient of Q(s, a) = w[a] @ φ(s) with "
        "respect to w[a] is φ(s), so the step is w[a] += α δ φ(s): each weight moves in proportion to how active "
        "its place cell is here.",
    ),
    Diagnostic(
        "updates_every_action",
        _sg_every_action,
        "Updated every action's weights. Only Q(s, a) of the action taken was measured; its gradient is φ(s) in row "
        "a_tm1 and zero in the other rows: w[a_tm1] += α δ φ(s).",
    ),
    Diagnostic(
        "next_state_features",
        _sg_next_features,
        "Stepped along φ(s′). The prediction being corrected is Q(s, a) = w[a] @ φ(s), so its gradient is φ(s) "
        "(phi_tm1), the features of the state where the action was taken, not those of the next state.",
    ),
    Diagnostic(
        "no_discount",
        _sg_no_discount,
        "Forgot the discount. Your target is r + max_b Q(s′, b); it is r + γ_t max_b Q(s′, b), with γ_t = 0 at the "
        "goal (nothing to bootstrap from) and γ otherwise.",
    ),
    Diagnostic(
        "same_action_next",
        _sg_same_action,
        "Bootstrapped from Q(s′, a_tm1). Q-learning's target takes the best action at s′, max_b w[b] @ φ(s′) "
        "(np.max(w @ phi_t)), whichever action was taken at s.",
    ),
    Diagnostic(
        "max_at_current_state",
        _sg_max_at_current,
        "The max is over the current state. You bootstrap from max_b w[b] @ φ(s) (phi_tm1); the target looks one "
        "step ahead: max_b w[b] @ φ(s′) with phi_t.",
    ),
    Diagnostic(
        "wrong_sign",
        _sg_wrong_sign,
        "Stepped the wrong way. With δ = target − Q(s, a), the step that moves Q(s, a) toward the target is "
        "w[a] += α δ φ(s); subtracting it moves Q away (minus the gradient of ½δ² is +δ φ(s)).",
    ),
    Diagnostic(
        "delta_after_update",
        _sg_delta_after,
        "Returned δ after the update. Return the TD error that drove the step, computed before w changed.",
    ),
]

SEMI_GRADIENT_Q_UPDATE = register(
    Exercise(
        name="semi_gradient_q_update",
        signature="semi_gradient_q_update(w, phi_tm1, a_tm1, r_t, discount_t, phi_t, alpha) -> δ",
        summary="w[a] += α δ φ(s) in place, δ = r + γ_t max_b w[b]·φ(s′) − w[a]·φ(s); returns δ",
        reference=semi_gradient_q_update,
        make_cases=_sg_cases,
        diagnostics=_SG_MISTAKES,
        in_place=("w",),
        returns="the TD error δ",
        rtol=_RTOL,
        atol=_ATOL,
        tag_hints={
            "terminal": "At the goal discount_t = 0: the target is the reward alone.",
            "blocked": "A blocked move leaves the robot where it was: φ(s′) = φ(s), but only row a_tm1 is updated.",
            "φ′ = 0": "With φ(s′) = 0 every Q(s′, ·) is 0, so the target is the reward.",
        },
        notebook=_NOTEBOOK,
    )
)


# =========================================================================== DQN's loss
_DQN_KEYS = ("q_tm1", "a_tm1", "r_t", "terminated_t", "q_t", "gamma")


def _t(values: Any, grad: bool = False) -> torch.Tensor:
    return torch.tensor(np.asarray(values, dtype=np.float64), dtype=torch.float64, requires_grad=grad)


def _q_values(rng: np.random.Generator, b: int, a: int) -> np.ndarray:
    """Network outputs around the paper's returns (−0.5 a step): around −5, two decimals, no ties in a row."""
    while True:
        q = np.round(rng.normal(-5.0, 3.0, size=(b, a)), 2)
        if all(len(np.unique(row)) == a for row in q):
            return q


def _dqn_cases(rng: np.random.Generator) -> list[Case]:
    cases: list[Case] = []

    def add(q, a, r, terminated, q_next, gamma, label, *tags) -> None:
        values = (_t(q, True), torch.as_tensor(np.asarray(a, dtype=np.int64)), _t(r), _t(terminated))
        values += (_t(q_next, True), float(gamma))
        cases.append(Case(dict(zip(_DQN_KEYS, values, strict=True)), label, frozenset(tags)))

    def costs(b: int) -> np.ndarray:
        return rng.choice([-0.5, -1.0], size=b)

    def not_best(q_next: np.ndarray) -> np.ndarray:
        return np.array([int(rng.choice(np.flatnonzero(row < row.max()))) for row in q_next])

    q, qn = _q_values(rng, 5, 8), _q_values(rng, 5, 8)
    add(q, not_best(qn), costs(5), np.zeros(5), qn, 0.99, "5 transitions, 8 actions, γ = 0.99", "costs")
    q, qn = _q_values(rng, 4, 3), _q_values(rng, 4, 3)
    add(q, not_best(qn), costs(4), np.zeros(4), qn, 0.9, "4 transitions, 3 actions, γ = 0.9", "costs")
    q, qn = _q_values(rng, 6, 4), _q_values(rng, 6, 4)
    r = costs(6)
    r[[1, 4]] = 10.0
    add(q, not_best(qn), r, [0, 1, 0, 0, 1, 0], qn, 0.99, "two of six reach the goal", "terminal")
    q, qn = _q_values(rng, 3, 4), _q_values(rng, 3, 4)
    add(q, not_best(qn), [10.0, 10.0, -0.5], np.ones(3), qn, 0.99, "terminal only: y = r", "terminal")
    q, qn = _q_values(rng, 3, 4), _q_values(rng, 3, 4)
    qn[:, 0] = qn[:, 2] = qn.max(axis=1) + 0.5
    add(q, [0, 2, 1], costs(3), np.zeros(3), qn, 0.99, "two actions tie for max Q′(s′, ·)", "ties")
    q, qn = _q_values(rng, 4, 4), _q_values(rng, 4, 4)
    add(q, qn.argmax(axis=1), costs(4), np.zeros(4), qn, 0.95, "a_tm1 is the best action at s′", "greedy next")
    q, qn = _q_values(rng, 1, 8), _q_values(rng, 1, 8)
    add(q, not_best(qn), [-0.5], [0.0], qn, 0.99, "a single transition", "B = 1")
    q, qn = _q_values(rng, 2, 8), _q_values(rng, 2, 8)
    add(q, not_best(qn), [-0.5, -1.0], [0.0, 0.0], qn, 0.99, "cut by the time limit (terminated 0)", "truncated")
    return cases


def _dqn_prediction(q_tm1, a_tm1):
    return q_tm1.gather(-1, a_tm1.unsqueeze(-1)).squeeze(-1)


def _dqn_not_detached(q_tm1, a_tm1, r_t, terminated_t, q_t, gamma):
    target = r_t + gamma * (1.0 - terminated_t) * q_t.amax(dim=-1)
    return 0.5 * (target - _dqn_prediction(q_tm1, a_tm1)) ** 2


def _dqn_bootstrapped_terminal(q_tm1, a_tm1, r_t, terminated_t, q_t, gamma):
    target = r_t + gamma * q_t.detach().amax(dim=-1)
    return 0.5 * (target - _dqn_prediction(q_tm1, a_tm1)) ** 2


def _dqn_terminal_zero(q_tm1, a_tm1, r_t, terminated_t, q_t, gamma):
    target = (1.0 - terminated_t) * (r_t + gamma * q_t.detach().amax(dim=-1))
    return 0.5 * (target - _dqn_prediction(q_tm1, a_tm1)) ** 2


def _dqn_same_action(q_tm1, a_tm1, r_t, terminated_t, q_t, gamma):
    target = r_t + gamma * (1.0 - terminated_t) * _dqn_prediction(q_t.detach(), a_tm1)
    return 0.5 * (target - _dqn_prediction(q_tm1, a_tm1)) ** 2


def _dqn_max_prediction(q_tm1, a_tm1, r_t, terminated_t, q_t, gamma):
    target = r_t + gamma * (1.0 - terminated_t) * q_t.detach().amax(dim=-1)
    return 0.5 * (target - q_tm1.amax(dim=-1)) ** 2


def _dqn_no_half(q_tm1, a_tm1, r_t, terminated_t, q_t, gamma):
    return 2.0 * dqn_loss(q_tm1, a_tm1, r_t, terminated_t, q_t, gamma)


def _dqn_td_error(q_tm1, a_tm1, r_t, terminated_t, q_t, gamma):
    target = r_t + gamma * (1.0 - terminated_t) * q_t.detach().amax(dim=-1)
    return target - _dqn_prediction(q_tm1, a_tm1)


_DQN_MISTAKES = [
    Diagnostic(
        "target_not_detached",
        _dqn_not_detached,
        "The target is not detached. Gradient flows from the loss into q_t, the target network's output, so "
        "backward() would move Q′(s′, ·) toward Q(s, a) as well as Q(s, a) toward the target. The target y is a "
        "fixed label: compute it from q_t.detach() (or under torch.no_grad()).",
    ),
    Diagnostic(
        "bootstrapped_terminal",
        _dqn_bootstrapped_terminal,
        "Bootstrapped from a terminal state. Where terminated_t = 1 the robot reached the goal: nothing follows, so "
        "y = r there. Multiply the bootstrap by γ(1 − terminated_t); a time-limit cut (terminated 0) still "
        "bootstraps.",
    ),
    Diagnostic(
        "terminal_zero",
        _dqn_terminal_zero,
        "Dropped the reward of terminal transitions. Your target is 0 where terminated_t = 1, but the goal's reward "
        "was received: y = r there; only the bootstrap term is multiplied by (1 − terminated_t).",
    ),
    Diagnostic(
        "same_action_next",
        _dqn_same_action,
        "Bootstrapped from Q′(s′, a_tm1). DQN's target takes the best action at s′ by the target network, "
        "max_b Q′(s′, b) (q_t.amax(-1)), whichever action was taken at s.",
    ),
    Diagnostic(
        "max_for_prediction",
        _dqn_max_prediction,
        "Used max_b Q(s, b) as the prediction. The loss corrects the value of the action that was taken: "
        "Q(s, a_tm1) = q_tm1.gather(-1, a_tm1.unsqueeze(-1)).squeeze(-1).",
    ),
    Diagnostic(
        "no_half",
        _dqn_no_half,
        "Left out the ½. This exercise's loss is ½(y − Q(s, a))², whose gradient with respect to Q(s, a) is "
        "−(y − Q(s, a)), minus the TD error, exactly the semi-gradient step of exercise 2.",
    ),
    Diagnostic(
        "td_error_not_squared",
        _dqn_td_error,
        "Returned the TD error, not the loss. Minimising y − Q(s, a) would push Q up without bound; the loss is the "
        "squared error ½(y − Q(s, a))².",
    ),
]

DQN_LOSS = register(
    Exercise(
        name="dqn_loss",
        signature="dqn_loss(q_tm1, a_tm1, r_t, terminated_t, q_t, gamma) -> loss (B,)",
        summary="½(y − Q(s, a))² per transition, y = r + γ(1 − terminated) max_b Q′(s′, b), y detached",
        reference=dqn_loss,
        make_cases=_dqn_cases,
        diagnostics=_DQN_MISTAKES,
        returns="the loss",
        rtol=_RTOL,
        atol=_ATOL,
        gradients=("q_tm1", "q_t"),
        tie_invariant=("q_t",),
        tag_hints={
            "terminal": "At the goal nothing follows: the target is the reward alone.",
            "ties": "Tied maxima of Q′(s′, ·) give the same max; any of them may be taken.",
        },
        notebook=_NOTEBOOK,
    )
)

check_linear_epsilon_greedy = make_checker(LINEAR_EPSILON_GREEDY)
check_semi_gradient_q_update = make_checker(SEMI_GRADIENT_Q_UPDATE)
check_dqn_loss = make_checker(DQN_LOSS)
