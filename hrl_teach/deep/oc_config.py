r"""Deep Option-Critic's settings: one :class:`OptionCriticConfig` per agent, the presets, and what a batch may vary.

Defaults are the paper's table (docs/paper_setup.md §5). The authors' agent deviates from
Bacon et al. (2017) in three places, each a switch (docs/paper_setup.md §10):

=========================  ==================  =====================================================
switch                     default (authors)   alternative (Bacon et al. 2017)
=========================  ==================  =====================================================
``termination_state``      ``"s"``: β and the  ``"s_next"``: at the next state s′, as in the
                           advantage at the    termination-gradient theorem
                           state s of the
                           action
``option_value``           ``"max"``:          ``"expected"``: V_Ω(s) = Σ_ω π_Ω(ω|s) Q_Ω(s, ω)
                           V_Ω(s) = max_ω Q    under the ε-greedy policy over options
``policy_baseline``        ``True``: the       ``False``: Q_U(s, ω, a) itself (estimated by g),
                           policy gradient     Algorithm 1 of the paper
                           uses g − Q_Ω(s, ω)
=========================  ==================  =====================================================

The authors' code also counted and ran differently from the paper's text (docs/paper_setup.md
§8, §10). Each difference is a switch; the default is the text's (today's behaviour bit for bit),
the preset ``fairis`` sets the code's:

==========================  ======================  =============================================
switch                      default (paper's text)  ``fairis`` (the authors' code)
==========================  ======================  =============================================
``reward``                  ``"paper"``             ``"fairis"`` (no goal reward, timeout terminal)
``max_episode_steps``       1000                    1001
``step_length``             0.5 m                   0.42 m (Webots drove 0.40–0.45)
``option_length_measure``   ``"completed"``         ``"logged"`` (mean over [0, d_1, …]: m·d̄/(m+1))
``stop_counting``           ``"steps"``             ``"points"`` (best ≤ 48 steps, ≥ 50 resets,
                                                    fires on the 20th episode after the best)
``path_counting``           ``"steps"``             ``"points"`` (reported path = steps + 1)
``handset_step_cap``        None (``step_cap``)     350,000 (``experiment_custom_oc.py``)
``one_room_epsilon_decay``  None (50,000)           100,000 (the committed one-room script)
``handset_option_choice``   ``"room"``              ``"epsilon_greedy"`` (on Q_Ω)
==========================  ======================  =============================================

The cap of the other agents stays 500,000 under ``fairis``: experiment 4's means at ξ = 0.08
and 0.10 (500,578.8 and 500,335.6, docs/paper_setup.md §9) are a 500,000 cap plus an overshoot.

The termination variants (``termination=``, docs/paper_setup.md §6) are the objects of
:mod:`hrl_teach.deep.oc_terminations`. Agents of one lockstep batch share everything but
:data:`PER_AGENT_FIELDS` (:func:`check_batch`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from os import PathLike
from typing import Any

import numpy as np

from hrl_teach.envs.mazes import RobotGeometry, resolve_maze
from hrl_teach.errors import UserError
from hrl_teach.metrics import COUNTINGS, OPTION_LENGTH_MEASURES

__all__ = [
    "FOUR_ROOMS_SUBGOALS",
    "PER_AGENT_FIELDS",
    "PRESETS",
    "TERMINATIONS",
    "OptionCriticConfig",
    "check_batch",
    "preset",
]

TERMINATIONS = ("learned", "every_step", "handset")
"""The termination variants (docs/paper_setup.md §6), see :mod:`hrl_teach.deep.oc_terminations`."""

#: Hand-set sub-goals of four rooms (docs/paper_setup.md §6): per option, the points whose place cells are summed.
FOUR_ROOMS_SUBGOALS: tuple[tuple[tuple[float, float], ...], ...] = (
    ((0.5, -2.5), (-2.5, 0.5)),
    ((2.5, 0.5),),
    ((0.5, 2.5),),
    ((4.0, 4.0),),
)


@dataclass(frozen=True)
class OptionCriticConfig:
    """One Option-Critic agent: environment, network, learning rule, variant, stopping, seed.

    Defaults are the preset ``paper`` (docs/paper_setup.md §5, the paper's hyperparameter table).
    """

    # ----------------------------------------------------------------- environment (docs/paper_setup.md §1–4)
    maze: str = "four_rooms"
    """Maze name (``four_rooms``, ``one_room_large_obstacle``, ``one_room_small_obstacles``, ...) or ``.json`` path."""
    reward: str = "paper"
    """Reward preset: ``paper`` (+10 at the goal, time limit = truncation) or ``fairis`` (the code's)."""
    observation: str = "place_cells"
    """What the network sees: ``place_cells`` (the paper), ``xy``, ``lidar`` or ``+``-combinations."""
    place_cell_radius: float = 0.4
    """Place-cell radius r in metres (docs/paper_setup.md §3)."""
    max_episode_steps: int = 1000
    """Horizon of an episode."""
    step_length: float = 0.5
    """Metres of one unobstructed move (:class:`~hrl_teach.envs.mazes.RobotGeometry`, passed to the env): the code
    asks for 0.5, Webots drove 0.40–0.45 (docs/paper_setup.md §10); ``fairis`` 0.42, the middle of that range."""
    # ----------------------------------------------------------------- network (docs/paper_setup.md §5)
    n_options: int = 4
    """Number of options."""
    hidden: tuple[int, int] = (32, 64)
    """Widths of the two shared layers."""
    temperature: float = 1.0
    """Softmax temperature T of the intra-option policies."""
    input_floor: float = 1e-20
    """Network inputs of magnitude below this are set to 0 (0 disables); see "Input floor" in the module docstring."""
    backend: str = "numba"
    """``numba``: the update differentiated by hand in one jitted call (:mod:`hrl_teach.deep.oc_numba`, fast);
    ``torch``: the losses of :mod:`hrl_teach.deep.oc_losses` through autograd (the reference). Same numbers."""
    # ----------------------------------------------------------------- learning (docs/paper_setup.md §5)
    learning_rate: float = 5e-4
    """RMSprop learning rate."""
    rmsprop_alpha: float = 0.99
    """RMSprop smoothing constant (PyTorch's default, as in the authors' code)."""
    rmsprop_eps: float = 1e-8
    """RMSprop ε (PyTorch's default)."""
    gamma: float = 0.99
    """Discount factor γ."""
    xi: float = 0.01
    """Termination regulariser ξ ≥ 0: larger ξ, longer options."""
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
    one_room_epsilon_decay: float | None = None
    """The decay constant on one-room mazes (name ``one_room_…``) instead of ``epsilon_decay``; None: the same on
    every maze (the paper's table). ``fairis`` 100,000, the committed one-room script's (§10). See :attr:`decay`."""
    # ----------------------------------------------------------------- variants (docs/paper_setup.md §6) and deviations
    termination: str = "learned"
    """``learned`` (β head), ``every_step`` (critic-created sub-goals, β ≡ 1) or ``handset`` (§6)."""
    termination_state: str = "s"
    """Where the termination loss evaluates β and the advantage: ``s`` (authors) or ``s_next`` (Bacon et al.)."""
    option_value: str = "max"
    """V_Ω in the termination advantage: ``max`` (authors) or ``expected`` under ε-greedy (Bacon et al.)."""
    policy_baseline: bool = True
    """Policy gradient with advantage g − Q_Ω(s, ω) (authors) or g alone (False, Bacon et al.'s Algorithm 1)."""
    handset_threshold: float = 0.3
    """Hand-set termination: the option ends when cos(place cells at s′, target) exceeds this."""
    handset_option_choice: str = "room"
    """Hand-set variant: next option by room (``room``, the paper's text) or ``epsilon_greedy`` on Q_Ω (the code;
    ``fairis``)."""
    handset_subgoals: tuple[tuple[tuple[float, float], ...], ...] | None = None
    """Per option, the points of its target vector; None: :data:`FOUR_ROOMS_SUBGOALS` (four rooms only)."""
    # ----------------------------------------------------------------- stopping (docs/paper_setup.md §8) and seed
    step_cap: int = 500_000
    """Stop an agent after this many of its environment steps (at the end of that episode)."""
    stop_threshold: int = 50
    """The authors' rule: a path counts once shorter than this many steps ..."""
    stop_patience: int = 21
    """... and training stops after this many episodes that neither improve it nor exceed the threshold."""
    stop_counting: str = "steps"
    """What the stopping rule compares (:class:`~hrl_teach.metrics.OptionCriticStopping`): ``steps`` (the text:
    best < 50, > 50 resets, the 21st episode after the best) or ``points`` = steps + 1 (the code, ``fairis``: best
    ≤ 48 steps, ≥ 50 resets, the 20th episode after the best)."""
    path_counting: str = "steps"
    """The reported path (``best_length``): its steps (the text) or its points, steps + 1 (the code's
    ``len(path)``, ``fairis``); :func:`~hrl_teach.metrics.path_length`. Episode ``length`` stays in steps."""
    handset_step_cap: int | None = None
    """Hand-set agents (``termination="handset"``) stop at the smaller of ``step_cap`` and this; None: at
    ``step_cap``. ``fairis`` 350,000 (``max_steps_total`` of the authors' hand-set script, §10). See
    :attr:`cap`."""
    option_length_measure: str = "completed"
    """An episode's ``mean_option_length`` (:func:`~hrl_teach.metrics.mean_option_length`): ``completed``, the mean
    of its completed options, NaN without one (the text); ``logged``, the authors' ``np.mean`` over a list
    starting with 0, m·d̄/(m + 1), 0 without one (``fairis``)."""
    seed: int = 0
    """The agent's seed: its initial weights and every random draw it makes derive from it alone."""

    def __post_init__(self) -> None:
        checks = {
            "termination": (self.termination, TERMINATIONS),
            "termination_state": (self.termination_state, ("s", "s_next")),
            "option_value": (self.option_value, ("max", "expected")),
            "handset_option_choice": (self.handset_option_choice, ("room", "epsilon_greedy")),
            "backend": (self.backend, ("numba", "torch")),
            "stop_counting": (self.stop_counting, COUNTINGS),
            "path_counting": (self.path_counting, COUNTINGS),
            "option_length_measure": (self.option_length_measure, OPTION_LENGTH_MEASURES),
        }
        for name, (value, allowed) in checks.items():
            if value not in allowed:
                raise UserError(f"{name} must be one of {allowed}, got {value!r}")
        if isinstance(self.maze, PathLike):  # a path to a maze file is kept as its string: job.json stays JSON
            object.__setattr__(self, "maze", str(self.maze))
        if isinstance(self.maze, str):
            resolve_maze(self.maze)  # a name or a .json path; an unknown name raises MazeError listing the mazes
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise UserError(f"seed must be an integer ≥ 0, got {self.seed!r}")
        if isinstance(self.xi, bool) or not (isinstance(self.xi, (int, float)) and self.xi >= 0):
            raise UserError(f"xi (the termination regulariser ξ) must be a number ≥ 0, got {self.xi!r}")
        for name in ("n_options", "batch_size", "replay_capacity", "update_frequency", "freeze_interval"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise UserError(f"{name} must be a positive integer, got {value!r}")
        if self.replay_capacity <= self.batch_size:
            raise UserError("replay_capacity must exceed batch_size")
        if isinstance(self.max_episode_steps, bool) or not isinstance(self.max_episode_steps, int):
            raise UserError(f"max_episode_steps must be a positive integer, got {self.max_episode_steps!r}")
        if not (0.0 < self.gamma <= 1.0 and self.temperature > 0 and self.learning_rate > 0):
            raise UserError("gamma must lie in (0, 1], temperature and learning_rate must be positive")
        if self.epsilon_decay <= 0 or not (0 <= self.epsilon_min <= self.epsilon_start <= 1):
            raise UserError("need 0 ≤ epsilon_min ≤ epsilon_start ≤ 1 and epsilon_decay > 0")
        if self.one_room_epsilon_decay is not None and not (
            isinstance(self.one_room_epsilon_decay, (int, float)) and self.one_room_epsilon_decay > 0
        ):
            raise UserError(f"one_room_epsilon_decay must be None or > 0, got {self.one_room_epsilon_decay!r}")
        if self.handset_step_cap is not None and (
            isinstance(self.handset_step_cap, bool)
            or not isinstance(self.handset_step_cap, (int, np.integer))
            or self.handset_step_cap < 1
        ):
            raise UserError(f"handset_step_cap must be None or a positive integer, got {self.handset_step_cap!r}")
        RobotGeometry(step_length=self.step_length)  # a bad length raises, naming the field
        if self.termination == "handset":
            if "place_cells" not in self.observation:
                raise UserError("hand-set terminations compare place-cell vectors: the observation needs place_cells")
            if self.handset_subgoals is None and self.maze != "four_rooms":
                raise UserError(f"no hand-set sub-goals are known for maze {self.maze!r}; pass handset_subgoals")
            if len(self.subgoals) != self.n_options:
                raise UserError(f"need one hand-set sub-goal per option: {len(self.subgoals)} for {self.n_options}")

    @property
    def decay(self) -> float:
        """The ε decay constant this agent uses: ``one_room_epsilon_decay`` on a one-room maze when set."""
        if self.one_room_epsilon_decay is not None and resolve_maze(self.maze).name.startswith("one_room"):
            return float(self.one_room_epsilon_decay)
        return self.epsilon_decay

    @property
    def cap(self) -> int:
        """The step cap this agent stops at: ``step_cap``, or ``handset_step_cap`` for a hand-set agent if smaller."""
        if self.termination == "handset" and self.handset_step_cap is not None:
            return min(self.step_cap, int(self.handset_step_cap))
        return self.step_cap

    @property
    def subgoals(self) -> tuple[tuple[tuple[float, float], ...], ...]:
        return FOUR_ROOMS_SUBGOALS if self.handset_subgoals is None else self.handset_subgoals


#: Fields that may differ between the agents of one batch; all others must be equal.
PER_AGENT_FIELDS = (
    "seed",
    "learning_rate",
    "gamma",
    "xi",
    "entropy_reg",
    "temperature",
    "epsilon_start",
    "epsilon_min",
    "epsilon_decay",
    "step_cap",
    "stop_threshold",
    "stop_patience",
)

#: ``paper``: the paper's table and text. ``fairis``: what the authors' code did (the module docstring's table:
#: no goal reward, time limit stored as terminal, 1001-step episodes, 0.42 m steps, the code's counting, hand-set
#: agents capped at 350,000 and choosing ε-greedily, ε decay 100,000 on one-room mazes).
PRESETS: dict[str, OptionCriticConfig] = {
    "paper": OptionCriticConfig(),
    "fairis": OptionCriticConfig(
        reward="fairis",
        max_episode_steps=1001,
        step_length=0.42,
        option_length_measure="logged",
        stop_counting="points",
        path_counting="points",
        handset_step_cap=350_000,
        one_room_epsilon_decay=100_000.0,
        handset_option_choice="epsilon_greedy",
    ),
}


def preset(name: str = "paper", **overrides: Any) -> OptionCriticConfig:
    """A preset config with fields overridden, e.g. ``preset("paper", maze="one_room_large_obstacle", seed=3)``."""
    if name not in PRESETS:
        raise UserError(f"unknown preset {name!r}; choose from {sorted(PRESETS)}")
    return replace(PRESETS[name], **overrides)


def check_batch(configs: Sequence[OptionCriticConfig]) -> None:
    """Refuse a batch whose agents differ in a field outside :data:`PER_AGENT_FIELDS`."""
    first = asdict(configs[0])
    for i, cfg in enumerate(configs[1:], start=1):
        for name, value in asdict(cfg).items():
            if name not in PER_AGENT_FIELDS and value != first[name]:
                raise UserError(
                    f"agents of one batch must share {name!r} (agent 0: {first[name]!r}, agent {i}: {value!r}); "
                    f"only {PER_AGENT_FIELDS} may differ"
                )
