r"""Deep Option-Critic as the authors ran it (spec §5–6, §8), for K agents trained in lockstep.

Background
----------
Option-Critic (Bacon, Harb & Precup 2017) learns ``n_options`` options at once: each an
intra-option policy ``π(a|s, ω)`` and a termination probability ``β(s, ω)``, with a critic
``Q_Ω(s, ω)`` and an ε-greedy policy over options on top. Here every part is one head of
one small network (:mod:`hrl_teach.deep.networks`) on 1024 place-cell inputs, trained by
RMSprop from a replay buffer (critic) and from the current transition (actor), exactly as
in the authors' code (the PyTorch port of Option-Critic they used); the update rules are
the pure functions of :mod:`hrl_teach.deep.oc_losses`.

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

Deviations of the authors' agent from Bacon et al. (2017), each a switch
------------------------------------------------------------------------
=========================  ==================  =====================================================
switch                     default (authors)   alternative (Bacon et al. 2017)
=========================  ==================  =====================================================
``termination_state``      ``"s"``: β and the  ``"s_next"``: at the next state s′, as in the
                           advantage at the    termination-gradient theorem (and the paper's
                           state s of the      equation for the update)
                           action
``option_value``           ``"max"``:          ``"expected"``: V_Ω(s) = Σ_ω π_Ω(ω|s) Q_Ω(s, ω)
                           V_Ω(s) = max_ω Q    under the ε-greedy policy over options
                           in the advantage
``policy_baseline``        ``True``: the       ``False``: Q_U(s, ω, a) itself (estimated by g),
                           policy gradient     Algorithm 1 of the paper
                           uses g − Q_Ω(s, ω)
=========================  ==================  =====================================================

The critic target uses ``max_ω′ Q′(s′, ω′)`` for the value after a termination in both
(Bacon et al.'s Algorithm 1 is intra-option Q-learning). Other choices of ours: the replay
samples *with* replacement; log-probabilities by ``log_softmax`` (the authors' Categorical
clamps probabilities at 1.2e-7; identical unless a policy is that peaked).

Termination variants (spec §6), ``termination=``
------------------------------------------------
* ``"learned"``: the β head, trained by the termination loss (experiments 1, 2, 4).
* ``"every_step"``: critic-created sub-goals: no β head, every option ends after one
  step (β ≡ 1), so the critic target is ``r + γ max Q′(s′)`` and there is no
  termination loss (experiment 2).
* ``"handset"``: no β head; option ω ends when the cosine similarity of the place-cell
  vector at s′ to a per-option target vector exceeds ``handset_threshold`` (0.3). Targets
  (four rooms, :data:`FOUR_ROOMS_SUBGOALS`) are the place-cell vectors, made by the
  environment's own place-cell function, of points just past each doorway: option 0 the
  sum of (0.5, −2.5) and (−2.5, 0.5), option 1 (2.5, 0.5), option 2 (0.5, 2.5), option 3
  the goal (4, 4). The next option is chosen by room, as the paper's text says
  (``handset_option_choice="room"``; rooms are the quadrants, south-west 0, south-east 1,
  north-west 2, north-east 3), or ε-greedily on the critic as in the code
  (``"epsilon_greedy"``). The critic's β(s′, ω) is the 0/1 termination itself.
  How big the sub-goal regions are depends on the place-cell radius r: see
  :func:`handset_region_radius` (about 0.2 m around each point at r = 0.4 m).

K agents in lockstep
--------------------
:class:`OptionCriticTrainer` takes one :class:`OptionCriticConfig` per agent. They share
the maze and the network's shape, and may differ in their seed and in the coefficients of
:data:`PER_AGENT_FIELDS` (ξ, η, γ, learning rate, temperature, ε schedule, stopping rule).
Each agent has its own robot in one :class:`~hrl_teach.envs.ContinuousMazeVectorEnv`, its
own replay buffer (one slice of a ``(K, capacity)`` array), its own random numbers (its
seed → ``np.random.SeedSequence`` → one generator for its network's initial weights, one
for everything it samples) and its own stopping rule. The networks are stacked
(:class:`~hrl_teach.deep.networks.StackedParams`, every tensor ``(K, ...)``) and updated
together, by one of two backends that compute the same step:

* ``backend="torch"``, the reference: the losses of :mod:`hrl_teach.deep.oc_losses` on
  ``torch.baddbmm`` forward passes over the stacked weights, *summed* over agents and
  differentiated by autograd; one RMSprop step over the stacked weights is exactly K
  independent RMSprop steps (:class:`~hrl_teach.deep.networks.StackedRMSprop`). About a
  hundred small tensor operations per step, whatever K.
* ``backend="numba"``, the default: the same forward passes, gradients and RMSprop step
  written out by hand in one jitted call over the agents (:mod:`hrl_teach.deep.batched`).
  Tests check that the two make the same decisions and end with the same weights to
  float rounding, for every termination mode and switch; the benchmark checks both
  against an independent implementation of the authors' loop.

When an agent stops it is removed from the stacks; its robot's later steps do not count.
An agent's results do not depend on K: bit for bit with the numba backend (per-agent
loops), to float rounding with the torch one (tests run one seed alone and inside a batch
of 8).

Input floor
-----------
The first layer works on the non-zero inputs only (:mod:`hrl_teach.deep.networks`, "The
first layer by hand"). Far from a place cell its activation is tiny but not zero (down to
1.2e-38); the network treats inputs of magnitude below ``input_floor = 1e-20`` as 0. On
four rooms that leaves about 32 of the 1024 inputs instead of about 60, and it keeps
float32 *subnormals* (products of such tiny inputs and weights, which x86 processors
compute up to 100 times slower) out of the computation. The dropped terms sum to less
than 1024 × 1e-20 × |w| per pre-activation, far below float32 resolution; a test checks
that the features agree to 1e-12 with and without the floor. ``input_floor=0`` keeps every
non-zero input.

Threads
-------
The networks are tiny, and PyTorch's intra-op threads only add overhead: with two threads
every step was 8 times slower on the 2-core development VM under load. The library does
not change global settings; call ``torch.set_num_threads(1)`` before training (the
benchmark, the check script and the tests do).

Results (:class:`OptionCriticResults`)
--------------------------------------
``episodes``: a DataFrame, one row per finished training episode per agent (length,
return, best path so far and the step it was found, the stopping rule's state, option
usage, and two option lengths: ``mean_option_length``, the mean of the *completed* options
as the authors logged it (spec §8; the option the episode's end cut off is not counted, NaN
when none completed), and ``mean_option_run``, every run counted, the cut-off one included).
``agents``: one row per agent (convergence time by the authors' rule, best path, both
option lengths averaged over episodes, its settings). ``maps``: greedy option, Q_Ω, β and
the greedy action of every option on a grid over the maze, as arrays.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch
from gymnasium.vector import AutoresetMode

from hrl_teach.deep import batched
from hrl_teach.deep import oc_losses as L
from hrl_teach.deep.networks import N_ACTIONS, SparseRows, StackedParams, StackedRMSprop, init_stacked_params
from hrl_teach.deep.replay import PoseObserver, PoseReplay, UniformStream
from hrl_teach.envs.continuous import ContinuousMazeVectorEnv
from hrl_teach.envs.mazes import get_maze
from hrl_teach.experiments.metrics import OptionCriticStopping, option_durations

__all__ = [
    "FOUR_ROOMS_SUBGOALS",
    "PER_AGENT_FIELDS",
    "PRESETS",
    "OptionCriticConfig",
    "OptionCriticResults",
    "OptionCriticTrainer",
    "handset_region_radius",
    "handset_targets",
    "preset",
    "quadrant_room",
    "train_option_critic",
]

TERMINATIONS = ("learned", "every_step", "handset")

#: Hand-set sub-goals of four rooms (spec §6): per option, the points whose place-cell vectors are summed.
FOUR_ROOMS_SUBGOALS: tuple[tuple[tuple[float, float], ...], ...] = (
    ((0.5, -2.5), (-2.5, 0.5)),
    ((2.5, 0.5),),
    ((0.5, 2.5),),
    ((4.0, 4.0),),
)


@dataclass(frozen=True)
class OptionCriticConfig:
    """One Option-Critic agent: environment, network, learning rule, variant, stopping, seed.

    Defaults are the preset ``paper`` (spec §5, the paper's hyperparameter table).
    """

    # ----------------------------------------------------------------- environment (spec §1–4)
    maze: str = "four_rooms"
    """Maze name (``four_rooms``, ``one_room_large_obstacle``, ``one_room_small_obstacles``, ...)."""
    reward: str = "paper"
    """Reward preset: ``paper`` (+10 at the goal, time limit = truncation) or ``fairis`` (the code's)."""
    observation: str = "place_cells"
    """What the network sees: ``place_cells`` (the paper), ``xy``, ``lidar`` or ``+``-combinations."""
    place_cell_radius: float = 0.4
    """Place-cell radius r in metres (spec §3)."""
    max_episode_steps: int = 1000
    """Horizon of an episode."""
    # ----------------------------------------------------------------- network (spec §5)
    n_options: int = 4
    """Number of options."""
    hidden: tuple[int, int] = (32, 64)
    """Widths of the two shared layers."""
    temperature: float = 1.0
    """Softmax temperature T of the intra-option policies."""
    input_floor: float = 1e-20
    """Network inputs of magnitude below this are set to 0 (0 disables); see "Input floor" in the module docstring."""
    backend: str = "numba"
    """``numba``: the update differentiated by hand in one jitted call (:mod:`hrl_teach.deep.batched`, fast);
    ``torch``: the losses of :mod:`hrl_teach.deep.oc_losses` through autograd (the reference). Same numbers."""
    # ----------------------------------------------------------------- learning (spec §5)
    learning_rate: float = 5e-4
    """RMSprop learning rate."""
    rmsprop_alpha: float = 0.99
    """RMSprop smoothing constant (PyTorch's default, as in the authors' code)."""
    rmsprop_eps: float = 1e-8
    """RMSprop ε (PyTorch's default)."""
    gamma: float = 0.99
    """Discount factor γ."""
    termination_reg: float = 0.01
    """Termination regulariser ξ ≥ 0 (the paper's φ): larger ξ, longer options."""
    entropy_reg: float = 0.01
    """Entropy bonus η of the intra-option policies."""
    batch_size: int = 32
    """Critic minibatch."""
    replay_capacity: int = 10_000
    """Replay buffer size ("max history")."""
    update_frequency: int = 4
    """A critic update every this many steps (the actor learns every step)."""
    freeze_interval: int = 200
    """Hard copy of the online net into the target net every this many steps."""
    epsilon_start: float = 1.0
    """ε of the policy over options at step 0."""
    epsilon_min: float = 0.0
    """ε approaches this (the paper: "decays to zero")."""
    epsilon_decay: float = 50_000.0
    """ε = ε_min + (ε_start − ε_min)·exp(−n / epsilon_decay)."""
    # ----------------------------------------------------------------- variants (spec §6) and deviations
    termination: str = "learned"
    """``learned`` (β head), ``every_step`` (critic-created sub-goals, β ≡ 1) or ``handset`` (spec §6)."""
    termination_state: str = "s"
    """Where the termination loss evaluates β and the advantage: ``s`` (authors) or ``s_next`` (Bacon et al.)."""
    option_value: str = "max"
    """V_Ω in the termination advantage: ``max`` (authors) or ``expected`` under ε-greedy (Bacon et al.)."""
    policy_baseline: bool = True
    """Policy gradient with advantage g − Q_Ω(s, ω) (authors) or g alone (False, Bacon et al.'s Algorithm 1)."""
    handset_threshold: float = 0.3
    """Hand-set termination: the option ends when cos(place cells at s′, target) exceeds this."""
    handset_option_choice: str = "room"
    """Hand-set variant: next option by room (``room``, the paper's text) or ``epsilon_greedy`` (the code)."""
    handset_subgoals: tuple[tuple[tuple[float, float], ...], ...] | None = None
    """Per option, the points of its target vector; None: :data:`FOUR_ROOMS_SUBGOALS` (four rooms only)."""
    # ----------------------------------------------------------------- stopping (spec §8) and seed
    step_cap: int = 500_000
    """Stop an agent after this many of its environment steps (at the end of that episode)."""
    stop_threshold: int = 50
    """The authors' rule: a path counts once shorter than this many steps ..."""
    stop_patience: int = 21
    """... and training stops after this many episodes that neither improve it nor exceed the threshold."""
    seed: int = 0
    """The agent's seed: its initial weights and every random draw it makes derive from it alone."""

    def __post_init__(self) -> None:
        checks = {
            "termination": (self.termination, TERMINATIONS),
            "termination_state": (self.termination_state, ("s", "s_next")),
            "option_value": (self.option_value, ("max", "expected")),
            "handset_option_choice": (self.handset_option_choice, ("room", "epsilon_greedy")),
            "backend": (self.backend, ("numba", "torch")),
        }
        for name, (value, allowed) in checks.items():
            if value not in allowed:
                raise ValueError(f"{name} must be one of {allowed}, got {value!r}")
        if isinstance(self.maze, str):
            get_maze(self.maze)  # an unknown name raises MazeError (a ValueError) listing the mazes
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise ValueError(f"seed must be an integer ≥ 0, got {self.seed!r}")
        if not (isinstance(self.termination_reg, (int, float)) and self.termination_reg >= 0):
            raise ValueError(f"termination_reg ξ must be a number ≥ 0, got {self.termination_reg!r}")
        for name in ("n_options", "batch_size", "replay_capacity", "update_frequency", "freeze_interval"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        if self.replay_capacity <= self.batch_size:
            raise ValueError("replay_capacity must exceed batch_size")
        if isinstance(self.max_episode_steps, bool) or not isinstance(self.max_episode_steps, int):
            raise ValueError(f"max_episode_steps must be a positive integer, got {self.max_episode_steps!r}")
        if not (0.0 < self.gamma <= 1.0 and self.temperature > 0 and self.learning_rate > 0):
            raise ValueError("gamma must lie in (0, 1], temperature and learning_rate must be positive")
        if self.epsilon_decay <= 0 or not (0 <= self.epsilon_min <= self.epsilon_start <= 1):
            raise ValueError("need 0 ≤ epsilon_min ≤ epsilon_start ≤ 1 and epsilon_decay > 0")
        if self.termination == "handset":
            if "place_cells" not in self.observation:
                raise ValueError("hand-set terminations compare place-cell vectors: the observation needs place_cells")
            if self.handset_subgoals is None and self.maze != "four_rooms":
                raise ValueError(f"no hand-set sub-goals are known for maze {self.maze!r}; pass handset_subgoals")
            if len(self.subgoals) != self.n_options:
                raise ValueError(f"need one hand-set sub-goal per option: {len(self.subgoals)} for {self.n_options}")

    @property
    def subgoals(self) -> tuple[tuple[tuple[float, float], ...], ...]:
        return FOUR_ROOMS_SUBGOALS if self.handset_subgoals is None else self.handset_subgoals


#: Fields that may differ between the agents of one batch; all others must be equal.
PER_AGENT_FIELDS = (
    "seed",
    "learning_rate",
    "gamma",
    "termination_reg",
    "entropy_reg",
    "temperature",
    "epsilon_start",
    "epsilon_min",
    "epsilon_decay",
    "step_cap",
    "stop_threshold",
    "stop_patience",
)

#: ``paper``: the paper's table and text. ``fairis``: what the authors' code did (no goal reward,
#: time limit stored as terminal, 1001-step episodes, 350,000-step cap).
PRESETS: dict[str, OptionCriticConfig] = {
    "paper": OptionCriticConfig(),
    "fairis": OptionCriticConfig(reward="fairis", max_episode_steps=1001, step_cap=350_000),
}


def preset(name: str = "paper", **overrides: Any) -> OptionCriticConfig:
    """A preset config with fields overridden, e.g. ``preset("paper", maze="one_room_large_obstacle", seed=3)``."""
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; choose from {sorted(PRESETS)}")
    return replace(PRESETS[name], **overrides)


def quadrant_room(positions: np.ndarray, arena: tuple[float, float, float, float]) -> np.ndarray:
    """Room index of each position by quadrant of the arena: south-west 0, south-east 1, north-west 2, north-east 3."""
    positions = np.asarray(positions, dtype=float)
    cx = 0.5 * (arena[0] + arena[1])
    cy = 0.5 * (arena[2] + arena[3])
    return (positions[..., 0] >= cx).astype(np.int64) + 2 * (positions[..., 1] >= cy).astype(np.int64)


def handset_targets(observer: PoseObserver, subgoals: Sequence[Sequence[tuple[float, float]]]) -> np.ndarray:
    """Target vectors ``(n_options, n_cells)``: per option, the sum of the place-cell vectors of its points."""
    return np.stack([observer.place_cells_at(points).astype(np.float64).sum(axis=0) for points in subgoals])


def _cosine(place_cells: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Cosine similarity of each row ``(..., n)`` with each target ``(O, n)``: ``(..., O)``."""
    pc = np.asarray(place_cells, dtype=np.float64)
    dots = pc @ targets.T
    norms = np.linalg.norm(pc, axis=-1, keepdims=True) * np.linalg.norm(targets, axis=-1)
    return dots / np.maximum(norms, 1e-300)


def _sparse_cosine(x: SparseRows, cells: slice, targets: np.ndarray) -> np.ndarray:
    """Cosine similarity ``(K, R, O)`` of the place-cell part of sparse rows with each target ``(O, n_cells)``."""
    j = np.arange(x.idx.shape[2])
    cell = x.idx - cells.start
    keep = (j < x.count[..., None]) & (cell >= 0) & (cell < targets.shape[1])
    values = np.where(keep, x.val, 0.0).astype(np.float64)
    dots = np.einsum("krm,okrm->kro", values, targets[:, np.where(keep, cell, 0)])
    norms = np.sqrt((values * values).sum(axis=-1))[..., None] * np.linalg.norm(targets, axis=-1)
    return dots / np.maximum(norms, 1e-300)


def handset_region_radius(place_cell_radius: float = 0.4, maze: str = "four_rooms", threshold: float = 0.3) -> float:
    """Radius in metres of the region around a single-point sub-goal where cos > ``threshold`` (average direction).

    Measured on the environment's own place cells, around the goal of ``maze``. On a fine
    grid of cells the similarity of two normalised Gaussians at distance d is
    ``exp(k d²/2)``, ``k = ln(0.001)/(r + 0.01)²``, so the radius grows linearly with r:
    ``d = (r + 0.01)·sqrt(2 ln(threshold)/ln(0.001)) ≈ 0.59 (r + 0.01)``; the 32 × 32 grid of
    four rooms (0.32 m apart) is coarse for r = 0.4 m, which this function measures.
    """
    env = ContinuousMazeVectorEnv(1, maze, place_cell_radius=place_cell_radius)
    observer = PoseObserver(env, place_cell_radius)
    centre = np.array(env.maze.goal, dtype=float)
    target = observer.place_cells_at([centre]).astype(np.float64)
    distances = np.linspace(0.0, 2.0, 401)
    radii = []
    for angle in np.linspace(0.0, 2 * math.pi, 16, endpoint=False):
        points = centre + distances[:, None] * np.array([math.cos(angle), math.sin(angle)])
        inside = _cosine(observer.place_cells_at(points), target)[:, 0] > threshold
        radii.append(distances[np.argmin(inside)] if not inside.all() else distances[-1])
    return float(np.mean(radii))


@dataclass
class OptionCriticResults:
    """What a training run produced, as data."""

    episodes: pd.DataFrame
    """One row per finished episode per agent (see :meth:`OptionCriticTrainer.results`)."""
    agents: pd.DataFrame
    """One row per agent: settings, convergence time, best path, mean option length."""
    maps: dict[str, np.ndarray] = field(default_factory=dict)
    """Greedy-option, Q, termination and greedy-action maps on a grid (see :meth:`OptionCriticTrainer.maps`)."""


def _check_batch(configs: Sequence[OptionCriticConfig]) -> None:
    first = asdict(configs[0])
    for i, cfg in enumerate(configs[1:], start=1):
        for name, value in asdict(cfg).items():
            if name not in PER_AGENT_FIELDS and value != first[name]:
                raise ValueError(
                    f"agents of one batch must share {name!r} (agent 0: {first[name]!r}, agent {i}: {value!r}); "
                    f"only {PER_AGENT_FIELDS} may differ"
                )


class OptionCriticTrainer:
    """Train K Option-Critic agents in lockstep, one per config (see the module docstring).

    ``train()`` runs until every agent has stopped (its rule or its step cap) or
    ``max_steps`` lockstep steps; ``step()`` is one pass of the pseudocode for all agents
    still training; ``results()`` the data so far; ``save(path)``/``load(path)`` the whole
    state (networks, optimiser, replay, random generators, robots), so that a resumed run
    continues exactly as an uninterrupted one.
    """

    def __init__(self, configs: OptionCriticConfig | Sequence[OptionCriticConfig]) -> None:
        configs = [configs] if isinstance(configs, OptionCriticConfig) else list(configs)
        if not configs:
            raise ValueError("need at least one config")
        _check_batch(configs)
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
            autoreset_mode=AutoresetMode.DISABLED,
            copy=False,
        )
        self.observer = PoseObserver(self.env, cfg.place_cell_radius)
        self.obs_dim = self.observer.dim
        self.n_actions = N_ACTIONS

        # Per-agent randomness: the seed alone decides an agent's weights and draws.
        init_rngs, draw_rngs = [], []
        for c in configs:
            init_seq, draw_seq = np.random.SeedSequence(c.seed).spawn(2)
            init_rngs.append(np.random.Generator(np.random.PCG64(init_seq)))
            draw_rngs.append(np.random.Generator(np.random.PCG64(draw_seq)))
        self.params = init_stacked_params(
            init_rngs, self.obs_dim, cfg.n_options, tuple(cfg.hidden), termination=cfg.termination == "learned"
        )
        self.target = self.params.detached_copy()
        self.optimiser = StackedRMSprop(
            self.params, np.array([c.learning_rate for c in configs]), cfg.rmsprop_alpha, cfg.rmsprop_eps
        )
        self.replay = PoseReplay(n, cfg.replay_capacity)
        # Each step: [0] ε draw, [1] random option, [2] action, [3] termination, [4:] minibatch indices.
        self.uniforms = UniformStream(draw_rngs, width=4 + cfg.batch_size)
        self.stopping = [
            OptionCriticStopping(threshold=c.stop_threshold, patience=c.stop_patience, step_cap=c.step_cap)
            for c in configs
        ]
        self.hp = {name: np.array([getattr(c, name) for c in configs], dtype=np.float64) for name in PER_AGENT_FIELDS}
        if cfg.termination == "handset":
            self.targets = handset_targets(self.observer, cfg.subgoals)

        # The loop's state, one row per agent still training ("slot").
        self.slot_agent = np.arange(n)
        """Agent id (= robot index in the env) of each slot."""
        obs, info = self.env.reset()
        self.obs = obs.copy()
        self.pose = np.concatenate([info["position"], info["heading"][:, None]], axis=1)
        self.option = np.zeros(n, dtype=np.int64)
        self.option_ended = np.ones(n, dtype=np.bool_)
        self.steps = 0
        """Steps taken by every agent still training (they step together)."""
        horizon = cfg.max_episode_steps
        self.ep_steps = np.zeros(n, dtype=np.int64)
        self.ep_return = np.zeros(n)
        self.ep_options = np.zeros((n, horizon), dtype=np.int64)
        self.ep_ended = np.zeros((n, horizon), dtype=np.bool_)
        self.episode_index = np.zeros(n, dtype=np.int64)
        self.records: list[dict] = []
        self.final_params: dict[int, StackedParams] = {}
        self._per_agent_tensors()
        self._act = self._act_forward(self.obs)

    # ================================================================= the loop, in the pseudocode's order
    def step(self) -> None:
        """One step of every agent still training."""
        cfg = self.cfg
        u = self.uniforms.next()
        n = self.steps

        # 1. policy over options: a new option where the last one ended (or the episode began)
        epsilon = np.array([L.epsilon_schedule(n, *e) for e in self._epsilon_params])
        if self.option_ended.any():
            chosen = self._choose_options(epsilon, u)
            self.option = np.where(self.option_ended, chosen, self.option)

        # 2. intra-option policy: a ~ π(·|s, ω), by inverse CDF with this step's uniform
        probs = self._act["probs"][np.arange(len(self.option)), self.option]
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
            self._learn(next_obs, action, reward, terminated, epsilon, u[:, 4:])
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

        # 7. option termination at s′, by the updated network (or every step, or the hand-set rule)
        self._act = self._act_forward(s_next)
        ended = self._terminations(s_next, u[:, 3]) | done

        # 8. bookkeeping, then s ← s′
        t = self.ep_steps
        slots = np.arange(len(rows))
        self.ep_options[slots, t] = self.option
        self.ep_ended[slots, t] = ended
        self.ep_steps += 1
        self.ep_return += reward
        self.obs, self.pose, self.option_ended = s_next, pose_next, ended
        self.steps += 1
        if done.any():
            self._finish_episodes(np.flatnonzero(done), at_goal, truncated, epsilon)

    def train(self, max_steps: int | None = None, progress: bool = False) -> OptionCriticTrainer:
        """Step until every agent has stopped, or for at most ``max_steps`` more lockstep steps; returns self."""
        done_steps = 0
        bar = None
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(total=max_steps, unit="step")
        while len(self.slot_agent) and (max_steps is None or done_steps < max_steps):
            self.step()
            done_steps += 1
            if bar is not None and done_steps % 1000 == 0:
                bar.update(1000)
                bar.set_postfix(active=len(self.slot_agent))
        if bar is not None:
            bar.close()
        return self

    # ================================================================= the pieces of a step
    def _choose_options(self, epsilon: np.ndarray, u: np.ndarray) -> np.ndarray:
        """ε-greedy on Q_Ω(s, ·) (first maximum on ties), or the room's option in the hand-set variant."""
        cfg = self.cfg
        if cfg.termination == "handset" and cfg.handset_option_choice == "room":
            return quadrant_room(self.pose[:, :2], self.env.maze.arena)
        greedy = self._act["q"].argmax(axis=1)
        random_option = np.minimum((u[:, 1] * cfg.n_options).astype(np.int64), cfg.n_options - 1)
        return np.where(u[:, 0] < epsilon, random_option, greedy)

    def _act_forward(self, obs: np.ndarray) -> dict[str, Any]:
        """The online net at the agents' current states s: Q_Ω(s, ·), β(s, ·) and π(·|s, ω) for acting."""
        if self.cfg.backend == "numba":
            return self._act_forward_numba(obs)
        return self._act_forward_torch(obs)

    def _act_forward_numba(self, obs: np.ndarray) -> dict[str, Any]:
        x = SparseRows.from_dense(obs[:, None], self.cfg.input_floor)
        k, o = len(obs), self.cfg.n_options
        q = np.zeros((k, o), dtype=np.float32)
        beta = np.zeros((k, o), dtype=np.float32)
        probs = np.zeros((k, o, self.n_actions))
        s = self._scratch
        has_beta = self.params.wb is not None
        batched.act_kernel(
            x.idx,
            x.val,
            x.count,
            self._net,
            has_beta,
            self.hp["temperature"],
            q,
            beta,
            probs,
            s.h1[0],
            s.h2[0],
            s.logits,
        )
        return {"x": x, "q": q, "beta": beta if has_beta else None, "probs": probs}

    def _act_forward_torch(self, obs: np.ndarray) -> dict[str, Any]:
        """The reference: the act forward in torch.

        Kept with its autograd graph: the next step's actor loss needs exactly these values
        at s (the weights do not change in between), so they are not computed twice.
        """
        x = SparseRows.from_dense(obs[:, None], self.cfg.input_floor)
        z1 = self.params.first_layer(x).requires_grad_()
        phi = self.params.features_from(z1)
        q = self.params.option_values(phi)[:, 0]
        beta = None if self.params.wb is None else self.params.terminations(phi)[:, 0]
        with torch.no_grad():
            logits = self.params.all_option_logits(phi)[:, 0].double() / self._hp_tensors["temperature"][:, :, None]
            probs = torch.softmax(logits, dim=-1).numpy()  # float64: the same bits for any K (networks docstring)
        return {
            "x": x,
            "z1": z1,
            "phi": phi,
            "q_t": q,
            "beta_t": beta,
            "q": q.detach().numpy(),
            "beta": None if beta is None else beta.detach().numpy(),
            "probs": probs,
        }

    def _terminations(self, obs: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Whether each running option ends at s′: β sampled, always, or the hand-set similarity."""
        cfg = self.cfg
        slots = np.arange(len(obs))
        if cfg.termination == "learned":
            return u < self._act["beta"][slots, self.option]
        if cfg.termination == "every_step":
            return np.ones(len(obs), dtype=np.bool_)
        return self._handset_beta(self._act["x"])[slots, 0, self.option] > 0.5

    def _handset_beta(self, x: SparseRows) -> np.ndarray:
        """Hand-set β(s, ·) ∈ {0, 1} of sparse rows ``(K, R)``: cos(place cells, each option's target) > threshold."""
        cos = _sparse_cosine(x, self.observer.place_cells, self.targets)
        return (cos > self.cfg.handset_threshold).astype(np.float32)

    def _learn(self, next_obs, action, reward, terminated, epsilon, batch_u) -> None:
        """One RMSprop step on the summed losses of all agents (actor, plus critic every few steps)."""
        if self.cfg.backend == "numba":
            self._learn_numba(next_obs, action, reward, terminated, epsilon, batch_u)
        else:
            self._learn_torch(next_obs, action, reward, terminated, epsilon, batch_u)

    def _learn_numba(self, next_obs, action, reward, terminated, epsilon, batch_u) -> None:
        """The same step as :meth:`_learn_torch`, differentiated by hand in one jitted call (:mod:`batched`)."""
        cfg = self.cfg
        k = len(self.slot_agent)
        critic_step = self.steps % cfg.update_frequency == 0
        rows = 1 + cfg.batch_size if critic_step else 1
        x0 = self._act["x"]
        x_next = SparseRows.from_dense(next_obs[:, None], cfg.input_floor)
        option = np.empty((k, rows), dtype=np.int64)
        option[:, 0] = self.option
        rew = np.empty((k, rows), dtype=np.float32)
        rew[:, 0] = reward
        alive = np.empty((k, rows), dtype=np.float32)
        alive[:, 0] = ~terminated
        x_batch = self._no_rows
        if critic_step:
            batch = self.replay.sample(batch_u)
            x_batch = self.observer.sparse(batch["pose"], cfg.input_floor)
            x_next = SparseRows.concat(x_next, self.observer.sparse(batch["next_pose"], cfg.input_floor))
            option[:, 1:], rew[:, 1:], alive[:, 1:] = batch["option"], batch["reward"], ~batch["terminated"]
        mode = TERMINATIONS.index(cfg.termination)
        if mode == 2:  # hand-set β(s′, ω) of every row
            hand = np.take_along_axis(self._handset_beta(x_next), option[..., None], axis=-1)[..., 0]
        else:
            hand = np.zeros((k, rows), np.float32)
        features_grad = critic_step or mode == 0
        if features_grad:
            self.optimiser.w1_updates += 1
        coef = self._coefficients._replace(epsilon=np.asarray(epsilon, dtype=np.float64))
        batched.learn_kernel(
            self._net, self._target_net, self._opt_arrays, coef,
            x0.idx, x0.val, x0.count, x_batch.idx, x_batch.val, x_batch.count, x_next.idx, x_next.val, x_next.count,
            option, action.astype(np.int64), rew, alive, hand,
            mode, critic_step, cfg.termination_state == "s_next", cfg.option_value == "expected", cfg.policy_baseline,
            self.optimiser.w1_updates, cfg.rmsprop_alpha, cfg.rmsprop_eps, self._scratch,
        )  # fmt: skip

    def _learn_torch(self, next_obs, action, reward, terminated, epsilon, batch_u) -> None:
        """The reference step: the losses of :mod:`oc_losses`, summed over agents, through autograd."""
        cfg = self.cfg
        k = len(self.slot_agent)
        hp_t = self._hp_tensors
        critic_step = self.steps % cfg.update_frequency == 0
        # Rows at s′: row 0 the current transition, rows 1.. the minibatch (critic steps), as sparse inputs.
        x_next = SparseRows.from_dense(next_obs[:, None], cfg.input_floor)
        rows = 1 + cfg.batch_size if critic_step else 1
        option = np.empty((k, rows), dtype=np.int64)
        option[:, 0] = self.option
        rew = np.empty((k, rows), dtype=np.float32)
        rew[:, 0] = reward
        alive = np.empty((k, rows), dtype=np.float32)  # 1 − terminated
        alive[:, 0] = ~terminated
        if critic_step:
            batch = self.replay.sample(batch_u)
            x_batch = self.observer.sparse(batch["pose"], cfg.input_floor)
            x_next = SparseRows.concat(x_next, self.observer.sparse(batch["next_pose"], cfg.input_floor))
            option[:, 1:], rew[:, 1:], alive[:, 1:] = batch["option"], batch["reward"], ~batch["terminated"]
        option_t, reward_t = torch.from_numpy(option), torch.from_numpy(rew)
        not_terminal = torch.from_numpy(alive)
        discount = torch.from_numpy(self._gamma * alive)  # γ·(1 − terminated): no bootstrap from a terminal s′

        # Online net at s, with gradient: row 0 from acting (self._act), the minibatch's states on critic
        # steps. The first layer's product z1 = x W1 is a leaf whose gradient ∂L/∂z1 updates W1 by hand
        # (hrl_teach.deep.networks, "The first layer by hand").
        act = self._act
        q0 = act["q_t"].detach()
        if critic_step:
            z1_batch = self.params.first_layer(x_batch).requires_grad_()
            q_batch = self.params.option_values(self.params.features_from(z1_batch))
        # Online β at s′ (no gradient, unless the termination loss is taken at s′) and the target's Q′(s′, ·).
        next_grad = cfg.termination == "learned" and cfg.termination_state == "s_next"
        z1_next = phi_next = beta_next_all = None
        if cfg.termination == "learned":
            z1_next = self.params.first_layer(x_next).requires_grad_(next_grad)
            with torch.set_grad_enabled(next_grad):
                phi_next = self.params.features_from(z1_next)
                beta_next_all = self.params.terminations(phi_next)
        with torch.no_grad():
            q_next_target = self.target.option_values(self.target.features(x_next))
            if cfg.termination == "learned":
                beta_next = beta_next_all.detach().gather(-1, option_t.unsqueeze(-1)).squeeze(-1)
            elif cfg.termination == "every_step":
                beta_next = torch.ones_like(reward_t)
            else:
                hand = torch.from_numpy(self._handset_beta(x_next))
                beta_next = hand.gather(-1, option_t.unsqueeze(-1)).squeeze(-1)
            g = L.option_value_target(reward_t, discount, q_next_target, beta_next, option_t)

        # Actor, on the current transition (row 0).
        advantage = g[:, 0] - q0.gather(1, option_t[:, :1]).squeeze(1) if cfg.policy_baseline else g[:, 0]
        logits = self.params.option_logits(act["phi"], option_t[:, 0], self._agents)[:, 0]
        policy, _ = L.intra_option_policy_loss(  # in float64: the same bits for any K (networks docstring)
            logits.double(), torch.from_numpy(action), advantage.double(), hp_t["entropy_reg"], hp_t["temperature"]
        )
        loss = policy.float()
        if cfg.termination == "learned":
            if cfg.termination_state == "s":
                beta_at, q_at = act["beta_t"], q0
            else:  # Bacon et al.: at s′, and only where s′ is not terminal
                beta_at, q_at = beta_next_all[:, 0], self._q_online(phi_next[:, :1])
            v = L.option_state_value(q_at, cfg.option_value, torch.from_numpy(epsilon.astype(np.float32)))
            loss = loss + L.termination_loss(
                beta_at, q_at, option_t[:, 0], hp_t["termination_reg"], not_terminal[:, 0], v
            )

        # Critic, on the minibatch (rows 1..).
        if critic_step:
            loss = loss + L.critic_loss(q_batch, option_t[:, 1:], g[:, 1:])

        # Sum over agents (never a mean: each agent's gradient must stay its own), one RMSprop step.
        self.optimiser.zero_grad()
        loss.sum().backward()
        self.optimiser.step()
        first_layer = [(act["x"], act["z1"])]
        if critic_step:
            first_layer.append((x_batch, z1_batch))
        if next_grad:
            first_layer.append((x_next, z1_next))
        first_layer = [(x, z.grad) for x, z in first_layer if z.grad is not None]
        if first_layer:  # W1 by hand, from every input that reached the loss
            xs, grads = zip(*first_layer, strict=True)
            self.optimiser.step_first_layer(SparseRows.concat(*xs), torch.cat(grads, dim=1))

    def _q_online(self, phi: torch.Tensor) -> torch.Tensor:
        with torch.no_grad():
            return self.params.option_values(phi)[:, 0]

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
                "best_length": int(rule.best),
                "best_at_step": int(rule.best_at_step),
                "quiet_episodes": int(rule.quiet_episodes),
                "converged": bool(rule.converged),
                "mean_option_length": float(durations.mean()) if len(durations) else math.nan,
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
        self.hp = {name: values[keep] for name, values in self.hp.items()}
        for name in ("slot_agent", "obs", "pose", "option", "option_ended", "ep_steps", "ep_return", "episode_index"):
            setattr(self, name, getattr(self, name)[keep])
        self.ep_options, self.ep_ended = self.ep_options[keep], self.ep_ended[keep]
        self._per_agent_tensors()
        if len(keep):
            self._act = self._act_forward(self.obs)

    def _per_agent_tensors(self) -> None:
        """Per-agent coefficients in the shapes the losses take, and the agent index, remade when agents stop."""
        self._hp_tensors = {
            "termination_reg": torch.from_numpy(self.hp["termination_reg"].astype(np.float32)),
            "entropy_reg": torch.from_numpy(self.hp["entropy_reg"]),
            "temperature": torch.from_numpy(self.hp["temperature"])[:, None],
        }
        self._gamma = self.hp["gamma"].astype(np.float32)[:, None]
        self._epsilon_params = list(
            zip(self.hp["epsilon_start"], self.hp["epsilon_min"], self.hp["epsilon_decay"], strict=True)
        )  # ε by math.exp per agent: NumPy's vectorised exp could differ in the last bit with K
        self._agents = torch.arange(len(self.slot_agent))
        self._refresh_views()

    def _refresh_views(self) -> None:
        """NumPy views of the networks and the optimiser for the numba backend (shared memory)."""
        k = len(self.slot_agent)
        cfg = self.cfg
        h1, h2 = cfg.hidden

        def net_arrays(p: StackedParams) -> batched.NetArrays:
            wb = p.wb.detach().numpy() if p.wb is not None else np.zeros((k, h2, 0), np.float32)
            bb = p.bb.detach().numpy() if p.bb is not None else np.zeros((k, 1, 0), np.float32)
            rest = [t.detach().numpy() for t in p[:8]]
            return batched.NetArrays(*rest, wb, bb)

        self._net = net_arrays(self.params)
        self._target_net = net_arrays(self.target)
        avgs = [v.numpy() for v in self.optimiser.square_avg]
        if self.params.wb is None:
            avgs += [np.zeros((k, h2, 0), np.float32), np.zeros((k, 1, 0), np.float32)]
        self._opt_arrays = batched.OptimiserArrays(*avgs, self.optimiser.w1_square_avg, self.optimiser.w1_last)
        self._coefficients = batched.Coefficients(
            gamma=self.hp["gamma"].copy(),
            xi=self.hp["termination_reg"].copy(),
            eta=self.hp["entropy_reg"].copy(),
            temperature=self.hp["temperature"].copy(),
            lr=self.optimiser.lr.astype(np.float64),
            epsilon=np.zeros(k),
        )
        self._no_rows = SparseRows(
            np.zeros((k, 0, 1), np.int32), np.zeros((k, 0, 1), np.float32), np.zeros((k, 0), np.int32)
        )
        if not hasattr(self, "_scratch"):
            self._scratch = batched.make_scratch(
                self.obs_dim, h1, h2, cfg.n_options, self.n_actions, 1 + cfg.batch_size
            )

    # ================================================================= results
    def all_params(self) -> StackedParams:
        """Every agent's network in agent order: the current one, or the final one of a stopped agent."""
        n = len(self.configs)
        slot_of = {int(a): s for s, a in enumerate(self.slot_agent)}
        parts = []
        for agent in range(n):
            if agent in slot_of:
                parts.append(self.params.select([slot_of[agent]], requires_grad=False))
            else:
                parts.append(self.final_params[agent])
        return StackedParams(*(None if ts[0] is None else torch.cat(ts) for ts in zip(*parts, strict=True)))

    def maps(self, resolution: float = 0.1) -> dict[str, np.ndarray]:
        """The networks evaluated on a grid of positions (heading north) over the maze.

        Returns ``x (nx,)``, ``y (ny,)`` (cell centres), ``free (ny, nx)`` (points off the
        walls), ``greedy_option (K, ny, nx)`` (−1 off the free space), ``q (K, n_options, ny, nx)``,
        ``termination (K, n_options, ny, nx)`` (β; ones for ``every_step``; the 0/1 rule for
        ``handset``) and ``greedy_action (K, n_options, ny, nx)`` (argmax of each π(·|s, ω)).
        """
        maze = self.env.maze
        x_min, x_max, y_min, y_max = maze.arena
        xs = np.arange(x_min + resolution / 2, x_max, resolution)
        ys = np.arange(y_min + resolution / 2, y_max, resolution)
        gx, gy = np.meshgrid(xs, ys)
        free = np.array([[maze.is_free(x, y) for x in xs] for y in ys])
        poses = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, math.pi / 2)], axis=1)
        obs = self.observer(poses)
        params = self.all_params()
        n_agents, n_opt = params.n_agents, self.cfg.n_options
        q = np.empty((n_agents, n_opt, gx.size), dtype=np.float32)
        beta = np.ones_like(q)
        action = np.empty((n_agents, n_opt, gx.size), dtype=np.int64)
        x = SparseRows.from_dense(obs[None], self.cfg.input_floor)
        if self.cfg.termination == "handset":
            beta[:] = self._handset_beta(x)[0].T[None]
        with torch.no_grad():
            for k in range(n_agents):
                one = params.select([k], requires_grad=False)
                phi = one.features(x)
                q[k] = one.option_values(phi)[0].T.numpy()
                if one.wb is not None:
                    beta[k] = one.terminations(phi)[0].T.numpy()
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

    def results(self, maps: bool = True, resolution: float = 0.1) -> OptionCriticResults:
        """Episodes and per-agent summaries as DataFrames, plus the maps (``maps=False`` skips them)."""
        columns = [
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
        ] + [f"usage_{o}" for o in range(self.cfg.n_options)]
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
                    "best_length": float(rule.best),
                    "best_at_step": int(rule.best_at_step),
                    "episodes": len(mine),
                    "mean_option_length": float(mine["mean_option_length"].mean()) if len(mine) else math.nan,
                    "mean_option_run": float(mine["mean_option_run"].mean()) if len(mine) else math.nan,
                }
            )
            rows.append(row)
        return OptionCriticResults(
            episodes=episodes, agents=pd.DataFrame(rows), maps=self.maps(resolution) if maps else {}
        )

    # ================================================================= checkpoints
    _LOOP_FIELDS = (
        "slot_agent",
        "obs",
        "pose",
        "option",
        "option_ended",
        "steps",
        "ep_steps",
        "ep_return",
        "ep_options",
        "ep_ended",
        "episode_index",
        "hp",
    )

    def state_dict(self) -> dict:
        """Everything needed to continue exactly: see :meth:`save`."""
        return {
            "format": "hrl_teach.option_critic/2",
            "configs": [asdict(c) for c in self.configs],
            "params": [None if t is None else t.detach().clone() for t in self.params],
            "target": [None if t is None else t.clone() for t in self.target],
            "optimiser": self.optimiser.state_dict(),
            "replay": self.replay.state_dict(),
            "uniforms": self.uniforms.state_dict(),
            "stopping": copy.deepcopy(self.stopping),
            "loop": {name: copy.deepcopy(getattr(self, name)) for name in self._LOOP_FIELDS},
            "records": copy.deepcopy(self.records),
            "final_params": {a: list(p) for a, p in self.final_params.items()},
            "env": self.env.get_state(),
        }

    def save(self, path: str | Path) -> Path:
        """Write the whole trainer state (networks, optimiser, replay, generators, robots, records) to ``path``."""
        path = Path(path)
        torch.save(self.state_dict(), path)
        return path

    @classmethod
    def load(cls, path: str | Path) -> OptionCriticTrainer:
        """A trainer restored from :meth:`save`; stepping it continues the saved run exactly."""
        state = torch.load(Path(path), weights_only=False)
        if state.get("format") != "hrl_teach.option_critic/2":
            raise ValueError(f"{path} is not an Option-Critic checkpoint")
        configs = [OptionCriticConfig(**_tuples(c)) for c in state["configs"]]
        new = cls(configs)
        for name, value in state["loop"].items():
            setattr(new, name, value)
        new.params = StackedParams(
            *(None if t is None else t.detach().clone().requires_grad_(True) for t in state["params"])
        )
        new.target = StackedParams(*(None if t is None else t.detach().clone() for t in state["target"]))
        new.optimiser = StackedRMSprop(new.params, state["optimiser"]["lr"], configs[0].rmsprop_alpha)
        new.optimiser.load_state_dict(state["optimiser"])
        new.replay = PoseReplay.from_state_dict(state["replay"])
        new.uniforms = UniformStream.from_state_dict(state["uniforms"])
        new.stopping = state["stopping"]
        new.records = state["records"]
        new.final_params = {int(a): StackedParams(*p) for a, p in state["final_params"].items()}
        new.env.set_state(state["env"])
        new._per_agent_tensors()
        if len(new.slot_agent):  # a deterministic function of the weights and the states
            new._act = new._act_forward(new.obs)
        return new


def _tuples(config: dict) -> dict:
    """JSON-ish config dict back to the dataclass's tuple fields."""
    out = dict(config)
    out["hidden"] = tuple(out["hidden"])
    if out.get("handset_subgoals") is not None:
        out["handset_subgoals"] = tuple(tuple(tuple(p) for p in pts) for pts in out["handset_subgoals"])
    return out


def train_option_critic(
    configs: OptionCriticConfig | Sequence[OptionCriticConfig], max_steps: int | None = None, maps: bool = True
) -> OptionCriticResults:
    """Train the agents of ``configs`` together until each has stopped; return the results."""
    trainer = OptionCriticTrainer(configs)
    trainer.train(max_steps)
    return trainer.results(maps=maps)
