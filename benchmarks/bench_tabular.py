"""Speed of the jitted tabular learners against plain-Python loops of the same algorithms.

Run ``python benchmarks/bench_tabular.py`` (about 1 minute), ``--quick`` (a smoke run),
``--full`` (also times the whole goal-switch reproduction, 350 runs, instead of 35 runs
extrapolated; about 1.5 minutes) or ``--goal-switch`` (only the whole reproduction, 350 runs,
in CPU seconds: the issue's one-minute target). Everything runs on one thread
(``NUMBA_NUM_THREADS`` and the BLAS thread counts are set to 1 before numpy and numba are
imported, unless already set). The load averages before and after are printed: the
development machine is shared.

Plain Python: the *same* functions run in a subprocess with ``NUMBA_DISABLE_JIT=1``, so
the loop, the updates and the environment sampling are ordinary Python over NumPy arrays
(what a student stepping through the code with a debugger runs); best of two runs. Both
sides run the same workload (the first episodes of one seeded run on the classic
four-rooms, 1999 dynamics, goal in the east hallway; SMDP Q-learning runs 10 times as many
episodes, since with options an episode takes ~25 steps instead of ~200 and the per-call
setup would otherwise weigh more than the loop); the episode lengths they produce must be
identical, else the run stops. Jitted timings are the median of repeats taken in turns,
after a warm-up that compiles; a jitted run takes well under a millisecond, so each repeat
calls it back to back for ~20 ms and keeps the time per call (a short burst of load from
elsewhere then spoils a few repeats of every row, not all of them). Times are CPU seconds
of the process (``time.process_time``), so other jobs on a shared machine slow the wall
clock more than the numbers; wall seconds are printed beside them for the reproduction.
``× plain`` = plain-Python time / jitted time.

The goal-switch reproduction (:mod:`hrl_teach.experiments.classic_bacon2017`, paper preset: OC with 4
and 8 options, AC-PG and SARSA(0), 2000 episodes per run, goal switch after 1000) is
timed per learner on ``--runs`` runs; runs are independent and identically distributed, so
``350 / runs`` times that is the extrapolated full reproduction (labelled as such).
"""

from __future__ import annotations

import os
import sys

if __name__ == "__main__":  # one thread, before numpy/numba are imported (not when a test imports us)
    for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ.setdefault(_var, "1")

import argparse
import datetime
import gc
import json
import platform
import statistics
import subprocess
import time
from collections.abc import Callable
from pathlib import Path

import numba
import numpy as np

from hrl_teach.envs.grid import GridMaze
from hrl_teach.experiments.classic_bacon2017 import LEARNERS, run_goal_switch
from hrl_teach.tabular import td
from hrl_teach.tabular.actor_critic import actor_critic
from hrl_teach.tabular.intra_option import intra_option_model_learning, intra_option_q_learning
from hrl_teach.tabular.model import grid_model
from hrl_teach.tabular.option_critic import bacon_code_dynamics, option_critic
from hrl_teach.tabular.options import hallway_options, option_arrays, primitive_options
from hrl_teach.tabular.smdp import smdp_q_learning

FULL_RUNS = 350
FULL_EPISODES = 2000


#: Workloads that run this many times the episodes asked for (short episodes: see the module docstring).
EPISODE_FACTOR = {"SMDP Q-learning (A∪H, ε-greedy 0.1)": 10}


def _env() -> GridMaze:
    return GridMaze.classic_four_rooms(goal="east_hallway")


