r"""One episode of a trained Option-Critic agent, without learning, as data.

Training episodes mix learning with exploration (ε starts at 1 and decays over 50,000
steps), so to *look* at what an agent learned we run it once more with its weights frozen:
the policy over options ε-greedy on ``Q_Ω(s, ·)`` (``epsilon=0``: greedy), each action
the option's most likely one (``actions="greedy"``) or drawn from ``π(·|s, ω)``
(``"sample"``), and each option's end drawn from ``β(s′, ω)`` (``terminations="sample"``)
or decided by ``β(s′, ω) > 1/2`` (``"threshold"``). All random draws come from one
``numpy.random.Generator`` seeded by ``seed``, so a rollout is a deterministic function
of the weights, the settings and the seed.

The loop is the trainer's (:meth:`hrl_teach.deep.OptionCriticTrainer.step`) without the
learning::

    s ← reset();  ω ← ε-greedy(Q_Ω(s, ·))
    repeat
        a ← argmax π(·|s, ω)   (or a ~ π(·|s, ω))
        s′, r, terminated, truncated ← env.step(a)
        if not (terminated or truncated):
            ended ← u < β(s′, ω)   (or β(s′, ω) > 1/2)
            if ended:  ω ← ε-greedy(Q_Ω(s′, ·))      (may pick ω again)
        s ← s′
    until terminated or truncated

The network is evaluated with the trainer's public pieces (:class:`~hrl_teach.deep.networks.StackedParams`,
its input floor, its softmax temperature) and the trainer's termination variant
(:mod:`hrl_teach.deep.oc_terminations`: the β head, β ≡ 1, or the hand-set rule, whose
options are then chosen by room when ``handset_option_choice="room"``).

:class:`Rollout` holds the episode step by step: ``positions[t]`` is where the robot was
before step ``t`` (``positions[-1]`` where it ended), ``options[t]`` the option that chose
``actions[t]``, and ``terminations[t]`` whether that option ended on arriving at
``positions[t + 1]`` (the next option, perhaps the same one, chooses ``actions[t + 1]``).
The episode's last step ends every option but is not counted as a termination.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from hrl_teach.deep.networks import SparseRows, StackedParams
from hrl_teach.deep.oc_config import OptionCriticConfig
from hrl_teach.deep.oc_terminations import make_termination
from hrl_teach.deep.option_critic import OptionCriticTrainer
from hrl_teach.deep.replay import PoseObserver
from hrl_teach.envs.continuous import ContinuousMaze, ContinuousMazeVectorEnv
from hrl_teach.envs.mazes import RobotGeometry
from hrl_teach.metrics import option_durations

__all__ = ["ACTION_MODES", "TERMINATION_MODES", "Rollout", "rollout", "rollout_params"]

#: How :func:`rollout` picks an action: the option's most likely one, or a draw from π(·|s, ω).
ACTION_MODES = ("greedy", "sample")
#: How :func:`rollout` decides that an option ends at s′: a draw u < β(s′, ω), or β(s′, ω) > 1/2.
TERMINATION_MODES = ("sample", "threshold")


@dataclass(frozen=True)
class Rollout:
    """One episode of a frozen Option-Critic agent, step by step (T steps)."""

    positions: np.ndarray
    """``(T + 1, 2)`` robot positions in metres: before each step, then where the episode ended."""
    headings: np.ndarray
    """``(T + 1,)`` headings in radians, aligned with ``positions``."""
    options: np.ndarray
    """``(T,)`` the option that chose each action."""
    actions: np.ndarray
    """``(T,)`` the actions (0 east, 1 north-east, ..., 7 south-east)."""
    rewards: np.ndarray
    """``(T,)`` the rewards."""
    blocked: np.ndarray
    """``(T,)`` bool: the environment refused the move (a wall within 0.5 m ahead); the robot stayed where it was."""
    terminations: np.ndarray
    """``(T,)`` bool: the option of step t ended on arriving at ``positions[t + 1]`` (False on the last step)."""
    beta: np.ndarray
    """``(T,)`` β(s′, ω) of the running option at the state each step arrived in (1 for ``every_step``, 0/1 for
    ``handset``)."""
    q: np.ndarray
    """``(T, n_options)`` Q_Ω(s, ·) at the state of each step."""
    reached_goal: bool
    """The episode ended at the goal (``terminated``)."""
    truncated: bool
    """The episode ran into the step limit."""
    n_options: int
    """How many options the agent has."""

    @property
    def length(self) -> int:
        """Number of steps T."""
        return int(self.actions.shape[0])

    @property
    def total_return(self) -> float:
        """Sum of the rewards (undiscounted)."""
        return float(self.rewards.sum())

    @property
    def n_terminations(self) -> int:
        """How many times an option ended before the episode did."""
        return int(self.terminations.sum())

    @property
    def stuck_from(self) -> int | None:
        """The first step from which every move was refused to the end (the robot never moved again), or None.

        With place-cell observations a refused move leaves the observation as it was, so an agent that chooses
        greedily (``epsilon=0``, ``actions="greedy"``) and is refused once is refused for ever: the same state
        gives the same greedy option and the same action.
        """
        if self.length == 0 or not self.blocked[-1]:
            return None
        moving = np.flatnonzero(~self.blocked)
        return int(moving[-1]) + 1 if moving.size else 0

    @property
    def switches(self) -> np.ndarray:
        """``(T − 1,)`` bool: the option of step t + 1 differs from the option of step t."""
        return self.options[1:] != self.options[:-1]

    @property
    def termination_points(self) -> np.ndarray:
        """``(n_terminations, 2)`` positions where an option ended (the states s′ of those steps)."""
        return self.positions[1:][self.terminations]

    @property
    def option_lengths(self) -> np.ndarray:
        """Durations of the completed options, as the trainer's ``mean_option_length`` counts them.

        The option still running when the episode ends is not among them (see
        :func:`~hrl_teach.metrics.option_durations`); :attr:`option_runs` counts it.
        """
        return option_durations(self.options, self.terminations)

    @property
    def option_runs(self) -> np.ndarray:
        """Durations of every option run, the one the episode's end cut off included (``mean_option_run``)."""
        return option_durations(self.options, self.terminations, unfinished=True)

    @property
    def usage(self) -> np.ndarray:
        """``(n_options,)`` steps taken by each option."""
        return np.bincount(self.options, minlength=self.n_options)


