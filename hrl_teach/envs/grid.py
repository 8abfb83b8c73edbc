r"""Gridworlds with exact transition arrays: the paper's mazes on a lattice, and the classic four-rooms.

A :class:`GridMaze` is a Gymnasium environment with finitely many states *and* the
exact model behind it, ``P[s, a, s′]`` and ``R[s, a]``, so that the same object can be
sampled by a learning agent and solved by dynamic programming (value iteration over
options, Sutton, Precup & Singh 1999, §3). Two kinds of layout end in the same
representation:

* **A discretised continuous maze** (:meth:`GridMaze.from_maze`): the lattice
  ``start + h·(i, j)``, ``h = 0.5`` m (the robot's step length), strictly inside the
  arena, anchored at the maze's start. A node is a state when it touches no wall. There
  are 8 actions, the robot's compass headings (docs/paper_setup.md §1): action ``a`` is heading
  ``a·45°``: 0 E, 1 NE, 2 N, 3 NW, 4 W, 5 SW, 6 S, 7 SE, moving to the neighbouring
  node (diagonals to the diagonal neighbour). A move is *blocked*, and the agent stays
  put, when the straight segment to the neighbour touches a wall. On ``four_rooms`` each
  1 m doorway leaves exactly one free node on the wall's line, e.g. ``(−2.5, 0)``.
* **An ASCII grid** (:meth:`GridMaze.from_ascii`), such as the four-rooms of Sutton,
  Precup & Singh (1999), Fig. 2, used by Bacon, Harb & Precup (2017)
  (:meth:`GridMaze.classic_four_rooms`, :data:`CLASSIC_FOUR_ROOMS`). Four actions in the
  same counter-clockwise compass order: 0 E, 1 N, 2 W, 3 S; a move into a wall (or off
  the picture) leaves the agent where it is.

State numbering
---------------
Cells are indexed ``(row, col)``: row 0 is the NORTH edge (the top line of the
picture), col 0 the WEST edge. States number the free cells row-major: the top row
first, west to east within a row. For a discretised maze, ``row`` counts lattice lines
along ``y`` descending and ``col`` along ``x`` ascending. ``free[row, col]`` says which
cells are states, ``cells[s]`` is the ``(row, col)`` of state ``s``, and
``state_of``/``cell_of`` convert. The numbering does not depend on the goal, so a
tabular agent keeps its tables when the goal moves (Bacon et al.'s goal switch).

The model
---------
An action ``a`` picks a direction ``d`` with probability ``direction_probs[a, d]``:
``1 − slip`` for ``d = a`` and ``slip/(A − 1)`` for each other direction (the 1999
dynamics have ``slip = 1/3``: the intended move with probability 2/3, each other with
1/9; the discretised mazes are deterministic, ``slip = 0``). Moving from ``s`` in
direction ``d`` lands in ``move_to[s, d]`` (``= s`` when ``move_blocked[s, d]``). Hence

    P[s, a, s′] = Σ_d direction_probs[a, d] · 1[move_to[s, d] = s′]
    R[s, a]     = Σ_d direction_probs[a, d] · r(s, d),

with ``r(s, d)`` the goal reward if ``move_to[s, d]`` is a goal, else the blocked reward
if the move was blocked, else the step reward (:mod:`hrl_teach.envs.rewards`; the blocked
reward applies when the *actual* move hit a wall). Goal states are absorbing with zero
reward in ``P``/``R`` (``P[g, a, g] = 1``, ``R[g, a] = 0``), and the environment terminates
on entering one. ``P``/``R`` hold no discount and no time limit: the timeout reward, if a
:class:`~hrl_teach.envs.rewards.RewardSpec` sets one, is paid by :meth:`GridMaze.step`
only.

Bacon et al.'s code
-------------------
The ``fourrooms.py`` of Bacon et al.'s public code (reused, with changes, by later ports)
numbers states as above, with the goal state
62 = cell (7, 9), the east hallway, and starts uniformly over the other 103 states. Its
dynamics differ from its own docstring (the 1999 text, which we implement): when the
intended neighbour is a wall the agent stays put with probability 1; otherwise it moves
to the intended cell and then, with probability 1/3, on to a uniformly chosen free
neighbour *of that cell* (later ports, e.g. L. Weitkamp's PyTorch Option-Critic, slip to a
free neighbour of the *current* cell instead). Both are available as
:func:`hrl_teach.tabular.option_critic.bacon_code_dynamics` (``variant="authors"`` or
``"port"``). For the goal switch it draws a new goal, after 1000 episodes, uniformly from
the 21 states of :data:`BACON_GOAL_SWITCH_CELLS` (the lower-right room and its south
hallway) with the generator that also drives learning, so no single cell is "the" new
goal; the preset ``goal="lower_right"`` fixes the room's far corner (11, 11) (state 103,
one of those 21).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, replace
from functools import cached_property
from os import PathLike
from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces
from numba import njit

from hrl_teach.envs import kernels
from hrl_teach.envs.mazes import MAZE_NAMES, Maze, MazeError, resolve_maze
from hrl_teach.envs.rewards import RewardSpec, resolve_reward
from hrl_teach.errors import UserError

__all__ = [
    "ACTION_NAMES_4",
    "ACTION_NAMES_8",
    "BACON_GOAL_SWITCH_CELLS",
    "CLASSIC_FOUR_ROOMS",
    "CLASSIC_GOALS",
    "GRID_MAZE_NAMES",
    "LOWER_RIGHT_ROOM_CELLS",
    "GridMaze",
    "InvalidGridAction",
]

# --------------------------------------------------------------------------- layouts and constants

#: The four-rooms of Sutton, Precup & Singh (1999), 13 × 13 with the outer wall, as in
#: Bacon et al. (2017): 104 free cells, hallways at (3, 6), (6, 2), (7, 9), (10, 6).
CLASSIC_FOUR_ROOMS = """\
wwwwwwwwwwwww
w     w     w
w     w     w
w           w
w     w     w
w     w     w
ww wwww     w
w     www www
w     w     w
w     w     w
w           w
w     w     w
wwwwwwwwwwwww
"""

#: Named goals of the classic four-rooms: Bacon et al.'s default (state 62) and a fixed
#: cell of the lower-right room for the goal-switch experiment (module docstring).
CLASSIC_GOALS: dict[str, tuple[int, int]] = {"east_hallway": (7, 9), "lower_right": (11, 11)}

#: All 20 cells of the classic four-rooms' lower-right room (rows 8–11, cols 7–11).
LOWER_RIGHT_ROOM_CELLS: tuple[tuple[int, int], ...] = tuple((r, c) for r in range(8, 12) for c in range(7, 12))

#: The 21 cells Bacon et al.'s code draws the switched goal from (its states 68–72, 78–82,
#: 88–93, 99–103): the lower-right room plus the south hallway (10, 6).
BACON_GOAL_SWITCH_CELLS: tuple[tuple[int, int], ...] = tuple(sorted((*LOWER_RIGHT_ROOM_CELLS, (10, 6))))

#: Names accepted by ``GridMaze(maze=...)``: the paper's mazes and the classic four-rooms.
GRID_MAZE_NAMES: tuple[str, ...] = (*MAZE_NAMES, "classic_four_rooms")

#: Action names of the 8-heading lattice (action ``a`` = heading ``a·45°``).
ACTION_NAMES_8 = ("E", "NE", "N", "NW", "W", "SW", "S", "SE")
#: Action names of the 4-neighbour ASCII grids, in the same counter-clockwise order.
ACTION_NAMES_4 = ("E", "N", "W", "S")

# Moves as (Δeast, Δnorth) in cells, row a for action a.
_COMPASS_8 = np.array([[1, 0], [1, 1], [0, 1], [-1, 1], [-1, 0], [-1, -1], [0, -1], [1, -1]])
_COMPASS_4 = np.array([[1, 0], [0, 1], [-1, 0], [0, -1]])

_WALL_CHARS = "w#"
_FREE_CHARS = " ."
_GOAL_CHAR = "G"
_START_CHAR = "S"
_ASCII_LEGEND = "'w' or '#' wall, ' ' or '.' free, 'G' goal (free), 'S' start (free)"

_TOUCH_TOL = 1e-9  # a node closer than this to a wall touches it (as in Maze.is_free)
_MAX_P_BYTES = 2 * 1024**3
_MAX_LATTICE_NODES = 250_000
_RESET_OPTIONS = ("start",)

Cell = tuple[int, int]


class InvalidGridAction(gymnasium.error.InvalidAction, UserError):
    """An action that is not an integer in ``[0, n_actions)``."""


class GridTooLarge(UserError, MemoryError):
    """A dense model (``P``) that would not fit in memory; the message says how large and what to do."""


# --------------------------------------------------------------------------- numba kernels


@njit(cache=True)
def _node_clearances(xs, ys, segments):
    """Distance from each point ``(xs[k], ys[k])`` to the nearest wall segment.

    jit-compiled by Numba.
    """
    out = np.empty(xs.shape[0])
    for k in range(xs.shape[0]):
        out[k] = kernels.min_wall_distance(xs[k], ys[k], segments)
    return out


@njit(cache=True)
def _moves_touch_walls(x0, y0, x1, y1, segments):
    """For each move ``m``: does the closed segment ``(x0, y0)[m] → (x1, y1)[m]`` touch a wall?

    Touching includes grazing a wall's end point (:func:`kernels.segments_touch`).
    jit-compiled by Numba.
    """
    out = np.zeros(x0.shape[0], dtype=np.bool_)
    for m in range(x0.shape[0]):
        for w in range(segments.shape[0]):
            if kernels.segments_touch(
                x0[m], y0[m], x1[m], y1[m], segments[w, 0], segments[w, 1], segments[w, 2], segments[w, 3]
            ):
                out[m] = True
                break
    return out


# --------------------------------------------------------------------------- building layouts


@dataclass(frozen=True)
class _Layout:
    """What a constructor builds: geometry and defaults, before goal/start/reward are chosen."""

    name: str
    free: np.ndarray  # (H, W) bool
    action_vectors: np.ndarray  # (A, 2) int, (Δeast, Δnorth)
    action_names: tuple[str, ...]
    move_to: np.ndarray  # (S, A) int
    move_blocked: np.ndarray  # (S, A) bool
    default_goals: tuple[Cell, ...]
    default_start: Cell | None  # None: uniform over non-goal states
    default_reward: str
    default_slip: float
    goal_presets: dict[str, tuple[Cell, ...]]
    maze: Maze | None = None
    positions: np.ndarray | None = None  # (S, 2) metres, discretised mazes only


def _grid_moves(free: np.ndarray, action_vectors: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Neighbour of every state in every direction, on the grid alone.

    Returns ``(move_to, move_blocked, cells)``: a move is blocked when the neighbour is
    off the grid or not free, and then ``move_to[s, d] = s``.
    """
    cells = np.argwhere(free)  # row-major: the state numbering of the module docstring
    index = np.full(free.shape, -1, dtype=np.int64)
    index[cells[:, 0], cells[:, 1]] = np.arange(len(cells))
    rows = cells[:, 0:1] - action_vectors[None, :, 1]  # north is up: Δrow = −Δnorth
    cols = cells[:, 1:2] + action_vectors[None, :, 0]
    inside = (rows >= 0) & (rows < free.shape[0]) & (cols >= 0) & (cols < free.shape[1])
    target = np.where(inside, index[np.clip(rows, 0, free.shape[0] - 1), np.clip(cols, 0, free.shape[1] - 1)], -1)
    blocked = target < 0
    own = np.broadcast_to(np.arange(len(cells))[:, None], target.shape)
    return np.where(blocked, own, target), blocked, cells


