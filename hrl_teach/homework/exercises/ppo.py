r"""Exercises of notebook 08 (PPO): generalised advantage estimation and the clipped surrogate, in PyTorch.

==========================  =======================================================================
``gae_advantages``          ``δ_t = r_t + γ(1 − terminated_t) V(s_{t+1}) − V(s_t)``,
                            ``Â_t = δ_t + γλ(1 − done_t) Â_{t+1}`` backwards in time (``Â`` after the last
                            step 0, ``done = terminated ∨ truncated``); returns ``(Â, Â + V)``
``clipped_policy_loss``     ``−mean_t min(ρ_t Â_t, clip(ρ_t, 1 − ε, 1 + ε) Â_t)``, ``ρ = exp(logp − logp_old)``;
                            the loss must carry the gradient with respect to ``logp``
``normalize_advantages``    ``(Â − mean Â) / (std Â + eps)`` over the last axis, sample std (n − 1); a single
                            sample only centred; ``eps`` defaults to 1e-8, as the trainer relies on (optional)
==========================  =======================================================================

The references are the library's own functions (:mod:`hrl_teach.deep.ppo_losses`), which the
trainer calls: every argument is a ``torch.Tensor`` with time (or the minibatch) on the last axis, so
one function serves one agent, ``(T,)``, and K agents at once, ``(K, T)``, with per-agent settings
(γ, λ, ε) as ``(K, 1)`` tensors. The cases include such a batch, because the notebook trains the
library's :class:`~hrl_teach.deep.ppo.PPOTrainer` with the student's functions. Returned tensors are
compared as NumPy arrays (:func:`hrl_teach.homework.core.compare_values` converts them), so a NumPy
result passes the value checks too.

The loss is checked for its gradient as well: ``logp`` comes with ``requires_grad=True`` and the
exercise names it in ``gradients``, so the check compares ``∂(Σ loss)/∂logp`` with the reference's
(:func:`hrl_teach.homework.core.run_with_gradients`). A loss that cannot give it (computed in
NumPy, through ``.item()`` or ``.detach()``) would leave the actor untrained: with the right values
the diagnostic ``no_gradient`` names it, otherwise the check's own no-gradient message does.

The GAE cases are short hand-sized rollouts (5–8 steps, rewards and values rounded to two
decimals) with the three ways a step can end the data for a return: termination mid-rollout and
on the last step (no bootstrap), truncation by the time limit (bootstrap from ``V(final obs)``,
which differs from the next stored observation's value), both at once (termination wins), the end
of the rollout; and λ = 0 (one-step TD), λ = 1 (Monte-Carlo), a single step, float32 as the
trainer stores it. The loss cases have ratios inside and outside ``[1 − ε, 1 + ε]`` for advantages
of both signs, ratio exactly 1, all-zero advantages, ε = 0.1 and 0.3, and a batch of 2 agents.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import torch

from hrl_teach.deep import ppo_losses as _losses
from hrl_teach.homework.core import Case, Diagnostic, Exercise, make_checker, register

__all__ = [
    "CLIPPED_POLICY_LOSS",
    "GAE_ADVANTAGES",
    "NORMALIZE_ADVANTAGES",
    "check_clipped_policy_loss",
    "check_gae_advantages",
    "check_normalize_advantages",
]

_NOTEBOOK = "notebooks/08_ppo.ipynb"
_F64 = torch.float64


def _t(x: Any, dtype: torch.dtype = _F64) -> torch.Tensor:
    return torch.as_tensor(np.asarray(x), dtype=dtype)


def _flags(n: int, *where: int) -> torch.Tensor:
    out = torch.zeros(n, dtype=torch.bool)
    for t in where:
        out[t] = True
    return out


# =========================================================================== GAE
_GAE_KEYS = ("rewards", "values", "next_values", "terminated", "truncated", "gamma", "lam")


def _rollout(rng: np.random.Generator, n: int, ends: dict[int, str]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rewards, V(s_t) and V(s_{t+1}) of an ``n``-step rollout as the trainer builds them.

    ``ends`` maps a step to ``"terminated"``, ``"truncated"`` or ``"both"``. Within an episode
    ``next_values[t] = values[t + 1]``; after a truncation ``V(final obs)``, a value of its own (not that
    of the next episode's first observation); after a termination the next stored value (ignored by a
    correct GAE), made large so that bootstrapping from it shows; after the last step ``V(s_T)``.
    """
    rewards = np.round(rng.choice([-0.5, -0.5, -0.5, -1.0], size=n) + 0.0, 2)
    values = np.round(rng.uniform(-6.0, -1.0, size=n), 2)
    next_values = np.append(values[1:], np.round(rng.uniform(-6.0, -1.0), 2))
    for t, kind in ends.items():
        if kind in ("terminated", "both"):
            rewards[t] = 10.0  # the goal
            next_values[t] = 8.0 if t == n - 1 else values[t + 1] + 8.0
        else:
            next_values[t] = np.round(rng.uniform(-12.0, -8.0), 2)  # V(final obs): far from the goal
    return rewards, values, next_values


