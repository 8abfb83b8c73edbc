r"""Exercises of notebook 05 (the robot and its maze): the move rule and the two sensors of the continuous maze.

==========================  ================================================================================
``robot_move``              the pose after one action: heading ``θ = a·π/4``; refused (stays put, blocked)
                            when ``D₁₈ < block_distance``, else advances ``max(0, min(L, D₁₉.₈ − stop))``
                            along θ; returns ``(new_position, heading, blocked)``
``place_cell_activations``  ``a_ij ∝ exp(k |p − (x_i, y_j)|²)``, ``k = ln(0.001)/(r + 0.01)²``, divided by the
                            sum; cell ``j·len(xs) + i`` (x fastest); returns the ``(len(xs)·len(ys),)`` vector
``lidar_ranges``            ray ``i`` at ``heading + 2π·i/n``: distance to the nearest wall it crosses
                            (``t ≥ 0``, ``0 ≤ u ≤ 1``), capped at ``max_range``; returns the ``(n,)`` ranges
==========================  ================================================================================

The references are the library's own kernels (:mod:`hrl_teach.envs.kernels`), wrapped to
take and return NumPy arrays: :func:`~hrl_teach.envs.kernels.move`,
:func:`~hrl_teach.envs.kernels.place_cells_grid` with the gain
:func:`~hrl_teach.envs.kernels.place_cell_gain`, and
:func:`~hrl_teach.envs.kernels.cast_rays`: exactly what
:class:`~hrl_teach.envs.continuous.ContinuousMaze` computes at every step
(``tests/test_homework_robot.py`` checks it on the real env). ``walls`` is an ``(W, 4)``
array of segments ``x1, y1, x2, y2`` with the arena's edges included (``Maze.segments``).

``robot_move`` leaves the geometry of the cones to the library: a student calls
:func:`~hrl_teach.envs.kernels.cone_clearance` (the distance to the nearest wall point in a
cone) and writes the rule around it, which is where the mistakes are (the heading
convention, which cone, ``<`` or ``≤``, the early stop, ``max(0, ·)``, the numbers of
``motion``).

The cases are small: the paper's mazes and a few hand-made walls; the start pose (0.5 m
from two walls, exactly the blocking distance), a blocked move, a wall just outside the
blocking cone, a wall along the path, a diagonal move into a corner, the Webots step of
0.4 m; place-cell grids on a centre, between four centres, non-square, narrow and wide
fields; lidar with one ray, a capped range, rays that see nothing and rays parallel to a wall.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from hrl_teach.envs import kernels
from hrl_teach.envs.mazes import ROBOT, RobotGeometry, get_maze
from hrl_teach.homework.core import Case, Diagnostic, Exercise, make_checker, register

__all__ = [
    "LIDAR_RANGES",
    "PLACE_CELL_ACTIVATIONS",
    "ROBOT_MOVE",
    "check_lidar_ranges",
    "check_place_cell_activations",
    "check_robot_move",
    "lidar_ranges",
    "place_cell_activations",
    "robot_move",
]

_NOTEBOOK = "notebooks/05_the_robot_and_its_maze.ipynb"


# =========================================================================== references
def robot_move(
    position: np.ndarray, action: int, walls: np.ndarray, motion: kernels.Motion
) -> tuple[np.ndarray, float, bool]:
    """The pose after one action (docs/paper_setup.md §1): ``(new_position, heading, blocked)``.

    The action turns the robot to ``θ = a·π/4``. The move is refused (the robot stays,
    ``blocked``) when the nearest wall point in the cone ``±motion.block_half_angle``
    around θ is closer than ``motion.block_distance``; otherwise the robot advances
    ``max(0, min(motion.step_length, D − motion.stop_distance))`` along θ, ``D`` the
    distance to the nearest wall point in the cone ``±motion.stop_half_angle``. The
    library's :func:`~hrl_teach.envs.kernels.move`.
    """
    x, y, heading, blocked = kernels.move(float(position[0]), float(position[1]), int(action), walls, motion)
    return np.array([x, y]), float(heading), bool(blocked)


def place_cell_activations(position: np.ndarray, xs: np.ndarray, ys: np.ndarray, radius: float) -> np.ndarray:
    """The normalised place-cell vector at ``position`` (docs/paper_setup.md §3).

    Cell ``j·len(xs) + i`` sits at ``(xs[i], ys[j])``.

    ``a = exp(k |p − c|²)`` with ``k = ln(0.001)/(radius + 0.01)²``, divided by the sum over
    all cells. ``xs`` and ``ys`` are evenly spaced (``np.linspace``). The library's
    :func:`~hrl_teach.envs.kernels.place_cells_grid` with
    :func:`~hrl_teach.envs.kernels.place_cell_gain`: the observation of
    :class:`~hrl_teach.envs.continuous.ContinuousMaze` (in float64).
    """
    xs = np.ascontiguousarray(xs, dtype=float)
    ys = np.ascontiguousarray(ys, dtype=float)
    k = kernels.place_cell_gain(float(radius))
    out = np.empty(xs.shape[0] * ys.shape[0])
    scratch_x, scratch_y = np.empty(xs.shape[0]), np.empty(ys.shape[0])
    return kernels.place_cells_grid(float(position[0]), float(position[1]), xs, ys, k, out, scratch_x, scratch_y)


def lidar_ranges(position: np.ndarray, heading: float, walls: np.ndarray, n_rays: int, max_range: float) -> np.ndarray:
    """Lidar: the distance to the first wall along each of ``n_rays`` rays, capped at ``max_range``.

    Ray ``i`` points at ``heading + 2π·i/n_rays`` (ray 0 straight ahead, then
    counter-clockwise). The library's :func:`~hrl_teach.envs.kernels.cast_rays`.
    """
    out = np.empty(int(n_rays))
    return kernels.cast_rays(float(position[0]), float(position[1]), float(heading), float(max_range), walls, out)


# =========================================================================== helpers
_PAPER_NUMBERS = ROBOT.motion  # what a student who typed the paper's numbers in uses
_WEBOTS = RobotGeometry(step_length=0.4).motion  # Webots' real steps were 0.40–0.45 m


def _walls(*rows: tuple[float, float, float, float]) -> np.ndarray:
    return np.array(rows, dtype=float).reshape(-1, 4)


def _free_position(rng: np.random.Generator, maze_name: str, clearance: float = 0.05) -> np.ndarray:
    """A random free point of a paper maze (2 decimals), at least ``clearance`` from every wall."""
    maze = get_maze(maze_name)
    x_min, x_max, y_min, y_max = maze.arena
    while True:
        p = np.round(rng.uniform([x_min, y_min], [x_max, y_max]), 2)
        if maze.is_free(*p) and maze.clearance(*p) >= clearance:
            return p


# =========================================================================== robot_move
_MOVE_KEYS = ("position", "action", "walls", "motion")


def _move_cases(rng: np.random.Generator) -> list[Case]:
    cases = []

    def add(position, action, walls, motion, label, *tags) -> None:
        values = (np.asarray(position, dtype=float), int(action), walls, motion)
        cases.append(Case(dict(zip(_MOVE_KEYS, values, strict=True)), label, frozenset(tags)))

    large = get_maze("one_room_large_obstacle").segments
    rooms = get_maze("four_rooms").segments
    start = (-2.5, -2.5)
    add(start, 2, large, ROBOT.motion, "the start of one_room_large_obstacle, north: a full 0.5 m step")
    add(start, 1, large, ROBOT.motion, "the start, north-east: a full diagonal step", "diagonal")
    add(start, 6, large, ROBOT.motion, "the start, south: the wall exactly 0.5 m ahead is not closer than 0.5 m",
        "exactly block_distance")  # fmt: skip
    add((-2.5, -2.6), 6, large, ROBOT.motion, "0.4 m from the south wall, south: blocked", "blocked")
    add(start, 5, large, ROBOT.motion, "the start, south-west into the corner: the cone's edges see the walls",
        "diagonal")  # fmt: skip
    add((1.0, -0.7), 2, rooms, ROBOT.motion, "four_rooms, a wall 0.7 m ahead: stops 0.4 m short of it", "stops early")
    add((1.0, -0.45), 2, rooms, ROBOT.motion, "a wall 0.45 m ahead: blocked (closer than 0.5 m)", "blocked")
    add((-4.7, -4.7), 5, rooms, ROBOT.motion, "0.3 m from two walls, south-west: blocked", "blocked", "diagonal")
    edge_on = math.radians(19.0)  # a wall seen edge-on at 19°: outside the ±18° cone, inside the ±19.8° one
    annulus = _walls((0.3 * math.cos(edge_on), 0.3 * math.sin(edge_on), math.cos(edge_on), math.sin(edge_on)))
    add((0.0, 0.0), 0, annulus, ROBOT.motion, "a wall 0.3 m away at 19°, just outside the blocking cone: "
        "not blocked, but D − 0.4 < 0", "advance 0")  # fmt: skip
    add((0.0, 0.0), 0, _walls((-1.0, 0.2, 2.0, 0.2)), ROBOT.motion,
        "driving east along a wall 0.2 m to the north: a short step", "beside a wall")  # fmt: skip
    add((-3.5, -2.5), 3, rooms, _WEBOTS, "the Webots robot (step_length 0.4), a free move", "step 0.4")
    add((-4.0, 4.3), 3, rooms, _WEBOTS, "the Webots robot near a corner, north-west", "step 0.4")
    for name in ("one_room_small_obstacles", "one_room_large_obstacle", "four_rooms", "four_rooms"):
        p = _free_position(rng, name, clearance=0.2)
        add(p, int(rng.integers(8)), get_maze(name).segments, ROBOT.motion, f"a random pose in {name}")
    return cases


def _move_variant(
    *, bearing: bool = False, block: str = "block", stop: str = "stop", rule: str = "exact",
    numbers: str = "motion", degrees: bool = False,
) -> Any:  # fmt: skip
    """A move rule with one thing changed (see the diagnostics' names)."""

    def variant(position, action, walls, motion):
        m = _PAPER_NUMBERS if numbers == "paper" else motion
        px, py = float(position[0]), float(position[1])
        theta = math.pi / 2 - action * math.pi / 4 if bearing else action * math.pi / 4
        hx, hy = math.cos(theta), math.sin(theta)
        half = {"block": m.block_half_angle, "stop": m.stop_half_angle}
        d_block = kernels.cone_clearance(px, py, hx, hy, half[block], walls)
        d_stop = kernels.cone_clearance(px, py, hx, hy, half[stop], walls)
        threshold = m.stop_distance if rule == "block_at_stop" else m.block_distance
        if rule == "never_blocked":
            blocked = False
        elif rule == "less_or_equal":
            blocked = d_block <= threshold
        else:
            blocked = d_block < threshold
        if blocked:
            advance = 0.0
        elif rule == "no_early_stop":
            advance = m.step_length
        elif rule == "no_clamp":
            advance = min(m.step_length, d_stop - m.stop_distance)
        else:
            advance = max(0.0, min(m.step_length, d_stop - m.stop_distance))
        heading = action * 45.0 if degrees else theta
        return np.array([px + advance * hx, py + advance * hy]), float(heading), bool(blocked)

    return variant


_MOVE_MISTAKES = [
    Diagnostic(
        "compass_bearing",
        _move_variant(bearing=True),
        "Used compass bearings instead of maths angles. Action a is the heading θ = a·π/4 measured from east, "
        "counter-clockwise (0 E, 1 NE, 2 N, …, 6 S, 7 SE): the direction is (cos θ, sin θ). You measured from "
        "north, clockwise.",
    ),
    Diagnostic(
        "heading_in_degrees",
        _move_variant(degrees=True),
        "Returned the heading in degrees. Return θ = a·π/4 in radians, as the env's info['heading'] does.",
    ),
    Diagnostic(
        "never_blocked",
        _move_variant(rule="never_blocked"),
        "Left out the blocking rule. When the nearest wall point in the ±18° cone "
        "(cone_clearance(..., motion.block_half_angle, walls)) is closer than motion.block_distance, the move is "
        "refused: the robot stays where it is, facing θ, and blocked is True.",
    ),
    Diagnostic(
        "blocked_at_block_distance",
        _move_variant(rule="less_or_equal"),
        "Blocked at exactly block_distance. The move is refused only when the wall is *closer* than "
        "block_distance: D₁₈ < 0.5, not D₁₈ ≤ 0.5. At the start of the 6 m mazes the south and west walls are "
        "exactly 0.5 m away, and the robot may still creep 0.1 m towards them.",
    ),
    Diagnostic(
        "blocked_at_stop_distance",
        _move_variant(rule="block_at_stop"),
        "Blocked at stop_distance instead of block_distance. Two distances: the move is refused when a wall in "
        "the ±18° cone is closer than motion.block_distance (0.5 m); motion.stop_distance (0.4 m) is how far "
        "from the wall an allowed move stops.",
    ),
    Diagnostic(
        "no_early_stop",
        _move_variant(rule="no_early_stop"),
        "Always drove the full step. An allowed move advances max(0, min(L, D − stop_distance)): it stops "
        "early, stop_distance short of the nearest wall point D in the ±19.8° cone, so the robot never reaches "
        "a wall.",
    ),
    Diagnostic(
        "no_clamp_at_zero",
        _move_variant(rule="no_clamp"),
        "Forgot the max(0, ·): your robot drove backwards. When a wall in the wider ±19.8° cone is closer than "
        "stop_distance (it can be, just outside the ±18° blocking cone), D − stop_distance < 0 and the robot "
        "must stay put: advance = max(0, min(L, D − stop_distance)). That move is not blocked.",
    ),
    Diagnostic(
        "one_cone",
        _move_variant(stop="block"),
        "Used the blocking cone for the stop too. Two cones: ±motion.block_half_angle (18°) decides whether the "
        "move is refused; D for the early stop is measured in the wider ±motion.stop_half_angle (19.8°).",
    ),
    Diagnostic(
        "swapped_cones",
        _move_variant(block="stop", stop="block"),
        "Swapped the two cones. The move is refused by a wall in the ±18° cone (motion.block_half_angle); the "
        "early stop measures D in the ±19.8° cone (motion.stop_half_angle).",
    ),
    Diagnostic(
        "paper_numbers",
        _move_variant(numbers="paper"),
        "Used the paper's numbers, not motion's. Take the step length, the distances and the cone angles from "
        "motion (motion.step_length, motion.block_distance, …): the Webots robot has steps of 0.4 m, not 0.5 m.",
    ),
]


# =========================================================================== place cells
_PC_KEYS = ("position", "xs", "ys", "radius")


def _pc_cases(rng: np.random.Generator) -> list[Case]:
    cases = []

    def add(position, xs, ys, radius, label, *tags) -> None:
        values = (np.asarray(position, dtype=float), xs, ys, float(radius))
        cases.append(Case(dict(zip(_PC_KEYS, values, strict=True)), label, frozenset(tags)))

    six = np.linspace(-3.0, 3.0, 16)  # the 6 × 6 m mazes: 16 × 16 = 256 cells, 0.4 m apart
    ten = np.linspace(-5.0, 5.0, 32)  # four rooms: 32 × 32 = 1024 cells
    add(_free_position(rng, "one_room_small_obstacles"), six, six, 0.4, "a random point, the paper's 16 × 16 grid")
    add((-2.5, -2.5), six, six, 0.4, "the start of the 6 m mazes, r = 0.4 m")
    add((six[5], six[9]), six, six, 0.4, "exactly on the centre of cell 9·16 + 5", "on a centre")
    add(((six[3] + six[4]) / 2, (six[11] + six[12]) / 2), six, six, 0.4, "halfway between four centres", "tie")
    add(_free_position(rng, "four_rooms"), ten, ten, 0.4, "a random point in four_rooms, 32 × 32 cells")
    xs, ys = np.linspace(-2.0, 2.0, 5), np.linspace(-1.0, 1.0, 3)
    add(np.round(rng.uniform(-1.0, 1.0, 2), 2), xs, ys, 0.6, "a 5 × 3 grid (x: 5 centres, y: 3)", "non-square")
    xs, ys = np.linspace(0.0, 3.0, 4), np.linspace(-1.0, 2.0, 7)
    add((0.7, 1.9), xs, ys, 0.5, "a 4 × 7 grid, near its north edge", "non-square")
    add(np.round(rng.uniform(-3.0, 3.0, 2), 2), six, six, 0.05, "a narrow field, r = 0.05 m", "narrow")
    add(np.round(rng.uniform(-3.0, 3.0, 2), 2), six, six, 2.0, "a wide field, r = 2 m", "wide")
    add((0.25, -0.5), np.array([-1.0, 1.0]), np.array([-1.0, 1.0]), 1.0, "the smallest grid, 2 × 2 cells")
    return cases


def _pc_variant(*, gain: str = "paper", power: int = 2, order: str = "x_fastest", norm: str = "sum") -> Any:
    """Place cells with one thing changed (see the diagnostics' names)."""

    def variant(position, xs, ys, radius):
        cx, cy = np.meshgrid(xs, ys, indexing="xy" if order == "x_fastest" else "ij")  # (ny, nx) rows: y
        d2 = (position[0] - cx.ravel()) ** 2 + (position[1] - cy.ravel()) ** 2
        if gain == "sigma":
            z = -d2 / (2.0 * radius**2)
        else:
            k = math.log(0.001) / (radius + (0.01 if gain == "paper" else 0.0)) ** 2
            z = k * (d2 if power == 2 else np.sqrt(d2))
        a = np.exp(z)
        if norm == "sum":
            return a / a.sum()
        if norm == "max":
            return a / a.max()
        if norm == "l2":
            return a / np.sqrt((a**2).sum())
        return a

    return variant


_PC_MISTAKES = [
    Diagnostic(
        "not_normalised",
        _pc_variant(norm="none"),
        "Forgot to normalise. After a_i = exp(k |p − c_i|²), divide the vector by its sum, so that the "
        "activations add up to 1 (an L1 normalisation, as the authors' code does).",
    ),
    Diagnostic(
        "max_normalised",
        _pc_variant(norm="max"),
        "Divided by the largest activation, not the sum. The vector is L1-normalised: a / a.sum(), so the "
        "activations add up to 1; you made the most active cell 1.",
    ),
    Diagnostic(
        "l2_normalised",
        _pc_variant(norm="l2"),
        "Divided by the Euclidean norm, not the sum. The vector is L1-normalised: a / a.sum() (its entries "
        "add up to 1), not a / ‖a‖₂.",
    ),
    Diagnostic(
        "no_plus_0_01",
        _pc_variant(gain="no_0.01"),
        "Left out the 0.01 in k. The gain is k = ln(0.001)/(r + 0.01)²: a cell fires 0.001 (before the "
        "normalisation) at distance r + 0.01 from its centre, not at r (kernels.place_cell_gain).",
    ),
    Diagnostic(
        "sigma_is_radius",
        _pc_variant(gain="sigma"),
        "Used a Gaussian with σ = r. The width convention is the authors': exp(k |p − c|²) with "
        "k = ln(0.001)/(r + 0.01)², so r + 0.01 is where the activation has fallen to 0.001, not a standard "
        "deviation.",
    ),
    Diagnostic(
        "distance_not_squared",
        _pc_variant(power=1),
        "Used the distance instead of its square. a_i = exp(k |p − c_i|²): square the Euclidean distance "
        "(or sum the squared differences and skip the square root).",
    ),
    Diagnostic(
        "y_fastest",
        _pc_variant(order="y_fastest"),
        "Laid the cells out y fastest. Cell j·len(xs) + i has centre (xs[i], ys[j]): x runs fastest, rows from "
        "south to north, as np.meshgrid(xs, ys) (indexing='xy') ravels; the vector reshaped to "
        "(len(ys), len(xs)) is then a map with y as the row.",
    ),
]


# =========================================================================== lidar
_LIDAR_KEYS = ("position", "heading", "walls", "n_rays", "max_range")


def _lidar_cases(rng: np.random.Generator) -> list[Case]:
    cases = []

    def add(position, heading, walls, n_rays, max_range, label, *tags) -> None:
        values = (np.asarray(position, dtype=float), float(heading), walls, int(n_rays), float(max_range))
        cases.append(Case(dict(zip(_LIDAR_KEYS, values, strict=True)), label, frozenset(tags)))

    def random_heading() -> float:
        return float(np.round(rng.uniform(0.0, 2.0 * np.pi), 3))

    small = get_maze("one_room_small_obstacles").segments
    large = get_maze("one_room_large_obstacle").segments
    rooms = get_maze("four_rooms").segments
    add((-2.5, -2.5), np.pi / 2, large, 16, 12.0, "the start of one_room_large_obstacle, heading north, 16 rays")
    add(_free_position(rng, "one_room_small_obstacles"), random_heading(), small, 16, 12.0,
        "a random pose among the small obstacles")  # fmt: skip
    add(_free_position(rng, "four_rooms"), random_heading(), rooms, 64, 12.0, "a random pose in four_rooms, 64 rays")
    add((1.3, 0.4), 2.0, small, 64, 12.0, "next to a small obstacle, 64 rays")
    add(_free_position(rng, "one_room_large_obstacle"), random_heading(), large, 5, 12.0, "5 rays")
    add((0.5, -0.5), 0.7, large, 1, 12.0, "a single ray, straight ahead", "one ray")
    add((-4.0, -4.0), np.pi / 2, rooms, 12, 1.5, "max_range 1.5 m: most rays see nothing that close", "capped")
    add((0.0, 0.0), 0.4, _walls((1.0, -1.0, 1.0, 1.0), (-2.0, 2.0, -1.0, 3.0)), 8, 5.0,
        "two walls and no arena: most rays see nothing", "nothing to see")  # fmt: skip
    add((0.0, 0.0), 0.0, _walls((-1.0, 0.5, 2.0, 0.5), (-1.0, -0.5, 2.0, -0.5), (3.0, -2.0, 3.0, 2.0)), 4, 12.0,
        "heading east between two walls parallel to ray 0", "parallel")  # fmt: skip
    return cases


def _lidar_variant(
    *, angles: str = "ccw", cap: bool = True, behind: bool = False, segment: bool = True, nearest: bool = True
) -> Any:
    """Lidar with one thing changed (see the diagnostics' names)."""

    def variant(position, heading, walls, n_rays, max_range):
        i = np.arange(n_rays)
        theta = {
            "ccw": heading + 2.0 * np.pi * i / n_rays,
            "cw": heading - 2.0 * np.pi * i / n_rays,
            "world": 2.0 * np.pi * i / n_rays,
            "linspace": np.linspace(heading, heading + 2.0 * np.pi, n_rays),
        }[angles]
        out = np.empty(n_rays)
        for r in range(n_rays):
            dx, dy = math.cos(theta[r]), math.sin(theta[r])
            best = max_range if cap else math.inf
            for x1, y1, x2, y2 in walls:
                ax, ay = x1 - position[0], y1 - position[1]
                ex, ey = x2 - x1, y2 - y1
                denom = dx * ey - dy * ex
                if abs(denom) < 1e-15:
                    continue
                t = (ax * ey - ay * ex) / denom
                u = (ax * dy - ay * dx) / denom
                if (behind or t >= 0.0) and (not segment or -1e-12 <= u <= 1.0 + 1e-12):
                    if not nearest:
                        best = t
                    elif t < best:
                        best = t
            out[r] = best
        return out

    return variant


_LIDAR_MISTAKES = [
    Diagnostic(
        "clockwise",
        _lidar_variant(angles="cw"),
        "Turned the rays clockwise. Ray i points at heading + 2π·i/n_rays: ray 0 straight ahead, then "
        "counter-clockwise (to the robot's left), like every angle in the maze.",
    ),
    Diagnostic(
        "ignored_heading",
        _lidar_variant(angles="world"),
        "Ignored the heading. The lidar turns with the robot: ray i points at heading + 2π·i/n_rays, so ray 0 "
        "looks straight ahead; yours start east whatever the robot faces.",
    ),
    Diagnostic(
        "linspace_to_2pi",
        _lidar_variant(angles="linspace"),
        "Spread the rays over 2π with both ends included. np.linspace(heading, heading + 2π, n) puts the last "
        "ray on top of the first, n − 1 gaps instead of n: ray i is at heading + 2π·i/n, i = 0, …, n − 1 "
        "(np.arange(n) * 2π / n, or linspace with endpoint=False).",
    ),
    Diagnostic(
        "not_capped",
        _lidar_variant(cap=False),
        "Did not cap at max_range. A ray that meets no wall within max_range reads max_range (the sensor's "
        "limit), not inf and not the distance to a wall further away: start each ray's best distance at "
        "max_range.",
    ),
    Diagnostic(
        "walls_behind",
        _lidar_variant(behind=True),
        "Counted walls behind the robot. The ray p + t·d exists for t ≥ 0 only; a crossing with t < 0 is on the "
        "opposite ray. Keep crossings with t ≥ 0 (and 0 ≤ u ≤ 1), and the smallest such t.",
    ),
    Diagnostic(
        "walls_as_lines",
        _lidar_variant(segment=False),
        "Treated the walls as infinite lines. The wall is the segment a + u·e for 0 ≤ u ≤ 1 only: a crossing "
        "with u < 0 or u > 1 passes beside the wall's end and does not count.",
    ),
    Diagnostic(
        "last_wall_not_nearest",
        _lidar_variant(nearest=False),
        "Kept the last wall the ray crosses, not the nearest. The range is the smallest t ≥ 0 over all walls "
        "(the first wall along the ray); you overwrite it with every crossing, so the order of the walls "
        "decides (the arena's edges come last).",
    ),
]


# =========================================================================== the registry
ROBOT_MOVE = register(
    Exercise(
        name="robot_move",
        signature="robot_move(position, action, walls, motion) -> (new_position, heading, blocked)",
        summary="θ = a·π/4; blocked (stay) if cone_clearance(±18°) < block_distance, else advance "
        "max(0, min(L, cone_clearance(±19.8°) − stop_distance)) along θ",
        reference=robot_move,
        make_cases=_move_cases,
        diagnostics=_MOVE_MISTAKES,
        returns="(new_position, heading, blocked)",
        tag_hints={
            "exactly block_distance": "A wall exactly block_distance away does not block: the rule is D₁₈ < 0.5.",
            "blocked": "A blocked robot stays where it is, turned to θ, and blocked is True.",
            "advance 0": "A wall closer than stop_distance in the ±19.8° cone but outside the ±18° one: not "
            "blocked, advance max(0, D − 0.4) = 0.",
            "beside a wall": "The ±19.8° cone sees a wall alongside the path, so the step is short.",
            "step 0.4": "Take the step length from motion.step_length (here 0.4 m).",
            "diagonal": "A diagonal heading's unit vector is (±√½, ±√½).",
        },
        notebook=_NOTEBOOK,
    )
)

PLACE_CELL_ACTIVATIONS = register(
    Exercise(
        name="place_cell_activations",
        signature="place_cell_activations(position, xs, ys, radius) -> activations",
        summary="a_ij = exp(k |p − (xs[i], ys[j])|²), k = ln(0.001)/(r + 0.01)², divided by the sum; "
        "cell j·len(xs) + i",
        reference=place_cell_activations,
        make_cases=_pc_cases,
        diagnostics=_PC_MISTAKES,
        returns="the activations",
        tag_hints={
            "non-square": "With len(xs) ≠ len(ys) the layout shows: cell j·len(xs) + i is (xs[i], ys[j]).",
            "narrow": "With a narrow field almost all activity is on the nearest cell; check k.",
            "wide": "With a wide field many cells are active; check the normalisation.",
        },
        notebook=_NOTEBOOK,
    )
)

LIDAR_RANGES = register(
    Exercise(
        name="lidar_ranges",
        signature="lidar_ranges(position, heading, walls, n_rays, max_range) -> ranges",
        summary="ray i at heading + 2π·i/n: the smallest t ≥ 0 where p + t·d crosses a wall a + u·e (0 ≤ u ≤ 1), "
        "capped at max_range",
        reference=lidar_ranges,
        make_cases=_lidar_cases,
        diagnostics=_LIDAR_MISTAKES,
        returns="the ranges",
        tag_hints={
            "one ray": "With one ray the lidar looks straight ahead, along the heading.",
            "capped": "A ray that meets no wall within max_range reads max_range.",
            "nothing to see": "Without the arena's edges some rays meet no wall at all: they read max_range.",
            "parallel": "A ray parallel to a wall never crosses it (d × e = 0): skip that wall, do not divide by zero.",
        },
        notebook=_NOTEBOOK,
    )
)

check_robot_move = make_checker(ROBOT_MOVE)
check_place_cell_activations = make_checker(PLACE_CELL_ACTIVATIONS)
check_lidar_ranges = make_checker(LIDAR_RANGES)
