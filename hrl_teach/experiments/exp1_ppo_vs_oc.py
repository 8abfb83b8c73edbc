"""Experiment 1: PPO against Option-Critic on the three mazes (the paper's Table of convergence and paths).

Claim of the paper: on every maze Option-Critic converges at least as fast as PPO, and
significantly faster on the two harder mazes (Student t-test, 5 seeds each: p = 0.45 on
small obstacles, 0.048 on the large obstacle, 0.036 on four rooms), while PPO's shortest
paths are a little shorter. The paper also trains four PPO network sizes on four rooms (its
model-size table): the bigger the network, the sooner it converges.

Both agents are the library's (:class:`~hrl_teach.deep.OptionCriticTrainer` at preset
``paper``, :class:`~hrl_teach.deep.PPOTrainer` with the paper's network V4), trained with
their own stopping rule (docs/paper_setup.md §8) up to the scale's step cap. Convergence time of an agent
that never met its rule is its step cap, as in the paper's averages.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
from matplotlib.figure import Figure

from hrl_teach.deep import MODEL_SIZES, PPOConfig, preset
from hrl_teach.experiments.base import (
    Condition,
    Reproduction,
    Scale,
    default_scale,
    judged_with_caps,
    run_experiment,
)
from hrl_teach.experiments.plots import plot_convergence, title_experiment
from hrl_teach.stats import claims_table, t_test

__all__ = ["PAPER", "PAPER_MODEL_SIZES", "claims", "conditions", "figure", "paper_table", "run"]

NUMBER = 1
NAME = "exp1_ppo_vs_oc"

#: The paper's experiment-1 numbers (docs/paper_setup.md §9): mean over 5 seeds; p of the convergence-time t-test.
PAPER = pd.DataFrame(
    [
        ("one_room_small_obstacles", 49191.0, 44886.2, 0.45, 17.4, 19.2),
        ("one_room_large_obstacle", 68684.4, 42027.8, 0.048, 24.2, 30.2),
        ("four_rooms", 459396.8, 175055.6, 0.036, 29.4, 31.8),
    ],
    columns=["maze", "ppo_convergence", "oc_convergence", "p_convergence", "ppo_path", "oc_path"],
)

#: The paper's PPO model-size table (four rooms): parameters and mean convergence time.
PAPER_MODEL_SIZES = pd.DataFrame(
    [("V1", 330_761, 980848.0), ("V2", 792_585, 727093.0), ("V3", 462_345, 539333.0), ("V4", 1_317_897, 459396.8)],
    columns=["size", "parameters", "convergence"],
)


def conditions(scale: Scale) -> list[Condition]:
    """Per maze: Option-Critic and PPO (V4), one agent per seed; with ``scale.model_sizes`` PPO V1–V3 on four rooms."""
    out = []
    for maze in scale.mazes:
        oc = [preset("paper", maze=maze, seed=s, step_cap=scale.cap_for(maze)) for s in scale.seeds]
        ppo = [PPOConfig(maze=maze, seed=s, step_cap=scale.cap_for(maze)) for s in scale.seeds]
        out.append(Condition(f"oc-{maze}", oc, {"algorithm": "OC", "maze": maze, "size": ""}))
        out.append(Condition(f"ppo-{maze}", ppo, {"algorithm": "PPO", "maze": maze, "size": "V4"}))
    if scale.model_sizes:
        for size in ("V1", "V2", "V3"):
            ppo = [
                PPOConfig(maze="four_rooms", seed=s, step_cap=scale.cap_for("four_rooms"), hidden=MODEL_SIZES[size])
                for s in scale.seeds
            ]
            out.append(
                Condition(f"ppo_{size}-four_rooms", ppo, {"algorithm": "PPO", "maze": "four_rooms", "size": size})
            )
    return out


def claims(agents: pd.DataFrame) -> pd.DataFrame:
    """Per maze, t-tests PPO vs OC on convergence time and on the shortest path, beside the paper's."""
    rows = []
    main = agents[agents["size"].isin(["", "V4"])]
    for maze, mine in main.groupby("maze", sort=False):
        paper = PAPER[PAPER.maze == maze].iloc[0]
        ppo, oc = mine[mine.algorithm == "PPO"], mine[mine.algorithm == "OC"]
        rows.append(
            judged_with_caps(
                t_test(
                    ppo["convergence_steps"],
                    oc["convergence_steps"],
                    claim=f"{maze}: OC converges faster than PPO"
                    if paper.p_convergence < 0.05
                    else f"{maze}: OC and PPO converge about equally fast",
                    metric="convergence time (steps)",
                    labels=("PPO", "OC"),
                    paper_means=(paper.ppo_convergence, paper.oc_convergence),
                    paper_p=paper.p_convergence,
                ),
                pd.concat([ppo, oc]),
                "algorithm",
            )
        )
        rows.append(
            t_test(
                ppo["best_length"],
                oc["best_length"],
                claim=f"{maze}: PPO's shortest path is a little shorter",
                metric="shortest path (steps)",
                labels=("PPO", "OC"),
                paper_means=(paper.ppo_path, paper.oc_path),
            )
        )
    return claims_table(rows)


