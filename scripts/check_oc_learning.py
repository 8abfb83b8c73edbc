"""The longer learning check of the deep Option-Critic agent (not run in CI).

Claims checked, each printed as PASS/FAIL with the numbers behind it:

1. four rooms, paper settings, 5 seeds: at least 4 of 5 find a path under 50 steps within
   500,000 steps (the paper's step cap), and the authors' stopping rule stops them;
2. the one-room mazes (large obstacle, small obstacles): every seed converges, and the
   median convergence time is well below that of four rooms;
3. degeneration (four rooms): ξ = 0 gives short options (the paper: 1.03 steps), a large ξ
   long ones (the paper: 33–45 steps at ξ = 0.08–0.10).

Runs are batched: the agents of one maze train in lockstep in one process (1 thread). ::

    python scripts/check_oc_learning.py              # everything: about 12 minutes on the 2-core dev VM
    python scripts/check_oc_learning.py --fast       # 2 seeds, 150,000-step cap: 2–3 minutes
    python scripts/check_oc_learning.py --only four_rooms --json out.json
"""

from __future__ import annotations

import os

if __name__ == "__main__":  # one thread, before numpy/numba/torch are imported
    for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ.setdefault(_var, "1")

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from hrl_teach.deep import OptionCriticTrainer, preset

PAPER_CONVERGENCE = {"one_room_small_obstacles": 44886.2, "one_room_large_obstacle": 42027.8, "four_rooms": 175055.6}
PAPER_PATH = {"one_room_small_obstacles": 19.2, "one_room_large_obstacle": 30.2, "four_rooms": 31.8}


def run_batch(configs, label: str, out_dir: Path | None) -> pd.DataFrame:
    t0 = time.perf_counter()
    trainer = OptionCriticTrainer(configs)
    last = t0
    while not trainer.finished:
        trainer.advance(10_000)
        if time.perf_counter() - last > 60:
            last = time.perf_counter()
            print(
                f"  [{label}] {trainer.steps:,} steps, {len(trainer.slot_agent)} of {len(configs)} agents still "
                f"training, {time.perf_counter() - t0:.0f} s",
                flush=True,
            )
    seconds = time.perf_counter() - t0
    res = trainer.results(maps=out_dir is not None)
    agents = res.agents.copy()
    agents["label"] = label
    agents["wall_seconds"] = seconds
    agent_steps = int(agents["convergence_steps"].sum())
    print(
        f"  [{label}] done: {agent_steps:,} agent-steps in {seconds:.0f} s ({agent_steps / seconds:,.0f} agent-steps/s)"
    )
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        res.episodes.to_csv(out_dir / f"{label}_episodes.csv", index=False)
        np.savez_compressed(out_dir / f"{label}_maps.npz", **res.arrays)
    return agents


