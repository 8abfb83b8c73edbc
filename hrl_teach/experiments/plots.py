"""Pictures of training runs and experiments.

* :func:`plot_learning_curves`: episode length against steps, from the per-episode data of
  either deep agent;
* :func:`plot_convergence`: one bar per condition of an experiment (mean over seeds, its
  confidence interval, the seeds as dots), the paper's mean beside it;
* :func:`plot_xi_sweep`: a metric against the termination regulariser ξ (experiment 4),
  ours beside the paper's line;
* :func:`plot_variants`, :func:`title_experiment`: pieces of the experiments' own figures
  (each experiment module draws its figure with a ``figure(result)`` function).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

__all__ = ["plot_convergence", "plot_learning_curves", "plot_variants", "plot_xi_sweep", "title_experiment"]


def _step_column(episodes: pd.DataFrame) -> str:
    for name in ("steps", "total_steps"):  # Option-Critic records lockstep steps, PPO the agent's own
        if name in episodes.columns:
            return name
    raise ValueError(
        "episodes has neither a 'steps' (Option-Critic) nor a 'total_steps' (PPO) column; "
        f"pass the episodes DataFrame of a training result (columns: {list(episodes.columns)})"
    )


def plot_learning_curves(
    episodes: pd.DataFrame,
    ax: Axes | None = None,
    *,
    window: int = 20,
    label: str = "agent",
    threshold: float | None = 50,
    **line_kwargs: Any,
) -> Axes:
    """Episode length against environment steps, one line per agent: the running median over ``window`` episodes.

    Agents sharing a ``label`` value (say the five seeds of one ξ) are drawn in one colour
    with one legend entry, each still its own line.

    ``episodes``: ``TrainingResults.episodes`` (either trainer) (or the
    ``episodes.csv`` of a run folder). ``label``: the column naming the lines (``agent``,
    ``seed``, or any column merged in, such as ``xi``; string values are used
    as they are). ``threshold``: a dashed line at
    the convergence rule's path length (None: none). The y axis is logarithmic: lengths
    fall from the 1000-step time limit to a few tens.
    """
    import matplotlib.pyplot as plt

    if not isinstance(episodes, pd.DataFrame) or "length" not in episodes.columns:
        raise ValueError("episodes must be a DataFrame with a 'length' column, one row per finished episode")
    if label not in episodes.columns:
        raise ValueError(f"label {label!r} is not a column of episodes; choose from {list(episodes.columns)}")
    if isinstance(window, bool) or not isinstance(window, int) or window < 1:
        raise ValueError(f"window must be a positive number of episodes, got {window!r}")
    steps = _step_column(episodes)
    if ax is None:
        _, ax = plt.subplots(figsize=(7.0, 4.0))
    # One line per agent (an agent is its condition and its index in the batch); agents that share
    # a label value (the seeds of one ξ, of one variant) share a colour and one legend entry.
    identity = [c for c in ("condition", "agent") if c in episodes.columns and c != label]
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (key, group) in enumerate(episodes.groupby(label, sort=True)):
        name = key if isinstance(key, str) else f"{label} {key}"
        runs = group.groupby(identity, sort=False) if identity else [(None, group)]
        for j, (_, run) in enumerate(runs):
            smooth = run["length"].rolling(window, min_periods=1).median()
            kwargs = {"color": colours[i % len(colours)], **line_kwargs}
            ax.plot(run[steps].to_numpy(), smooth.to_numpy(), label=name if j == 0 else "_nolegend_", **kwargs)
    if threshold is not None:
        ax.axhline(threshold, color="0.4", linestyle="--", linewidth=1.0, label=f"{threshold:g} steps")
    ax.set_yscale("log")
    ax.set_xlabel("environment steps")
    ax.set_ylabel(f"episode length (median of {window})")
    ax.grid(True, which="both", alpha=0.3)
    if episodes[label].nunique() <= 12:
        ax.legend(fontsize=8)
    finite = episodes["length"].to_numpy()
    if len(finite):
        ax.set_ylim(max(1.0, 0.8 * float(np.min(finite))), 1.25 * float(np.max(finite)))
    return ax


# --------------------------------------------------------------------------- the experiments' figures

#: Axis labels of the metrics an experiment's ``agents`` table carries.
_METRIC_LABELS = {
    "convergence_steps": "convergence time (steps)",
    "best_length": "shortest path (steps)",
    "mean_option_length": "average option length (steps)",
    "mean_option_run": "average option run (steps)",
}


def _check_columns(agents: pd.DataFrame, columns: Sequence[str], what: str = "agents") -> None:
    if not isinstance(agents, pd.DataFrame):
        raise ValueError(f"{what} must be a DataFrame (an experiment's result.agents), got {type(agents).__name__}")
    missing = [c for c in columns if c not in agents.columns]
    if missing:
        raise ValueError(f"{what} has no column {missing[0]!r}; its columns are {list(agents.columns)}")


def _finite(values: Any) -> np.ndarray:
    arr = pd.to_numeric(pd.Series(values), errors="coerce").to_numpy(dtype=float)
    return arr[np.isfinite(arr)]


def _spread(n: int, width: float) -> np.ndarray:
    """``n`` offsets evenly over ``[-width/2, width/2]`` (0 for one): the seeds' dots side by side, reproducibly."""
    return np.zeros(n) if n < 2 else np.linspace(-width / 2, width / 2, n)


