"""Arithmetic and time per environment step: the authors' PPO (preset ``fairis``) against ours (the defaults).

Run ``python benchmarks/bench_ppo_arithmetic.py`` (about 5 minutes on the 2-core dev VM; ``--quick``
for a smoke run on a small network). Both run on four rooms with the paper's network V4, one
seed, one thread, in the same process, timed in turns. See ``benchmarks/README_ppo.md``.

* **Arithmetic** is counted, not estimated: ``torch.utils.flop_counter.FlopCounterMode`` adds up
  the floating-point operations of every matrix product (``baddbmm``/``bmm``, forward and
  backward) while the trainer runs; the elementwise rest (activations, Adam) is not counted.
* **Steady state.** Ours is timed on whole iterations (2048 steps and the update). The authors'
  update learns from its memory, whose size grows until 8 episode endings are carried; the
  measured trainer starts from a memory filled that way (8 endings of 9 steps, collected by a
  twin with a 20-step horizon), and the horizon of the measured one (2500) keeps new
  episode ends rare while it is timed — the memory of late training, when every update
  learns from the 8 carried endings plus the new steps.
* **Matrix-multiply rate.** The same run times a square single-precision matrix product
  (1024 × 1024 · 1024 × 1024) on the same thread, the machine's practical peak for this
  arithmetic: ``GFLOP/s`` of a trainer divided by it is the fraction of the core it uses.
"""

from __future__ import annotations

import os

if __name__ == "__main__":  # one thread, before numpy/numba/torch are imported
    for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ.setdefault(_var, "1")

import argparse
import datetime
import gc
import json
import platform
import statistics
import time
from dataclasses import replace
from pathlib import Path

import torch
from torch.utils.flop_counter import FlopCounterMode

from hrl_teach.deep.ppo import PPOConfig, PPOTrainer, ppo_preset
from hrl_teach.deep.ppo_networks import MODEL_SIZES


def matmul_rate(size: int = 1024, repeats: int = 20) -> float:
    """Median GFLOP/s of ``size × size`` float32 matrix products on this thread."""
    a, b = torch.rand(size, size), torch.rand(size, size)
    for _ in range(3):
        a @ b
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        a @ b
        times.append(time.perf_counter() - t0)
    return 2 * size**3 / statistics.median(times) / 1e9


def fairis_trainer(config: PPOConfig) -> PPOTrainer:
    """A fairis trainer whose memory already carries 8 episode endings (filled by a 20-step-horizon twin)."""
    twin = PPOTrainer(replace(config, max_episode_steps=20))
    while min(int((m["terminated"] | m["truncated"]).sum()) for m in twin._memory) < config.carried_endings:
        twin.iterate()
    trainer = PPOTrainer(config)
    trainer._memory = [{k: v.copy() for k, v in m.items()} for m in twin._memory]
    return trainer


def flops_of(trainer: PPOTrainer, iterations: int) -> float:
    """Matrix-product FLOPs of ``iterations`` iterations."""
    counter = FlopCounterMode(display=False)
    with counter:
        for _ in range(iterations):
            trainer.iterate()
    return float(counter.get_total_flops())


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smoke run: a small network, 2 rounds")
    parser.add_argument("--rounds", type=int, default=None, help="timed repeats (default 3; quick 2)")
    parser.add_argument("--json", type=Path, default=None, help="also write every number to this file")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    rounds = args.rounds or (2 if args.quick else 3)
    hidden = (64, 64) if args.quick else MODEL_SIZES["V4"]
    ours_cfg = PPOConfig(maze="four_rooms", hidden=hidden, step_cap=10**9)
    fairis_cfg = ppo_preset("fairis", maze="four_rooms", hidden=hidden, step_cap=10**9)

    ours = PPOTrainer(ours_cfg)
    ours.iterate()  # warm-up
    fairis = fairis_trainer(fairis_cfg)
    fairis_iterations = 100  # 500 environment steps per timed repeat
    fairis.iterate()

    runs = {
        "ours (paper preset)": (ours, 1, ours_cfg.n_steps),
        "authors' (fairis preset)": (fairis, fairis_iterations, fairis_iterations * fairis_cfg.n_steps),
    }
    flops = {name: flops_of(t, n) / steps for name, (t, n, steps) in runs.items()}
    times: dict[str, list[float]] = {name: [] for name in runs}
    peak = []
    for r in range(rounds):
        peak.append(matmul_rate())
        for name, (trainer, n, steps) in runs.items():
            gc.collect()
            t0 = time.perf_counter()
            for _ in range(n):
                trainer.iterate()
            times[name].append((time.perf_counter() - t0) / steps)
        print(f"  round {r + 1}/{rounds}: " + ", ".join(f"{k}: {v[-1] * 1e3:.2f} ms/step" for k, v in times.items()))
    peak_rate = statistics.median(peak)
    memory = [len(m["rewards"]) for m in fairis._memory]

    info = {
        "cpu": next(
            (
                ln.split(":", 1)[1].strip()
                for ln in Path("/proc/cpuinfo").read_text().splitlines()
                if "model name" in ln
            ),
            platform.machine(),
        ),
        "torch": torch.__version__,
        "threads": torch.get_num_threads(),
        "date": datetime.date.today().isoformat(),
        "load_average": os.getloadavg(),
        "hidden": list(hidden),
        "fairis_memory_after": memory,
    }
    print("machine:", json.dumps(info))
    print(f"single-thread matrix product: {peak_rate:.1f} GFLOP/s (median of {rounds} rounds)")
    print("| PPO | matmul MFLOP / env step | ms / env step (median) | GFLOP/s | share of matmul rate |")
    print("|---|---:|---:|---:|---:|")
    rows = {}
    for name in runs:
        ms = statistics.median(times[name]) * 1e3
        rate = flops[name] / (ms / 1e3) / 1e9
        rows[name] = {"mflop_per_step": flops[name] / 1e6, "ms_per_step": ms, "gflops": rate}
        print(f"| {name} | {flops[name] / 1e6:,.1f} | {ms:.2f} | {rate:.1f} | {rate / peak_rate:.0%} |")
    a, o = rows["authors' (fairis preset)"], rows["ours (paper preset)"]
    print(
        f"authors' / ours: {a['mflop_per_step'] / o['mflop_per_step']:.1f}× the arithmetic, "
        f"{a['ms_per_step'] / o['ms_per_step']:.1f}× the time per environment step"
    )
    for steps in (459_397, 1_000_000):
        hours = steps * a["ms_per_step"] / 1e3 / 3600
        print(
            f"  a fairis run of {steps:,} steps: {steps * a['mflop_per_step'] / 1e6:,.0f} TFLOP, {hours:.1f} core-hours"
        )
    out = {"machine": info, "matmul_gflops": peak, "times": times, "flops_per_step": flops, "rows": rows}
    if args.json:
        args.json.write_text(json.dumps(out, indent=2))
    return out


if __name__ == "__main__":
    main()
