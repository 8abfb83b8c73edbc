"""PPO as the paper ran it (docs/paper_setup.md §7): clipped objective, GAE, separate actor and critic, ε-random.

Background
----------
Proximal Policy Optimization (Schulman et al. 2017) alternates two phases: collect a
rollout of ``n_steps`` steps with the current policy, then improve the policy on that
rollout for a few epochs of minibatch gradient steps, with a surrogate objective whose
probability ratio is clipped so that no step moves the policy far from the one that
collected the data. Advantages come from generalised advantage estimation (GAE,
Schulman et al. 2016). The update rules are the pure functions of
:mod:`hrl_teach.deep.ppo_losses`; the networks are in :mod:`hrl_teach.deep.ppo_networks`.

The paper adds one thing to textbook PPO: sampling from the policy alone did not explore
enough, so the robot takes a uniformly random action with probability ε, and ε steps
down 0.9 → 0.8 → 0.5 → 0.2 as episodes get shorter (:class:`EpsilonSchedule`). The
stored log-probability is that of the policy π, not of the ε-mixture μ that acted, so
the ratio π_θ/π_old starts at 1 and clipping works as usual; but the update then treats
the data as if π had produced it. The advantages are those of μ, and π is pushed towards
the actions, random ones included, that did better than expected under μ — a policy
improvement step on μ's values rather than an unbiased policy gradient (no importance
weights π/μ correct for it; with ε = 0.9 most of the data is far from on-policy). This is
the common reading of "PPO with ε-greedy exploration", and it converges on the paper's
mazes (``scripts/check_ppo_learning.py``).

Pseudocode (what :meth:`PPOTrainer.iterate` does, in this order)
-------------------------------------------------------------------
::

    for iteration = 1, 2, … until every agent has stopped (PPOStopping, docs/paper_setup.md §8):
      1. rollout   for t = 0 … n_steps − 1, all K robots at once:
                     with probability ε_k a uniformly random action, else a_t ~ π_k(· | s_t)
                     store s_t, a_t, log π_k(a_t | s_t), r_t, terminated_t, truncated_t
                     at a truncation store V_k(final observation) for the bootstrap
                     at an episode's end record its metrics, update ε_k and the stopping rule
      2. values    V_k(s_t) of the whole rollout in one batched pass, V_k(s_T) to bootstrap from
      3. GAE       Â_t and R_t = Â_t + V(s_t)                 (ppo_losses.gae_advantages)
      4. update    n_epochs passes over each agent's rollout in minibatches of batch_size,
                   each agent shuffling with its own generator:
                     L_k = L^CLIP + vf_coef·L^V − ent_coef·H  (per agent, on its own tensors)
                     backward on Σ_k L_k; clip each agent's gradient norm; one Adam step

Hyperparameters (the :class:`PPOConfig` defaults)
-------------------------------------------------
=====================  ==================  =================================================
setting                value               source and reason
=====================  ==================  =================================================
network                V4, separate        the paper: in → 256 → 512 → 512 → out, ReLU
                       actor and critic    (1,317,897 parameters at 1024 inputs)
Adam step size         3e-4                the paper (docs/paper_setup.md §7)
clip ε, GAE λ, γ       0.2, 0.95, 0.99     the paper
epochs, minibatch      4, 32               the paper
n_steps                2048                SB3's default; about two full-horizon episodes
vf_coef, ent_coef      0.5, 0              SB3's defaults; exploration comes from ε
max_grad_norm          0.5, per agent      SB3's default, applied to each agent's own norm
Adam ε                 1e-5                SB3's value for PPO
advantages             normalised per      SB3's default
                       minibatch
value clipping         none                SB3's default
initial weights        orthogonal, gains   SB3's; a nearly uniform first policy
                       √2 / 0.01 / 1
ε levels               0.9, 0.8, 0.5, 0.2  the authors' scripts (docs/paper_setup.md §7)
ε thresholds           mean of 20          our choice, see :class:`EpsilonSchedule`
                       episodes < 500,
                       200, 100 steps
stopping               20 episodes < 50    docs/paper_setup.md §8 (:class:`PPOStopping`), cap 500,000
=====================  ==================  =================================================

Following SB3 where the paper is silent keeps the benchmark against SB3 a comparison of
implementations, not of settings (``benchmarks/bench_ppo.py``).

The authors' PPO (preset ``fairis``)
------------------------------------
The table above is the preset ``"paper"``. The authors' own PPO script differed from it in
every row below (docs/paper_setup.md §10; the script itself was never committed, so these are
inferred from a later copy). ``ppo_preset("fairis")`` switches all of them; each is also a
field of its own, to switch alone:

=========================  =====================  ===========================================
field                      paper (default)        fairis
=========================  =====================  ===========================================
``n_steps`` (interval)     2048                   5 (an update every 5 steps)
``memory``                 ``"rollout"``          ``"windows"`` (:mod:`hrl_teach.deep.ppo_authors`)
``gae``                    ``"episodic"``         ``"leaky"`` (sums across episode ends)
``normalize_advantage``    True                   False
``max_grad_norm``          0.5                    ``inf`` (no clipping)
``init``                   ``"orthogonal"``       ``"torch"`` (``nn.Linear``'s own)
``adam_eps``               1e-5                   1e-8
``random_action_logp``     ``"policy"``           ``"uniform"`` (log 1/8)
ε rule                     mean of 20 at the      max of the last (4, 5, 5) < (1500, 750, 150),
                           level < 500/200/100    not restarted, after more than 5 episodes
``epsilon_decay``          1 (off)                1 (commented out in their script)
``reward``                 ``"paper"``            ``"fairis_ppo"`` (−1 / −2 / +100, timeout 0, done)
``max_episode_steps``      1000                   2500
``step_cap``               500,000                1,000,000
``step_length``            0.5 m                  0.42 m (what Webots drove)
=========================  =====================  ===========================================

With ``memory="windows"`` an iteration is: 5 steps (values V(s_t) stored as they are seen),
append them to the memory, GAE over the memory, 4 epochs of window minibatches (one each,
with the authors' sizes), then keep the last 8 episode endings. That is far more arithmetic
per environment step than a rollout buffer (``benchmarks/bench_ppo_arithmetic.py``).

Batching K agents
-----------------
:class:`PPOTrainer` trains K independent agents (seeds, or settings that do not change any
array's shape) in lockstep: one :class:`~hrl_teach.envs.continuous.ContinuousMazeVectorEnv`
with one robot per agent, one rollout buffer with an agent axis, and networks with one set of
tensors per agent (:mod:`hrl_teach.deep.ppo_networks`). An agent's numbers depend on nothing
of the others':

* its network slice is initialised from its own ``torch.Generator``, and every random
  number it uses afterwards (exploration, action sampling, minibatch order) comes from its
  own ``np.random.Generator``;
* the summed loss ``Σ_j L_j`` has gradient ``∂L_k/∂θ_k`` on agent k's slice θ_k, because
  θ_k feeds only L_k; gradient-norm clipping is done per agent;
* Adam is elementwise: each parameter entry's update depends only on that entry's own
  gradient history (its moments m, v) and its tensor's step count. So one Adam over the
  per-agent tensors *is* K independent Adams (an agent without a minibatch has no gradient
  and Adam skips its tensors). (What Adam could not give per agent is a different
  learning rate: ``learning_rate`` is therefore a shared field.)

So an agent trained alone and the same agent in a batch of five compute the same numbers, and
more: the same *bits*. Every operation on agent k's numbers is done on its own tensors, of the
shapes they have for K = 1 (one matrix product per agent and layer, losses, GAE, statistics and
gradient-norm clipping agent by agent, Adam on per-agent tensors), so no kernel or reduction
order depends on the batch (``tests/test_ppo_batch_invariance.py``). ``batch_invariant = True``
lets :mod:`hrl_teach.experiments.engine` split a condition's agents across workers. When an
agent stops, its parameters are kept as they were (the batch keeps computing for it, and the
results ignore what follows).

API
---
``PPOTrainer`` is a :class:`hrl_teach.deep.trainer.Trainer`: ``PPOTrainer(configs).advance().results()``
gives a :class:`~hrl_teach.deep.trainer.TrainingResults` (``episodes``, ``agents`` and
``extras["updates"]``, see :meth:`PPOTrainer.results`); :func:`train_ppo` is the one-line form;
:meth:`PPOTrainer.save` / :meth:`PPOTrainer.load` checkpoint between iterations (no code runs on load);
:func:`evaluate` runs the current policies in a fresh env.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pandas as pd
import torch
from gymnasium.vector import AutoresetMode

from hrl_teach.deep.checkpoints import config_from_json, read_checkpoint, write_checkpoint
from hrl_teach.deep.ppo_authors import carried_positions, window_minibatches, window_starts
from hrl_teach.deep.ppo_config import (
    AGENT_FIELDS,
    PPO_PRESETS,
    EpsilonSchedule,
    PPOConfig,
    epsilon_schedule_for,
    explore_or_sample,
    ppo_preset,
)
from hrl_teach.deep.ppo_losses import (
    approx_kl,
    categorical_entropy,
    clip_fraction,
    clipped_policy_loss,
    gae_advantages,
    leaky_gae_advantages,
    normalize_advantages,
    value_loss,
)
from hrl_teach.deep.ppo_networks import StackedActorCritic, clip_grad_norm_of_agent_
from hrl_teach.deep.trainer import TrainingResults
from hrl_teach.envs.continuous import ContinuousMazeVectorEnv
from hrl_teach.envs.mazes import RobotGeometry
from hrl_teach.errors import UserError
from hrl_teach.metrics import PPOStopping
from hrl_teach.subnormals import with_flushed_subnormals

__all__ = [
    "AGENT_FIELDS",
    "PPO_PRESETS",
    "EpsilonSchedule",
    "PPOConfig",
    "PPOLosses",
    "PPOTrainer",
    "evaluate",
    "explore_or_sample",
    "ppo_preset",
    "train_ppo",
]

_CHECKPOINT_FORMAT = "hrl_teach.ppo/4"  # 4: one tensor per agent and layer (batch-invariant arithmetic)


class PPOLosses(NamedTuple):
    """The pure functions the trainer computes with; swap any of them for your own (notebook 08 does).

    Each must keep the contract of the library's function it replaces (shapes ``(K, T)``
    or ``(K, B)``, per-agent coefficients as ``(K, 1)`` tensors, gradients through ``logp``
    and ``values``). Checkpoints store neither the functions nor their names: pass the same
    ``losses`` to :meth:`PPOTrainer.load`.
    """

    gae: Any = gae_advantages
    """``(rewards, values, next_values, terminated, truncated, gamma, lam) -> (Â, R)``, see :func:`gae_advantages`."""
    normalize: Any = normalize_advantages
    """``(Â) -> normalised Â`` per agent, see :func:`normalize_advantages`."""
    policy: Any = clipped_policy_loss
    """``(logp, logp_old, Â, clip_range) -> (K,)``, see :func:`clipped_policy_loss`."""
    value: Any = value_loss
    """``(values, returns) -> (K,)``, see :func:`value_loss`."""
    leaky_gae: Any = leaky_gae_advantages
    """``(rewards, values, dones, gamma, lam) -> (Â, R)`` for ``gae="leaky"``, see :func:`leaky_gae_advantages`."""


@dataclass
class _Rollout:
    """One rollout of ``n_steps`` for every agent: NumPy arrays ``(K, T, …)`` (cheap to write step by step).

    :meth:`tensors` gives torch views of the same memory, for the update.
    """

    obs: np.ndarray
    actions: np.ndarray
    logp: np.ndarray
    """log π_old(a_t | s_t) of the policy that collected the rollout (not of the ε-mixture)."""
    rewards: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    bootstrap: np.ndarray
    """V(final observation) at the truncated steps, 0 elsewhere."""
    values: np.ndarray
    """V(s_t) when the step was taken (filled with ``memory="windows"`` only, which learns from stored values)."""

    @classmethod
    def empty(cls, n_agents: int, n_steps: int, obs_dim: int) -> _Rollout:
        shape = (n_agents, n_steps)
        return cls(
            obs=np.zeros((*shape, obs_dim), dtype=np.float32),
            actions=np.zeros(shape, dtype=np.int64),
            logp=np.zeros(shape, dtype=np.float32),
            rewards=np.zeros(shape, dtype=np.float32),
            terminated=np.zeros(shape, dtype=np.bool_),
            truncated=np.zeros(shape, dtype=np.bool_),
            bootstrap=np.zeros(shape, dtype=np.float32),
            values=np.zeros(shape, dtype=np.float32),
        )

    def tensors(self) -> dict[str, torch.Tensor]:
        """Torch views (no copy) of every array, by field name."""
        return {f.name: torch.from_numpy(getattr(self, f.name)) for f in fields(self)}


#: The rollout's arrays that the windows memory keeps.
_MEMORY_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(_Rollout))


def _explained_variance(values: torch.Tensor, returns: torch.Tensor) -> torch.Tensor:
    """``1 − Var(R − V) / Var(R)`` per row of ``(K, T)`` arrays (NaN where the returns do not vary)."""
    residual_var = (returns - values).var(dim=1)
    returns_var = returns.var(dim=1)
    return torch.where(returns_var > 0, 1.0 - residual_var / returns_var, torch.full_like(returns_var, np.nan))


class _Minibatch(NamedTuple):
    """One agent's minibatch: ``obs`` ``(B, D)``; ``actions``, ``logp_old``, ``advantages``, ``returns`` ``(1, B)``.

    With ``rows`` (``(B,)`` int64) the minibatch repeats observations: ``obs`` holds the ``U`` distinct ones
    ``(U, D)`` and row b of the minibatch is ``obs[rows[b]]``; the networks then run on ``U`` rows, not ``B``.
    """

    obs: torch.Tensor
    actions: torch.Tensor
    logp_old: torch.Tensor
    advantages: torch.Tensor
    returns: torch.Tensor
    rows: torch.Tensor | None = None


def _mean_statistics(per_agent: list[list[torch.Tensor]]) -> torch.Tensor:
    """``(6, K)``: each agent's mean over its minibatches of its ``(6,)`` statistics (NaN for an agent with none)."""
    means = [torch.stack(rows).mean(0) if rows else torch.full((6,), math.nan) for rows in per_agent]
    return torch.stack(means, dim=1)