def _lattice_axis(start: float, lo: float, hi: float, h: float) -> tuple[np.ndarray, int]:
    """Lattice coordinates ``start + h·i`` strictly inside ``(lo, hi)``, and the index of ``start``."""
    i_lo = math.floor((lo - start) / h) - 1
    i_hi = math.ceil((hi - start) / h) + 1
    i = np.arange(i_lo, i_hi + 1)
    coords = start + h * i
    keep = (coords > lo + _TOUCH_TOL) & (coords < hi - _TOUCH_TOL)
    return coords[keep], int(np.flatnonzero(i[keep] == 0)[0])


def _check_cell_size(cell_size: Any) -> float:
    if isinstance(cell_size, bool) or not isinstance(cell_size, (int, float, np.integer, np.floating)):
        raise UserError(f"cell_size must be a positive number of metres, got {type(cell_size).__name__} {cell_size!r}")
    if not (0 < cell_size < math.inf):
        raise UserError(f"cell_size must be a positive, finite number of metres, got {cell_size!r}")
    return float(cell_size)


def _layout_from_maze(maze: Maze, cell_size: float) -> _Layout:
    """Discretise ``maze`` on the lattice ``maze.start + cell_size·(i, j)`` (module docstring)."""
    x_min, x_max, y_min, y_max = maze.arena
    xs, start_col = _lattice_axis(maze.start[0], x_min, x_max, cell_size)
    ys_up, start_j = _lattice_axis(maze.start[1], y_min, y_max, cell_size)
    if len(xs) * len(ys_up) > _MAX_LATTICE_NODES:
        raise UserError(
            f"cell_size {cell_size} m gives a {len(ys_up)} × {len(xs)} lattice on arena {maze.arena}, more than "
            f"{_MAX_LATTICE_NODES} nodes; use a larger cell_size"
        )
    ys = ys_up[::-1]  # row 0 is the north edge
    start_row = len(ys) - 1 - start_j
    segments = maze.segments
    grid_x, grid_y = np.meshgrid(xs, ys)  # (H, W), row r at y = ys[r], col c at x = xs[c]
    clearance = _node_clearances(grid_x.ravel(), grid_y.ravel(), segments).reshape(grid_x.shape)
    free = clearance > _TOUCH_TOL

    move_to, blocked, cells = _grid_moves(free, _COMPASS_8)
    positions = np.column_stack([xs[cells[:, 1]], ys[cells[:, 0]]])
    # Moves between free nodes must not cross or graze a wall on the way.
    s_idx, d_idx = np.nonzero(~blocked)
    ends = positions[move_to[s_idx, d_idx]]
    touch = _moves_touch_walls(
        positions[s_idx, 0].copy(), positions[s_idx, 1].copy(), ends[:, 0].copy(), ends[:, 1].copy(), segments
    )
    blocked[s_idx[touch], d_idx[touch]] = True
    move_to[s_idx[touch], d_idx[touch]] = s_idx[touch]

    gx, gy = maze.goal
    in_goal = np.hypot(positions[:, 0] - gx, positions[:, 1] - gy) < maze.goal_radius
    goals = tuple((int(r), int(c)) for r, c in cells[in_goal])
    if not goals:
        raise MazeError(
            f"no lattice node of maze {maze.name!r} (spacing {cell_size} m from start {maze.start}) lies within "
            f"goal_radius {maze.goal_radius} of goal {maze.goal}; use a smaller cell_size or a larger goal_radius"
        )
    return _Layout(
        name=f"{maze.name}_grid",
        free=free,
        action_vectors=_COMPASS_8,
        action_names=ACTION_NAMES_8,
        move_to=move_to,
        move_blocked=blocked,
        default_goals=goals,
        default_start=(start_row, start_col),
        default_reward="paper",
        default_slip=0.0,
        goal_presets={},
        maze=maze,
        positions=positions,
    )