def workloads() -> dict[str, Callable[[int, int], np.ndarray]]:
    """Name → ``f(n_episodes, seed)`` returning the episode lengths (the work done)."""
    env = _env()
    model = grid_model(env)
    code_model = bacon_code_dynamics(model)
    hallways = hallway_options(env)
    both = option_arrays(primitive_options(env) + hallways)  # built once, as the model: the loop is timed
    hallways = option_arrays(hallways)
    smdp_factor = EPISODE_FACTOR["SMDP Q-learning (A∪H, ε-greedy 0.1)"]
    return {
        "Option-Critic, 4 options (paper)": lambda n, seed: option_critic(model, n, seed=seed).steps,
        "Option-Critic, 8 options (paper)": lambda n, seed: option_critic(model, n, n_options=8, seed=seed).steps,
        "Option-Critic, 4 options (bacon_code)": lambda n, seed: (
            option_critic(code_model, n, seed=seed, preset="bacon_code").steps
        ),
        "AC-PG (Boltzmann τ=1e-3)": lambda n, seed: actor_critic(model, n, seed=seed).steps,
        "SARSA(0) (Boltzmann τ=1e-3)": lambda n, seed: (
            td.sarsa(model, n, alpha=0.5, behaviour="boltzmann", temperature=1e-3, seed=seed).steps
        ),
        "Q-learning (ε-greedy 0.1)": lambda n, seed: td.q_learning(model, n, alpha=0.5, epsilon=0.1, seed=seed).steps,
        "SMDP Q-learning (A∪H, ε-greedy 0.1)": lambda n, seed: (
            smdp_q_learning(model, both, smdp_factor * n, seed=seed).steps
        ),
        "intra-option Q-learning (H, random)": lambda n, seed: (
            intra_option_q_learning(model, hallways, n, seed=seed).steps
        ),
        "intra-option model learning (H, random)": lambda n, seed: (
            intra_option_model_learning(model, hallways, n, seed=seed).steps
        ),
    }


def _worker(name: str, n_episodes: int, seed: int) -> None:
    """Run one workload once and print its steps and seconds (called in the subprocess)."""
    f = workloads()[name]
    start, cpu_start = time.perf_counter(), time.process_time()
    steps = f(n_episodes, seed)
    cpu, seconds = time.process_time() - cpu_start, time.perf_counter() - start
    out = {"steps": [int(x) for x in steps], "cpu": cpu, "wall": seconds, "jit_disabled": numba.config.DISABLE_JIT}
    print(json.dumps(out))


def _plain_python(name: str, n_episodes: int, seed: int) -> dict:
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    cmd = [sys.executable, __file__, "--worker", name, str(n_episodes), str(seed)]
    out = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True, timeout=1800)
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["jit_disabled"], "the plain-Python subprocess did not disable numba"
    return result


def _machine() -> dict[str, str]:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "logical cores": str(os.cpu_count()),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "NUMBA_NUM_THREADS": os.environ.get("NUMBA_NUM_THREADS", "unset"),
        "OMP/MKL/OPENBLAS threads": "/".join(
            os.environ.get(v, "unset") for v in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")
        ),
        "platform": platform.platform(),
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }


def _load() -> str:
    try:
        return ", ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:  # pragma: no cover - not on Linux/macOS
        return "n/a"


def _time_in_turns(fns: dict[str, Callable[[], object]], repeats: int) -> dict[str, list[float]]:
    """CPU seconds (``time.process_time``) of each function, ``repeats`` rounds in turns."""
    times: dict[str, list[float]] = {name: [] for name in fns}
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        for _ in range(repeats):
            for name, fn in fns.items():
                start = time.process_time()
                fn()
                times[name].append(time.process_time() - start)
    finally:
        if gc_was_enabled:
            gc.enable()
    return times


def _calls_per_repeat(fn: Callable[[], object], seconds: float) -> int:
    """How many calls of ``fn`` take about ``seconds`` of CPU time (at least one)."""
    start = time.process_time()
    fn()
    return max(1, round(seconds / max(time.process_time() - start, 1e-6)))