def _agent_generators(seed: int) -> tuple[torch.Generator, np.random.Generator]:
    """An agent's two generators, both from its seed: torch for the initial weights, numpy for everything after."""
    init_seq, run_seq = np.random.SeedSequence(seed).spawn(2)
    torch_generator = torch.Generator().manual_seed(int(init_seq.generate_state(1, np.uint64)[0]))
    return torch_generator, np.random.default_rng(run_seq)


def _check_batch(configs: Sequence[PPOConfig]) -> list[PPOConfig]:
    configs = list(configs)
    if not configs or not all(isinstance(c, PPOConfig) for c in configs):
        raise ValueError("PPOTrainer needs one or more PPOConfig, one per agent")
    for f in fields(PPOConfig):
        if f.name in AGENT_FIELDS:
            continue
        values = {repr(getattr(c, f.name)) for c in configs}
        if len(values) > 1:
            raise ValueError(
                f"the agents of one batch must share PPOConfig.{f.name} (got {sorted(values)}); "
                f"only {list(AGENT_FIELDS)} may differ between them"
            )
    return configs


class PPOTrainer:
    """K independent PPO agents, trained in lockstep in one process (K = 1 is plain PPO).

    Arguments:
        configs: one :class:`PPOConfig` per agent (a single config trains one agent). They
            may differ only in :data:`AGENT_FIELDS` (seed, γ, λ, clip, loss weights, grad
            clipping, exploration, stopping); the rest shapes arrays or the shared optimiser.
        losses: the loss and advantage functions (:class:`PPOLosses`; default the library's).

    Use :meth:`train` (until every agent has stopped), or :meth:`iterate` for one rollout and
    update at a time; :meth:`result` at any point; :meth:`save` / :meth:`load` between
    iterations. Attributes worth reading: ``net`` (:class:`StackedActorCritic`), ``env``
    (the :class:`ContinuousMazeVectorEnv`, one robot per agent), ``optimizer``.
    """

    batch_invariant = True
    """Each agent's results are the same bytes alone or in any batch (see the module docstring)."""

    def __init__(self, configs: PPOConfig | Sequence[PPOConfig], *, losses: PPOLosses | None = None) -> None:
        self.losses = PPOLosses() if losses is None else losses
        if not isinstance(self.losses, PPOLosses) or not all(callable(f) for f in self.losses):
            raise TypeError(
                f"losses must be a PPOLosses of callables, e.g. PPOLosses(gae=my_gae); got {type(self.losses).__name__}"
            )
        self.configs = _check_batch([configs] if isinstance(configs, PPOConfig) else configs)
        cfg = self.configs[0]
        self.n_agents = n_agents = len(self.configs)
        self.device = torch.device(cfg.device)
        if self.device.type == "cuda" and not torch.cuda.is_available():
            raise UserError(f"PPOConfig.device is {cfg.device!r} but torch sees no CUDA GPU here; use device='cpu'")
        self.env = ContinuousMazeVectorEnv(
            n_agents,
            cfg.maze,
            observation=cfg.observation,
            reward=cfg.reward,
            max_episode_steps=cfg.max_episode_steps,
            place_cell_radius=cfg.place_cell_radius,
            robot=RobotGeometry(step_length=cfg.step_length),
            autoreset_mode=AutoresetMode.SAME_STEP,  # the final observation comes in info, for the bootstrap
            copy=False,
        )
        obs_dim = self.env.single_observation_space.shape[0]
        n_actions = int(self.env.single_action_space.n)
        generators = [_agent_generators(c.seed) for c in self.configs]
        self.rngs = [numpy_rng for _, numpy_rng in generators]
        self.n_actions = n_actions
        self.net = StackedActorCritic(n_agents, obs_dim, cfg.hidden, n_actions, [g for g, _ in generators], cfg.init)
        self.net.to(self.device)
        # One Adam over every agent's own tensors = K independent Adams (elementwise; see the module docstring).
        self.optimizer = torch.optim.Adam(self.net.parameters(), lr=cfg.learning_rate, eps=cfg.adam_eps, fused=True)

        # Per-agent settings as tensors that broadcast against (K, B) or (K,).
        def column(name: str) -> torch.Tensor:
            return torch.tensor([float(getattr(c, name)) for c in self.configs]).unsqueeze(1).to(self.device)

        self._gamma, self._lam, self._clip = column("gamma"), column("gae_lambda"), column("clip_range")
        self._vf_coef, self._ent_coef = column("vf_coef").squeeze(1), column("ent_coef").squeeze(1)
        self._max_grad_norm = column("max_grad_norm").squeeze(1)

        self.schedules = [epsilon_schedule_for(c) for c in self.configs]
        self.stoppers = [
            PPOStopping(threshold=c.stop_threshold, window=c.stop_window, step_cap=c.step_cap) for c in self.configs
        ]
        self._epsilon = np.array([s.epsilon for s in self.schedules])
        self.buffer = _Rollout.empty(n_agents, cfg.n_steps, obs_dim)
        obs, _ = self.env.reset()
        self.obs = obs.copy()  # (K, obs_dim): the observation each robot acts on next
        self.iteration = 0
        self.agent_steps = np.zeros(n_agents, dtype=np.int64)
        self._ep_length = np.zeros(n_agents, dtype=np.int64)
        self._ep_return = np.zeros(n_agents)
        self._episode_rows: list[dict[str, Any]] = []
        self._update_rows: list[dict[str, Any]] = []
        self._episodes_done = np.zeros(n_agents, dtype=np.int64)
        self._frozen: dict[int, dict[str, torch.Tensor]] = {}  # parameters of the agents that stopped
        # memory="windows": each agent's memory of transitions (ppo_authors), arrays by _Rollout field name
        self._memory: list[dict[str, np.ndarray]] = [
            {name: getattr(self.buffer, name)[k, :0].copy() for name in _MEMORY_FIELDS} for k in range(n_agents)
        ]

    @classmethod
    def from_seeds(cls, config: PPOConfig, seeds: Sequence[int], *, losses: PPOLosses | None = None) -> PPOTrainer:
        """One agent per seed, otherwise ``config``."""
        return cls([replace(config, seed=int(s)) for s in seeds], losses=losses)

    # ------------------------------------------------------------------ the loop
    @property
    def epsilon(self) -> np.ndarray:
        """``(K,)`` each agent's current probability of a random action."""
        return self._epsilon.copy()

    @property
    def finished(self) -> bool:
        """True when every agent has stopped (by the PPO rule or its step cap)."""
        return all(self._agent_finished(k) for k in range(self.n_agents))

    @property
    def steps(self) -> int:
        """Lockstep environment steps done (every robot steps in every rollout)."""
        return int(self.agent_steps.max())

    def _agent_finished(self, k: int) -> bool:
        cfg = self.configs[k]
        # Without a time limit an episode may never end; stop such an agent at its cap anyway.
        return self.stoppers[k].stopped or self.agent_steps[k] >= cfg.step_cap + (cfg.max_episode_steps or 0)

    @with_flushed_subnormals
    def advance(self, steps: int | None = None, *, verbose: bool = False) -> PPOTrainer:
        """Iterate until every agent has stopped, or for about ``steps`` more lockstep steps; returns self.

        Rounds up to whole iterations (rollouts of ``n_steps``): ``advance(1)`` runs one.
        """
        max_iterations = None if steps is None else max(1, math.ceil(steps / self.configs[0].n_steps))
        done_here = 0
        while not self.finished and (max_iterations is None or done_here < max_iterations):
            self.iterate()
            done_here += 1
            if verbose:
                running = [k for k in range(self.n_agents) if not self._agent_finished(k)]
                best = [self.stoppers[k].best for k in range(self.n_agents)]
                print(
                    f"iteration {self.iteration}: steps/agent {int(self.agent_steps.max())}, "
                    f"running {running}, ε {self.epsilon.tolist()}, best {best}",
                    flush=True,
                )
        return self

    @with_flushed_subnormals
    def iterate(self) -> None:
        """One PPO iteration for every agent: rollout, values, GAE, update (the pseudocode's 1–4).

        Float32 subnormals are flushed to zero meanwhile (:mod:`hrl_teach.subnormals`).
        """
        running = [k for k in range(self.n_agents) if not self._agent_finished(k)]
        self._collect_rollout()
        if self.configs[0].memory == "windows":
            stats, explained = self._windows_update()
        else:
            advantages, returns, values = self._advantages()
            stats = self._update(advantages, returns)
            explained = torch.cat(
                [_explained_variance(values[k : k + 1], returns[k : k + 1]) for k in range(self.n_agents)]
            )
        self.iteration += 1
        self._record_update(running, stats, explained)
        for k, frozen in self._frozen.items():  # stopped agents keep the parameters they stopped with
            self.net.load_agent_parameters(k, frozen)

    def _to_device(self, x: torch.Tensor) -> torch.Tensor:
        return x if self.device.type == "cpu" else x.to(self.device)

    def _collect_rollout(self) -> None:
        """Step 1: ``n_steps`` steps of every robot with ε-random exploration; record finished episodes."""
        cfg, buf, n_steps = self.configs[0], self.buffer, self.configs[0].n_steps
        obs_tensor = torch.from_numpy(buf.obs)  # (K, T, D), the same memory as buf.obs
        agents = np.arange(self.n_agents)
        # Every random number of the rollout, from each agent's own generator: (K, T, 3).
        uniforms = np.stack([rng.random((n_steps, 3)) for rng in self.rngs])
        store_values = cfg.memory == "windows"  # the authors' memory learns from the values seen when acting
        uniform_logp = np.array([c.random_action_logp == "uniform" for c in self.configs])
        decaying = [k for k, schedule in enumerate(self.schedules) if schedule.decay != 1.0]
        log_uniform = np.float32(-math.log(self.n_actions))
        obs = self.obs
        for t in range(n_steps):
            buf.obs[:, t] = obs
            with torch.no_grad():
                x = self._to_device(obs_tensor[:, t : t + 1])
                logp_all = self._policy_logp(x).cpu().numpy()  # (K, A): every agent's log π(· | s_t)
                if store_values:
                    buf.values[:, t] = self.net.value(x)[:, 0].cpu().numpy()
            actions = explore_or_sample(np.exp(logp_all), self._epsilon, uniforms[:, t])
            buf.actions[:, t] = actions
            logp = logp_all[agents, actions]
            if uniform_logp.any() or decaying:
                explored = uniforms[:, t, 0] < self._epsilon  # explore_or_sample's own test
                logp = np.where(explored & uniform_logp, log_uniform, logp)  # the authors stored log(1/8)
                for k in decaying:
                    if explored[k]:
                        self._epsilon[k] = self.schedules[k].random_action()
            buf.logp[:, t] = logp

            obs, rewards, terminated, truncated, info = self.env.step(actions)
            buf.rewards[:, t] = rewards
            buf.terminated[:, t] = terminated
            buf.truncated[:, t] = truncated
            # Truncation is not termination: the cut-off state still had a future, worth V(final obs).
            cut = truncated & ~terminated
            buf.bootstrap[:, t] = self._final_values(info["final_obs"], cut) if cut.any() else 0.0

            self.agent_steps += 1
            self._ep_length += 1
            self._ep_return += rewards
            for k in np.flatnonzero(terminated | truncated):
                self._end_episode(int(k), bool(info["at_goal"][k]), bool(truncated[k]))
            # obs is the env's own buffer (copy=False); it is copied into buf.obs at the next step.
        self.obs = obs.copy()

    def _policy_logp(self, x: torch.Tensor) -> torch.Tensor:
        """``log π_k(· | s)`` of ``(K, 1, D)`` observations, ``(K, A)``, agent by agent."""
        return torch.stack([torch.log_softmax(self.net.agent_logits(k, x[k]), dim=-1)[0] for k in range(self.n_agents)])

    def _final_values(self, final_obs: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """``V_k(final observation)`` where ``mask``, 0 elsewhere (rows are independent, so the fill is harmless)."""
        x = np.zeros((self.n_agents, 1, self.buffer.obs.shape[-1]), dtype=np.float32)
        for k in np.flatnonzero(mask):
            x[k, 0] = final_obs[k]
        with torch.no_grad():
            v = self.net.value(self._to_device(torch.from_numpy(x)))[:, 0].cpu().numpy()
        return np.where(mask, v, 0.0)

    def _last_values(self) -> torch.Tensor:
        """``V_k(s_T)`` of the observation each robot acts on next, ``(K,)``, to bootstrap the last step from."""
        with torch.no_grad():
            return self.net.value(self._to_device(torch.from_numpy(self.obs).unsqueeze(1)))[:, 0]

    def _gae(self, t: dict[str, torch.Tensor], values: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``(Â, R)`` of ``(K, T)`` arrays ``t`` (rewards, terminated, truncated, bootstrap) by the configured GAE.

        Agent by agent on ``(1, T)`` rows, so that no elementwise kernel sees a batch-sized vector.
        """
        last_values = self._last_values()
        pairs = [
            self._agent_gae(k, {name: x[k : k + 1] for name, x in t.items()}, values[k : k + 1], last_values[k : k + 1])
            for k in range(self.n_agents)
        ]
        return torch.cat([a for a, _ in pairs]), torch.cat([r for _, r in pairs])

    def _agent_gae(
        self, k: int, t: dict[str, torch.Tensor], values: torch.Tensor, last_value: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Agent k's ``(Â, R)``, ``(1, T)``, by the configured GAE; ``last_value`` is ``V_k(s_T)``, ``(1,)``."""
        gamma, lam = self._gamma[k : k + 1], self._lam[k : k + 1]
        if self.configs[0].gae == "leaky":
            dones = t["terminated"] | t["truncated"]
            return self.losses.leaky_gae(t["rewards"], values, dones, gamma, lam)
        next_values = torch.cat([values[:, 1:], last_value.unsqueeze(1)], dim=1)
        next_values = torch.where(t["truncated"], t["bootstrap"], next_values)  # V(final obs) at truncations
        return self.losses.gae(t["rewards"], values, next_values, t["terminated"], t["truncated"], gamma, lam)

    def _advantages(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Steps 2–3: the critic on the whole rollout at once, then GAE. Returns ``(Â, R, V)``, each ``(K, T)``."""
        buf = {name: self._to_device(x) for name, x in self.buffer.tensors().items()}
        with torch.no_grad():
            values = self.net.value(buf["obs"])  # (K, T), one batched pass (the parameters did not change)
        advantages, returns = self._gae(buf, values)
        return advantages, returns, values

    def _update(self, advantages: torch.Tensor, returns: torch.Tensor) -> torch.Tensor:
        """Step 4: ``n_epochs`` of minibatch steps on every agent's rollout. Returns ``(6, K)`` mean statistics."""
        cfg = self.configs[0]
        buf = {name: self._to_device(x) for name, x in self.buffer.tensors().items()}
        n_steps, batch_size = cfg.n_steps, cfg.batch_size
        stats: list[list[torch.Tensor]] = [[] for _ in range(self.n_agents)]
        for _ in range(cfg.n_epochs):
            orders = [self._to_device(torch.from_numpy(rng.permutation(n_steps))) for rng in self.rngs]
            for start in range(0, n_steps, batch_size):
                minibatches = []
                for k, order in enumerate(orders):
                    idx = order[start : start + batch_size]  # agent k's minibatch is its own shuffle
                    mb_advantages = advantages[k, idx].unsqueeze(0)
                    if cfg.normalize_advantage:
                        mb_advantages = self.losses.normalize(mb_advantages)
                    minibatches.append(
                        _Minibatch(
                            buf["obs"][k, idx],
                            buf["actions"][k, idx].unsqueeze(0),
                            buf["logp"][k, idx].unsqueeze(0),
                            mb_advantages,
                            returns[k, idx].unsqueeze(0),
                        )
                    )
                for k, row in enumerate(self._minibatch_step(minibatches)):
                    stats[k].append(row)
        return _mean_statistics(stats)

    def _minibatch_step(self, minibatches: Sequence[_Minibatch | None]) -> list[torch.Tensor | None]:
        """One gradient step for every agent on its own minibatch; returns each agent's ``(6,)`` statistics.

        ``minibatches[k]`` is agent k's (``obs`` ``(B, D)``, the rest ``(1, B)``), or None: then
        agent k takes no step at all (no gradient, so Adam leaves its tensors and moments alone,
        as it would alone) and its statistics are None. Statistics: policy and value loss,
        entropy, approximate KL, clip fraction, gradient norm before clipping.
        """
        terms, losses = [], []
        for k, mb in enumerate(minibatches):
            if mb is None:
                terms.append(None)
                continue
            logits, values = self.net.agent_logits(k, mb.obs), self.net.agent_value(k, mb.obs)
            if mb.rows is not None:  # the networks ran on the distinct observations; repeat their outputs
                logits, values = logits[mb.rows], values[mb.rows]
            logits, values = logits.unsqueeze(0), values.unsqueeze(0)  # (1, B, A), (1, B)
            logp = torch.log_softmax(logits, dim=-1).gather(-1, mb.actions.unsqueeze(-1)).squeeze(-1)
            policy_loss = self.losses.policy(logp, mb.logp_old, mb.advantages, self._clip[k : k + 1])  # (1,)
            v_loss = self.losses.value(values, mb.returns)
            entropy = categorical_entropy(logits)
            losses.append(policy_loss + self._vf_coef[k : k + 1] * v_loss - self._ent_coef[k : k + 1] * entropy)
            terms.append((logp, policy_loss, v_loss, entropy))

        self.optimizer.zero_grad()  # grads set to None: an agent without a minibatch is skipped by Adam
        torch.cat(losses).sum().backward()  # θ_k feeds only loss_k, so agent k's gradient is ∂loss_k/∂θ_k
        grad_norms = {
            k: clip_grad_norm_of_agent_([p.grad for p in self.net.agent_parameter_list(k)], self._max_grad_norm[k])
            for k, t in enumerate(terms)
            if t is not None
        }
        self.optimizer.step()

        stats: list[torch.Tensor | None] = []
        with torch.no_grad():
            for k, (mb, t) in enumerate(zip(minibatches, terms, strict=True)):
                if t is None:
                    stats.append(None)
                    continue
                logp, policy_loss, v_loss, entropy = (x.detach() for x in t)
                kl = approx_kl(logp, mb.logp_old)
                clipped = clip_fraction(logp, mb.logp_old, self._clip[k : k + 1])
                stats.append(torch.cat([policy_loss, v_loss, entropy, kl, clipped, grad_norms[k].reshape(1)]))
        return stats

    def _windows_update(self) -> tuple[torch.Tensor, torch.Tensor]:
        """``memory="windows"``: append the new steps, GAE over each memory, window minibatches, then carry.

        Returns the ``(6, K)`` mean statistics and ``(K,)`` explained variance (see :mod:`hrl_teach.deep.ppo_authors`).
        Each agent's memory is front-padded to the longest (padding: a terminated step of reward 0), which
        leaves the advantages of its real steps unchanged, as no advantage depends on earlier steps.
        """
        cfg, n_agents = self.configs[0], self.n_agents
        for k, memory in enumerate(self._memory):
            for name in _MEMORY_FIELDS:
                memory[name] = np.concatenate([memory[name], getattr(self.buffer, name)[k]])
        # Each agent's memory on its own, as (1, n_k) rows: no padding to the longest, so nothing depends on the batch.
        mems = [
            {name: self._to_device(torch.from_numpy(array).unsqueeze(0)) for name, array in memory.items()}
            for memory in self._memory
        ]
        last_values = self._last_values()
        gaes = [self._agent_gae(k, m, m["values"], last_values[k : k + 1]) for k, m in enumerate(mems)]

        dones = [m["terminated"] | m["truncated"] for m in self._memory]
        starts = [window_starts(d, cfg.window_length, cfg.recent_windows) for d in dones]
        stats: list[list[torch.Tensor]] = [[] for _ in range(n_agents)]
        for _ in range(cfg.n_epochs):
            batches = [
                window_minibatches(s, len(d), cfg.window_length, cfg.batch_size, rng)
                for s, d, rng in zip(starts, dones, self.rngs, strict=True)
            ]
            # An agent with fewer minibatches than another takes no step for the missing ones (as alone);
            # with the authors' settings every agent has exactly one per epoch.
            for j in range(max(len(b) for b in batches)):
                minibatches: list[_Minibatch | None] = []
                for b, m, (advantages, returns) in zip(batches, mems, gaes, strict=True):
                    if j >= len(b) or len(b[j]) == 0:
                        minibatches.append(None)
                        continue
                    # Windows overlap, so a minibatch repeats positions: the networks run once per distinct
                    # position and their outputs are repeated (the same loss and gradient, a fraction of the
                    # arithmetic: about 45 distinct positions for some 200 rows late in training).
                    positions = np.asarray(b[j], dtype=np.int64)
                    distinct, rows = np.unique(positions, return_inverse=True)
                    idx = self._to_device(torch.from_numpy(positions))
                    mb_advantages = advantages[:, idx]
                    if cfg.normalize_advantage:
                        mb_advantages = self.losses.normalize(mb_advantages)
                    minibatches.append(
                        _Minibatch(
                            m["obs"][0, self._to_device(torch.from_numpy(distinct))],
                            m["actions"][:, idx],
                            m["logp"][:, idx],
                            mb_advantages,
                            returns[:, idx],
                            self._to_device(torch.from_numpy(rows.astype(np.int64, copy=False))),
                        )
                    )
                for k, row in enumerate(self._minibatch_step(minibatches)):
                    if row is not None:
                        stats[k].append(row)

        explained = torch.cat([_explained_variance(m["values"], r) for m, (_, r) in zip(mems, gaes, strict=True)])
        for k, (memory, d) in enumerate(zip(self._memory, dones, strict=True)):
            keep = carried_positions(d, cfg.carried_endings, cfg.carried_steps)
            self._memory[k] = {name: array[keep] for name, array in memory.items()}
        return _mean_statistics(stats), explained

    # ------------------------------------------------------------------ bookkeeping
    def _end_episode(self, k: int, at_goal: bool, truncated: bool) -> None:
        length, ret = int(self._ep_length[k]), float(self._ep_return[k])
        self._ep_length[k], self._ep_return[k] = 0, 0.0
        stopper, schedule = self.stoppers[k], self.schedules[k]
        if stopper.stopped:  # results after an agent stopped are not recorded
            return
        epsilon = schedule.epsilon  # ε changes only between episodes: this one was played with it
        stopper.update(length)
        self._epsilon[k] = schedule.update(length)
        self._episode_rows.append(
            {
                "agent": k,
                "seed": self.configs[k].seed,
                "episode": int(self._episodes_done[k]),
                "length": length,
                "return": ret,
                "at_goal": at_goal,
                "truncated": truncated,
                "epsilon": epsilon,
                "total_steps": stopper.total_steps,
                "best_length": int(stopper.best),
                "best_at_step": stopper.best_at_step,
                "iteration": self.iteration,
            }
        )
        self._episodes_done[k] += 1
        if stopper.stopped:
            self._frozen[k] = self.net.agent_parameters(k)  # the parameters that played its last episodes

    def _record_update(self, running: list[int], stats: torch.Tensor, explained: torch.Tensor):
        names = ("policy_loss", "value_loss", "entropy", "approx_kl", "clip_fraction", "grad_norm")
        stats, explained = stats.cpu(), explained.cpu()
        for k in running:
            row = {"iteration": self.iteration, "agent": k, "seed": self.configs[k].seed}
            row["total_steps"] = int(self.agent_steps[k])
            row.update({name: float(stats[i, k]) for i, name in enumerate(names)})
            row["explained_variance"] = float(explained[k])
            self._update_rows.append(row)

    # ------------------------------------------------------------------ results
    def results(self) -> TrainingResults:
        """The measurements so far as DataFrames, one row per agent and episode/update (docs/paper_setup.md §8).

        ``episodes`` (every training episode until the agent stopped): ``agent``, ``seed``,
        ``episode`` (0-based), ``length`` (steps), ``return``, ``at_goal``, ``truncated``,
        ``epsilon`` (ε it was played with), ``total_steps`` (the agent's environment steps when it
        ended), ``best_length`` and ``best_at_step`` (the shortest episode so far and the total
        steps when it ended), ``iteration``.

        ``extras["updates"]`` (one row per agent and PPO update, until the agent stopped):
        ``iteration``, ``agent``, ``seed``, ``total_steps``, means over the update's minibatches
        of ``policy_loss``, ``value_loss``, ``entropy``, ``approx_kl``, ``clip_fraction``,
        ``grad_norm`` (before clipping), and the rollout's ``explained_variance`` of the returns.

        ``agents`` (one row per agent): ``agent``, ``seed``, ``stopped``, ``converged`` (by the PPO
        rule, not the step cap), ``convergence_steps`` (total steps when the rule stopped it; for
        an agent still running, its steps so far), ``best_length``, ``best_at_step``,
        ``episodes``, ``final_epsilon``, and every :data:`AGENT_FIELDS` entry that differs
        between the agents.
        """
        episode_columns = [
            "agent",
            "seed",
            "episode",
            "length",
            "return",
            "at_goal",
            "truncated",
            "epsilon",
            "total_steps",
            "best_length",
            "best_at_step",
            "iteration",
        ]
        episodes = pd.DataFrame(self._episode_rows, columns=episode_columns)
        update_columns = [
            "iteration",
            "agent",
            "seed",
            "total_steps",
            "policy_loss",
            "value_loss",
            "entropy",
            "approx_kl",
            "clip_fraction",
            "grad_norm",
            "explained_variance",
        ]
        updates = pd.DataFrame(self._update_rows, columns=update_columns)
        varying = [
            name for name in AGENT_FIELDS if name != "seed" and len({repr(getattr(c, name)) for c in self.configs}) > 1
        ]
        rows = []
        for k, (cfg, stopper) in enumerate(zip(self.configs, self.stoppers, strict=True)):
            rows.append(
                {
                    "agent": k,
                    "seed": cfg.seed,
                    "stopped": stopper.stopped,
                    "converged": stopper.converged,
                    "convergence_steps": int(stopper.total_steps if stopper.stopped else self.agent_steps[k]),
                    "best_length": stopper.best,
                    "best_at_step": stopper.best_at_step,
                    "episodes": int(self._episodes_done[k]),
                    "final_epsilon": self.schedules[k].epsilon,
                    **{name: getattr(cfg, name) for name in varying},
                }
            )
        return TrainingResults(episodes=episodes, agents=pd.DataFrame(rows), extras={"updates": updates})

    # ------------------------------------------------------------------ checkpoints
    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue exactly: networks, Adam, generators, robots, episodes, rules, records."""
        return {
            "net": self.net.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "rngs": [rng.bit_generator.state for rng in self.rngs],
            "env": self.env.get_state(),
            "obs": self.obs.copy(),
            "iteration": self.iteration,
            "agent_steps": self.agent_steps.copy(),
            "ep_length": self._ep_length.copy(),
            "ep_return": self._ep_return.copy(),
            "epsilon": self._epsilon.copy(),
            "schedules": copy.deepcopy(self.schedules),
            "stoppers": copy.deepcopy(self.stoppers),
            "episode_rows": copy.deepcopy(self._episode_rows),
            "update_rows": copy.deepcopy(self._update_rows),
            "episodes_done": self._episodes_done.copy(),
            "frozen": copy.deepcopy(self._frozen),
            "memory": copy.deepcopy(self._memory),
        }

    def save(self, path: str | Path) -> Path:
        """Write a checkpoint (between iterations): tensors and plain values, the configs as JSON (no pickle)."""
        return write_checkpoint(path, _CHECKPOINT_FORMAT, list(self.configs), self.state_dict())

    @classmethod
    def load(cls, path: str | Path, *, losses: PPOLosses | None = None) -> PPOTrainer:
        """A trainer restored from :meth:`save`; continuing it gives the results the original would have.

        Loading runs no code (``torch.load(weights_only=True)``); a damaged file, one of another
        format, or configs this version refuses raise :class:`~hrl_teach.errors.UserError`.
        """
        saved, state = read_checkpoint(path, _CHECKPOINT_FORMAT, classes=(EpsilonSchedule, PPOStopping))
        try:
            trainer = cls([config_from_json(PPOConfig, c) for c in saved], losses=losses)
            trainer.net.load_state_dict(state["net"])
            trainer.optimizer.load_state_dict(state["optimizer"])
            for rng, rng_state in zip(trainer.rngs, state["rngs"], strict=True):
                rng.bit_generator.state = rng_state
            trainer.env.set_state(state["env"])
        except (KeyError, TypeError, ValueError, RuntimeError) as error:
            reason = str(error).splitlines()[0] if str(error) else type(error).__name__
            raise UserError(f"{path} does not fit this PPO trainer ({reason}); delete it to start over") from None
        trainer.obs = state["obs"]
        trainer.iteration = state["iteration"]
        trainer.agent_steps = state["agent_steps"]
        trainer._ep_length, trainer._ep_return = state["ep_length"], state["ep_return"]
        trainer._epsilon = state["epsilon"]
        trainer.schedules, trainer.stoppers = state["schedules"], state["stoppers"]
        trainer._episode_rows, trainer._update_rows = state["episode_rows"], state["update_rows"]
        trainer._episodes_done, trainer._frozen = state["episodes_done"], state["frozen"]
        trainer._memory = state["memory"]
        return trainer


def train_ppo(
    config: PPOConfig | None = None, seeds: Sequence[int] | None = None, max_steps: int | None = None, **kwargs: Any
) -> TrainingResults:
    """One agent per seed (default: ``config.seed`` alone), batched, until all stop (or ``max_steps``); the results.

    ``kwargs`` go to :meth:`PPOTrainer.advance` (``verbose``).
    """
    config = PPOConfig() if config is None else config
    trainer = PPOTrainer.from_seeds(config, [config.seed] if seeds is None else seeds)
    return trainer.advance(max_steps, **kwargs).results()


def evaluate(
    trainer: PPOTrainer,
    n_episodes: int = 20,
    *,
    epsilon: float = 0.0,
    greedy: bool = False,
    seed: int = 0,
    max_episode_steps: int | None = None,
    paths: bool = False,
) -> pd.DataFrame:
    """Run every agent's current policy for ``n_episodes`` episodes in a fresh env; one row per episode.

    Actions are sampled from π (or its most likely action, ``greedy``), uniformly random with
    probability ``epsilon`` (``epsilon=1`` is the random policy). Agent k's random numbers
    come from ``SeedSequence((seed, its config seed))``, so they do not depend on the batch.
    Columns: ``agent``, ``seed``, ``episode``, ``length``, ``return``, ``at_goal``, and with
    ``paths=True`` ``positions``: the robot's ``(length + 1, 2)`` positions, start included
    (for :func:`hrl_teach.envs.render.plot_path`).
    """
    cfg = trainer.configs[0]
    n_agents = trainer.n_agents
    env = ContinuousMazeVectorEnv(
        n_agents,
        cfg.maze,
        observation=cfg.observation,
        reward=cfg.reward,
        max_episode_steps=cfg.max_episode_steps if max_episode_steps is None else max_episode_steps,
        place_cell_radius=cfg.place_cell_radius,
        robot=RobotGeometry(step_length=cfg.step_length),
        autoreset_mode=AutoresetMode.DISABLED,  # reset by hand, after reading where each episode ended
        copy=False,
    )
    rngs = [np.random.default_rng(np.random.SeedSequence((seed, c.seed))) for c in trainer.configs]
    eps = np.full(n_agents, float(epsilon))
    obs, info = env.reset()
    trails = [[p] for p in info["position"]]
    lengths, returns = np.zeros(n_agents, dtype=np.int64), np.zeros(n_agents)
    rows: list[dict[str, Any]] = []
    counts = np.zeros(n_agents, dtype=np.int64)
    while counts.min() < n_episodes:
        uniforms = np.stack([rng.random(3) for rng in rngs])
        with torch.no_grad():
            x = torch.from_numpy(obs).unsqueeze(1).to(trainer.device)
            probs = torch.softmax(trainer.net.logits(x)[:, 0], dim=-1).cpu().numpy()
        if greedy:  # the most likely action, as a one-hot distribution to "sample" from
            probs = np.eye(probs.shape[-1])[probs.argmax(-1)]
        actions = explore_or_sample(probs, eps, uniforms)
        obs, rewards, terminated, truncated, info = env.step(actions)
        lengths += 1
        returns += rewards
        if paths:
            for k in range(n_agents):
                trails[k].append(info["position"][k])
        done = terminated | truncated
        for k in np.flatnonzero(done):
            if counts[k] < n_episodes:
                row = {
                    "agent": int(k),
                    "seed": trainer.configs[k].seed,
                    "episode": int(counts[k]),
                    "length": int(lengths[k]),
                    "return": float(returns[k]),
                    "at_goal": bool(info["at_goal"][k]),
                }
                if paths:
                    row["positions"] = np.array(trails[k])
                rows.append(row)
                counts[k] += 1
            lengths[k], returns[k] = 0, 0.0
        if done.any():
            obs, reset_info = env.reset(options={"reset_mask": done})
            for k in np.flatnonzero(done):
                trails[k] = [reset_info["position"][k]]
    columns = ["agent", "seed", "episode", "length", "return", "at_goal"] + (["positions"] if paths else [])
    return pd.DataFrame(rows, columns=columns)