def _gae_cases(rng: np.random.Generator) -> list[Case]:
    cases = []

    def add(n, ends, gamma, lam, label, *tags, dtype=_F64) -> None:
        rewards, values, next_values = _rollout(rng, n, ends)
        terminated = _flags(n, *(t for t, k in ends.items() if k in ("terminated", "both")))
        truncated = _flags(n, *(t for t, k in ends.items() if k in ("truncated", "both")))
        args = (_t(rewards, dtype), _t(values, dtype), _t(next_values, dtype), terminated, truncated, gamma, lam)
        cases.append(Case(dict(zip(_GAE_KEYS, args, strict=True)), label, frozenset(tags)))

    add(6, {}, 0.99, 0.95, "nothing ends: bootstrap from V(s_T) after the last step", "no end")
    add(7, {3: "terminated"}, 0.99, 0.95, "the goal at step 3, a new episode from step 4", "terminated")
    add(7, {2: "truncated"}, 0.9, 0.95, "the time limit at step 2: bootstrap from V(final obs)", "truncated")
    add(8, {1: "terminated", 5: "truncated"}, 0.99, 0.9, "a termination and a truncation", "terminated", "truncated")
    add(6, {5: "terminated"}, 0.99, 0.95, "the goal on the last step of the rollout", "terminated")
    add(6, {3: "both"}, 0.99, 0.95, "goal and time limit on the same step: terminated wins", "terminated and truncated")
    add(6, {2: "truncated"}, 0.99, 0.0, "λ = 0: Â_t = δ_t, one-step TD", "λ = 0", "truncated")
    add(7, {4: "terminated"}, 0.95, 1.0, "λ = 1: Monte-Carlo returns minus V", "λ = 1", "terminated")
    add(1, {}, 0.99, 0.95, "a single step", "single step")
    add(6, {2: "terminated", 4: "truncated"}, 0.99, 0.95, "float32, as the trainer stores it", dtype=torch.float32)

    # Two agents at once, (K, T) = (2, 6), per-agent γ and λ as (K, 1) tensors, as the trainer calls it.
    r0, v0, n0 = _rollout(rng, 6, {2: "terminated"})
    r1, v1, n1 = _rollout(rng, 6, {3: "truncated"})
    batch = (
        _t(np.stack([r0, r1])),
        _t(np.stack([v0, v1])),
        _t(np.stack([n0, n1])),
        torch.stack([_flags(6, 2), _flags(6)]),
        torch.stack([_flags(6), _flags(6, 3)]),
        torch.tensor([[0.99], [0.9]], dtype=_F64),
        torch.tensor([[0.95], [0.8]], dtype=_F64),
    )
    cases.append(
        Case(
            dict(zip(_GAE_KEYS, batch, strict=True)),
            "2 agents, (K, T) = (2, 6): one terminates, one is truncated; γ and λ (K, 1) tensors",
            frozenset({"batched", "terminated", "truncated"}),
        )
    )
    return cases


