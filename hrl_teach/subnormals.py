r"""Float32 subnormals flushed to zero while a trainer computes, and why no weight changes.

A float32 below ``FLT_MIN ≈ 1.2e-38`` is *subnormal*. x86 CPUs compute with subnormal inputs
or results through a microcode assist, 10–20× slower than ordinary arithmetic (an RMSprop
step over float32 arrays: 1.3 ns per element, 14 ns when the gradients are 1e-21 so that their
squares are subnormal, 27 ns when the running averages are; ``benchmarks/README_option_critic.md``).
Both trainers make them all the time: a place cell far from the robot is 1e-20–1e-38, the
first layer's gradient is that input times the error, and its square, the running average of
RMSprop (Option-Critic) or Adam (PPO), is subnormal; a weight without gradient keeps
decaying its average, ``v ← 0.99 v``, into the subnormal range.

The CPU can instead flush such values to zero (the FTZ and DAZ bits of the SSE control
register, what ``torch.set_flush_denormal(True)`` sets for the calling thread, numba's
compiled code included). That changes only values under ``1.2e-38``, and those cannot reach a
weight: the step is ``θ ← θ − lr · g / (√v + ε)`` with ``ε = 1e-8`` (RMSprop) or ``1e-5`` /
``1e-8`` (Adam), and ``√v + ε`` rounds to ``ε`` in float32 for any ``v`` below about
``2e-31``, subnormal or zero; a flushed gradient ``g < 1.2e-38`` moves a weight by at most
``lr · 1.2e-30``, far below the spacing of float32 numbers near any weight the networks hold.
Checked, not only argued: the parameters and episode tables of fixed-seed runs agree bit for
bit with and without flushing (``tests/test_subnormals.py``; 40,000 lockstep steps of five
four-rooms Option-Critic agents and four PPO iterations with the paper's network in the
benchmarks); only the optimisers' running averages differ, in those tiny values.

The trainers compute inside :func:`flushing_subnormals` unless the environment variable
``HRL_TEACH_KEEP_SUBNORMALS=1`` asks for IEEE arithmetic throughout (for instance to compare
with a run made before 2026-12-21, whose optimiser states hold the subnormals). The setting
belongs to the thread, so each worker process or thread applies it for itself, and the
previous setting is restored when the outermost trainer call returns. Torch's own worker
threads (``torch.set_num_threads(n)`` with ``n > 1``) keep IEEE arithmetic: the same weights,
less of the gain; the experiments run one thread per worker.
"""

from __future__ import annotations

import functools
import os
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TypeVar

import numpy as np

__all__ = ["KEEP_VARIABLE", "flushing_now", "flushing_subnormals", "keeps_subnormals", "with_flushed_subnormals"]

KEEP_VARIABLE = "HRL_TEACH_KEEP_SUBNORMALS"
"""Set to 1 (or true/yes) to compute with IEEE subnormals (slower, the same weights)."""

_depth = threading.local()
_FLT_MIN = np.finfo(np.float32).tiny  # the smallest normal float32
F = TypeVar("F", bound=Callable)


def keeps_subnormals() -> bool:
    """True when :data:`KEEP_VARIABLE` asks for IEEE subnormals."""
    return os.environ.get(KEEP_VARIABLE, "").strip().lower() in ("1", "true", "yes")


def flushing_now() -> bool:
    """Whether this thread flushes float32 subnormals now (half of ``FLT_MIN`` computes to zero)."""
    return bool(_FLT_MIN * np.float32(0.5) == 0.0)


@contextmanager
def flushing_subnormals() -> Iterator[bool]:
    """Flush float32 subnormals to zero in this thread inside the block; yields whether it does.

    Nested blocks cost almost nothing (only the outermost one touches the control register);
    the outermost restores the setting it found. Does nothing under :data:`KEEP_VARIABLE` or
    where the CPU cannot flush (``torch.set_flush_denormal`` returns False).
    """
    depth = getattr(_depth, "value", 0)
    if depth:
        _depth.value = depth + 1
        try:
            yield _depth.flushing
        finally:
            _depth.value -= 1
        return
    import torch  # here, so that reading the setting (the result store) does not load torch

    before = flushing_now()
    wanted = not keeps_subnormals()
    flushing = before
    if wanted != before and torch.set_flush_denormal(wanted):  # False: this CPU cannot flush
        flushing = wanted
    _depth.value, _depth.flushing = 1, flushing
    try:
        yield flushing
    finally:
        _depth.value = 0
        if flushing != before:
            torch.set_flush_denormal(before)


def with_flushed_subnormals(method: F) -> F:
    """Run ``method`` inside :func:`flushing_subnormals` (for the trainers' step and advance)."""

    @functools.wraps(method)
    def wrapper(*args, **kwargs):
        with flushing_subnormals():
            return method(*args, **kwargs)

    return wrapper  # type: ignore[return-value]
