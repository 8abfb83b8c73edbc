r"""One-step temporal-difference learning: Q-learning and SARSA(0) on a gridworld.

Background
----------
Both learn action values ``Q(s, a)`` from sampled transitions ``(s, a, r, s′)``:

* **Q-learning** (Watkins 1989; Sutton & Barto 2018, eq. 6.8), off-policy:
  ``Q(s, a) ← Q(s, a) + α [r + γ_t max_a′ Q(s′, a′) − Q(s, a)]``
* **SARSA(0)** (Rummery & Niranjan 1994; Sutton & Barto 2018, eq. 6.7), on-policy:
  ``Q(s, a) ← Q(s, a) + α [r + γ_t Q(s′, a′) − Q(s, a)]`` with ``a′`` the next action taken.

``γ_t`` is the discount of the transition: ``γ`` normally, ``0`` when ``s′`` is terminal
(no bootstrap). A time-limit truncation is *not* terminal: the target still bootstraps
from ``s′``.

The update functions take one transition (rlax-style names: ``q`` the table, ``s_tm1,
a_tm1, r_t, discount_t, s_t``) and return the TD error; the episode loops are jitted with
numba and take the random generator as an argument.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from hrl_teach.envs.grid import GridMaze
from hrl_teach.tabular.model import GridModel, grid_model, njit_loop, sample_start, sample_step
from hrl_teach.tabular.policies import boltzmann, epsilon_greedy, row_max

__all__ = [
    "BEHAVIOURS",
    "TDResult",
    "q_learning",
    "q_learning_update",
    "run_td_episodes",
    "sarsa",
    "sarsa_update",
]

#: Behaviour policies of the learners: name → code used by the jitted loop.
BEHAVIOURS = {"epsilon_greedy": 0, "boltzmann": 1}


@njit(cache=True, inline="always")
def q_learning_update(q, s_tm1, a_tm1, r_t, discount_t, s_t, alpha):
    """``Q(s,a) += α (r + γ_t max_a′ Q(s′,a′) − Q(s,a))`` in place; returns the TD error.

    jit-compiled by Numba.
    """
    td_error = r_t + discount_t * row_max(q[s_t]) - q[s_tm1, a_tm1]
    q[s_tm1, a_tm1] += alpha * td_error
    return td_error


@njit(cache=True, inline="always")
def sarsa_update(q, s_tm1, a_tm1, r_t, discount_t, s_t, a_t, alpha):
    """``Q(s,a) += α (r + γ_t Q(s′,a′) − Q(s,a))`` in place; returns the TD error.

    jit-compiled by Numba.
    """
    td_error = r_t + discount_t * q[s_t, a_t] - q[s_tm1, a_tm1]
    q[s_tm1, a_tm1] += alpha * td_error
    return td_error


@njit(cache=True, inline="always")
def _act(q_row, behaviour, epsilon, temperature, rng):
    if behaviour == 1:
        return boltzmann(q_row, temperature, rng)
    return epsilon_greedy(q_row, epsilon, rng)


@njit_loop
def run_td_episodes(
    model, q, n_episodes, alpha, gamma, epsilon, temperature, behaviour, on_policy, rng, steps, returns
):
    """Run ``n_episodes`` of Q-learning (``on_policy=False``) or SARSA(0) (``True``), updating ``q``.

    ``steps[e]`` and ``returns[e]`` receive each episode's length and undiscounted return.
    ``behaviour``: 0 ε-greedy, 1 Boltzmann with ``temperature``. jit-compiled by Numba.
    """
    for e in range(n_episodes):
        s = sample_start(model, rng)
        a = _act(q[s], behaviour, epsilon, temperature, rng)
        total = 0.0
        t = 0
        while True:
            s_next, r, terminated, truncated = sample_step(model, s, a, t, rng)
            t += 1
            total += r
            discount = 0.0 if terminated else gamma
            a_next = _act(q[s_next], behaviour, epsilon, temperature, rng)
            if on_policy:
                sarsa_update(q, s, a, r, discount, s_next, a_next, alpha)
            else:
                q_learning_update(q, s, a, r, discount, s_next, alpha)
            if terminated or truncated:
                break
            s = s_next
            a = a_next
        steps[e] = t
        returns[e] = total


@dataclass
class TDResult:
    """What a TD learner returns."""

    q: np.ndarray
    """``(S, A)`` learned action values."""
    steps: np.ndarray
    """Length of each episode."""
    returns: np.ndarray
    """Undiscounted return of each episode."""


def _learn(env, n_episodes, alpha, gamma, epsilon, behaviour, temperature, seed, q_init, on_policy) -> TDResult:
    if behaviour not in BEHAVIOURS:
        raise ValueError(f"unknown behaviour {behaviour!r}; choose one of {sorted(BEHAVIOURS)}")
    for name, value, lo, hi in (("alpha", alpha, 0.0, 1.0), ("gamma", gamma, 0.0, 1.0), ("epsilon", epsilon, 0.0, 1.0)):
        if not (lo <= value <= hi):
            raise ValueError(f"{name} must be in [{lo}, {hi}], got {value}")
    if temperature <= 0:
        raise ValueError(f"temperature must be positive, got {temperature}")
    if int(n_episodes) != n_episodes or n_episodes < 1:
        raise ValueError(f"n_episodes must be a positive integer, got {n_episodes!r}")
    model: GridModel = env if isinstance(env, GridModel) else grid_model(env)
    n_states, n_actions = model.direction_cdf.shape[:2]
    q = np.array(q_init, dtype=np.float64) if np.ndim(q_init) else np.full((n_states, n_actions), float(q_init))
    if q.shape != (n_states, n_actions):
        raise ValueError(f"q_init must be a number or an array of shape {(n_states, n_actions)}, got {q.shape}")
    steps = np.zeros(int(n_episodes), dtype=np.int64)
    returns = np.zeros(int(n_episodes))
    rng = np.random.default_rng(seed)
    run_td_episodes(
        model,
        q,
        int(n_episodes),
        alpha,
        gamma,
        epsilon,
        temperature,
        BEHAVIOURS[behaviour],
        on_policy,
        rng,
        steps,
        returns,
    )
    return TDResult(q, steps, returns)


def q_learning(
    env: GridMaze | GridModel,
    n_episodes: int,
    *,
    alpha: float = 0.1,
    gamma: float = 0.99,
    epsilon: float = 0.1,
    behaviour: str = "epsilon_greedy",
    temperature: float = 1.0,
    seed: int | None = 0,
    q_init: float | np.ndarray = 0.0,
) -> TDResult:
    """Q-learning for ``n_episodes`` episodes on a gridworld (see the module docstring)."""
    return _learn(env, n_episodes, alpha, gamma, epsilon, behaviour, temperature, seed, q_init, False)


def sarsa(
    env: GridMaze | GridModel,
    n_episodes: int,
    *,
    alpha: float = 0.1,
    gamma: float = 0.99,
    epsilon: float = 0.1,
    behaviour: str = "epsilon_greedy",
    temperature: float = 1.0,
    seed: int | None = 0,
    q_init: float | np.ndarray = 0.0,
) -> TDResult:
    """SARSA(0) for ``n_episodes`` episodes on a gridworld (see the module docstring)."""
    return _learn(env, n_episodes, alpha, gamma, epsilon, behaviour, temperature, seed, q_init, True)