def _gae_variant(
    *, bootstrap: str = "not_terminated", cut: str = "done", decay: str = "gamma_lambda",
    direction: str = "backward", returns: str = "plus_values", next_from: str = "next_values",
) -> Callable[..., Any]:  # fmt: skip
    """GAE with one thing changed (see the diagnostics' names)."""

    def variant(rewards, values, next_values, terminated, truncated, gamma, lam):
        dtype = rewards.dtype
        gamma, lam = torch.as_tensor(gamma, dtype=dtype), torch.as_tensor(lam, dtype=dtype)
        done = terminated | truncated
        if next_from == "values":  # V(s_{t+1}) read from the next stored observation, V(s_T) at the end
            next_values = torch.cat([values[..., 1:], next_values[..., -1:]], dim=-1)
        keep = {"not_terminated": ~terminated, "not_done": ~done, "always": torch.ones_like(done)}[bootstrap]
        deltas = rewards + gamma * keep.to(dtype) * next_values - values
        go_on = {"done": ~done, "terminated": ~terminated, "never": torch.ones_like(done), "nothing": done & ~done}
        factor = {"gamma_lambda": gamma * lam, "gamma": gamma, "lambda": lam}[decay]
        trace = factor * go_on[cut].to(dtype)
        advantages = torch.zeros_like(rewards)
        running = torch.zeros_like(rewards[..., 0])
        steps = range(rewards.shape[-1])
        for t in reversed(steps) if direction == "backward" else steps:
            running = deltas[..., t] + trace[..., t] * running
            advantages[..., t] = running
        return advantages, advantages + values if returns == "plus_values" else advantages

    return variant


_GAE_MISTAKES = [
    Diagnostic(
        "no_reset_at_episode_end",
        _gae_variant(cut="never"),
        "Did not reset the trace at episode ends. Your Â_t adds γλ Â_{t+1} even when step t ended its episode, so "
        "the next episode's advantages leak into this one. Multiply the trace by (1 − done_t), "
        "done = terminated ∨ truncated: Â_t = δ_t + γλ (1 − done_t) Â_{t+1}.",
    ),
    Diagnostic(
        "trace_through_truncation",
        _gae_variant(cut="terminated"),
        "Cut the trace at termination only, not at truncation. After a truncated step the next stored step "
        "belongs to a new episode, so Â_{t+1} is not this episode's: Â_t = δ_t + γλ (1 − done_t) Â_{t+1} "
        "with done = terminated ∨ truncated. (The future of the truncated state is in δ_t, through V(final obs).)",
    ),
    Diagnostic(
        "bootstrapped_terminal",
        _gae_variant(bootstrap="always"),
        "Bootstrapped through a termination. When the episode really ended (terminated, the goal) nothing "
        "follows and the value after it is 0: δ_t = r_t + γ (1 − terminated_t) V(s_{t+1}) − V(s_t). "
        "next_values at such a step is whatever came next (the new episode's first state); ignore it.",
    ),
    Diagnostic(
        "truncation_as_termination",
        _gae_variant(bootstrap="not_done"),
        "Treated truncation as termination. The time limit cut the episode, but the state still had a future, "
        "worth V(final obs), which next_values holds at that step: bootstrap from it, "
        "δ_t = r_t + γ (1 − terminated_t) V(s_{t+1}) − V(s_t). Only terminated sets the value after a step to 0.",
    ),
    Diagnostic(
        "next_state_from_values",
        _gae_variant(next_from="values"),
        "Took V(s_{t+1}) from values[t + 1], not next_values[t]. After a truncation values[t + 1] is the "
        "next episode's first state; the truncated state's future is V(final obs), which is next_values[t]. "
        "Use next_values at every step.",
    ),
    Diagnostic(
        "no_lambda",
        _gae_variant(decay="gamma"),
        "Forgot λ in the trace. You compute Â_t = δ_t + γ (1 − done_t) Â_{t+1}, which is GAE with λ = 1 "
        "(Monte-Carlo returns minus V) whatever lam is; the trace decays by γλ: "
        "Â_t = δ_t + γλ (1 − done_t) Â_{t+1}.",
    ),
    Diagnostic(
        "no_gamma_in_trace",
        _gae_variant(decay="lambda"),
        "Forgot γ in the trace. Â_t = Σ_l (γλ)^l δ_{t+l}: each step further away is discounted by γ as well as "
        "weighted by λ, so the recursion is Â_t = δ_t + γλ (1 − done_t) Â_{t+1}, not δ_t + λ (1 − done_t) Â_{t+1}.",
    ),
    Diagnostic(
        "td_error_only",
        _gae_variant(cut="nothing"),
        "Returned the TD errors δ_t, not GAE. Â_t = δ_t + γλ (1 − done_t) Â_{t+1} adds the discounted "
        "advantages of the later steps of the episode; δ_t alone is the case λ = 0.",
    ),
    Diagnostic(
        "forward_recursion",
        _gae_variant(direction="forward"),
        "Ran the recursion forwards in time. Â_t depends on Â_{t+1}, the future, so compute it from the last step "
        "back to the first: for t = T − 1, …, 0, Â_t = δ_t + γλ (1 − done_t) Â_{t+1}, with Â_T = 0.",
    ),
    Diagnostic(
        "returns_without_values",
        _gae_variant(returns="advantages"),
        "Returned Â as the returns. The critic's target is R_t = Â_t + V(s_t): the advantage is how much better "
        "than V(s_t) things went, so add V(s_t) back.",
    ),
]


