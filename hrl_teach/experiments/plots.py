"""Pictures of training runs: learning curves from the per-episode data of either deep agent."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
from matplotlib.axes import Axes

__all__ = ["plot_learning_curves"]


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

    ``episodes``: ``OptionCriticResults.episodes`` or ``PPOResult.episodes`` (or the
    ``episodes.csv`` of a run folder). ``label``: the column naming the lines (``agent``,
    ``seed``, or any column merged in, such as ``termination_reg``; string values are used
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
    for key, group in episodes.groupby(label, sort=True):
        smooth = group["length"].rolling(window, min_periods=1).median()
        name = key if isinstance(key, str) else f"{label} {key}"
        ax.plot(group[steps].to_numpy(), smooth.to_numpy(), label=name, **line_kwargs)
    if threshold is not None:
        ax.axhline(threshold, color="0.4", linestyle="--", linewidth=1.0, label=f"{threshold:g} steps")
    ax.set_yscale("log")
    ax.set_xlabel("environment steps")
    ax.set_ylabel(f"episode length (median of {window})")
    ax.grid(True, which="both", alpha=0.3)
    if len(ax.get_lines()) <= 12:
        ax.legend(fontsize=8)
    finite = episodes["length"].to_numpy()
    if len(finite):
        ax.set_ylim(max(1.0, 0.8 * float(np.min(finite))), 1.25 * float(np.max(finite)))
    return ax
