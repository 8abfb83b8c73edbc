"""What flushing float32 subnormals buys each trainer, and a check that it changes no weight.

Two trainers of the same seeds train side by side, one keeping IEEE subnormals
(``HRL_TEACH_KEEP_SUBNORMALS=1`` while it runs) and one flushing them (the default,
:mod:`hrl_teach.subnormals`), timed in turns: round 1 of the first, round 1 of the second,
round 2 of the first, ... so that load from elsewhere hits both alike. Reported: each
round's rate and the ratio flushed / kept, the median of the ratios, and whether the two
trainers' parameters are still the same bytes at the end (they must be).

* Option-Critic: the sweep's batch shape, four rooms, one agent per ξ of the paper's eleven
  (seeds 0–10), the default numba backend; rounds of lockstep steps after a warm-up.
* PPO: the paper's network V4 on four rooms, one seed; rounds of whole iterations
  (2,048 steps and the update).

    python benchmarks/bench_subnormals.py                 # about 10 minutes on the 2-core dev VM
    python benchmarks/bench_subnormals.py --quick         # about 2 minutes
    python benchmarks/bench_subnormals.py --json out.json

One thread (``torch.set_num_threads(1)``, the numba and BLAS variables set before import),
as the experiments run. Results: ``benchmarks/README_option_critic.md`` and ``README_ppo.md``.
"""

from __future__ import annotations

import os

if __name__ == "__main__":  # one thread, before numpy/numba/torch are imported
    for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ.setdefault(_var, "1")

import argparse
import datetime
import json
import statistics
import time
from collections.abc import Callable

import torch

from hrl_teach.deep import OptionCriticTrainer, PPOTrainer, preset
from hrl_teach.deep.ppo import PPOConfig
from hrl_teach.deep.ppo_networks import MODEL_SIZES
from hrl_teach.experiments.store import machine_record
from hrl_teach.subnormals import KEEP_VARIABLE

XIS = (0.0, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.1)


def keeping(run: Callable[[], None]) -> Callable[[], None]:
    """``run`` with IEEE subnormals (the variable set only while it runs)."""

    def wrapped() -> None:
        os.environ[KEEP_VARIABLE] = "1"
        try:
            run()
        finally:
            del os.environ[KEEP_VARIABLE]

    return wrapped


def in_turns(kept: Callable[[], None], flushed: Callable[[], None], rounds: int) -> list[tuple[float, float]]:
    """Seconds of each round of the two runs, timed alternately."""
    times = []
    for _ in range(rounds):
        pair = []
        for run in (kept, flushed):
            t0 = time.perf_counter()
            run()
            pair.append(time.perf_counter() - t0)
        times.append((pair[0], pair[1]))
    return times


def same_parameters(a: list[torch.Tensor], b: list[torch.Tensor]) -> bool:
    return len(a) == len(b) and all(torch.equal(x, y) for x, y in zip(a, b, strict=True))


def option_critic(warmup: int, steps: int, rounds: int) -> dict:
    make = lambda: OptionCriticTrainer([preset("paper", maze="four_rooms", seed=i, xi=xi) for i, xi in enumerate(XIS)])  # noqa: E731
    kept_trainer, flushed_trainer = make(), make()
    keeping(lambda: kept_trainer.advance(warmup))()
    flushed_trainer.advance(warmup)
    times = in_turns(keeping(lambda: kept_trainer.advance(steps)), lambda: flushed_trainer.advance(steps), rounds)
    agents = len(XIS)
    return {
        "name": f"Option-Critic, four rooms, K = {agents} (one per ξ), after {warmup:,} lockstep steps",
        "unit": "agent-steps/s",
        "rates": [(agents * steps / k, agents * steps / f) for k, f in times],
        "same_parameters": same_parameters(kept_trainer.state_dict()["params"], flushed_trainer.state_dict()["params"]),
    }


def ppo(warmup_iterations: int, rounds: int) -> dict:
    config = PPOConfig(maze="four_rooms", hidden=MODEL_SIZES["V4"])
    kept_trainer, flushed_trainer = PPOTrainer([config]), PPOTrainer([config])
    n = config.n_steps
    keeping(lambda: kept_trainer.advance(warmup_iterations * n))()
    flushed_trainer.advance(warmup_iterations * n)
    times = in_turns(keeping(lambda: kept_trainer.advance(n)), lambda: flushed_trainer.advance(n), rounds)
    params = lambda t: list(t.net.agent_parameters(0).values())  # noqa: E731
    return {
        "name": f"PPO, four rooms, network V4, 1 seed, after {warmup_iterations} iteration(s)",
        "unit": "agent-steps/s",
        "rates": [(n / k, n / f) for k, f in times],
        "same_parameters": same_parameters(params(kept_trainer), params(flushed_trainer)),
    }


def report(row: dict) -> None:
    print(f"\n{row['name']}; {row['unit']}, rounds timed in turns")
    print(f"  {'round':>5} {'IEEE subnormals':>16} {'flushed':>10} {'ratio':>7}")
    for i, (k, f) in enumerate(row["rates"], 1):
        print(f"  {i:>5} {k:>16,.0f} {f:>10,.0f} {f / k:>6.2f}×")
    ratios = [f / k for k, f in row["rates"]]
    row["median_ratio"] = statistics.median(ratios)
    print(f"  median ratio {row['median_ratio']:.2f}× (min {min(ratios):.2f}, max {max(ratios):.2f})")
    print(f"  parameters the same bytes with and without flushing: {row['same_parameters']}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer and shorter rounds")
    parser.add_argument("--json", help="also write the numbers to this file")
    args = parser.parse_args()
    torch.set_num_threads(1)
    info = {**machine_record(), "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")}
    info["load_average_before"] = os.getloadavg()
    print("machine:", ", ".join(f"{k} {v}" for k, v in info.items()))
    rows = [
        option_critic(
            warmup=3_000 if args.quick else 20_000, steps=500 if args.quick else 2_000, rounds=3 if args.quick else 5
        ),
        ppo(warmup_iterations=1, rounds=2 if args.quick else 4),
    ]
    for row in rows:
        report(row)
    info["load_average_after"] = os.getloadavg()
    print("load average after:", ", ".join(f"{x:.2f}" for x in info["load_average_after"]))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as handle:
            json.dump({"machine": info, "rows": rows}, handle, indent=1)
    if not all(row["same_parameters"] for row in rows):
        raise SystemExit("flushing changed a parameter: see hrl_teach/subnormals.py")


if __name__ == "__main__":
    main()
