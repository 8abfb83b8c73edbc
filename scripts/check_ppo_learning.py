"""The longer PPO learning check (not in CI): 5 seeds, batched, on the one-room mazes, until the PPO rule stops.

    python scripts/check_ppo_learning.py                       # the paper's network V4, step cap 500,000
    python scripts/check_ppo_learning.py --mazes one_room_large_obstacle --step-cap 200000
    python scripts/check_ppo_learning.py --hidden 64,64        # a small network (much faster)
    python scripts/check_ppo_learning.py --out DIR             # also write episodes/updates/summary CSVs
    python scripts/check_ppo_learning.py --oracle              # the ε table of EpsilonSchedule's docstring
    HRL_TEACH_FAST=1 python scripts/check_ppo_learning.py      # smoke run (small network, 20,000 steps)

For every maze it prints, per seed, whether the PPO stopping rule (the last 20 episodes
all under 50 steps, docs/paper_setup.md §8) stopped training and when, the shortest training episode and
when it was found, when ε stepped down, and the mean episode length of the final policy
without ε-exploration (sampled, and greedy); next to them the paper's numbers (docs/paper_setup.md §9)
and the robot's shortest drive (``Maze.shortest_path``, a breadth-first search).

``--oracle`` instead measures what a perfect policy does at each ε: a greedy policy on the
maze's true distance to the goal (Dijkstra on a 0.1 m grid that keeps 0.15 m off the
walls), taking a uniformly random action with probability ε; the numbers justify the ε
thresholds of :class:`hrl_teach.deep.ppo.EpsilonSchedule`.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from hrl_teach.budget import fast_mode, scaled
from hrl_teach.deep.ppo import PPOConfig, PPOTrainer, evaluate
from hrl_teach.deep.ppo_networks import MODEL_SIZES
from hrl_teach.envs import kernels
from hrl_teach.envs.continuous import ContinuousMazeVectorEnv
from hrl_teach.envs.mazes import ROBOT, get_maze

#: docs/paper_setup.md §9, experiment 1, PPO: convergence time (steps) and shortest path (steps), means over 5 seeds.
PAPER = {
    "one_room_small_obstacles": (49191.0, 17.4),
    "one_room_large_obstacle": (68684.4, 24.2),
    "four_rooms": (459396.8, 29.4),
}


def epsilon_steps(episodes: pd.DataFrame) -> str:
    """``ε@steps`` for every change of ε of one agent."""
    changed = episodes[episodes.epsilon.diff().fillna(0) != 0]
    return " ".join(f"{e:g}@{s}" for e, s in zip(changed.epsilon, changed.total_steps - changed.length, strict=True))


def check_maze(maze: str, seeds: list[int], hidden: tuple[int, ...], step_cap: int, out: Path | None) -> pd.DataFrame:
    config = PPOConfig(maze=maze, hidden=hidden, step_cap=step_cap)
    trainer = PPOTrainer.from_seeds(config, seeds)
    shortest = len(get_maze(maze).shortest_path()[0])
    print(f"\n=== {maze}: {len(seeds)} seeds batched, hidden {hidden}, step cap {step_cap:,}", flush=True)
    t0 = time.perf_counter()
    while not trainer.finished:
        trainer.advance(5 * trainer.configs[0].n_steps)
        e = trainer.results().episodes
        recent = e.groupby("agent").tail(20).groupby("agent").length.mean().round(0).tolist()
        print(
            f"  {time.perf_counter() - t0:7.0f} s, {int(trainer.agent_steps.max()):>7,} steps/agent: "
            f"mean of last 20 episodes {recent}, ε {trainer.epsilon.tolist()}",
            flush=True,
        )
    result = trainer.results()
    seconds = time.perf_counter() - t0
    sampled = evaluate(trainer, 20).groupby("agent").length.mean()
    greedy = evaluate(trainer, 20, greedy=True).groupby("agent").length.mean()
    summary = result.agents.copy()
    summary["eval_sampled"] = sampled.values
    summary["eval_greedy"] = greedy.values
    summary["epsilon_steps"] = [epsilon_steps(result.episodes[result.episodes.agent == k]) for k in summary.agent]
    columns = ["seed", "converged", "convergence_steps", "best_length", "best_at_step", "episodes", "final_epsilon"]
    print(summary[[*columns, "eval_sampled", "eval_greedy", "epsilon_steps"]].to_string(index=False))
    paper_steps, paper_path = PAPER[maze]
    cs = summary.convergence_steps
    print(
        f"  ours: convergence {cs.mean():,.0f} ± {cs.std():,.0f} steps ({int(summary.converged.sum())}/{len(seeds)} "
        f"by the rule), shortest path {summary.best_length.mean():.1f}; paper: {paper_steps:,.0f} steps, "
        f"path {paper_path}; the robot's shortest drive: {shortest} steps; {seconds:.0f} s "
        f"({trainer.agent_steps.sum() / seconds:,.0f} agent-steps/s)",
        flush=True,
    )
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        result.episodes.to_csv(out / f"{maze}_episodes.csv", index=False)
        result.extras["updates"].to_csv(out / f"{maze}_updates.csv", index=False)
        summary.to_csv(out / f"{maze}_summary.csv", index=False)
    summary.insert(0, "maze", maze)
    return summary


# ------------------------------------------------------------------------------------------------ the oracle
def distance_to_goal(maze_name: str, h: float = 0.1, margin: float = 0.15):
    """Shortest distance to the goal from every cell of an ``h``-grid (Dijkstra over 8 neighbours, off the walls)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    maze = get_maze(maze_name)
    segments = maze.segments
    x0, x1, y0, y1 = maze.arena
    xs, ys = np.arange(x0 + h / 2, x1, h), np.arange(y0 + h / 2, y1, h)
    nx, ny = len(xs), len(ys)
    free = np.array([[kernels.min_wall_distance(x, y, segments) > margin for y in ys] for x in xs])
    rows, cols, lengths = [], [], []
    for i in range(nx):
        for j in range(ny):
            if not free[i, j]:
                continue
            for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
                a, b = i + di, j + dj
                if 0 <= a < nx and 0 <= b < ny and free[a, b]:
                    if not any(kernels.segments_touch(xs[i], ys[j], xs[a], ys[b], *s) for s in segments):
                        rows.append(i * ny + j)
                        cols.append(a * ny + b)
                        lengths.append(h * math.hypot(di, dj))
    graph = coo_matrix((lengths, (rows, cols)), shape=(nx * ny, nx * ny)).tocsr()
    goal = int((maze.goal[0] - x0) / h) * ny + int((maze.goal[1] - y0) / h)
    dist = dijkstra(graph, directed=False, indices=goal).reshape(nx, ny)

    def at(x: float, y: float) -> float:
        return dist[min(max(int((x - x0) / h), 0), nx - 1), min(max(int((y - y0) / h), 0), ny - 1)]

    return maze, at


