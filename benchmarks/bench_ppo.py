"""Training throughput of hrl_teach's PPO against Stable-Baselines3's PPO, same network, settings and env.

Run ``python benchmarks/bench_ppo.py`` (about 5 minutes on the 2-core dev VM), ``--quick``
for a smoke run (about a minute: the small configuration only, fewer rounds) and
``--json PATH`` to save every number. See ``benchmarks/README_ppo.md`` for the results and
what they mean.

What is timed: whole PPO iterations, ``n_steps = 2048`` environment steps per agent *and*
the update that follows (4 epochs of minibatches of 32), on the same env, after one
untimed warm-up iteration. The rate is agent-steps per second: for K agents batched, K ×
2048 per iteration. ``× SB3`` divides a row's rate by Stable-Baselines3's rate measured in
the same run on the same configuration. Rows are timed in turns (row 1, row 2, …, row 1,
…) so that a burst of load from elsewhere on a shared machine hits them alike; the table
shows the median over the rounds and the min–max.

A second table times ways to evaluate K networks: the library's (one ``torch.addmm`` per agent
and layer, batch-invariant, :mod:`hrl_teach.deep.ppo_networks`), ``torch.baddbmm`` on stacked
``(K, in, out)`` weights (what the library did before it was made batch-invariant), ``torch.func.vmap``
over a per-agent function of the same stacked weights, and, for reference, a Python loop
over K ordinary ``nn.Linear`` networks.

Everything runs on one thread: ``torch.set_num_threads(1)``, and ``NUMBA_NUM_THREADS`` /
BLAS thread counts set to 1 before numpy, numba and torch are imported.
"""

from __future__ import annotations

import os

if __name__ == "__main__":  # one thread, before numpy/numba/torch are imported (not when a test imports us)
    for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ.setdefault(_var, "1")

import argparse
import datetime
import gc
import json
import platform
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from itertools import pairwise
from pathlib import Path

import gymnasium as gym
import numba
import numpy as np
import torch
from torch import nn

import hrl_teach  # registers the gymnasium ids
from hrl_teach.deep.ppo import PPOConfig, PPOTrainer
from hrl_teach.deep.ppo_networks import MODEL_SIZES, StackedActorCritic

#: The configurations compared: the paper's (four rooms, V4) and a small one where per-call overhead dominates.
CONFIGS: dict[str, dict] = {
    "paper": {
        "title": "four_rooms, 1024 place cells, V4 network (1,317,897 parameters)",
        "config": PPOConfig(maze="four_rooms", hidden=MODEL_SIZES["V4"]),
        "gym_id": "hrl_teach/FourRooms-v0",
    },
    "small": {
        "title": "one_room_large_obstacle, 256 place cells, 256 → 64 → 64 → out (≈ 42k parameters)",
        "config": PPOConfig(maze="one_room_large_obstacle", hidden=(64, 64)),
        "gym_id": "hrl_teach/OneRoomLargeObstacle-v0",
    },
}
BATCH = 5  # agents in the batched rows (the paper's 5 seeds)


@dataclass
class Row:
    config: str
    name: str
    agents: int
    times: list[float] = field(default_factory=list)
    """Seconds per timed repeat."""
    steps_per_repeat: int = 0
    """Agent-steps per timed repeat."""

    @property
    def rates(self) -> list[float]:
        return [self.steps_per_repeat / t for t in self.times]

    @property
    def median(self) -> float:
        return statistics.median(self.rates)


# ------------------------------------------------------------------------------------------------ runners
def sb3_runner(cfg: PPOConfig, gym_id: str, iterations: int, fused: bool = False) -> tuple[Callable[[], None], int]:
    """Stable-Baselines3 PPO with the same network and update settings, on the env through ``gymnasium.make``.

    ``fused``: give SB3's Adam ``fused=True`` too (same ``eps=1e-5``), to show how much of the difference
    is the optimiser's implementation.
    """
    from stable_baselines3 import PPO
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    venv = DummyVecEnv([lambda: Monitor(gym.make(gym_id))])
    model = PPO(
        "MlpPolicy",
        venv,
        learning_rate=cfg.learning_rate,
        n_steps=cfg.n_steps,
        batch_size=cfg.batch_size,
        n_epochs=cfg.n_epochs,
        gamma=cfg.gamma,
        gae_lambda=cfg.gae_lambda,
        clip_range=cfg.clip_range,
        normalize_advantage=cfg.normalize_advantage,
        ent_coef=cfg.ent_coef,
        vf_coef=cfg.vf_coef,
        max_grad_norm=cfg.max_grad_norm,
        policy_kwargs={
            "net_arch": {"pi": list(cfg.hidden), "vf": list(cfg.hidden)},
            "activation_fn": nn.ReLU,
            # (SB3 sets Adam's eps = 1e-5 only when no optimizer_kwargs are given: pass it along)
            **({"optimizer_kwargs": {"fused": True, "eps": cfg.adam_eps}} if fused else {}),
        },
        device="cpu",
        seed=0,
        verbose=0,
    )
    ours = StackedActorCritic(1, venv.observation_space.shape[0], cfg.hidden).parameters_per_agent()
    theirs = sum(p.numel() for p in model.policy.parameters())
    assert theirs == ours, f"SB3's network has {theirs} parameters, ours {ours}: not the same structure"
    model.learn(total_timesteps=cfg.n_steps)  # warm-up iteration

    def run() -> None:
        model.learn(total_timesteps=cfg.n_steps * iterations, reset_num_timesteps=False)

    return run, cfg.n_steps * iterations


