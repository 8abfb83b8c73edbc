r"""Intra-option learning: learn about every option from every step (Sutton, Precup & Singh 1999, §6–7).

Background
----------
SMDP methods (:mod:`hrl_teach.tabular.smdp`) learn about an option only when it is run
from start to stop, one update per execution. But a Markov option's value and model
obey one-step equations (Bellman equations *within* the option), so every primitive
transition ``(s, a, r, s′)`` says something about **every option whose policy would
have taken ``a`` in ``s``**, even options that were not running, even when the
behaviour was something else entirely (off-policy). *Intra-option* methods update all
those options after every step. Here the options must be **deterministic** in the
states where they are updated (``π_o(s) = a`` or not; the paper states its convergence
result for intra-option Q-learning for deterministic Markov options). Stochastic
options would need the action's probability ratio ``π_o(a|s)/b(a|s)`` under the
behaviour ``b``; that is not provided, and the learners refuse stochastic options.

An option ``o`` is *consistent* with the step when ``s`` is in its domain
(``I_o ∪ {β_o < 1}``) and ``π_o(s) = a`` (:attr:`OptionArrays.action`).

Key equations
-------------
*Intra-option Q-learning* (the paper's §7): for every option ``o`` consistent with
``(s, a)``::

    U(s′, o) = (1 − β_o(s′)) Q(s′, o) + β_o(s′) max_{o′ ∈ O_s′} Q(s′, o′)
    Q(s, o) ← Q(s, o) + α [r + γ U(s′, o) − Q(s, o)]

``U`` is the value of arriving in ``s′`` *with ``o`` running*: it goes on (value
``Q(s′, o)``) or stops and the best option is picked. On a terminal ``s′`` the target is
``r`` (``discount_t = 0``). The fixed point is the same ``Q*_O`` as SMDP Q-learning's.

*Intra-option model learning* (the paper's §6): the models obey the one-step equations
of :mod:`hrl_teach.tabular.options`, so for every consistent ``o``::

    r^o_s     ← r^o_s     + α [r + γ (1 − β_o(s′)) r^o_s′ − r^o_s]
    p^o_{sx}  ← p^o_{sx}  + α [γ (1 − β_o(s′)) p^o_{s′x} + γ β_o(s′) 1(s′ = x) − p^o_{sx}]    for all x

No transition starts in a goal state, so the model rows of goal states keep their
initial value 0. Those rows are never used (no option is chosen at a goal), and they
may differ from the exact model, which for an option with ``β = 1`` at the goal has
``p^o_{gg} = γ``; compare learned and exact models on non-goal states.

All targets of one step are computed from the tables *before* any entry changes, so
the order in which the options are updated cannot matter (it could otherwise when
``s′ = s``, after a blocked move).

API
---
:func:`intra_option_q_learning` and :func:`intra_option_model_learning` (validated,
returning dataclasses) call the jitted loops :func:`run_intra_option_episodes` and
:func:`run_intra_option_model_episodes`; :func:`intra_option_q_update` and
:func:`intra_option_model_update` are the per-transition updates.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from hrl_teach.envs.grid import GridMaze
from hrl_teach.tabular.model import GridModel, njit_loop, sample_categorical, sample_start, sample_step
from hrl_teach.tabular.options import Option, OptionArrays
from hrl_teach.tabular.smdp import (
    _check_episodes,
    _check_rate,
    _prepare,
    _state_values,
    _stops,
    epsilon_greedy_available,
    max_available,
)

__all__ = [
    "BEHAVIOURS",
    "IntraOptionModelResult",
    "IntraOptionResult",
    "intra_option_model_learning",
    "intra_option_model_update",
    "intra_option_q_learning",
    "intra_option_q_update",
    "run_intra_option_episodes",
    "run_intra_option_model_episodes",
]

#: How the behaviour picks primitive actions: name → code used by the jitted loop.
#: ``"random"``: uniformly random actions, no option is ever executed (the paper's Fig. 10);
#: ``"options"``: ε-greedy choice among the available options, each run until it stops.
BEHAVIOURS = {"random": 0, "options": 1}


# --------------------------------------------------------------------------- the updates
@njit(cache=True)
def intra_option_q_update(q, s_tm1, a_tm1, r_t, discount_t, s_t, initiation, action, termination, alpha):
    """Intra-option Q-learning after one primitive step; updates ``q`` in place, returns how many options changed.

    For every option ``o`` with ``action[o, s_tm1] == a_tm1`` (deterministic and
    consistent)::

        U = (1 − β_o(s_t)) Q(s_t, o) + β_o(s_t) max_{o′ : initiation[o′, s_t]} Q(s_t, o′)
        Q(s_tm1, o) += α (r_t + discount_t · U − Q(s_tm1, o))

    ``q`` is ``(S, O)``; ``initiation``, ``action``, ``termination`` are ``(O, S)`` as in
    :class:`~hrl_teach.tabular.options.OptionArrays`; ``discount_t`` is ``γ`` (0 if
    ``s_t`` is terminal). Only the entries ``q[s_tm1, o]`` of consistent options change.
    Sutton, Precup & Singh (1999), §7. jit-compiled by Numba.
    """
    n_options = q.shape[1]
    best = max_available(q[s_t], initiation[:, s_t])
    targets = np.empty(n_options)
    for o in range(n_options):
        if action[o, s_tm1] == a_tm1:
            beta = termination[o, s_t]
            u = (1.0 - beta) * q[s_t, o] + beta * best
            targets[o] = r_t + discount_t * u
    n_updated = 0
    for o in range(n_options):
        if action[o, s_tm1] == a_tm1:
            q[s_tm1, o] += alpha * (targets[o] - q[s_tm1, o])
            n_updated += 1
    return n_updated


@njit(cache=True)
def intra_option_model_update(r_model, p_model, s_tm1, a_tm1, r_t, gamma, s_t, action, termination, alpha):
    """Intra-option model learning after one primitive step, in place; returns how many options changed.

    For every option ``o`` with ``action[o, s_tm1] == a_tm1``, with ``β = β_o(s_t)``::

        r^o(s_tm1)    += α (r_t + γ (1 − β) r^o(s_t) − r^o(s_tm1))
        p^o(s_tm1, x) += α (γ (1 − β) p^o(s_t, x) + γ β 1(x = s_t) − p^o(s_tm1, x))   for every x

    ``r_model`` is ``(O, S)``, ``p_model`` ``(O, S, S)``. Only the rows ``s_tm1`` of the
    consistent options change. Sutton, Precup & Singh (1999), §6. jit-compiled by Numba.
    """
    n_options, n_states = r_model.shape
    n_updated = 0
    row = np.empty(n_states)
    for o in range(n_options):
        if action[o, s_tm1] != a_tm1:
            continue
        beta = termination[o, s_t]
        go_on = gamma * (1.0 - beta)
        r_target = r_t + go_on * r_model[o, s_t]
        for x in range(n_states):  # the target row first: s_t may equal s_tm1
            row[x] = go_on * p_model[o, s_t, x]
        row[s_t] += gamma * beta
        r_model[o, s_tm1] += alpha * (r_target - r_model[o, s_tm1])
        for x in range(n_states):
            p_model[o, s_tm1, x] += alpha * (row[x] - p_model[o, s_tm1, x])
        n_updated += 1
    return n_updated


# The loops below compile without numba's runtime (hrl_teach.tabular.model.njit_loop), so they must not
# allocate; the two updates above allocate a scratch buffer per call. These twins give the same numbers
# in place: every target reads only entries that the pass has not written yet (tested bit for bit).
@njit(cache=True, inline="always")
def _intra_option_q_step(q, s_tm1, a_tm1, r_t, discount_t, s_t, initiation, action, termination, alpha):
    """:func:`intra_option_q_update` in one pass, without the ``targets`` buffer.

    The target of option ``o`` reads ``Q(s_t, o)`` and the max, computed first; the pass has
    changed only ``Q(s_tm1, o′)`` for options ``o′`` before ``o``, so not these, even when
    ``s_t = s_tm1``.
    """
    best = max_available(q[s_t], initiation[:, s_t])
    n_updated = 0
    for o in range(q.shape[1]):
        if action[o, s_tm1] == a_tm1:
            beta = termination[o, s_t]
            u = (1.0 - beta) * q[s_t, o] + beta * best
            target = r_t + discount_t * u
            q[s_tm1, o] += alpha * (target - q[s_tm1, o])
            n_updated += 1
    return n_updated


@njit(cache=True, inline="always")
def _intra_option_model_step(r_model, p_model, s_tm1, a_tm1, r_t, gamma, s_t, action, termination, alpha):
    """:func:`intra_option_model_update` in one pass, without the ``row`` buffer.

    The target of entry ``x`` of row ``s_tm1`` reads only entry ``x`` of row ``s_t``, before
    it is written (when ``s_t = s_tm1``, it is the same entry).
    """
    n_options, n_states = r_model.shape
    n_updated = 0
    for o in range(n_options):
        if action[o, s_tm1] != a_tm1:
            continue
        beta = termination[o, s_t]
        go_on = gamma * (1.0 - beta)
        r_target = r_t + go_on * r_model[o, s_t]
        r_model[o, s_tm1] += alpha * (r_target - r_model[o, s_tm1])
        for x in range(n_states):
            target = go_on * p_model[o, s_t, x]
            if x == s_t:
                target += gamma * beta
            p_model[o, s_tm1, x] += alpha * (target - p_model[o, s_tm1, x])
        n_updated += 1
    return n_updated


# --------------------------------------------------------------------------- the loops
@njit(cache=True)
def _random_action(n_actions, rng):
    return min(n_actions - 1, int(rng.random() * n_actions))


@njit(cache=True, inline="always")
def _record(history, i, table):
    """``history[i] = table`` for 2-D tables, element by element (the loops allocate nothing)."""
    for x in range(table.shape[0]):
        for y in range(table.shape[1]):
            history[i, x, y] = table[x, y]


@njit_loop
def run_intra_option_episodes(
    model, options, q, n_episodes, alpha, gamma, epsilon, behaviour, rng, steps, checkpoints, q_history
):
    """Run ``n_episodes`` of intra-option Q-learning, updating the ``(S, O)`` table ``q`` in place.

    ``behaviour`` 0: uniformly random primitive actions; 1: ε-greedy options, each run
    until it stops (the option being run is updated like every other consistent one).
    ``steps[e]`` receives each episode's length; after episode ``checkpoints[i]`` (counted
    from 1) ``q`` is copied into ``q_history[i]``. jit-compiled by Numba.
    """
    n_actions = model.direction_cdf.shape[1]
    initiation = options.initiation  # (O, S): the options available in s are initiation[:, s]
    next_checkpoint = 0
    for e in range(n_episodes):
        s = sample_start(model, rng)
        t = 0
        o = -1  # the option being executed (behaviour 1)
        while True:
            if behaviour == 0:
                a = _random_action(n_actions, rng)
            else:
                if o < 0:
                    o = epsilon_greedy_available(q[s], initiation[:, s], epsilon, rng)
                a = sample_categorical(options.policy_cdf[o, s], rng)
            s_next, r, terminated, truncated = sample_step(model, s, a, t, rng)
            t += 1
            _intra_option_q_step(
                q,
                s,
                a,
                r,
                0.0 if terminated else gamma,
                s_next,
                options.initiation,
                options.action,
                options.termination,
                alpha,
            )
            if terminated or truncated:
                break
            if o >= 0 and _stops(options.termination[o], s_next, rng):
                o = -1
            s = s_next
        steps[e] = t
        while next_checkpoint < checkpoints.shape[0] and checkpoints[next_checkpoint] == e + 1:
            _record(q_history, next_checkpoint, q)
            next_checkpoint += 1


@njit_loop
def run_intra_option_model_episodes(
    model, options, r_model, p_model, n_episodes, alpha, gamma, rng, steps, checkpoints, r_history
):
    """Run ``n_episodes`` of uniformly random actions, learning the option models by intra-option updates.

    ``r_model`` ``(O, S)`` and ``p_model`` ``(O, S, S)`` are updated in place; after
    episode ``checkpoints[i]`` ``r_model`` is copied into ``r_history[i]``.
    jit-compiled by Numba.
    """
    n_actions = model.direction_cdf.shape[1]
    next_checkpoint = 0
    for e in range(n_episodes):
        s = sample_start(model, rng)
        t = 0
        while True:
            a = _random_action(n_actions, rng)
            s_next, r, terminated, truncated = sample_step(model, s, a, t, rng)
            t += 1
            _intra_option_model_step(
                r_model, p_model, s, a, r, gamma, s_next, options.action, options.termination, alpha
            )
            if terminated or truncated:
                break
            s = s_next
        steps[e] = t
        while next_checkpoint < checkpoints.shape[0] and checkpoints[next_checkpoint] == e + 1:
            _record(r_history, next_checkpoint, r_model)
            next_checkpoint += 1


# --------------------------------------------------------------------------- the Python API
@dataclass
class IntraOptionResult:
    """What :func:`intra_option_q_learning` returns."""

    q: np.ndarray
    """``(S, O)`` learned option values (entries outside an option's domain keep ``q_init``)."""
    v: np.ndarray
    """``(S,)`` ``max_{o ∈ O_s} Q(s, o)`` (0 where nothing is available)."""
    steps: np.ndarray
    """Primitive steps of each episode."""
    checkpoints: np.ndarray
    """Episode counts after which ``q_history`` was recorded."""
    q_history: np.ndarray
    """``(len(checkpoints), S, O)``: ``q`` after each checkpoint episode."""


@dataclass
class IntraOptionModelResult:
    """What :func:`intra_option_model_learning` returns."""

    reward: np.ndarray
    """``(O, S)`` learned ``r^o_s``."""
    transition: np.ndarray
    """``(O, S, S)`` learned ``p^o_{ss′}``."""
    steps: np.ndarray
    """Primitive steps of each episode."""
    checkpoints: np.ndarray
    """Episode counts after which ``reward_history`` was recorded."""
    reward_history: np.ndarray
    """``(len(checkpoints), O, S)``: the reward model after each checkpoint episode."""


def _check_checkpoints(checkpoints, n_episodes: int) -> np.ndarray:
    if checkpoints is None:
        return np.array([n_episodes], dtype=np.int64)
    points = np.asarray(checkpoints, dtype=np.int64)
    if points.ndim != 1 or points.size == 0 or (np.diff(points) <= 0).any() or points[0] < 1:
        raise ValueError("checkpoints must be an increasing 1-D sequence of episode counts ≥ 1")
    if points[-1] > n_episodes:
        raise ValueError(f"checkpoints go up to {points[-1]} but only {n_episodes} episodes are run")
    return points


def _require_deterministic(arrays: OptionArrays) -> None:
    domain = arrays.initiation | (arrays.termination < 1.0)
    stochastic = np.flatnonzero((domain & (arrays.action < 0)).any(axis=1))
    if stochastic.size:
        raise ValueError(
            f"intra-option learning here needs deterministic options, but options {stochastic.tolist()} are "
            "stochastic in some state of their domain (I ∪ {β < 1})"
        )


def intra_option_q_learning(
    env: GridMaze | GridModel,
    options: Sequence[Option] | OptionArrays,
    n_episodes: int,
    *,
    alpha: float = 0.25,
    gamma: float = 0.9,
    behaviour: str = "random",
    epsilon: float = 0.1,
    seed: int | np.random.Generator | None = 0,
    q_init: float | np.ndarray = 0.0,
    checkpoints: Sequence[int] | None = None,
) -> IntraOptionResult:
    """Intra-option Q-learning of all ``options`` for ``n_episodes`` episodes (module docstring).

    ``behaviour="random"`` (default) picks uniformly random primitive actions and never
    executes an option, the paper's Fig. 10 experiment; ``"options"`` runs ε-greedy
    options. ``checkpoints``: episode counts after which ``q`` is recorded (default: the
    last episode). The options must be deterministic on their domains.
    """
    if behaviour not in BEHAVIOURS:
        raise ValueError(f"unknown behaviour {behaviour!r}; choose one of {sorted(BEHAVIOURS)}")
    alpha = _check_rate("alpha", alpha, 0.0, 1.0)
    gamma = _check_rate("gamma", gamma, 0.0, 1.0)
    epsilon = _check_rate("epsilon", epsilon, 0.0, 1.0)
    n_episodes = _check_episodes(n_episodes)
    model, arrays, q = _prepare(env, options, q_init)
    _require_deterministic(arrays)
    points = _check_checkpoints(checkpoints, n_episodes)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    steps = np.zeros(n_episodes, dtype=np.int64)
    history = np.zeros((points.size, *q.shape))
    run_intra_option_episodes(
        model, arrays, q, n_episodes, alpha, gamma, epsilon, BEHAVIOURS[behaviour], rng, steps, points, history
    )
    return IntraOptionResult(q, _state_values(q, arrays.initiation), steps, points, history)


def intra_option_model_learning(
    env: GridMaze | GridModel,
    options: Sequence[Option] | OptionArrays,
    n_episodes: int,
    *,
    alpha: float = 0.25,
    gamma: float = 0.9,
    seed: int | np.random.Generator | None = 0,
    checkpoints: Sequence[int] | None = None,
) -> IntraOptionModelResult:
    """Learn the models ``r^o``, ``p^o`` of all ``options`` from uniformly random actions by intra-option updates.

    The learned models approach :func:`~hrl_teach.tabular.options.option_models` of the
    same options (module docstring). ``checkpoints`` as for :func:`intra_option_q_learning`.
    """
    alpha = _check_rate("alpha", alpha, 0.0, 1.0)
    gamma = _check_rate("gamma", gamma, 0.0, 1.0)
    n_episodes = _check_episodes(n_episodes)
    model, arrays, _ = _prepare(env, options, 0.0)
    _require_deterministic(arrays)
    points = _check_checkpoints(checkpoints, n_episodes)
    n_options, n_states = arrays.initiation.shape
    r_model = np.zeros((n_options, n_states))
    p_model = np.zeros((n_options, n_states, n_states))
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    steps = np.zeros(n_episodes, dtype=np.int64)
    history = np.zeros((points.size, n_options, n_states))
    run_intra_option_model_episodes(
        model, arrays, r_model, p_model, n_episodes, alpha, gamma, rng, steps, points, history
    )
    return IntraOptionModelResult(r_model, p_model, steps, points, history)
