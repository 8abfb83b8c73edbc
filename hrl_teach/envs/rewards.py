"""Reward presets as data (docs/paper_setup.md §4), shared by the continuous maze and the gridworld.

==========  =======  =======  =====  ===========  ====================
preset      step     blocked  goal   timeout      time limit is ...
==========  =======  =======  =====  ===========  ====================
paper       −0.5     −1       +10    (step rule)  truncation
fairis      −0.5     −1       −0.5   −1           terminal *and* truncation
classic     0        0        +1     (step rule)  truncation
fairis_ppo  −1       −2       +100   0            terminal *and* truncation
==========  =======  =======  =====  ===========  ====================

``paper`` is the paper's text: a large penalty for hitting a wall, a reward at the goal,
a small penalty otherwise. ``fairis`` is what the authors' code did: its +10 was
overwritten by −0.5 on the goal step (reaching the goal only ended the episode), the
step that hit the time limit paid −1 and was stored as terminal. ``classic`` is the
reward of Sutton, Precup & Singh (1999) and Bacon et al. (2017) on the four-rooms grid.
``fairis_ppo`` is the environment the authors' PPO most likely trained in (inferred from a
later copy of their PPO script, docs/paper_setup.md §10): −1 per step, −2 for a blocked
move, +100 at the goal, 0 on the step that hits the time limit, which counts as done (their PPO
horizon was 2500 steps: ``PPOConfig.max_episode_steps``, not part of the reward).

A user reward is a :class:`RewardSpec` or a dict of its fields.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any

__all__ = ["REWARD_PRESETS", "RewardSpec", "resolve_reward"]


@dataclass(frozen=True)
class RewardSpec:
    """Rewards of one step, chosen in this order: goal, timeout, blocked, step."""

    step: float = -0.5
    """Reward of an ordinary step."""
    blocked: float = -1.0
    """Reward of a move refused by a wall."""
    goal: float = 10.0
    """Reward of the step that reaches the goal (the episode then terminates)."""
    timeout: float | None = None
    """Reward of the step that hits the time limit; ``None``: the ordinary rule applies."""
    timeout_is_terminal: bool = False
    """Report the time-limit step as ``terminated`` as well as ``truncated`` (no bootstrap)."""

    def __post_init__(self) -> None:
        for name in ("step", "blocked", "goal"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"reward field {name!r} must be a finite number, got {value!r}")
        if self.timeout is not None and (
            isinstance(self.timeout, bool)
            or not isinstance(self.timeout, (int, float))
            or not math.isfinite(self.timeout)
        ):
            raise ValueError(f"reward field 'timeout' must be a finite number or None, got {self.timeout!r}")
        if not isinstance(self.timeout_is_terminal, bool):
            raise ValueError(
                f"reward field 'timeout_is_terminal' must be True or False, got {self.timeout_is_terminal!r}"
            )

    @property
    def timeout_or_nan(self) -> float:
        """``timeout`` with ``None`` as NaN, the form the kernels take."""
        return math.nan if self.timeout is None else float(self.timeout)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


REWARD_PRESETS: dict[str, RewardSpec] = {
    "paper": RewardSpec(step=-0.5, blocked=-1.0, goal=10.0),
    "fairis": RewardSpec(step=-0.5, blocked=-1.0, goal=-0.5, timeout=-1.0, timeout_is_terminal=True),
    "classic": RewardSpec(step=0.0, blocked=0.0, goal=1.0),
    "fairis_ppo": RewardSpec(step=-1.0, blocked=-2.0, goal=100.0, timeout=0.0, timeout_is_terminal=True),
}


def resolve_reward(reward: str | RewardSpec | dict[str, Any]) -> RewardSpec:
    """A preset name, a :class:`RewardSpec` or a dict of its fields, as a :class:`RewardSpec`."""
    if isinstance(reward, RewardSpec):
        return reward
    if isinstance(reward, str):
        if reward not in REWARD_PRESETS:
            raise ValueError(
                f"unknown reward preset {reward!r}; choose one of {sorted(REWARD_PRESETS)}, "
                "or pass RewardSpec(step=..., blocked=..., goal=...) or a dict of those fields"
            )
        return REWARD_PRESETS[reward]
    if isinstance(reward, dict):
        allowed = {f.name for f in fields(RewardSpec)}
        unknown = sorted(set(reward) - allowed)
        if unknown:
            raise ValueError(f"unknown reward field(s) {unknown}; allowed fields are {sorted(allowed)}")
        return RewardSpec(**reward)
    raise ValueError(
        f"reward must be a preset name {sorted(REWARD_PRESETS)}, a RewardSpec or a dict, got {type(reward).__name__}"
    )