def _parse_ascii(text: str) -> tuple[np.ndarray, list[Cell], list[Cell]]:
    """``(free, goal_cells, start_cells)`` of an ASCII picture (legend: :data:`_ASCII_LEGEND`)."""
    if not isinstance(text, str):
        raise UserError(f"an ASCII layout must be a string, got {type(text).__name__}")
    lines = text.split("\n")
    while lines and not lines[0].strip():
        lines.pop(0)
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines:
        raise UserError(f"the ASCII layout is empty; draw the grid with {_ASCII_LEGEND}")
    width = len(lines[0])
    for r, line in enumerate(lines):
        if len(line) != width:
            raise UserError(
                f"every row of an ASCII layout must have the same length: row 0 has {width} characters, "
                f"row {r} has {len(line)} ({line!r}); pad it with wall or free characters"
            )
    free = np.zeros((len(lines), width), dtype=bool)
    goals: list[Cell] = []
    starts: list[Cell] = []
    for r, line in enumerate(lines):
        for c, ch in enumerate(line):
            if ch in _WALL_CHARS:
                continue
            if ch not in _FREE_CHARS + _GOAL_CHAR + _START_CHAR:
                raise UserError(f"unknown character {ch!r} at (row, col) ({r}, {c}); the legend is {_ASCII_LEGEND}")
            free[r, c] = True
            if ch == _GOAL_CHAR:
                goals.append((r, c))
            elif ch == _START_CHAR:
                starts.append((r, c))
    if len(starts) > 1:
        raise UserError(f"an ASCII layout may mark at most one start 'S', found {len(starts)} at {starts}")
    if not free.any():
        raise UserError("the ASCII layout has no free cell; mark free cells with ' ' or '.'")
    return free, goals, starts


