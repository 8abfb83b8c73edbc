r"""Exercises of notebook 01 (gridworlds, MDPs and Q-learning): planning and one-step TD learning.

=========================  ===============================================================
``bellman_backup``         ``(T v)(s) = max_a [R(s,a) + γ Σ_s′ P(s,a,s′) v(s′)]``
``value_iteration``        repeat ``v ← T v`` until ``max_s |Δv| < θ``
``policy_evaluation``      repeat ``v ← Σ_a π(a|s) [R(s,a) + γ Σ_s′ P(s,a,s′) v(s′)]``
``transition_discount``    ``γ_t``: ``0`` when terminated, else ``γ`` (truncated still bootstraps)
``q_learning_update``      ``Q(s,a) += α (r + γ_t max_a′ Q(s′,a′) − Q(s,a))`` in place, returns δ
``sarsa_update``           ``Q(s,a) += α (r + γ_t Q(s′,a′) − Q(s,a))`` in place, returns δ
``epsilon_greedy``         random action with probability ε, else greedy (ties uniformly)
=========================  ===============================================================

``P`` has shape ``(S, A, S)`` (state, action, next state), ``R`` ``(S, A)``, ``v``
``(S,)``, ``pi`` ``(S, A)`` with rows summing to 1 — the arrays of
:class:`~hrl_teach.envs.grid.GridMaze`. The references of the TD updates and of ε-greedy are
the library's own functions (:mod:`hrl_teach.tabular.td`, :mod:`hrl_teach.tabular.policies`), and so are
those of the planning exercises (:mod:`hrl_teach.tabular.planning`, wrapped to the exercises' argument order).
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np

from hrl_teach.homework.core import (
    Case,
    Diagnostic,
    Exercise,
    Mismatch,
    Run,
    call_repeatedly,
    describe,
    make_checker,
    register,
    student_trace,
    time_limit,
)
from hrl_teach.tabular import planning as _planning
from hrl_teach.tabular.policies import epsilon_greedy as _library_epsilon_greedy
from hrl_teach.tabular.td import q_learning_update as _library_q_learning_update
from hrl_teach.tabular.td import sarsa_update as _library_sarsa_update

__all__ = [
    "BELLMAN_BACKUP",
    "EPSILON_GREEDY",
    "POLICY_EVALUATION",
    "Q_LEARNING_UPDATE",
    "SARSA_UPDATE",
    "TRANSITION_DISCOUNT",
    "VALUE_ITERATION",
    "bellman_backup",
    "check_bellman_backup",
    "check_epsilon_greedy",
    "check_policy_evaluation",
    "check_q_learning_update",
    "check_sarsa_update",
    "check_transition_discount",
    "check_value_iteration",
    "epsilon_greedy_probs",
    "policy_evaluation",
    "transition_discount",
    "value_iteration",
]

_NOTEBOOK = "notebooks/01_gridworlds_mdps_q_learning.ipynb"
_MAX_SWEEPS = 100_000


# =========================================================================== references: planning
def bellman_backup(P: np.ndarray, R: np.ndarray, v: np.ndarray, gamma: float) -> np.ndarray:
    """One Bellman optimality backup: ``(T v)(s) = max_a [R(s,a) + γ Σ_s′ P(s,a,s′) v(s′)]``.

    ``P @ v`` is the ``(S, A)`` array ``Σ_s′ P[s, a, s′] v[s′]``: the expected value of
    the next state. Returns a new ``(S,)`` array; ``v`` is not changed. The library's
    :func:`hrl_teach.tabular.planning.bellman_backup` (which takes ``gamma`` before ``v``).
    """
    return _planning.bellman_backup(P, R, gamma, v)


def value_iteration(P: np.ndarray, R: np.ndarray, gamma: float, theta: float) -> np.ndarray:
    """``v ← T v`` from ``v = 0`` until ``max_s |T v − v| < θ``; returns the last ``T v`` (Sutton & Barto §4.4).

    The library's :func:`hrl_teach.tabular.planning.value_iteration` with ``tol = θ``.
    """
    result = _planning.value_iteration(P, R, gamma, tol=theta, max_iter=_MAX_SWEEPS)
    if not result.converged:
        raise RuntimeError(f"value iteration did not converge in {_MAX_SWEEPS} sweeps")
    return result.v


def policy_evaluation(P: np.ndarray, R: np.ndarray, pi: np.ndarray, gamma: float, theta: float) -> np.ndarray:
    """Iterative policy evaluation (Sutton & Barto §4.1): ``v(s) ← Σ_a π(a|s) [R(s,a) + γ Σ_s′ P(s,a,s′) v(s′)]``.

    From ``v = 0`` until ``max_s |Δv| < θ``; returns the last sweep's values. The library's
    :func:`hrl_teach.tabular.planning.policy_evaluation` with ``tol = θ``.
    """
    result = _planning.policy_evaluation(P, R, gamma, pi, tol=theta, max_iter=_MAX_SWEEPS)
    if not result.converged:
        raise RuntimeError(f"policy evaluation did not converge in {_MAX_SWEEPS} sweeps")
    return result.v


def transition_discount(terminated: bool, truncated: bool, gamma: float) -> float:
    """The discount ``γ_t`` of a transition: 0 when it *terminated* (nothing to bootstrap from), else γ.

    A *truncated* transition (the time limit) still bootstraps: the state it reached has a
    future, the episode was merely cut off.
    """
    return 0.0 if terminated else float(gamma)


def epsilon_greedy_probs(q_row: np.ndarray, epsilon: float) -> np.ndarray:
    """The exact action probabilities of ε-greedy: ``ε/A + (1 − ε)·1[a greedy]/#greedy``."""
    q_row = np.asarray(q_row, dtype=float)
    greedy = q_row == q_row.max()
    return epsilon / q_row.size + (1.0 - epsilon) * greedy / greedy.sum()


