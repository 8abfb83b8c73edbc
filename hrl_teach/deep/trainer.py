"""The one interface of every deep trainer (Option-Critic, PPO), and what a run measured.

A trainer trains K agents in lockstep and is driven the same way whatever the algorithm::

    trainer = OptionCriticTrainer(configs)     # or PPOTrainer(configs)
    while not trainer.finished:
        trainer.advance(10_000)                # about 10,000 more lockstep steps
        trainer.save("checkpoint.pt")          # Trainer.load("checkpoint.pt") continues exactly
    results = trainer.results()                # TrainingResults: episodes, agents, extras, arrays

``steps`` counts lockstep environment steps (every agent still training takes one per step);
``advance(n)`` runs about ``n`` more, stopping early when every agent has stopped (PPO rounds up
to whole rollouts of ``n_steps``); ``advance()`` runs until then. :func:`hrl_teach.experiments.runner.train_resumable`
uses only this interface.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np
import pandas as pd

__all__ = ["Trainer", "TrainingResults"]


@dataclass
class TrainingResults:
    """What a training run measured, as data."""

    episodes: pd.DataFrame
    """One row per finished training episode per agent."""
    agents: pd.DataFrame
    """One row per agent: its varying settings, convergence, best path."""
    extras: dict[str, pd.DataFrame] = field(default_factory=dict)
    """Other tables by name (PPO: ``updates``, one row per update per agent)."""
    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    """Arrays by name (Option-Critic: the maps of :meth:`OptionCriticTrainer.maps`)."""


@runtime_checkable
class Trainer(Protocol):
    """K agents trained in lockstep; see the module docstring."""

    configs: list[Any]

    @property
    def steps(self) -> int:
        """Lockstep environment steps done so far."""
        ...

    @property
    def finished(self) -> bool:
        """Every agent has stopped (its stopping rule or its step cap)."""
        ...

    def advance(self, steps: int | None = None) -> Trainer:
        """About ``steps`` more lockstep steps, or until :attr:`finished` (None); returns the trainer."""
        ...

    def results(self) -> TrainingResults:
        """The measurements so far."""
        ...

    def save(self, path: str | Path) -> Path:
        """The whole state, so that :meth:`load` continues exactly; nothing in the file runs code when loaded."""
        ...

    @classmethod
    def load(cls, path: str | Path) -> Trainer:
        """A trainer restored from :meth:`save`."""
        ...