def paper_table(agents: pd.DataFrame) -> pd.DataFrame:
    """The paper's table beside ours: per maze and agent, mean convergence time and mean shortest path."""
    rows = []
    for (maze, algorithm, size), mine in agents.groupby(["maze", "algorithm", "size"], sort=False):
        if size in ("", "V4"):
            paper = PAPER[PAPER.maze == maze].iloc[0]
            key = "ppo" if algorithm == "PPO" else "oc"
            paper_conv, paper_path = paper[f"{key}_convergence"], paper[f"{key}_path"]
        else:
            paper_conv = PAPER_MODEL_SIZES.set_index("size").loc[size, "convergence"]
            paper_path = float("nan")
        rows.append(
            {
                "maze": maze,
                "algorithm": algorithm if size in ("", "V4") else f"{algorithm} {size}",
                "seeds": len(mine),
                "converged": int(mine["converged"].sum()),
                "convergence (ours)": float(mine["convergence_steps"].mean()),
                "convergence (paper)": paper_conv,
                "shortest path (ours)": float(mine["best_length"].mean()),
                "shortest path (paper)": paper_path,
            }
        )
    return pd.DataFrame(rows)


def figure(result: Reproduction) -> Figure:
    """Convergence time (top) and shortest path (bottom) of PPO V4 and Option-Critic, one column per maze.

    Bars are our means over seeds with their 95 % t interval, dots the seeds, diamonds the paper's means.
    """
    main = result.agents[result.agents["size"].isin(["", "V4"])]
    mazes = list(dict.fromkeys(main["maze"]))
    fig = Figure(figsize=(4.5 * len(mazes) + 1, 7), layout="constrained")
    axes = fig.subplots(2, len(mazes), squeeze=False)
    for j, maze in enumerate(mazes):
        paper = PAPER.set_index("maze").loc[maze]
        mine = main[main["maze"] == maze]
        conv = {"PPO": paper.ppo_convergence, "OC": paper.oc_convergence}
        plot_convergence(mine, "algorithm", axes[0, j], paper=conv).set_title(maze)
        path = {"PPO": paper.ppo_path, "OC": paper.oc_path}
        plot_convergence(mine, "algorithm", axes[1, j], paper=path, column="best_length")
    return title_experiment(fig, NUMBER, result.scale)


def run(scale: Scale | None = None, out_dir: str | Path | None = None, *, progress: bool = True) -> Reproduction:
    """Train every condition (resuming an interrupted run), test the claims, write the tables."""
    scale = scale or default_scale()
    return run_experiment(NAME, conditions(scale), claims, paper_table, figure, scale, out_dir, progress)
