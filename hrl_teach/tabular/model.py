"""A gridworld as plain arrays, so that numba-jitted learners can sample it.

:func:`grid_model` turns a :class:`~hrl_teach.envs.grid.GridMaze` into a :class:`GridModel`
(a NamedTuple of arrays); :func:`sample_step` and :func:`sample_start` then draw exactly
the transitions of ``GridMaze.step``/``reset`` (the same ``move_to``, ``direction_probs``
and rewards), inside compiled loops. Random numbers come from a ``np.random.Generator``
passed in; only ``rng.random()`` is used, so a loop gives the same numbers compiled or
under ``NUMBA_DISABLE_JIT=1``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from hrl_teach.envs.grid import GridMaze

__all__ = ["GridModel", "grid_model", "njit_loop", "sample_categorical", "sample_start", "sample_step"]


try:  # numba's private option that compiles a function without reference counting (see njit_loop)
    from numba.core.cpu import CPUTargetOptions

    _NO_REFCOUNT = {"_nrt": False} if hasattr(CPUTargetOptions, "_nrt") else {}
except ImportError:  # pragma: no cover - a numba without it: compile with the counting
    _NO_REFCOUNT = {}

njit_loop = njit(cache=True, **_NO_REFCOUNT)
"""The decorator of the learners' episode loops: ``njit(cache=True, _nrt=False)``.

``_nrt=False`` compiles the loop without numba's runtime (NRT), i.e. without counting the
references to arrays. Such a loop must not allocate (``np.empty`` and the like do not
compile); it need not, since every table arrives as an argument and lives as long as the
call. The counting costs an atomic instruction whenever a table, a row view of it or the
random generator is handed to a helper, and numba's pass that removes such pairs leaves
most of them in a loop with branches: in our loops they took more than half of the time of
a step. Nothing computed changes. The option is private (numba's own ``register_jitable``
docstring shows it); should a numba version lack it, the loops compile with the counting.
"""


class GridModel(NamedTuple):
    """The dynamics of a :class:`GridMaze` as arrays (state numbering as in ``GridMaze``)."""

    move_to: np.ndarray
    """``(S, D)`` int64: where moving in direction ``d`` from ``s`` lands."""
    blocked: np.ndarray
    """``(S, D)`` bool: that move hit a wall (the agent stayed put)."""
    direction_cdf: np.ndarray
    """``(S, A, D)`` cumulative probabilities of the direction actually moved for action ``a`` in
    ``s`` (``GridMaze.direction_probs`` is the same for every ``s``; other dynamics need not be)."""
    reward: np.ndarray
    """``(S, D)`` reward of moving from ``s`` in direction ``d``."""
    is_goal: np.ndarray
    """``(S,)`` bool: terminal states."""
    start_states: np.ndarray
    """int64 states an episode starts from, uniformly (one entry: a fixed start)."""
    max_steps: int
    """Time limit (truncation), 0 for none."""
    r_timeout: float
    """Reward of the time-limit step, NaN: the ordinary reward."""
    timeout_is_terminal: bool
    """Report the time-limit step as terminated too."""


def grid_model(env: GridMaze) -> GridModel:
    """The arrays behind ``env``'s ``step``/``reset`` (its goal, start, rewards and time limit).

    Variants (another goal, other dynamics) are ``model._replace(...)`` of the result.
    """
    if not isinstance(env, GridMaze):
        env = getattr(env, "unwrapped", env)
    if not isinstance(env, GridMaze):
        raise TypeError(f"grid_model needs a GridMaze, got {type(env).__name__}")
    spec = env.reward
    is_goal = np.zeros(env.n_states, dtype=np.bool_)
    is_goal[env.goal_states] = True
    reward = np.where(env.move_blocked, spec.blocked, spec.step)
    reward = np.where(is_goal[env.move_to], spec.goal, reward).astype(np.float64)
    if env.start_cell is None:
        starts = np.flatnonzero(~is_goal)
    else:
        starts = np.array([env.state_of(*env.start_cell)])
    probs = np.broadcast_to(env.direction_probs, (env.n_states, *env.direction_probs.shape))
    cdf = np.cumsum(probs, axis=2)
    cdf[:, :, -1] = 1.0  # guard against rounding: every u in [0, 1) finds a direction
    return GridModel(
        move_to=np.ascontiguousarray(env.move_to, dtype=np.int64),
        blocked=np.ascontiguousarray(env.move_blocked, dtype=np.bool_),
        direction_cdf=cdf,
        reward=reward,
        is_goal=is_goal,
        start_states=starts.astype(np.int64),
        max_steps=0 if env.max_episode_steps is None else int(env.max_episode_steps),
        r_timeout=math.nan if spec.timeout is None else float(spec.timeout),
        timeout_is_terminal=bool(spec.timeout_is_terminal),
    )


@njit(cache=True, inline="always")
def sample_categorical(cdf, rng):
    """Index ``i`` with probability ``cdf[i] − cdf[i−1]`` (one ``rng.random()``). jit-compiled by Numba."""
    u = rng.random()
    for i in range(cdf.shape[0]):
        if u < cdf[i]:
            return i
    return cdf.shape[0] - 1


@njit(cache=True, inline="always")
def sample_start(model, rng):
    """A start state, uniform over ``model.start_states``. jit-compiled by Numba."""
    n = model.start_states.shape[0]
    return model.start_states[min(n - 1, int(rng.random() * n))]


@njit(cache=True, inline="always")
def sample_step(model, s, a, elapsed, rng):
    """One step from ``s`` with action ``a`` after ``elapsed`` steps of the episode.

    Returns ``(s_next, reward, terminated, truncated)`` as ``GridMaze.step`` would.
    jit-compiled by Numba.
    """
    # Fields are read once into locals: numba re-reads a NamedTuple field at every use in a branch.
    max_steps = model.max_steps
    r_timeout = model.r_timeout
    d = sample_categorical(model.direction_cdf[s, a], rng)
    s_next = model.move_to[s, d]
    goal = model.is_goal[s_next]
    timeout = max_steps > 0 and elapsed + 1 >= max_steps
    r = model.reward[s, d]
    if timeout and not goal and not math.isnan(r_timeout):
        r = r_timeout
    return s_next, r, goal or (timeout and model.timeout_is_terminal), timeout
