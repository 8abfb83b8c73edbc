"""What the Option-Critic trainer asks of a backend, and the data it hands over.

A backend owns the arithmetic of one step for K agents: the online network at the agents'
states (:meth:`Backend.act`) and one RMSprop step on the actor and critic losses
(:meth:`Backend.learn`). Two implement it: :class:`hrl_teach.deep.oc_torch.TorchBackend`, the
losses of :mod:`hrl_teach.deep.oc_losses` through autograd (the reference), and
:class:`hrl_teach.deep.oc_numba.NumbaBackend`, the same step differentiated by hand in one
jitted call (the default, fast). Tests check they agree.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

import numpy as np

from hrl_teach.deep.networks import SparseRows, StackedParams
from hrl_teach.deep.rmsprop import StackedRMSprop

__all__ = ["Act", "AgentCoefficients", "Backend", "LearnRows"]


class AgentCoefficients(NamedTuple):
    """The per-agent numbers of a batch, ``(K,)`` float64 each, in agent-slot order (one form, selected on retire)."""

    gamma: np.ndarray
    xi: np.ndarray
    entropy_reg: np.ndarray
    temperature: np.ndarray
    learning_rate: np.ndarray
    epsilon_start: np.ndarray
    epsilon_min: np.ndarray
    epsilon_decay: np.ndarray

    @classmethod
    def of(cls, configs) -> AgentCoefficients:
        return cls(*(np.array([getattr(c, name) for c in configs], dtype=np.float64) for name in cls._fields))

    def select(self, keep: np.ndarray) -> AgentCoefficients:
        return AgentCoefficients(*(values[keep] for values in self))


@dataclass
class Act:
    """The online network at the agents' current states s (one row each)."""

    x: SparseRows
    """The states as sparse inputs, ``(K, 1)`` rows."""
    q: np.ndarray
    """``(K, n_options)`` float32 Q_Ω(s, ·)."""
    beta_head: np.ndarray | None
    """``(K, n_options)`` float32 β(s, ·) of the β head, None without one."""
    probs: np.ndarray
    """``(K, n_options, n_actions)`` float64 π(·|s, ω) of every option."""
    graph: Any = None
    """Backend-specific values kept for the next learning step (the torch backend's autograd graph)."""


class LearnRows(NamedTuple):
    """The rows one learning step reads: row 0 the current transition, rows 1.. the minibatch (critic steps).

    A NamedTuple of arrays, so the numba kernel takes it as one argument.
    """

    x0: SparseRows
    """States s of the current transition, ``(K, 1)``."""
    xb: SparseRows
    """States of the minibatch, ``(K, B)`` (``(K, 0)`` on steps without a critic update)."""
    xn: SparseRows
    """Next states s′, ``(K, R)``: row 0 the current transition's, rows 1.. the minibatch's."""
    option: np.ndarray
    """``(K, R)`` int64 the option that was running."""
    action: np.ndarray
    """``(K,)`` int64 the current transition's action."""
    reward: np.ndarray
    """``(K, R)`` float32."""
    alive: np.ndarray
    """``(K, R)`` float32 ``1 − terminated`` (truncated steps bootstrap)."""
    fixed_beta: np.ndarray
    """``(K, R)`` float32 β(s′, ω) of a variant without a β head (unused when β is learned)."""


class Backend(Protocol):
    """The arithmetic of one Option-Critic step for the K agents still training."""

    def bind(
        self, params: StackedParams, target: StackedParams, optimiser: StackedRMSprop, coef: AgentCoefficients
    ) -> None:
        """Work on these networks, optimiser and coefficients (again after agents stop or a checkpoint loads)."""
        ...

    def act(self, x: SparseRows) -> Act:
        """The online network at the states ``x`` (``(K, 1)`` rows)."""
        ...

    def learn(self, act: Act, rows: LearnRows, critic: bool, epsilon: np.ndarray) -> None:
        """One RMSprop step on the actor loss (row 0) plus, if ``critic``, the critic loss (rows 1..)."""
        ...