def _check_mode(name: str, value: str, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ValueError(f"{name} must be one of {allowed}, got {value!r}")


def rollout(
    trainer: OptionCriticTrainer,
    agent: int = 0,
    *,
    epsilon: float = 0.0,
    actions: str = "greedy",
    terminations: str = "sample",
    seed: int = 0,
    max_steps: int | None = None,
    start: tuple[float, float] | None = None,
    heading: float | None = None,
) -> Rollout:
    """One episode of agent ``agent`` of ``trainer`` with its current (or final) weights, without learning.

    The trainer is not changed: its network is read through :meth:`OptionCriticTrainer.all_params`
    and the episode runs in a fresh :class:`~hrl_teach.envs.ContinuousMaze` built from the
    agent's config. See :func:`rollout_params` for the arguments.
    """
    n = len(trainer.configs)
    if not 0 <= agent < n:
        raise ValueError(f"agent must lie in [0, {n}), got {agent}")
    params = trainer.all_params().select([agent], requires_grad=False)
    return rollout_params(
        trainer.configs[agent],
        params,
        epsilon=epsilon,
        actions=actions,
        terminations=terminations,
        seed=seed,
        max_steps=max_steps,
        start=start,
        heading=heading,
    )


def rollout_params(
    config: OptionCriticConfig,
    params: StackedParams,
    *,
    epsilon: float = 0.0,
    actions: str = "greedy",
    terminations: str = "sample",
    seed: int = 0,
    max_steps: int | None = None,
    start: tuple[float, float] | None = None,
    heading: float | None = None,
) -> Rollout:
    """One episode of the network ``params`` (one agent: ``params.n_agents == 1``) under ``config``, no learning.

    Args:
        config: the agent's settings (maze, observation, reward, termination variant, temperature, input floor).
        params: its network, e.g. ``trainer.all_params().select([k])``, or weights set by hand.
        epsilon: ε of the policy over options (0: always the greedy option, first maximum on ties).
        actions: ``"greedy"`` (argmax π(·|s, ω), first maximum on ties) or ``"sample"``.
        terminations: ``"sample"`` (ω ends when u < β(s′, ω)) or ``"threshold"`` (when β(s′, ω) > 1/2).
        seed: seeds the generator of every random draw.
        max_steps: step limit (default the config's ``max_episode_steps``); reaching it truncates.
        start, heading: start pose (default the maze's).
    """
    _check_mode("actions", actions, ACTION_MODES)
    _check_mode("terminations", terminations, TERMINATION_MODES)
    if not 0.0 <= epsilon <= 1.0:
        raise ValueError(f"epsilon must lie in [0, 1], got {epsilon!r}")
    if params.n_agents != 1:
        raise ValueError(f"params must hold one agent, got {params.n_agents}; use params.select([k])")
    n_options = int(params.wq.shape[2])
    if n_options != config.n_options:
        raise ValueError(f"the network has {n_options} options, the config {config.n_options}")
    observer = PoseObserver(
        ContinuousMazeVectorEnv(
            1, config.maze, observation=config.observation, place_cell_radius=config.place_cell_radius
        ),
        config.place_cell_radius,
    )
    variant = make_termination(config, observer)
    if variant.has_head and params.wb is None:
        raise ValueError(
            f"termination={config.termination!r} needs a network with a termination head (params.wb is None)"
        )
    horizon = config.max_episode_steps if max_steps is None else int(max_steps)
    if horizon < 1:
        raise ValueError(f"max_steps must be a positive integer, got {max_steps!r}")

    env = ContinuousMaze(
        config.maze,
        observation=config.observation,
        reward=config.reward,
        max_episode_steps=horizon,
        place_cell_radius=config.place_cell_radius,
        robot=RobotGeometry(step_length=config.step_length),
    )
    reset_options = {}
    if start is not None:
        reset_options["start"] = start
    if heading is not None:
        reset_options["heading"] = heading
    obs, info = env.reset(options=reset_options or None)

    def evaluate(o: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Q_Ω(s, ·), β(s, ·) (by the termination variant) and π(·|s, ·) ``(n_options, A)`` at observation ``o``."""
        x = SparseRows.from_dense(o[None, None], config.input_floor)
        with torch.no_grad():
            phi = params.features(x)
            q = params.option_values(phi)[0, 0].numpy().astype(np.float64)
            logits = params.all_option_logits(phi)[0, 0].double() / config.temperature
            probs = torch.softmax(logits, dim=-1).numpy()
            head = params.terminations(phi).numpy() if variant.has_head else None
            beta = variant.beta(x, head)[0, 0].astype(np.float64)
        return q, beta, probs

    rng = np.random.default_rng(seed)

    def choose(q: np.ndarray, position: np.ndarray) -> int:
        by_rule = variant.room_options(position)
        if by_rule is not None:
            return int(by_rule)
        if epsilon > 0.0 and rng.random() < epsilon:
            return int(rng.integers(n_options))
        return int(np.argmax(q))

    positions = [info["position"].copy()]
    headings = [info["heading"]]
    options, acts, rewards, blocked, ended, betas, qs = [], [], [], [], [], [], []
    q, beta, probs = evaluate(obs)
    option = choose(q, positions[0])
    terminated = truncated = False
    while not (terminated or truncated):
        row = probs[option]
        if actions == "greedy":
            action = int(np.argmax(row))
        else:
            # inverse CDF, as the trainer draws: the first action whose cumulative probability reaches u
            action = int(min(np.searchsorted(np.cumsum(row), rng.random(), side="left"), row.size - 1))
        options.append(option)
        acts.append(action)
        qs.append(q)
        obs, reward, terminated, truncated, info = env.step(action)
        positions.append(info["position"].copy())
        headings.append(info["heading"])
        rewards.append(reward)
        blocked.append(info["blocked"])
        q, beta, probs = evaluate(obs)
        b = float(beta[option])
        betas.append(b)
        stop = False
        if not (terminated or truncated):
            stop = (rng.random() < b) if terminations == "sample" else b > 0.5
            if stop:
                option = choose(q, positions[-1])
        ended.append(stop)

    return Rollout(
        positions=np.array(positions, dtype=np.float64),
        headings=np.array(headings, dtype=np.float64),
        options=np.array(options, dtype=np.int64),
        actions=np.array(acts, dtype=np.int64),
        rewards=np.array(rewards, dtype=np.float64),
        blocked=np.array(blocked, dtype=np.bool_),
        terminations=np.array(ended, dtype=np.bool_),
        beta=np.array(betas, dtype=np.float64),
        q=np.array(qs, dtype=np.float64).reshape(-1, n_options),
        reached_goal=bool(terminated),
        truncated=bool(truncated and not terminated),
        n_options=n_options,
    )
