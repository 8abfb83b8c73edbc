"""A plain-NumPy implementation of the continuous-maze step, vectorised over N robots.

This is the baseline the simulator benchmark compares the numba kernels against, and an
independent cross-check of them: it is written from the spec (``paper_setup.md`` §1–3),
not from ``hrl_teach/envs/kernels.py``, and uses only the maze *data* (wall segments,
start, goal, arena) and the reward *data* (:class:`~hrl_teach.envs.rewards.RewardSpec`).

One step of N robots, all as ``(N,)`` or ``(N, W)`` array expressions (W walls, arena
edges included):

* **Cone clearance** (docs/paper_setup.md §1). The cone of half-angle α < 90° around the unit heading
  ``h`` is the wedge between the rays at ``θ − α`` and ``θ + α``: the points ``q`` with
  ``u₋ × (q − p) ≥ 0`` and ``(q − p) × u₊ ≥ 0``, ``u±`` being ``h`` rotated by ``±α``.
  A wall ``a + t·e``, ``t ∈ [0, 1]``, is clipped to the sub-interval where both linear
  conditions hold; the nearest point of that piece to ``p`` is the projection of ``p``
  onto the wall's line, clamped to the piece. The clearance is the smallest such distance
  over the walls, ``inf`` when no wall meets the cone.
* **Move.** Blocked when the clearance in the ±18° cone is < 0.5 m (the robot only turns);
  otherwise it advances ``max(0, min(0.5, D − 0.4))`` with ``D`` the clearance in the
  ±19.8° cone.
* **Goal, rewards, time limit** as the env: goal when ``|p − g| < goal_radius`` after the
  move; reward goal, else timeout (if the spec sets one), else blocked, else step.
  Episode ends are reset on the *next* step (Gymnasium's ``NEXT_STEP`` autoreset, the
  vector env's default): reward 0, not done, the action ignored.
* **Place cells** by the direct formula ``exp(k|p − c_i|²) / Σ_j exp(k|p − c_j|²)`` over
  all ``M`` centres: an ``(N, M)`` array of squared distances, one ``exp`` per element.
  (No max-shift: with the paper's grids the nearest centre is always within ~0.25 m, so
  the sum cannot underflow for radii above a few centimetres.)
* **Lidar** (optional): ``(N, R, W)`` ray/segment intersections.

Everything is computed in float64 and the observation is stored as float32, like the env.
The buffers are allocated once; :meth:`NumpyMaze.step` returns its own observation array
(overwritten by the next step, like the vector env with ``copy=False``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hrl_teach.envs.mazes import Maze, get_maze
from hrl_teach.envs.rewards import RewardSpec, resolve_reward

__all__ = ["HEADINGS", "NumpyMaze", "StepResult", "cone_clearance", "verify_against_env"]

_D = math.sqrt(0.5)
#: Unit vectors of the 8 compass headings (action a: heading a·45°, 0 = east, counter-clockwise),
#: with exact zeros and ones so that axis-aligned moves stay on the lattice.
HEADINGS = np.array([[1, 0], [_D, _D], [0, 1], [-_D, _D], [-1, 0], [-_D, -_D], [0, -1], [_D, -_D]], dtype=float)

_SLACK = 1e-12  # a wall point this far outside a cone edge still counts as inside it (rounding)
_PARALLEL = 1e-15  # |cross| below this: the wall is parallel to a cone edge / a lidar ray


def cone_clearance(px, py, hx, hy, half_angle, walls):
    """Distance from each robot to the nearest wall point inside its cone; ``inf`` when clear.

    ``px, py, hx, hy``: ``(N,)`` positions and unit headings; ``half_angle`` in radians
    (< π/2); ``walls``: ``(W, 4)`` rows ``x1, y1, x2, y2``. Returns ``(N,)``.
    """
    c, s = math.cos(half_angle), math.sin(half_angle)
    ax, ay = walls[:, 0], walls[:, 1]
    ex, ey = walls[:, 2] - ax, walls[:, 3] - ay
    rx = ax[None, :] - px[:, None]  # a − p, (N, W)
    ry = ay[None, :] - py[:, None]
    # Left edge u₊ = rot(h, +α): keep (q − p) × u₊ ≥ 0, i.e. (q − p)·(u₊y, −u₊x) ≥ 0.
    lx = (s * hx + c * hy)[:, None]
    ly = -(c * hx - s * hy)[:, None]
    # Right edge u₋ = rot(h, −α): keep u₋ × (q − p) ≥ 0, i.e. (q − p)·(−u₋y, u₋x) ≥ 0.
    rnx = (s * hx - c * hy)[:, None]
    rny = (c * hx + s * hy)[:, None]
    t_lo = np.zeros_like(rx)
    t_hi = np.ones_like(rx)
    empty = np.zeros(rx.shape, dtype=bool)
    for nx, ny in ((lx, ly), (rnx, rny)):
        f0 = nx * rx + ny * ry  # the condition along the wall: f0 + t·f1 ≥ −slack
        f1 = nx * ex + ny * ey
        parallel = np.abs(f1) < _PARALLEL
        with np.errstate(divide="ignore", invalid="ignore"):
            bound = (-_SLACK - f0) / f1
        t_lo = np.where(~parallel & (f1 > 0), np.maximum(t_lo, bound), t_lo)
        t_hi = np.where(~parallel & (f1 < 0), np.minimum(t_hi, bound), t_hi)
        empty |= parallel & (f0 < -_SLACK)
    len2 = ex * ex + ey * ey  # walls have positive length (the Maze validates it)
    t = np.clip(-(rx * ex + ry * ey) / len2, t_lo, t_hi)
    dx = (ax + t * ex) - px[:, None]  # nearest point of the piece, minus p
    dy = (ay + t * ey) - py[:, None]
    dist = np.sqrt(dx * dx + dy * dy)
    dist[empty | (t_lo > t_hi)] = np.inf
    return dist.min(axis=1) if dist.shape[1] else np.full(px.shape, np.inf)


def _parse_parts(observation: str) -> tuple[str, ...]:
    parts = tuple(p.strip() for p in observation.split("+"))
    for p in parts:
        if p not in ("place_cells", "xy", "lidar"):
            raise ValueError(f"unknown observation part {p!r}")
    return parts


@dataclass
class StepResult:
    """What one step returns (arrays owned by the :class:`NumpyMaze`, overwritten next step)."""

    obs: np.ndarray
    rewards: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    blocked: np.ndarray
    at_goal: np.ndarray


class NumpyMaze:
    """N robots in one maze, stepped with NumPy array operations (the benchmark's baseline).

    Same arguments and conventions as ``ContinuousMazeVectorEnv`` with ``NEXT_STEP``
    autoreset; ``step(actions)`` takes ``(N,)`` integers in [0, 8).

    ``clamp_exponent`` (e.g. ``-700``) raises every place-cell exponent ``k|p − c|²`` to at
    least that value before ``exp``. NumPy's vectorised ``exp`` takes a slow path for
    results that underflow (on four rooms most of the 1024 cells are > 4 m away, exponent
    below −745); ``exp(−700)`` is a normal double whose share of the sum, ~1e-304, still
    rounds to exactly 0 in float32, so the observation does not change.
    """

    def __init__(
        self,
        num_envs: int,
        maze: str | Maze = "four_rooms",
        *,
        observation: str = "place_cells",
        reward: str | RewardSpec | dict = "paper",
        max_episode_steps: int | None = 1000,
        place_cell_radius: float = 0.4,
        place_cells_per_side: int | None = None,
        lidar_rays: int = 64,
        lidar_range: float = 12.0,
        step_length: float = 0.5,
        block_distance: float = 0.5,
        block_half_angle: float = math.radians(18.0),
        stop_distance: float = 0.4,
        stop_half_angle: float = math.radians(19.8),
        clamp_exponent: float | None = None,
    ) -> None:
        self.maze = get_maze(maze) if isinstance(maze, str) else maze
        self.n = int(num_envs)
        self.reward = resolve_reward(reward)
        self.horizon = 0 if max_episode_steps is None else int(max_episode_steps)
        self.step_length, self.block_distance, self.stop_distance = step_length, block_distance, stop_distance
        self.block_half_angle, self.stop_half_angle = block_half_angle, stop_half_angle
        self.walls = np.array(self.maze.segments, dtype=float)
        self.parts = _parse_parts(observation)

        x_min, x_max, y_min, y_max = self.maze.arena
        side = self.maze.place_cells_per_side if place_cells_per_side is None else int(place_cells_per_side)
        gx, gy = np.meshgrid(np.linspace(x_min, x_max, side), np.linspace(y_min, y_max, side))  # x fastest
        self.cx, self.cy = gx.ravel(), gy.ravel()
        self.k = math.log(0.001) / (place_cell_radius + 0.01) ** 2
        self.clamp_exponent = clamp_exponent
        self.n_rays, self.lidar_range = int(lidar_rays), float(lidar_range)
        self.ray_offsets = 2.0 * math.pi * np.arange(self.n_rays) / self.n_rays

        sizes = {"place_cells": side * side, "xy": 2, "lidar": self.n_rays}
        self.slices, at = {}, 0
        for p in self.parts:
            self.slices[p] = slice(at, at + sizes[p])
            at += sizes[p]
        self.dim = at

        n = self.n
        self.start = np.array(self.maze.start, dtype=float)
        self.positions = np.tile(self.start, (n, 1))
        self.headings = np.full(n, float(self.maze.start_heading))
        self.elapsed = np.zeros(n, dtype=np.int64)
        self.needs_reset = np.zeros(n, dtype=bool)
        self.obs = np.zeros((n, self.dim), dtype=np.float32)
        self.rewards = np.zeros(n)
        self.terminated = np.zeros(n, dtype=bool)
        self.truncated = np.zeros(n, dtype=bool)
        self.blocked = np.zeros(n, dtype=bool)
        self.at_goal = np.zeros(n, dtype=bool)
        if "place_cells" in self.parts:  # work buffers of the (N, M) place-cell computation
            self._pc_a = np.empty((n, side * side))
            self._pc_b = np.empty((n, side * side))
            self._pc_sum = np.empty((n, 1))

    # ------------------------------------------------------------------ observation
    def place_cells(self, px, py, out):
        """Direct formula into ``out`` (``(N, M)`` float32), via float64 work buffers."""
        a, b, total = self._pc_a, self._pc_b, self._pc_sum
        np.subtract(px[:, None], self.cx[None, :], out=a)
        np.multiply(a, a, out=a)
        np.subtract(py[:, None], self.cy[None, :], out=b)
        np.multiply(b, b, out=b)
        np.add(a, b, out=a)
        np.multiply(a, self.k, out=a)
        if self.clamp_exponent is not None:
            np.maximum(a, self.clamp_exponent, out=a)
        np.exp(a, out=a)
        np.sum(a, axis=1, keepdims=True, out=total)
        np.divide(a, total, out=a)
        out[...] = a

    def lidar(self, px, py, heading):
        """``(N, R)`` ranges to the first wall along each ray, capped at the lidar range."""
        ang = heading[:, None] + self.ray_offsets[None, :]
        dx = np.cos(ang)[:, :, None]
        dy = np.sin(ang)[:, :, None]
        w = self.walls
        ax = (w[:, 0][None, :] - px[:, None])[:, None, :]  # a − p, (N, 1, W)
        ay = (w[:, 1][None, :] - py[:, None])[:, None, :]
        ex, ey = w[:, 2] - w[:, 0], w[:, 3] - w[:, 1]
        denom = dx * ey - dy * ex  # d × e
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (ax * ey - ay * ex) / denom  # (a − p) × e / d × e: distance along the ray
            u = (ax * dy - ay * dx) / denom  # (a − p) × d / d × e: position along the wall
        hit = (np.abs(denom) >= _PARALLEL) & (t >= 0) & (u >= -1e-12) & (u <= 1 + 1e-12)
        t = np.where(hit, t, np.inf)
        return np.minimum(t.min(axis=2), self.lidar_range)

    def _write_obs(self):
        px, py, h = self.positions[:, 0], self.positions[:, 1], self.headings
        for part, sl in self.slices.items():
            if part == "place_cells":
                self.place_cells(px, py, self.obs[:, sl])
            elif part == "xy":
                self.obs[:, sl.start] = px
                self.obs[:, sl.start + 1] = py
            else:
                self.obs[:, sl] = self.lidar(px, py, h)

    # ------------------------------------------------------------------ episode
    def reset(self, starts=None, headings=None) -> np.ndarray:
        """Every robot to its start pose (default the maze's); returns the observation.

        Later episodes start at the maze's start pose, as in the vector env.
        """
        self.positions[:] = self.start if starts is None else np.asarray(starts, dtype=float)
        self.headings[:] = self.maze.start_heading if headings is None else headings
        self.elapsed[:] = 0
        self.needs_reset[:] = False
        for arr in (self.rewards, self.terminated, self.truncated, self.blocked, self.at_goal):
            arr[:] = 0
        self._write_obs()
        return self.obs

    def step(self, actions) -> StepResult:
        actions = np.asarray(actions)
        px, py = self.positions[:, 0], self.positions[:, 1]
        hx, hy = HEADINGS[actions, 0], HEADINGS[actions, 1]
        blocked = cone_clearance(px, py, hx, hy, self.block_half_angle, self.walls) < self.block_distance
        clearance = cone_clearance(px, py, hx, hy, self.stop_half_angle, self.walls)
        advance = np.clip(clearance - self.stop_distance, 0.0, self.step_length)
        advance[blocked] = 0.0
        moving = ~self.needs_reset
        new_x = np.where(moving, px + advance * hx, self.start[0])
        new_y = np.where(moving, py + advance * hy, self.start[1])
        self.positions[:, 0] = new_x
        self.positions[:, 1] = new_y
        self.headings[:] = np.where(moving, actions * (math.pi / 4.0), self.maze.start_heading)
        self.elapsed[:] = np.where(moving, self.elapsed + 1, 0)

        gx, gy = self.maze.goal
        goal = moving & ((new_x - gx) ** 2 + (new_y - gy) ** 2 < self.maze.goal_radius**2)
        timeout = moving & (self.horizon > 0) & (self.elapsed >= self.horizon)
        hit = moving & blocked
        spec = self.reward
        reward = np.where(hit, spec.blocked, spec.step)
        if spec.timeout is not None:
            reward = np.where(timeout, spec.timeout, reward)
        reward = np.where(goal, spec.goal, reward)
        self.rewards[:] = np.where(moving, reward, 0.0)
        self.terminated[:] = goal | (timeout & spec.timeout_is_terminal)
        self.truncated[:] = timeout
        self.blocked[:] = hit
        self.at_goal[:] = goal
        self.needs_reset[:] = self.terminated | self.truncated
        self._write_obs()
        return StepResult(self.obs, self.rewards, self.terminated, self.truncated, self.blocked, self.at_goal)


# ---------------------------------------------------------------------- cross-check against the env
def _point_segment_distance(px, py, walls):
    ax, ay = walls[:, 0], walls[:, 1]
    ex, ey = walls[:, 2] - ax, walls[:, 3] - ay
    t = np.clip(((px[:, None] - ax) * ex + (py[:, None] - ay) * ey) / (ex * ex + ey * ey), 0.0, 1.0)
    return np.hypot(ax + t * ex - px[:, None], ay + t * ey - py[:, None]).min(axis=1)


def random_starts(maze: Maze, n: int, rng: np.random.Generator, margin: float = 0.05) -> np.ndarray:
    """``n`` uniformly drawn free start points: ``margin`` from every wall, outside the goal."""
    x_min, x_max, y_min, y_max = maze.arena
    found = np.empty((0, 2))
    while len(found) < n:
        cand = rng.uniform([x_min, y_min], [x_max, y_max], size=(4 * n, 2))
        ok = _point_segment_distance(cand[:, 0], cand[:, 1], np.asarray(maze.segments)) > margin
        ok &= np.hypot(cand[:, 0] - maze.goal[0], cand[:, 1] - maze.goal[1]) >= maze.goal_radius
        found = np.vstack([found, cand[ok]])
    return found[:n]


def verify_against_env(
    maze: str,
    observation: str = "place_cells",
    *,
    num_envs: int = 32,
    steps: int = 200,
    seed: int = 0,
    max_episode_steps: int = 60,
    random_start: bool = True,
    rtol: float = 1e-5,
    atol: float = 1e-9,
    baseline_kwargs: dict | None = None,
    **env_kwargs,
) -> dict:
    """Step the numba vector env and :class:`NumpyMaze` in lockstep; raise ``AssertionError`` on disagreement.

    Both get the same random actions; robots start at random free points (so that some
    reach the goal) and a short horizon makes time limits and autoresets happen too.
    Compares, every step: positions (``atol`` 1e-9 m), blocked and at-goal flags, rewards,
    terminated/truncated (exactly), observations (``rtol``/``atol``). Returns counts of
    what was exercised. ``env_kwargs`` go to both, ``baseline_kwargs`` to the baseline only.
    """
    from hrl_teach.envs.continuous import ContinuousMazeVectorEnv

    rng = np.random.default_rng(seed)
    env = ContinuousMazeVectorEnv(
        num_envs, maze, observation=observation, max_episode_steps=max_episode_steps, **env_kwargs
    )
    ref = NumpyMaze(
        num_envs,
        maze,
        observation=observation,
        max_episode_steps=max_episode_steps,
        **env_kwargs,
        **(baseline_kwargs or {}),
    )
    starts = random_starts(ref.maze, num_envs, rng) if random_start else None
    obs, _ = env.reset(seed=seed, options=None if starts is None else {"start": starts})
    ref_obs = ref.reset(starts)
    _assert_close("reset observation", obs, ref_obs, rtol, atol, -1)
    counts = {"steps": steps, "robots": num_envs, "blocked": 0, "goals": 0, "truncations": 0}
    for i in range(steps):
        actions = rng.integers(0, 8, size=num_envs)
        obs, reward, terminated, truncated, info = env.step(actions)
        res = ref.step(actions)
        _assert_close("positions", info["position"], ref.positions, 0.0, 1e-9, i)
        for name, a, b in (
            ("blocked", info["blocked"], res.blocked),
            ("at_goal", info["at_goal"], res.at_goal),
            ("terminated", terminated, res.terminated),
            ("truncated", truncated, res.truncated),
            ("rewards", reward, res.rewards),
            ("elapsed_steps", info["elapsed_steps"], ref.elapsed),
        ):
            if not np.array_equal(a, b):
                bad = np.flatnonzero(a != b)[:5]
                raise AssertionError(
                    f"{maze}/{observation}: numpy baseline and numba env disagree on {name} at step {i}, "
                    f"robots {bad.tolist()}: env {np.asarray(a)[bad].tolist()} vs numpy {np.asarray(b)[bad].tolist()}"
                )
        _assert_close("observations", obs, res.obs, rtol, atol, i)
        counts["blocked"] += int(res.blocked.sum())
        counts["goals"] += int(res.at_goal.sum())
        counts["truncations"] += int(res.truncated.sum())
    return counts


def _assert_close(name, a, b, rtol, atol, step):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise AssertionError(f"{name}: shapes differ, env {a.shape} vs numpy {b.shape}")
    close = np.isclose(a, b, rtol=rtol, atol=atol)
    if not close.all():
        idx = np.argwhere(~close)[0]
        raise AssertionError(
            f"numpy baseline and numba env disagree on {name} at step {step}, index {tuple(idx.tolist())}: "
            f"env {a[tuple(idx)]!r} vs numpy {b[tuple(idx)]!r} (max |diff| {np.abs(a - b).max():.3g})"
        )