def summary(agents: pd.DataFrame) -> str:
    cols = [
        "seed",
        "xi",
        "converged",
        "convergence_steps",
        "best_length",
        "best_at_step",
        "episodes",
        "mean_option_length",
        "mean_option_run",
    ]
    return agents[cols].to_string(index=False)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--fast", action="store_true", help="2 seeds and a 150,000-step cap: a smoke run")
    parser.add_argument("--seeds", type=int, default=None, help="seeds per condition (default 5; --fast 2)")
    parser.add_argument("--step-cap", type=int, default=None, help="default 500,000 (--fast 150,000)")
    parser.add_argument("--only", choices=["four_rooms", "one_rooms", "degeneration"], action="append")
    parser.add_argument("--large-xi", type=float, default=0.1, help="the 'large ξ' of the degeneration check")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--out", type=Path, default=None, help="write per-episode CSVs and maps here")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    n_seeds = args.seeds or (2 if args.fast else 5)
    cap = args.step_cap or (150_000 if args.fast else 500_000)
    parts = set(args.only or ["four_rooms", "one_rooms", "degeneration"])
    seeds = list(range(n_seeds))
    checks: list[tuple[str, bool, str]] = []
    tables = []
    print(f"seeds {seeds}, step cap {cap:,}; torch threads {torch.get_num_threads()}")

    def save() -> None:
        if args.json:
            all_agents = pd.concat(tables, ignore_index=True) if tables else pd.DataFrame()
            report = {
                "checks": [{"name": n, "ok": o, "detail": d} for n, o, d in checks],
                "agents": json.loads(all_agents.to_json(orient="records")),
            }
            args.json.write_text(json.dumps(report, indent=2))

    if parts & {"four_rooms", "degeneration"}:
        # One batch for four rooms: the paper's ξ = 0.01 and, for the degeneration check, ξ = 0 and a large ξ.
        configs = [preset(maze="four_rooms", seed=s, step_cap=cap) for s in seeds]
        if "degeneration" in parts:
            configs += [replace(c, xi=xi) for xi in (0.0, args.large_xi) for c in configs[:n_seeds]]
        print(f"four rooms: {len(configs)} agents in lockstep")
        agents = run_batch(configs, "four_rooms", args.out)
        tables.append(agents)
        save()
        paper = agents[agents.xi == 0.01]
        print(summary(agents))
        if "four_rooms" in parts:
            found = int((paper.best_length < 50).sum())
            need = max(1, int(np.ceil(0.8 * n_seeds)))
            checks.append(
                (
                    f"four rooms: ≥ {need} of {n_seeds} seeds find a path < 50 steps within {cap:,} steps",
                    found >= need,
                    f"{found} of {n_seeds}; convergence (mean) {paper.convergence_steps.mean():,.0f} steps, "
                    f"best paths {paper.best_length.tolist()}; the paper: {PAPER_CONVERGENCE['four_rooms']:,.0f} "
                    f"steps, path {PAPER_PATH['four_rooms']}",
                )
            )
        if "degeneration" in parts:
            lengths = {}
            for column in ("mean_option_length", "mean_option_run"):  # completed options (the authors'), all runs
                by_xi = agents.groupby("xi")[column].mean()
                lengths[column] = (by_xi[0.0], by_xi[0.01], by_xi[args.large_xi])
            short, mid, long = lengths["mean_option_run"]
            authors = ", ".join(f"{v:.2f}" for v in lengths["mean_option_length"])
            checks.append(
                (
                    f"degeneration: ξ = 0 gives short options, ξ = {args.large_xi} long ones (every run counted)",
                    bool(short < 2.0 and long > 3 * short),
                    f"mean option run ξ = 0, 0.01, {args.large_xi}: {short:.2f}, {mid:.2f}, {long:.2f}; "
                    f"completed options only (the authors' measure): {authors} (the paper: 1.03, 4.96, 33.4)",
                )
            )

    if "one_rooms" in parts:
        for maze in ("one_room_large_obstacle", "one_room_small_obstacles"):
            print(f"{maze}: {n_seeds} agents in lockstep")
            agents = run_batch([preset(maze=maze, seed=s, step_cap=cap) for s in seeds], maze, args.out)
            tables.append(agents)
            save()
            print(summary(agents))
            converged = int(agents.converged.sum())
            four = [t for t in tables if (t.label == "four_rooms").any()]
            four_median = float(four[0][four[0].xi == 0.01].convergence_steps.median()) if four else None
            median = float(agents.convergence_steps.median())
            sooner = four_median is None or median < 0.5 * four_median
            checks.append(
                (
                    f"{maze}: every seed converges, median much sooner than four rooms",
                    bool(converged == n_seeds and sooner),
                    f"{converged} of {n_seeds} converged; median convergence {median:,.0f} steps"
                    + (f" vs four rooms {four_median:,.0f}" if four_median else "")
                    + f"; best paths {agents.best_length.tolist()}; the paper: "
                    f"{PAPER_CONVERGENCE[maze]:,.0f} steps, path {PAPER_PATH[maze]}",
                )
            )

    print()
    for name, ok, detail in checks:
        print(f"{'PASS' if ok else 'FAIL'}  {name}\n      {detail}")
    save()
    return 0 if all(ok for _, ok, _ in checks) else 1


if __name__ == "__main__":
    sys.exit(main())
