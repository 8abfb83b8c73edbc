"""PPO's update rules as small pure functions: GAE, the clipped surrogate, the value loss, the entropy.

Every function works on the last axis (time for :func:`gae_advantages`, the minibatch for
the losses), so the same code serves one agent, ``(T,)`` or ``(B,)``, and K agents at
once, ``(K, T)`` or ``(K, B)``; a loss then returns one number per agent, ``(K,)``.
Per-agent settings (γ, λ, the clip range) broadcast: pass a float or a ``(K, 1)`` tensor.

Key equations (Schulman et al. 2016, "High-dimensional continuous control using
generalized advantage estimation"; Schulman et al. 2017, "Proximal policy optimization
algorithms"):

    δ_t = r_t + γ·(1 − terminated_t)·V(s_{t+1}) − V(s_t)
    Â_t = δ_t + γλ·(1 − done_t)·Â_{t+1},     done_t = terminated_t ∨ truncated_t
    R_t = Â_t + V(s_t)                       (the critic's regression target)

    ρ_t(θ) = π_θ(a_t | s_t) / π_θ_old(a_t | s_t)
    L^CLIP(θ) = −mean_t min(ρ_t·Â_t, clip(ρ_t, 1 − ε, 1 + ε)·Â_t)
    L^V(φ)    = mean_t (V_φ(s_t) − R_t)²
    H(π)      = mean_t −Σ_a π(a | s_t) log π(a | s_t)

The three ways a step can end the data for a return, named apart:

* **terminated** — the episode really ended (the goal): the value after it is 0, no bootstrap;
* **truncated** — the time limit cut the episode: the state still had a future, so
  ``V(s_{t+1})`` of the *final* observation is bootstrapped; the recursion is cut only
  because the next stored step belongs to a new episode;
* the **end of the rollout** — nothing ended: ``V(s_T)`` of the next observation is
  bootstrapped and ``Â_T = 0``.

Treating truncation as termination (a common bug, and what the authors' code did, docs/paper_setup.md §4)
tells the critic that the state at step 1000 is worth nothing more than its last reward.

The authors' PPO (docs/paper_setup.md §10) computed a different, *leaky* GAE
(:func:`leaky_gae_advantages`): over its memory of concatenated windows, the sum runs on
past episode ends (only the bootstrap is cut there), and the last transition gets 0.
"""

from __future__ import annotations

import torch

__all__ = [
    "approx_kl",
    "categorical_entropy",
    "clip_fraction",
    "clipped_policy_loss",
    "gae_advantages",
    "leaky_gae_advantages",
    "normalize_advantages",
    "value_loss",
]