# =========================================================================== random MDPs
def _random_mdp(
    rng: np.random.Generator, n_states: int, n_actions: int, *, p_end: float = 0.0, deterministic: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """``(P, R)`` of a random MDP; with ``p_end > 0`` the last state is terminal (absorbing, reward 0)
    and every other state-action pair reaches it with probability at least ``p_end`` (so γ = 1 converges)."""
    if deterministic:
        P = np.zeros((n_states, n_actions, n_states))
        nxt = rng.integers(n_states, size=(n_states, n_actions))
        P[np.arange(n_states)[:, None], np.arange(n_actions)[None, :], nxt] = 1.0
    else:
        P = rng.dirichlet(np.ones(n_states), size=(n_states, n_actions))
    R = np.round(rng.normal(size=(n_states, n_actions)), 2)
    if p_end > 0:
        t = n_states - 1
        P *= 1.0 - p_end
        P[:, :, t] += p_end
        P[t] = 0.0
        P[t, :, t] = 1.0
        R[t] = 0.0
    return P, R


def _with_tied_actions(P: np.ndarray, R: np.ndarray, a: int, b: int) -> tuple[np.ndarray, np.ndarray]:
    """A copy where action ``b`` is an exact duplicate of action ``a`` (a tie in every state)."""
    P, R = P.copy(), R.copy()
    P[:, b] = P[:, a]
    R[:, b] = R[:, a]
    return P, R


def _random_policy(rng: np.random.Generator, n_states: int, n_actions: int) -> np.ndarray:
    return rng.dirichlet(np.ones(n_actions), size=n_states)


# =========================================================================== planning: cases
def _bellman_cases(rng: np.random.Generator) -> list[Case]:
    cases = []

    def add(P: np.ndarray, R: np.ndarray, v: np.ndarray, gamma: float, label: str, *tags: str) -> None:
        cases.append(Case({"P": P, "R": R, "v": v, "gamma": gamma}, label, frozenset(tags)))

    P, R = _random_mdp(rng, 5, 3)
    add(P, R, np.round(rng.normal(size=5), 2), 0.9, "random MDP, 5 states, 3 actions, γ = 0.9")
    P, R = _random_mdp(rng, 6, 2)
    add(P, R, np.round(rng.normal(size=6), 2), 0.5, "random MDP, 6 states, 2 actions, γ = 0.5")
    P, R = _random_mdp(rng, 4, 3, p_end=0.3)
    v = np.round(rng.normal(size=4), 2)
    v[-1] = 0.0
    add(P, R, v, 1.0, "state 3 terminal (absorbing, reward 0), γ = 1", "terminal")
    P, R = _random_mdp(rng, 5, 4, deterministic=True)
    add(P, R, np.round(rng.normal(size=5), 2), 0.95, "deterministic MDP, 5 states, 4 actions, γ = 0.95")
    P, R = _with_tied_actions(*_random_mdp(rng, 5, 3), 0, 2)
    add(P, R, np.round(rng.normal(size=5), 2), 0.9, "actions 0 and 2 identical (ties), γ = 0.9", "ties")
    P, R = _random_mdp(rng, 4, 3)
    add(P, R, np.round(rng.normal(size=4), 2), 0.0, "γ = 0: the values are the best immediate rewards", "γ = 0")
    P, R = _random_mdp(rng, 3, 1)
    add(P, R, np.round(rng.normal(size=3), 2), 0.9, "a single action", "single action")
    P, R = _random_mdp(rng, 5, 3)
    R = -np.abs(R) - 0.5
    v = -np.round(rng.uniform(1, 20, size=5), 2)
    add(P, R, v, 0.99, "no terminal state, every reward a cost, γ = 0.99", "all costs")
    return cases


def _planning_cases(rng: np.random.Generator, with_policy: bool) -> list[Case]:
    """Episodic random MDPs (a terminal state reached with probability ≥ p_end per step), γ ≤ 1."""
    specs = [
        (4, 2, 0.9, 0.3, "4 states, 2 actions, γ = 0.9", ()),
        (6, 3, 0.95, 0.2, "6 states, 3 actions, γ = 0.95", ()),
        (5, 3, 1.0, 0.3, "5 states, γ = 1 (episodic: the last state is terminal)", ("γ = 1",)),
        (5, 2, 0.0, 0.3, "γ = 0", ("γ = 0",)),
        (8, 4, 0.9, 0.2, "8 states, 4 actions, γ = 0.9, deterministic", ()),
        (3, 1, 0.9, 0.3, "a single action", ("single action",)),
    ]
    cases = []
    for i, (n_s, n_a, gamma, p_end, label, tags) in enumerate(specs):
        P, R = _random_mdp(rng, n_s, n_a, p_end=p_end, deterministic=i == 4)
        kwargs: dict[str, Any] = {"P": P, "R": R}
        if with_policy:
            if i == 1:
                pi, label, tags = np.full((n_s, n_a), 1.0 / n_a), f"{label}, the uniform policy", ("uniform policy",)
            elif i == 4:
                pi = np.eye(n_a)[rng.integers(n_a, size=n_s)]
                label = f"{label}, a deterministic policy"
            else:
                pi = _random_policy(rng, n_s, n_a)
            kwargs["pi"] = pi
        kwargs.update(gamma=gamma, theta=1e-10)
        cases.append(Case(kwargs, label, frozenset(tags)))
    if not with_policy:
        P, R = _with_tied_actions(*_random_mdp(rng, 5, 3, p_end=0.25), 0, 1)
        cases.append(Case({"P": P, "R": R, "gamma": 0.9, "theta": 1e-10}, "actions 0 and 1 identical", frozenset()))
    for P, R, gamma, label, tags in _hard_mdps(rng):
        kwargs = {"P": P, "R": R}
        if with_policy:
            kwargs["pi"] = _random_policy(rng, *R.shape)
        kwargs.update(gamma=gamma, theta=1e-10)
        cases.append(Case(kwargs, label, frozenset(tags)))
    return cases


def _hard_mdps(rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray, float, str, tuple[str, ...]]]:
    """MDPs where shortcuts go wrong: only costs over a long horizon, a terminal state that is not the last.

    (No case without a terminal state at γ near 1: there, code that forgot γ never stops, and the
    check would say "too slow" instead of naming the mistake; :func:`_bellman_cases` has them.)
    """
    P, R = _random_mdp(rng, 6, 3, p_end=0.02)
    R[:-1] = -np.round(rng.uniform(0.5, 2.0, size=R[:-1].shape), 2)  # a cost on every step, as in a maze
    costs = (P, R, 0.99, "every reward a cost, γ = 0.99", ("all costs",))
    n = 5  # moves among the other states, and a 1 % chance per step of ending: ~100 steps per episode
    P = np.zeros((n, 2, n))
    nxt = rng.integers(n - 1, size=(n - 1, 2))
    P[np.arange(n - 1)[:, None], np.arange(2)[None, :], nxt] = 0.99
    P[:-1, :, -1] = 0.01
    P[-1, :, -1] = 1.0
    R = np.round(rng.normal(size=(n, 2)), 2)
    R[-1] = 0.0
    long = (P, R, 0.99, "episodes of about 100 steps, γ = 0.99", ("long horizon",))
    P, R = _random_mdp(rng, 5, 3, p_end=0.3)
    order = np.array([2, 0, 4, 1, 3])  # the terminal state (last in _random_mdp) becomes state 1
    P, R = P[order][:, :, order], R[order]
    first = (P, R, 0.9, "the terminal state is state 1, not the last", ("terminal not last",))
    return [costs, long, first]


