r"""Deep Option-Critic as the authors ran it (docs/paper_setup.md §5–6, §8), for K agents trained in lockstep.

Option-Critic (Bacon, Harb & Precup 2017) learns ``n_options`` options at once: each an
intra-option policy ``π(a|s, ω)`` and a termination probability ``β(s, ω)``, with a critic
``Q_Ω(s, ω)`` and an ε-greedy policy over options on top. Every part is one head of one small
network (:mod:`hrl_teach.deep.networks`) on 1024 place-cell inputs, trained by RMSprop
(:mod:`hrl_teach.deep.rmsprop`) from a replay buffer (critic) and from the current transition
(actor); the update rules are the pure functions of :mod:`hrl_teach.deep.oc_losses`.

Pseudocode (one agent; :meth:`OptionCriticTrainer.step` is one pass of the loop)::

    s ← reset();  option_ended ← True
    for n = 0, 1, 2, ...
        ε ← ε_min + (1 − ε_min)·exp(−n / 50,000)
        if option_ended:  ω ← random option with probability ε, else argmax_ω Q_Ω(s, ω)
        a ~ π(·|s, ω)
        s′, r, terminated, truncated ← env.step(a)
        replay.add(s, ω, r, s′, terminated)
        if len(replay) > 32:
            loss ← actor_loss(s, ω, a, r, s′)                        (every step)
            if n % 4 == 0:  loss += critic_loss(32 transitions from replay)
            RMSprop step on loss;  if n % 200 == 0:  target ← online
        if terminated or truncated:  s′ ← reset();  option_ended ← True
        else:  option_ended ← (u < β(s′, ω)),  u ~ U(0, 1)          (with the updated net)
        s ← s′

Where the modules are: the settings and presets in :mod:`~hrl_teach.deep.oc_config`; the
three termination variants (learned, every step, hand-set) in
:mod:`~hrl_teach.deep.oc_terminations`; the arithmetic of a step in a backend
(:mod:`~hrl_teach.deep.oc_backend`): ``backend="numba"`` (default,
:mod:`~hrl_teach.deep.oc_numba`) or ``backend="torch"`` (the reference,
:mod:`~hrl_teach.deep.oc_torch`); checkpoints in :mod:`~hrl_teach.deep.checkpoints`. The
trainer implements :class:`hrl_teach.deep.trainer.Trainer`.

K agents in lockstep: they share the maze and the network's shape and may differ in
:data:`~hrl_teach.deep.oc_config.PER_AGENT_FIELDS`. Each has its own robot, replay buffer
(one slice of a ``(K, capacity)`` array), random numbers (its seed → ``np.random.SeedSequence``
→ one generator for its initial weights, one for everything it samples) and stopping rule. When
an agent stops it is removed from the stacks; its robot's later steps do not count. An agent's
results do not depend on K: bit for bit with the numba backend (per-agent loops), to float
rounding with the torch one.

Input floor: the first layer works on the non-zero inputs only; inputs of magnitude below
``input_floor = 1e-20`` count as 0 (far from a place cell its activation is down to 1.2e-38).
That leaves about 32 of 1024 inputs on four rooms and keeps float32 subnormals, up to 100
times slower on x86, out of the computation; the dropped terms are far below float32
resolution (a test checks the features agree to 1e-12).

Threads: the networks are tiny and PyTorch's intra-op threads only add overhead (8 times
slower with two threads on the 2-core development VM under load); call
``torch.set_num_threads(1)`` before training (the library does not change global settings).

Results (:meth:`OptionCriticTrainer.results`): ``episodes``, one row per finished training
episode per agent (length, return, best path so far and when, the stopping rule's state,
option usage, ``mean_option_length`` of the *completed* options as the authors logged it, NaN
when none completed, and ``mean_option_run`` counting the run the episode's end cut off);
``agents``, one row per agent; ``arrays``, the maps of :meth:`OptionCriticTrainer.maps`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch
from gymnasium.vector import AutoresetMode

from hrl_teach.deep import oc_losses as L
from hrl_teach.deep.checkpoints import config_from_json, read_checkpoint, write_checkpoint
from hrl_teach.deep.networks import N_ACTIONS, SparseRows, StackedParams, init_stacked_params
from hrl_teach.deep.oc_backend import Act, AgentCoefficients, Backend, LearnRows
from hrl_teach.deep.oc_config import PER_AGENT_FIELDS, OptionCriticConfig, check_batch
from hrl_teach.deep.oc_numba import NumbaBackend
from hrl_teach.deep.oc_terminations import make_termination
from hrl_teach.deep.oc_torch import TorchBackend
from hrl_teach.deep.replay import PoseObserver, PoseReplay, UniformStream
from hrl_teach.deep.rmsprop import StackedRMSprop
from hrl_teach.deep.trainer import TrainingResults
from hrl_teach.envs.continuous import ContinuousMazeVectorEnv
from hrl_teach.envs.mazes import RobotGeometry
from hrl_teach.errors import UserError
from hrl_teach.metrics import OptionCriticStopping, mean_option_length, option_durations, path_length
from hrl_teach.subnormals import with_flushed_subnormals

__all__ = ["OptionCriticTrainer", "train_option_critic"]

CHECKPOINT_FORMAT = "hrl_teach.option_critic/3"

_EPISODE_COLUMNS = [
    "agent",
    "seed",
    "episode",
    "steps",
    "length",
    "return",
    "reached_goal",
    "truncated",
    "epsilon",
    "best_length",
    "best_at_step",
    "quiet_episodes",
    "converged",
    "mean_option_length",
    "options_completed",
    "mean_option_run",
]


def _check_device(device: str | torch.device) -> torch.device:
    try:
        device = torch.device(device)
    except (RuntimeError, TypeError):
        raise UserError(f"device must be a torch device such as 'cpu', got {device!r}") from None
    if device.type != "cpu":
        raise UserError(
            f"Option-Critic trains on the CPU only (its sparse first layer and RMSprop are numba kernels over CPU "
            f"memory), got device={str(device)!r}; use device='cpu'"
        )
    return device


class OptionCriticTrainer:
    """Train K Option-Critic agents in lockstep, one per config (see the module docstring).

    ``advance(n)`` runs about ``n`` more lockstep steps (or until every agent has stopped);
    ``step()`` is one pass of the pseudocode for all agents still training; ``results()`` the
    data so far; ``save(path)``/``load(path)`` the whole state (networks, optimiser, replay,
    random generators, robots), so that a resumed run continues exactly as an uninterrupted one.
    ``device`` must be the CPU (see :func:`_check_device`).
    """

    batch_invariant = True
    """Each agent's numbers are the same alone or in any batch (every agent has its own random
    generators, and both backends compute an agent's step from its own slices only:
    ``tests/test_deep_option_critic.py::test_one_agent_alone_equals_the_same_agent_in_a_batch_of_five_for_20000_steps``),
    so the experiment engine may split a condition's agents into chunks."""

    def __init__(
        self, configs: OptionCriticConfig | Sequence[OptionCriticConfig], device: str | torch.device = "cpu"
    ) -> None:
        configs = [configs] if isinstance(configs, OptionCriticConfig) else list(configs)
        if not configs:
            raise UserError("need at least one OptionCriticConfig")
        check_batch(configs)
        self.device = _check_device(device)
        self.configs = configs
        cfg = self.cfg = configs[0]
        n = len(configs)
        self.env = ContinuousMazeVectorEnv(
            n,
            cfg.maze,
            observation=cfg.observation,
            reward=cfg.reward,
            max_episode_steps=cfg.max_episode_steps,
            place_cell_radius=cfg.place_cell_radius,
            robot=RobotGeometry(step_length=cfg.step_length),
            autoreset_mode=AutoresetMode.DISABLED,
            copy=False,
        )
        self.observer = PoseObserver(self.env, cfg.place_cell_radius)
        self.obs_dim = self.observer.dim
        self.n_actions = N_ACTIONS
        self.termination = make_termination(cfg, self.observer)

        # Per-agent randomness: the seed alone decides an agent's weights and draws.
        init_rngs, draw_rngs = [], []
        for c in configs:
            init_seq, draw_seq = np.random.SeedSequence(c.seed).spawn(2)
            init_rngs.append(np.random.Generator(np.random.PCG64(init_seq)))
            draw_rngs.append(np.random.Generator(np.random.PCG64(draw_seq)))
        self.params = init_stacked_params(
            init_rngs, self.obs_dim, cfg.n_options, tuple(cfg.hidden), termination=self.termination.has_head
        )
        self.target = self.params.detached_copy()
        self.coef = AgentCoefficients.of(configs)._replace(epsilon_decay=np.array([c.decay for c in configs]))
        """The per-agent coefficients of the agents still training (slot order)."""
        self.optimiser = StackedRMSprop(self.params, self.coef.learning_rate, cfg.rmsprop_alpha, cfg.rmsprop_eps)
        self.replay = PoseReplay(n, cfg.replay_capacity)
        # Each step: [0] ε draw, [1] random option, [2] action, [3] termination, [4:] minibatch indices.
        self.uniforms = UniformStream(draw_rngs, width=4 + cfg.batch_size)
        self.stopping = [
            OptionCriticStopping(
                threshold=c.stop_threshold, patience=c.stop_patience, step_cap=c.cap, counting=c.stop_counting
            )
            for c in configs
        ]

        # The loop's state, one row per agent still training ("slot").
        self.slot_agent = np.arange(n)
        """Agent id (= robot index in the env) of each slot."""
        obs, info = self.env.reset()
        self.obs = obs.copy()
        self.pose = np.concatenate([info["position"], info["heading"][:, None]], axis=1)
        self.option = np.zeros(n, dtype=np.int64)
        self.option_ended = np.ones(n, dtype=np.bool_)
        self.steps = 0
        """Lockstep steps taken by every agent still training (they step together)."""
        horizon = cfg.max_episode_steps
        self.ep_steps = np.zeros(n, dtype=np.int64)
        self.ep_return = np.zeros(n)
        self.ep_options = np.zeros((n, horizon), dtype=np.int64)
        self.ep_ended = np.zeros((n, horizon), dtype=np.bool_)
        self.episode_index = np.zeros(n, dtype=np.int64)
        self.records: list[dict] = []
        self.final_params: dict[int, StackedParams] = {}
        self.use_backend(cfg.backend)

    def use_backend(self, name: str) -> None:
        """Compute the following steps with backend ``name`` (``numba`` or ``torch``); the state is unchanged."""
        if name not in ("numba", "torch"):
            raise UserError(f"backend must be 'numba' or 'torch', got {name!r}")
        self.backend: Backend = (
            NumbaBackend(self.cfg, self.obs_dim, self.n_actions) if name == "numba" else TorchBackend(self.cfg)
        )
        self._bind()

    # ================================================================= the loop, in the pseudocode's order
    @with_flushed_subnormals
    def step(self) -> None:
        """One step of every agent still training (float32 subnormals flushed: :mod:`hrl_teach.subnormals`)."""
        cfg = self.cfg
        u = self.uniforms.next()
        n = self.steps

        # 1. policy over options: a new option where the last one ended (or the episode began)
        epsilon = np.array(
            [
                L.epsilon_schedule(n, *e)  # by math.exp per agent: NumPy's vectorised exp could differ in the last bit
                for e in zip(self.coef.epsilon_start, self.coef.epsilon_min, self.coef.epsilon_decay, strict=True)
            ]
        )
        if self.option_ended.any():
            chosen = self._choose_options(epsilon, u)
            self.option = np.where(self.option_ended, chosen, self.option)

        # 2. intra-option policy: a ~ π(·|s, ω), by inverse CDF with this step's uniform
        probs = self._act.probs[np.arange(len(self.option)), self.option]
        action = np.minimum((np.cumsum(probs, axis=1) < u[:, 2:3]).sum(axis=1), self.n_actions - 1)

        # 3. the environment (every robot steps; those of stopped agents are ignored)
        all_actions = np.zeros(self.env.num_envs, dtype=np.int64)
        all_actions[self.slot_agent] = action
        obs, all_reward, all_terminated, all_truncated, info = self.env.step(all_actions)
        rows = self.slot_agent
        next_obs = obs[rows]  # a copy: the env's buffer is reused
        reward, terminated, truncated = all_reward[rows], all_terminated[rows], all_truncated[rows]
        at_goal = info["at_goal"][rows]
        next_pose = np.concatenate([info["position"][rows], info["heading"][rows, None]], axis=1)

        # 4. remember the transition (terminated: no bootstrap; truncated: bootstrap)
        self.replay.add(self.pose, self.option, reward, next_pose, terminated)

        # 5. learn: the actor every step, the critic every update_frequency steps
        if self.replay.size > cfg.batch_size:
            critic = n % cfg.update_frequency == 0
            self.backend.learn(
                self._act, self._learn_rows(next_obs, action, reward, terminated, u, critic), critic, epsilon
            )
            if n % cfg.freeze_interval == 0:
                self.target.copy_(self.params)

        # 6. episode ends: the robot starts again, and so does the option
        done = terminated | truncated
        s_next, pose_next = next_obs, next_pose
        all_done = all_terminated | all_truncated
        if all_done.any():
            reset_obs, reset_info = self.env.reset(options={"reset_mask": all_done})
            if done.any():
                s_next = next_obs.copy()
                s_next[done] = reset_obs[rows[done]]
                pose_next = next_pose.copy()
                pose_next[done, :2] = reset_info["position"][rows[done]]
                pose_next[done, 2] = reset_info["heading"][rows[done]]

        # 7. option termination at s′, by the updated network (or every step, or the hand-set rule): u < β(s′, ω)
        self._act = self._act_at(s_next)
        slots = np.arange(len(rows))
        ended = (u[:, 3] < self._beta(self._act)[slots, 0, self.option]) | done

        # 8. bookkeeping, then s ← s′
        t = self.ep_steps
        self.ep_options[slots, t] = self.option
        self.ep_ended[slots, t] = ended
        self.ep_steps += 1
        self.ep_return += reward
        self.obs, self.pose, self.option_ended = s_next, pose_next, ended
        self.steps += 1
        if done.any():
            self._finish_episodes(np.flatnonzero(done), at_goal, truncated, epsilon)

    @property
    def finished(self) -> bool:
        """Every agent has stopped (its rule or its step cap)."""
        return not len(self.slot_agent)

    @with_flushed_subnormals
    def advance(self, steps: int | None = None, progress: bool = False) -> OptionCriticTrainer:
        """Step until every agent has stopped, or for at most ``steps`` more lockstep steps; returns self."""
        done_steps = 0
        bar = None
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(total=steps, unit="step")
        while not self.finished and (steps is None or done_steps < steps):
            self.step()
            done_steps += 1
            if bar is not None and done_steps % 1000 == 0:
                bar.update(1000)
                bar.set_postfix(active=len(self.slot_agent))
        if bar is not None:
            bar.close()
        return self

    # ================================================================= the pieces of a step
    def _act_at(self, obs: np.ndarray) -> Act:
        """The online net at the agents' states ``obs (K, dim)`` (through the input floor)."""
        return self.backend.act(SparseRows.from_dense(obs[:, None], self.cfg.input_floor))

    def _beta(self, act: Act) -> np.ndarray:
        """β(s, ·) ``(K, 1, n_options)`` at the states of ``act``, by the termination variant."""
        head = None if act.beta_head is None else act.beta_head[:, None]
        return self.termination.beta(act.x, head)

    def _choose_options(self, epsilon: np.ndarray, u: np.ndarray) -> np.ndarray:
        """ε-greedy on Q_Ω(s, ·) (first maximum on ties), unless the variant chooses (by room)."""
        by_rule = self.termination.room_options(self.pose[:, :2])
        if by_rule is not None:
            return by_rule
        n_options = self.cfg.n_options
        greedy = self._act.q.argmax(axis=1)
        random_option = np.minimum((u[:, 1] * n_options).astype(np.int64), n_options - 1)
        return np.where(u[:, 0] < epsilon, random_option, greedy)

    def _learn_rows(self, next_obs, action, reward, terminated, u, critic: bool) -> LearnRows:
        """Row 0 the current transition, rows 1.. a minibatch from the replay (critic steps), as sparse inputs."""
        cfg = self.cfg
        k = len(self.slot_agent)
        n_rows = 1 + cfg.batch_size if critic else 1
        x_next = SparseRows.from_dense(next_obs[:, None], cfg.input_floor)
        option = np.empty((k, n_rows), dtype=np.int64)
        option[:, 0] = self.option
        rew = np.empty((k, n_rows), dtype=np.float32)
        rew[:, 0] = reward
        alive = np.empty((k, n_rows), dtype=np.float32)  # 1 − terminated
        alive[:, 0] = ~terminated
        x_batch = self._no_rows
        if critic:
            batch = self.replay.sample(u[:, 4:])
            x_batch = self.observer.sparse(batch["pose"], cfg.input_floor)
            x_next = SparseRows.concat(x_next, self.observer.sparse(batch["next_pose"], cfg.input_floor))
            option[:, 1:], rew[:, 1:], alive[:, 1:] = batch["option"], batch["reward"], ~batch["terminated"]
        if self.termination.has_head:  # β(s′, ω) comes from the network, inside the backend
            fixed = np.zeros((k, n_rows), np.float32)
        else:
            fixed = np.take_along_axis(self.termination.beta(x_next, None), option[..., None], axis=-1)[..., 0]
        return LearnRows(self._act.x, x_batch, x_next, option, action.astype(np.int64), rew, alive, fixed)

    def _finish_episodes(self, slots: np.ndarray, at_goal, truncated, epsilon) -> None:
        """Record the finished episodes, feed the stopping rules, retire the agents that stop."""
        stopped = []
        for s in slots:
            agent = int(self.slot_agent[s])
            length = int(self.ep_steps[s])
            options = self.ep_options[s, :length]
            ended = self.ep_ended[s, :length].copy()
            ended[-1] = False  # the episode's end is not the option's: the last run has not completed
            durations = option_durations(options, ended)  # the completed options (the authors' logger)
            runs = option_durations(options, ended, unfinished=True)
            rule = self.stopping[agent]
            rule.update(length)
            cfg = self.configs[agent]
            record = {
                "agent": agent,
                "seed": self.configs[agent].seed,
                "episode": int(self.episode_index[s]),
                "steps": self.steps,
                "length": length,
                "return": float(self.ep_return[s]),
                "reached_goal": bool(at_goal[s]),
                "truncated": bool(truncated[s]),
                "epsilon": float(epsilon[s]),
                "best_length": int(path_length(rule.best, cfg.path_counting)),
                "best_at_step": int(rule.best_at_step),
                "quiet_episodes": int(rule.quiet_episodes),
                "converged": bool(rule.converged),
                "mean_option_length": mean_option_length(durations, cfg.option_length_measure),
                "options_completed": len(durations),
                "mean_option_run": float(runs.mean()),
            }
            usage = np.bincount(options, minlength=self.cfg.n_options)
            record.update({f"usage_{o}": int(usage[o]) for o in range(self.cfg.n_options)})
            self.records.append(record)
            self.episode_index[s] += 1
            self.ep_steps[s] = 0
            self.ep_return[s] = 0.0
            if rule.stopped:
                stopped.append(s)
        if stopped:
            self._retire(np.array(stopped))

    _SLOT_FIELDS = ("slot_agent", "obs", "pose", "option", "option_ended", "ep_steps", "ep_return", "episode_index")

    def _retire(self, stopped_slots: np.ndarray) -> None:
        """Take stopped agents out of every stacked array; keep their final networks for the maps."""
        for s in stopped_slots:
            self.final_params[int(self.slot_agent[s])] = self.params.select([s], requires_grad=False)
        keep = np.setdiff1d(np.arange(len(self.slot_agent)), stopped_slots)
        self.params = self.params.select(keep)
        self.target = self.target.select(keep, requires_grad=False)
        self.optimiser = self.optimiser.select(keep, self.params)
        self.replay.select(keep)
        self.uniforms.select(keep)
        self.coef = self.coef.select(keep)
        for name in self._SLOT_FIELDS:
            setattr(self, name, getattr(self, name)[keep])
        self.ep_options, self.ep_ended = self.ep_options[keep], self.ep_ended[keep]
        self._bind()

    def _bind(self) -> None:
        """Point the backend at the current networks and coefficients; the act forward at the current states."""
        k = len(self.slot_agent)
        self.backend.bind(self.params, self.target, self.optimiser, self.coef)
        self._no_rows = SparseRows(
            np.zeros((k, 0, 1), np.int32), np.zeros((k, 0, 1), np.float32), np.zeros((k, 0), np.int32)
        )
        if k:  # a deterministic function of the weights and the states
            self._act = self._act_at(self.obs)

    # ================================================================= results
    def all_params(self) -> StackedParams:
        """Every agent's network in agent order: the current one, or the final one of a stopped agent."""
        slot_of = {int(a): s for s, a in enumerate(self.slot_agent)}
        parts = []
        for agent in range(len(self.configs)):
            if agent in slot_of:
                parts.append(self.params.select([slot_of[agent]], requires_grad=False))
            else:
                parts.append(self.final_params[agent])
        return StackedParams(*(None if ts[0] is None else torch.cat(ts) for ts in zip(*parts, strict=True)))

    def maps(self, resolution: float = 0.1) -> dict[str, np.ndarray]:
        """The networks evaluated on a grid of positions (heading north) over the maze.

        Returns ``x (nx,)``, ``y (ny,)`` (cell centres), ``free (ny, nx)`` (points off the
        walls), ``greedy_option (K, ny, nx)`` (−1 off the free space), ``q (K, n_options, ny, nx)``,
        ``termination (K, n_options, ny, nx)`` (β by the termination variant: the head, ones,
        or the hand-set 0/1 rule) and ``greedy_action (K, n_options, ny, nx)`` (argmax of each π(·|s, ω)).
        """
        maze = self.env.maze
        x_min, x_max, y_min, y_max = maze.arena
        xs = np.arange(x_min + resolution / 2, x_max, resolution)
        ys = np.arange(y_min + resolution / 2, y_max, resolution)
        gx, gy = np.meshgrid(xs, ys)
        free = np.array([[maze.is_free(x, y) for x in xs] for y in ys])
        poses = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, math.pi / 2)], axis=1)
        params = self.all_params()
        n_agents, n_opt = params.n_agents, self.cfg.n_options
        q = np.empty((n_agents, n_opt, gx.size), dtype=np.float32)
        beta = np.empty_like(q)
        action = np.empty((n_agents, n_opt, gx.size), dtype=np.int64)
        x = SparseRows.from_dense(self.observer(poses)[None], self.cfg.input_floor)
        fixed = None if self.termination.has_head else self.termination.beta(x, None)[0].T
        with torch.no_grad():
            for k in range(n_agents):
                one = params.select([k], requires_grad=False)
                phi = one.features(x)
                q[k] = one.option_values(phi)[0].T.numpy()
                beta[k] = fixed if fixed is not None else one.terminations(phi)[0].T.numpy()
                action[k] = one.all_option_logits(phi)[0].argmax(-1).T.numpy()
        shape = gx.shape
        greedy = np.where(free[None], q.argmax(axis=1).reshape(n_agents, *shape), -1)
        return {
            "x": xs,
            "y": ys,
            "free": free,
            "greedy_option": greedy,
            "q": q.reshape(n_agents, n_opt, *shape),
            "termination": beta.reshape(n_agents, n_opt, *shape),
            "greedy_action": action.reshape(n_agents, n_opt, *shape),
        }

    def results(self, maps: bool = True, resolution: float = 0.1) -> TrainingResults:
        """Episodes and per-agent summaries as DataFrames, the maps as ``arrays`` (``maps=False`` skips them)."""
        columns = _EPISODE_COLUMNS + [f"usage_{o}" for o in range(self.cfg.n_options)]
        episodes = pd.DataFrame(self.records, columns=columns)
        active = {int(a) for a in self.slot_agent}
        rows = []
        for agent, (cfg, rule) in enumerate(zip(self.configs, self.stopping, strict=True)):
            mine = episodes[episodes["agent"] == agent]
            row = {"agent": agent}
            row.update({name: getattr(cfg, name) for name in PER_AGENT_FIELDS})
            row.update(
                {
                    "maze": cfg.maze,
                    "termination": cfg.termination,
                    "stopped": agent not in active,
                    "converged": bool(rule.converged),
                    "convergence_steps": int(rule.total_steps) if agent not in active else self.steps,
                    "best_length": float(path_length(rule.best, cfg.path_counting)),
                    "best_at_step": int(rule.best_at_step),
                    "episodes": len(mine),
                    "mean_option_length": float(mine["mean_option_length"].mean()) if len(mine) else math.nan,
                    "mean_option_run": float(mine["mean_option_run"].mean()) if len(mine) else math.nan,
                }
            )
            rows.append(row)
        return TrainingResults(
            episodes=episodes, agents=pd.DataFrame(rows), arrays=self.maps(resolution) if maps else {}
        )

    # ================================================================= checkpoints
    _LOOP_FIELDS = (*_SLOT_FIELDS, "steps", "ep_options", "ep_ended")

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue exactly (tensors, arrays, numbers; see :mod:`hrl_teach.deep.checkpoints`)."""
        return {
            "params": list(self.params),
            "target": list(self.target),
            "optimiser": self.optimiser.state_dict(),
            "replay": self.replay.state_dict(),
            "uniforms": self.uniforms.state_dict(),
            "stopping": list(self.stopping),
            "loop": {name: getattr(self, name) for name in self._LOOP_FIELDS},
            "coef": self.coef._asdict(),
            "records": self.records,
            "final_params": {a: list(p) for a, p in self.final_params.items()},
            "env": self.env.get_state(),
        }

    def save(self, path: str | Path) -> Path:
        """Write the whole trainer state to ``path``; loading it runs no code (:mod:`hrl_teach.deep.checkpoints`)."""
        return write_checkpoint(path, CHECKPOINT_FORMAT, self.configs, self.state_dict())

    @classmethod
    def load(cls, path: str | Path, device: str | torch.device = "cpu") -> OptionCriticTrainer:
        """A trainer restored from :meth:`save`; stepping it continues the saved run exactly.

        A damaged file or one of another format raises :class:`~hrl_teach.errors.UserError`.
        """
        saved, state = read_checkpoint(path, CHECKPOINT_FORMAT, classes=(OptionCriticStopping,))
        try:
            configs = [config_from_json(OptionCriticConfig, c) for c in saved]
            new = cls(configs, device=device)
            for name, value in state["loop"].items():
                setattr(new, name, value)
            new.params = StackedParams(
                *(
                    None if t is None else t.detach().clone().requires_grad_(i > 0)
                    for i, t in enumerate(state["params"])
                )
            )
            new.target = StackedParams(*state["target"])
            new.optimiser = StackedRMSprop(new.params, state["optimiser"]["lr"], configs[0].rmsprop_alpha)
            new.optimiser.load_state_dict(state["optimiser"])
            new.replay = PoseReplay.from_state_dict(state["replay"])
            new.uniforms = UniformStream.from_state_dict(state["uniforms"])
            new.stopping = state["stopping"]
            new.coef = AgentCoefficients(**state["coef"])
            new.records = state["records"]
            new.final_params = {int(a): StackedParams(*p) for a, p in state["final_params"].items()}
            new.env.set_state(state["env"])
        except (KeyError, TypeError, ValueError, RuntimeError) as error:
            if isinstance(error, UserError):
                raise UserError(
                    f"{path} holds settings this version refuses ({error}); delete it to start over"
                ) from None
            raise UserError(
                f"{path} is an incomplete Option-Critic checkpoint ({error!r}); delete it to start over"
            ) from None
        new._bind()
        return new


def train_option_critic(
    configs: OptionCriticConfig | Sequence[OptionCriticConfig], max_steps: int | None = None, maps: bool = True
) -> TrainingResults:
    """Train the agents of ``configs`` together until each has stopped (or ``max_steps``); return the results."""
    return OptionCriticTrainer(configs).advance(max_steps).results(maps=maps)
