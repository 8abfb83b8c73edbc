"""The paper's metrics and stopping rules (docs/paper_setup.md §8), measured on training episodes.

* **Path length**: the number of steps of an episode; the paper reports the shortest path
  found during training.
* **Convergence time**: total environment steps when training stops. Option-Critic (the
  authors' rule): stop when the best path so far is under ``threshold`` (50) steps and
  ``patience`` (21) consecutive episodes have neither improved it nor exceeded the
  threshold; PPO: stop when the last ``window`` (20) episodes were all under the
  threshold. Either way stop at the step cap (the paper: 500,000; the code: 350,000).
* **Average option length**: the mean duration, in steps, of the options completed in an
  episode (:func:`mean_option_length`).

Two counting conventions of the authors' code differ from the text (docs/paper_setup.md §10);
each is a switch here, default the text's:

* ``counting="points"`` (:class:`OptionCriticStopping`): the code compared path *points*
  (steps + 1) with the threshold and counted the best episode itself as the first of the
  ``patience`` episodes. With threshold 50 and patience 21: the best must be ≤ 48 steps, an
  episode of ≥ 50 steps resets the count, and the rule fires on the 20th episode after the
  best (``"steps"``: best ≤ 49, ≥ 51 resets, the 21st after the best).
* ``measure="logged"`` (:func:`mean_option_length`): the code's logger took ``np.mean`` over a
  list of durations that starts with a 0, so m completed options of mean d score m·d/(m + 1)
  and an episode without a completed option scores 0 (``"completed"``: d, and NaN).

The rules are small state machines fed one episode at a time (``update``), so a batched
trainer keeps one per agent; :func:`convergence_time` applies a rule to a finished list of
episode lengths.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from hrl_teach.errors import UserError

__all__ = [
    "COUNTINGS",
    "OPTION_LENGTH_MEASURES",
    "OptionCriticStopping",
    "PPOStopping",
    "convergence_time",
    "mean_option_length",
    "option_durations",
    "path_length",
]

COUNTINGS = ("steps", "points")
"""How a path is counted: its steps (the paper's text) or its points, steps + 1 (the authors' code, §10)."""

OPTION_LENGTH_MEASURES = ("completed", "logged")
"""An episode's average option length: of its completed options (the text) or as the authors logged it (§10)."""


