"""Experiment 4: the termination regulariser ξ, swept from 0.00 to 0.10 (four rooms).

Claim of the paper: ξ matters. Over ξ ∈ {0.00, 0.01, …, 0.10} (5 seeds each), a one-way
ANOVA finds significant differences in convergence time (p = 2.7e-10), average option length
(p = 7.9e-09) and shortest path (p = 1.4e-06): larger ξ gives longer options (1.03 steps at
ξ = 0 to 33–45 at ξ ≥ 0.08), slower convergence and longer paths — the options degenerate.

ξ is a per-agent setting, so the whole sweep (55 agents at paper scale) trains as one batch
in lockstep (:class:`~hrl_teach.deep.OptionCriticTrainer`). The option length is the mean
duration of the completed options (docs/paper_setup.md §8; ``mean_option_length``).
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
from matplotlib.figure import Figure

from hrl_teach.deep import preset
from hrl_teach.experiments.base import (
    Condition,
    Reproduction,
    Scale,
    default_scale,
    judged_with_caps,
    on_maze,
    run_experiment,
)
from hrl_teach.experiments.plots import plot_xi_sweep, title_experiment
from hrl_teach.stats import claims_table, one_way_anova, tukey_hsd

__all__ = ["PAPER", "PAPER_P", "claims", "conditions", "figure", "paper_table", "run", "tukey_tables"]

NUMBER = 4
NAME = "exp4_termination_sweep"
MAZE = "four_rooms"

#: The paper's experiment-4 table (docs/paper_setup.md §9): per ξ, mean convergence time, option length, shortest path.
PAPER = pd.DataFrame(
    [
        (0.00, 91826.2, 1.033, 31.4),
        (0.01, 112609.8, 4.960, 32.0),
        (0.02, 145782.4, 5.168, 30.6),
        (0.03, 117765.0, 6.814, 31.6),
        (0.04, 189630.2, 5.786, 31.2),
        (0.05, 239664.8, 8.655, 33.8),
        (0.06, 422088.8, 16.801, 37.0),
        (0.07, 419348.4, 24.593, 42.6),
        (0.08, 500578.8, 45.302, 50.4),
        (0.09, 441668.2, 36.145, 46.8),
        (0.10, 500335.6, 33.392, 41.8),
    ],
    columns=["xi", "convergence", "option_length", "path"],
)
#: The paper's ANOVA p-values.
PAPER_P = {"convergence": 2.721e-10, "option_length": 7.927e-09, "path": 1.415e-06}

_METRICS = (
    ("convergence_steps", "convergence", "ξ changes the convergence time", "convergence time (steps)"),
    ("mean_option_length", "option_length", "ξ changes the average option length", "average option length (steps)"),
    ("best_length", "path", "ξ changes the shortest path", "shortest path (steps)"),
)

#: The figure's panels: option length first (it separates the values of ξ soonest).
_PANELS = (_METRICS[1], _METRICS[0], _METRICS[2])


def conditions(scale: Scale) -> list[Condition]:
    """One batch: every ξ of ``scale.xis`` × every seed, learned terminations, four rooms."""
    maze = scale.maze or MAZE
    configs = [
        preset("paper", maze=maze, seed=s, step_cap=scale.cap_for(maze), xi=xi) for xi in scale.xis for s in scale.seeds
    ]
    return [Condition(f"sweep-{maze}", configs, {"maze": maze})]


def claims(agents: pd.DataFrame) -> pd.DataFrame:
    """One-way ANOVA across ξ on convergence time, average option length and shortest path."""
    rows = [
        one_way_anova(agents[column], agents["xi"], claim=on_maze(claim, agents), metric=metric, paper_p=PAPER_P[key])
        for column, key, claim, metric in _METRICS
    ]
    if "converged" in agents.columns:
        rows[0] = judged_with_caps(rows[0], agents, "xi")
    return claims_table(rows)


def tukey_tables(agents: pd.DataFrame) -> pd.DataFrame:
    """Tukey's HSD between every pair of ξ for each measure: which values of ξ differ (``hrl_teach.stats.tukey_hsd``).

    One row per (measure, pair of ξ) with ``metric``, ``group1``, ``group2`` (the two ξ),
    ``meandiff``, ``p_adj``, ``lower``, ``upper`` and ``reject``; a measure with a ξ of fewer
    than two finite runs is left out (Tukey needs a spread within every group).
    """
    frames = []
    for column, _, _, metric in _METRICS:
        finite = agents[pd.to_numeric(agents[column], errors="coerce").abs() < float("inf")]
        counts = finite.groupby("xi").size()
        if len(counts) < 2 or counts.min() < 2:
            continue
        pairs = tukey_hsd(finite[column], finite["xi"].round(2))
        frames.append(pairs.assign(metric=metric)[["metric", *pairs.columns]])
    columns = ["metric", "group1", "group2", "meandiff", "p_adj", "lower", "upper", "reject"]
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=columns)


def paper_table(agents: pd.DataFrame) -> pd.DataFrame:
    """Per ξ: our means beside the paper's (convergence time, option length, shortest path)."""
    paper = PAPER.set_index(PAPER["xi"].round(2))
    rows = []
    for xi, mine in agents.groupby("xi", sort=True):
        key = round(float(xi), 2)
        row = {"xi": float(xi), "seeds": len(mine), "converged": int(mine["converged"].sum())}
        for column, name, _, _ in _METRICS:
            row[f"{name} (ours)"] = float(mine[column].mean())
            row[f"{name} (paper)"] = float(paper.loc[key, name]) if key in paper.index else float("nan")
        rows.append(row)
    return pd.DataFrame(rows)


def figure(result: Reproduction) -> Figure:
    """Option length, convergence time and shortest path against ξ: ours (mean ± CI, seeds) beside the paper's line."""
    fig = Figure(figsize=(15, 4.2), layout="constrained")
    axes = fig.subplots(1, 3, squeeze=False)[0]
    for ax, (column, paper_column, _, _) in zip(axes, _PANELS, strict=True):
        plot_xi_sweep(result.agents, PAPER, ax, column=column, paper_column=paper_column)
    return title_experiment(fig, NUMBER, result.scale)


def run(scale: Scale | None = None, out_dir: str | Path | None = None, *, progress: bool = True) -> Reproduction:
    """Train the sweep (resuming an interrupted run), run the ANOVAs, write the tables."""
    scale = scale or default_scale()
    return run_experiment(NAME, conditions(scale), claims, paper_table, figure, scale, out_dir, progress)