def ours_runner(cfg: PPOConfig, agents: int, iterations: int) -> tuple[Callable[[], None], int]:
    trainer = PPOTrainer.from_seeds(cfg, range(agents))
    trainer.advance(1 * trainer.configs[0].n_steps)  # warm-up iteration

    def run() -> None:
        trainer.advance(iterations * trainer.configs[0].n_steps)
        assert not trainer.finished, "an agent stopped during the benchmark; raise step_cap"

    return run, cfg.n_steps * iterations * agents


def measure_in_turns(rows: list[tuple[Row, Callable[[], None]]], rounds: int) -> None:
    for r in range(rounds):
        for row, run in rows:
            gc.collect()
            gc.disable()
            t0 = time.perf_counter()
            run()
            row.times.append(time.perf_counter() - t0)
            gc.enable()
        summary = ", ".join(f"{row.config}/{row.name}: {row.rates[-1]:.0f}" for row, _ in rows)
        print(f"  round {r + 1}/{rounds}: {summary}", flush=True)


# ------------------------------------------------------------------------------------------------ bmm vs vmap
def _per_agent_mlp(weights: tuple[torch.Tensor, ...], biases: tuple[torch.Tensor, ...], x: torch.Tensor):
    """One agent's MLP on ``x`` (B, in), for torch.func.vmap over the agent axis."""
    for w, b in zip(weights[:-1], biases[:-1], strict=True):
        x = torch.relu(x @ w + b)
    return x @ weights[-1] + biases[-1]


def forward_kernels(hidden: tuple[int, ...], n_inputs: int, agents: int, batch: int, backward: bool, reps: int):
    """Median seconds of one actor+critic evaluation (and backward) by baddbmm, vmap and a loop over nn.Linear."""
    net = StackedActorCritic(agents, n_inputs, hidden)
    x = torch.rand(agents, batch, n_inputs)
    # Stacked (K, in, out) copies of the weights, as leaves, for the batched kernels (baddbmm, vmap).
    nets = {
        name: [(layer.weight.requires_grad_(), layer.bias.requires_grad_()) for layer in mlp.layers]
        for name, mlp in (("actor", net.actor), ("critic", net.critic))
    }
    vmapped = torch.func.vmap(_per_agent_mlp)

    def stacked(layers, h: torch.Tensor) -> torch.Tensor:
        for w, b in layers[:-1]:
            h = torch.relu(torch.baddbmm(b, h, w))
        w, b = layers[-1]
        return torch.baddbmm(b, h, w)

    def bmm() -> torch.Tensor:
        return stacked(nets["actor"], x).logsumexp(-1).mean() + stacked(nets["critic"], x).pow(2).mean()

    def library() -> torch.Tensor:  # the library's per-agent torch.addmm (batch-invariant)
        return net.logits(x).logsumexp(-1).mean() + net.value(x).pow(2).mean()

    def vmap() -> torch.Tensor:
        out = 0.0
        for name, layers in nets.items():
            ws = tuple(w for w, _ in layers)
            bs = tuple(b for _, b in layers)
            y = vmapped(ws, bs, x)
            out = out + (y.logsumexp(-1).mean() if name == "actor" else y.pow(2).mean())
        return out

    def make_linear(sizes):
        layers = []
        for a, b in pairwise(sizes):
            layers += [nn.Linear(a, b), nn.ReLU()]
        return nn.Sequential(*layers[:-1])  # no ReLU after the output layer

    loop_nets = [(make_linear((n_inputs, *hidden, 8)), make_linear((n_inputs, *hidden, 1))) for _ in range(agents)]

    def loop() -> torch.Tensor:
        out = 0.0
        for k, (actor, critic) in enumerate(loop_nets):
            out = out + actor(x[k]).logsumexp(-1).mean() + critic(x[k]).pow(2).mean()
        return out

    results = {}
    for name, fn in (("library", library), ("baddbmm", bmm), ("vmap", vmap), ("loop over nn.Linear", loop)):

        def once(fn=fn):
            if backward:
                net.zero_grad()
                for layers in nets.values():
                    for w, b in layers:
                        w.grad = b.grad = None
                for a, c in loop_nets:
                    a.zero_grad()
                    c.zero_grad()
                fn().backward()
            else:
                with torch.no_grad():
                    fn()

        for _ in range(3):
            once()
        n = max(1, reps)
        times = []
        for _ in range(5):
            t0 = time.perf_counter()
            for _ in range(n):
                once()
            times.append((time.perf_counter() - t0) / n)
        results[name] = statistics.median(times)
    with torch.no_grad():  # the two stacked variants compute the same thing
        torch.testing.assert_close(bmm(), vmap(), rtol=1e-4, atol=1e-5)
    return results


