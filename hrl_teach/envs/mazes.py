"""Mazes of the continuous world: wall segments in a rectangular arena, a start and a goal.

A :class:`Maze` is plain, validated data. The paper's three mazes (docs/paper_setup.md §2) are
available by name through :func:`get_maze`; user mazes are built with :class:`Maze`
directly or loaded from JSON with :func:`load_maze`. Coordinates are metres, x east,
y north, origin at the arena centre. The discretised gridworld of a maze is built from
the same object (:mod:`hrl_teach.envs.grid`), so the two cannot drift apart.

JSON format (every field but ``walls``, ``start`` and ``goal`` optional)::

    {"name": "my_maze",
     "arena": [-3, 3, -3, 3],                    # x_min, x_max, y_min, y_max
     "walls": [[x1, y1, x2, y2], ...],           # inner walls; the arena edge is implied
     "start": [-2.5, -2.5], "start_heading": 1.5707963267948966,
     "goal": [2.5, 2.5], "goal_radius": 0.8,
     "place_cells_per_side": 16}
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from functools import cache, cached_property
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

from hrl_teach.envs import kernels
from hrl_teach.errors import UserError

__all__ = [
    "MAX_ARENA_SIDE",
    "MAX_MAZE_FILE_BYTES",
    "MAX_PLACE_CELLS_PER_SIDE",
    "MAX_WALLS",
    "MAZE_NAMES",
    "ROBOT",
    "Maze",
    "MazeError",
    "RobotGeometry",
    "check_place_cells_per_side",
    "get_maze",
    "load_maze",
    "resolve_maze",
    "save_maze",
]


class MazeError(UserError):
    """A maze definition that cannot be used; the message names the field and the fix."""


@dataclass(frozen=True)
class RobotGeometry:
    """The numbers of the move rule (docs/paper_setup.md §1); see :func:`hrl_teach.envs.kernels.move`."""

    step_length: float = 0.5
    """Metres driven by one unobstructed action (Webots' real steps were 0.40–0.45)."""
    block_distance: float = 0.5
    """A wall point closer than this inside the blocking cone refuses the move."""
    block_half_angle: float = math.radians(18.0)
    """Half-angle of the blocking cone, radians."""
    stop_distance: float = 0.4
    """The robot stops early this far from the nearest wall point in the stopping cone."""
    stop_half_angle: float = math.radians(19.8)
    """Half-angle of the stopping cone, radians."""

    def __post_init__(self) -> None:
        for name in ("step_length", "block_distance", "stop_distance"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (0 < value < math.inf):
                raise UserError(f"robot {name} must be a positive, finite number of metres, got {_short(value)}")
        for name in ("block_half_angle", "stop_half_angle"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (0 < value < math.pi / 2):
                raise UserError(f"robot {name} must be in (0, π/2) radians, got {_short(value)}")

    @cached_property
    def motion(self) -> kernels.Motion:
        """These numbers in the form the kernels take."""
        return kernels.Motion(
            float(self.step_length),
            float(self.block_distance),
            float(self.block_half_angle),
            float(self.stop_distance),
            float(self.stop_half_angle),
        )


#: The robot of the paper.
ROBOT = RobotGeometry()

_REACHABILITY_RESOLUTION = 0.05  # metres; positions closer than this are merged by the search

#: The largest arena side, metres: the reachability search keeps a 5 cm grid over the arena
#: (33 bytes a square: 21 MB at 40 m × 40 m, where an empty room's search takes seconds).
MAX_ARENA_SIDE = 40.0
#: The largest place-cell grid side: 256 × 256 = 65,536 cells, 256 KiB a float32 observation.
MAX_PLACE_CELLS_PER_SIDE = 256
#: The most inner walls: every move checks every wall (the reachability check of 1,000 takes seconds).
MAX_WALLS = 1000
#: The largest maze file read, bytes (the paper's mazes take under 2 kB).
MAX_MAZE_FILE_BYTES = 10 * 2**20

_NUMBER_ERRORS = (TypeError, ValueError, OverflowError)  # OverflowError: an integer too large for a float


def _as_point(value: Any, field_name: str) -> tuple[float, float]:
    try:
        arr = np.asarray(value, dtype=float)
    except _NUMBER_ERRORS:
        raise MazeError(f"{field_name} must be a pair of numbers (x, y) in metres, got {_short(value)}") from None
    if arr.shape != (2,):
        raise MazeError(
            f"{field_name} must be a pair of numbers (x, y) in metres, got shape {arr.shape}: {_short(value)}"
        )
    if not np.all(np.isfinite(arr)):
        raise MazeError(f"{field_name} must be finite, got {_short(value)}")
    return float(arr[0]), float(arr[1])


def _as_number(value: Any, field_name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise MazeError(f"{field_name} must be a number, got {type(value).__name__} {_short(value)}")
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not math.isfinite(number):
        raise MazeError(f"{field_name} must be a finite number, got {_short(value)}")
    return number


def _short(value: Any, limit: int = 60) -> str:
    """``repr(value)``, cut to ``limit`` characters (a 401-digit number is not worth printing whole)."""
    if isinstance(value, int) and abs(value) >= 10**limit:
        return f"a {len(str(abs(value)))}-digit number"
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 1] + "…"


@dataclass(frozen=True)
class Maze:
    """A continuous maze: wall segments inside a rectangular arena, a start pose and a goal.

    Construction validates everything and raises :class:`MazeError` naming the field
    and the fix: walls outside the arena, zero-length or non-finite walls, a start or
    goal outside the arena or touching a wall, a start already inside the goal, a goal
    the robot cannot reach, wrong types or shapes.
    """

    name: str
    """Identifier, used in env ids and figure names."""
    walls: np.ndarray
    """Inner walls, shape ``(W, 4)``: rows ``x1, y1, x2, y2`` in metres (W may be 0)."""
    start: tuple[float, float]
    """Start position; the robot starts here every episode."""
    goal: tuple[float, float]
    """Goal point; the episode ends when the robot is within ``goal_radius`` of it."""
    arena: tuple[float, float, float, float] = (-3.0, 3.0, -3.0, 3.0)
    """``(x_min, x_max, y_min, y_max)``; its four edges are walls too."""
    goal_radius: float = 0.8
    """Goal reached when ``|p − goal| < goal_radius`` after a move (docs/paper_setup.md §1)."""
    start_heading: float = math.pi / 2
    """Heading at the start, radians (north, as in the paper)."""
    place_cells_per_side: int = 16
    """Place-cell centres form this many × this many grid over the arena (docs/paper_setup.md §3)."""
    description: str = field(default="", compare=False)
    """One line for humans."""
    check_reachable: bool = field(default=True, compare=False, repr=False)
    """Run the reachability search at construction (False skips it: the paper's mazes are
    known to be reachable, which a test checks, and the search is slow with
    ``NUMBA_DISABLE_JIT=1``)."""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not re.fullmatch(r"[\w.-]{1,64}", self.name):
            raise MazeError(
                "name must be 1 to 64 letters, digits, '_', '-' or '.' (it names files and env ids), "
                f"got {_short(self.name)}"
            )
        arena = np.asarray(self.arena, dtype=float) if _is_numeric_seq(self.arena) else None
        if arena is None or arena.shape != (4,) or not np.all(np.isfinite(arena)):
            raise MazeError(
                f"arena must be four finite numbers (x_min, x_max, y_min, y_max), got {_short(self.arena, 120)}"
            )
        if not (arena[0] < arena[1] and arena[2] < arena[3]):
            raise MazeError(f"arena must satisfy x_min < x_max and y_min < y_max, got {tuple(arena)}")
        width, height = arena[1] - arena[0], arena[3] - arena[2]
        if max(width, height) > MAX_ARENA_SIDE:
            raise MazeError(
                f"the arena is {_metres(width)} × {_metres(height)} m; its sides must be at most {MAX_ARENA_SIDE:g} m "
                f"(the reachability search keeps a {_REACHABILITY_RESOLUTION * 100:g} cm grid over it): "
                "scale the maze down"
            )
        object.__setattr__(self, "arena", tuple(float(v) for v in arena))
        object.__setattr__(self, "walls", self._validated_walls(self.walls))
        object.__setattr__(self, "start", _as_point(self.start, "start"))
        object.__setattr__(self, "goal", _as_point(self.goal, "goal"))
        object.__setattr__(self, "goal_radius", _as_number(self.goal_radius, "goal_radius"))
        object.__setattr__(self, "start_heading", _as_number(self.start_heading, "start_heading"))
        if self.goal_radius <= 0:
            raise MazeError(f"goal_radius must be positive (metres), got {self.goal_radius}")
        n_side = self.place_cells_per_side
        object.__setattr__(self, "place_cells_per_side", check_place_cells_per_side(n_side, MazeError))
        if not isinstance(self.description, str):
            raise MazeError(
                f"description must be a string (one line for humans), got {type(self.description).__name__}"
            )
        self._check_free("start", self.start)
        self._check_free("goal", self.goal)
        if math.dist(self.start, self.goal) < self.goal_radius:
            raise MazeError(
                f"start {self.start} is already within goal_radius {self.goal_radius} of goal {self.goal}; "
                "move the start or the goal apart, or shrink goal_radius"
            )
        if self.check_reachable and not self.goal_is_reachable():
            raise MazeError(
                f"goal {self.goal} of maze {self.name!r} cannot be reached by the robot from start {self.start}: "
                f"walls enclose it or leave gaps narrower than the robot needs (it refuses to move towards a wall "
                f"closer than {ROBOT.block_distance} m); widen the gaps or move the goal"
            )

    # ----------------------------------------------------------------- validation
    def _validated_walls(self, walls: Any) -> np.ndarray:
        try:
            arr = np.array(walls, dtype=float)
        except _NUMBER_ERRORS:
            raise MazeError(
                "walls must be a list of [x1, y1, x2, y2] rows of numbers (metres), "
                f"got {type(walls).__name__} that does not convert to numbers"
            ) from None
        if arr.size == 0:
            arr = arr.reshape(0, 4)
        if arr.ndim != 2 or arr.shape[1] != 4:
            raise MazeError(f"walls must have shape (W, 4) with rows x1, y1, x2, y2; got shape {arr.shape}")
        if len(arr) > MAX_WALLS:
            raise MazeError(
                f"the maze has {len(arr):,} walls; at most {MAX_WALLS:,} (every move checks every wall): "
                "join collinear walls or simplify the maze"
            )
        x_min, x_max, y_min, y_max = self.arena
        tol = 1e-9
        for i, (x1, y1, x2, y2) in enumerate(arr):
            if not np.all(np.isfinite([x1, y1, x2, y2])):
                raise MazeError(f"walls[{i}] = {arr[i].tolist()} has NaN or infinite coordinates; give finite numbers")
            if math.hypot(x2 - x1, y2 - y1) < 1e-9:
                raise MazeError(f"walls[{i}] = {arr[i].tolist()} has zero length; remove it or give two distinct ends")
            for x, y in ((x1, y1), (x2, y2)):
                if not (x_min - tol <= x <= x_max + tol and y_min - tol <= y <= y_max + tol):
                    raise MazeError(
                        f"walls[{i}] = {arr[i].tolist()} reaches outside the arena {self.arena}; "
                        "clip it to the arena or enlarge `arena`"
                    )
        arr = np.ascontiguousarray(arr)
        arr.setflags(write=False)
        return arr

    def _check_free(self, field_name: str, point: tuple[float, float]) -> None:
        x_min, x_max, y_min, y_max = self.arena
        x, y = point
        if not (x_min < x < x_max and y_min < y < y_max):
            raise MazeError(f"{field_name} {point} lies outside the arena {self.arena}; move it inside")
        clearance = kernels.min_wall_distance(x, y, self.segments)
        if clearance <= 1e-9:
            raise MazeError(f"{field_name} {point} lies on a wall; move it off the wall (into free space)")

    # ----------------------------------------------------------------- derived data
    @cached_property
    def segments(self) -> np.ndarray:
        """All walls the robot collides with: the inner walls and the arena's four edges."""
        x_min, x_max, y_min, y_max = self.arena
        border = np.array(
            [
                [x_min, y_min, x_max, y_min],
                [x_max, y_min, x_max, y_max],
                [x_max, y_max, x_min, y_max],
                [x_min, y_max, x_min, y_min],
            ]
        )
        segments = np.ascontiguousarray(np.vstack([self.walls, border]))
        segments.setflags(write=False)
        return segments

    @property
    def place_cell_axes(self) -> tuple[np.ndarray, np.ndarray]:
        """The x and y coordinates of the place-cell grid: evenly spaced, edge to edge."""
        x_min, x_max, y_min, y_max = self.arena
        n = self.place_cells_per_side
        return np.linspace(x_min, x_max, n), np.linspace(y_min, y_max, n)

    @property
    def size(self) -> tuple[float, float]:
        """Arena width and height in metres."""
        return self.arena[1] - self.arena[0], self.arena[3] - self.arena[2]

    def clearance(self, x: float, y: float) -> float:
        """Distance from ``(x, y)`` to the nearest wall (arena edges included)."""
        return float(kernels.min_wall_distance(float(x), float(y), self.segments))

    def is_free(self, x: float, y: float) -> bool:
        """True when ``(x, y)`` is strictly inside the arena and touches no wall."""
        x_min, x_max, y_min, y_max = self.arena
        return bool(x_min < x < x_max and y_min < y < y_max and self.clearance(x, y) > 1e-9)

    def _search(self, robot: RobotGeometry) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
        return _robot_bfs(
            self.segments,
            np.array(self.arena),
            self.start[0],
            self.start[1],
            self.goal[0],
            self.goal[1],
            self.goal_radius,
            robot.motion,
            _REACHABILITY_RESOLUTION,
        )

    def goal_is_reachable(self, robot: RobotGeometry = ROBOT) -> bool:
        """Whether the robot can drive from the start to the goal (breadth-first search).

        The search follows the robot's own move rule; positions closer than 5 cm are
        merged, so it is finite.
        """
        return bool(self._search(robot)[0] >= 0)

    def shortest_path(self, robot: RobotGeometry = ROBOT) -> tuple[list[int], np.ndarray]:
        """Actions of a shortest drive from the start to the goal, and the ``(T + 1, 2)`` positions.

        Breadth-first search over the robot's own moves (positions closer than 5 cm are
        merged, so the length is an upper bound on the true optimum, tight in practice).
        Replaying the actions in :class:`~hrl_teach.envs.continuous.ContinuousMaze` from
        the start reaches the goal in exactly ``len(actions)`` steps: the reference
        "shortest path" for the paper's path-length metric.
        """
        goal, parent, action, positions = self._search(robot)
        if goal < 0:
            raise MazeError(f"the goal of maze {self.name!r} cannot be reached by the robot")
        chain = [int(goal)]
        while parent[chain[-1]] >= 0:
            chain.append(int(parent[chain[-1]]))
        chain.reverse()
        return [int(action[i]) for i in chain[1:]], positions[chain].copy()

    # ----------------------------------------------------------------- (de)serialisation
    def to_dict(self) -> dict[str, Any]:
        """Plain data, as written to JSON by :func:`save_maze`."""
        return {
            "name": self.name,
            "arena": list(self.arena),
            "walls": self.walls.tolist(),
            "start": list(self.start),
            "start_heading": self.start_heading,
            "goal": list(self.goal),
            "goal_radius": self.goal_radius,
            "place_cells_per_side": self.place_cells_per_side,
            "description": self.description,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Maze:
        """Build a maze from :meth:`to_dict`'s format; unknown or missing keys are errors."""
        if not isinstance(data, dict):
            raise MazeError(f"a maze must be a JSON object (dict), got {type(data).__name__}")
        allowed = {
            "name",
            "arena",
            "walls",
            "start",
            "start_heading",
            "goal",
            "goal_radius",
            "place_cells_per_side",
            "description",
        }
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise MazeError(f"unknown maze field(s) {unknown}; allowed fields are {sorted(allowed)}")
        missing = [k for k in ("walls", "start", "goal") if k not in data]
        if missing:
            raise MazeError(f"maze is missing required field(s) {missing}")
        kwargs = dict(data)
        kwargs.setdefault("name", "user_maze")
        if "arena" in kwargs:
            kwargs["arena"] = tuple(kwargs["arena"]) if isinstance(kwargs["arena"], list) else kwargs["arena"]
        return cls(**kwargs)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Maze):
            return NotImplemented
        return self.to_dict() | {"description": ""} == other.to_dict() | {"description": ""}

    def __hash__(self) -> int:
        return hash((self.name, self.walls.tobytes(), self.start, self.goal, self.arena))


def _is_numeric_seq(value: Any) -> bool:
    try:
        np.asarray(value, dtype=float)
    except _NUMBER_ERRORS:
        return False
    return True


def check_place_cells_per_side(n_side: Any, error: type[Exception] = UserError) -> int:
    """``n_side`` as an int in [2, :data:`MAX_PLACE_CELLS_PER_SIDE`], else ``error`` naming the memory it would take."""
    if isinstance(n_side, bool) or not isinstance(n_side, (int, np.integer)) or n_side < 2:
        raise error(f"place_cells_per_side must be an integer ≥ 2, got {_short(n_side)}")
    if n_side > MAX_PLACE_CELLS_PER_SIDE:
        cells, limit = int(n_side) ** 2, MAX_PLACE_CELLS_PER_SIDE**2
        raise error(
            f"place_cells_per_side {_short(int(n_side))} means {_count(cells)} place cells, {_bytes(4 * cells)} "
            f"a float32 observation; at most {MAX_PLACE_CELLS_PER_SIDE} a side ({limit:,} cells, "
            f"{_bytes(4 * limit)}): use fewer"
        )
    return int(n_side)


def _metres(x: float) -> str:
    return f"{x:,.0f}" if abs(x) >= 1000 else f"{x:g}"


def _count(n: int) -> str:
    return f"{n:,}" if n < 10**18 else f"about 10^{len(str(n)) - 1}"


def _bytes(n: int) -> str:
    """A byte count for humans: ``256 KiB``, ``37 GiB``."""
    for unit, size in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= size:
            return f"{n / size:,.3g} {unit}" if n < 1000 * 2**40 else "more than 1,000 TiB"
    return f"{n} bytes"


@njit(cache=True)
def _robot_bfs(walls, arena, sx, sy, gx, gy, goal_radius, motion, resolution):
    """Breadth-first search over the positions the move rule reaches from the start.

    Positions in the same ``resolution``-sized square are merged (the first one found is
    kept), so the search is finite. Returns ``(goal, parent, action, positions)``: the
    index of the first position found within ``goal_radius`` of the goal (−1 if none),
    and for every position found its parent's index, the action that led to it and
    ``(x, y)``. Each position is exactly where its action takes the robot from its
    parent, so the chain from the start replays exactly. jit-compiled by Numba.
    """
    nx = int((arena[1] - arena[0]) / resolution) + 1
    ny = int((arena[3] - arena[2]) / resolution) + 1
    seen = np.zeros((nx, ny), dtype=np.bool_)
    positions = np.empty((nx * ny + 1, 2))
    parent = np.full(nx * ny + 1, -1, dtype=np.int64)
    action = np.full(nx * ny + 1, -1, dtype=np.int64)
    positions[0, 0] = sx
    positions[0, 1] = sy
    seen[int((sx - arena[0]) / resolution), int((sy - arena[2]) / resolution)] = True
    head = 0
    tail = 1
    r2 = goal_radius * goal_radius
    while head < tail:
        px = positions[head, 0]
        py = positions[head, 1]
        if (px - gx) ** 2 + (py - gy) ** 2 < r2:
            return head, parent[:tail], action[:tail], positions[:tail]
        for a in range(8):
            x, y, _, hit = kernels.move(px, py, a, walls, motion)
            if hit:
                continue
            ix = int((x - arena[0]) / resolution)
            iy = int((y - arena[2]) / resolution)
            if seen[ix, iy]:
                continue
            seen[ix, iy] = True
            positions[tail, 0] = x
            positions[tail, 1] = y
            parent[tail] = head
            action[tail] = a
            tail += 1
        head += 1
    return -1, parent[:tail], action[:tail], positions[:tail]


# --------------------------------------------------------------------------- the paper's mazes
_SMALL_OBSTACLES = [
    (1.7439788419593676, 1.5545373695383813, 1.2560211580406324, 1.4454626304616187),
    (-1.3293573849952707, 0.6827049477828878, -1.6706426150047293, 0.3172950522171122),
    (-1.2991420084057594, -2.6488491424655445, -1.7008579915942406, -2.351150857534455),
    (1.704334622598361, 0.3559605539875089, 1.295665377401639, 0.644039446012491),
    (1.3362619812777794, 2.3110823956722886, 1.6637380187222206, 2.6889176043277114),
    (2.631586243349897, 1.2874322212538747, 2.368413756650103, 1.7125677787461253),
    (-0.45646207863567834, -1.2538202904314124, -0.5435379213643218, -1.7461797095685876),
    (-1.7497011396726934, 1.4877794907570085, -1.2502988603273066, 1.5122205092429912),
    (2.369057312279884, -1.287035184754307, 2.630942687720116, -1.712964815245693),
    (-1.5997912634574412, -1.7292197716986202, -1.4002087365425588, -1.2707802283013798),
]

_PAPER_MAZES: dict[str, dict[str, Any]] = {
    "one_room_small_obstacles": dict(
        walls=_SMALL_OBSTACLES,
        start=(-2.5, -2.5),
        goal=(2.5, 2.5),
        arena=(-3.0, 3.0, -3.0, 3.0),
        place_cells_per_side=16,
        description="6 × 6 m room with ten 0.5 m obstacles ('multiple small obstacles')",
    ),
    "one_room_large_obstacle": dict(
        walls=[(2.0, -2.0, -2.0, 2.0)],
        start=(-2.5, -2.5),
        goal=(2.5, 2.5),
        arena=(-3.0, 3.0, -3.0, 3.0),
        place_cells_per_side=16,
        description="6 × 6 m room with one diagonal wall ('single large obstacle')",
    ),
    "four_rooms": dict(
        walls=[
            (-2.0, 0.0, 2.0, 0.0),
            (0.0, 2.0, 0.0, -2.0),
            (0.0, 5.0, 0.0, 3.0),
            (0.0, -5.0, 0.0, -3.0),
            (5.0, 0.0, 3.0, 0.0),
            (-5.0, 0.0, -3.0, 0.0),
        ],
        start=(-4.0, -4.0),
        goal=(4.0, 4.0),
        arena=(-5.0, 5.0, -5.0, 5.0),
        place_cells_per_side=32,
        description="10 × 10 m, four 5 × 5 m rooms joined by 1 m doorways",
    ),
}

#: Names accepted by :func:`get_maze`.
MAZE_NAMES: tuple[str, ...] = tuple(_PAPER_MAZES)


@cache
def get_maze(name: str) -> Maze:
    """One of the paper's mazes by name (see :data:`MAZE_NAMES`)."""
    if name not in _PAPER_MAZES:
        raise MazeError(
            f"unknown maze {_short(name)}; choose one of {list(MAZE_NAMES)} (hrl-teach mazes), or give the path of a "
            ".json maze file (load_maze)"
        )
    return Maze(name=name, **_PAPER_MAZES[name], check_reachable=False)


def load_maze(path: str | Path) -> Maze:
    """Read a maze from a JSON file in the format of this module's docstring.

    Every problem with the file (missing, a folder, unreadable, too large, not text, not
    JSON, nested too deeply) is a :class:`MazeError` naming the file and the fix.
    """
    path = Path(path)
    where = f"maze file {str(path)!r}"
    if path.is_dir():
        raise MazeError(f"{where} is a folder; give the path of a .json maze file (hrl-teach mazes lists the names)")
    try:
        size = path.stat().st_size
        if size > MAX_MAZE_FILE_BYTES:
            raise MazeError(
                f"{where} is {_bytes(size)}; a maze file is at most {_bytes(MAX_MAZE_FILE_BYTES)}: "
                "is it the right file?"
            )
        raw = path.read_bytes()
    except FileNotFoundError:
        raise MazeError(f"{where} does not exist; check the path (hrl-teach mazes lists the built-in names)") from None
    except OSError as exc:
        raise MazeError(f"{where} cannot be read ({exc.strerror or exc}); check the path and its permissions") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise MazeError(
            f"{where} is not a text file (byte {exc.start} is not UTF-8); give a maze written in JSON"
        ) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise MazeError(f"{where} is not valid JSON: {exc}; fix it (the format is in hrl_teach.envs.mazes)") from None
    except RecursionError:
        raise MazeError(f"{where} is nested too deeply to be a maze; a maze is one JSON object of lists") from None
    except ValueError as exc:  # e.g. an integer of more than 4300 digits
        raise MazeError(
            f"{where} holds a number JSON cannot read ({str(exc).split(':')[0]}); give numbers of metres"
        ) from None
    return Maze.from_dict(data)


def resolve_maze(spec: str | Path | Maze) -> Maze:
    """A maze from a name of :data:`MAZE_NAMES`, a path to a ``.json`` file, or a :class:`Maze` itself."""
    if isinstance(spec, Maze):
        return spec
    text = str(spec)
    if text in _PAPER_MAZES:
        return get_maze(text)
    if text.endswith(".json") or isinstance(spec, PathLike) or Path(text).is_file():
        return load_maze(text)
    return get_maze(text)  # an unknown name: the error lists the names


def save_maze(maze: Maze, path: str | Path) -> Path:
    """Write ``maze`` to ``path`` as JSON (readable by :func:`load_maze`); returns the path."""
    path = Path(path)
    path.write_text(json.dumps(maze.to_dict(), indent=2) + "\n")
    return path
