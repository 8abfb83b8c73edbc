"""Experiment 3: sub-goals the model learns against sub-goals set by hand (four rooms).

Claim of the paper: Option-Critic with learned ("model-set") terminations converges
significantly sooner than with hand-set sub-goals, and finds shorter paths (163,815 vs
350,398 steps, p = 0.00021; paths 32.4 vs 43.4, p = 0.00141).

Hand-set sub-goals (docs/paper_setup.md §6): option ω ends when the cosine similarity of the place-cell
vector to its target vector (points just past each doorway; the goal) exceeds 0.3, and the
next option is chosen by room as the paper's text says
(:class:`~hrl_teach.deep.OptionCriticConfig` ``termination="handset"``,
``handset_option_choice="room"``; the code's ε-greedy choice is the other value).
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

__all__ = ["PAPER", "PAPER_P", "claims", "conditions", "figure", "paper_table", "run"]

NUMBER = 3
NAME = "exp3_handset_subgoals"
MAZE = "four_rooms"
VARIANTS = {"model_set": {"termination": "learned"}, "hand_set": {"termination": "handset"}}

#: The paper's experiment-3 numbers (docs/paper_setup.md §9): means over seeds, and the t-tests' p-values.
PAPER = pd.DataFrame(
    {"convergence": [163815.0, 350398.4], "path": [32.4, 43.4]}, index=pd.Index(list(VARIANTS), name="variant")
)
PAPER_P = {"convergence": 0.00021, "path": 0.00141}


def conditions(scale: Scale) -> list[Condition]:
    """Learned ("model-set") terminations and hand-set sub-goals on four rooms."""
    return variant_conditions(scale, MAZE, VARIANTS)


def claims(agents: pd.DataFrame) -> pd.DataFrame:
    """t-tests, model-set vs hand-set, on convergence time and shortest path."""
    texts = {"convergence": "model-set sub-goals converge sooner", "path": "model-set sub-goals find shorter paths"}
    return variant_claims(agents, PAPER, PAPER_P, texts, ("model-set", "hand-set"))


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
