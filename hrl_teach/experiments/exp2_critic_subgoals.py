"""Experiment 2: learned terminations against critic-created sub-goals (four rooms).

Claim of the paper: Option-Critic with its learned termination function converges
significantly sooner than the variant without one, whose option ends every step so that
the critic alone picks a sub-goal each step (118,490 vs 172,864 steps, t-test p = 3.35e-07),
with paths of the same length (31.5 vs 31.8, p = 0.55).

The variants are :class:`~hrl_teach.deep.OptionCriticConfig` ``termination="learned"`` and
``termination="every_step"`` (β ≡ 1, no termination loss; docs/paper_setup.md §6).

The paper's means are over 20 runs per variant, not 5 (docs/paper_setup.md §10):
``run(Scale.paper().with_runs(PAPER_RUNS))`` or ``hrl-teach experiment 2 --runs 20`` trains
those (into ``exp2_critic_subgoals-paper-20runs/``, beside the 5-seed ``-paper/``).
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
from matplotlib.figure import Figure

from hrl_teach.experiments.base import (
    Condition,
    Reproduction,
    Scale,
    default_scale,
    run_experiment,
    variant_claims,
    variant_conditions,
    variant_table,
)
from hrl_teach.experiments.plots import plot_variants, title_experiment

__all__ = ["PAPER", "PAPER_P", "PAPER_RUNS", "claims", "conditions", "figure", "paper_table", "run"]

NUMBER = 2
NAME = "exp2_critic_subgoals"
MAZE = "four_rooms"
VARIANTS = {"learned": {"termination": "learned"}, "every_step": {"termination": "every_step"}}

#: The paper's experiment-2 numbers (docs/paper_setup.md §9): means over seeds, and the t-tests' p-values.
PAPER = pd.DataFrame(
    {"convergence": [118489.85, 172863.95], "path": [31.5, 31.8]}, index=pd.Index(list(VARIANTS), name="variant")
)
PAPER_P = {"convergence": 3.35e-07, "path": 0.55}
#: Runs per variant behind the paper's means (docs/paper_setup.md §10).
PAPER_RUNS = 20


def conditions(scale: Scale) -> list[Condition]:
    """Learned terminations, and critic-created sub-goals (the option ends every step), on four rooms
    (or ``scale.maze``)."""
    return variant_conditions(scale, scale.maze or MAZE, VARIANTS)


def claims(agents: pd.DataFrame) -> pd.DataFrame:
    """t-tests, learned vs every step, on convergence time and shortest path."""
    texts = {"convergence": "learned terminations converge sooner", "path": "both find paths of the same length"}
    return variant_claims(agents, PAPER, PAPER_P, texts, ("learned β", "critic sub-goals"))


def paper_table(agents: pd.DataFrame) -> pd.DataFrame:
    """Per variant: mean convergence time, shortest path and option length, ours beside the paper's."""
    return variant_table(agents, PAPER)


def figure(result: Reproduction) -> Figure:
    """Convergence time, shortest path and option length per variant, the paper's means as diamonds."""
    fig = Figure(figsize=(14, 4.2), layout="constrained")
    return title_experiment(plot_variants(result.agents, PAPER, fig), NUMBER, result.scale)


def run(scale: Scale | None = None, out_dir: str | Path | None = None, *, progress: bool = True) -> Reproduction:
    """Train both variants (resuming an interrupted run), test the claims, write the tables."""
    scale = scale or default_scale()
    return run_experiment(NAME, conditions(scale), claims, paper_table, figure, scale, out_dir, progress)