def bench_kernels(
    n_episodes: int, seed: int, repeats: int, plain_repeats: int = 2, repeat_seconds: float = 0.02
) -> list[dict]:
    """Jitted vs plain Python on the same workload; returns one row per algorithm (plain: best of ``plain_repeats``).

    A jitted run takes well under a millisecond, so each repeat calls it as many times as fill about
    ``repeat_seconds`` (the time per call is reported): a short burst of load from elsewhere on the
    machine then spoils a few repeats of every row, not all repeats of all rows.
    """
    loads = workloads()
    jitted: dict[str, np.ndarray] = {}
    calls: dict[str, int] = {}
    for name, f in loads.items():
        f(2, seed)  # compile (or load the cache)
        jitted[name] = f(n_episodes, seed)
        calls[name] = _calls_per_repeat(lambda f=f: f(n_episodes, seed), repeat_seconds)

    def repeat(f: Callable[[int, int], np.ndarray], k: int) -> None:
        for _ in range(k):
            f(n_episodes, seed)

    fns = {name: (lambda f=f, k=calls[name]: repeat(f, k)) for name, f in loads.items()}
    times = {name: [t / calls[name] for t in ts] for name, ts in _time_in_turns(fns, repeats).items()}
    rows = []
    for name in loads:
        plain = min((_plain_python(name, n_episodes, seed) for _ in range(plain_repeats)), key=lambda r: r["cpu"])
        if plain["steps"] != jitted[name].tolist():
            raise AssertionError(f"{name}: plain Python and jitted runs differ; nothing to compare")
        n_steps = int(jitted[name].sum())
        jit_s = statistics.median(times[name])
        rows.append(
            {
                "algorithm": name,
                "episodes": n_episodes * EPISODE_FACTOR.get(name, 1),
                "env steps": n_steps,
                "plain s": plain["cpu"],
                "plain wall s": plain["wall"],
                "jit s": jit_s,
                "jit min s": min(times[name]),
                "jit calls per repeat": calls[name],
                "plain µs/step": 1e6 * plain["cpu"] / n_steps,
                "jit ns/step": 1e9 * jit_s / n_steps,
                "ratio": plain["cpu"] / jit_s,
            }
        )
    return rows


def bench_reproduction(n_runs: int, seed: int) -> list[dict]:
    """CPU (and wall) time of the goal-switch experiment's learners on ``n_runs`` runs (paper preset)."""
    rows = []
    for learner in LEARNERS:
        run_goal_switch(learner, runs=[10_000], n_episodes=4, switch_at=2, seed=seed)  # compile / load cache
        start, cpu_start = time.perf_counter(), time.process_time()
        out = run_goal_switch(learner, n_runs=n_runs, n_episodes=FULL_EPISODES, switch_at=1000, seed=seed)
        seconds, wall = time.process_time() - cpu_start, time.perf_counter() - start
        n_steps = int(out["steps"].sum())
        rows.append(
            {
                "learner": learner,
                "runs": n_runs,
                "env steps": n_steps,
                "seconds": seconds,
                "wall seconds": wall,
                "ns/step": 1e9 * seconds / n_steps,
                "seconds for 350 runs": seconds * FULL_RUNS / n_runs,
            }
        )
    return rows


def _print_kernels(kernel_rows: list[dict], episodes: int, seed: int, repeats: int, repeat_ms: float) -> None:
    print(f"Same workload both ways: the first {episodes} episodes of seed {seed} on the classic four-rooms")
    print(f"(identical episode lengths checked). CPU time; jit: median of {repeats} repeats in turns, each")
    print(f"~{repeat_ms:g} ms of back-to-back calls; plain Python: best of 2 runs.\n")
    header = f"{'algorithm':40s} {'episodes':>8s} {'env steps':>9s} {'plain s':>8s} {'jit ms':>8s}"  # CPU
    header += f" {'plain µs/step':>13s} {'jit ns/step':>11s} {'× plain':>8s}"
    print(header)
    print("-" * len(header))
    for r in kernel_rows:
        print(
            f"{r['algorithm']:40s} {r['episodes']:8d} {r['env steps']:9d} {r['plain s']:8.2f} {1e3 * r['jit s']:8.2f} "
            f"{r['plain µs/step']:13.1f} {r['jit ns/step']:11.0f} {r['ratio']:8.0f}"
        )
    worst = min(r["ratio"] for r in kernel_rows)
    verdict = "met" if worst >= 50 else "NOT met"
    print(f"\ntarget ≥ 50× faster than plain Python: smallest ratio {worst:.0f}× ({verdict})")


