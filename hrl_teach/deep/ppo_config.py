"""PPO's configuration: every setting a documented field, the presets ``paper`` and ``fairis``, and
the ε-random exploration rule (docs/paper_setup.md §7, §10).

The trainer that runs a config is :class:`hrl_teach.deep.ppo.PPOTrainer`; the table of which
setting comes from where is in :mod:`hrl_teach.deep.ppo`'s docstring.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from itertools import pairwise
from typing import Any

import numpy as np
import torch

from hrl_teach.deep.ppo_networks import INITIALISATIONS, MODEL_SIZES
from hrl_teach.envs.mazes import RobotGeometry, resolve_maze
from hrl_teach.errors import UserError

__all__ = [
    "AGENT_FIELDS",
    "PPO_PRESETS",
    "EpsilonSchedule",
    "PPOConfig",
    "epsilon_schedule_for",
    "explore_or_sample",
    "ppo_preset",
]


@dataclass(frozen=True)
class PPOConfig:
    """One PPO agent: its environment, network, update settings, exploration, stopping rule and seed.

    Defaults are the paper's where it gives them (docs/paper_setup.md §7: Adam 3e-4, clip 0.2, λ 0.95,
    γ 0.99, 4 epochs, minibatch 32, the network V4) and Stable-Baselines3's PPO defaults
    elsewhere (n_steps 2048, vf_coef 0.5, ent_coef 0, max_grad_norm 0.5, Adam ε 1e-5,
    per-minibatch advantage normalisation). The ε thresholds are our choice (see
    :class:`EpsilonSchedule`). These defaults are the preset ``"paper"``; the preset
    ``"fairis"`` (:func:`ppo_preset`) switches every difference docs/paper_setup.md §10 found in
    the authors' PPO to what their code did (see :data:`PPO_PRESETS`). Each field's docstring
    names its fairis value where it differs.
    """

    # --- environment
    maze: str = "four_rooms"
    """A maze name of :data:`hrl_teach.envs.mazes.MAZE_NAMES`."""
    observation: str = "place_cells"
    """What the networks see (docs/paper_setup.md §3): ``"place_cells"`` (default), ``"xy"``, ``"lidar"``, or parts
    joined by ``+``."""
    reward: str = "paper"
    """Reward preset (docs/paper_setup.md §4, :data:`hrl_teach.envs.rewards.REWARD_PRESETS`): ``"paper"`` (time limit is
    truncation), ``"fairis"`` (the OC code's, time limit terminal) or ``"fairis_ppo"`` (the authors' PPO
    environment, §10: −1 per step, −2 blocked, +100 at the goal, 0 at the time limit, which counts as done;
    fairis preset)."""
    max_episode_steps: int | None = 1000
    """Horizon of an episode, reported by the env as truncation (docs/paper_setup.md §1: 1000; the authors' PPO,
    §10: 2500)."""
    place_cell_radius: float = 0.4
    """Place-cell radius r in metres (docs/paper_setup.md §3)."""
    step_length: float = 0.5
    """Metres of one unobstructed move (:class:`~hrl_teach.envs.mazes.RobotGeometry`): the code asks for 0.5,
    Webots drove 0.40–0.45 (§10); fairis 0.42, the middle of that range."""

    # --- network
    hidden: tuple[int, ...] = MODEL_SIZES["V4"]
    """Hidden widths of both actor and critic; the paper's sizes are ``MODEL_SIZES["V1"]`` … ``["V4"]``."""

    # --- PPO
    n_steps: int = 2048
    """The update interval: steps collected per agent before each update (SB3 default 2048: the rollout);
    with ``memory="windows"`` the new steps added to the memory between updates (fairis 5, the authors' N)."""
    memory: str = "rollout"
    """What an update learns from. ``"rollout"``: the last ``n_steps`` steps, then they are dropped (a rollout
    buffer, SB3). ``"windows"`` (fairis): the authors' memory of §10 (:mod:`hrl_teach.deep.ppo_authors`):
    windows of ``window_length`` steps ending at episode ends plus the ``recent_windows`` most recent ones,
    ``batch_size`` windows per minibatch, and the last ``carried_endings`` episode endings of
    ``carried_steps`` steps kept for the next update; values V(s_t) are those stored when the step was taken."""
    window_length: int = 20
    """Steps per window (``memory="windows"`` only; the authors': 20)."""
    recent_windows: int = 10
    """Recent windows per update, ``range(max(0, n − R·L), n, L)`` (``memory="windows"`` only; the authors' 10)."""
    carried_endings: int = 8
    """Episode endings carried into the next update (``memory="windows"`` only; the authors': 8; 0 keeps none)."""
    carried_steps: int = 9
    """Steps of each carried ending, the episode's last step included (``memory="windows"`` only; the authors': 9)."""
    batch_size: int = 32
    """Minibatch size, per agent (paper); with ``memory="windows"`` windows per minibatch (the authors': 32)."""
    n_epochs: int = 4
    """Passes over the rollout per update (paper)."""
    learning_rate: float = 3e-4
    """Adam step size (paper); shared by a batch (one optimiser over the stacked parameters)."""
    adam_eps: float = 1e-5
    """Adam's ε (SB3's value for PPO; fairis 1e-8, PyTorch's default, which the authors' Adams used)."""
    init: str = "orthogonal"
    """Initial weights (:mod:`hrl_teach.deep.ppo_networks`): ``"orthogonal"`` (SB3's gains √2 / 0.01 / 1, zero
    biases) or ``"torch"`` (fairis: ``nn.Linear``'s own uniform ±1/√fan_in, what the authors' networks got)."""
    gae: str = "episodic"
    """Advantage estimator: ``"episodic"`` (:func:`~hrl_teach.deep.ppo_losses.gae_advantages`: cut at every
    episode end, truncations bootstrapped) or ``"leaky"`` (fairis,
    :func:`~hrl_teach.deep.ppo_losses.leaky_gae_advantages`: the sum runs on across episode ends, only the
    bootstrap is cut, the last transition gets advantage 0)."""
    gamma: float = 0.99
    """Discount γ (paper)."""
    gae_lambda: float = 0.95
    """GAE's λ (paper)."""
    clip_range: float = 0.2
    """PPO's clip ε on the probability ratio (paper)."""
    normalize_advantage: bool = True
    """Normalise advantages to mean 0, std 1 within each minibatch (SB3 default; fairis False)."""
    vf_coef: float = 0.5
    """Weight of the value loss (SB3 default; the ½ of a squared error)."""
    ent_coef: float = 0.0
    """Weight of the entropy bonus (SB3 default 0: exploration comes from ε)."""
    max_grad_norm: float = 0.5
    """Clip each agent's gradient to this global norm (SB3 default); ``inf`` disables clipping (fairis)."""

    # --- exploration (docs/paper_setup.md §7)
    epsilon_levels: tuple[float, ...] = (0.9, 0.8, 0.5, 0.2)
    """Probabilities of a uniformly random action, in the order they are used."""
    epsilon_thresholds: tuple[float, ...] = (500.0, 200.0, 100.0)
    """ε moves from level i to i + 1 once the ``epsilon_statistic`` of the last ``epsilon_window`` episodes is
    below this (fairis 1500, 750, 150: the authors' thresholds, §10)."""
    epsilon_window: int | tuple[int, ...] = 20
    """Episodes the ε decision looks at: one number for every level, or one per threshold (fairis (4, 5, 5))."""
    epsilon_statistic: str = "mean"
    """``"mean"`` or ``"max"`` (fairis: the longest of the last episodes) of the window's episode lengths."""
    epsilon_restart: bool = True
    """Count only episodes played at the current level (the window starts afresh at each step down); fairis
    False: the last episodes, whatever ε they were played with."""
    epsilon_min_episodes: int = 0
    """No step down before this many episodes in all (fairis 6: "after more than 5 episodes")."""
    epsilon_decay: float = 1.0
    """After every random action ε ← ε·c with this c (1 = never; the paper's text, "a random action is chosen and
    ε is decayed", matches a commented-out line of the authors' script, so fairis keeps 1). A step down of the
    level rule sets ε to the smaller of the decayed ε and the new level."""
    random_action_logp: str = "policy"
    """Behaviour log-probability stored for a random (ε) action: ``"policy"`` (log π(a | s), so the ratio starts
    at 1) or ``"uniform"`` (fairis: log(1/8), what the authors' script stored)."""

    # --- stopping (docs/paper_setup.md §8)
    stop_threshold: int = 50
    """PPO stops when the last ``stop_window`` episodes were all shorter than this many steps."""
    stop_window: int = 20
    """Episodes the stopping rule looks back on."""
    step_cap: int = 500_000
    """Stop regardless after this many environment steps (the paper: 500,000; the authors' OC code: 350,000;
    fairis 1,000,000: PPO V1 averaged 980,848 steps, so the authors' PPO cap was at least about 1 M, §10)."""

    # --- randomness
    seed: int = 0
    """Seeds the agent's initial weights and every random number it draws."""

    # --- where the arithmetic runs
    device: str = "cpu"
    """Torch device of the networks, the optimiser and the update (``"cpu"``, ``"cuda"``, ``"cuda:1"``, …); the
    environment and the random numbers stay on the CPU, so a run's random draws do not depend on it."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "hidden", tuple(int(h) for h in self.hidden))
        object.__setattr__(self, "epsilon_levels", tuple(float(e) for e in self.epsilon_levels))
        object.__setattr__(self, "epsilon_thresholds", tuple(float(e) for e in self.epsilon_thresholds))
        if not isinstance(self.epsilon_window, (int, np.integer)):
            object.__setattr__(self, "epsilon_window", tuple(self.epsilon_window))
        positive = ("n_steps", "batch_size", "n_epochs", "stop_threshold", "stop_window", "window_length")
        for name in (*positive, "recent_windows", "carried_steps"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise ValueError(f"PPOConfig.{name} must be a positive integer, got {value!r}")
        for name in ("carried_endings", "epsilon_min_episodes"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
                raise UserError(f"PPOConfig.{name} must be an integer ≥ 0, got {value!r}")
        for name, allowed in _CHOICES.items():
            if getattr(self, name) not in allowed:
                raise UserError(f"PPOConfig.{name} must be one of {list(allowed)}, got {getattr(self, name)!r}")
        if not 0.0 < self.epsilon_decay <= 1.0:
            raise UserError(f"PPOConfig.epsilon_decay must lie in (0, 1] (1: no decay), got {self.epsilon_decay!r}")
        RobotGeometry(step_length=self.step_length)  # a bad length raises, naming the field
        try:
            torch.device(self.device)
        except (RuntimeError, TypeError) as error:
            raise UserError(f"PPOConfig.device {self.device!r} is not a torch device; use 'cpu' or 'cuda'") from error
        if isinstance(self.step_cap, bool) or not isinstance(self.step_cap, (int, np.integer)) or self.step_cap < 1:
            raise ValueError(f"PPOConfig.step_cap must be a positive integer, got {self.step_cap!r}")
        if isinstance(self.maze, str):
            resolve_maze(self.maze)  # a name or a .json path; an unknown name raises MazeError listing the mazes
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise ValueError(f"PPOConfig.seed must be an integer ≥ 0, got {self.seed!r}")
        if not self.hidden or min(self.hidden) < 1:
            raise ValueError(f"PPOConfig.hidden must be one or more positive widths, got {self.hidden!r}")
        for name in ("learning_rate", "adam_eps", "max_grad_norm"):
            if not getattr(self, name) > 0:
                raise ValueError(f"PPOConfig.{name} must be positive, got {getattr(self, name)!r}")
        for name in ("gamma", "gae_lambda"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"PPOConfig.{name} must lie in [0, 1], got {getattr(self, name)!r}")
        if not 0.0 < self.clip_range < 1.0:
            raise ValueError(f"PPOConfig.clip_range must lie in (0, 1), got {self.clip_range!r}")
        if self.vf_coef < 0 or self.ent_coef < 0:
            raise ValueError(f"PPOConfig.vf_coef and ent_coef must be ≥ 0, got {self.vf_coef!r}, {self.ent_coef!r}")
        epsilon_schedule_for(self)  # validates the ε rule


#: The string-valued switches and what each allows.
_CHOICES: dict[str, tuple[str, ...]] = {
    "memory": ("rollout", "windows"),
    "gae": ("episodic", "leaky"),
    "init": INITIALISATIONS,
    "epsilon_statistic": ("mean", "max"),
    "random_action_logp": ("policy", "uniform"),
}


def epsilon_schedule_for(config: PPOConfig) -> EpsilonSchedule:
    """The ε rule of a config."""
    return EpsilonSchedule(
        levels=config.epsilon_levels,
        thresholds=config.epsilon_thresholds,
        window=config.epsilon_window,
        statistic=config.epsilon_statistic,
        restart=config.epsilon_restart,
        min_episodes=config.epsilon_min_episodes,
        decay=config.epsilon_decay,
    )


#: Fields that may differ between the agents of one batch; every other field must agree.
AGENT_FIELDS: tuple[str, ...] = (
    "seed",
    "gamma",
    "gae_lambda",
    "clip_range",
    "vf_coef",
    "ent_coef",
    "max_grad_norm",
    "epsilon_levels",
    "epsilon_thresholds",
    "epsilon_window",
    "epsilon_statistic",
    "epsilon_restart",
    "epsilon_min_episodes",
    "epsilon_decay",
    "random_action_logp",
    "stop_threshold",
    "stop_window",
    "step_cap",
)


@dataclass
class EpsilonSchedule:
    """The probability ε of a random action, stepping down as episodes get shorter (docs/paper_setup.md §7).

    ε starts at ``levels[0]``; once ``window`` consecutive episodes played at level i have a
    mean length below ``thresholds[i]``, ε moves to ``levels[i + 1]`` and the window starts
    afresh. It never goes back up. Fed one episode at a time, like the stopping rules.

    The default thresholds (500, 200, 100 steps) are our choice, neither the paper's text
    nor its code gives them. They sit between what a random walk does and what a perfect
    policy does *at that ε* (a greedy policy on the maze's true distance-to-goal, mixed with
    ε random actions; ``scripts/check_ppo_learning.py --oracle`` measures it). Mean episode
    lengths in steps, one-room large obstacle / small obstacles / four rooms:

    ============  =====================  ============================
    ε             perfect policy at ε    threshold to leave this ε
    ============  =====================  ============================
    1.0 (random)  670 / 640 / 930        —
    0.9           200 / 180 / 320        500 (half the horizon)
    0.8           100 /  80 / 150        200
    0.5            38 /  30 /  53        100
    0.2            23 /  18 /  32        — (the stopping rule: 20 episodes under 50)
    ============  =====================  ============================

    So each step down is reachable by a good-enough policy, random behaviour alone does not
    take it, and at the last level a perfect policy passes the stopping rule.

    The general rule (the defaults give the one above): at level i, after at least
    ``min_episodes`` episodes in all, ε steps down when ``statistic`` (``"mean"`` or ``"max"``)
    of the last ``w_i`` episode lengths is below ``thresholds[i]``, where ``w_i`` is ``window``
    (or ``window[i]``, one per threshold); with ``restart`` only episodes played at level i count.
    The authors' rule (docs/paper_setup.md §10, preset ``fairis``): ``max`` over windows
    (4, 5, 5) below (1500, 750, 150), not restarted, after more than 5 episodes. Independently,
    :meth:`random_action` multiplies ε by ``decay`` after every random action (the per-random-
    action decay ε ← ε·c of the paper's text); a step down then sets ε to the smaller of the
    decayed ε and the new level.
    """

    levels: tuple[float, ...] = (0.9, 0.8, 0.5, 0.2)
    """ε at each level, non-increasing, in [0, 1]."""
    thresholds: tuple[float, ...] = (500.0, 200.0, 100.0)
    """Episode length (steps) that moves level i to i + 1; one fewer than ``levels``."""
    window: int | tuple[int, ...] = 20
    """Episodes the decision looks at: one number, or one per threshold."""
    statistic: str = "mean"
    """``"mean"`` or ``"max"`` of the window's lengths, compared with the threshold."""
    restart: bool = True
    """Only episodes played at the current level count (the window starts afresh at each step down)."""
    min_episodes: int = 0
    """No step down before this many episodes in all."""
    decay: float = 1.0
    """ε ← ε·decay after every random action (1: ε changes only by level)."""
    level: int = field(default=0, init=False)
    """Index of the current level."""
    recent: list[int] = field(default_factory=list, init=False)
    """Lengths of the last episodes that count (at most the largest window)."""
    episodes: int = field(default=0, init=False)
    """Episodes recorded in all."""
    value: float = field(default=math.nan, init=False)
    """The current ε (the level's, or less after per-random-action decay)."""

    def __post_init__(self) -> None:
        levels, thresholds = tuple(self.levels), tuple(self.thresholds)
        if not levels or any(not 0.0 <= e <= 1.0 for e in levels):
            raise ValueError(f"epsilon levels must be one or more probabilities in [0, 1], got {levels!r}")
        if any(b > a for a, b in pairwise(levels)):
            raise ValueError(f"epsilon levels must not increase, got {levels!r}")
        if len(thresholds) != len(levels) - 1:
            raise ValueError(
                f"need one threshold fewer than levels ({len(levels)} levels), got {len(thresholds)}: {thresholds!r}"
            )
        if any(t <= 0 for t in thresholds):
            raise ValueError(f"epsilon thresholds must be positive episode lengths, got {thresholds!r}")
        windows = (self.window,) if isinstance(self.window, (int, np.integer)) else tuple(self.window)
        if not windows or any(isinstance(w, bool) or not isinstance(w, (int, np.integer)) or w < 1 for w in windows):
            raise ValueError(f"epsilon window must be a positive integer or one per threshold, got {self.window!r}")
        if len(windows) > 1 and len(windows) != len(thresholds):
            raise ValueError(
                f"epsilon window needs one entry per threshold ({len(thresholds)}), got {len(windows)}: {self.window!r}"
            )
        if self.statistic not in _STATISTICS:
            raise ValueError(f"epsilon statistic must be one of {sorted(_STATISTICS)}, got {self.statistic!r}")
        if not 0.0 < self.decay <= 1.0:
            raise ValueError(f"epsilon decay must lie in (0, 1], got {self.decay!r}")
        self.value = float(levels[0])

    @property
    def epsilon(self) -> float:
        """The current probability of a random action."""
        return float(self.value)

    def _window_at(self, level: int) -> int:
        return int(self.window) if isinstance(self.window, (int, np.integer)) else int(self.window[level])

    def update(self, episode_length: int) -> float:
        """Record an episode (played at the current ε); returns ε for the next episode."""
        keep = self._window_at(0) if isinstance(self.window, (int, np.integer)) else max(self.window)
        self.recent = [*self.recent, int(episode_length)][-keep:]
        self.episodes += 1
        if self.level < len(self.thresholds):
            w = self._window_at(self.level)
            if (
                len(self.recent) >= w
                and self.episodes >= self.min_episodes
                and _STATISTICS[self.statistic](self.recent[-w:]) < self.thresholds[self.level]
            ):
                self.level += 1
                self.value = min(self.value, float(self.levels[self.level]))
                if self.restart:
                    self.recent = []
        return self.epsilon

    def random_action(self) -> float:
        """Record a random action: ε ← ε·decay; returns the new ε."""
        self.value *= self.decay
        return self.epsilon


#: The statistics an ε decision may use, on a list of episode lengths.
_STATISTICS: dict[str, Any] = {"mean": lambda x: float(np.mean(x)), "max": lambda x: float(max(x))}


#: The presets over :class:`PPOConfig`: ``"paper"`` (the defaults: the paper's text, SB3 where it is silent,
#: clean Gymnasium semantics) and ``"fairis"`` (what the authors' PPO code did, docs/paper_setup.md §10; that
#: script was never committed, so every value is inferred from a later copy of it).
PPO_PRESETS: dict[str, PPOConfig] = {
    "paper": PPOConfig(),
    "fairis": PPOConfig(
        reward="fairis_ppo",
        max_episode_steps=2500,
        step_length=0.42,
        n_steps=5,
        memory="windows",
        window_length=20,
        recent_windows=10,
        carried_endings=8,
        carried_steps=9,
        batch_size=32,
        gae="leaky",
        normalize_advantage=False,
        max_grad_norm=math.inf,
        init="torch",
        adam_eps=1e-8,
        random_action_logp="uniform",
        epsilon_thresholds=(1500.0, 750.0, 150.0),
        epsilon_window=(4, 5, 5),
        epsilon_statistic="max",
        epsilon_restart=False,
        epsilon_min_episodes=6,
        epsilon_decay=1.0,
        step_cap=1_000_000,
    ),
}


def ppo_preset(name: str = "paper", **overrides: Any) -> PPOConfig:
    """A preset config with fields overridden, e.g. ``ppo_preset("fairis", maze="four_rooms", seed=3)``."""
    if name not in PPO_PRESETS:
        raise UserError(f"unknown PPO preset {name!r}; choose one of {sorted(PPO_PRESETS)}")
    return replace(PPO_PRESETS[name], **overrides)


def explore_or_sample(probs: np.ndarray, epsilon: np.ndarray, uniforms: np.ndarray) -> np.ndarray:
    """Actions ``(K,)``: uniformly random with probability ``epsilon[k]``, else sampled from π_k.

    ``probs`` is ``(K, A)``, the probabilities π_k(· | s); ``uniforms`` is ``(K, 3)`` numbers
    in [0, 1) drawn by each agent's own generator: column 0 decides "explore?" (``u < ε``),
    column 1 picks the random action ``⌊u·A⌋``, column 2 samples π by inverse CDF (the first
    action whose cumulative probability exceeds u). Deterministic given the uniforms.
    """
    n_actions = probs.shape[-1]
    cdf = np.cumsum(probs, axis=-1)
    sampled = np.minimum((cdf < uniforms[:, 2:3]).sum(-1), n_actions - 1)
    random = np.minimum((uniforms[:, 1] * n_actions).astype(np.int64), n_actions - 1)
    return np.where(uniforms[:, 0] < epsilon, random, sampled)