_PLANNING_HINTS = {
    "γ = 0": "With γ = 0, v(s) is the best (or the policy's expected) immediate reward.",
    "long horizon": "Here the values need thousands of sweeps to settle: loop until max_s |Δv| < θ, not a fixed "
    "number of sweeps.",
    "all costs": "When every reward is a cost the values only decrease: test the size of the change, "
    "max_s |v_new(s) − v(s)|, not max_s (v_new(s) − v(s)).",
    "terminal not last": "A terminal state can be any state: nothing needs special-casing, its row of P keeps it "
    "where it is with reward 0.",
}


# =========================================================================== planning: known mistakes
def _q_of(P: np.ndarray, R: np.ndarray, v: np.ndarray, gamma: float) -> np.ndarray:
    return _planning.q_from_v(P, R, gamma, v)


def _iterate(step: Any, n_states: int, theta: float, max_sweeps: int = 20_000, *, signed: bool = False) -> np.ndarray:
    v = np.zeros(n_states)
    for _ in range(max_sweeps):
        v_new = step(v)
        change = v_new - v if signed else np.abs(v_new - v)
        if np.max(change) < theta:
            return v_new
        v = v_new
    raise RuntimeError("the variant did not converge")


_BELLMAN_MISTAKES = [
    Diagnostic(
        "no_discount",
        lambda P, R, v, gamma: (R + P @ v).max(axis=1),
        "Forgot the discount. Your backup is max_a [R(s,a) + Σ_s′ P(s,a,s′) v(s′)]; multiply the expected next "
        "value by γ: max_a [R(s,a) + γ Σ_s′ P(s,a,s′) v(s′)].",
    ),
    Diagnostic(
        "max_over_states",
        lambda P, R, v, gamma: _q_of(P, R, v, gamma).max(axis=0),
        "Took the max over states instead of over actions. Your result has one entry per action: "
        "Q = R + γ P @ v has shape (S, A), and the backup is its max over actions, q.max(axis=1).",
    ),
    Diagnostic(
        "min_over_actions",
        lambda P, R, v, gamma: _q_of(P, R, v, gamma).min(axis=1),
        "Took the minimum over actions. The optimality backup takes the best action: max_a, not min_a.",
    ),
    Diagnostic(
        "mean_over_actions",
        lambda P, R, v, gamma: _q_of(P, R, v, gamma).mean(axis=1),
        "Averaged over actions instead of taking the max. That is the backup of the uniformly random policy "
        "(policy evaluation); the Bellman optimality backup is max_a [R(s,a) + γ Σ_s′ P(s,a,s′) v(s′)].",
    ),
    Diagnostic(
        "returned_q",
        _q_of,
        "Returned Q instead of v. Your array has one value per state and action, Q(s,a) = R(s,a) + γ Σ_s′ "
        "P(s,a,s′) v(s′); the backup returns its max over actions, one value per state.",
    ),
    Diagnostic(
        "returned_argmax",
        lambda P, R, v, gamma: _q_of(P, R, v, gamma).argmax(axis=1),
        "Returned the argmax instead of the max. You returned the greedy actions; the backup is the value "
        "max_a [R(s,a) + γ Σ_s′ P(s,a,s′) v(s′)]; argmax gives the greedy policy, which comes later.",
    ),
    Diagnostic(
        "wrong_index_of_P",
        lambda P, R, v, gamma: (R + gamma * np.einsum("tas,t->sa", P, v)).max(axis=1),
        "Summed over the wrong index of P. P[s, a, s′] is indexed (state, action, next state), so the expected "
        "next value is Σ_s′ P[s, a, s′] v[s′] (that is P @ v); you summed over the first index, the current state.",
    ),
    Diagnostic(
        "current_state_value",
        lambda P, R, v, gamma: (R + gamma * v[:, None]).max(axis=1),
        "Used v of the current state, not the next. The target bootstraps from where the action leads: "
        "Σ_s′ P(s,a,s′) v(s′), not v(s).",
    ),
    Diagnostic(
        "discounted_reward",
        lambda P, R, v, gamma: (gamma * (R + P @ v)).max(axis=1),
        "Discounted the reward too. The reward of this step is not discounted: R(s,a) + γ Σ_s′ P(s,a,s′) v(s′), "
        "not γ (R(s,a) + Σ_s′ P(s,a,s′) v(s′)).",
    ),
    Diagnostic(
        "max_from_zero",
        lambda P, R, v, gamma: np.maximum(_q_of(P, R, v, gamma).max(axis=1), 0.0),
        "Started the maximum at 0. Your backup never goes below 0 (best = 0 before the loop over actions), but "
        "values can be negative: where every action costs, the best one is still negative. Start from the first "
        "action's value or -np.inf, or take q.max(axis=1).",
    ),
    Diagnostic(
        "separate_maxima",
        lambda P, R, v, gamma: R.max(axis=1) + gamma * (P @ v).max(axis=1),
        "Maximised reward and future value separately. One action must be best for their sum: "
        "max_a [R(s,a) + γ Σ_s′ P(s,a,s′) v(s′)], which is not max_a R(s,a) + γ max_a Σ_s′ P(s,a,s′) v(s′).",
    ),
]


def _vi_variant(backup: Any, *, signed: bool = False) -> Any:
    def variant(P: np.ndarray, R: np.ndarray, gamma: float, theta: float) -> np.ndarray:
        return _iterate(lambda v: backup(P, R, v, gamma), P.shape[0], theta, signed=signed)

    return variant


_SIGNED_STOP = (
    "Stopped on the largest increase, not the largest change. Your loop ends when max_s (v_new(s) − v(s)) < θ; "
    "when every reward is a cost the values only go down, so that is true after the first sweep. Test the size "
    "of the change: np.max(np.abs(v_new - v)) < theta."
)


def _vi_q(P: np.ndarray, R: np.ndarray, gamma: float, theta: float) -> np.ndarray:
    return _q_of(P, R, value_iteration(P, R, gamma, theta), gamma)


