r"""SMDP Q-learning: Q-learning where each decision is a whole option (Sutton, Precup & Singh 1999, §4).

Background
----------
With a set of options ``O`` an agent makes a decision only when an option stops: in
``s`` it picks an available option ``o ∈ O_s`` (``s ∈ I_o``), which runs for ``k`` steps,
collecting rewards ``r_{t+1}, …, r_{t+k}``, and stops in ``s′``. From the agent's point of
view that is one transition of a semi-MDP, and Q-learning carries over with the
discounted reward of the whole option in place of one reward and ``γ^k`` in place of
``γ`` (Bradtke & Duff 1995; the paper's SMDP Q-learning, §4). Q-learning with the
primitive options (``k = 1``) is ordinary Q-learning.

The learned ``Q(s, o)`` converges to the optimal option values ``Q*_O(s, o) = r^o_s +
Σ_s′ p^o_{ss′} max_{o′ ∈ O_s′} Q*_O(s′, o′)``, the fixed point of synchronous value
iteration over the same options (:func:`hrl_teach.tabular.options.synchronous_value_iteration`).

Key equations
-------------
With ``r = r_{t+1} + γ r_{t+2} + … + γ^{k−1} r_{t+k}`` the discounted reward of the
option's ``k`` steps::

    Q(s, o) ← Q(s, o) + α [r + γ^k max_{o′ ∈ O_s′} Q(s′, o′) − Q(s, o)]

When the episode *terminates* during the option (a goal) there is nothing to bootstrap
from: the target is ``r`` alone (``discount_t = 0``). When it is *truncated* by the time
limit, the target still bootstraps from the state reached (``discount_t = γ^k``). Both are
different from the option's own termination ``β``, which just ends this decision.

Options are chosen ε-greedily among those available: with probability ε uniformly
among ``O_s``, else a greedy one (ties broken uniformly at random).

API
---
:func:`smdp_q_learning` (validated, returns :class:`SMDPResult`) runs the jitted loop
:func:`run_smdp_episodes`; :func:`smdp_q_learning_update` is the update on one option
transition, :func:`run_option` executes one option until it stops.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from hrl_teach.envs.grid import GridMaze
from hrl_teach.tabular.model import GridModel, grid_model, njit_loop, sample_categorical, sample_start, sample_step
from hrl_teach.tabular.options import Option, OptionArrays, option_arrays

__all__ = [
    "SMDPResult",
    "epsilon_greedy_available",
    "greedy_available",
    "max_available",
    "run_option",
    "run_smdp_episodes",
    "smdp_q_learning",
    "smdp_q_learning_update",
]


# --------------------------------------------------------------------------- choosing among available options
@njit(cache=True)
def max_available(q_row, available):
    """``max_{o : available[o]} q_row[o]``; 0 when nothing is available. jit-compiled by Numba."""
    best = -np.inf
    for o in range(q_row.shape[0]):
        if available[o] and q_row[o] > best:
            best = q_row[o]
    return best if best > -np.inf else 0.0


@njit(cache=True)
def greedy_available(q_row, available, rng):
    """A greedy option among the available ones, uniform among ties (−1 if none). jit-compiled by Numba."""
    best = max_available(q_row, available)
    count = 0
    for o in range(q_row.shape[0]):
        if available[o] and q_row[o] == best:
            count += 1
    if count == 0:
        return -1
    pick = min(count - 1, int(rng.random() * count))
    for o in range(q_row.shape[0]):
        if available[o] and q_row[o] == best:
            if pick == 0:
                return o
            pick -= 1
    return -1


@njit(cache=True)
def epsilon_greedy_available(q_row, available, epsilon, rng):
    """With probability ε a uniformly random available option, else :func:`greedy_available`. jit-compiled by Numba."""
    if rng.random() < epsilon:
        n = 0
        for o in range(available.shape[0]):
            if available[o]:
                n += 1
        if n == 0:
            return -1
        pick = min(n - 1, int(rng.random() * n))
        for o in range(available.shape[0]):
            if available[o]:
                if pick == 0:
                    return o
                pick -= 1
    return greedy_available(q_row, available, rng)


# --------------------------------------------------------------------------- the update
@njit(cache=True)
def smdp_q_learning_update(q, s_tm1, o_tm1, r_t, discount_t, s_t, available_t, alpha):
    """``Q(s,o) += α (r + γ^k max_{o′ ∈ O_s′} Q(s′,o′) − Q(s,o))`` in place; returns the TD error.

    ``q`` is the ``(S, O)`` table; ``r_t`` the discounted reward of the option's ``k``
    steps; ``discount_t`` is ``γ^k`` (0 if the episode terminated); ``available_t`` the
    ``(O,)`` bool row of options available in ``s_t``. Only ``q[s_tm1, o_tm1]`` changes.
    Sutton, Precup & Singh (1999), §4 (SMDP Q-learning). jit-compiled by Numba.
    """
    td_error = r_t + discount_t * max_available(q[s_t], available_t) - q[s_tm1, o_tm1]
    q[s_tm1, o_tm1] += alpha * td_error
    return td_error


# --------------------------------------------------------------------------- executing an option
@njit(cache=True)
def _stops(termination, s, rng):
    """Does an option with ``β = termination`` stop on arriving in ``s``? (No draw when β is 0 or 1.)"""
    beta = termination[s]
    if beta >= 1.0:
        return True
    if beta <= 0.0:
        return False
    return rng.random() < beta


@njit(cache=True)
def run_option(model, options, o, s, t, gamma, rng):
    """Execute option ``o`` from state ``s`` at episode step ``t`` until it stops or the episode ends.

    Returns ``(s_next, reward, discount, k, terminated, truncated)``: ``reward`` is
    ``Σ_{i<k} γ^i r_{t+i+1}``, ``discount`` is ``γ^k``. jit-compiled by Numba.
    """
    reward = 0.0
    discount = 1.0
    k = 0
    terminated = False
    truncated = False
    while True:
        a = sample_categorical(options.policy_cdf[o, s], rng)
        s, r, terminated, truncated = sample_step(model, s, a, t + k, rng)
        reward += discount * r
        discount *= gamma
        k += 1
        if terminated or truncated or _stops(options.termination[o], s, rng):
            break
    return s, reward, discount, k, terminated, truncated


@njit_loop
def run_smdp_episodes(model, options, q, n_episodes, alpha, gamma, epsilon, rng, steps, decisions):
    """Run ``n_episodes`` of SMDP Q-learning, updating the ``(S, O)`` table ``q`` in place.

    ``steps[e]`` receives the number of primitive steps of episode ``e`` and
    ``decisions[e]`` the number of options it chose. jit-compiled by Numba.
    """
    initiation = options.initiation  # (O, S): the options available in s are initiation[:, s]
    for e in range(n_episodes):
        s = sample_start(model, rng)
        t = 0
        n_decisions = 0
        while True:
            o = epsilon_greedy_available(q[s], initiation[:, s], epsilon, rng)
            s_next, reward, discount, k, terminated, truncated = run_option(model, options, o, s, t, gamma, rng)
            t += k
            n_decisions += 1
            smdp_q_learning_update(
                q, s, o, reward, 0.0 if terminated else discount, s_next, initiation[:, s_next], alpha
            )
            if terminated or truncated:
                break
            s = s_next
        steps[e] = t
        decisions[e] = n_decisions


# --------------------------------------------------------------------------- the Python API
@dataclass
class SMDPResult:
    """What :func:`smdp_q_learning` returns."""

    q: np.ndarray
    """``(S, O)`` learned option values (entries of options not available in ``s`` keep ``q_init``)."""
    v: np.ndarray
    """``(S,)`` ``max_{o ∈ O_s} Q(s, o)`` (0 where nothing is available)."""
    steps: np.ndarray
    """Primitive steps of each episode."""
    decisions: np.ndarray
    """Options chosen in each episode."""


def _check_rate(name: str, value, lo: float, hi: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) or not lo <= value <= hi:
        raise ValueError(f"{name} must be a number in [{lo}, {hi}], got {value!r}")
    return float(value)


def _check_episodes(n_episodes) -> int:
    if isinstance(n_episodes, bool) or not isinstance(n_episodes, (int, np.integer)) or n_episodes < 1:
        raise ValueError(f"n_episodes must be a positive integer, got {n_episodes!r}")
    return int(n_episodes)


def _prepare(env, options, q_init) -> tuple[GridModel, OptionArrays, np.ndarray]:
    """Model, option arrays and a fresh ``(S, O)`` table; checks that every non-goal state has an option."""
    model: GridModel = env if isinstance(env, GridModel) else grid_model(env)
    arrays = options if isinstance(options, OptionArrays) else option_arrays(list(options))
    n_states, n_actions = model.direction_cdf.shape[:2]
    n_options = arrays.initiation.shape[0]
    if arrays.policy_cdf.shape[1:] != (n_states, n_actions):
        raise ValueError(
            f"the options are over (S, A) = {arrays.policy_cdf.shape[1:]}, "
            f"but the gridworld has ({n_states}, {n_actions})"
        )
    bare = np.flatnonzero(~arrays.initiation.any(axis=0) & ~model.is_goal)
    if bare.size:
        raise ValueError(
            f"no option is available in the non-goal states {bare[:8].tolist()}; add options that can start "
            "there (e.g. the primitive options)"
        )
    q = np.array(q_init, dtype=np.float64) if np.ndim(q_init) else np.full((n_states, n_options), float(q_init))
    if q.shape != (n_states, n_options):
        raise ValueError(f"q_init must be a number or an array of shape {(n_states, n_options)}, got {q.shape}")
    return model, arrays, q


def _state_values(q: np.ndarray, initiation: np.ndarray) -> np.ndarray:
    masked = np.where(initiation.T, q, -np.inf)
    return np.where(initiation.any(axis=0), masked.max(axis=1), 0.0)


def smdp_q_learning(
    env: GridMaze | GridModel,
    options: Sequence[Option] | OptionArrays,
    n_episodes: int,
    *,
    alpha: float = 0.125,
    gamma: float = 0.9,
    epsilon: float = 0.1,
    seed: int | np.random.Generator | None = 0,
    q_init: float | np.ndarray = 0.0,
) -> SMDPResult:
    """SMDP Q-learning over ``options`` for ``n_episodes`` episodes (module docstring).

    Defaults are the paper's rooms settings (α = 1/8, γ = 0.9, ε = 0.1). ``env`` supplies
    the dynamics, goal, start distribution and time limit (``GridMaze.max_episode_steps``;
    build the env with ``max_episode_steps=None`` for none). ``seed`` is an int or a
    ``np.random.Generator``; the same seed gives the same run, compiled or under
    ``NUMBA_DISABLE_JIT=1``.
    """
    alpha = _check_rate("alpha", alpha, 0.0, 1.0)
    gamma = _check_rate("gamma", gamma, 0.0, 1.0)
    epsilon = _check_rate("epsilon", epsilon, 0.0, 1.0)
    n_episodes = _check_episodes(n_episodes)
    model, arrays, q = _prepare(env, options, q_init)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    steps = np.zeros(n_episodes, dtype=np.int64)
    decisions = np.zeros(n_episodes, dtype=np.int64)
    run_smdp_episodes(model, arrays, q, n_episodes, alpha, gamma, epsilon, rng, steps, decisions)
    return SMDPResult(q, _state_values(q, arrays.initiation), steps, decisions)
