"""Long training runs that survive interruption: checkpoint every so often, resume where they stopped.

:func:`train_resumable` trains a batch of deep agents (Option-Critic or PPO) into a folder::

    out/
      job.json          what is being trained (kind and every agent's config), written first
      checkpoint.pt     the whole trainer, rewritten atomically every ``checkpoint_every`` steps
      episodes.csv      one row per finished episode per agent      ┐
      agents.csv        one row per agent: convergence, best path   │ written when the run ends
      updates.csv       (PPO) one row per update per agent          │
      maps.npz          (Option-Critic) greedy-option, Q, β maps     ┘

Run it again with the same configs and the same folder and it continues from the checkpoint;
because a checkpoint holds every generator, network, buffer and robot, the resumed run ends
exactly where an uninterrupted one would have (``tests/test_runner.py``). A folder holding
another job is refused rather than overwritten.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from hrl_teach.deep.option_critic import OptionCriticConfig, OptionCriticTrainer
from hrl_teach.deep.ppo import PPOConfig, PPOTrainer

__all__ = ["RunOutput", "train_resumable"]

_KINDS = {"option_critic": (OptionCriticConfig, OptionCriticTrainer), "ppo": (PPOConfig, PPOTrainer)}


@dataclass
class RunOutput:
    """What :func:`train_resumable` leaves behind, read back as data."""

    out_dir: Path
    kind: str
    episodes: pd.DataFrame
    agents: pd.DataFrame
    resumed_from_step: int
    """Lockstep steps already done when this call started (0 for a fresh run)."""
    steps: int
    """Lockstep steps done when it returned."""
    finished: bool
    """True when every agent has stopped (its rule or its step cap)."""


def _kind_of(configs: Sequence[Any]) -> str:
    for kind, (config_type, _) in _KINDS.items():
        if all(isinstance(c, config_type) for c in configs):
            return kind
    raise TypeError(
        f"configs must all be OptionCriticConfig or all PPOConfig, got {sorted({type(c).__name__ for c in configs})}"
    )


def _job_description(kind: str, configs: Sequence[Any]) -> dict[str, Any]:
    return json.loads(json.dumps({"kind": kind, "configs": [asdict(c) for c in configs]}, default=str))


def _atomic_save(trainer: Any, path: Path) -> None:
    """Write the checkpoint next to ``path`` and rename it over: an interruption never leaves half a file."""
    partial = path.with_name(path.name + ".partial")
    trainer.save(partial)
    os.replace(partial, path)


def _steps_done(trainer: Any) -> int:
    return int(trainer.steps) if isinstance(trainer, OptionCriticTrainer) else int(trainer.agent_steps.max())


def _finished(trainer: Any) -> bool:
    return not len(trainer.slot_agent) if isinstance(trainer, OptionCriticTrainer) else bool(trainer.done)


def _advance(trainer: Any, steps: int) -> None:
    """About ``steps`` more lockstep steps (PPO: whole iterations of ``n_steps`` each)."""
    if isinstance(trainer, OptionCriticTrainer):
        trainer.train(max_steps=steps)
    else:
        trainer.train(max_iterations=max(1, math.ceil(steps / trainer.configs[0].n_steps)))


def _write_results(trainer: Any, out_dir: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    if isinstance(trainer, OptionCriticTrainer):
        res = trainer.results(maps=True)
        episodes, agents = res.episodes, res.agents
        np.savez_compressed(out_dir / "maps.npz", **res.maps)
    else:
        res = trainer.result()
        episodes, agents = res.episodes, res.summary
        res.updates.to_csv(out_dir / "updates.csv", index=False)
    episodes.to_csv(out_dir / "episodes.csv", index=False)
    agents.to_csv(out_dir / "agents.csv", index=False)
    return episodes, agents


def train_resumable(
    configs: Sequence[OptionCriticConfig] | Sequence[PPOConfig],
    out_dir: str | Path,
    *,
    checkpoint_every: int = 50_000,
    max_steps: int | None = None,
    progress: bool = True,
) -> RunOutput:
    """Train ``configs`` (one batch, in lockstep) into ``out_dir``, resuming from its checkpoint if there is one.

    Args:
        configs: the agents, all :class:`OptionCriticConfig` or all :class:`PPOConfig`.
        out_dir: the run's folder (created). If it holds a checkpoint of the same job, the run
            continues from it; if it holds another job, :class:`FileExistsError`.
        checkpoint_every: lockstep steps between checkpoints (PPO rounds up to whole iterations).
        max_steps: stop this call after about this many lockstep steps in total (counting those
            done before a resume); ``None``: until every agent has stopped. An unfinished run
            keeps its checkpoint, so calling again goes on.
        progress: a tqdm bar over lockstep steps.

    The result files are written when the call returns, finished or not.
    """
    configs = list(configs)
    if not configs:
        raise ValueError("configs is empty: give at least one agent's config")
    if isinstance(checkpoint_every, bool) or not isinstance(checkpoint_every, int) or checkpoint_every < 1:
        raise ValueError(f"checkpoint_every must be a positive number of steps, got {checkpoint_every!r}")
    kind = _kind_of(configs)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    job_file, checkpoint = out_dir / "job.json", out_dir / "checkpoint.pt"
    job = _job_description(kind, configs)
    if job_file.exists():
        saved = json.loads(job_file.read_text(encoding="utf-8"))
        if saved != job:
            raise FileExistsError(
                f"{out_dir} holds another run ({saved.get('kind')}, {len(saved.get('configs', []))} agents, "
                "other settings); choose a new folder, or delete this one to start over"
            )
    else:
        job_file.write_text(json.dumps(job, indent=1), encoding="utf-8")

    trainer_type = _KINDS[kind][1]
    trainer = trainer_type.load(checkpoint) if checkpoint.exists() else trainer_type(configs)
    start = _steps_done(trainer)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=max_steps, initial=start, unit="step", desc=f"{kind} ×{len(configs)}")
    try:
        while not _finished(trainer) and (max_steps is None or _steps_done(trainer) < max_steps):
            chunk = checkpoint_every if max_steps is None else min(checkpoint_every, max_steps - _steps_done(trainer))
            before = _steps_done(trainer)
            _advance(trainer, chunk)
            _atomic_save(trainer, checkpoint)
            if bar is not None:
                bar.update(_steps_done(trainer) - before)
    finally:
        if bar is not None:
            bar.close()
    episodes, agents = _write_results(trainer, out_dir)
    return RunOutput(
        out_dir=out_dir,
        kind=kind,
        episodes=episodes,
        agents=agents,
        resumed_from_step=start,
        steps=_steps_done(trainer),
        finished=_finished(trainer),
    )
