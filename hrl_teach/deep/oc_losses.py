r"""The Option-Critic update rules as small pure functions (the authors' agent, docs/paper_setup.md §5).

Every function takes tensors and returns tensors; none holds state, none draws random
numbers. Leading axes are free: the trainer calls them with shape ``(K, B)`` (K agents, a
minibatch of B transitions each) and a test with a single hand-computed transition.
Naming follows rlax: ``_tm1`` at the state ``s`` where the option was running, ``_t`` at the
next state ``s′``; ``discount_t = γ·(1 − terminated)`` is zero when ``s′`` is terminal
(no bootstrap) and ``γ`` when the episode was merely *truncated* by the time limit.

Key equations
-------------
* value upon arrival, and the one-step target of the critic and of the policy gradient::

      g = r + γ_t [ (1 − β(s′, ω)) Q′(s′, ω) + β(s′, ω) max_ω′ Q′(s′, ω′) ]

  with ``Q′`` the target network and ``β`` the online network's termination (no gradient);
  ``β ≡ 1`` (critic-created sub-goals) gives ``g = r + γ_t max_ω′ Q′(s′, ω′)``.
* critic: ``ℓ_Q = ½ · mean_batch (Q(s, ω) − g)²``.
* termination: ``ℓ_β = β(s, ω) · (Q(s, ω) − V_Ω(s) + ξ) · (1 − terminated)`` with ``Q``
  detached. Descending its gradient ``∂β/∂ϑ · (A + ξ)``, with the advantage
  ``A = Q(s, ω) − V_Ω(s) ≤ 0``, lowers β where the option is within ξ of the best one and
  raises it where the option is worse than the best by more than ξ: ξ makes options last
  longer. The authors evaluate it at ``s``; Bacon et al. (2017) at ``s′`` (the trainer's
  ``termination_state`` switch passes whichever). ``V_Ω`` is :func:`option_state_value`.
* intra-option policy: ``ℓ_π = −log π(a | s, ω) · (g − Q(s, ω)) − η · H(π(· | s, ω))``,
  ``π = softmax(logits / T)``; the authors subtract the baseline ``Q(s, ω)``, Bacon et
  al.'s Algorithm 1 uses ``Q_U(s, ω, a)`` itself, estimated here by ``g``.
* exploration: ``ε(n) = ε_min + (ε_start − ε_min) · exp(−n / decay)``.
"""

from __future__ import annotations

import math

import numpy as np
import torch

__all__ = [
    "critic_loss",
    "epsilon_schedule",
    "intra_option_policy_loss",
    "option_state_value",
    "option_value_target",
    "termination_loss",
]


def epsilon_schedule(step, start: float = 1.0, minimum: float = 0.0, decay: float = 50_000.0):
    """``ε(n) = ε_min + (ε_start − ε_min)·exp(−n/decay)`` at step ``n`` (0 at the first step).

    Works on numbers and on NumPy arrays (one entry per agent).
    """
    if isinstance(step, np.ndarray) or isinstance(decay, np.ndarray):
        return minimum + (start - minimum) * np.exp(-np.asarray(step, dtype=float) / decay)
    return minimum + (start - minimum) * math.exp(-step / decay)