def _group_name(key: Any, by: Sequence[str]) -> str:
    """A tick label: string values as they are, numbers after their column's name (``xi 0.05``)."""
    parts = key if isinstance(key, tuple) else (key,)
    words = []
    for name, part in zip(by, parts, strict=True):
        if isinstance(part, str):
            words.append(part)
        else:
            words.append(f"{name} {part:g}" if isinstance(part, float) else f"{name} {part}")
    return " / ".join(words)


def plot_convergence(
    agents: pd.DataFrame,
    by: str | Sequence[str],
    ax: Axes | None = None,
    *,
    paper: Mapping[Any, float] | None = None,
    column: str = "convergence_steps",
    confidence: float = 0.95,
) -> Axes:
    """One bar per group of agents: the mean of ``column`` over its seeds, a t confidence interval, each seed a dot.

    ``agents``: an experiment's ``result.agents`` (one row per agent). ``by``: the column(s)
    naming the groups (``"agent"``, ``"variant"``, ``["maze", "agent"]``); groups keep the
    order of their first row. ``column``: the metric, ``convergence_steps`` by default;
    ``best_length`` (the shortest path) and ``mean_option_length`` work the same way.
    Non-finite values (an agent that never reached the goal has best length ∞) are dropped
    and the tick label says how many seeds are left (``n = 2 of 3``); a group with none left
    has no bar.

    The whisker is the ``confidence`` interval of the mean, x̄ ± t·s/√n
    (:func:`hrl_teach.stats.mean_ci`); a group with fewer than two finite values has none.
    ``paper``: the paper's mean per group (keys as the groups' values of ``by``; a tuple
    when ``by`` names several columns), drawn as a black diamond beside each bar; groups it
    does not name get no diamond, and a ``paper`` naming none of the groups is an error.
    Returns the Axes.
    """
    import matplotlib.pyplot as plt

    from hrl_teach.stats import mean_ci

    keys = [by] if isinstance(by, str) else list(by)
    if not keys:
        raise ValueError("by must name at least one column of agents (e.g. 'agent' or ['maze', 'agent'])")
    _check_columns(agents, [*keys, column])
    grouped = list(agents.groupby(keys if len(keys) > 1 else keys[0], sort=False))
    if not grouped:
        raise ValueError("agents has no rows: nothing to plot")
    if paper is not None:
        names = [key for key, _ in grouped]
        if not any(key in paper for key in names):
            raise ValueError(f"paper names none of the groups: its keys are {list(paper)}, the groups {names}")
    if ax is None:
        _, ax = plt.subplots(figsize=(max(4.0, 1.3 * len(grouped) + 2.0), 4.0))

    width = 0.55
    positions = np.arange(len(grouped), dtype=float)
    means, lows, highs, ticks = [], [], [], []
    for x, (key, group) in zip(positions, grouped, strict=True):
        values = _finite(group[column])
        mean, low, high = mean_ci(values, confidence) if values.size else (np.nan, np.nan, np.nan)
        means.append(mean)
        lows.append(low)
        highs.append(high)
        count = f"n = {values.size}" if values.size == len(group) else f"n = {values.size} of {len(group)}"
        ticks.append(f"{_group_name(key, keys)}\n{count}")
        ax.scatter(
            x + _spread(values.size, 0.6 * width), values, s=18, color="black", alpha=0.6, zorder=3,
            label="seeds" if x == 0 else None,
        )  # fmt: skip
    means_arr = np.asarray(means)
    ax.bar(positions, np.nan_to_num(means_arr), width, color="tab:blue", alpha=0.45, label="ours (mean)")
    has_ci = np.isfinite(lows) & np.isfinite(highs)
    if has_ci.any():
        low_arr, high_arr = np.asarray(lows)[has_ci], np.asarray(highs)[has_ci]
        ax.errorbar(
            positions[has_ci], means_arr[has_ci], yerr=[means_arr[has_ci] - low_arr, high_arr - means_arr[has_ci]],
            fmt="none", ecolor="tab:blue", elinewidth=1.6, capsize=5, label=f"{confidence:.0%} CI of the mean",
        )  # fmt: skip
    if paper is not None:
        px = [x + 0.5 * width + 0.12 for x, (key, _) in zip(positions, grouped, strict=True) if key in paper]
        py = [float(paper[key]) for key, _ in grouped if key in paper]
        ax.plot(px, py, ls="", marker="D", ms=7, color="black", label="paper (mean)")
    ax.set_xticks(positions, ticks)
    ax.set_xlim(-0.6, len(grouped) - 0.4)
    ax.set_ylabel(_METRIC_LABELS.get(column, column))
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    return ax


