"""The pieces of the authors' PPO update that a rollout-buffer PPO does not have (docs/paper_setup.md §10).

The authors' PPO script was never committed; what follows is inferred from a later copy of it
in their FAIRIS framework. Instead of a rollout buffer it keeps a **memory** of transitions
and updates every few steps (``PPOConfig.n_steps = 5``) on **windows** of it:

1. the new transitions are appended to the memory (the transitions carried from the last
   update first, in their order);
2. window starts, in memory positions, for a memory of ``n`` transitions:
   one window ending at every episode end ``i`` in the memory, starting at ``max(0, i − L + 1)``,
   and the *recent* windows ``max(0, n − R·L), max(0, n − R·L) + L, …`` below ``n``
   (:func:`window_starts`; L = 20 steps, R = 10 windows);
3. every epoch shuffles the starts and cuts them into minibatches of ``batch_size`` starts;
   a minibatch is the concatenation of the windows ``[s, min(s + L, n))`` of its starts
   (:func:`window_minibatches`). Windows may overlap and repeat transitions (the trainer runs its
   networks once per distinct position and repeats the outputs: the same loss). With 32 starts per
   minibatch and a memory of at most ~80 transitions there is one minibatch: each of the 4
   epochs is one full-batch step;
4. after the update only the last ``C`` episode endings are kept, each with the ``S − 1``
   steps before it: positions ``max(0, i − S + 1) … i`` for the last C episode ends i
   (:func:`carried_positions`; C = 8, S = 9). With no episode end in memory nothing is kept.
   Positions are memory positions, as in the authors' code: since every update drops the steps
   that are not near an episode end, an episode that ends has at most its last ``n_steps``
   steps in memory, and its 9 positions reach back into the endings carried before it (with
   ``n_steps = 5`` the carried memory is 8 × 5 = 40 transitions, not 72).

The advantages of the memory come from :func:`hrl_teach.deep.ppo_losses.leaky_gae_advantages`
(the authors' GAE, which leaks across episode ends) or from the usual
:func:`~hrl_teach.deep.ppo_losses.gae_advantages`, over the memory in its order, with the
values V(s_t) the critic gave when the step was taken (stored, as the authors did).

Everything here is a small pure function of arrays; the trainer (:mod:`hrl_teach.deep.ppo`)
composes them.
"""

from __future__ import annotations

import numpy as np

__all__ = ["carried_positions", "padded_rows", "window_minibatches", "window_starts"]


def window_starts(dones: np.ndarray, window_length: int, recent_windows: int) -> np.ndarray:
    """Start positions of the windows of a memory whose episode ends are ``dones`` (``(n,)`` bool).

    Episode-end windows first, in memory order: ``max(0, i − L + 1)`` for every ``i`` with
    ``dones[i]``; then the recent windows ``range(max(0, n − R·L), n, L)``. ``L`` is
    ``window_length``, ``R`` is ``recent_windows``. Duplicates are kept (a window may be drawn
    twice, as in the authors' code).
    """
    dones = np.asarray(dones, dtype=bool)
    n = dones.shape[0]
    ends = np.flatnonzero(dones)
    at_ends = np.maximum(0, ends - window_length + 1)
    recent = np.arange(max(0, n - recent_windows * window_length), n, window_length)
    return np.concatenate([at_ends, recent]).astype(np.int64)


def window_minibatches(
    starts: np.ndarray, n: int, window_length: int, batch_size: int, rng: np.random.Generator
) -> list[np.ndarray]:
    """One epoch's minibatches: the starts shuffled by ``rng``, cut into groups of ``batch_size``, each expanded.

    A group of starts ``s`` becomes the memory positions ``concat_s range(s, min(s + L, n))``, in
    the shuffled order. Returns a list of ``int64`` position arrays (one per minibatch).
    """
    order = np.asarray(starts, dtype=np.int64)[rng.permutation(len(starts))]
    batches = []
    for first in range(0, len(order), batch_size):
        group = order[first : first + batch_size]
        batches.append(np.concatenate([np.arange(s, min(s + window_length, n)) for s in group]).astype(np.int64))
    return batches


def carried_positions(dones: np.ndarray, endings: int, steps: int) -> np.ndarray:
    """Positions kept for the next update: the last ``endings`` episode ends, each with ``steps − 1`` steps before it.

    The union of ``range(max(0, i − steps + 1), i + 1)`` over the last ``endings`` positions i
    with ``dones[i]``, in increasing order (overlaps counted once). Empty when no episode
    ended or ``endings`` is 0.
    """
    ends = np.flatnonzero(np.asarray(dones, dtype=bool))
    if endings <= 0 or ends.size == 0:
        return np.zeros(0, dtype=np.int64)
    keep = np.zeros(int(ends[-1]) + 1, dtype=bool)
    for i in ends[-endings:]:
        keep[max(0, int(i) - steps + 1) : int(i) + 1] = True
    return np.flatnonzero(keep).astype(np.int64)


def padded_rows(rows: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Stack index rows of different lengths: ``(K, B_max)`` indices (padding repeats index 0) and a bool mask."""
    width = max(1, max(len(r) for r in rows))
    index = np.zeros((len(rows), width), dtype=np.int64)
    mask = np.zeros((len(rows), width), dtype=bool)
    for k, r in enumerate(rows):
        index[k, : len(r)] = r
        mask[k, : len(r)] = True
    return index, mask
