r"""Exercises of notebooks 02 (options and SMDPs) and 03 (intra-option learning).

===============================  ===================================================================
``option_model``                 ``(r^o, p^o)`` of one Markov option: ``(I − γ P_π C) r = r_π`` and
                                 ``(I − γ P_π C) p = γ P_π B`` (``C = diag(1 − β)``, ``B = diag(β)``)
``smdp_q_update``                ``Q(s,o) += α (Σ_i γ^i r_i + γ^k max_{o′ ∈ O_s′} Q(s′,o′) − Q(s,o))``
                                 in place (``0`` for ``γ^k`` when the episode terminated), returns δ
``intra_option_q_update``        for every option consistent with ``(s, a)``:
                                 ``Q(s,o) += α (r + γ_t U(s′,o) − Q(s,o))``, returns how many changed
``intra_option_model_update``    the intra-option update of the models ``r^o``, ``p^o`` (optional)
===============================  ===================================================================

Shapes follow the library (:mod:`hrl_teach.tabular.options`, :mod:`~hrl_teach.tabular.smdp`,
:mod:`~hrl_teach.tabular.intra_option`): ``P`` ``(S, A, S)``, ``R`` ``(S, A)``, an option's
``policy`` ``(S, A)`` and ``termination`` ``(S,)``; the option tables ``q`` ``(S, O)``; the
options stacked as ``initiation`` ``(O, S)`` bool, ``action`` ``(O, S)`` int (−1 where the option
never acts) and ``termination`` ``(O, S)``, as in :class:`~hrl_teach.tabular.options.OptionArrays`.
The references call the library's own functions, wrapped to the exercise's signature where the
exercise asks the student for a step the library's caller does (the discounted reward of an
option's ``k`` rewards, ``γ^k``, the terminal discount).

The cases are tiny random MDPs (3–6 states, 2–3 actions) with random deterministic options and
initiation sets, absorbing terminal states and terminal transitions among them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hrl_teach.homework.core import Case, Diagnostic, Exercise, make_checker, register
from hrl_teach.tabular.intra_option import intra_option_model_update as _library_intra_option_model_update
from hrl_teach.tabular.intra_option import intra_option_q_update as _library_intra_option_q_update
from hrl_teach.tabular.options import Option
from hrl_teach.tabular.options import option_model as _library_option_model
from hrl_teach.tabular.smdp import smdp_q_learning_update as _library_smdp_q_learning_update

__all__ = [
    "INTRA_OPTION_MODEL_UPDATE",
    "INTRA_OPTION_Q_UPDATE",
    "OPTION_MODEL",
    "SMDP_Q_UPDATE",
    "check_intra_option_model_update",
    "check_intra_option_q_update",
    "check_option_model",
    "check_smdp_q_update",
    "intra_option_model_update",
    "intra_option_q_update",
    "option_model",
    "smdp_q_update",
]

_NOTEBOOK_02 = "notebooks/02_options_and_smdp.ipynb"
_NOTEBOOK_03 = "notebooks/03_intra_option_learning.ipynb"


# =========================================================================== references
def option_model(
    P: np.ndarray, R: np.ndarray, gamma: float, policy: np.ndarray, termination: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``(r, p)``: the reward part ``r^o`` ``(S,)`` and the discounted transition part ``p^o`` ``(S, S)``.

    The library's :func:`hrl_teach.tabular.options.option_model` on the option with this
    ``policy`` ``(S, A)`` and ``termination`` ``(S,)`` (the initiation set does not enter the model).
    """
    termination = np.asarray(termination, dtype=np.float64)
    option = Option(np.ones(termination.shape[0], dtype=bool), policy, termination)
    return _library_option_model(P, R, gamma, option)


def smdp_q_update(
    q: np.ndarray,
    s_tm1: int,
    o_tm1: int,
    rewards: np.ndarray,
    gamma: float,
    terminated: bool,
    s_t: int,
    available_t: np.ndarray,
    alpha: float,
) -> float:
    """SMDP Q-learning after option ``o_tm1`` ran ``k = len(rewards)`` steps from ``s_tm1`` to ``s_t``; returns δ.

    ``r = Σ_i γ^i rewards[i]``, ``discount = 0`` if the episode terminated else ``γ^k``, then the
    library's :func:`hrl_teach.tabular.smdp.smdp_q_learning_update`.
    """
    rewards = np.asarray(rewards, dtype=np.float64)
    k = rewards.shape[0]
    r = float(np.sum(rewards * float(gamma) ** np.arange(k)))
    discount = 0.0 if terminated else float(gamma) ** k
    available = np.asarray(available_t, dtype=np.bool_)
    return float(_library_smdp_q_learning_update(q, int(s_tm1), int(o_tm1), r, discount, int(s_t), available, alpha))


def intra_option_q_update(
    q: np.ndarray,
    s_tm1: int,
    o_tm1: int,
    a_tm1: int,
    r_t: float,
    discount_t: float,
    s_t: int,
    initiation: np.ndarray,
    action: np.ndarray,
    termination: np.ndarray,
    alpha: float,
) -> int:
    """Intra-option Q-learning after one step; updates ``q`` in place and returns how many options changed.

    ``o_tm1`` is the option the behaviour was executing (−1: none); intra-option learning does
    not need it. The library's :func:`hrl_teach.tabular.intra_option.intra_option_q_update`.
    """
    return int(
        _library_intra_option_q_update(
            q, int(s_tm1), int(a_tm1), float(r_t), float(discount_t), int(s_t), initiation, action, termination, alpha
        )
    )


def intra_option_model_update(
    r_model: np.ndarray,
    p_model: np.ndarray,
    s_tm1: int,
    a_tm1: int,
    r_t: float,
    gamma: float,
    s_t: int,
    action: np.ndarray,
    termination: np.ndarray,
    alpha: float,
) -> int:
    """Intra-option model learning after one step, in place; returns how many options changed.

    The library's :func:`hrl_teach.tabular.intra_option.intra_option_model_update`.
    """
    return int(
        _library_intra_option_model_update(
            r_model, p_model, int(s_tm1), int(a_tm1), float(r_t), float(gamma), int(s_t), action, termination, alpha
        )
    )