def _layout_from_ascii(text: str, name: str, presets: dict[str, tuple[Cell, ...]] | None = None) -> _Layout:
    """A 4-neighbour grid from an ASCII picture; 'G' cells are the default goals, 'S' the default start."""
    free, goals, starts = _parse_ascii(text)
    move_to, blocked, _ = _grid_moves(free, _COMPASS_4)
    return _Layout(
        name=name,
        free=free,
        action_vectors=_COMPASS_4,
        action_names=ACTION_NAMES_4,
        move_to=move_to,
        move_blocked=blocked,
        default_goals=tuple(goals),
        default_start=starts[0] if starts else None,
        default_reward="classic",
        default_slip=1.0 / 3.0,
        goal_presets=presets or {},
    )


def _classic_layout() -> _Layout:
    presets = {key: (cell,) for key, cell in CLASSIC_GOALS.items()}
    layout = _layout_from_ascii(CLASSIC_FOUR_ROOMS, "classic_four_rooms", presets)
    return replace(layout, default_goals=presets["east_hallway"])


# --------------------------------------------------------------------------- the environment


class GridMaze(gymnasium.Env):
    """A gridworld with its exact model ``P``, ``R``: a discretised paper maze or an ASCII grid.

    Description
        A finite MDP in the representation of the module docstring. Build it with

        * ``GridMaze()`` or :meth:`GridMaze.classic_four_rooms`: the four-rooms of
          Sutton, Precup & Singh (1999) as used by Bacon et al. (2017);
        * ``GridMaze(maze="four_rooms")``, ``GridMaze(maze=my_maze)`` or
          :meth:`GridMaze.from_maze`: a :class:`~hrl_teach.envs.mazes.Maze` on the
          lattice ``start + cell_size·(i, j)`` (8 headings, deterministic, docs/paper_setup.md §1–2);
        * ``GridMaze(layout=text)`` or :meth:`GridMaze.from_ascii`: your own ASCII grid
          (``'w'``/``'#'`` wall, ``' '``/``'.'`` free, ``'G'`` goal, ``'S'`` start).

    Action space
        ``Discrete(n_actions)``: counter-clockwise compass headings starting east. 8 on
        a discretised maze (0 E, 1 NE, 2 N, 3 NW, 4 W, 5 SW, 6 S, 7 SE), 4 on an ASCII
        grid (0 E, 1 N, 2 W, 3 S). ``action_vectors[a]`` is the move as (Δeast, Δnorth).
        With probability ``slip`` the agent moves in one of the other directions instead,
        uniformly (classic: ``slip = 1/3``, i.e. 2/3 intended and 1/9 each other).

    Observation space
        ``Discrete(n_states)``: the state number, row-major over the free cells with row
        0 at the north (module docstring). ``cell_of(s)`` gives ``(row, col)``;
        ``position_of(s)`` the ``(x, y)`` in metres on a discretised maze.

    Rewards
        A :class:`~hrl_teach.envs.rewards.RewardSpec`, chosen in the order goal,
        timeout, blocked, step: ``goal`` on entering a goal state, ``blocked`` when the
        actual move hit a wall (the agent stayed put), ``step`` otherwise. Default
        ``"paper"`` (−0.5 step, −1 blocked, +10 goal) on a discretised maze, ``"classic"``
        (0 per step, +1 at the goal) on an ASCII grid. ``R[s, a]`` is the expectation.

    Episode end
        ``terminated`` on entering a goal state (goal states are absorbing with zero
        reward in ``P``/``R``; stepping on after termination stays there with reward 0).
        ``truncated`` when ``max_episode_steps`` steps have been taken; a spec with
        ``timeout`` set pays that reward on this step, and with ``timeout_is_terminal``
        the step is reported ``terminated`` too (the authors' code, docs/paper_setup.md §4).
        ``info`` holds ``cell`` (row, col), ``blocked``, ``at_goal`` and ``direction``
        (the direction actually moved, ``None`` after reset or at an absorbing goal).

    Arguments
        maze: a :class:`Maze`, or a name from :data:`GRID_MAZE_NAMES`. ``None`` (with no
            ``layout``): the classic four-rooms.
        layout: an ASCII picture instead of ``maze``.
        goal: ``None`` (the layout's: the maze's goal disc, ``'G'`` cells, or the classic
            east hallway), a preset name (classic: ``"east_hallway"``, ``"lower_right"``),
            one ``(row, col)`` or a sequence of them.
        start: ``None`` (the layout's: the maze's start node, the ``'S'`` cell, or random
            for ASCII grids), ``"random"`` (uniform over non-goal states each episode,
            as Bacon et al.), or a fixed ``(row, col)``.
        reward: a preset name, :class:`RewardSpec` or dict (:func:`resolve_reward`);
            ``None``: the layout's default (see Rewards).
        slip: probability in ``[0, 1]`` of moving in another direction than intended,
            spread evenly over the other ``A − 1``; ``None``: 0 on a maze, 1/3 on ASCII.
        max_episode_steps: time limit (default 1000, the paper's horizon); ``None``: none.
            Register this class without Gymnasium's own ``max_episode_steps`` so the
            timeout reward is paid.
        cell_size: lattice spacing in metres for a maze (default 0.5, the step length).
        name: a name for an ASCII grid (default ``"ascii_grid"``).
        render_mode: ``None`` or ``"ansi"`` (a text picture: ``A`` agent, ``G`` goal).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["ansi"], "render_fps": 4}

    def __init__(
        self,
        maze: str | Maze | None = None,
        *,
        layout: str | None = None,
        goal: Any = None,
        start: Any = None,
        reward: str | RewardSpec | dict[str, Any] | None = None,
        slip: float | None = None,
        max_episode_steps: int | None = 1000,
        cell_size: float | None = None,
        name: str | None = None,
        render_mode: str | None = None,
    ) -> None:
        built = self._build_layout(maze, layout, cell_size, name)
        self.name: str = built.name
        self.maze: Maze | None = built.maze
        self.free: np.ndarray = _read_only(built.free)
        self.cells: np.ndarray = _read_only(np.argwhere(built.free))
        self._index = np.full(built.free.shape, -1, dtype=np.int64)
        self._index[self.cells[:, 0], self.cells[:, 1]] = np.arange(len(self.cells))
        self.n_states: int = len(self.cells)
        self.n_actions: int = len(built.action_vectors)
        self.action_vectors: np.ndarray = _read_only(built.action_vectors.astype(float))
        self.action_names: tuple[str, ...] = built.action_names
        self.move_to: np.ndarray = _read_only(built.move_to)
        self.move_blocked: np.ndarray = _read_only(built.move_blocked)
        self._positions = None if built.positions is None else _read_only(built.positions)

        goal_cells = self._resolve_goal(goal, built)
        self.goal_states: np.ndarray = _read_only(np.array(sorted({self._state_of(c, "goal") for c in goal_cells})))
        self._is_goal = np.zeros(self.n_states, dtype=bool)
        self._is_goal[self.goal_states] = True
        self.start_cell: Cell | None = self._resolve_start(start, built)
        self.slip: float = self._check_slip(built.default_slip if slip is None else slip)
        self.direction_probs: np.ndarray = _read_only(self._direction_probs(self.slip, self.n_actions))
        self._cumulative = np.cumsum(self.direction_probs, axis=1)
        self.reward: RewardSpec = resolve_reward(built.default_reward if reward is None else reward)
        self.max_episode_steps: int | None = self._check_horizon(max_episode_steps)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise UserError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode
        self._check_goal_reachable()

        self.observation_space = spaces.Discrete(self.n_states)
        self.action_space = spaces.Discrete(self.n_actions)
        self._non_goal_states = np.flatnonzero(~self._is_goal)
        self._state: int | None = None
        self._elapsed = 0

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_maze(cls, maze: str | Maze, **kwargs: Any) -> GridMaze:
        """A :class:`Maze` (or a paper maze's name) on its lattice; ``kwargs`` as for :class:`GridMaze`."""
        return cls(maze=maze, **kwargs)

    @classmethod
    def from_ascii(cls, text: str, **kwargs: Any) -> GridMaze:
        """A grid drawn in ASCII (``'w'``/``'#'`` wall, ``' '``/``'.'`` free, ``'G'`` goal, ``'S'`` start)."""
        return cls(layout=text, **kwargs)

    @classmethod
    def classic_four_rooms(cls, **kwargs: Any) -> GridMaze:
        """The four-rooms of Sutton, Precup & Singh (1999) / Bacon et al. (2017): 104 states, slip 1/3."""
        return cls(maze="classic_four_rooms", **kwargs)

    @staticmethod
    def _build_layout(maze: Any, layout: Any, cell_size: Any, name: Any) -> _Layout:
        """Dispatch on the arguments: the classic four-rooms, an ASCII picture, or a :class:`Maze`."""
        if maze is not None and layout is not None:
            raise UserError("give either maze= (a Maze or a maze name) or layout= (an ASCII picture), not both")
        is_classic = layout is None and (maze is None or (isinstance(maze, str) and maze == "classic_four_rooms"))
        if (is_classic or layout is not None) and cell_size is not None:
            raise UserError("cell_size applies to discretised continuous mazes only; ASCII grids have no metres")
        if is_classic:
            if name is not None:
                raise UserError("name applies to ASCII layouts only; the classic four-rooms is named already")
            return _classic_layout()
        if layout is not None:
            if name is not None and (not isinstance(name, str) or not name):
                raise UserError(f"name must be a non-empty string, got {name!r}")
            return _layout_from_ascii(layout, name or "ascii_grid")
        if name is not None:
            raise UserError("name applies to ASCII layouts only; a discretised maze is named after its Maze")
        if isinstance(maze, (str, PathLike)):
            try:
                maze = resolve_maze(maze)  # a name, or the path of a .json maze file
            except MazeError:
                if str(maze).endswith(".json") or isinstance(maze, PathLike):
                    raise  # the file's own problem
                raise MazeError(
                    f"unknown maze {maze!r}; choose one of {list(GRID_MAZE_NAMES)}, pass a Maze object, "
                    "or draw your own grid with GridMaze.from_ascii(text)"
                ) from None
        if not isinstance(maze, Maze):
            raise UserError(
                f"maze must be a Maze, a .json path or one of the names {list(GRID_MAZE_NAMES)}, "
                f"got {type(maze).__name__}"
            )
        return _layout_from_maze(maze, _check_cell_size(0.5 if cell_size is None else cell_size))

    # ------------------------------------------------------------------ argument checks
    def _resolve_goal(self, goal: Any, built: _Layout) -> tuple[Cell, ...]:
        if goal is None:
            if not built.default_goals:
                raise UserError(
                    f"layout {built.name!r} has no goal: mark goal cells with 'G' or pass goal=(row, col) "
                    "or a sequence of cells"
                )
            return built.default_goals
        if isinstance(goal, str):
            if goal not in built.goal_presets:
                allowed = sorted(built.goal_presets) or "none on this layout"
                raise UserError(
                    f"unknown goal preset {goal!r} for {built.name!r}; presets: {allowed}; "
                    "or pass goal=(row, col) or a sequence of cells"
                )
            return built.goal_presets[goal]
        arr = np.asarray(goal, dtype=object)
        if arr.shape == (2,):
            return (self._as_cell(goal, "goal"),)
        if arr.ndim == 2 and arr.shape[1] == 2 and arr.shape[0] > 0:
            return tuple(self._as_cell(c, "goal") for c in goal)
        raise UserError(f"goal must be None, a preset name, a (row, col) pair or a sequence of them, got {goal!r}")

    def _resolve_start(self, start: Any, built: _Layout) -> Cell | None:
        if start is None:
            start = built.default_start if built.default_start is not None else "random"
        if isinstance(start, str):
            if start != "random":
                raise UserError(f"start must be None, 'random' or a (row, col) cell, got {start!r}")
            if self._is_goal.all():
                raise UserError("every state is a goal, so no start is left; choose fewer goal cells")
            return None
        return self._check_start_cell(start)

    def _check_start_cell(self, start: Any) -> Cell:
        cell = self._as_cell(start, "start")
        s = self._state_of(cell, "start")
        if self._is_goal[s]:
            raise UserError(f"start {cell} is a goal cell; start somewhere else (goal states: {self._goal_cells()})")
        return cell

    @staticmethod
    def _as_cell(value: Any, what: str) -> Cell:
        if not isinstance(value, (tuple, list, np.ndarray)) or len(value) != 2:
            raise UserError(f"{what} must be a (row, col) pair of integers, got {value!r}")
        for v in value:
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)):
                raise UserError(f"{what} must be a (row, col) pair of integers, got {value!r}")
        return int(value[0]), int(value[1])

    @staticmethod
    def _check_slip(slip: Any) -> float:
        if isinstance(slip, bool) or not isinstance(slip, (int, float, np.integer, np.floating)):
            raise UserError(f"slip must be a probability in [0, 1], got {type(slip).__name__} {slip!r}")
        if not (0.0 <= slip <= 1.0):
            raise UserError(f"slip must be a probability in [0, 1], got {slip!r}")
        return float(slip)

    @staticmethod
    def _check_horizon(steps: Any) -> int | None:
        if steps is None:
            return None
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
            raise UserError(f"max_episode_steps must be a positive integer or None (no limit), got {steps!r}")
        return int(steps)

    @staticmethod
    def _direction_probs(slip: float, n: int) -> np.ndarray:
        """``[a, d]``: ``1 − slip`` on the diagonal, ``slip/(n − 1)`` elsewhere (Sutton et al. 1999, §5)."""
        probs = np.full((n, n), slip / (n - 1))
        np.fill_diagonal(probs, 1.0 - slip)
        return probs

    def _check_goal_reachable(self) -> None:
        """Breadth-first search backwards from the goals; every start must reach one."""
        reached = self._is_goal.copy()
        preds: list[list[int]] = [[] for _ in range(self.n_states)]
        for s, t in zip(*np.nonzero(~self.move_blocked), strict=True):
            preds[int(self.move_to[s, t])].append(int(s))
        queue = deque(int(g) for g in self.goal_states)
        while queue:
            for p in preds[queue.popleft()]:
                if not reached[p]:
                    reached[p] = True
                    queue.append(p)
        starts = [self.state_of(*self.start_cell)] if self.start_cell is not None else np.flatnonzero(~reached)
        stuck = [tuple(int(v) for v in self.cells[s]) for s in starts if not reached[s]]
        if stuck:
            where = f"start {stuck[0]}" if self.start_cell is not None else f"the (random) start cells {stuck[:5]}"
            raise MazeError(
                f"no goal of {self.name!r} can be reached from {where}; connect them to a goal, wall them off, "
                "or choose a fixed start"
            )

    def shortest_path(self, start: Cell | None = None) -> list[int]:
        """Actions of a shortest path from ``start`` (default: the start cell) to the nearest goal.

        Breadth-first search over the *intended* moves (``move_to[s, a]`` for unblocked
        ``a``); ties go to the lowest action number. With ``slip = 0`` (the discretised
        mazes) following these actions reaches the goal in ``len(path)`` steps, the
        shortest possible episode.
        """
        if start is None:
            if self.start_cell is None:
                raise UserError(f"{self.name!r} has a random start: pass start=(row, col)")
            start = self.start_cell
        source = self._state_of(self._as_cell(start, "start"), "start")
        came_from = {source: (-1, -1)}
        queue = deque([source])
        while queue:
            s = queue.popleft()
            if self._is_goal[s]:
                actions = []
                while came_from[s][0] >= 0:
                    s, a = came_from[s]
                    actions.append(a)
                return actions[::-1]
            for a in range(self.n_actions):
                t = int(self.move_to[s, a])
                if not self.move_blocked[s, a] and t not in came_from:
                    came_from[t] = (s, a)
                    queue.append(t)
        raise MazeError(f"no goal of {self.name!r} can be reached from {tuple(start)}")

    # ------------------------------------------------------------------ numbering
    def state_of(self, row: int, col: int) -> int:
        """The state number of cell ``(row, col)`` (row 0 north, col 0 west)."""
        return self._state_of(self._as_cell((row, col), "cell"), "cell")

    def _state_of(self, cell: Cell, what: str) -> int:
        row, col = cell
        height, width = self.free.shape
        if not (0 <= row < height and 0 <= col < width):
            raise UserError(
                f"{what} {cell} is outside the grid: rows go 0..{height - 1} (north to south), "
                f"cols 0..{width - 1} (west to east)"
            )
        s = int(self._index[row, col])
        if s < 0:
            raise UserError(f"{what} {cell} is a wall, not a state; choose a free cell (see env.free)")
        return s

    def cell_of(self, s: int) -> Cell:
        """The ``(row, col)`` of state ``s``."""
        s = self._check_state(s)
        return int(self.cells[s, 0]), int(self.cells[s, 1])

    def position_of(self, s: int) -> tuple[float, float]:
        """The ``(x, y)`` in metres of state ``s`` (discretised mazes only)."""
        if self._positions is None:
            raise UserError(f"{self.name!r} is an ASCII grid: its cells have no position in metres")
        s = self._check_state(s)
        return float(self._positions[s, 0]), float(self._positions[s, 1])

    @property
    def positions(self) -> np.ndarray:
        """``(S, 2)`` array of ``(x, y)`` in metres (discretised mazes only)."""
        if self._positions is None:
            raise UserError(f"{self.name!r} is an ASCII grid: its cells have no position in metres")
        return self._positions

    def _check_state(self, s: Any) -> int:
        if isinstance(s, (bool, np.bool_)) or not isinstance(s, (int, np.integer)):
            raise UserError(f"a state must be an integer in [0, {self.n_states}), got {type(s).__name__} {s!r}")
        if not (0 <= s < self.n_states):
            raise UserError(f"state {s} is out of range; states are 0..{self.n_states - 1}")
        return int(s)

    def _goal_cells(self) -> list[Cell]:
        return [self.cell_of(int(g)) for g in self.goal_states]

    # ------------------------------------------------------------------ the model
    @cached_property
    def P(self) -> np.ndarray:
        """``(S, A, S)`` transition probabilities ``P[s, a, s′]`` (module docstring); goals absorbing."""
        n_s, n_a = self.n_states, self.n_actions
        if n_s * n_a * n_s * 8 > _MAX_P_BYTES:
            raise GridTooLarge(
                f"P would hold {n_s}×{n_a}×{n_s} float64 ({n_s * n_a * n_s * 8 / 1024**3:.1f} GiB); "
                "use a larger cell_size, or move_to/move_blocked/direction_probs directly"
            )
        P = np.zeros((n_s, n_a, n_s))
        s_idx = np.arange(n_s)[:, None]
        a_idx = np.arange(n_a)[None, :]
        for d in range(n_a):
            # each (s, a) pair appears once per d, so += on fancy indices accumulates correctly
            P[s_idx, a_idx, self.move_to[:, d][:, None]] += self.direction_probs[:, d][None, :]
        goals = self.goal_states
        P[goals] = 0.0
        P[goals, :, goals] = 1.0
        return _read_only(P)

    @cached_property
    def R(self) -> np.ndarray:
        """``(S, A)`` expected reward ``R[s, a] = Σ_d direction_probs[a, d]·r(s, d)``; zero at goals."""
        spec = self.reward
        r_dir = np.where(self.move_blocked, spec.blocked, spec.step)
        r_dir = np.where(self._is_goal[self.move_to], spec.goal, r_dir)
        R = r_dir @ self.direction_probs.T
        R[self.goal_states] = 0.0
        return _read_only(R)

    # ------------------------------------------------------------------ Gymnasium API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[int, dict[str, Any]]:
        """Start an episode; returns ``(state, info)``.

        The start is ``options["start"]`` (a free, non-goal ``(row, col)``) if given, else
        ``start_cell``, else a state drawn uniformly from the non-goal states with
        ``self.np_random`` (seeded by ``seed``, Gymnasium's convention).
        """
        super().reset(seed=seed)
        start = self._reset_start(options)
        if start is not None:
            self._state = self.state_of(*start)
        else:
            self._state = int(self._non_goal_states[self.np_random.integers(len(self._non_goal_states))])
        self._elapsed = 0
        return self._state, self._info(blocked=False, direction=None)

    def _reset_start(self, options: dict[str, Any] | None) -> Cell | None:
        if options is None:
            return self.start_cell
        if not isinstance(options, dict):
            raise UserError(f"options must be a dict or None, got {type(options).__name__}")
        unknown = sorted(set(options) - set(_RESET_OPTIONS))
        if unknown:
            raise UserError(f"unknown reset option(s) {unknown}; allowed keys are {list(_RESET_OPTIONS)}")
        if options.get("start") is None:
            return self.start_cell
        return self._check_start_cell(options["start"])

    def step(self, action: Any) -> tuple[int, float, bool, bool, dict[str, Any]]:
        """Move once: sample the actual direction from ``direction_probs[action]``, then ``move_to``."""
        a = self._check_action(action)
        if self._state is None:
            raise gymnasium.error.ResetNeeded("call reset() before step()")
        s = self._state
        self._elapsed += 1
        timeout = self.max_episode_steps is not None and self._elapsed >= self.max_episode_steps
        if self._is_goal[s]:  # only after termination: the goal is absorbing, as in P and R
            return s, 0.0, True, timeout, self._info(blocked=False, direction=None)
        d = self._sample_direction(a)
        s_next = int(self.move_to[s, d])
        blocked = bool(self.move_blocked[s, d])
        at_goal = bool(self._is_goal[s_next])
        self._state = s_next
        reward = self._reward(at_goal, timeout, blocked)
        terminated = at_goal or (timeout and self.reward.timeout_is_terminal)
        return s_next, reward, terminated, timeout, self._info(blocked=blocked, direction=d)

    def _check_action(self, action: Any) -> int:
        if isinstance(action, np.ndarray) and action.shape == () and np.issubdtype(action.dtype, np.integer):
            action = action.item()
        if isinstance(action, (bool, np.bool_)) or not isinstance(action, (int, np.integer)):
            raise InvalidGridAction(
                f"action must be an integer in [0, {self.n_actions}) ({', '.join(self.action_names)}), "
                f"got {type(action).__name__} {action!r}"
            )
        if not (0 <= action < self.n_actions):
            raise InvalidGridAction(
                f"action {action} is out of range; allowed are 0..{self.n_actions - 1} ({', '.join(self.action_names)})"
            )
        return int(action)

    def _sample_direction(self, a: int) -> int:
        if self.slip == 0.0:
            return a
        u = self.np_random.random()
        return min(int(np.searchsorted(self._cumulative[a], u, side="right")), self.n_actions - 1)

    def _reward(self, at_goal: bool, timeout: bool, blocked: bool) -> float:
        """Goal, else timeout (if the spec sets one), else blocked, else step (rewards.py)."""
        spec = self.reward
        if at_goal:
            return float(spec.goal)
        if timeout and spec.timeout is not None:
            return float(spec.timeout)
        if blocked:
            return float(spec.blocked)
        return float(spec.step)

    def _info(self, blocked: bool, direction: int | None) -> dict[str, Any]:
        return {
            "cell": self.cell_of(self._state),
            "blocked": blocked,
            "at_goal": bool(self._is_goal[self._state]),
            "direction": direction,
        }

    def render(self) -> str | None:
        """``"ansi"``: the grid as text, ``w`` wall, ``G`` goal, ``A`` agent (drawn over a goal)."""
        if self.render_mode is None:
            gymnasium.logger.warn("render() called without render_mode; construct GridMaze(render_mode='ansi')")
            return None
        picture = np.where(self.free, " ", "w").astype("<U1")
        for r, c in self._goal_cells():
            picture[r, c] = "G"
        if self._state is not None:
            r, c = self.cell_of(self._state)
            picture[r, c] = "A"
        return "\n".join("".join(row) for row in picture) + "\n"


def _read_only(arr: np.ndarray) -> np.ndarray:
    arr = np.ascontiguousarray(arr)
    arr.setflags(write=False)
    return arr
