r"""Numba kernels of the continuous-maze robot: geometry, motion, sensors, batched step.

Every function here is a pure function over numbers and NumPy arrays: the maze is
passed in as an ``(W, 4)`` array of wall segments ``x1, y1, x2, y2`` (arena boundary
included), never read from a global (cached numba functions freeze globals). All are
jit-compiled by Numba with ``cache=True`` and give identical results with
``NUMBA_DISABLE_JIT=1``, which is how students step through them in a debugger.

The robot (docs/paper_setup.md §1)
-------------------
The robot is a point with one of 8 compass headings, action ``a`` meaning heading
``θ = a·π/4`` (0 east, counter-clockwise). An action first turns the robot, then:

* **blocked** if the nearest wall point inside the cone ``|angle − θ| ≤ 18°`` is
  closer than ``block_distance = 0.5`` m: the robot stays put (now facing ``θ``);
* otherwise it **advances** ``s = max(0, min(L, D − 0.4))`` along ``θ``, where
  ``L = 0.5`` m is the step length and ``D`` the distance to the nearest wall point
  inside the wider cone ``|angle − θ| ≤ 19.8°``.

Because ``s < D``, the straight path from the old to the new position contains no wall
point: the robot's centre never crosses or touches a wall.

Place cells (docs/paper_setup.md §3)
---------------------
Cell ``i`` with centre ``c_i`` fires ``a_i = exp(k·|p − c_i|²)`` with
``k = ln(0.001)/(r + 0.01)²``, and the vector is divided by its sum. On a grid of centres
the Gaussian factorises, ``exp(k|p−c_ij|²) = exp(k(x−x_i)²)·exp(k(y−y_j)²)``, and so does
the sum, so the normalised vector is the outer product of two normalised 1-D vectors:
``n_x + n_y`` exponentials instead of ``n_x·n_y``. :func:`place_cells_grid` uses that;
:func:`place_cells` is the direct formula for arbitrary centres.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

__all__ = [
    "HEADING_UNIT",
    "Motion",
    "RobotState",
    "Sensors",
    "StepOutput",
    "Task",
    "cast_rays",
    "clear_step_output",
    "cone_clearance",
    "min_wall_distance",
    "move",
    "place_cell_gain",
    "place_cells",
    "place_cells_grid",
    "place_cells_grid_factors",
    "point_segment_distance",
    "reset_batch",
    "reset_robot",
    "segments_touch",
    "step_batch",
    "step_reward",
    "write_observation",
]

_S = math.sqrt(0.5)
#: Unit vectors of the 8 compass headings, row ``a`` for action ``a`` (exact 0 and ±1,
#: so that axis-aligned moves do not drift off the lattice by 1e-17 per step).
HEADING_UNIT = np.array([[1.0, 0.0], [_S, _S], [0.0, 1.0], [-_S, _S], [-1.0, 0.0], [-_S, -_S], [0.0, -1.0], [_S, -_S]])

_EPS = 1e-12
_FLT_MIN = 1.1754943508222875e-38  # smallest normal float32: activations below it are flushed to zero


@njit(cache=True)
def point_segment_distance(px, py, x1, y1, x2, y2):
    """Euclidean distance from the point ``p`` to the closed segment ``[(x1,y1), (x2,y2)]``.

    jit-compiled by Numba.
    """
    ex = x2 - x1
    ey = y2 - y1
    len2 = ex * ex + ey * ey
    t = 0.0
    if len2 > 0.0:
        t = ((px - x1) * ex + (py - y1) * ey) / len2
        t = min(1.0, max(0.0, t))
    dx = x1 + t * ex - px
    dy = y1 + t * ey - py
    return math.sqrt(dx * dx + dy * dy)


@njit(cache=True)
def min_wall_distance(px, py, walls):
    """Distance from ``p`` to the nearest point of any wall in ``walls`` (``inf`` if none).

    jit-compiled by Numba.
    """
    best = np.inf
    for w in range(walls.shape[0]):
        d = point_segment_distance(px, py, walls[w, 0], walls[w, 1], walls[w, 2], walls[w, 3])
        best = min(best, d)
    return best


@njit(cache=True)
def _orient(ax, ay, bx, by, cx, cy):
    """Twice the signed area of triangle abc (> 0 when counter-clockwise)."""
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@njit(cache=True)
def segments_touch(ax, ay, bx, by, cx, cy, dx, dy):
    """True when the closed segments ``ab`` and ``cd`` share at least one point.

    Touching at an end point and overlapping collinearly both count. Used to decide
    whether a grid move crosses a wall. jit-compiled by Numba.
    """
    o1 = _orient(ax, ay, bx, by, cx, cy)
    o2 = _orient(ax, ay, bx, by, dx, dy)
    o3 = _orient(cx, cy, dx, dy, ax, ay)
    o4 = _orient(cx, cy, dx, dy, bx, by)
    tol = 1e-12
    if ((o1 > tol and o2 < -tol) or (o1 < -tol and o2 > tol)) and (
        (o3 > tol and o4 < -tol) or (o3 < -tol and o4 > tol)
    ):
        return True
    # Degenerate cases: an end point lies on the other segment.
    if point_segment_distance(cx, cy, ax, ay, bx, by) <= 1e-9:
        return True
    if point_segment_distance(dx, dy, ax, ay, bx, by) <= 1e-9:
        return True
    if point_segment_distance(ax, ay, cx, cy, dx, dy) <= 1e-9:
        return True
    if point_segment_distance(bx, by, cx, cy, dx, dy) <= 1e-9:
        return True
    return False


@njit(cache=True)
def cone_clearance(px, py, hx, hy, half_angle, walls):
    """Distance to the nearest wall point inside a cone, ``inf`` when the cone is clear.

    The cone has its apex at ``p``, axis along the unit vector ``h`` and half-angle
    ``half_angle`` (radians, < π/2). It is the intersection of two half-planes
    ``n₁·(q − p) ≥ 0`` and ``n₂·(q − p) ≥ 0`` whose normals are ``h`` rotated by
    ``±(π/2 − half_angle)``; each wall is clipped to the parameter interval ``[t₀, t₁]``
    that lies in both, and the nearest point of the clipped piece is taken.
    jit-compiled by Numba.
    """
    sa = math.sin(half_angle)
    ca = math.cos(half_angle)
    n1x = sa * hx + ca * hy
    n1y = -ca * hx + sa * hy
    n2x = sa * hx - ca * hy
    n2y = ca * hx + sa * hy
    best = np.inf
    for w in range(walls.shape[0]):
        ax = walls[w, 0]
        ay = walls[w, 1]
        ex = walls[w, 2] - ax
        ey = walls[w, 3] - ay
        t0 = 0.0
        t1 = 1.0
        empty = False
        for k in range(2):
            nx = n1x if k == 0 else n2x
            ny = n1y if k == 0 else n2y
            c0 = nx * (ax - px) + ny * (ay - py)
            c1 = nx * ex + ny * ey
            if abs(c1) < 1e-15:
                if c0 < -_EPS:
                    empty = True
            elif c1 > 0.0:
                t0 = max(t0, (-_EPS - c0) / c1)
            else:
                t1 = min(t1, (-_EPS - c0) / c1)
        if empty or t0 > t1:
            continue
        len2 = ex * ex + ey * ey
        t = t0
        if len2 > 0.0:
            t = ((px - ax) * ex + (py - ay) * ey) / len2
            t = min(t1, max(t0, t))
        dx = ax + t * ex - px
        dy = ay + t * ey - py
        best = min(best, math.sqrt(dx * dx + dy * dy))
    return best


class Motion(NamedTuple):
    """Numbers of the move rule (docs/paper_setup.md §1), as the kernels take them."""

    step_length: float
    block_distance: float
    block_half_angle: float
    stop_distance: float
    stop_half_angle: float


@njit(cache=True)
def move(px, py, action, walls, motion):
    """Apply the move rule of docs/paper_setup.md §1 to one robot; returns ``(x, y, heading, blocked)``.

    ``blocked`` when ``cone_clearance(p, θ, 18°) < block_distance``; otherwise the robot
    advances ``max(0, min(step_length, cone_clearance(p, θ, 19.8°) − stop_distance))``.
    ``motion`` is a :class:`Motion`. jit-compiled by Numba.
    """
    hx = HEADING_UNIT[action, 0]
    hy = HEADING_UNIT[action, 1]
    heading = action * (math.pi / 4.0)
    if cone_clearance(px, py, hx, hy, motion.block_half_angle, walls) < motion.block_distance:
        return px, py, heading, True
    clearance = cone_clearance(px, py, hx, hy, motion.stop_half_angle, walls)
    advance = max(0.0, min(motion.step_length, clearance - motion.stop_distance))
    return px + advance * hx, py + advance * hy, heading, False


@njit(cache=True)
def cast_rays(px, py, heading, max_range, walls, out):
    """Lidar: range to the first wall along each of ``len(out)`` rays, capped at ``max_range``.

    Ray ``i`` points at ``heading + 2π·i/len(out)`` (ray 0 straight ahead, then
    counter-clockwise). For a ray ``p + t·d`` and a wall ``a + u·e`` the crossing is at
    ``t = (a − p)×e / d×e``, ``u = (a − p)×d / d×e``, valid for ``t ≥ 0`` and
    ``0 ≤ u ≤ 1``. Writes into ``out`` and returns it. jit-compiled by Numba.
    """
    n = out.shape[0]
    for i in range(n):
        ang = heading + 2.0 * math.pi * i / n
        dx = math.cos(ang)
        dy = math.sin(ang)
        best = max_range
        for w in range(walls.shape[0]):
            ax = walls[w, 0] - px
            ay = walls[w, 1] - py
            ex = walls[w, 2] - walls[w, 0]
            ey = walls[w, 3] - walls[w, 1]
            denom = dx * ey - dy * ex
            if abs(denom) < 1e-15:
                continue
            t = (ax * ey - ay * ex) / denom
            u = (ax * dy - ay * dx) / denom
            if t >= 0.0 and -1e-12 <= u <= 1.0 + 1e-12 and t < best:
                best = t
        out[i] = best
    return out


@njit(cache=True)
def place_cell_gain(radius):
    """``k = ln(0.001)/(r + 0.01)²``: activation 0.001 at distance ``r + 0.01``.

    jit-compiled by Numba.
    """
    return math.log(0.001) / (radius + 0.01) ** 2


@njit(cache=True)
def place_cells(px, py, centres, k, out):
    """Normalised place-cell activations ``a_i = exp(k|p−c_i|²) / Σ_j exp(k|p−c_j|²)``.

    The exponent is shifted by its maximum before ``exp`` (the shift cancels in the
    normalisation), so far-away robots do not underflow to 0/0. Writes into ``out``.
    jit-compiled by Numba.
    """
    m = centres.shape[0]
    dmin = np.inf
    for i in range(m):
        dx = px - centres[i, 0]
        dy = py - centres[i, 1]
        dmin = min(dmin, dx * dx + dy * dy)
    total = 0.0
    for i in range(m):
        dx = px - centres[i, 0]
        dy = py - centres[i, 1]
        v = math.exp(k * (dx * dx + dy * dy - dmin))
        out[i] = v
        total += v
    for i in range(m):
        out[i] = out[i] / total
    return out


@njit(cache=True)
def _normalised_gaussian_1d(x, centres, k, out):
    """``out_i = exp(k(x−c_i)²) / Σ_j exp(k(x−c_j)²)`` for evenly spaced centres ``c_i = c₀ + iΔ``.

    One axis of the place-cell grid, by a recurrence that needs three ``exp`` instead of
    one per centre. Shift every exponent by that of the nearest centre ``c_j`` (offset
    ``d = x − c_j``), so ``v_j = 1``. Moving ``m → m + 1`` cells away,
    ``(d − (m+1)Δ)² − (d − mΔ)² = Δ² − 2Δd + 2mΔ²``, so ``v_{m+1} = v_m·q_m`` with
    ``q_0 = exp(k(Δ² − 2Δd))`` and ``q_{m+1} = q_m·ρ``, ``ρ = exp(2kΔ²)`` (``d → −d`` on the
    other side). Values below the smallest normal float32 (``FLT_MIN ≈ 1.2e-38``) are
    written as 0: they could only become float32 subnormals in the observation, and
    computing with subnormals is slow on x86 (flushing them made the four-rooms vector env
    1.7× faster). Otherwise equal to the direct formula to a few ulps.
    """
    n = centres.shape[0]
    c0 = centres[0]
    delta = (centres[n - 1] - c0) / (n - 1)
    j = int(round((x - c0) / delta))
    j = min(n - 1, max(0, j))
    d = x - (c0 + j * delta)
    rho = math.exp(2.0 * k * delta * delta)
    out[j] = 1.0
    total = 1.0
    v = 1.0
    q = math.exp(k * (delta * delta - 2.0 * delta * d))
    for i in range(j + 1, n):
        v *= q
        q *= rho
        if v < _FLT_MIN:  # every later cell is smaller still: float32 subnormals, flushed to zero
            out[i:] = 0.0
            break
        out[i] = v
        total += v
    v = 1.0
    q = math.exp(k * (delta * delta + 2.0 * delta * d))
    for i in range(j - 1, -1, -1):
        v *= q
        q *= rho
        if v < _FLT_MIN:
            out[: i + 1] = 0.0
            break
        out[i] = v
        total += v
    inv = 1.0 / total
    for i in range(n):
        out[i] *= inv


@njit(cache=True)
def place_cells_grid_factors(px, py, xs, ys, k, scratch_x, scratch_y):
    """The two 1-D factors of :func:`place_cells_grid` (cell ``(i, j)`` is ``scratch_x[i]·scratch_y[j]``).

    jit-compiled by Numba.
    """
    _normalised_gaussian_1d(px, xs, k, scratch_x)
    _normalised_gaussian_1d(py, ys, k, scratch_y)


@njit(cache=True)
def place_cells_grid(px, py, xs, ys, k, out, scratch_x, scratch_y):
    """Place cells on the evenly spaced grid ``xs × ys``, by the factorisation of the module docstring.

    Cell ``j·len(xs) + i`` has centre ``(xs[i], ys[j])`` (x fastest, rows from south to
    north). Equal to :func:`place_cells` on the same centres up to rounding, except that
    activations below ``FLT_MIN`` per axis are flushed to zero.
    ``scratch_x``/``scratch_y`` are work arrays of ``len(xs)``/``len(ys)`` floats.
    jit-compiled by Numba.
    """
    nx = xs.shape[0]
    ny = ys.shape[0]
    place_cells_grid_factors(px, py, xs, ys, k, scratch_x, scratch_y)
    for j in range(ny):
        wy = scratch_y[j]
        base = j * nx
        for i in range(nx):
            out[base + i] = scratch_x[i] * wy
    return out


class Sensors(NamedTuple):
    """What a robot observes, as the kernels take it; an offset of -1 leaves a part out."""

    pc_xs: np.ndarray
    """x coordinates of the place-cell grid."""
    pc_ys: np.ndarray
    """y coordinates of the place-cell grid."""
    pc_k: float
    """Place-cell gain ``k`` (:func:`place_cell_gain`)."""
    pc_offset: int
    """Where the place cells start in the observation row."""
    xy_offset: int
    """Where ``x, y`` start in the observation row."""
    lidar_offset: int
    """Where the lidar ranges start in the observation row."""
    n_rays: int
    """Number of lidar rays."""
    lidar_range: float
    """Range of the lidar, metres."""


class Task(NamedTuple):
    """Goal, rewards and time limit of an episode, as the kernels take them."""

    goal_x: float
    goal_y: float
    goal_radius: float
    r_step: float
    r_blocked: float
    r_goal: float
    r_timeout: float
    """Reward of the time-limit step; NaN: the ordinary rule applies."""
    timeout_is_terminal: bool
    horizon: int
    """Steps per episode before truncation; 0: no limit."""


class Scratch(NamedTuple):
    """Work arrays of :func:`write_observation`, allocated once per batch."""

    x: np.ndarray
    y: np.ndarray
    rays: np.ndarray


@njit(cache=True)
def make_scratch(sensors):
    """Work arrays sized for ``sensors``. jit-compiled by Numba."""
    return Scratch(np.empty(sensors.pc_xs.shape[0]), np.empty(sensors.pc_ys.shape[0]), np.empty(max(sensors.n_rays, 1)))


@njit(cache=True)
def write_observation(px, py, heading, walls, sensors, out, scratch):
    """Write one robot's observation into the row ``out``, each part at its offset.

    Parts: place cells (``len(pc_xs)·len(pc_ys)`` values), ``xy`` (2 values, metres),
    lidar (``n_rays`` ranges). jit-compiled by Numba.
    """
    if sensors.pc_offset >= 0:
        m = sensors.pc_xs.shape[0] * sensors.pc_ys.shape[0]
        o = sensors.pc_offset
        place_cells_grid(px, py, sensors.pc_xs, sensors.pc_ys, sensors.pc_k, out[o : o + m], scratch.x, scratch.y)
    if sensors.xy_offset >= 0:
        out[sensors.xy_offset] = px
        out[sensors.xy_offset + 1] = py
    if sensors.lidar_offset >= 0:
        cast_rays(px, py, heading, sensors.lidar_range, walls, scratch.rays)
        for r in range(sensors.n_rays):
            out[sensors.lidar_offset + r] = scratch.rays[r]


@njit(cache=True)
def reset_robot(i, state):
    """Put robot ``i`` at its start pose with a fresh step counter. jit-compiled by Numba."""
    state.positions[i, 0] = state.start_positions[i, 0]
    state.positions[i, 1] = state.start_positions[i, 1]
    state.headings[i] = state.start_headings[i]
    state.elapsed[i] = 0


@njit(cache=True)
def clear_step_output(i, out):
    """Robot ``i`` did not step: reward 0, no episode end, not blocked. jit-compiled by Numba."""
    out.rewards[i] = 0.0
    out.terminated[i] = False
    out.truncated[i] = False
    out.blocked[i] = False
    out.at_goal[i] = False


@njit(cache=True)
def reset_batch(state, mask, walls, sensors, out):
    """Reset the robots with ``mask[i]`` and write their first observation; others untouched.

    jit-compiled by Numba.
    """
    scratch = make_scratch(sensors)
    for i in range(state.positions.shape[0]):
        if mask[i]:
            reset_robot(i, state)
            clear_step_output(i, out)
            write_observation(
                state.positions[i, 0], state.positions[i, 1], state.headings[i], walls, sensors, out.obs[i], scratch
            )


@njit(cache=True)
def step_reward(goal, timeout, hit, task):
    """Reward of one step: goal, else timeout (if set), else blocked, else step. jit-compiled by Numba."""
    if goal:
        return task.r_goal
    if timeout and not math.isnan(task.r_timeout):
        return task.r_timeout
    if hit:
        return task.r_blocked
    return task.r_step


@njit(cache=True)
def step_batch(state, actions, reset_mask, same_step_reset, walls, motion, task, sensors, out):
    """One step of ``N`` robots in one call: move, reward, episode end, observation.

    ``state`` is a :class:`RobotState` (updated in place), ``out`` a :class:`StepOutput`
    (written). Robots with ``reset_mask[i]`` go back to their start pose instead of
    stepping (Gymnasium's next-step autoreset): reward 0, not done. Every other robot
    moves by :func:`move`; it is ``terminated`` within ``goal_radius`` of the goal and
    ``truncated`` when its step count reaches ``task.horizon``; its reward is
    :func:`step_reward`. With ``task.timeout_is_terminal`` a truncated step is also
    ``terminated`` (the authors' agents stored it as terminal).

    With ``same_step_reset`` a robot whose episode ended is reset in the same call: its
    last observation goes to ``out.final_obs[i]`` and ``out.obs[i]`` holds the first
    observation of its next episode (Gymnasium's same-step autoreset).
    jit-compiled by Numba.
    """
    scratch = make_scratch(sensors)
    r2 = task.goal_radius * task.goal_radius
    for i in range(state.positions.shape[0]):
        if reset_mask[i]:
            reset_robot(i, state)
            clear_step_output(i, out)
        else:
            x, y, h, hit = move(state.positions[i, 0], state.positions[i, 1], actions[i], walls, motion)
            state.positions[i, 0] = x
            state.positions[i, 1] = y
            state.headings[i] = h
            state.elapsed[i] += 1
            goal = (x - task.goal_x) ** 2 + (y - task.goal_y) ** 2 < r2
            timeout = task.horizon > 0 and state.elapsed[i] >= task.horizon
            out.rewards[i] = step_reward(goal, timeout, hit, task)
            out.terminated[i] = goal or (timeout and task.timeout_is_terminal)
            out.truncated[i] = timeout
            out.blocked[i] = hit
            out.at_goal[i] = goal
        px = state.positions[i, 0]
        py = state.positions[i, 1]
        write_observation(px, py, state.headings[i], walls, sensors, out.obs[i], scratch)
        if same_step_reset and (out.terminated[i] or out.truncated[i]):
            out.final_obs[i, :] = out.obs[i, :]
            reset_robot(i, state)
            px = state.positions[i, 0]
            py = state.positions[i, 1]
            write_observation(px, py, state.headings[i], walls, sensors, out.obs[i], scratch)


class RobotState(NamedTuple):
    """Mutable state of ``N`` robots."""

    positions: np.ndarray
    """``(N, 2)`` float64, metres."""
    headings: np.ndarray
    """``(N,)`` float64, radians."""
    elapsed: np.ndarray
    """``(N,)`` int64, steps taken in the current episode."""
    start_positions: np.ndarray
    """``(N, 2)`` where each robot's next episode starts."""
    start_headings: np.ndarray
    """``(N,)`` heading at the start of each robot's next episode."""


class StepOutput(NamedTuple):
    """Arrays :func:`step_batch` writes, one row/entry per robot."""

    obs: np.ndarray
    rewards: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    blocked: np.ndarray
    at_goal: np.ndarray
    final_obs: np.ndarray
    """Last observation of an episode that ended, with same-step autoreset."""