def _pick(values: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """``values[..., index]`` elementwise: ``(..., n) , (...) → (...)``."""
    return values.gather(-1, index.unsqueeze(-1)).squeeze(-1)


def option_value_target(
    r_t: torch.Tensor,
    discount_t: torch.Tensor,
    q_t: torch.Tensor,
    beta_t: torch.Tensor,
    option_tm1: torch.Tensor,
) -> torch.Tensor:
    """``g = r + γ_t[(1 − β(s′, ω)) Q′(s′, ω) + β(s′, ω) max_ω′ Q′(s′, ω′)]``.

    Args:
        r_t: rewards ``(...)``.
        discount_t: ``γ·(1 − terminated)``, ``(...)``.
        q_t: target-network option values at ``s′``, ``(..., n_options)``.
        beta_t: termination probability of the running option at ``s′``, ``(...)``
            (all ones: the option ends every step).
        option_tm1: the running option ω, ``(...)`` integers.

    Returns the target ``(...)``; the caller must not let gradient flow into it.
    """
    continuing = _pick(q_t, option_tm1)
    switching = q_t.amax(dim=-1)
    return r_t + discount_t * ((1.0 - beta_t) * continuing + beta_t * switching)


def critic_loss(q_tm1: torch.Tensor, option_tm1: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """``ℓ_Q = ½ · mean_b (Q(s_b, ω_b) − g_b)²`` over the last axis (the minibatch).

    ``q_tm1 (..., B, n_options)`` online option values at ``s``, ``option_tm1 (..., B)``,
    ``target (..., B)`` (detached here). Returns ``(...)``: one loss per agent.
    """
    td = _pick(q_tm1, option_tm1) - target.detach()
    return 0.5 * (td * td).mean(dim=-1)


def option_state_value(q: torch.Tensor, kind: str = "max", epsilon: torch.Tensor | float = 0.0) -> torch.Tensor:
    """``V_Ω(s)`` from ``Q_Ω(s, ·)`` (last axis).

    ``"max"``: ``max_ω Q(s, ω)`` (the authors' code). ``"expected"``: the value under the
    ε-greedy policy over options, ``(1 − ε)·max_ω Q(s, ω) + ε·mean_ω Q(s, ω)`` (Bacon et
    al.'s definition ``Σ_ω π_Ω(ω|s) Q(s, ω)``); ``epsilon`` broadcasts against ``q[..., 0]``.
    """
    best = q.amax(dim=-1)
    if kind == "max":
        return best
    if kind == "expected":
        return (1.0 - epsilon) * best + epsilon * q.mean(dim=-1)
    raise ValueError(f"V_Ω kind must be 'max' or 'expected', got {kind!r}")


def termination_loss(
    beta_tm1: torch.Tensor,
    q_tm1: torch.Tensor,
    option_tm1: torch.Tensor,
    xi: torch.Tensor | float,
    not_terminal: torch.Tensor,
    v_tm1: torch.Tensor | None = None,
) -> torch.Tensor:
    """``ℓ_β = β(s, ω) · (Q(s, ω) − V_Ω(s) + ξ) · (1 − terminated)``.

    Args:
        beta_tm1: ``β(s, ·)`` of the online net, with gradient, ``(..., n_options)``.
        q_tm1: ``Q_Ω(s, ·)``, ``(..., n_options)`` (detached here).
        option_tm1: the running option, ``(...)``.
        xi: the termination regulariser ξ ≥ 0 (a number, or one per agent).
        not_terminal: ``1 − terminated``, ``(...)``.
        v_tm1: ``V_Ω(s)``; default ``max_ω Q(s, ω)``.

    ``s`` is whichever state the caller evaluates at (the authors: the state the action
    was taken in; Bacon et al.: the next state).
    """
    q_tm1 = q_tm1.detach()
    v = q_tm1.amax(dim=-1) if v_tm1 is None else v_tm1.detach()
    advantage = _pick(q_tm1, option_tm1) - v
    return _pick(beta_tm1, option_tm1) * (advantage + xi) * not_terminal


def intra_option_policy_loss(
    logits_tm1: torch.Tensor,
    a_tm1: torch.Tensor,
    advantage: torch.Tensor,
    entropy_reg: torch.Tensor | float,
    temperature: torch.Tensor | float = 1.0,
) -> tuple[torch.Tensor, torch.Tensor]:
    """``ℓ_π = −log π(a|s, ω)·A − η·H(π(·|s, ω))``, ``π = softmax(logits/T)``.

    ``logits_tm1 (..., n_actions)`` of the running option at ``s``, ``a_tm1 (...)`` the
    action taken, ``advantage (...)`` (the authors: ``g − Q(s, ω)``; detached here).
    Returns ``(loss, entropy)``, both ``(...)``.
    """
    log_probs = torch.log_softmax(logits_tm1 / temperature, dim=-1)
    entropy = -(log_probs.exp() * log_probs).sum(dim=-1)
    loss = -_pick(log_probs, a_tm1) * advantage.detach() - entropy_reg * entropy
    return loss, entropy