def oracle_lengths(maze_name: str, epsilons=(1.0, 0.9, 0.8, 0.5, 0.2, 0.0), robots: int = 50, steps: int = 3000):
    """Mean episode length of the distance-greedy policy with ε random actions, per ε."""
    maze, dist = distance_to_goal(maze_name)
    motion = ROBOT.motion

    def cost_after(p: np.ndarray, a: int) -> float:
        x, y, _, blocked = kernels.move(p[0], p[1], a, maze.segments, motion)
        return dist(x, y) + (10.0 if blocked else 0.0)

    def greedy(p: np.ndarray) -> int:
        return min(range(8), key=lambda a: cost_after(p, a))

    rows = []
    for eps in epsilons:
        rng = np.random.default_rng(0)
        env = ContinuousMazeVectorEnv(robots, maze_name, autoreset_mode="SameStep")
        env.reset()
        current, lengths = np.zeros(robots, dtype=int), []
        for _ in range(steps):
            positions = env.positions
            actions = np.array([rng.integers(8) if rng.random() < eps else greedy(positions[k]) for k in range(robots)])
            _, _, terminated, truncated, _ = env.step(actions)
            current += 1
            for k in np.flatnonzero(terminated | truncated):
                lengths.append(current[k])
                current[k] = 0
        lengths = np.array(lengths)
        rows.append(
            {
                "maze": maze_name,
                "epsilon": eps,
                "episodes": len(lengths),
                "mean_length": lengths.mean(),
                "share_under_50": (lengths < 50).mean(),
            }
        )
        print(f"  {maze_name} ε {eps}: mean {lengths.mean():.1f} over {len(lengths)} episodes", flush=True)
    return pd.DataFrame(rows)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mazes", default="one_room_small_obstacles,one_room_large_obstacle")
    parser.add_argument("--seeds", default="0,1,2,3,4")
    parser.add_argument("--hidden", default=None, help="V1..V4 or widths like 64,64 (default V4; fast mode 64,64)")
    parser.add_argument("--step-cap", type=int, default=None, help="default 500,000 (fast mode 20,000)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    parser.add_argument("--out", type=Path, default=None, help="directory for the CSV files")
    parser.add_argument("--oracle", action="store_true", help="measure the perfect policy at each ε and exit")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    mazes = args.mazes.split(",")
    if args.oracle:
        table = pd.concat([oracle_lengths(m) for m in mazes], ignore_index=True)
        print(table.to_string(index=False))
        return
    hidden_arg = args.hidden or ("64,64" if fast_mode() else "V4")
    hidden = MODEL_SIZES[hidden_arg] if hidden_arg in MODEL_SIZES else tuple(int(h) for h in hidden_arg.split(","))
    step_cap = args.step_cap or scaled(500_000, fast=20_000)
    seeds = [int(s) for s in args.seeds.split(",")]
    summaries = [check_maze(m, seeds, hidden, step_cap, args.out) for m in mazes]
    print("\n" + pd.concat(summaries, ignore_index=True).to_string(index=False))


if __name__ == "__main__":
    main()