_VALUE_ITERATION_MISTAKES = [
    Diagnostic(
        "one_sweep",
        lambda P, R, gamma, theta: bellman_backup(P, R, np.zeros(P.shape[0]), gamma),
        "Returned after a single sweep. Value iteration repeats the backup v ← T v until the largest change "
        "max_s |v_new(s) − v(s)| is below θ; one sweep from v = 0 gives only the best immediate rewards.",
    ),
    Diagnostic(
        "no_discount",
        _vi_variant(lambda P, R, v, gamma: (R + P @ v).max(axis=1)),
        "Forgot the discount. Your sweeps compute max_a [R(s,a) + Σ_s′ P(s,a,s′) v(s′)]; the backup is "
        "max_a [R(s,a) + γ Σ_s′ P(s,a,s′) v(s′)]. (Here it converged only because every case is episodic.)",
    ),
    Diagnostic(
        "min_over_actions",
        _vi_variant(lambda P, R, v, gamma: _q_of(P, R, v, gamma).min(axis=1)),
        "Took the minimum over actions. Value iteration backs up the best action: max_a, not min_a.",
    ),
    Diagnostic(
        "mean_over_actions",
        _vi_variant(lambda P, R, v, gamma: _q_of(P, R, v, gamma).mean(axis=1)),
        "Averaged over actions instead of taking the max. You computed the values of the uniformly random "
        "policy (policy evaluation); value iteration takes max_a in every sweep.",
    ),
    Diagnostic(
        "returned_q",
        _vi_q,
        "Returned Q* instead of v*. Your array has one value per state and action; return v*(s) = max_a Q*(s,a), "
        "one value per state.",
    ),
    Diagnostic(
        "signed_stopping_test",
        _vi_variant(lambda P, R, v, gamma: _q_of(P, R, v, gamma).max(axis=1), signed=True),
        _SIGNED_STOP,
    ),
    Diagnostic(
        "returned_policy",
        lambda P, R, gamma, theta: _vi_q(P, R, gamma, theta).argmax(axis=1),
        "Returned the greedy policy instead of the values. The exercise asks for v*, the values; the greedy "
        "policy argmax_a Q*(s, a) comes from them in the next cell.",
    ),
]


def _pe_variant(backup: Any, *, signed: bool = False) -> Any:
    def variant(P: np.ndarray, R: np.ndarray, pi: np.ndarray, gamma: float, theta: float) -> np.ndarray:
        return _iterate(lambda v: backup(P, R, pi, v, gamma), P.shape[0], theta, signed=signed)

    return variant


def _pe_q(P: np.ndarray, R: np.ndarray, pi: np.ndarray, gamma: float, theta: float) -> np.ndarray:
    return _q_of(P, R, policy_evaluation(P, R, pi, gamma, theta), gamma)


_POLICY_EVALUATION_MISTAKES = [
    Diagnostic(
        "one_sweep",
        lambda P, R, pi, gamma, theta: (pi * R).sum(axis=1),
        "Returned after a single sweep. Repeat the backup until the largest change max_s |v_new(s) − v(s)| "
        "is below θ; one sweep from v = 0 gives only the expected immediate reward.",
    ),
    Diagnostic(
        "no_discount",
        _pe_variant(lambda P, R, pi, v, gamma: (pi * (R + P @ v)).sum(axis=1)),
        "Forgot the discount. The backup is Σ_a π(a|s) [R(s,a) + γ Σ_s′ P(s,a,s′) v(s′)]; your sweeps leave "
        "out γ. (Here it converged only because every case is episodic.)",
    ),
    Diagnostic(
        "max_over_actions",
        _pe_variant(lambda P, R, pi, v, gamma: _q_of(P, R, v, gamma).max(axis=1)),
        "Took the max over actions: that is value iteration. Policy evaluation weights each action by the "
        "policy: Σ_a π(a|s) [R(s,a) + γ Σ_s′ P(s,a,s′) v(s′)].",
    ),
    Diagnostic(
        "uniform_average",
        _pe_variant(lambda P, R, pi, v, gamma: _q_of(P, R, v, gamma).mean(axis=1)),
        "Averaged uniformly over actions, ignoring π. That evaluates the uniformly random policy; weight "
        "action a by π(a|s) instead: Σ_a π(a|s) [R(s,a) + γ Σ_s′ P(s,a,s′) v(s′)].",
    ),
    Diagnostic(
        "signed_stopping_test",
        _pe_variant(lambda P, R, pi, v, gamma: (pi * _q_of(P, R, v, gamma)).sum(axis=1), signed=True),
        _SIGNED_STOP,
    ),
    Diagnostic(
        "returned_q",
        _pe_q,
        "Returned Q^π instead of v^π. Your array has one value per state and action; return "
        "v^π(s) = Σ_a π(a|s) Q^π(s,a), one value per state.",
    ),
]


def _not_converged(runs: list[Run], expected: list[Run], cases: list[Case]) -> str | None:
    """Explain results of the right shape that are close to the values but not within the tolerance."""
    worst, worst_short = 0.0, 0.0
    for got, want, case in zip(runs, expected, cases, strict=True):
        g, w = np.asarray(got.value, dtype=float), np.asarray(want.value, dtype=float)
        if g.shape != w.shape or not np.all(np.isfinite(g)):
            return None
        error = float(np.max(np.abs(g - w)))
        worst = max(worst, error)
        if "long horizon" not in case.tags:  # there a fixed number of sweeps is still far off
            worst_short = max(worst_short, error)
    scale = max(float(np.max(np.abs(np.asarray(w.value)))) for w in expected)
    if 0 < worst and worst_short < 0.02 * max(scale, 1.0):
        return (
            f"Close, but not converged. Your values are off by up to {worst:.3g} (most on the long horizon, where "
            "values take thousands of sweeps to settle). Keep sweeping until the largest change "
            "max_s |v_new(s) − v(s)| is below theta (the argument), not a fixed number of sweeps, and return the "
            "last sweep."
        )
    return None


# =========================================================================== TD: cases
def _td_cases(rng: np.random.Generator, with_next_action: bool) -> list[Case]:
    n_s, n_a = 6, 3
    cases = []

    def table() -> np.ndarray:
        return np.round(rng.normal(size=(n_s, n_a)), 2)

    def non_greedy(row: np.ndarray) -> int:
        others = np.flatnonzero(row < row.max())
        return int(rng.choice(others)) if others.size else int(rng.integers(row.size))

    def add(q: np.ndarray, s: int, a: int, r: Any, discount: float, s_next: int, alpha: float, label: str, *tags):
        kwargs = {"q": q, "s_tm1": s, "a_tm1": a, "r_t": r, "discount_t": discount, "s_t": s_next}
        if with_next_action:
            greedy = "greedy next action" in tags
            kwargs["a_t"] = int(np.argmax(q[s_next])) if greedy else non_greedy(q[s_next])
        kwargs["alpha"] = alpha
        cases.append(Case(kwargs, label, frozenset(tags)))

    add(table(), 1, 2, 0.5, 0.9, 4, 0.5, "an ordinary transition, discount_t = 0.9, α = 0.5")
    add(table(), 0, 0, -1.0, 0.99, 3, 0.1, "an ordinary transition, discount_t = 0.99, α = 0.1")
    add(table(), 5, 1, 0.25, 0.5, 2, 0.3, "an ordinary transition, discount_t = 0.5, α = 0.3")
    q = table()
    q[3] += 2.0  # a next state worth a lot: bootstrapping from it would show
    add(q, 2, 1, 1.0, 0.0, 3, 0.5, "a terminal transition, discount_t = 0", "terminal")
    add(table(), 4, 0, -0.5, 0.0, 1, 0.2, "a terminal transition, discount_t = 0, α = 0.2", "terminal")
    q = table()
    q[2, 0] = q[2].max() + 1.0  # the taken action is the greedy one in its own row: the update changes the max
    add(q, 2, 0, 0.3, 0.9, 2, 0.5, "a self-loop (s_t = s_tm1, e.g. a move into a wall)", "self-loop")
    q = table()
    q[5, 0] = q[5, 2] = q[5].max() + 0.5
    add(q, 1, 1, 0.0, 0.9, 5, 0.5, "ties in Q(s_t, ·)", "ties")
    add(np.zeros((n_s, n_a)), 3, 2, 1, 0.9, 4, 0.5, "a table of zeros, integer reward r_t = 1", "zeros")
    add(table(), 0, 2, 0.7, 0.9, 5, 1.0, "α = 1", "α = 1")
    if with_next_action:
        add(table(), 4, 1, 0.2, 0.9, 0, 0.5, "the next action is the greedy one", "greedy next action")
    costs = -np.round(rng.uniform(2.0, 30.0, size=(n_s, n_a)), 2)  # every reward a cost: every Q negative
    add(costs, 3, 0, -1.0, 0.99, 1, 0.5, "every reward a cost (all Q < 0), discount_t = 0.99", "all costs")
    return cases


