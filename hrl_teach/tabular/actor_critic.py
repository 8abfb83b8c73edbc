r"""Primitive actor-critic with a Boltzmann policy (AC-PG, the baseline of Bacon et al. 2017).

Background
----------
AC-PG is Option-Critic with a single option that never terminates (β ≡ 0): the option's
policy is the agent's policy over primitive actions, ``π(a|s) ∝ exp(θ[s,a]/τ)``, and the
critic learns ``Q(s,a)``. With β ≡ 0 the value upon arrival is the option's own value,
``U(s′) = Q_Ω(s′) = Σ_a′ π(a′|s′) Q(s′,a′)`` (expected SARSA), so the updates are those of
:mod:`hrl_teach.tabular.option_critic` with ω fixed:

* critic: ``δ = r + γ_t Σ_a′ π(a′|s′) Q(s′,a′) − Q(s,a)``, ``Q(s,a) += α_Q δ``
* actor (policy-gradient theorem, Sutton et al. 2000):
  ``θ[s,·] += α_θ (1[a = ·] − π(·|s)) / τ · (Q(s,a) − b)``, with ``b = 0`` or ``b = V(s) = Σ_a π(a|s) Q(s,a)``.

Bacon et al.: "We also implemented primitive actor-critic (denoted AC-PG) using a
Boltzmann policy"; temperature 0.001 for all Boltzmann policies (their text), learning
rates as for Option-Critic (our choice: the paper gives none for AC-PG).

The loop below draws exactly the random numbers of ``run_option_critic_episodes`` with one
option whose termination logit is −∞, so the two give identical results (a test checks it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from hrl_teach.envs.grid import GridMaze
from hrl_teach.tabular.model import GridModel, grid_model, njit_loop, sample_start, sample_step
from hrl_teach.tabular.option_critic import (
    critic_update,
    intra_option_policy_update,
    option_value,
    sample_from_probs,
)

__all__ = ["ActorCriticResult", "actor_critic", "run_actor_critic_episodes"]


@njit_loop
def run_actor_critic_episodes(
    model, theta, pi, q, v, n_episodes, lr_critic, lr_actor, gamma, temperature, baseline, rng, steps, returns
):
    """Run ``n_episodes`` of AC-PG, updating ``theta``, ``pi`` (= softmax(θ/τ)), ``q`` and ``v`` in place.

    Arrays are shaped as Option-Critic's with one option: ``theta``, ``pi``, ``q`` ``(S, 1, A)``
    and ``v`` ``(S, 1)`` holding ``V(s) = Σ_a π(a|s) Q(s,a)``. jit-compiled by Numba.
    """
    for e in range(n_episodes):
        s = sample_start(model, rng)
        a = sample_from_probs(pi[s, 0], rng)
        total = 0.0
        t = 0
        while True:
            s_next, r, terminated, truncated = sample_step(model, s, a, t, rng)
            t += 1
            total += r
            discount = 0.0 if terminated else gamma
            # critic: expected-SARSA target Σ_a′ π(a′|s′) Q(s′,a′)
            critic_update(q, s, 0, a, r, discount, v[s_next, 0], lr_critic)
            v[s, 0] = option_value(pi[s, 0], q[s, 0])
            # actor: policy gradient at (s, a)
            signal = q[s, 0, a] - (v[s, 0] if baseline else 0.0)
            intra_option_policy_update(theta[s, 0], pi[s, 0], a, signal, lr_actor, temperature)
            v[s, 0] = option_value(pi[s, 0], q[s, 0])
            if terminated or truncated:
                break
            s = s_next
            a = sample_from_probs(pi[s, 0], rng)
        steps[e] = t
        returns[e] = total


@dataclass
class ActorCriticResult:
    """What :func:`actor_critic` returns."""

    theta: np.ndarray
    """``(S, 1, A)`` policy preferences."""
    pi: np.ndarray
    """``(S, 1, A)`` the policy softmax(θ/τ)."""
    q: np.ndarray
    """``(S, 1, A)`` critic Q(s, a)."""
    v: np.ndarray
    """``(S, 1)`` V(s) = Σ_a π(a|s) Q(s,a)."""
    steps: np.ndarray
    """Length of each episode."""
    returns: np.ndarray
    """Undiscounted return of each episode."""


def init_actor_critic(n_states: int, n_actions: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(theta, pi, q, v)``, all weights zero (π uniform)."""
    return (
        np.zeros((n_states, 1, n_actions)),
        np.full((n_states, 1, n_actions), 1.0 / n_actions),
        np.zeros((n_states, 1, n_actions)),
        np.zeros((n_states, 1)),
    )


def actor_critic(
    env_or_model: GridMaze | GridModel,
    n_episodes: int,
    *,
    lr_critic: float = 0.5,
    lr_actor: float = 0.25,
    gamma: float = 0.99,
    temperature: float = 1e-3,
    baseline: bool = False,
    intra_gradient: str = "exact",
    seed: int | np.random.Generator | None = 0,
    tables: tuple[np.ndarray, ...] | None = None,
) -> ActorCriticResult:
    """AC-PG for ``n_episodes`` episodes (module docstring); defaults as Option-Critic's paper preset.

    ``intra_gradient="code"`` drops the 1/τ of the gradient (step ``lr_actor·τ``), as Bacon
    et al.'s code does for its intra-option policies. ``tables`` = ``(theta, pi, q, v)``
    continues from earlier tables (changed in place).
    """
    for name, value in (("lr_critic", lr_critic), ("lr_actor", lr_actor)):
        if not value >= 0:
            raise ValueError(f"{name} must be ≥ 0, got {value!r}")
    if not (0.0 <= gamma <= 1.0):
        raise ValueError(f"gamma must be in [0, 1], got {gamma!r}")
    if not temperature > 0:
        raise ValueError(f"temperature must be positive, got {temperature!r}")
    if intra_gradient not in ("exact", "code"):
        raise ValueError(f"intra_gradient must be 'exact' or 'code', got {intra_gradient!r}")
    if int(n_episodes) != n_episodes or n_episodes < 0:
        raise ValueError(f"n_episodes must be a non-negative integer, got {n_episodes!r}")
    model = env_or_model if isinstance(env_or_model, GridModel) else grid_model(env_or_model)
    n_states, n_actions = model.direction_cdf.shape[:2]
    theta, pi, q, v = init_actor_critic(n_states, n_actions) if tables is None else tables
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    steps = np.zeros(int(n_episodes), dtype=np.int64)
    returns = np.zeros(int(n_episodes))
    step = lr_actor * (temperature if intra_gradient == "code" else 1.0)
    run_actor_critic_episodes(
        model,
        theta,
        pi,
        q,
        v,
        int(n_episodes),
        float(lr_critic),
        float(step),
        float(gamma),
        float(temperature),
        bool(baseline),
        rng,
        steps,
        returns,
    )
    return ActorCriticResult(theta, pi, q, v, steps, returns)


def _kwargs_from_oc(config: Any) -> dict[str, Any]:
    """AC-PG settings matching an :class:`~hrl_teach.tabular.option_critic.OptionCriticConfig`."""
    return {
        "lr_critic": config.lr_critic,
        "lr_actor": config.lr_intra,
        "gamma": config.gamma,
        "temperature": config.temperature,
        "baseline": config.baseline,
        "intra_gradient": config.intra_gradient,
    }
