"""Small helpers the course notebooks share: library source on screen, smoothed learning curves, figure reports.

``show`` displays the source of library functions (read from the library, never copied into a
notebook); ``smooth`` and ``plot_curve`` draw learning curves as a moving average, the median over
seeds with the band between the 25th and 75th percentiles; ``log_steps_axis`` gives a log-scaled
"steps" axis plain tick labels; ``report`` shows a reproduction's figure, claim and checks; ``sized`` picks a
run size: the paper's (opt-in), the default, or the fast one.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Iterable
from typing import Any, TypeVar

import numpy as np
from matplotlib.axes import Axes
from matplotlib.lines import Line2D
from matplotlib.ticker import LogLocator, NullFormatter, ScalarFormatter

from hrl_teach.budget import scaled
from hrl_teach.errors import UserError

__all__ = ["log_steps_axis", "plot_curve", "report", "show", "sized", "smooth", "source_of"]

T = TypeVar("T")


def sized(paper_scale: bool, *, paper: T, default: T, fast: T) -> T:
    """A run size with three levels: ``paper`` when the notebook's opt-in ``PAPER_SCALE`` flag is set, else
    ``default``, or ``fast`` with ``HRL_TEACH_FAST=1`` (:func:`hrl_teach.budget.scaled`)."""
    return paper if paper_scale else scaled(default, fast=fast)


def source_of(function: Callable[..., Any]) -> str:
    """The source code of a library function (or class, or method), as ``inspect`` reads it from its file."""
    try:
        return inspect.getsource(function)
    except TypeError:
        raise UserError(f"show() takes library functions, got {type(function).__name__} {function!r}") from None


def show(functions: Callable[..., Any] | Iterable[Callable[..., Any]]) -> None:
    """Display the source of one library function, or of each of a list of them, highlighted as Python."""
    from IPython.display import Code, display

    for function in [functions] if callable(functions) else list(functions):
        display(Code(source_of(function), language="python"))


def smooth(x: Any, window: int) -> np.ndarray:
    """Moving average over the last axis (``window`` points, only where the window fits: ``n − window + 1`` values).

    A 1-D array gives a 1-D array, a 2-D array (one row per seed) one smoothed row per row.
    """
    values = np.asarray(x, dtype=float)
    if values.ndim not in (1, 2):
        raise UserError(f"smooth() takes a 1-D or 2-D array, got shape {values.shape}")
    if not isinstance(window, (int, np.integer)) or not 1 <= window <= values.shape[-1]:
        raise UserError(f"smooth() needs a whole window between 1 and {values.shape[-1]} (the length), got {window!r}")
    kernel = np.ones(int(window)) / window
    rows = np.array([np.convolve(row, kernel, mode="valid") for row in np.atleast_2d(values)])
    return rows[0] if values.ndim == 1 else rows


def plot_curve(ax: Axes, values: Any, label: str, window: int, **style: Any) -> Line2D:
    """The median over rows (seeds) of each row's moving average, with the 25th–75th percentile band.

    The x axis counts from ``window`` (the first point averages entries 1…window); returns the median's line.
    """
    curves = np.atleast_2d(smooth(values, window))
    x = np.arange(curves.shape[1]) + window
    lo, mid, hi = np.percentile(curves, [25, 50, 75], axis=0)
    (line,) = ax.plot(x, mid, label=label, **style)
    ax.fill_between(x, lo, hi, alpha=0.2, color=line.get_color())
    return line


def log_steps_axis(ax: Axes) -> Axes:
    """A log-scaled y axis with ticks at 1, 2 and 5 per decade, written as plain numbers (20, not 2×10¹)."""
    ax.set_yscale("log")
    ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    ax.yaxis.set_major_formatter(ScalarFormatter())
    ax.yaxis.set_minor_formatter(NullFormatter())
    return ax


def report(result: Any) -> None:
    """Show a reproduction: its figure (``result.path``), the paper's claim and ours, and each named check.

    Works with any result that has ``path`` and ``claim`` (a claim written as "Paper: … Ours: …" is split in
    two lines) and, optionally, ``data["checks"]`` (name → passed).
    """
    from IPython.display import Image, display

    display(Image(filename=str(result.path)))
    claim = str(result.claim)
    paper, sep, ours = claim.partition(" Ours: ")
    print(paper)
    if sep:
        print("Ours: " + ours)
    data = getattr(result, "data", None)
    checks = data.get("checks", {}) if isinstance(data, dict) else {}
    for name, ok in checks.items():
        print(f"  {'✓' if ok else '✗'} {name}")