# =========================================================================== clipped surrogate
_LOSS_KEYS = ("logp", "logp_old", "advantages", "clip_range")
_NO_GRADIENT_MESSAGE = (
    "Returned a loss without a gradient. The optimiser needs ∂loss/∂logp, and .item(), float(), .numpy() or "
    ".detach() cut the graph: your values are right, but the actor would never learn from them. Compute with "
    "torch operations on logp (torch.exp, torch.clamp, torch.minimum, .mean(-1)) and return the tensor."
)


def _loss_cases(rng: np.random.Generator) -> list[Case]:
    cases = []

    def add(ratio, advantages, clip, label, *tags) -> None:
        logp_old = _t(np.round(np.log(rng.uniform(0.05, 0.6, size=np.shape(ratio))), 3))
        logp = (logp_old + torch.log(_t(ratio))).requires_grad_(True)
        args = (logp, logp_old, _t(advantages), clip)
        cases.append(Case(dict(zip(_LOSS_KEYS, args, strict=True)), label, frozenset(tags)))

    def advantages(n: int, sign: float | None = None) -> np.ndarray:
        a = np.round(rng.normal(size=n), 2)
        return a if sign is None else sign * (np.abs(a) + 0.1)

    def mixed_ratios(n: int) -> np.ndarray:
        """Ratios inside, below and above [0.8, 1.2], in random order."""
        r = np.concatenate([rng.uniform(0.85, 1.15, n - n // 2), rng.choice([0.5, 0.7, 1.3, 1.6], n // 2)])
        return rng.permutation(np.round(r, 3))

    add(mixed_ratios(8), advantages(8), 0.2, "8 samples, ratios in and out of [0.8, 1.2], ε = 0.2")
    add(mixed_ratios(6), advantages(6, +1.0), 0.2, "every Â > 0: ratios above 1 + ε are capped", "Â > 0")
    add(mixed_ratios(6), advantages(6, -1.0), 0.2, "every Â < 0: ratios below 1 − ε are capped", "Â < 0")
    add(np.ones(5), advantages(5), 0.2, "ratio exactly 1 (the first epoch's first step): loss = −mean Â", "ratio 1")
    add(mixed_ratios(6), np.zeros(6), 0.2, "all advantages 0: loss 0", "zero advantages")
    add(np.array([0.75, 0.85, 1.1, 1.25, 1.35, 0.95]), advantages(6), 0.1, "ε = 0.1")
    add(np.array([0.5, 0.65, 0.9, 1.2, 1.4, 1.8]), advantages(6), 0.3, "ε = 0.3, ratios far out")
    add(np.array([1.5, 0.6, 1.5, 0.6]), np.array([1.0, -1.0, -1.0, 1.0]), 0.2, "the four corners: ρ ≷ 1 ± ε, Â ≷ 0")
    ratio = np.stack([mixed_ratios(6), mixed_ratios(6)])
    logp_old = _t(np.round(np.log(rng.uniform(0.05, 0.6, size=ratio.shape)), 3))
    batch = (
        (logp_old + torch.log(_t(ratio))).requires_grad_(True),
        logp_old,
        _t(np.stack([advantages(6), advantages(6)])),
        torch.tensor([[0.2], [0.1]], dtype=_F64),
    )
    cases.append(
        Case(
            dict(zip(_LOSS_KEYS, batch, strict=True)),
            "2 agents, (K, B) = (2, 6), ε a (K, 1) tensor: one loss per agent, shape (2,)",
            frozenset({"batched"}),
        )
    )
    return cases


def _loss_variant(
    *, ratio: str = "exp", clip: str = "ratio", combine: str = "min", reduce: str = "mean", sign: float = -1.0,
) -> Callable[..., Any]:  # fmt: skip
    """The clipped loss with one thing changed (see the diagnostics' names)."""

    def variant(logp, logp_old, advantages, clip_range):
        log_ratio = logp - logp_old
        rho = {"exp": torch.exp(log_ratio), "log": log_ratio, "inverted": torch.exp(-log_ratio)}[ratio]
        unclipped = rho * advantages
        if clip == "ratio":
            clipped = torch.clamp(rho, 1.0 - clip_range, 1.0 + clip_range) * advantages
        elif clip == "log_ratio":
            clipped = torch.exp(torch.clamp(log_ratio, -clip_range, clip_range)) * advantages
        else:  # "advantage"
            clipped = rho * torch.clamp(advantages, 1.0 - clip_range, 1.0 + clip_range)
        objective = {
            "min": torch.minimum(unclipped, clipped),
            "max": torch.maximum(unclipped, clipped),
            "unclipped": unclipped,
            "clipped": clipped,
        }[combine]
        out = {
            "mean": lambda x: x.mean(-1),
            "sum": lambda x: x.sum(-1),
            "none": lambda x: x,
            "all": lambda x: x.mean(),
            "detached": lambda x: x.mean(-1).detach(),
        }[reduce](objective)
        return sign * out

    return variant


_LOSS_MISTAKES = [
    Diagnostic("no_gradient", _loss_variant(reduce="detached"), _NO_GRADIENT_MESSAGE),
    Diagnostic(
        "max_instead_of_min",
        _loss_variant(combine="max"),
        "Took the max of the two terms instead of the min. PPO's objective is the pessimistic bound "
        "min(ρÂ, clip(ρ, 1 − ε, 1 + ε)Â): it never credits the policy for moving further than the clip allows. "
        "The max does the opposite and removes the clipping where it matters.",
    ),
    Diagnostic(
        "wrong_sign",
        _loss_variant(sign=1.0),
        "Returned the objective, not the loss. PPO maximises mean min(ρÂ, clip(ρ)Â); the optimiser minimises, so "
        "the loss is its negative: −mean min(ρÂ, clip(ρ, 1 − ε, 1 + ε)Â).",
    ),
    Diagnostic(
        "clipped_advantage",
        _loss_variant(clip="advantage"),
        "Clipped the advantage instead of the ratio. The clip keeps the probability ratio ρ = π/π_old in "
        "[1 − ε, 1 + ε]: clip(ρ, 1 − ε, 1 + ε)·Â, not ρ·clip(Â, 1 − ε, 1 + ε).",
    ),
    Diagnostic(
        "clipped_log_ratio",
        _loss_variant(clip="log_ratio"),
        "Clipped the log-ratio instead of the ratio. exp(clip(logp − logp_old, −ε, ε)) keeps ρ in "
        "[e^−ε, e^ε] = [0.82, 1.22] for ε = 0.2, not in [1 − ε, 1 + ε] = [0.8, 1.2]: "
        "clip ρ = exp(logp − logp_old) itself.",
    ),
    Diagnostic(
        "no_clip",
        _loss_variant(combine="unclipped"),
        "Left out the clipped term. −mean ρÂ is the plain importance-sampled surrogate, which lets one update "
        "move the policy arbitrarily far; PPO takes min(ρÂ, clip(ρ, 1 − ε, 1 + ε)Â).",
    ),
    Diagnostic(
        "clipped_term_only",
        _loss_variant(combine="clipped"),
        "Used the clipped term alone. Without the min, a ratio outside [1 − ε, 1 + ε] is credited even where the "
        "change made things worse (Â < 0 and ρ > 1 + ε, or Â > 0 and ρ < 1 − ε); "
        "take min(ρÂ, clip(ρ, 1 − ε, 1 + ε)Â).",
    ),
    Diagnostic(
        "ratio_without_exp",
        _loss_variant(ratio="log"),
        "Used logp − logp_old as the ratio. logp are log-probabilities, so the ratio π/π_old is "
        "exp(logp − logp_old); the difference itself is the log-ratio (0, not 1, when nothing changed).",
    ),
    Diagnostic(
        "inverted_ratio",
        _loss_variant(ratio="inverted"),
        "Inverted the ratio. ρ = π_θ(a|s)/π_old(a|s) = exp(logp − logp_old): the new policy over the one that "
        "collected the data, not exp(logp_old − logp).",
    ),
    Diagnostic(
        "no_mean",
        _loss_variant(reduce="none"),
        "Returned one loss per sample. The loss is the mean over the minibatch (the last axis): "
        "−min(ρÂ, clip(ρ)Â).mean(-1), a single number for one agent, one per agent for (K, B).",
    ),
    Diagnostic(
        "sum_instead_of_mean",
        _loss_variant(reduce="sum"),
        "Summed over the minibatch instead of averaging. The loss is the mean over the last axis; a sum makes the "
        "step size grow with the batch size.",
    ),
    Diagnostic(
        "mean_over_agents",
        _loss_variant(reduce="all"),
        "Averaged over every axis, agents included. The minibatch is the last axis; with (K, B) inputs return one "
        "loss per agent, shape (K,): .mean(-1), not .mean().",
    ),
]


# =========================================================================== normalisation (optional)
_NORM_KEYS = ("advantages", "eps")


def _norm_cases(rng: np.random.Generator) -> list[Case]:
    cases = []

    def add(advantages, eps, label, *tags) -> None:
        cases.append(Case(dict(zip(_NORM_KEYS, (_t(advantages), eps), strict=True)), label, frozenset(tags)))

    add(np.round(rng.normal(0.5, 2.0, size=8), 2), 1e-8, "8 advantages, eps = 1e-8")
    add(np.round(rng.normal(-3.0, 0.5, size=5), 2), 1e-8, "5 advantages, all negative")
    add(np.round(rng.normal(0.0, 1.0, size=4), 2), 0.5, "eps = 0.5 (large, so that where it goes shows)", "large eps")
    add(np.array([0.7, -1.3]), 1e-8, "two samples")
    add(np.array([1.25]), 1e-8, "a single sample: its std is undefined, only the mean is removed", "single sample")
    add(np.full(4, 2.0), 1e-8, "all equal: std 0, the result 0 (eps avoids 0/0)", "constant")
    batch = np.stack([np.round(rng.normal(1.0, 2.0, size=6), 2), np.round(rng.normal(-5.0, 0.3, size=6), 2)])
    add(batch, 1e-8, "2 agents, (K, B) = (2, 6): each agent's minibatch normalised on its own", "batched")
    advantages = _t(np.round(rng.normal(0.0, 3.0, size=6), 2))
    cases.append(
        Case(
            {"advantages": advantages},
            "called without eps, as the trainer calls it: normalize_advantages(advantages), eps = 1e-8 by default",
            frozenset({"default eps"}),
        )
    )
    return cases


def _norm_variant(*, centre: bool = True, scale: str = "std", ddof: int = 1, axes: str = "last") -> Any:
    def variant(advantages, eps=1e-8):
        dims = {"last": (-1,), "all": tuple(range(advantages.dim()))}[axes]
        mean = advantages.mean(dim=dims, keepdim=True)
        x = advantages - mean if centre else advantages
        if scale == "none":
            return x
        if advantages.shape[-1] < 2 and scale != "nan":
            return x
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # std of a single sample: NaN, with a warning
            var = advantages.var(dim=dims, keepdim=True, correction=ddof)
        denominator = {
            "std": var.sqrt() + eps,
            "nan": var.sqrt() + eps,
            "var": var + eps,
            "eps_inside": torch.sqrt(var + eps),
            "no_eps": var.sqrt(),
        }[scale]
        return x / denominator

    return variant


_NORM_MISTAKES = [
    Diagnostic(
        "population_std",
        _norm_variant(ddof=0),
        "Used the population std (n), not the sample std (n − 1). The library, like Stable-Baselines3, "
        "divides by torch's default advantages.std(-1), which uses n − 1; np.std and torch.std(correction=0) "
        "use n.",
    ),
    Diagnostic(
        "not_centred",
        _norm_variant(centre=False),
        "Did not subtract the mean. Normalising is (Â − mean Â) / (std Â + eps): about half the advantages of a "
        "minibatch become negative, whatever their common offset.",
    ),
    Diagnostic(
        "not_scaled",
        _norm_variant(scale="none"),
        "Only subtracted the mean. Divide by the standard deviation too, (Â − mean Â) / (std Â + eps), so that the "
        "step size does not depend on the scale of the rewards.",
    ),
    Diagnostic(
        "divided_by_variance",
        _norm_variant(scale="var"),
        "Divided by the variance instead of the standard deviation. (Â − mean Â) / (std Â + eps), with "
        "std = sqrt(var).",
    ),
    Diagnostic(
        "eps_inside_sqrt",
        _norm_variant(scale="eps_inside"),
        "Put eps inside the square root. The library (like Stable-Baselines3) adds eps to the standard deviation: "
        "(Â − mean Â) / (std Â + eps), not / sqrt(var Â + eps).",
    ),
    Diagnostic(
        "no_eps",
        _norm_variant(scale="no_eps"),
        "Left out eps. (Â − mean Â) / (std Â + eps): eps keeps a minibatch of equal advantages (std 0) from "
        "giving 0/0, and it is an argument, so use the value passed in.",
    ),
    Diagnostic(
        "over_all_agents",
        _norm_variant(axes="all"),
        "Normalised over every axis, agents included. Each agent's minibatch is normalised on its own, over the "
        "last axis: mean(-1, keepdim=True) and std(-1, keepdim=True).",
    ),
    Diagnostic(
        "single_sample_nan",
        _norm_variant(scale="nan"),
        "Returned NaN for a single sample. The sample std of one number is undefined (torch gives NaN); with fewer "
        "than 2 samples only subtract the mean, as the library does.",
    ),
]


# =========================================================================== the registry
GAE_ADVANTAGES = register(
    Exercise(
        name="gae_advantages",
        signature="gae_advantages(rewards, values, next_values, terminated, truncated, gamma, lam) "
        "-> (advantages, returns)",
        summary="δ_t = r_t + γ(1 − terminated_t)V(s_{t+1}) − V(s_t), Â_t = δ_t + γλ(1 − done_t)Â_{t+1} backwards, "
        "done = terminated ∨ truncated; return (Â, Â + V), time on the last axis",
        reference=_losses.gae_advantages,
        make_cases=_gae_cases,
        diagnostics=_GAE_MISTAKES,
        returns="(advantages, returns)",
        rtol=1e-5,
        atol=1e-6,
        tag_hints={
            "terminated": "After a termination nothing follows: no bootstrap (δ_t = r_t − V(s_t)) and the trace "
            "stops (Â_t = δ_t).",
            "truncated": "After a truncation bootstrap from next_values[t] = V(final obs), but stop the trace: "
            "the next stored step is a new episode.",
            "terminated and truncated": "A step that is both terminated and truncated ended at the goal: "
            "terminated decides, so no bootstrap.",
            "batched": "Time is the last axis: index with [..., t], and let γ and λ broadcast (they are (K, 1) "
            "tensors here).",
            "single step": "With one step, Â_0 = δ_0 = r_0 + γ V(s_1) − V(s_0).",
            "λ = 0": "With λ = 0, Â_t = δ_t.",
        },
        notebook=_NOTEBOOK,
    )
)

CLIPPED_POLICY_LOSS = register(
    Exercise(
        name="clipped_policy_loss",
        signature="clipped_policy_loss(logp, logp_old, advantages, clip_range) -> loss",
        summary="−mean min(ρÂ, clip(ρ, 1 − ε, 1 + ε)Â) over the last axis, ρ = exp(logp − logp_old), "
        "differentiable in logp",
        reference=_losses.clipped_policy_loss,
        make_cases=_loss_cases,
        diagnostics=_LOSS_MISTAKES,
        returns="the loss",
        gradients=("logp",),
        tag_hints={
            "Â > 0": "For Â > 0 the min caps the objective at (1 + ε)Â once ρ > 1 + ε.",
            "Â < 0": "For Â < 0 the min caps the objective at (1 − ε)Â once ρ < 1 − ε.",
            "batched": "The minibatch is the last axis: .mean(-1), and let ε broadcast (a (K, 1) tensor here).",
            "ratio 1": "With ρ = 1 clipping changes nothing: the loss is −mean Â.",
        },
        notebook=_NOTEBOOK,
    )
)

NORMALIZE_ADVANTAGES = register(
    Exercise(
        name="normalize_advantages",
        signature="normalize_advantages(advantages, eps=1e-8) -> normalised",
        summary="(Â − mean Â) / (std Â + eps) over the last axis, sample std (n − 1); a single sample only centred",
        reference=_losses.normalize_advantages,
        make_cases=_norm_cases,
        diagnostics=_NORM_MISTAKES,
        returns="the normalised advantages",
        tag_hints={
            "single sample": "With one sample the std is undefined: only subtract the mean.",
            "batched": "Normalise each agent's row on its own: mean(-1, keepdim=True), std(-1, keepdim=True).",
            "large eps": "eps is added to the standard deviation: / (std + eps).",
            "default eps": "The trainer calls normalize_advantages(advantages): give eps the default 1e-8.",
        },
        notebook=_NOTEBOOK,
    )
)

check_gae_advantages = make_checker(GAE_ADVANTAGES)
check_clipped_policy_loss = make_checker(CLIPPED_POLICY_LOSS)
check_normalize_advantages = make_checker(NORMALIZE_ADVANTAGES)
