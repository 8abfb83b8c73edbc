r"""The three ways an option ends (docs/paper_setup.md §6), as small objects with one interface.

Every variant answers one question, ``beta(x, head)``: the termination probability
``β(s, ω)`` of every option at the states ``x`` (:class:`~hrl_teach.deep.networks.SparseRows`,
``(K, R)`` rows), given what the network's β head says there (``head``, ``(K, R, n_options)``,
or None without a head). An option then ends at s′ when ``u < β(s′, ω)`` with a uniform u in
[0, 1): a draw for a learned β, always for β = 1, exactly when the rule fires for β ∈ {0, 1}.
The trainer, both backends, the maps and the rollouts use only this interface.

* :class:`LearnedTermination` (experiments 1, 2, 4): the network's β head, trained by the
  termination loss.
* :class:`EveryStepTermination` (critic-created sub-goals, experiment 2): no β head, β ≡ 1,
  so the critic's target is ``r + γ max Q′(s′)`` and there is no termination loss.
* :class:`HandsetTermination` (experiment 3): no β head; option ω ends where the cosine
  similarity of the place-cell vector at s′ to a per-option target vector exceeds
  ``handset_threshold`` (0.3). Targets are sums of the environment's own place-cell vectors at
  points just past each doorway (:data:`~hrl_teach.deep.oc_config.FOUR_ROOMS_SUBGOALS`); the
  next option is the room's (``handset_option_choice="room"``, the paper's text; rooms are the
  quadrants, :func:`quadrant_room`) or ε-greedy on the critic (``"epsilon_greedy"``, the code).
  How large a sub-goal region is depends on the place-cell radius: :func:`handset_region_radius`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol

import numpy as np

from hrl_teach.deep.networks import SparseRows
from hrl_teach.deep.oc_config import OptionCriticConfig
from hrl_teach.deep.replay import PoseObserver
from hrl_teach.envs.continuous import ContinuousMazeVectorEnv

__all__ = [
    "EveryStepTermination",
    "HandsetTermination",
    "LearnedTermination",
    "Termination",
    "cosine_to_targets",
    "handset_region_radius",
    "handset_targets",
    "make_termination",
    "quadrant_room",
]


class Termination(Protocol):
    """What the trainer, the backends, the maps and the rollouts ask of a termination variant."""

    has_head: bool
    """The network has a β head, trained by the termination loss."""

    def beta(self, x: SparseRows, head: np.ndarray | None) -> np.ndarray:
        """β(s, ·) at the rows ``x`` as float32 ``(K, R, n_options)``; ``head`` is the β head's output there."""
        ...

    def room_options(self, positions: np.ndarray) -> np.ndarray | None:
        """The next option chosen by the rule (by room), or None: ε-greedy on the critic."""
        ...


class LearnedTermination:
    """β is the network's β head (sigmoid of a linear layer on the shared features)."""

    has_head = True

    def beta(self, x: SparseRows, head: np.ndarray | None) -> np.ndarray:
        return head

    def room_options(self, positions: np.ndarray) -> None:
        return None


class EveryStepTermination:
    """β ≡ 1: every option ends after one step (critic-created sub-goals)."""

    has_head = False

    def __init__(self, n_options: int) -> None:
        self.n_options = int(n_options)

    def beta(self, x: SparseRows, head: np.ndarray | None = None) -> np.ndarray:
        return np.ones((*x.count.shape, self.n_options), dtype=np.float32)

    def room_options(self, positions: np.ndarray) -> None:
        return None


class HandsetTermination:
    """β(s, ω) = 1 where cos(place cells at s, target of ω) > ``threshold``, else 0; options by room or ε-greedy."""

    has_head = False

    def __init__(
        self,
        observer: PoseObserver,
        subgoals: Sequence[Sequence[tuple[float, float]]],
        threshold: float,
        by_room: bool,
    ) -> None:
        self.cells = observer.place_cells
        self.targets = handset_targets(observer, subgoals)
        self.threshold = float(threshold)
        self.by_room = bool(by_room)
        self.arena = observer.arena

    def beta(self, x: SparseRows, head: np.ndarray | None = None) -> np.ndarray:
        return (cosine_to_targets(x, self.cells, self.targets) > self.threshold).astype(np.float32)

    def room_options(self, positions: np.ndarray) -> np.ndarray | None:
        return quadrant_room(positions, self.arena) if self.by_room else None


def make_termination(config: OptionCriticConfig, observer: PoseObserver) -> Termination:
    """The variant ``config.termination`` names, for observations as ``observer`` makes them."""
    if config.termination == "learned":
        return LearnedTermination()
    if config.termination == "every_step":
        return EveryStepTermination(config.n_options)
    return HandsetTermination(
        observer, config.subgoals, config.handset_threshold, config.handset_option_choice == "room"
    )


def quadrant_room(positions: np.ndarray, arena: tuple[float, float, float, float]) -> np.ndarray:
    """Room index of each position by quadrant of the arena: south-west 0, south-east 1, north-west 2, north-east 3."""
    positions = np.asarray(positions, dtype=float)
    cx = 0.5 * (arena[0] + arena[1])
    cy = 0.5 * (arena[2] + arena[3])
    return (positions[..., 0] >= cx).astype(np.int64) + 2 * (positions[..., 1] >= cy).astype(np.int64)


def handset_targets(observer: PoseObserver, subgoals: Sequence[Sequence[tuple[float, float]]]) -> np.ndarray:
    """Target vectors ``(n_options, n_cells)``: per option, the sum of the place-cell vectors of its points."""
    return np.stack([observer.place_cells_at(points).astype(np.float64).sum(axis=0) for points in subgoals])


def cosine_to_targets(x: SparseRows, cells: slice, targets: np.ndarray) -> np.ndarray:
    """``cos(p, t_ω) = p·t_ω / (‖p‖ ‖t_ω‖)`` of the place-cell part ``p`` of each sparse row with each target.

    ``x`` holds ``(K, R)`` rows, ``cells`` the place cells' slice of an observation, ``targets``
    is ``(O, n_cells)``; returns ``(K, R, O)`` in float64.
    """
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
        poses = np.concatenate([points, np.zeros((len(points), 1))], axis=1)[None]
        inside = cosine_to_targets(observer.sparse(poses), observer.place_cells, target)[0, :, 0] > threshold
        radii.append(distances[np.argmin(inside)] if not inside.all() else distances[-1])
    return float(np.mean(radii))