def _check_choice(name: str, value: str, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise UserError(f"{name} must be one of {list(allowed)}, got {value!r}")


def path_length(steps: float, counting: str = "steps") -> float:
    """A path of ``steps`` steps as reported: ``steps`` (``"steps"``) or ``steps + 1`` points (``"points"``, §10)."""
    _check_choice("counting", counting, COUNTINGS)
    return steps + 1 if counting == "points" else steps


@dataclass
class _StoppingRule:
    """What both stopping rules track: the best path, the steps taken, whether they stopped."""

    threshold: int = 50
    """A path counts as found when it is shorter than this many steps."""
    step_cap: int = 500_000
    """Stop regardless after this many environment steps."""
    best: float = field(default=np.inf, init=False)
    """Shortest episode so far."""
    best_at_step: int = field(default=-1, init=False)
    """Total steps when the best episode ended."""
    total_steps: int = field(default=0, init=False)
    converged: bool = field(default=False, init=False)
    """Stopped by the rule itself, not by the step cap."""
    stopped: bool = field(default=False, init=False)

    def _record(self, episode_length: int) -> bool:
        """Count the episode; True when it is a new best."""
        self.total_steps += int(episode_length)
        improved = episode_length < self.best
        if improved:
            self.best = int(episode_length)
            self.best_at_step = self.total_steps
        return improved

    def _finish(self, converged: bool) -> bool:
        self.converged = converged
        self.stopped = converged or self.total_steps >= self.step_cap
        return self.stopped


@dataclass
class OptionCriticStopping(_StoppingRule):
    """The authors' stopping rule for Option-Critic, fed one episode at a time."""

    patience: int = 21
    """Consecutive episodes that neither improve the best path nor exceed ``threshold``."""
    counting: str = "steps"
    """``"steps"``: compare episode lengths with ``threshold``, and count ``patience`` episodes after the best
    (the paper's text). ``"points"``: compare steps + 1, and count the best episode itself as the first of the
    ``patience`` (the authors' code, §10): best ≤ 48 steps, ≥ 50 resets, fires on the 20th episode after it."""
    quiet_episodes: int = field(default=0, init=False)

    def __post_init__(self) -> None:
        _check_choice("counting", self.counting, COUNTINGS)

    def update(self, episode_length: int) -> bool:
        """Record an episode of ``episode_length`` steps; True when training should stop."""
        if self.stopped:
            return True
        if self.counting == "points":
            points = int(episode_length) + 1
            if self._record(episode_length):
                self.quiet_episodes = 1  # the best episode is the first of the count
            elif points > self.threshold:
                self.quiet_episodes = 0
            else:
                self.quiet_episodes += 1
            return self._finish(self.best + 1 < self.threshold and self.quiet_episodes >= self.patience)
        if self._record(episode_length) or episode_length > self.threshold:
            self.quiet_episodes = 0
        else:
            self.quiet_episodes += 1
        return self._finish(self.best < self.threshold and self.quiet_episodes >= self.patience)


@dataclass
class PPOStopping(_StoppingRule):
    """The PPO stopping rule: the last ``window`` episodes all shorter than ``threshold``."""

    window: int = 20
    recent: list[int] = field(default_factory=list, init=False)

    def update(self, episode_length: int) -> bool:
        """Record an episode; True when training should stop."""
        if self.stopped:
            return True
        self._record(episode_length)
        self.recent = [*self.recent, int(episode_length)][-self.window :]
        return self._finish(len(self.recent) == self.window and max(self.recent) < self.threshold)


def convergence_time(
    episode_lengths: Sequence[int], rule: OptionCriticStopping | PPOStopping | None = None
) -> tuple[int, bool]:
    """Total steps when ``rule`` (default :class:`OptionCriticStopping`) stops, and whether it converged.

    ``converged`` is False when the episodes ran out, or the step cap was reached, first.
    """
    rule = OptionCriticStopping() if rule is None else rule
    for length in episode_lengths:
        if rule.update(int(length)):
            break
    return rule.total_steps, rule.converged


def option_durations(
    options: Sequence[int], terminated_after: Sequence[bool], *, unfinished: bool = False
) -> np.ndarray:
    """Durations of the options of one episode: the completed ones (docs/paper_setup.md §8), or all runs.

    ``options[t]`` is the option active at step ``t``; ``terminated_after[t]`` whether it
    terminated after that step (β sampled at ``s_{t+1}``). An option re-chosen right after
    terminating starts a new run (the paper's ξ = 0 options average 1.03 steps although the
    same option is often re-chosen). The option still running when the episode ends has not
    completed: the authors' logger never records it, and neither does this function unless
    ``unfinished=True``. The difference matters when options degenerate: an option that runs
    a whole episode counts for nothing by the authors' measure.
    """
    options = np.asarray(options)
    ends = np.asarray(terminated_after, dtype=bool).copy()
    if options.shape != ends.shape:
        raise ValueError(
            f"options and terminated_after must have the same length, got {options.shape} and {ends.shape}"
        )
    if options.size == 0:
        return np.zeros(0, dtype=np.int64)
    last_completes = bool(ends[-1])
    ends[-1] = True
    durations, run = [], 0
    for t in range(options.size):
        run += 1
        if ends[t] or (t + 1 < options.size and options[t + 1] != options[t]):
            durations.append(run)
            run = 0
    if not (unfinished or last_completes):
        durations.pop()  # the option the episode's end cut off
    return np.asarray(durations, dtype=np.int64)


def mean_option_length(durations: Sequence[int] | np.ndarray, measure: str = "completed") -> float:
    """One episode's average option length from the durations of its completed options (:func:`option_durations`).

    ``"completed"`` (the paper's text, docs/paper_setup.md §8): their mean, NaN when none completed (left out
    of averages). ``"logged"`` (the authors' logger, docs/paper_setup.md §10): ``np.mean`` of
    ``[0, d_1, …, d_m]``, i.e. m·d̄/(m + 1), and 0 for an episode with none.
    """
    _check_choice("measure", measure, OPTION_LENGTH_MEASURES)
    durations = np.asarray(durations, dtype=np.float64)
    if measure == "logged":
        return float(np.mean(np.concatenate([[0.0], durations])))
    return float(durations.mean()) if durations.size else math.nan