def _print_reproduction(rep_rows: list[dict], runs: int) -> float:
    header = f"{'learner':14s} {'runs':>5s} {'env steps':>11s} {'CPU s':>8s} {'wall s':>8s} {'ns/step':>8s}"
    header += f" {'→ 350 runs s':>13s}"
    print(header)
    print("-" * len(header))
    for r in rep_rows:
        print(
            f"{r['learner']:14s} {r['runs']:5d} {r['env steps']:11d} {r['seconds']:8.2f} {r['wall seconds']:8.2f} "
            f"{r['ns/step']:8.0f} {r['seconds for 350 runs']:13.1f}"
        )
    total = sum(r["seconds"] for r in rep_rows)
    full = sum(r["seconds for 350 runs"] for r in rep_rows)
    label = "measured" if runs == FULL_RUNS else f"extrapolated ×{FULL_RUNS / runs:g} from {runs} runs"
    wall = sum(r["wall seconds"] for r in rep_rows)
    n_all = sum(r["env steps"] for r in rep_rows)
    print(f"{'total':14s} {'':5s} {n_all:11d} {total:8.2f} {wall:8.2f} {'':8s} {full:13.1f}")
    print(f"\nfull reproduction (4 learners × 350 runs × 2000 episodes): {full:.1f} CPU s on one core ({label});")
    print(f"target under 60 s: {'met' if full < 60 else 'NOT met'}")
    return full


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="smoke run: fewer episodes, runs and repeats")
    parser.add_argument("--full", action="store_true", help="time the whole reproduction (350 runs)")
    parser.add_argument(
        "--goal-switch", action="store_true", help="only the whole reproduction (350 runs), no jit-vs-plain rows"
    )
    parser.add_argument("--episodes", type=int, default=None, help="episodes of the jit-vs-plain workload (30)")
    parser.add_argument("--runs", type=int, default=None, help="runs of the reproduction timing (35; --full: 350)")
    parser.add_argument("--repeats", type=int, default=None, help="jitted repeats, median reported (15)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, default=None, help="also write the numbers to this file")
    parser.add_argument("--worker", nargs=3, metavar=("NAME", "EPISODES", "SEED"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        _worker(args.worker[0], int(args.worker[1]), int(args.worker[2]))
        return {}
    episodes = args.episodes or (8 if args.quick else 30)
    runs = args.runs or (FULL_RUNS if (args.full or args.goal_switch) else (3 if args.quick else 35))
    repeats = args.repeats or (5 if args.quick else 15)

    machine = _machine()
    machine["load average before"] = _load()
    print("Tabular learners: jitted (numba) vs plain Python (NUMBA_DISABLE_JIT=1), one thread")
    for key, value in machine.items():
        print(f"  {key:26s} {value}")
    print()
    kernel_rows: list[dict] = []
    if not args.goal_switch:
        repeat_seconds = 0.005 if args.quick else 0.02
        kernel_rows = bench_kernels(episodes, args.seed, repeats, repeat_seconds=repeat_seconds)
        _print_kernels(kernel_rows, episodes, args.seed, repeats, 1e3 * repeat_seconds)
        print()

    print(f"Goal-switch reproduction (paper preset), {runs} runs × {FULL_EPISODES} episodes per learner:")
    rep_rows = bench_reproduction(runs, args.seed)
    full = _print_reproduction(rep_rows, runs)
    machine["load average after"] = _load()
    print(f"\nload average before: {machine['load average before']}; after: {machine['load average after']}")
    report = {"machine": machine, "kernels": kernel_rows, "reproduction": rep_rows, "full_seconds": full}
    if args.json:
        args.json.write_text(json.dumps(report, indent=2))
    return report


if __name__ == "__main__":
    main()