# ------------------------------------------------------------------------------------------------ report
def machine_info() -> dict:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        import stable_baselines3

        sb3_version = stable_baselines3.__version__
    except ImportError:
        sb3_version = None
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "load_average": os.getloadavg() if hasattr(os, "getloadavg") else None,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "torch": torch.__version__,
        "stable_baselines3": sb3_version,
        "hrl_teach": hrl_teach.__version__,
        "torch_threads": torch.get_num_threads(),
        "threads_env": {v: os.environ.get(v) for v in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")},
        "date": datetime.datetime.now().isoformat(timespec="seconds"),
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smoke run: the small configuration, 2 rounds")
    parser.add_argument("--rounds", type=int, default=None, help="timed repeats of every row (default 5; quick 2)")
    parser.add_argument("--configs", default=None, help="comma-separated subset of: " + ", ".join(CONFIGS))
    parser.add_argument("--no-sb3", action="store_true", help="skip the Stable-Baselines3 rows")
    parser.add_argument("--json", type=Path, default=None, help="also write every number to this file")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    rounds = args.rounds or (2 if args.quick else 5)
    names = args.configs.split(",") if args.configs else (["small"] if args.quick else list(CONFIGS))
    info = machine_info()
    print("machine:", json.dumps(info))

    prepared: list[tuple[Row, Callable[[], None]]] = []
    for name in names:
        spec = CONFIGS[name]
        cfg = replace(spec["config"], step_cap=10**9)  # nobody stops during the benchmark
        iterations = 1 if name == "paper" else 2
        print(f"preparing {name}: {spec['title']}", flush=True)
        if not args.no_sb3:
            run, steps = sb3_runner(cfg, spec["gym_id"], iterations)
            prepared.append((Row(name, "Stable-Baselines3 PPO, 1 seed", 1, steps_per_repeat=steps), run))
            run, steps = sb3_runner(cfg, spec["gym_id"], iterations, fused=True)
            prepared.append((Row(name, "SB3 PPO with fused Adam, 1 seed", 1, steps_per_repeat=steps), run))
        for agents in (1, BATCH):
            run, steps = ours_runner(cfg, agents, iterations)
            label = f"hrl_teach PPO, {agents} seed{'s batched' if agents > 1 else ''}"
            prepared.append((Row(name, label, agents, steps_per_repeat=steps), run))
    print(f"timing {len(prepared)} rows in turns, {rounds} rounds", flush=True)
    measure_in_turns(prepared, rounds)

    print()
    print("| configuration | row | agent-steps/s (median) | min–max | × SB3 | × ours, 1 seed |")
    print("|---|---|---:|---:|---:|---:|")
    table = []
    for name in names:
        rows = [row for row, _ in prepared if row.config == name]
        sb3 = next((r.median for r in rows if r.name.startswith("Stable-Baselines3")), None)
        one = next(r.median for r in rows if r.name == "hrl_teach PPO, 1 seed")
        for r in rows:
            ratio = f"{r.median / sb3:.2f}" if sb3 else "—"
            print(
                f"| {name} | {r.name} | {r.median:,.0f} | {min(r.rates):,.0f}–{max(r.rates):,.0f} | {ratio} | "
                f"{r.median / one:.2f} |"
            )
            table.append({"config": name, "row": r.name, "agents": r.agents, "rates": r.rates, "median": r.median})

    print()
    print("Stacked networks, actor + critic, median ms per call (one thread):")
    print("| network | K | batch per agent | pass | library (addmm per agent) | baddbmm | vmap | loop over nn.Linear |")
    print("|---|---:|---:|---|---:|---:|---:|---:|")
    kernels = []
    cases = [("small", (64, 64), 256)] if args.quick else [("V4", MODEL_SIZES["V4"], 1024), ("small", (64, 64), 256)]
    for label, hidden, n_inputs in cases:
        for agents in (1, BATCH):
            for batch, backward in ((1, False), (32, True)):
                reps = 20 if label == "V4" else 200
                res = forward_kernels(hidden, n_inputs, agents, batch, backward, reps)
                kind = "forward + backward" if backward else "forward (rollout step)"
                cells = " | ".join(f"{res[k] * 1e3:.3f}" for k in ("library", "baddbmm", "vmap", "loop over nn.Linear"))
                print(f"| {label} | {agents} | {batch} | {kind} | {cells} |", flush=True)
                kernels.append({"network": label, "agents": agents, "batch": batch, "backward": backward, **res})

    out = {"machine": info, "rounds": rounds, "table": table, "kernels": kernels}
    if args.json:
        args.json.write_text(json.dumps(out, indent=2))
    return out


if __name__ == "__main__":
    main()
