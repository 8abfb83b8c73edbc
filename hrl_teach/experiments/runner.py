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

import inspect
import json
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from hrl_teach.deep.oc_config import OptionCriticConfig
from hrl_teach.deep.option_critic import OptionCriticTrainer
from hrl_teach.deep.ppo import PPOConfig, PPOTrainer
from hrl_teach.deep.trainer import Trainer
from hrl_teach.errors import UserError
from hrl_teach.experiments import store

__all__ = ["RunOutput", "train_resumable"]

#: Which trainer trains which config type, and the job's name in ``job.json``.
_KINDS: dict[str, tuple[type, type[Trainer]]] = {
    "option_critic": (OptionCriticConfig, OptionCriticTrainer),
    "ppo": (PPOConfig, PPOTrainer),
}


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
    raise UserError(
        f"configs must all be OptionCriticConfig or all PPOConfig, got {sorted({type(c).__name__ for c in configs})}"
    )


def _job_description(kind: str, configs: Sequence[Any]) -> dict[str, Any]:
    return json.loads(json.dumps({"kind": kind, "configs": [asdict(c) for c in configs]}, default=str))


def same_job(saved: Any, configs: Sequence[Any]) -> bool:
    """Whether a folder's saved ``job.json`` (parsed) is the job of ``configs``, fields added since at their
    defaults: else the folder holds another run."""
    return _with_new_defaults(saved) == _job_description(_kind_of(configs), configs)


def _with_new_defaults(saved: dict[str, Any]) -> dict[str, Any]:
    """A saved job with the fields its configs lack (added to the config since) at their defaults.

    A new config field's default is the old behaviour, so a folder written before it was added holds the same job.
    """
    if not isinstance(saved, dict) or saved.get("kind") not in _KINDS or not isinstance(saved.get("configs"), list):
        return saved
    defaults = _job_description(saved["kind"], [_KINDS[saved["kind"]][0]()])["configs"][0]
    configs = [{**defaults, **c} if isinstance(c, dict) else c for c in saved["configs"]]
    return {**saved, "configs": configs}


def _atomic_save(trainer: Trainer, path: Path) -> None:
    """Write the checkpoint under a name unique to this process and rename it over: never half a file, never shared."""
    store.atomic_write(path, trainer.save)


def _episodes_so_far(trainer: Trainer) -> pd.DataFrame:
    """The trainer's episode table (without Option-Critic's maps, which only the final results need)."""
    if "maps" in inspect.signature(trainer.results).parameters:
        return trainer.results(maps=False).episodes
    return trainer.results().episodes


def _resume(trainer_type: type[Trainer], checkpoint: Path, job: dict[str, Any], job_file: Path) -> Trainer:
    """The trainer of ``checkpoint``, refused (UserError) unless its configs are the job's."""
    trainer = trainer_type.load(checkpoint)
    if _job_description(job["kind"], trainer.configs) != job:
        raise UserError(f"{checkpoint} was saved with other settings than {job_file}; delete it or use --fresh")
    return trainer


def _write_results(trainer: Trainer, out_dir: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """episodes.csv, agents.csv, one CSV per extra table (PPO: updates.csv) and the arrays (OC: maps.npz)."""
    res = trainer.results()
    episodes = res.episodes.sort_values("agent", kind="stable", ignore_index=True)  # whatever the batch: by agent
    store.write_csv(out_dir / "episodes.csv", episodes)
    store.write_csv(out_dir / "agents.csv", res.agents)
    for name, table in res.extras.items():
        store.write_csv(out_dir / f"{name}.csv", table)
    if res.arrays:

        def write_arrays(path: Path) -> None:
            with open(path, "wb") as handle:
                np.savez_compressed(handle, **res.arrays)

        store.atomic_write(out_dir / "maps.npz", write_arrays)
    return episodes, res.agents


def train_resumable(
    configs: Sequence[OptionCriticConfig] | Sequence[PPOConfig],
    out_dir: str | Path,
    *,
    checkpoint_every: int = 50_000,
    max_steps: int | None = None,
    progress: bool = True,
    on_progress: Callable[[int, bool], None] | None = None,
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
        on_progress: called as ``on_progress(steps, finished)`` after every checkpoint.

    The folder is held exclusively while the call trains (:func:`hrl_teach.experiments.store.claim`:
    a second process is refused with :class:`~hrl_teach.experiments.store.FolderClaimed`), and a
    folder that cannot be written is refused before any training. New episodes are appended to
    ``episodes.csv`` after every checkpoint; the result files are rewritten whole (atomically)
    when the call returns, finished or not.
    """
    configs = list(configs)
    if not configs:
        raise UserError("configs is empty: give at least one agent's config")
    if isinstance(checkpoint_every, bool) or not isinstance(checkpoint_every, int) or checkpoint_every < 1:
        raise UserError(f"checkpoint_every must be a positive number of steps, got {checkpoint_every!r}")
    kind = _kind_of(configs)
    out_dir = store.check_writable(out_dir)
    with store.claim(out_dir):
        store.remove_temporaries(out_dir)  # what writers killed mid-write left
        return _train_claimed(configs, kind, out_dir, checkpoint_every, max_steps, progress, on_progress)


def _train_claimed(
    configs: list[Any],
    kind: str,
    out_dir: Path,
    checkpoint_every: int,
    max_steps: int | None,
    progress: bool,
    on_progress: Callable[[int, bool], None] | None,
) -> RunOutput:
    """:func:`train_resumable` in a folder this process holds."""
    job_file, checkpoint = out_dir / "job.json", out_dir / "checkpoint.pt"
    job = _job_description(kind, configs)
    if job_file.exists():
        saved = json.loads(job_file.read_text(encoding="utf-8"))
        if not same_job(saved, configs):
            raise FileExistsError(
                f"{out_dir} holds another run ({saved.get('kind')}, {len(saved.get('configs', []))} agents, "
                "other settings); choose a new folder, or delete this one to start over"
            )
    else:
        store.atomic_write_text(job_file, json.dumps(job, indent=1))

    trainer_type = _KINDS[kind][1]
    trainer = _resume(trainer_type, checkpoint, job, job_file) if checkpoint.exists() else trainer_type(configs)
    start = trainer.steps
    store.record_environment(out_dir, step=start)
    episodes_file = out_dir / "episodes.csv"
    so_far = _episodes_so_far(trainer)  # the curves up to the checkpoint (a killed run may have written more)
    store.write_csv(episodes_file, so_far)
    written = len(so_far)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=max_steps, initial=start, unit="step", desc=f"{kind} ×{len(configs)}")
    try:
        while not trainer.finished and (max_steps is None or trainer.steps < max_steps):
            chunk = checkpoint_every if max_steps is None else min(checkpoint_every, max_steps - trainer.steps)
            before = trainer.steps
            trainer.advance(chunk)
            _atomic_save(trainer, checkpoint)
            so_far = _episodes_so_far(trainer)
            store.append_csv(episodes_file, so_far.iloc[written:])
            written = len(so_far)
            if on_progress is not None:
                on_progress(trainer.steps, trainer.finished)
            if bar is not None:
                bar.update(trainer.steps - before)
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
        steps=trainer.steps,
        finished=trainer.finished,
    )