def _transition_discount_cases(rng: np.random.Generator) -> list[Case]:
    specs = [
        (False, False, 0.9, "an ordinary step", ()),
        (True, False, 0.9, "terminated (the goal)", ("terminated",)),
        (False, True, 0.9, "truncated (the time limit)", ("truncated",)),
        (True, True, 0.9, "terminated and truncated on the same step", ("terminated", "terminated and truncated")),
        (np.False_, np.False_, 0.99, "an ordinary step (NumPy booleans), γ = 0.99", ()),
        (np.True_, np.False_, 0.5, "terminated (NumPy booleans), γ = 0.5", ("terminated",)),
        (False, True, 0.5, "truncated, γ = 0.5", ("truncated",)),
        (False, False, 1.0, "an ordinary step, γ = 1", ()),
    ]
    return [
        Case({"terminated": term, "truncated": trunc, "gamma": gamma}, label, frozenset(tags))
        for term, trunc, gamma, label, tags in specs
    ]


# =========================================================================== TD: known mistakes
def _q_variant(target: Any, *, update: str = "standard", returns: str = "td") -> Any:
    """A Q-learning/SARSA variant with the given target ``target(q, s, a, r, g, s2, a2)`` and update rule."""

    def variant(q, s_tm1, a_tm1, r_t, discount_t, s_t, *rest):
        a_t, alpha = (rest[0], rest[1]) if len(rest) == 2 else (None, rest[0])
        tgt = target(q, s_tm1, a_tm1, r_t, discount_t, s_t, a_t)
        td = tgt - q[s_tm1, a_tm1]
        if update == "standard":
            q[s_tm1, a_tm1] += alpha * td
        elif update == "replace":
            q[s_tm1, a_tm1] = tgt
        elif update == "alpha_target":
            q[s_tm1, a_tm1] += alpha * tgt
        elif update == "swapped_alpha":
            q[s_tm1, a_tm1] = alpha * q[s_tm1, a_tm1] + (1 - alpha) * tgt
        elif update == "minus":
            q[s_tm1, a_tm1] -= alpha * td
        if returns == "target":
            return tgt
        if returns == "new_value":
            return q[s_tm1, a_tm1]
        if returns == "td_after":
            return target(q, s_tm1, a_tm1, r_t, discount_t, s_t, a_t) - q[s_tm1, a_tm1]
        return td

    return variant


def _max_next(q, s, a, r, g, s2, a2):
    return r + g * q[s2].max()


def _sarsa_next(q, s, a, r, g, s2, a2):
    return r + g * q[s2, a2]


def _update_mistakes(target: Any, what: str) -> list[Diagnostic]:
    """The α and return-value mistakes, common to both TD updates."""
    return [
        Diagnostic(
            "replaced_by_target",
            _q_variant(target, update="replace"),
            f"Replaced Q(s,a) by the target. The update moves Q(s,a) only a fraction α of the way toward "
            f"the target: Q(s,a) ← Q(s,a) + α (target − Q(s,a)), with target = {what}.",
        ),
        Diagnostic(
            "alpha_times_target",
            _q_variant(target, update="alpha_target"),
            "Added α·target instead of α·(target − Q(s,a)). The step is α times the TD error δ = target − "
            "Q(s,a): Q(s,a) ← Q(s,a) + α δ.",
        ),
        Diagnostic(
            "swapped_alpha",
            _q_variant(target, update="swapped_alpha"),
            "Swapped α and 1 − α. Q(s,a) ← (1 − α) Q(s,a) + α·target: the new information gets weight α, the old "
            "estimate 1 − α (you wrote α Q(s,a) + (1 − α) target).",
        ),
        Diagnostic(
            "wrong_sign",
            _q_variant(target, update="minus"),
            "Moved Q(s,a) away from the target. The update is Q(s,a) ← Q(s,a) + α δ with δ = target − Q(s,a); "
            "check the sign of δ or of the step.",
        ),
        Diagnostic(
            "returned_target",
            _q_variant(target, returns="target"),
            "Returned the target instead of the TD error. The table is updated correctly; return "
            "δ = target − Q(s,a) (computed before the update).",
        ),
        Diagnostic(
            "returned_new_value",
            _q_variant(target, returns="new_value"),
            "Returned the new Q(s,a) instead of the TD error. The table is updated correctly; return "
            "δ = target − Q(s,a), computed before the update.",
        ),
        Diagnostic(
            "td_error_after_update",
            _q_variant(target, returns="td_after"),
            "Returned the TD error computed after the update. The table is right, but δ must be computed "
            "before Q(s,a) changes: compute δ, update with it, return it.",
        ),
    ]


_TERMINAL_NOTE = (
    "(discount_t is γ on an ordinary transition and 0 on a terminal one, so leaving it out also bootstraps from "
    "terminal states.)"
)