# =========================================================================== random MDPs and options
def _random_mdp(
    rng: np.random.Generator, n_states: int, n_actions: int, *, terminal: bool = False, deterministic: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """``(P, R)`` of a random MDP; with ``terminal`` the last state is absorbing with reward 0 (a goal)."""
    if deterministic:
        P = np.zeros((n_states, n_actions, n_states))
        nxt = rng.integers(n_states, size=(n_states, n_actions))
        P[np.arange(n_states)[:, None], np.arange(n_actions)[None, :], nxt] = 1.0
    else:
        P = rng.dirichlet(np.ones(n_states), size=(n_states, n_actions))
    R = np.round(rng.normal(size=(n_states, n_actions)), 2)
    if terminal:
        g = n_states - 1
        P[g] = 0.0
        P[g, :, g] = 1.0
        R[g] = 0.0
    return P, R


def _one_hot(actions: np.ndarray, n_actions: int) -> np.ndarray:
    probs = np.zeros((actions.shape[0], n_actions))
    probs[np.arange(actions.shape[0]), actions] = 1.0
    return probs


def _always_stops(P: np.ndarray, policy: np.ndarray, termination: np.ndarray) -> bool:
    """Whether the option stops with probability 1 from every state (so the undiscounted variants are finite)."""
    P_pi = np.einsum("sa,sat->st", policy, P)
    go_on = P_pi * (1.0 - termination)[None, :]
    return bool(np.max(np.abs(np.linalg.eigvals(go_on))) < 0.999)


def _model_case_arrays(
    rng: np.random.Generator,
    n_states: int,
    n_actions: int,
    *,
    terminal: bool = False,
    deterministic: bool = False,
    beta: str = "binary",
    stochastic_policy: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(P, R, policy, termination)`` of a random MDP and an option that stops with probability 1."""
    for _ in range(1000):
        P, R = _random_mdp(rng, n_states, n_actions, terminal=terminal, deterministic=deterministic)
        if stochastic_policy:
            policy = rng.dirichlet(np.ones(n_actions), size=n_states)
        else:
            policy = _one_hot(rng.integers(n_actions, size=n_states), n_actions)
        if beta == "binary":
            termination = (rng.random(n_states) < 0.4).astype(float)
        elif beta == "long":
            termination = np.zeros(n_states)
            termination[rng.integers(n_states)] = 1.0
        elif beta == "rare":  # stops with probability 1–3 % per step: ~50 steps on average
            termination = np.round(rng.uniform(0.01, 0.03, size=n_states), 3)
        else:  # fractional
            termination = np.round(rng.uniform(0.1, 0.9, size=n_states), 2)
        if terminal:
            termination[-1] = 1.0  # the option stops at the goal
        if 0 < termination.sum() and (termination < 1).any() and _always_stops(P, policy, termination):
            return P, R, policy, termination
    raise RuntimeError("could not draw an option that stops")  # pragma: no cover - the draws above succeed


# =========================================================================== option model: cases
def _option_model_cases(rng: np.random.Generator) -> list[Case]:
    cases = []

    def add(arrays: tuple, gamma: float, label: str, *tags: str) -> None:
        P, R, policy, termination = arrays
        kwargs = {"P": P, "R": R, "gamma": gamma, "policy": policy, "termination": termination}
        cases.append(Case(kwargs, label, frozenset(tags)))

    add(_model_case_arrays(rng, 4, 2), 0.9, "random MDP, 4 states, 2 actions, β ∈ {0, 1}, γ = 0.9")
    add(_model_case_arrays(rng, 5, 3), 0.95, "random MDP, 5 states, 3 actions, β ∈ {0, 1}, γ = 0.95")
    add(
        _model_case_arrays(rng, 5, 2, terminal=True),
        0.9,
        "state 4 terminal (absorbing, reward 0), the option stops there, γ = 0.9",
        "terminal",
    )
    add(
        _model_case_arrays(rng, 5, 3, deterministic=True, terminal=True),
        0.9,
        "deterministic MDP with a terminal state, γ = 0.9",
        "terminal",
    )
    add(
        _model_case_arrays(rng, 4, 3, beta="fractional"),
        0.8,
        "β(s) strictly between 0 and 1, γ = 0.8",
        "fractional β",
    )
    add(
        _model_case_arrays(rng, 4, 2, stochastic_policy=True),
        0.9,
        "a stochastic option policy π(a|s), γ = 0.9",
        "stochastic π",
    )
    add(_model_case_arrays(rng, 6, 2, beta="long"), 0.99, "a long option (β = 1 in one state only), γ = 0.99")
    P, R = _random_mdp(rng, 4, 3)
    a = int(rng.integers(3))
    add(
        (P, R, _one_hot(np.full(4, a), 3), np.ones(4)),
        0.9,
        f"a primitive option (always action {a}, β ≡ 1)",
        "primitive",
    )
    add(_model_case_arrays(rng, 3, 2), 0.0, "γ = 0", "γ = 0")
    # A long horizon: a sum or a loop cut after a fixed number of steps (100) is still far from the model.
    P, R, policy, termination = _model_case_arrays(rng, 5, 2, beta="rare", stochastic_policy=True)
    add(
        (P, -np.abs(R) - 0.5, policy, termination),
        0.995,
        "an option that rarely stops (β ≈ 0.02: ~50 steps), every reward a cost, γ = 0.995",
        "long horizon",
    )
    return cases


# =========================================================================== option model: known mistakes
def _policy_parts(P: np.ndarray, R: np.ndarray, policy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.einsum("sa,sat->st", policy, P), (policy * R).sum(axis=1)


def _model_variant(
    *, p_gamma: str = "both", beta_at: str = "arrival", swap: bool = False, one_step: bool = False
) -> Any:
    """``option_model`` with one thing changed (see the diagnostics below)."""

    def variant(P, R, gamma, policy, termination):
        P_pi, r_pi = _policy_parts(P, R, policy)
        beta = np.asarray(termination, dtype=float)
        stop, go_on = (1.0 - beta, beta) if swap else (beta, 1.0 - beta)
        eye = np.eye(beta.shape[0])
        if one_step:
            return r_pi, gamma * P_pi * stop[None, :]
        if beta_at == "before_acting":  # stops in s before acting there: r_s = (1 − β(s)) [r_π(s) + γ P_π r]
            system = eye - gamma * go_on[:, None] * P_pi
            return np.linalg.solve(system, go_on * r_pi), np.linalg.solve(system, np.diag(stop))
        if beta_at == "departure":  # β of the state the step leaves: diag(β) P_π instead of P_π diag(β)
            go_on_m, stop_m = go_on[:, None] * P_pi, stop[:, None] * P_pi
        else:
            go_on_m, stop_m = P_pi * go_on[None, :], P_pi * stop[None, :]
        reward = np.linalg.solve(eye - gamma * go_on_m, r_pi)
        if p_gamma == "both":
            transition = np.linalg.solve(eye - gamma * go_on_m, gamma * stop_m)
        elif p_gamma == "none":  # the undiscounted stopping distribution Σ_k p(s′, k)
            transition = np.linalg.solve(eye - go_on_m, stop_m)
        else:  # "continuation": Σ_k p(s′, k) γ^(k−1)
            transition = np.linalg.solve(eye - gamma * go_on_m, stop_m)
        return reward, transition

    return variant


def _undiscounted_reward(P, R, gamma, policy, termination):
    """Total (undiscounted) reward until the option stops; p^o as it should be."""
    P_pi, r_pi = _policy_parts(P, R, policy)
    beta = np.asarray(termination, dtype=float)
    n = beta.shape[0]
    reward = np.linalg.solve(np.eye(n) - P_pi * (1.0 - beta)[None, :], r_pi)
    system = np.eye(n) - gamma * P_pi * (1.0 - beta)[None, :]
    return reward, np.linalg.solve(system, gamma * P_pi * beta[None, :])


_OPTION_MODEL_MISTAKES = [
    Diagnostic(
        "no_discount_in_p",
        _model_variant(p_gamma="none"),
        "Forgot the discount inside p^o. Your p^o is the plain probability of stopping in s′, "
        "Σ_k p(s′, k); the model folds the discount in: p^o_{ss′} = Σ_k p(s′, k) γ^k, so "
        "(I − γ P_π C) p = γ P_π B, with γ on both the continuation and the last step. Then planning needs "
        "no separate γ^k: Q(s, o) = r^o_s + Σ_s′ p^o_{ss′} V(s′).",
    ),
    Diagnostic(
        "p_one_gamma_short",
        _model_variant(p_gamma="continuation"),
        "One factor γ short in p^o. You discount the steps the option goes on, but not the step on which it "
        "stops: your p^o is Σ_k p(s′, k) γ^(k−1). The right-hand side is γ P_π B, not P_π B: arriving in s′ "
        "takes a step too.",
    ),
    Diagnostic(
        "summed_rewards",
        _undiscounted_reward,
        "Summed the rewards instead of discounting them. Your r^o is the expected total reward until the "
        "option stops; r^o_s = E[r_1 + γ r_2 + … + γ^(k−1) r_k], so the continuation is discounted: "
        "(I − γ P_π C) r = r_π.",
    ),
    Diagnostic(
        "beta_of_departure_state",
        _model_variant(beta_at="departure"),
        "Used β of the state the step starts from. An option decides whether to stop on arriving in x, with "
        "β(x): the continuation is P_π(s, x)(1 − β(x)), i.e. P_π @ diag(1 − β) (each column x scaled), not "
        "diag(1 − β) @ P_π (each row s scaled). With broadcasting: P_pi * (1 - beta)[None, :].",
    ),
    Diagnostic(
        "stops_before_acting",
        _model_variant(beta_at="before_acting"),
        "Checked β before acting. In your model an option started in s may stop there without taking a step "
        "(with probability β(s)). A started option always takes its first action; β is checked after each step, "
        "in the state it arrives in: r^o_s = r_π(s) + γ Σ_x P_π(s, x)(1 − β(x)) r^o_x.",
    ),
    Diagnostic(
        "swapped_beta",
        _model_variant(swap=True),
        "Swapped β and 1 − β. β(x) is the probability of *stopping* in x: the option goes on with "
        "probability 1 − β(x) (C = diag(1 − β) in the system) and stops with β(x) (B = diag(β) on the right).",
    ),
    Diagnostic(
        "one_step_model",
        _model_variant(one_step=True),
        "Stopped after one step. Your model is that of one action: r_π and γ P_π B. The option goes on with "
        "probability 1 − β(x) after arriving in x, so r^o and p^o solve linear systems: (I − γ P_π C) r = r_π, "
        "(I − γ P_π C) p = γ P_π B (np.linalg.solve).",
    ),
]


# =========================================================================== SMDP Q-learning: cases
def _smdp_cases(rng: np.random.Generator) -> list[Case]:
    n_s, n_o = 6, 4
    cases = []

    def table() -> np.ndarray:
        return np.round(rng.normal(size=(n_s, n_o)), 2)

    def add(q, s, o, rewards, gamma, terminated, s_next, available, alpha, label, *tags):
        kwargs = {
            "q": q,
            "s_tm1": s,
            "o_tm1": o,
            "rewards": np.asarray(rewards),
            "gamma": gamma,
            "terminated": terminated,
            "s_t": s_next,
            "available_t": np.asarray(available, dtype=bool),
            "alpha": alpha,
        }
        cases.append(Case(kwargs, label, frozenset(tags)))

    def rewards(k: int) -> np.ndarray:
        return np.round(rng.normal(size=k), 2)

    def hide_best(q: np.ndarray, s_next: int, available: list[bool], o_tm1: int) -> None:
        """The best entry of q[s_next] belongs to an unavailable option; q[s_next, o_tm1] is not the best available."""
        hidden = [o for o in range(n_o) if not available[o]]
        q[s_next, hidden[0]] = q[s_next].max() + 1.5
        shown = [o for o in range(n_o) if available[o]]
        if o_tm1 in shown and len(shown) > 1:
            q[s_next, o_tm1] = min(q[s_next, o] for o in shown) - 0.5

    q = table()
    avail = [True, False, True, True]
    hide_best(q, 4, avail, 2)
    add(q, 1, 2, rewards(3), 0.9, False, 4, avail, 0.5, "an option that ran k = 3 steps, γ = 0.9, α = 0.5")
    q = table()
    avail = [False, True, True, False]
    hide_best(q, 2, avail, 0)
    add(q, 0, 0, rewards(5), 0.95, False, 2, avail, 0.1, "k = 5 steps, γ = 0.95, α = 0.1")
    q = table()
    avail = [True, True, False, True]
    hide_best(q, 0, avail, 3)
    add(q, 5, 3, rewards(2), 0.8, False, 0, avail, 0.3, "k = 2 steps, γ = 0.8, α = 0.3")
    q = table()
    avail = [True, False, True, True]
    hide_best(q, 3, avail, 1)
    add(q, 2, 1, rewards(1), 0.9, False, 3, avail, 0.5, "a one-step option (k = 1, a primitive action)", "k = 1")
    q = table()
    q[3] += 2.0  # a next state worth a lot: bootstrapping from it would show
    add(q, 2, 1, rewards(2), 0.9, True, 3, [True, True, True, True], 0.5, "the episode terminated", "terminal")
    q = table()
    q[5] += 2.0
    add(
        q,
        4,
        0,
        rewards(4),
        0.9,
        True,
        5,
        [False] * n_o,
        0.2,
        "terminated in a goal where no option is available",
        "terminal",
    )
    q = table()
    avail = [True, True, True, False]
    q[1, 2] = q[1].max() + 1.0  # the option that ran is the best one in its own start state
    add(q, 1, 2, rewards(3), 0.9, False, 1, avail, 0.5, "the option came back to where it started", "self-loop")
    add(np.zeros((n_s, n_o)), 3, 1, np.array([0, 0, 1]), 0.9, False, 4, [True] * n_o, 0.5, "integer rewards", "ints")
    q = table()
    avail = [True, True, False, True]
    hide_best(q, 2, avail, 0)
    add(q, 0, 0, rewards(4), 1.0, False, 2, avail, 0.5, "γ = 1 (undiscounted), k = 4", "γ = 1")
    # Every reward a cost, so every Q is negative: a max that starts at 0 (or counts an unavailable option as 0)
    # shows; a long option at γ = 0.99 tells γ^k from γ^(k−1).
    costs = -np.round(rng.uniform(0.5, 1.5, size=12), 2)
    q = -np.round(rng.uniform(5.0, 20.0, size=(n_s, n_o)), 2)
    add(
        q,
        2,
        1,
        costs,
        0.99,
        False,
        5,
        [True] * n_o,
        0.5,
        "every reward a cost, all options available, k = 12, γ = 0.99",
        "all costs",
    )
    q = -np.round(rng.uniform(5.0, 20.0, size=(n_s, n_o)), 2)
    add(
        q,
        4,
        3,
        costs[:6],
        0.99,
        False,
        1,
        [True, False, True, True],
        0.5,
        "every reward a cost, option 1 unavailable in s′, k = 6, γ = 0.99",
        "all costs",
    )
    return cases


# =========================================================================== SMDP Q-learning: known mistakes
def _smdp_variant(
    *,
    reward: str = "discounted",
    bootstrap: str = "gamma_k",
    value: str = "max_available",
    terminal: bool = True,
    update: str = "standard",
    returns: str = "td",
) -> Any:
    def variant(q, s_tm1, o_tm1, rewards, gamma, terminated, s_t, available_t, alpha):
        rewards = np.asarray(rewards, dtype=float)
        k = rewards.shape[0]
        if reward == "summed":
            r = rewards.sum()
        elif reward == "first_discounted":
            r = np.sum(rewards * gamma ** np.arange(1, k + 1))
        else:
            r = np.sum(rewards * gamma ** np.arange(k))
        discount = {"gamma": gamma, "gamma_k_minus_1": gamma ** (k - 1)}.get(bootstrap, gamma**k)
        if terminal and terminated:
            discount = 0.0
        row = q[s_t]
        if value == "max_all":
            v = row.max()
        elif value == "same_option":
            v = row[o_tm1]
        elif value == "unavailable_zero":  # np.where(available_t, row, 0).max()
            v = np.where(available_t, row, 0.0).max()
        else:
            v = row[available_t].max() if available_t.any() else 0.0
            v = max(v, 0.0) if value == "max_from_zero" else v
        target = r + discount * v
        td = target - q[s_tm1, o_tm1]
        if update == "replace":
            q[s_tm1, o_tm1] = target
        else:
            q[s_tm1, o_tm1] += alpha * td
        return target if returns == "target" else td

    return variant


_SMDP_MISTAKES = [
    Diagnostic(
        "gamma_not_gamma_k",
        _smdp_variant(bootstrap="gamma"),
        "Used γ instead of γ^k. The option ran k = len(rewards) steps, so the value of where it stopped is "
        "k steps away: target = r + γ^k max_{o′ ∈ O_s′} Q(s′, o′). Bootstrapping with γ values a long option "
        "as if it took one step.",
    ),
    Diagnostic(
        "gamma_k_minus_1",
        _smdp_variant(bootstrap="gamma_k_minus_1"),
        "Used γ^(k−1) instead of γ^k. After k steps the option's last reward was discounted by γ^(k−1), and the "
        "state it stopped in is one step further: target = r + γ^k max_{o′ ∈ O_s′} Q(s′, o′) with k = "
        "len(rewards) (a one-step option bootstraps with γ, not 1).",
    ),
    Diagnostic(
        "summed_rewards",
        _smdp_variant(reward="summed"),
        "Summed the rewards without discounting them. The option's reward is r = r_1 + γ r_2 + … + γ^(k−1) r_k, "
        "the discounted return of its k steps (the i-th reward, counting from 0, gets γ^i).",
    ),
    Diagnostic(
        "first_reward_discounted",
        _smdp_variant(reward="first_discounted"),
        "Discounted the first reward too. The reward of the first step is not discounted: "
        "r = r_1 + γ r_2 + … + γ^(k−1) r_k, i.e. Σ_i γ^i rewards[i] with i = 0, 1, …, k − 1.",
    ),
    Diagnostic(
        "max_over_all_options",
        _smdp_variant(value="max_all"),
        "Took the max over all options, not those available in s′. The next decision is made among the options "
        "that can start in s′, O_s′ = {o′ : available_t[o′]}: use max over q[s_t][available_t]. An unavailable "
        "option's entry is never learned and must not leak into the target.",
    ),
    Diagnostic(
        "max_from_zero",
        _smdp_variant(value="max_from_zero"),
        "Started the maximum at 0. Your max over the available options never goes below 0 (best = 0 before the "
        "loop), but where every reward is a cost every Q(s′, o′) is negative and the best is still negative. "
        "Start from -np.inf (or take q[s_t][available_t].max()).",
    ),
    Diagnostic(
        "unavailable_as_zero",
        _smdp_variant(value="unavailable_zero"),
        "Masked unavailable options with 0, not −∞. np.where(available_t, q[s_t], 0).max() lets an unavailable "
        "option count as worth 0, which beats every available one when all values are costs. Mask with -np.inf, "
        "or take q[s_t][available_t].max().",
    ),
    Diagnostic(
        "bootstrap_at_terminal",
        _smdp_variant(terminal=False),
        "Bootstrapped from a terminal state. When the episode terminated during the option, s′ has no future: "
        "the target is r alone (discount 0). An option's own termination β is different: it only ends the "
        "decision, and the target bootstraps with γ^k.",
    ),
    Diagnostic(
        "same_option_next",
        _smdp_variant(value="same_option"),
        "Bootstrapped from Q(s′, o), the option that just ended. The option has stopped; in s′ the agent picks "
        "a new one, and Q-learning takes the best: max_{o′ ∈ O_s′} Q(s′, o′).",
    ),
    Diagnostic(
        "replaced_by_target",
        _smdp_variant(update="replace"),
        "Replaced Q(s, o) by the target. Move it a fraction α of the way: Q(s, o) ← Q(s, o) + α (target − Q(s, o)).",
    ),
    Diagnostic(
        "returned_target",
        _smdp_variant(returns="target"),
        "Returned the target instead of the TD error. The table is updated correctly; return "
        "δ = target − Q(s, o), computed before the update.",
    ),
]


# =========================================================================== intra-option Q-learning: cases
_N_O, _N_S, _N_A = 4, 6, 3


def _intra_option_arrays(
    rng: np.random.Generator, s: int, a: int, s_next: int, *, fractional: bool = False
) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, int]]:
    """Random ``(initiation, action, termination)`` of 4 options with roles at the transition ``(s, a) → s_next``.

    Options (before a random relabelling): 0 consistent, ``s`` in its initiation set, β(s) = 1, β(s′) = 0;
    1 consistent, ``s`` in its domain but *not* its initiation set (β(s) = 0), β(s′) = 1; 2 acts in ``s``
    but with another action; 3 never acts in ``s`` (outside its domain). ``s′`` is outside the
    initiation set of 2, inside those of 0 and 1.
    """
    initiation = rng.random((_N_O, _N_S)) < 0.6
    termination = (rng.random((_N_O, _N_S)) < 0.5).astype(float)
    if fractional:
        termination = np.round(rng.uniform(0.1, 0.9, size=(_N_O, _N_S)), 2)
    actions = rng.integers(_N_A, size=(_N_O, _N_S))
    actions[[0, 1], s] = a
    actions[2, s] = (a + 1 + int(rng.integers(_N_A - 1))) % _N_A
    initiation[0, s], initiation[1, s], initiation[3, s] = True, False, False
    termination[2, s], termination[3, s] = 0.0, 1.0
    if s_next != s:
        hi, lo = (0.75, 0.25) if fractional else (1.0, 0.0)
        termination[0, s], termination[0, s_next] = hi, lo
        termination[1, s], termination[1, s_next] = lo, hi
    else:
        termination[1, s] = 0.0
    initiation[[0, 1], s_next] = True
    initiation[2, s_next] = False
    domain = initiation | (termination < 1.0)
    actions = np.where(domain, actions, -1)
    perm = rng.permutation(_N_O)
    roles = {"consistent_in_I": 0, "consistent_not_in_I": 1, "inconsistent": 2, "outside": 3}
    inverse = np.argsort(perm)
    return (
        initiation[perm],
        actions[perm],
        termination[perm],
        {k: int(inverse[v]) for k, v in roles.items()},
    )


def _intra_cases(rng: np.random.Generator) -> list[Case]:
    cases = []

    def add(q, s, o_run, a, r, discount, s_next, arrays, alpha, label, *tags):
        initiation, action, termination = arrays
        kwargs = {
            "q": q,
            "s_tm1": s,
            "o_tm1": o_run,
            "a_tm1": a,
            "r_t": r,
            "discount_t": discount,
            "s_t": s_next,
            "initiation": initiation,
            "action": action,
            "termination": termination,
            "alpha": alpha,
        }
        cases.append(Case(kwargs, label, frozenset(tags)))

    def table(arrays, s_next, roles) -> np.ndarray:
        q = np.round(rng.normal(size=(_N_S, _N_O)), 2)
        q[s_next, roles["inconsistent"]] = q[s_next].max() + 1.5  # unavailable in s′, and the largest there
        return q

    for s, a, s_next, run, gamma, alpha, label in [
        (1, 0, 4, "none", 0.9, 0.5, "random behaviour (no option running), γ = 0.9"),
        (0, 2, 3, "consistent_in_I", 0.9, 0.25, "the behaviour was running a consistent option"),
        (5, 1, 2, "consistent_not_in_I", 0.99, 0.5, "running an option that could not have started here"),
        (3, 1, 0, "none", 0.8, 1.0, "α = 1"),
    ]:
        arrays = _intra_option_arrays(rng, s, a, s_next)
        roles = arrays[3]
        o_run = -1 if run == "none" else roles[run]
        q = table(arrays, s_next, roles)
        add(q, s, o_run, a, float(np.round(rng.normal(), 2)), gamma, s_next, arrays[:3], alpha, label)
    arrays = _intra_option_arrays(rng, 2, 0, 5)
    q = table(arrays, 5, arrays[3])
    q[5] += 2.0
    add(q, 2, -1, 0, 1.0, 0.0, 5, arrays[:3], 0.5, "a terminal transition, discount_t = 0", "terminal")
    arrays = _intra_option_arrays(rng, 4, 2, 1, fractional=True)
    q = table(arrays, 1, arrays[3])
    add(q, 4, -1, 2, -0.5, 0.9, 1, arrays[:3], 0.5, "β(s) strictly between 0 and 1", "fractional β")
    # a self-loop: the option updated first is the best available in s, and the other bootstraps from that max
    arrays = _intra_option_arrays(rng, 3, 1, 3)
    initiation, action, termination, roles = arrays
    first, second = sorted([roles["consistent_in_I"], roles["consistent_not_in_I"]])
    initiation[[first, second], 3] = True  # both available in s, so the first's new value enters the max
    termination[first, 3], termination[second, 3] = 0.0, 1.0  # the second bootstraps from max_o′ Q(s, o′)
    q = table(arrays, 3, roles)
    q[3, roles["inconsistent"]] = q[3].min() - 1.0
    q[3, first] = q[3].max() + 1.0
    add(q, 3, -1, 1, 0.3, 0.9, 3, (initiation, action, termination), 0.5, "a self-loop (s_t = s_tm1)", "self-loop")
    # no option is consistent with the step
    arrays = _intra_option_arrays(rng, 0, 0, 2)
    action = arrays[1].copy()
    action[:, 0] = np.where(action[:, 0] == 0, 1, action[:, 0])
    q = table(arrays, 2, arrays[3])
    add(q, 0, -1, 0, 0.4, 0.9, 2, (arrays[0], action, arrays[2]), 0.5, "no option takes a_tm1 in s_tm1", "none")
    # Every reward a cost, so every Q is negative: a max that starts at 0, or an unavailable option counted as 0,
    # shows (once with an option unavailable in s′, once with all of them available).
    for s, a, s_next, everyone, label in [
        (1, 2, 4, False, "every reward a cost (all Q < 0), γ = 0.99, an option unavailable in s′"),
        (5, 0, 3, True, "every reward a cost (all Q < 0), γ = 0.99, every option available in s′"),
    ]:
        initiation, action, termination, roles = _intra_option_arrays(rng, s, a, s_next, fractional=True)
        if everyone:
            initiation[:, s_next] = True
        q = -np.round(rng.uniform(5.0, 20.0, size=(_N_S, _N_O)), 2)
        r = -float(np.round(rng.uniform(0.5, 1.5), 2))
        add(q, s, -1, a, r, 0.99, s_next, (initiation, action, termination), 0.5, label, "all costs")
    return cases


# =========================================================================== intra-option Q-learning: known mistakes
def _intra_variant(
    *,
    which: str = "consistent",
    u: str = "mixed",
    best: str = "available",
    beta_at: str = "arrival",
    sequential: bool = False,
    discount: bool = True,
) -> Any:
    def variant(q, s_tm1, o_tm1, a_tm1, r_t, discount_t, s_t, initiation, action, termination, alpha):
        n_options = q.shape[1]
        if which == "executing":
            chosen = [o_tm1] if o_tm1 >= 0 and action[o_tm1, s_tm1] == a_tm1 else []
        elif which == "all":
            chosen = list(range(n_options))
        elif which == "initiation":
            chosen = [o for o in range(n_options) if action[o, s_tm1] == a_tm1 and initiation[o, s_tm1]]
        else:
            chosen = [o for o in range(n_options) if action[o, s_tm1] == a_tm1]
        g = discount_t if discount else 1.0

        def target(o: int) -> float:
            row = q[s_t]
            if best == "all":
                m = row.max()
            elif best == "unavailable_zero":
                m = np.where(initiation[:, s_t], row, 0.0).max()
            else:
                m = row[initiation[:, s_t]].max() if initiation[:, s_t].any() else 0.0
                m = max(m, 0.0) if best == "from_zero" else m
            beta = termination[o, s_tm1] if beta_at == "departure" else termination[o, s_t]
            if u == "continue":
                value = row[o]
            elif u == "max":
                value = m
            else:
                value = (1.0 - beta) * row[o] + beta * m
            return r_t + g * value

        if sequential:
            for o in chosen:
                q[s_tm1, o] += alpha * (target(o) - q[s_tm1, o])
        else:
            targets = {o: target(o) for o in chosen}
            for o in chosen:
                q[s_tm1, o] += alpha * (targets[o] - q[s_tm1, o])
        return len(chosen)

    return variant


_INTRA_MISTAKES = [
    Diagnostic(
        "only_executing_option",
        _intra_variant(which="executing"),
        "Updated only the option being executed. Intra-option learning updates every option whose policy would "
        "have taken a_tm1 in s_tm1 (action[o, s_tm1] == a_tm1), whether or not it was running; o_tm1 is not "
        "needed at all. That is why it can learn from random actions, when no option runs (o_tm1 = −1).",
    ),
    Diagnostic(
        "continue_only",
        _intra_variant(u="continue"),
        "Ignored β in s′: used Q(s′, o) only. That assumes the option always goes on. It stops in s′ with "
        "probability β_o(s′), and then the best available option takes over: U(s′, o) = (1 − β_o(s′)) Q(s′, o) "
        "+ β_o(s′) max_{o′ ∈ O_s′} Q(s′, o′).",
    ),
    Diagnostic(
        "max_only",
        _intra_variant(u="max"),
        "Ignored β in s′: used max_o′ Q(s′, o′) only. That assumes every option stops after each step (it is "
        "Q-learning over options). With probability 1 − β_o(s′) the option goes on: U(s′, o) = "
        "(1 − β_o(s′)) Q(s′, o) + β_o(s′) max_{o′ ∈ O_s′} Q(s′, o′).",
    ),
    Diagnostic(
        "included_inconsistent_options",
        _intra_variant(which="all"),
        "Updated every option, also the inconsistent ones. The step (s, a, r, s′) is a sample of option o only "
        "if o's policy takes a in s: update o only when action[o, s_tm1] == a_tm1 (−1 means o never acts there).",
    ),
    Diagnostic(
        "required_initiation",
        _intra_variant(which="initiation"),
        "Updated only options that could start in s_tm1. Consistency is about the policy, not the initiation "
        "set: an option may be running in a state where it cannot be started (its domain is I ∪ {β < 1}). "
        "Update every o with action[o, s_tm1] == a_tm1.",
    ),
    Diagnostic(
        "max_over_all_options",
        _intra_variant(best="all"),
        "Took the max over all options, not those available in s′. When o stops in s′ the next option is "
        "chosen among O_s′ = {o′ : initiation[o′, s_t]}: max over q[s_t][initiation[:, s_t]].",
    ),
    Diagnostic(
        "max_from_zero",
        _intra_variant(best="from_zero"),
        "Started the maximum at 0. Your max over the options available in s′ never goes below 0 (best = 0 "
        "before the loop), but where every reward is a cost every Q(s′, o′) is negative and the best is still "
        "negative. Start from -np.inf, or take q[s_t][initiation[:, s_t]].max().",
    ),
    Diagnostic(
        "unavailable_as_zero",
        _intra_variant(best="unavailable_zero"),
        "Masked unavailable options with 0, not −∞. np.where(initiation[:, s_t], q[s_t], 0).max() lets an "
        "option that cannot start in s′ count as worth 0, which beats every available one when all values are "
        "costs. Mask with -np.inf, or take q[s_t][initiation[:, s_t]].max().",
    ),
    Diagnostic(
        "beta_of_departure_state",
        _intra_variant(beta_at="departure"),
        "Used β of s_tm1 instead of s_t. The option decides whether to stop on arriving in s′: "
        "U(s′, o) uses β_o(s′) = termination[o, s_t].",
    ),
    Diagnostic(
        "targets_after_updates",
        _intra_variant(sequential=True),
        "Computed a target after updating another option. On a self-loop (s_t = s_tm1) the update of one option "
        "changes q[s_t], which the next option's target reads. Compute every target from the table as it was, "
        "then update.",
    ),
    Diagnostic(
        "no_discount",
        _intra_variant(discount=False),
        "Forgot the discount. The target is r_t + discount_t · U(s′, o) (discount_t is γ, or 0 when s′ is terminal).",
    ),
]


# =========================================================================== intra-option models: cases
def _model_update_cases(rng: np.random.Generator) -> list[Case]:
    n_o, n_s, n_a = 3, 5, 3
    cases = []

    def add(s, a, r, gamma, s_next, action, termination, alpha, label, *tags, goal=None):
        r_model = np.round(rng.normal(size=(n_o, n_s)), 2)
        p_model = np.round(rng.dirichlet(np.ones(n_s), size=(n_o, n_s)) * gamma, 3)
        if goal is not None:
            r_model[:, goal] = 0.0
            p_model[:, goal] = 0.0
        kwargs = {
            "r_model": r_model,
            "p_model": p_model,
            "s_tm1": s,
            "a_tm1": a,
            "r_t": r,
            "gamma": gamma,
            "s_t": s_next,
            "action": action,
            "termination": termination,
            "alpha": alpha,
        }
        cases.append(Case(kwargs, label, frozenset(tags)))

    def options(s: int, a: int, s_next: int, fractional: bool = False) -> tuple[np.ndarray, np.ndarray]:
        action = rng.integers(n_a, size=(n_o, n_s))
        action[[0, 1], s] = a
        action[2, s] = (a + 1) % n_a
        if fractional:
            termination = np.round(rng.uniform(0.1, 0.9, size=(n_o, n_s)), 2)
        else:
            termination = (rng.random((n_o, n_s)) < 0.5).astype(float)
            termination[0, s], termination[0, s_next] = 1.0, 0.0
            termination[1, s], termination[1, s_next] = 0.0, 1.0
        perm = rng.permutation(n_o)
        return action[perm], termination[perm]

    add(1, 0, 0.5, 0.9, 3, *options(1, 0, 3), 0.5, "an ordinary step, γ = 0.9")
    add(0, 2, -1.0, 0.95, 4, *options(0, 2, 4), 0.25, "an ordinary step, γ = 0.95, α = 0.25")
    add(2, 1, 1.0, 0.9, 4, *options(2, 1, 4), 0.5, "arrives in a goal (its model rows are 0)", "goal", goal=4)
    add(3, 0, 0.2, 0.8, 0, *options(3, 0, 0, fractional=True), 0.5, "β strictly between 0 and 1", "fractional β")
    action, termination = options(2, 2, 2)
    add(2, 2, 0.3, 0.9, 2, action, termination, 0.5, "a self-loop (s_t = s_tm1)", "self-loop")
    add(4, 1, 0.0, 0.9, 1, *options(4, 1, 1), 1.0, "α = 1")
    return cases


# =========================================================================== intra-option models: known mistakes
def _model_update_variant(
    *,
    which: str = "consistent",
    p_gamma: bool = True,
    swap: bool = False,
    stop_term: bool = True,
    bootstrap_r: bool = True,
    beta_at: str = "arrival",
) -> Any:
    def variant(r_model, p_model, s_tm1, a_tm1, r_t, gamma, s_t, action, termination, alpha):
        n_options = r_model.shape[0]
        chosen = range(n_options) if which == "all" else [o for o in range(n_options) if action[o, s_tm1] == a_tm1]
        for o in chosen:
            beta = termination[o, s_tm1] if beta_at == "departure" else termination[o, s_t]
            stop, go_on = (1.0 - beta, beta) if swap else (beta, 1.0 - beta)
            g = gamma if p_gamma else 1.0
            r_target = r_t + (gamma * go_on * r_model[o, s_t] if bootstrap_r else 0.0)
            p_target = g * go_on * p_model[o, s_t].copy()
            if stop_term:
                p_target[s_t] += g * stop
            r_model[o, s_tm1] += alpha * (r_target - r_model[o, s_tm1])
            p_model[o, s_tm1] += alpha * (p_target - p_model[o, s_tm1])
        return len(chosen)

    return variant


_MODEL_UPDATE_MISTAKES = [
    Diagnostic(
        "no_discount_in_p",
        _model_update_variant(p_gamma=False),
        "Forgot γ in the target of p^o. The transition model is discounted: its target is "
        "γ (1 − β(s′)) p^o(s′, x) + γ β(s′) 1(x = s′), both terms times γ.",
    ),
    Diagnostic(
        "swapped_beta",
        _model_update_variant(swap=True),
        "Swapped β and 1 − β. The option goes on from s′ with probability 1 − β(s′) (then r^o(s′) and p^o(s′, ·) "
        "count) and stops with β(s′) (then it ends in s′: the 1(x = s′) term).",
    ),
    Diagnostic(
        "no_stop_term",
        _model_update_variant(stop_term=False),
        "Left out stopping in s′. When the option stops in s′ (probability β(s′)) it ends there: the target of "
        "p^o(s, ·) has the extra term γ β(s′) at x = s′.",
    ),
    Diagnostic(
        "reward_not_bootstrapped",
        _model_update_variant(bootstrap_r=False),
        "Used only r_t as the target of r^o. If the option goes on from s′ it collects r^o(s′) more, discounted: "
        "target = r_t + γ (1 − β(s′)) r^o(s′).",
    ),
    Diagnostic(
        "included_inconsistent_options",
        _model_update_variant(which="all"),
        "Updated every option, also the inconsistent ones. The step is a sample of option o only if o's policy "
        "takes a_tm1 in s_tm1: update o only when action[o, s_tm1] == a_tm1.",
    ),
    Diagnostic(
        "beta_of_departure_state",
        _model_update_variant(beta_at="departure"),
        "Used β of s_tm1 instead of s_t. The option decides whether to stop on arriving in s′: use "
        "β_o(s′) = termination[o, s_t].",
    ),
]


# =========================================================================== the registry
OPTION_MODEL = register(
    Exercise(
        name="option_model",
        signature="option_model(P, R, gamma, policy, termination) -> (r, p)",
        summary="the option's model: r^o (S,) and p^o (S, S) by solving (I − γ P_π C) x = r_π and = γ P_π B",
        reference=option_model,
        make_cases=_option_model_cases,
        diagnostics=_OPTION_MODEL_MISTAKES,
        returns="the returned (r, p)",
        rtol=1e-6,
        atol=1e-7,
        tag_hints={
            "primitive": "An option with β ≡ 1 lasts one step: r^o = R[:, a] and p^o = γ P[:, a, :].",
            "γ = 0": "With γ = 0 only the first reward counts: r^o = r_π and p^o = 0.",
            "terminal": "The terminal state is absorbing with reward 0 and the option stops on arriving there.",
            "fractional β": "β(x) is the probability of stopping in x: weigh the two branches by β(x) and 1 − β(x).",
            "long horizon": "This option runs ~50 steps on average, so a sum or a loop cut after a fixed number of "
            "steps is still far off: solve the linear systems (np.linalg.solve), or iterate until the largest "
            "change is below 1e-12.",
        },
        notebook=_NOTEBOOK_02,
    )
)

SMDP_Q_UPDATE = register(
    Exercise(
        name="smdp_q_update",
        signature="smdp_q_update(q, s_tm1, o_tm1, rewards, gamma, terminated, s_t, available_t, alpha) -> td_error",
        summary="Q(s,o) += α (Σ_i γ^i r_i + γ^k max_{o′ ∈ O_s′} Q(s′,o′) − Q(s,o)) in place; 0 instead of γ^k at "
        "termination; return δ",
        reference=smdp_q_update,
        make_cases=_smdp_cases,
        diagnostics=_SMDP_MISTAKES,
        in_place=("q",),
        returns="the returned TD error δ",
        tag_hints={
            "terminal": "When the episode terminated during the option, the target is the option's reward alone.",
            "self-loop": "When s_t == s_tm1, compute the target before you change Q(s_tm1, o_tm1).",
            "k = 1": "With k = 1 the update is ordinary Q-learning over options.",
            "all costs": "Every reward here is a cost, so every Q is negative: a max must be able to be negative "
            "(start from -np.inf, not 0, and mask unavailable options with -np.inf).",
            "ints": "With integer rewards, make sure nothing is computed in integer arithmetic.",
        },
        notebook=_NOTEBOOK_02,
    )
)

INTRA_OPTION_Q_UPDATE = register(
    Exercise(
        name="intra_option_q_update",
        signature="intra_option_q_update(q, s_tm1, o_tm1, a_tm1, r_t, discount_t, s_t, initiation, action, "
        "termination, alpha) -> n_updated",
        summary="for every o with action[o, s_tm1] == a_tm1: Q(s,o) += α (r + γ_t U(s′,o) − Q(s,o)), "
        "U = (1 − β_o(s′)) Q(s′,o) + β_o(s′) max_{o′ ∈ O_s′} Q(s′,o′); return how many options changed",
        reference=intra_option_q_update,
        make_cases=_intra_cases,
        diagnostics=_INTRA_MISTAKES,
        in_place=("q",),
        returns="the returned number of updated options",
        tag_hints={
            "terminal": "On a terminal transition discount_t = 0: the target is r_t alone.",
            "self-loop": "When s_t == s_tm1, compute every target before changing any entry of q.",
            "none": "When no option's policy takes a_tm1 in s_tm1, nothing changes and the count is 0.",
            "all costs": "Every reward here is a cost, so every Q is negative: a max must be able to be negative "
            "(start from -np.inf, not 0, and mask unavailable options with -np.inf).",
        },
        notebook=_NOTEBOOK_03,
    )
)

INTRA_OPTION_MODEL_UPDATE = register(
    Exercise(
        name="intra_option_model_update",
        signature="intra_option_model_update(r_model, p_model, s_tm1, a_tm1, r_t, gamma, s_t, action, termination, "
        "alpha) -> n_updated",
        summary="for every consistent o: r^o(s) and p^o(s, ·) move a fraction α toward their one-step targets "
        "in place; return how many options changed",
        reference=intra_option_model_update,
        make_cases=_model_update_cases,
        diagnostics=_MODEL_UPDATE_MISTAKES,
        in_place=("r_model", "p_model"),
        returns="the returned number of updated options",
        tag_hints={
            "self-loop": "When s_t == s_tm1, compute the target row p^o(s_t, ·) before changing p^o(s_tm1, ·).",
        },
        notebook=_NOTEBOOK_03,
    )
)

check_option_model = make_checker(OPTION_MODEL)
check_smdp_q_update = make_checker(SMDP_Q_UPDATE)
check_intra_option_q_update = make_checker(INTRA_OPTION_Q_UPDATE)
check_intra_option_model_update = make_checker(INTRA_OPTION_MODEL_UPDATE)