def gae_advantages(
    rewards: torch.Tensor,
    values: torch.Tensor,
    next_values: torch.Tensor,
    terminated: torch.Tensor,
    truncated: torch.Tensor,
    gamma: float | torch.Tensor,
    lam: float | torch.Tensor,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Generalised advantage estimates ``Â_t`` and returns ``R_t = Â_t + V(s_t)``, time on the last axis.

    Arguments (all ``(..., T)``):
        rewards: ``r_t``, the reward of step t.
        values: ``V(s_t)``, the critic at the observation the action was taken in.
        next_values: ``V(s_{t+1})``, the critic at the observation the step led to: the next
            stored observation within an episode, the *final* observation of a truncated
            episode, the next observation after the last step of the rollout. Ignored
            where ``terminated``.
        terminated: the step ended the episode for good (no bootstrap).
        truncated: the time limit ended the episode (bootstrap from ``next_values``).
        gamma: discount γ; lam: GAE's λ (floats, or tensors broadcasting against ``(..., 1)``).

    ``δ_t = r_t + γ(1 − terminated_t)V(s_{t+1}) − V(s_t)``;
    ``Â_t = δ_t + γλ(1 − done_t)Â_{t+1}`` with ``done_t = terminated_t ∨ truncated_t``;
    ``Â`` after the last step is 0. Computed backwards in time, one step per iteration.
    """
    not_terminated = 1.0 - terminated.to(rewards.dtype)
    not_done = 1.0 - (terminated | truncated).to(rewards.dtype)
    gamma = torch.as_tensor(gamma, dtype=rewards.dtype)
    lam = torch.as_tensor(lam, dtype=rewards.dtype)
    deltas = rewards + gamma * not_terminated * next_values - values
    decay = gamma * lam * not_done  # how much of Â_{t+1} flows back into Â_t
    advantages = torch.zeros_like(rewards)
    running = torch.zeros_like(rewards[..., 0])
    for t in reversed(range(rewards.shape[-1])):
        running = deltas[..., t] + decay[..., t] * running
        advantages[..., t] = running
    return advantages, advantages + values


def leaky_gae_advantages(
    rewards: torch.Tensor,
    values: torch.Tensor,
    dones: torch.Tensor,
    gamma: float | torch.Tensor,
    lam: float | torch.Tensor,
) -> tuple[torch.Tensor, torch.Tensor]:
    """The authors' GAE (docs/paper_setup.md §10): ``Â_t`` and ``R_t = Â_t + V(s_t)``, time on the last axis.

    Arguments (all ``(..., T)``): ``rewards`` r_t, ``values`` V(s_t) as stored, ``dones`` the
    step ended its episode (terminated or time limit); ``gamma``, ``lam`` as in :func:`gae_advantages`.

    ``δ_t = r_t + γ(1 − done_t)V(s_{t+1}) − V(s_t)`` with ``V(s_{t+1})`` the *next stored* value,
    ``Â_t = Σ_{k=t}^{T−2} (γλ)^{k−t} δ_k`` and ``Â_{T−1} = 0``: an episode end cuts the
    bootstrap but not the sum, so the advantages of one episode's last steps include the
    next episode's TD errors. Computed backwards, ``Â_t = δ_t + γλ·Â_{t+1}``.
    """
    not_done = 1.0 - dones.to(rewards.dtype)
    gamma = torch.as_tensor(gamma, dtype=rewards.dtype, device=rewards.device)
    lam = torch.as_tensor(lam, dtype=rewards.dtype, device=rewards.device)
    deltas = rewards[..., :-1] + gamma * not_done[..., :-1] * values[..., 1:] - values[..., :-1]
    decay = (gamma * lam * torch.ones_like(rewards))[..., 0]  # γλ per row (per agent), shape (...)
    advantages = torch.zeros_like(rewards)
    running = torch.zeros_like(rewards[..., 0])
    for t in reversed(range(rewards.shape[-1] - 1)):
        running = deltas[..., t] + decay * running
        advantages[..., t] = running
    return advantages, advantages + values


def normalize_advantages(advantages: torch.Tensor, eps: float = 1e-8) -> torch.Tensor:
    """``(Â − mean Â) / (std Â + eps)`` over the last axis (the minibatch), per agent.

    The standard deviation is the sample one (``n − 1``), as in Stable-Baselines3. With a
    single sample only the mean is removed (its std is undefined).
    """
    centred = advantages - advantages.mean(-1, keepdim=True)
    if advantages.shape[-1] < 2:
        return centred
    return centred / (advantages.std(-1, keepdim=True) + eps)


def clipped_policy_loss(
    logp: torch.Tensor, logp_old: torch.Tensor, advantages: torch.Tensor, clip_range: float | torch.Tensor
) -> torch.Tensor:
    """PPO's clipped surrogate ``−mean min(ρÂ, clip(ρ, 1 − ε, 1 + ε)Â)``, ``ρ = exp(logp − logp_old)``.

    ``logp``: ``log π_θ(a_t | s_t)`` (with gradient); ``logp_old``: the same under the policy
    that collected the rollout; ``advantages``: ``Â_t``; all ``(..., B)``. ``clip_range`` is
    ε (a float or ``(K, 1)``). Returns ``(...)``: the mean over the minibatch, to minimise.
    """
    ratio = torch.exp(logp - logp_old)
    unclipped = ratio * advantages
    clipped = torch.clamp(ratio, 1.0 - clip_range, 1.0 + clip_range) * advantages
    return -torch.minimum(unclipped, clipped).mean(-1)


def value_loss(values: torch.Tensor, returns: torch.Tensor) -> torch.Tensor:
    """Mean squared error ``mean (V(s_t) − R_t)²`` over the last axis (no ½: it lives in ``vf_coef = 0.5``)."""
    return (values - returns).pow(2).mean(-1)


def categorical_entropy(logits: torch.Tensor) -> torch.Tensor:
    """Mean entropy ``mean_t −Σ_a π(a|s_t) log π(a|s_t)`` of categorical policies with logits ``(..., B, A)``."""
    logp = torch.log_softmax(logits, dim=-1).clamp(min=torch.finfo(logits.dtype).min)  # 0·log 0 = 0, not NaN
    return -(logp.exp() * logp).sum(-1).mean(-1)


def approx_kl(logp: torch.Tensor, logp_old: torch.Tensor) -> torch.Tensor:
    """Estimate of KL(π_old ‖ π) over the minibatch: ``mean((ρ − 1) − log ρ)`` (≥ 0; diagnostic only)."""
    log_ratio = logp - logp_old
    return (torch.exp(log_ratio) - 1.0 - log_ratio).mean(-1)


def clip_fraction(logp: torch.Tensor, logp_old: torch.Tensor, clip_range: float | torch.Tensor) -> torch.Tensor:
    """Fraction of the minibatch whose ratio ρ lies outside ``[1 − ε, 1 + ε]`` (diagnostic only)."""
    ratio = torch.exp(logp - logp_old)
    return ((ratio - 1.0).abs() > clip_range).to(logp.dtype).mean(-1)