_Q_LEARNING_MISTAKES = [
    Diagnostic(
        "no_discount",
        _q_variant(lambda q, s, a, r, g, s2, a2: r + q[s2].max()),
        "Forgot the discount. Your target is r_t + max_a′ Q(s_t, a′); it should be "
        f"r_t + discount_t · max_a′ Q(s_t, a′). {_TERMINAL_NOTE}",
    ),
    Diagnostic(
        "max_over_current_state",
        _q_variant(lambda q, s, a, r, g, s2, a2: r + g * q[s].max()),
        "Took the max over the current state's row. The target bootstraps from the next state: "
        "max_a′ Q(s_t, a′), the row q[s_t], not q[s_tm1].",
    ),
    Diagnostic(
        "max_over_states",
        _q_variant(lambda q, s, a, r, g, s2, a2: r + g * q[:, a].max()),
        "Took the max over states instead of over actions. You maximised Q(·, a_tm1) over all states; the "
        "target is max_a′ Q(s_t, a′), the max of the next state's row q[s_t].",
    ),
    Diagnostic(
        "max_over_table",
        _q_variant(lambda q, s, a, r, g, s2, a2: r + g * q.max()),
        "Took the max over the whole table. q.max() is the largest entry of all states and actions; the "
        "target uses only the next state's row: max_a′ Q(s_t, a′) = q[s_t].max().",
    ),
    Diagnostic(
        "max_from_zero",
        _q_variant(lambda q, s, a, r, g, s2, a2: r + g * max(q[s2].max(), 0.0)),
        "Started the maximum at 0. Your max_a′ Q(s_t, a′) never goes below 0 (best = 0 before the loop), but "
        "where every reward is a cost every Q is negative and the best is still negative. Start from -np.inf "
        "or the first entry, or take q[s_t].max().",
    ),
    Diagnostic(
        "mean_over_next_actions",
        _q_variant(lambda q, s, a, r, g, s2, a2: r + g * q[s2].mean()),
        "Averaged over the next actions, no max. That is expected SARSA with a uniform "
        "policy; Q-learning bootstraps from the best next action, max_a′ Q(s_t, a′).",
    ),
    Diagnostic(
        "value_of_taken_action",
        _q_variant(lambda q, s, a, r, g, s2, a2: r + g * q[s2, a]),
        "Bootstrapped from Q(s_t, a_tm1). The action taken before says nothing about the next state; the target "
        "is max_a′ Q(s_t, a′).",
    ),
    *_update_mistakes(_max_next, "r_t + discount_t · max_a′ Q(s_t, a′)"),
]

_SARSA_MISTAKES = [
    Diagnostic(
        "used_max",
        _q_variant(_max_next),
        "Used max_a′ Q(s_t, a′): that is Q-learning. SARSA bootstraps from the action actually taken next: "
        "target = r_t + discount_t · Q(s_t, a_t).",
    ),
    Diagnostic(
        "no_discount",
        _q_variant(lambda q, s, a, r, g, s2, a2: r + q[s2, a2]),
        f"Forgot the discount. Your target is r_t + Q(s_t, a_t); it should be r_t + discount_t · Q(s_t, a_t). "
        f"{_TERMINAL_NOTE}",
    ),
    Diagnostic(
        "previous_action",
        _q_variant(lambda q, s, a, r, g, s2, a2: r + g * q[s2, a]),
        "Bootstrapped from Q(s_t, a_tm1), the previous action. SARSA uses the next action a_t: "
        "target = r_t + discount_t · Q(s_t, a_t).",
    ),
    Diagnostic(
        "current_state",
        _q_variant(lambda q, s, a, r, g, s2, a2: r + g * q[s, a2]),
        "Bootstrapped from Q(s_tm1, a_t), the current state. The target uses the next state: "
        "r_t + discount_t · Q(s_t, a_t).",
    ),
    Diagnostic(
        "mean_over_next_actions",
        _q_variant(lambda q, s, a, r, g, s2, a2: r + g * q[s2].mean()),
        "Averaged over the next actions. That is expected SARSA with a uniform policy; SARSA(0) bootstraps from "
        "the action actually taken: Q(s_t, a_t).",
    ),
    *_update_mistakes(_sarsa_next, "r_t + discount_t · Q(s_t, a_t)"),
]

_TRANSITION_DISCOUNT_MISTAKES = [
    Diagnostic(
        "bootstraps_from_terminal",
        lambda terminated, truncated, gamma: float(gamma),
        "Bootstrapped from a terminal state. You return γ even when the transition terminated; a terminal state "
        "has no future, so its value is 0 and the target is just r: return 0 when terminated.",
    ),
    Diagnostic(
        "truncation_terminates",
        lambda terminated, truncated, gamma: 0.0 if (terminated or truncated) else float(gamma),
        "Treated a time-limit truncation as termination. A truncated episode was cut off, not finished: the "
        "state it reached still has a future, so the target bootstraps with γ. Only `terminated` gives 0.",
    ),
    Diagnostic(
        "no_gamma",
        lambda terminated, truncated, gamma: 0.0 if terminated else 1.0,
        "Forgot γ. You return 1 − terminated; the discount of an ordinary transition is γ: return γ unless "
        "terminated, 0 if terminated.",
    ),
    Diagnostic(
        "inverted",
        lambda terminated, truncated, gamma: float(gamma) if terminated else 0.0,
        "Inverted the condition. You return γ when the transition terminated and 0 otherwise; it is the other "
        "way round: 0 when terminated (no bootstrap), γ otherwise.",
    ),
]


# =========================================================================== ε-greedy: a statistical check
_N_DRAWS = 2500
_Z = 5.0  # tolerance in binomial standard deviations


class _Draws:
    """What a policy did on one case: how often it chose each action, or why the draws stopped."""

    def __init__(self, counts: np.ndarray | None = None, problem: Mismatch | None = None) -> None:
        self.counts = counts
        self.problem = problem
        self.error: BaseException | None = None
        self.trace = ""


def _is_action(a: Any, n_actions: int) -> str | None:
    """Why ``a`` is not an action in ``[0, n_actions)``, or None."""
    if isinstance(a, np.ndarray) and a.shape == () and a.dtype.kind in "iu":
        a = a.item()
    if isinstance(a, (bool, np.bool_)) or not isinstance(a, (int, np.integer)):
        return f"returned {describe(a)} ({type(a).__name__}); an action is an integer in [0, {n_actions})"
    if not 0 <= a < n_actions:
        return f"returned action {a}, outside [0, {n_actions})"
    return None


def _observe_policy(fn: Any, case: Case, limit: float | None) -> _Draws:
    """Call ``fn(q_row, epsilon, rng)`` ``_N_DRAWS`` times on copies; count the actions; check reproducibility."""
    q_row, epsilon, rng = case.kwargs["q_row"], case.kwargs["epsilon"], case.kwargs["rng"]
    n_actions = q_row.shape[0]
    row = q_row.copy()
    gen = copy.deepcopy(rng)
    counts = np.zeros(n_actions, dtype=np.int64)
    out = _Draws()
    try:
        with time_limit(limit):
            for a in call_repeatedly(fn, (row, epsilon, gen), _N_DRAWS):
                problem = _is_action(a, n_actions)
                if problem:
                    return _Draws(problem=Mismatch("action", problem))
                counts[int(a)] += 1
            if not np.array_equal(row, q_row):
                return _Draws(problem=Mismatch("changed_input", "you changed `q_row` in place"))
            sequences = []
            for _ in range(2):
                gen = copy.deepcopy(rng)
                draws = call_repeatedly(fn, (q_row.copy(), epsilon, gen), 30)
                problems = [p for p in (_is_action(a, n_actions) for a in draws) if p]
                if problems:
                    return _Draws(problem=Mismatch("action", problems[0]))
                sequences.append([int(a) for a in draws])
    except KeyboardInterrupt:
        raise
    except BaseException as exc:  # a student's code may raise anything
        out.error, out.trace = exc, student_trace(exc)
        return out
    if sequences[0] != sequences[1]:
        return _Draws(
            problem=Mismatch(
                "rng",
                "two generators in the same state gave different actions, so your function draws its random "
                "numbers elsewhere (np.random.*, random.*); draw them from the `rng` argument (rng.random(), "
                "rng.integers(n)) so that runs are reproducible",
            )
        )
    out.counts = counts
    return out