def plot_xi_sweep(
    agents: pd.DataFrame,
    paper: pd.DataFrame | None,
    ax: Axes | None = None,
    *,
    column: str = "mean_option_length",
    paper_column: str = "option_length",
    logy: bool | None = None,
    confidence: float = 0.95,
) -> Axes:
    """A metric against the termination regulariser ξ: ours (mean ± CI per ξ, seeds as dots) beside the paper's.

    ``agents``: experiment 4's ``result.agents`` (``xi`` is ξ; any agents table
    with that column works). ``column``: our metric (``mean_option_length``,
    ``convergence_steps``, ``best_length``); non-finite values are dropped. ``paper``: the
    paper's table with a column ``xi`` and ``paper_column`` (experiment 4's ``PAPER``: its
    columns ``option_length``, ``convergence``, ``path``), drawn as a dashed line over all
    its ξ; None: ours alone. ``logy``: a logarithmic y axis; None means yes for option
    lengths (the paper's run from 1 to 45 steps). Returns the Axes.
    """
    import matplotlib.pyplot as plt

    from hrl_teach.stats import mean_ci

    _check_columns(agents, ["xi", column])
    if paper is not None:
        _check_columns(paper, ["xi", paper_column], what="paper")
    if not len(agents):
        raise ValueError("agents has no rows: nothing to plot")
    if ax is None:
        _, ax = plt.subplots(figsize=(7.0, 4.0))
    xis, means, lows, highs = [], [], [], []
    for xi, group in agents.groupby("xi", sort=True):
        values = _finite(group[column])
        mean, low, high = mean_ci(values, confidence) if values.size else (np.nan, np.nan, np.nan)
        xis.append(float(xi))
        means.append(mean)
        lows.append(low)
        highs.append(high)
        ax.scatter(
            np.full(values.size, float(xi)), values, s=14, color="tab:blue", alpha=0.35, zorder=3,
            label="ours (seeds)" if len(xis) == 1 else None,
        )  # fmt: skip
    x, m = np.asarray(xis), np.asarray(means)
    lo, hi = np.asarray(lows), np.asarray(highs)
    ax.plot(x, m, marker="o", color="tab:blue", label="ours (mean)")
    has_ci = np.isfinite(lo) & np.isfinite(hi)
    if has_ci.any():
        ax.errorbar(
            x[has_ci], m[has_ci], yerr=[m[has_ci] - lo[has_ci], hi[has_ci] - m[has_ci]], fmt="none",
            ecolor="tab:blue", elinewidth=1.4, capsize=4, label=f"{confidence:.0%} CI of the mean",
        )  # fmt: skip
    if paper is not None:
        ordered = paper.sort_values("xi")
        ax.plot(
            ordered["xi"].to_numpy(dtype=float), ordered[paper_column].to_numpy(dtype=float), ls="--", marker="s",
            ms=5, color="black", label="paper (mean of 5 seeds)",
        )  # fmt: skip
    if logy if logy is not None else column in ("mean_option_length", "mean_option_run"):
        ax.set_yscale("log")
    ax.set_xlabel("termination regulariser ξ")
    ax.set_ylabel(_METRIC_LABELS.get(column, column))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return ax


def plot_variants(agents: pd.DataFrame, paper: pd.DataFrame, figure: Figure) -> Figure:
    """Three panels of an experiment that compares variants (2 and 3): convergence time, shortest path, option length.

    ``agents`` has a ``variant`` column; ``paper`` is indexed by variant with columns ``convergence`` and
    ``path`` (the experiment's ``PAPER``), drawn as diamonds beside our bars.
    """
    axes = figure.subplots(1, 3, squeeze=False)[0]
    plot_convergence(agents, "variant", axes[0], paper=paper["convergence"].to_dict())
    plot_convergence(agents, "variant", axes[1], paper=paper["path"].to_dict(), column="best_length")
    plot_convergence(agents, "variant", axes[2], column="mean_option_length")
    return figure


def title_experiment(figure: Figure, number: int, scale: Any) -> Figure:
    """The experiment's title over ``figure``: its number, its question, the scale and the seeds."""
    from hrl_teach.experiments.paper import EXPERIMENTS

    figure.suptitle(f"Experiment {number}: {EXPERIMENTS[number][1]} ({scale.name} scale, {len(scale.seeds)} seeds)")
    return figure
