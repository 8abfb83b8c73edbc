"""One switch that shrinks every run for CI and class: ``HRL_TEACH_FAST=1`` (``smoke``: smaller still, for tests).

Experiments, figures and notebooks call :func:`scaled` for their sizes, so the same code
runs at paper scale by default and in seconds in fast mode::

    n_runs = scaled(350, fast=10)
"""

from __future__ import annotations

import os
from typing import TypeVar

__all__ = ["fast_mode", "scaled", "smoke_mode"]

T = TypeVar("T")


def fast_mode() -> bool:
    """True when the environment variable ``HRL_TEACH_FAST`` is set to 1/true/yes (or ``smoke``)."""
    return os.environ.get("HRL_TEACH_FAST", "").strip().lower() in {"1", "true", "yes", "on", "smoke"}


def smoke_mode() -> bool:
    """True when ``HRL_TEACH_FAST=smoke``: fast mode, and the paper's experiments at
    :meth:`~hrl_teach.experiments.base.Scale.smoke` (seconds: the tests execute the chapters so; nothing converges)."""
    return os.environ.get("HRL_TEACH_FAST", "").strip().lower() == "smoke"


def scaled(full: T, fast: T) -> T:
    """``fast`` in fast mode, else ``full`` (sizes, but also step sizes, maze names, ...)."""
    return fast if fast_mode() else full