def _predict_policy(probs: Any, case: Case) -> np.ndarray:
    return np.asarray(probs(case.kwargs["q_row"], case.kwargs["epsilon"]), dtype=float)


def _compare_frequencies(got: _Draws, probs: np.ndarray, case: Case) -> list[Mismatch]:
    if got.error is not None:
        return [Mismatch("error", f"raised {type(got.error).__name__}: {got.error}")]
    if got.problem is not None:
        return [got.problem]
    freq = got.counts / _N_DRAWS
    allowed = _Z * np.sqrt(probs * (1 - probs) / _N_DRAWS)
    excess = np.abs(freq - probs) - allowed
    if np.all(excess <= 1e-12):
        return []
    a = int(np.argmax(excess / np.maximum(allowed, 1.0 / _N_DRAWS)))
    greedy = case.kwargs["q_row"] == case.kwargs["q_row"].max()
    kind = "a greedy action" if greedy[a] else "not greedy"
    return [
        Mismatch(
            "frequency",
            f"action {a} ({kind}) was chosen in {freq[a]:.1%} of {_N_DRAWS} draws; ε-greedy chooses it with "
            f"probability {probs[a]:.1%} (± {allowed[a]:.1%} allowed)",
        )
    ]


def _greedy_probs(q_row: np.ndarray, pick: str = "uniform") -> np.ndarray:
    q_row = np.asarray(q_row, dtype=float)
    greedy = q_row == q_row.max()
    out = np.zeros(q_row.size)
    if pick == "first":
        out[np.flatnonzero(greedy)[0]] = 1.0
    elif pick == "last":
        out[np.flatnonzero(greedy)[-1]] = 1.0
    else:
        out[greedy] = 1.0 / greedy.sum()
    return out


def _explore_non_greedy(q_row: np.ndarray, epsilon: float) -> np.ndarray:
    greedy = _greedy_probs(q_row)
    others = greedy == 0
    if not others.any():
        return greedy
    return (1 - epsilon) * greedy + epsilon * others / others.sum()


def _argmin_probs(q_row: np.ndarray, epsilon: float) -> np.ndarray:
    """ε-greedy around np.argmin (the first of tied minima)."""
    return epsilon / q_row.size + (1 - epsilon) * _greedy_probs(-np.asarray(q_row, dtype=float), "first")


def _never_last(q_row: np.ndarray, epsilon: float) -> np.ndarray:
    n = q_row.size
    explore = np.full(n, 1.0 / (n - 1)) if n > 1 else np.ones(1)
    explore[-1] = 0.0 if n > 1 else 1.0
    return epsilon * explore + (1 - epsilon) * _greedy_probs(q_row)


_EPSILON_GREEDY_MISTAKES = [
    Diagnostic(
        "never_explores",
        lambda q_row, epsilon: _greedy_probs(q_row),
        "Never explores. Your function always picks a greedy action; with probability ε it must pick a "
        "uniformly random action instead (if rng.random() < epsilon: ...).",
    ),
    Diagnostic(
        "always_random",
        lambda q_row, epsilon: np.full(q_row.size, 1.0 / q_row.size),
        "Always picks a random action. Explore only with probability ε; otherwise pick a greedy action "
        "(one with the largest Q).",
    ),
    Diagnostic(
        "epsilon_swapped",
        lambda q_row, epsilon: epsilon_greedy_probs(q_row, 1.0 - epsilon),
        "Explores with probability 1 − ε. ε is the probability of the random action: if rng.random() < epsilon, "
        "explore; else act greedily.",
    ),
    Diagnostic(
        "explores_non_greedy_only",
        _explore_non_greedy,
        "Explores among the non-greedy actions only. With probability ε you pick one of the other A − 1 actions, "
        "so each has probability ε/(A − 1) and the greedy one exactly 1 − ε. ε-greedy draws its random action "
        "from all A actions: the greedy action has probability 1 − ε + ε/A and each other ε/A.",
    ),
    Diagnostic(
        "ties_first",
        lambda q_row, epsilon: epsilon / q_row.size + (1 - epsilon) * _greedy_probs(q_row, "first"),
        "Breaks ties toward the first greedy action. np.argmax returns the first maximum, so with a table of "
        "zeros your agent always takes action 0; pick uniformly among the tied greedy actions (e.g. "
        "rng.choice(np.flatnonzero(q_row == q_row.max()))).",
    ),
    Diagnostic(
        "ties_last",
        lambda q_row, epsilon: epsilon / q_row.size + (1 - epsilon) * _greedy_probs(q_row, "last"),
        "Breaks ties toward the last greedy action. Pick uniformly among the tied greedy actions "
        "(e.g. rng.choice(np.flatnonzero(q_row == q_row.max()))).",
    ),
    Diagnostic(
        "greedy_is_argmin",
        _argmin_probs,
        "Acts greedily toward the smallest Q. The greedy action maximises Q(s, a): argmax, not argmin.",
    ),
    Diagnostic(
        "never_explores_last_action",
        _never_last,
        "Never explores the last action. Your random action comes from the first A − 1 actions only; "
        "rng.integers(n) already excludes n (draw rng.integers(len(q_row)), or int(rng.random() * A)).",
    ),
]


def _policy_cases(rng: np.random.Generator) -> list[Case]:
    specs = [
        (np.array([0.1, 0.7, -0.2, 0.3]), 0.1, "one greedy action, ε = 0.1", ()),
        (np.array([1.0, -0.5, 0.2, 0.4]), 0.5, "one greedy action, ε = 0.5", ()),
        (np.array([0.2, 0.9, 0.9, -0.1]), 0.1, "two tied greedy actions, ε = 0.1", ("ties",)),
        (np.zeros(4), 0.2, "a row of zeros (all tied), ε = 0.2", ("ties",)),
        (np.array([0.3, -0.1, 0.8, 0.0]), 0.0, "ε = 0", ("ε = 0",)),
        (np.array([0.5, 0.5, 0.1, 0.5]), 0.0, "ε = 0, three tied greedy actions", ("ε = 0", "ties")),
        (np.array([0.0, 2.0, 1.0, -1.0]), 1.0, "ε = 1", ("ε = 1",)),
        (np.array([-0.3, 0.4]), 0.3, "two actions, ε = 0.3", ()),
        (np.array([-3.0, -1.0, -2.0, -5.0, -4.0]), 0.2, "five actions, all values negative, ε = 0.2", ()),
    ]
    return [
        Case(
            {"q_row": q_row, "epsilon": eps, "rng": np.random.default_rng(int(rng.integers(2**31)))},
            label,
            frozenset(tags),
        )
        for q_row, eps, label, tags in specs
    ]


