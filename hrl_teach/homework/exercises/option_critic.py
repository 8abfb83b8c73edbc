r"""Exercises of notebook 04 (tabular Option-Critic): the three updates of Algorithm 1 of Bacon et al. (2017).

==============================  =================================================================
``utility_upon_arrival``        ``U(ω,s′) = (1 − β_ω(s′)) Q_Ω(s′,ω) + β_ω(s′) V_Ω(s′)`` (optional)
``critic_update``               ``δ = r + γ_t U(ω,s′) − Q_U(s,ω,a)``, ``Q_U(s,ω,a) += α δ`` in place,
                                ``V_Ω(s′) = max_ω′ Q_Ω(s′,ω′)``, ``γ_t = 0`` when s′ is terminal; returns δ
``termination_update``          ``ϑ[s′,ω] −= α β(1 − β)(Q_Ω(s′,ω) − V_Ω(s′) + ξ)`` in place, ``β = σ(ϑ[s′,ω])``;
                                returns the new ``β_ω(s′)``
``intra_option_policy_update``  ``θ[s,ω,b] += α Q_U(s,ω,a) (1[a = b] − π(b|s,ω)) / τ`` and
                                ``π(·|s,ω) ← softmax(θ[s,ω]/τ)``, both in place; returns the new ``π(·|s,ω)``
==============================  =================================================================

Shapes follow :class:`~hrl_teach.tabular.option_critic.OptionCriticParams` (S states, O
options, A actions): ``q_u``, ``theta``, ``pi`` ``(S, O, A)``; ``q_omega``, ``vartheta`` and
``beta`` (= σ(ϑ), the termination probabilities) ``(S, O)``. Names follow the library's
(rlax-style): ``s_tm1, w_tm1, a_tm1`` the state, option and action of the transition,
``r_t, s_t`` what came back.

The references are the library's own functions (:mod:`hrl_teach.tabular.option_critic`):
``utility_upon_arrival`` is the library's function itself; the other three wrap the
library's update of the same name with the steps its caller, the episode loop of
Algorithm 1, does around it (the terminal discount, ``V_Ω(s′) = max_ω Q_Ω(s′,ω)`` by
:func:`~hrl_teach.tabular.option_critic.state_value`, ``U`` by
:func:`~hrl_teach.tabular.option_critic.utility_upon_arrival`, the advantage, the signal
``Q_U(s,ω,a)`` of the paper's preset, without a baseline). Called in the order of
Algorithm 1 they replay :func:`~hrl_teach.tabular.option_critic.option_critic` with
``preset="paper"`` exactly (``tests/test_homework_option_critic.py`` checks it).

Why the library splits the critic in two and the exercise does not: the mistakes a student
makes are in ``U`` (which branch weighs with β, which state, which option, the terminal
step), and a check can only recognise them when the student computes ``U`` from the tables.

The cases are tiny random tables (4–5 states, 3 options, 4 actions), with terminal
transitions, self-loops (s′ = s), β ∈ {0, 1}, the greedy option, ξ = 0 and ξ > 0, and the
paper's temperature τ = 0.001 among them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hrl_teach.homework.core import Case, Diagnostic, Exercise, make_checker, register
from hrl_teach.tabular import option_critic as _oc

__all__ = [
    "CRITIC_UPDATE",
    "INTRA_OPTION_POLICY_UPDATE",
    "TERMINATION_UPDATE",
    "UTILITY_UPON_ARRIVAL",
    "check_critic_update",
    "check_intra_option_policy_update",
    "check_termination_update",
    "check_utility_upon_arrival",
    "critic_update",
    "intra_option_policy_update",
    "termination_update",
]

_NOTEBOOK = "notebooks/04_tabular_option_critic.ipynb"
_V_MAX = _oc.V_OMEGA_MODES["max"]  # Algorithm 1: V_Ω(s) = max_ω Q_Ω(s, ω)


# =========================================================================== references
def critic_update(
    q_u: np.ndarray,
    q_omega: np.ndarray,
    beta: np.ndarray,
    s_tm1: int,
    w_tm1: int,
    a_tm1: int,
    r_t: float,
    gamma: float,
    terminated: bool,
    s_t: int,
    alpha: float,
) -> float:
    """Intra-option TD on Q_U (Algorithm 1, "options evaluation"); ``q_u`` in place, returns δ.

    ``U(ω,s′) = (1 − β_ω(s′)) Q_Ω(s′,ω) + β_ω(s′) max_ω′ Q_Ω(s′,ω′)``, ``δ = r + γ_t U − Q_U(s,ω,a)``
    with ``γ_t = 0`` when ``terminated``, and ``Q_U(s,ω,a) += α δ``. The library's
    :func:`~hrl_teach.tabular.option_critic.critic_update` with ``u_t`` from
    :func:`~hrl_teach.tabular.option_critic.utility_upon_arrival`.
    """
    discount_t = 0.0 if terminated else float(gamma)
    v_t = _oc.state_value(q_omega[s_t], _V_MAX, 0, 0.0, 1.0)
    u_t = _oc.utility_upon_arrival(q_omega[s_t], w_tm1, float(beta[s_t, w_tm1]), v_t)
    return _oc.critic_update(q_u, s_tm1, w_tm1, a_tm1, float(r_t), discount_t, u_t, float(alpha))


def termination_update(
    vartheta: np.ndarray, q_omega: np.ndarray, s_tm1: int, w_tm1: int, s_t: int, xi: float, alpha: float
) -> float:
    """The termination gradient step at s′ for the option ω that arrived there (Theorem 2); returns the new β.

    ``ϑ[s′,ω] −= α β(1 − β)(Q_Ω(s′,ω) − max_ω′ Q_Ω(s′,ω′) + ξ)`` with ``β = σ(ϑ[s′,ω])``. The
    library's :func:`~hrl_teach.tabular.option_critic.termination_update` with the advantage
    computed as its episode loop does. ``s_tm1`` is not needed (that is the point).
    """
    v_t = _oc.state_value(q_omega[s_t], _V_MAX, 0, 0.0, 1.0)
    advantage = q_omega[s_t, w_tm1] - v_t
    return _oc.termination_update(vartheta, s_t, w_tm1, advantage, float(xi), float(alpha))


def intra_option_policy_update(
    theta: np.ndarray,
    pi: np.ndarray,
    q_u: np.ndarray,
    s_tm1: int,
    w_tm1: int,
    a_tm1: int,
    alpha: float,
    temperature: float,
) -> np.ndarray:
    """The intra-option policy-gradient step at (s, ω, a) (Theorem 1); ``theta``, ``pi`` in place.

    ``θ[s,ω,b] += α Q_U(s,ω,a) (1[a = b] − π(b|s,ω)) / τ`` for every action b, then
    ``π(·|s,ω) = softmax(θ[s,ω]/τ)``; returns a copy of the new ``π(·|s,ω)``. The library's
    :func:`~hrl_teach.tabular.option_critic.intra_option_policy_update` on the rows
    ``theta[s, ω]``, ``pi[s, ω]`` with the signal of Algorithm 1 (and of the preset
    ``"paper"``): ``Q_U(s,ω,a)``, no baseline.
    """
    signal = float(q_u[s_tm1, w_tm1, a_tm1])
    _oc.intra_option_policy_update(
        theta[s_tm1, w_tm1], pi[s_tm1, w_tm1], a_tm1, signal, float(alpha), float(temperature)
    )
    return pi[s_tm1, w_tm1].copy()


# =========================================================================== helpers
def _sigmoid(x: float) -> float:
    return float(1.0 / (1.0 + np.exp(-x)))


def _softmax(prefs: np.ndarray, temperature: float) -> np.ndarray:
    z = np.exp((prefs - prefs.max()) / temperature)
    return z / z.sum()


def _rounded(rng: np.random.Generator, *shape: int, scale: float = 1.0) -> np.ndarray:
    return np.round(scale * rng.normal(size=shape), 2)


def _not_greedy(rng: np.random.Generator, row: np.ndarray) -> int:
    """An option (or action) that is not the strict maximum of ``row``."""
    others = np.flatnonzero(row < row.max())
    return int(rng.choice(others))


# =========================================================================== utility upon arrival (optional)
def _utility_cases(rng: np.random.Generator) -> list[Case]:
    cases = []

    def add(q_row: np.ndarray, w: int, beta: float, v: float, label: str, *tags: str) -> None:
        cases.append(Case({"q_omega_row": q_row, "w": w, "beta": beta, "v": v}, label, frozenset(tags)))

    q = _rounded(rng, 3)
    add(q, _not_greedy(rng, q), 0.3, float(q.max()), "V_Ω(s′) = max_ω Q_Ω(s′,ω), β = 0.3")
    q = _rounded(rng, 4)
    add(q, _not_greedy(rng, q), 0.8, float(q.max()), "4 options, β = 0.8")
    q = _rounded(rng, 3)
    add(q, int(np.argmax(q)), 0.6, float(q.max()), "ω is the greedy option in s′", "greedy option")
    q = _rounded(rng, 3)
    add(q, _not_greedy(rng, q), 0.0, float(q.max()), "β = 0: ω never stops in s′", "β = 0")
    q = _rounded(rng, 3)
    add(q, _not_greedy(rng, q), 1.0, float(q.max()), "β = 1: ω always stops in s′", "β = 1")
    q = _rounded(rng, 4)
    expected = float(0.95 * q.max() + 0.05 * q.mean())
    add(q, _not_greedy(rng, q), 0.45, expected, "V_Ω(s′) under ε-greedy (ε = 0.05), not the max", "expected V")
    return cases


_UTILITY_MISTAKES = [
    Diagnostic(
        "q_omega_only",
        lambda q_omega_row, w, beta, v: float(q_omega_row[w]),
        "Left out the termination branch. You return Q_Ω(s′,ω), as if ω never stopped; with probability β_ω(s′) "
        "it stops and the policy over options picks again, worth V_Ω(s′): "
        "U = (1 − β) Q_Ω(s′,ω) + β V_Ω(s′).",
    ),
    Diagnostic(
        "v_omega_only",
        lambda q_omega_row, w, beta, v: float(v),
        "Left out the continuation branch. You return V_Ω(s′), as if ω always stopped in s′; with probability "
        "1 − β_ω(s′) it goes on, worth Q_Ω(s′,ω): U = (1 − β) Q_Ω(s′,ω) + β V_Ω(s′).",
    ),
    Diagnostic(
        "swapped_beta",
        lambda q_omega_row, w, beta, v: float(beta * q_omega_row[w] + (1 - beta) * v),
        "Swapped β and 1 − β. β_ω(s′) is the probability that ω stops in s′, so it weighs V_Ω(s′) (a new "
        "choice), and 1 − β weighs Q_Ω(s′,ω) (ω goes on).",
    ),
    Diagnostic(
        "own_max",
        lambda q_omega_row, w, beta, v: float((1 - beta) * q_omega_row[w] + beta * q_omega_row.max()),
        "Used max_ω Q_Ω(s′,ω) instead of the argument v. V_Ω(s′) is passed in: the library's loop gives the max "
        "(Algorithm 1) or the expectation under the ε-greedy policy over options (v_omega='expected'); use v.",
    ),
]


# =========================================================================== critic
_CRITIC_KEYS = ("q_u", "q_omega", "beta", "s_tm1", "w_tm1", "a_tm1", "r_t", "gamma", "terminated", "s_t", "alpha")
_S, _O, _A = 5, 3, 4


def _critic_cases(rng: np.random.Generator) -> list[Case]:
    cases = []

    def tables() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        beta = np.round(rng.uniform(0.1, 0.9, size=(_S, _O)), 2)
        return _rounded(rng, _S, _O, _A), _rounded(rng, _S, _O), beta

    def add(tabs, s, w, a, r, gamma, terminated, s_next, alpha, label, *tags) -> None:
        values = (*tabs, s, w, a, r, gamma, terminated, s_next, alpha)
        cases.append(Case(dict(zip(_CRITIC_KEYS, values, strict=True)), label, frozenset(tags)))

    def with_w(tabs, s_next, greedy=False):
        q_omega = tabs[1]
        return int(np.argmax(q_omega[s_next])) if greedy else _not_greedy(rng, q_omega[s_next])

    t = tables()
    add(t, 1, with_w(t, 3), 2, 0.5, 0.9, False, 3, 0.5, "an ordinary step, ω not greedy in s′, γ = 0.9, α = 0.5")
    t = tables()
    add(t, 0, with_w(t, 4), 1, -1.0, 0.99, False, 4, 0.1, "an ordinary step, γ = 0.99, α = 0.1")
    t = tables()
    add(t, 4, with_w(t, 2), 3, 0.25, 0.9, np.False_, 2, 0.3, "an ordinary step (terminated a NumPy bool), α = 0.3")
    t = tables()
    add(t, 2, with_w(t, 0, greedy=True), 0, 0.0, 0.9, False, 0, 0.5, "ω is the greedy option in s′", "greedy option")
    t = tables()
    w = with_w(t, 1)
    t[2][1, w] = 0.0
    add(t, 3, w, 2, 0.5, 0.9, False, 1, 0.5, "β_ω(s′) = 0: ω never stops in s′", "β = 0")
    t = tables()
    w = with_w(t, 4)
    t[2][4, w] = 1.0
    add(t, 0, w, 3, 0.1, 0.9, False, 4, 0.5, "β_ω(s′) = 1: ω always stops in s′", "β = 1")
    t = tables()
    t[1][3] += 2.0  # a terminal state worth a lot in the (unused) table: bootstrapping from it would show
    add(t, 1, with_w(t, 3), 1, 1.0, 0.9, True, 3, 0.5, "a terminal step (s′ is the goal)", "terminal")
    t = tables()
    t[1][2] -= 2.0
    add(t, 4, with_w(t, 2), 0, 1.0, 0.99, np.True_, 2, 0.2, "a terminal step (NumPy bool), γ = 0.99", "terminal")
    t = tables()
    add(t, 2, with_w(t, 2), 1, 0.0, 0.9, False, 2, 0.5, "a self-loop (s′ = s, a move into a wall)", "self-loop")
    t = tables()
    add(t, 3, with_w(t, 0), 3, 0.7, 0.0, False, 0, 0.5, "γ = 0: the target is r alone", "γ = 0")
    zeros = (np.zeros((_S, _O, _A)), np.zeros((_S, _O)), np.full((_S, _O), 0.5))
    add(zeros, 1, 0, 0, 1, 0.9, False, 2, 0.5, "tables of zeros (the start), integer reward r_t = 1", "zeros")
    t = tables()
    costs = (-np.abs(t[0]) * 10 - 1, -np.round(rng.uniform(5.0, 20.0, size=(_S, _O)), 2), t[2])
    add(costs, 2, with_w(costs, 4), 1, -1.0, 0.99, False, 4, 0.5, "every reward a cost (all Q < 0), γ = 0.99",
        "all costs")  # fmt: skip
    return cases


def _critic_variant(
    *, u: str = "mix", at: str = "s_t", v: str = "max", bootstrap_terminal: bool = False, update_at: str = "s_tm1"
) -> Any:
    """A critic update with one thing changed (see the diagnostics' names)."""

    def variant(q_u, q_omega, beta, s_tm1, w_tm1, a_tm1, r_t, gamma, terminated, s_t, alpha):
        x = s_t if at == "s_t" else s_tm1
        row = q_omega[x]
        value = {
            "max": row.max(),
            "others": np.delete(row, w_tm1).max(),
            "mean": row.mean(),
            "from_zero": max(row.max(), 0.0),
        }[v]
        b = beta[x, w_tm1]
        target_u = {
            "mix": (1 - b) * row[w_tm1] + b * value,
            "q": row[w_tm1],
            "v": value,
            "swapped": b * row[w_tm1] + (1 - b) * value,
        }[u]
        discount = gamma if (bootstrap_terminal or not terminated) else 0.0
        y = s_tm1 if update_at == "s_tm1" else s_t
        delta = r_t + discount * target_u - q_u[y, w_tm1, a_tm1]
        q_u[y, w_tm1, a_tm1] += alpha * delta
        return float(delta)

    return variant


_CRITIC_MISTAKES = [
    Diagnostic(
        "q_omega_only",
        _critic_variant(u="q"),
        "Bootstrapped from Q_Ω(s′,ω) alone. That assumes ω never stops; it stops in s′ with probability "
        "β_ω(s′), and then the policy over options picks again, worth V_Ω(s′) = max_ω′ Q_Ω(s′,ω′): "
        "U = (1 − β_ω(s′)) Q_Ω(s′,ω) + β_ω(s′) V_Ω(s′).",
    ),
    Diagnostic(
        "v_omega_only",
        _critic_variant(u="v"),
        "Bootstrapped from V_Ω(s′) alone. That is Q-learning over options, as if every option stopped after one "
        "step; ω goes on in s′ with probability 1 − β_ω(s′), worth Q_Ω(s′,ω): "
        "U = (1 − β_ω(s′)) Q_Ω(s′,ω) + β_ω(s′) V_Ω(s′).",
    ),
    Diagnostic(
        "swapped_beta",
        _critic_variant(u="swapped"),
        "Swapped β and 1 − β in U. β_ω(s′) is the probability that ω stops in s′: it weighs V_Ω(s′) (a new "
        "option is chosen); 1 − β_ω(s′) weighs Q_Ω(s′,ω) (ω goes on).",
    ),
    Diagnostic(
        "bootstrapped_terminal",
        _critic_variant(bootstrap_terminal=True),
        "Bootstrapped from a terminal state. When s′ is terminal (terminated), the episode is over and nothing "
        "follows: the target is r_t alone (γ_t = 0), whatever the tables say about s′.",
    ),
    Diagnostic(
        "max_over_other_options",
        _critic_variant(v="others"),
        "Left ω out of the max in V_Ω(s′). After ω stops, the policy over options chooses among all options, "
        "ω included (it may pick ω again): V_Ω(s′) = max over every ω′ of Q_Ω(s′,ω′).",
    ),
    Diagnostic(
        "mean_over_options",
        _critic_variant(v="mean"),
        "Used the mean over options for V_Ω(s′). Algorithm 1 learns the values of the greedy policy over options "
        "(intra-option Q-learning): V_Ω(s′) = max_ω′ Q_Ω(s′,ω′), not the average of a uniformly random choice.",
    ),
    Diagnostic(
        "max_from_zero",
        _critic_variant(v="from_zero"),
        "Started the maximum at 0. Your V_Ω(s′) = max_ω′ Q_Ω(s′,ω′) never goes below 0 (best = 0 before the "
        "loop), but where every reward is a cost every Q_Ω is negative and the best is still negative. Start "
        "from -np.inf, or take q_omega[s_t].max().",
    ),
    Diagnostic(
        "u_at_s_tm1",
        _critic_variant(at="s_tm1"),
        "Computed U in s instead of s′. U is the value of arriving in s′ with ω: β_ω(s′), Q_Ω(s′,ω) and "
        "V_Ω(s′) are read in row s_t of beta and q_omega, not row s_tm1.",
    ),
    Diagnostic(
        "updated_s_t",
        _critic_variant(update_at="s_t"),
        "Updated Q_U in s′ instead of s. The step evaluates the action a_tm1 taken in s_tm1: "
        "δ = r + γ_t U(ω,s′) − Q_U(s_tm1,ω,a_tm1), and Q_U[s_tm1, w_tm1, a_tm1] += α δ.",
    ),
]


# =========================================================================== termination
_TERMINATION_KEYS = ("vartheta", "q_omega", "s_tm1", "w_tm1", "s_t", "xi", "alpha")


def _termination_cases(rng: np.random.Generator) -> list[Case]:
    cases = []

    def add(vartheta, q_omega, s, w, s_next, xi, alpha, label, *tags) -> None:
        values = (vartheta, q_omega, s, w, s_next, xi, alpha)
        cases.append(Case(dict(zip(_TERMINATION_KEYS, values, strict=True)), label, frozenset(tags)))

    def tables() -> tuple[np.ndarray, np.ndarray]:
        return _rounded(rng, _S, _O, scale=1.5), _rounded(rng, _S, _O)

    vt, q = tables()
    add(vt, q, 0, _not_greedy(rng, q[2]), 2, 0.0, 0.5, "ω not greedy in s′ (advantage < 0), ξ = 0, α = 0.5")
    vt, q = tables()
    add(vt, q, 3, _not_greedy(rng, q[1]), 1, 0.01, 0.25, "ω not greedy in s′, ξ = 0.01, α = 0.25")
    vt, q = tables()
    add(vt, q, 1, int(np.argmax(q[4])), 4, 0.1, 0.5, "ω greedy in s′ (advantage 0), ξ = 0.1", "greedy option")
    vt, q = tables()
    w = _not_greedy(rng, q[3])
    q[3, w] = q[3].max() - 0.3
    add(vt, q, 2, w, 3, 1.0, 0.5, "advantage −0.3 and ξ = 1: A + ξ > 0, so β goes down", "ξ > −A")
    vt, q = tables()
    add(vt, q, 4, int(np.argmax(q[0])), 0, 0.0, 0.5, "ω greedy in s′ and ξ = 0: nothing to change", "no change")
    vt, q = tables()
    add(vt, q, 2, _not_greedy(rng, q[2]), 2, 0.05, 0.5, "a self-loop (s′ = s)", "self-loop")
    vt, q = tables()
    w = _not_greedy(rng, q[1])
    vt[1, w] = 4.0
    add(vt, q, 0, w, 1, 0.02, 0.5, "β_ω(s′) ≈ 0.98 (ϑ = 4): σ′ = β(1 − β) is small", "saturated")
    vt, q = np.zeros((_S, _O)), _rounded(rng, _S, _O)
    add(vt, q, 3, _not_greedy(rng, q[4]), 4, 0.05, 0.25, "ϑ = 0 everywhere (β = 1/2, as at the start)", "zeros")
    vt, q = tables()
    add(vt, q, 1, _not_greedy(rng, q[0]), 0, 0.5, 1.0, "α = 1, ξ = 0.5")
    vt, q = _rounded(rng, _S, _O, scale=1.5), -np.round(rng.uniform(5.0, 20.0, size=(_S, _O)), 2)
    add(vt, q, 0, int(np.argmax(q[3])), 3, 0.01, 0.5, "every reward a cost (all Q < 0), ω greedy in s′", "all costs")
    return cases


def _termination_variant(
    *, at: str = "s_t", ascent: bool = False, xi_sign: float = 1.0, sigma_prime: bool = True,
    reversed_advantage: bool = False, returns: str = "new", max_from_zero: bool = False,
) -> Any:  # fmt: skip
    """A termination update with one thing changed (see the diagnostics' names)."""

    def variant(vartheta, q_omega, s_tm1, w_tm1, s_t, xi, alpha):
        x = s_t if at == "s_t" else s_tm1
        row = q_omega[x]
        best = max(row.max(), 0.0) if max_from_zero else row.max()
        advantage = best - row[w_tm1] if reversed_advantage else row[w_tm1] - best
        old = _sigmoid(vartheta[x, w_tm1])
        slope = old * (1.0 - old) if sigma_prime else 1.0
        step = alpha * slope * (advantage + xi_sign * xi)
        vartheta[x, w_tm1] += step if ascent else -step
        return {"new": _sigmoid(vartheta[x, w_tm1]), "old": old, "vartheta": float(vartheta[x, w_tm1])}[returns]

    return variant


_TERMINATION_MISTAKES = [
    Diagnostic(
        "wrong_sign",
        _termination_variant(ascent=True),
        "Stepped ϑ up the gradient instead of down. Theorem 2: ϑ ← ϑ − α ∂β/∂ϑ (A_Ω(s′,ω) + ξ). Where ω is worse "
        "than the best option (A_Ω < 0) β must go up, so that ω stops there; you make it go down.",
    ),
    Diagnostic(
        "at_s_tm1",
        _termination_variant(at="s_tm1"),
        "Took the termination step at s instead of s′. β_ω(s′) is the decision to stop on arriving in s′: the "
        "theorem's gradient and the advantage Q_Ω(s′,ω) − V_Ω(s′) are at s_t, row s_t of vartheta and q_omega. "
        "(The published deep code does this: L. Weitkamp's PyTorch Option-Critic, and the FAIRIS agent built on "
        "it, evaluate β and the advantage at the current state s; hrl_teach.deep keeps it as "
        'termination_state="s".)',
    ),
    Diagnostic(
        "no_xi",
        _termination_variant(xi_sign=0.0),
        "Forgot ξ. The regulariser is added to the advantage: ϑ ← ϑ − α β(1 − β)(Q_Ω(s′,ω) − V_Ω(s′) + ξ). With "
        "ξ > 0 terminating looks worse than it is, so options last longer.",
    ),
    Diagnostic(
        "xi_subtracted",
        _termination_variant(xi_sign=-1.0),
        "Subtracted ξ instead of adding it. ξ ≥ 0 is a margin against terminating: ϑ ← ϑ − α β(1 − β)(A_Ω + ξ) "
        "pushes β down; A_Ω − ξ would make options shorter, not longer.",
    ),
    Diagnostic(
        "no_sigmoid_derivative",
        _termination_variant(sigma_prime=False),
        "Forgot ∂β/∂ϑ = β(1 − β). β = σ(ϑ), so the gradient of β with respect to its logit is "
        "σ′(ϑ) = β(1 − β), with β = σ(ϑ[s′,ω]) before the step: ϑ ← ϑ − α β(1 − β)(A_Ω + ξ).",
    ),
    Diagnostic(
        "reversed_advantage",
        _termination_variant(reversed_advantage=True),
        "Used V_Ω(s′) − Q_Ω(s′,ω) as the advantage. The advantage of going on with ω is "
        "A_Ω(s′,ω) = Q_Ω(s′,ω) − V_Ω(s′) (≤ 0 with V_Ω the max), and ξ is added to it.",
    ),
    Diagnostic(
        "max_from_zero",
        _termination_variant(max_from_zero=True),
        "Started the maximum at 0. Your V_Ω(s′) = max_ω′ Q_Ω(s′,ω′) never goes below 0 (best = 0 before the "
        "loop), but where every reward is a cost every Q_Ω is negative: then even the greedy option gets a "
        "negative advantage and is pushed to stop. Start from -np.inf, or take q_omega[s_t].max().",
    ),
    Diagnostic(
        "returned_old_beta",
        _termination_variant(returns="old"),
        "Returned β from before the step. Return the new termination probability σ(ϑ[s′,ω]) after the update: "
        "the loop uses it to decide whether ω stops in s′.",
    ),
    Diagnostic(
        "returned_vartheta",
        _termination_variant(returns="vartheta"),
        "Returned the logit ϑ instead of β. Return the probability β_ω(s′) = σ(ϑ[s′,ω]) = 1 / (1 + exp(−ϑ)) "
        "after the update.",
    ),
]


# =========================================================================== intra-option policy
_INTRA_KEYS = ("theta", "pi", "q_u", "s_tm1", "w_tm1", "a_tm1", "alpha", "temperature")
_S_PI = 4


def _intra_cases(rng: np.random.Generator) -> list[Case]:
    cases = []

    def tables(temperature: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        theta = temperature * _rounded(rng, _S_PI, _O, _A)
        pi = np.exp(theta / temperature - (theta / temperature).max(axis=2, keepdims=True))
        pi /= pi.sum(axis=2, keepdims=True)
        return theta, pi, _rounded(rng, _S_PI, _O, _A)

    def add(tabs, s, w, a, alpha, temperature, label, *tags) -> None:
        values = (*tabs, s, w, a, alpha, temperature)
        cases.append(Case(dict(zip(_INTRA_KEYS, values, strict=True)), label, frozenset(tags)))

    t = tables(0.5)
    t[2][1, 2, 0] = abs(t[2][1, 2, 0]) + 0.5
    add(t, 1, 2, 0, 0.25, 0.5, "Q_U(s,ω,a) > 0, τ = 0.5: a becomes more likely")
    t = tables(0.5)
    t[2][3, 0, 2] = -abs(t[2][3, 0, 2]) - 0.5
    add(t, 3, 0, 2, 0.25, 0.5, "Q_U(s,ω,a) < 0, τ = 0.5: a becomes less likely")
    t = tables(2.0)
    add(t, 0, 1, 3, 0.5, 2.0, "τ = 2, α = 0.5")
    t = tables(1.0)
    add(t, 2, 1, 1, 0.25, 1.0, "τ = 1 (here 1/τ makes no difference)", "τ = 1")
    t = tables(0.1)
    s, w = 0, 2
    a = int(np.argmax(t[1][s, w]))
    add(t, s, w, a, 1.0, 0.1, "the taken action is the most likely one, α = 1, τ = 0.1")
    t = tables(0.5)
    t[2][2, 0, 3] = 0.0
    add(t, 2, 0, 3, 0.25, 0.5, "Q_U(s,ω,a) = 0: nothing to change", "zero signal")
    t = tables(1e-3)
    add(t, 1, 1, 2, 0.25, 1e-3, "the paper's τ = 0.001: one step saturates π", "τ = 0.001")
    return cases


def _intra_variant(
    *, grad: str = "exact", signal: str = "q_u", divide_by_tau: bool = True, refresh: str = "tau"
) -> Any:
    """An intra-option policy update with one thing changed (see the diagnostics' names)."""

    def variant(theta, pi, q_u, s_tm1, w_tm1, a_tm1, alpha, temperature):
        probs = pi[s_tm1, w_tm1].copy()
        q_row = q_u[s_tm1, w_tm1]
        g = {"q_u": q_row[a_tm1], "q_omega": probs @ q_row, "advantage": q_row[a_tm1] - probs @ q_row}[signal]
        onehot = np.zeros_like(probs)
        onehot[a_tm1] = 1.0
        if grad == "exact":
            direction = onehot - probs
        elif grad == "pi_at_action":
            direction = -probs
            direction[a_tm1] = probs[a_tm1]
        elif grad == "no_pi":
            direction = onehot
        elif grad == "wrong_sign":
            direction = probs - onehot
        else:  # "grad_pi": ∂π(a)/∂θ instead of ∂ log π(a)/∂θ
            direction = probs[a_tm1] * (onehot - probs)
        theta[s_tm1, w_tm1] += alpha * g * direction / (temperature if divide_by_tau else 1.0)
        if refresh == "tau":
            pi[s_tm1, w_tm1] = _softmax(theta[s_tm1, w_tm1], temperature)
        elif refresh == "no_tau":
            pi[s_tm1, w_tm1] = _softmax(theta[s_tm1, w_tm1], 1.0)
        return pi[s_tm1, w_tm1].copy()

    return variant


_INTRA_MISTAKES = [
    Diagnostic(
        "no_temperature",
        _intra_variant(divide_by_tau=False),
        "Forgot the temperature in the gradient. π ∝ exp(θ/τ), so ∂ log π(a|s,ω)/∂θ[s,ω,b] = (1[a = b] − π(b))/τ. "
        "(The authors' code omits the 1/τ too; the library's preset 'bacon_code' reproduces that as "
        "intra_gradient='code', an effective step α·τ.)",
    ),
    Diagnostic(
        "pi_at_taken_action",
        _intra_variant(grad="pi_at_action"),
        "Used π(a) instead of 1 − π(a) at the taken action. ∂ log π(a)/∂θ_b = (1[a = b] − π(b))/τ: for b = a "
        "that is (1 − π(a))/τ, for every other b it is −π(b)/τ.",
    ),
    Diagnostic(
        "no_minus_pi",
        _intra_variant(grad="no_pi"),
        "Forgot the −π term. You raise θ of the taken action only; the gradient of log softmax is "
        "(1[a = b] − π(b))/τ, which also lowers every action's preference in proportion to its probability.",
    ),
    Diagnostic(
        "wrong_sign",
        _intra_variant(grad="wrong_sign"),
        "Stepped against the gradient. Policy-gradient ascent: θ += α Q_U(s,ω,a) (1[a = b] − π(b))/τ, so an "
        "action with a positive value becomes more likely, not less.",
    ),
    Diagnostic(
        "gradient_of_pi",
        _intra_variant(grad="grad_pi"),
        "Used ∂π(a)/∂θ instead of ∂ log π(a)/∂θ. The likelihood-ratio gradient is that of log π: "
        "(1[a = b] − π(b))/τ, without the extra factor π(a) (the gradient of π itself).",
    ),
    Diagnostic(
        "q_omega_signal",
        _intra_variant(signal="q_omega"),
        "Weighted the step by Q_Ω(s,ω) instead of Q_U(s,ω,a). Theorem 1 weighs ∂ log π(a|s,ω) by the value of "
        "the action taken, Q_U(s,ω,a); Q_Ω(s,ω) = Σ_b π(b) Q_U(s,ω,b) does not depend on a and says nothing "
        "about whether a was good.",
    ),
    Diagnostic(
        "baseline",
        _intra_variant(signal="advantage"),
        "Subtracted the baseline Q_Ω(s,ω). Q_U(s,ω,a) − Q_Ω(s,ω) is the authors' code (--baseline; the library's "
        "preset 'bacon_code', baseline=True). This exercise, Algorithm 1 and the library's default preset "
        "'paper' use Q_U(s,ω,a) itself. (Both are valid gradient estimates: a baseline that does not depend on a "
        "changes the variance, not the expectation.)",
    ),
    Diagnostic(
        "pi_not_refreshed",
        _intra_variant(refresh="none"),
        "Did not refresh π after changing θ. pi caches softmax(θ/τ): after the step set "
        "pi[s, ω] = softmax(θ[s, ω]/τ) (subtract the max before exp), and return that new row.",
    ),
    Diagnostic(
        "refresh_without_temperature",
        _intra_variant(refresh="no_tau"),
        "Refreshed π without the temperature. π(b|s,ω) = exp(θ[s,ω,b]/τ) / Σ_c exp(θ[s,ω,c]/τ): divide by τ "
        "inside the softmax too.",
    ),
]


# =========================================================================== the registry
UTILITY_UPON_ARRIVAL = register(
    Exercise(
        name="utility_upon_arrival",
        signature="utility_upon_arrival(q_omega_row, w, beta, v) -> u",
        summary="U(ω,s′) = (1 − β) Q_Ω(s′,ω) + β V_Ω(s′), with q_omega_row = Q_Ω(s′,·), beta = β_ω(s′), v = V_Ω(s′)",
        reference=_oc.utility_upon_arrival,
        make_cases=_utility_cases,
        diagnostics=_UTILITY_MISTAKES,
        returns="U (the return value)",
        tag_hints={
            "β = 0": "With β = 0 the option never stops in s′: U = Q_Ω(s′,ω).",
            "β = 1": "With β = 1 the option always stops in s′: U = V_Ω(s′).",
            "expected V": "v is given; do not recompute V_Ω(s′) from the row.",
        },
        notebook=_NOTEBOOK,
    )
)

CRITIC_UPDATE = register(
    Exercise(
        name="critic_update",
        signature="critic_update(q_u, q_omega, beta, s_tm1, w_tm1, a_tm1, r_t, gamma, terminated, s_t, alpha) "
        "-> td_error",
        summary="δ = r + γ_t U(ω,s′) − Q_U(s,ω,a), U = (1 − β_ω(s′)) Q_Ω(s′,ω) + β_ω(s′) max_ω′ Q_Ω(s′,ω′), "
        "γ_t = 0 if terminated; Q_U(s,ω,a) += α δ in place; return δ",
        reference=critic_update,
        make_cases=_critic_cases,
        diagnostics=_CRITIC_MISTAKES,
        in_place=("q_u",),
        returns="the returned TD error δ",
        tag_hints={
            "terminal": "On a terminal step there is no s′ to bootstrap from: the target is r_t.",
            "β = 0": "With β_ω(s′) = 0 the option goes on for sure: U = Q_Ω(s′,ω).",
            "β = 1": "With β_ω(s′) = 1 the option stops for sure: U = max_ω′ Q_Ω(s′,ω′).",
            "greedy option": "When ω is the best option in s′, U = Q_Ω(s′,ω) whatever β is.",
            "zeros": "With an integer reward, make sure nothing is computed in integer arithmetic.",
            "γ = 0": "With γ = 0 the target is r_t alone.",
            "all costs": "Every Q here is negative: a max must be able to be negative (start it from -np.inf, not 0).",
        },
        notebook=_NOTEBOOK,
    )
)

TERMINATION_UPDATE = register(
    Exercise(
        name="termination_update",
        signature="termination_update(vartheta, q_omega, s_tm1, w_tm1, s_t, xi, alpha) -> beta_t",
        summary="ϑ[s′,ω] −= α β(1 − β)(Q_Ω(s′,ω) − max_ω′ Q_Ω(s′,ω′) + ξ) in place, β = σ(ϑ[s′,ω]); "
        "return the new β_ω(s′)",
        reference=termination_update,
        make_cases=_termination_cases,
        diagnostics=_TERMINATION_MISTAKES,
        in_place=("vartheta",),
        returns="the returned β_ω(s′)",
        tag_hints={
            "greedy option": "When ω is the best option in s′ the advantage is 0 and only ξ moves ϑ.",
            "no change": "Advantage 0 and ξ = 0: ϑ stays as it is, and you return σ(ϑ[s′,ω]).",
            "saturated": "σ′(ϑ) = β(1 − β) with β before the step; near β = 1 it is small.",
            "ξ > −A": "With A_Ω + ξ > 0 the step lowers β even though ω is not the best option.",
            "all costs": "Every Q here is negative: a max must be able to be negative (start it from -np.inf, not 0).",
        },
        notebook=_NOTEBOOK,
    )
)

INTRA_OPTION_POLICY_UPDATE = register(
    Exercise(
        name="intra_option_policy_update",
        signature="intra_option_policy_update(theta, pi, q_u, s_tm1, w_tm1, a_tm1, alpha, temperature) -> pi_row",
        summary="θ[s,ω,b] += α Q_U(s,ω,a)(1[a = b] − π(b|s,ω))/τ and π(·|s,ω) = softmax(θ[s,ω]/τ), in place; "
        "return the new π(·|s,ω)",
        reference=intra_option_policy_update,
        make_cases=_intra_cases,
        diagnostics=_INTRA_MISTAKES,
        in_place=("theta", "pi"),
        returns="the returned π(·|s,ω)",
        tag_hints={
            "τ = 0.001": "With τ = 0.001, exp(θ/τ) overflows unless you subtract max θ first: "
            "softmax((θ − max θ)/τ). Compute the step with π from before it.",
            "zero signal": "With Q_U(s,ω,a) = 0 the step is zero: θ and π stay as they are.",
        },
        notebook=_NOTEBOOK,
    )
)

check_utility_upon_arrival = make_checker(UTILITY_UPON_ARRIVAL)
check_critic_update = make_checker(CRITIC_UPDATE)
check_termination_update = make_checker(TERMINATION_UPDATE)
check_intra_option_policy_update = make_checker(INTRA_OPTION_POLICY_UPDATE)