# =========================================================================== the registry
BELLMAN_BACKUP = register(
    Exercise(
        name="bellman_backup",
        signature="bellman_backup(P, R, v, gamma) -> v_new",
        summary="v_new(s) = max_a [R(s,a) + γ Σ_s′ P(s,a,s′) v(s′)], a new (S,) array",
        reference=bellman_backup,
        make_cases=_bellman_cases,
        diagnostics=_BELLMAN_MISTAKES,
        returns="v_new (the return value)",
        tag_hints={
            "terminal": "A terminal state is absorbing with reward 0; with γ = 1 its value must stay 0.",
            "γ = 0": "With γ = 0 only the immediate reward counts: v_new(s) = max_a R(s,a).",
        },
        notebook=_NOTEBOOK,
    )
)

VALUE_ITERATION = register(
    Exercise(
        name="value_iteration",
        signature="value_iteration(P, R, gamma, theta) -> v",
        summary="repeat v ← T v from v = 0 until max_s |Δv| < θ; return v (≈ v*)",
        reference=value_iteration,
        make_cases=lambda rng: _planning_cases(rng, False),
        diagnostics=_VALUE_ITERATION_MISTAKES,
        returns="v (the return value)",
        atol=1e-6,
        rtol=1e-6,
        explain=_not_converged,
        tag_hints={**_PLANNING_HINTS, "γ = 0": "With γ = 0, v*(s) = max_a R(s,a)."},
        notebook=_NOTEBOOK,
    )
)

POLICY_EVALUATION = register(
    Exercise(
        name="policy_evaluation",
        signature="policy_evaluation(P, R, pi, gamma, theta) -> v",
        summary="repeat v ← Σ_a π(a|s)[R(s,a) + γ Σ_s′ P(s,a,s′) v(s′)] from v = 0 until max_s |Δv| < θ",
        reference=policy_evaluation,
        make_cases=lambda rng: _planning_cases(rng, True),
        diagnostics=_POLICY_EVALUATION_MISTAKES,
        returns="v (the return value)",
        atol=1e-6,
        rtol=1e-6,
        explain=_not_converged,
        tag_hints=_PLANNING_HINTS,
        notebook=_NOTEBOOK,
    )
)

TRANSITION_DISCOUNT = register(
    Exercise(
        name="transition_discount",
        signature="transition_discount(terminated, truncated, gamma) -> discount_t",
        summary="0 when the transition terminated, else γ (a truncation still bootstraps)",
        reference=transition_discount,
        make_cases=_transition_discount_cases,
        diagnostics=_TRANSITION_DISCOUNT_MISTAKES,
        returns="discount_t (the return value)",
        tag_hints={
            "truncated": "A truncation (time limit) is not a termination: the target still bootstraps with γ.",
            "terminated": "On termination there is no next state to bootstrap from: discount_t = 0.",
        },
        notebook=_NOTEBOOK,
    )
)

_TD_HINTS = {
    "terminal": "On a terminal transition discount_t = 0, so the target is just r_t; use discount_t, not your own γ.",
    "self-loop": "When s_t == s_tm1, compute the target from the table *before* you change Q(s_tm1, a_tm1).",
    "ties": "Several next actions share the maximum; the max is still one number.",
    "zeros": "With integer inputs, make sure nothing is computed in integer arithmetic.",
    "all costs": "Every value here is negative: a max must be able to be negative (start it from -np.inf, not 0).",
}

Q_LEARNING_UPDATE = register(
    Exercise(
        name="q_learning_update",
        signature="q_learning_update(q, s_tm1, a_tm1, r_t, discount_t, s_t, alpha) -> td_error",
        summary="Q(s,a) += α (r + γ_t max_a′ Q(s′,a′) − Q(s,a)) in place; return the TD error δ",
        reference=_library_q_learning_update,
        make_cases=lambda rng: _td_cases(rng, False),
        diagnostics=_Q_LEARNING_MISTAKES,
        in_place=("q",),
        returns="the returned TD error δ",
        tag_hints=_TD_HINTS,
        notebook=_NOTEBOOK,
    )
)

SARSA_UPDATE = register(
    Exercise(
        name="sarsa_update",
        signature="sarsa_update(q, s_tm1, a_tm1, r_t, discount_t, s_t, a_t, alpha) -> td_error",
        summary="Q(s,a) += α (r + γ_t Q(s′,a′) − Q(s,a)) in place; return the TD error δ",
        reference=_library_sarsa_update,
        make_cases=lambda rng: _td_cases(rng, True),
        diagnostics=_SARSA_MISTAKES,
        in_place=("q",),
        returns="the returned TD error δ",
        tag_hints={**_TD_HINTS, "greedy next action": "Only here is Q(s_t, a_t) the max of the row."},
        notebook=_NOTEBOOK,
    )
)

EPSILON_GREEDY = register(
    Exercise(
        name="epsilon_greedy",
        signature="epsilon_greedy(q_row, epsilon, rng) -> action",
        summary="with probability ε a uniformly random action, else a greedy one (ties uniformly); rng draws",
        reference=_library_epsilon_greedy,
        make_cases=_policy_cases,
        diagnostics=_EPSILON_GREEDY_MISTAKES,
        returns="the action",
        observe=_observe_policy,
        oracle=epsilon_greedy_probs,
        predict=_predict_policy,
        compare=_compare_frequencies,
        tag_hints={
            "ties": "When several actions share the maximum, the greedy choice is uniform among them.",
            "ε = 0": "With ε = 0 the policy is greedy: it never explores.",
            "ε = 1": "With ε = 1 every action is equally likely.",
        },
        notebook=_NOTEBOOK,
    )
)

check_bellman_backup = make_checker(BELLMAN_BACKUP)
check_value_iteration = make_checker(VALUE_ITERATION)
check_policy_evaluation = make_checker(POLICY_EVALUATION)
check_transition_discount = make_checker(TRANSITION_DISCOUNT)
check_q_learning_update = make_checker(Q_LEARNING_UPDATE)
check_sarsa_update = make_checker(SARSA_UPDATE)
check_epsilon_greedy = make_checker(EPSILON_GREEDY)
