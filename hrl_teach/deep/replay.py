r"""Replay memory of K agents, per-agent random streams, and observations rebuilt from robot poses.

Pose replay
-----------
The authors' buffer keeps 10,000 transitions ``(s, ω, r, s′, done)`` with ``s`` the 1024
place-cell activations: 80 MB per agent for ``s`` and ``s′``, 4.5 GB for the 55 agents of
the ξ sweep. But an observation of the maze robot is a deterministic function of its pose
``(x, y, heading)``, so :class:`PoseReplay` stores the two poses (48 bytes) and
:class:`PoseObserver` rebuilds the observations of a sampled minibatch with the
environment's own kernel (:func:`hrl_teach.envs.kernels.write_observation`): the same
float32 numbers the environment returned, bit for bit (checked against the environment
when the observer is built).

Sampling: each agent draws its minibatch of indices uniformly *with* replacement,
``index = ⌊u · size⌋`` from its own uniforms (the authors' ``random.sample`` draws without
replacement; with 32 of up to 10,000 the two differ in about one minibatch in twenty).

Per-agent randomness
--------------------
:class:`UniformStream` gives every agent its own ``numpy.random.Generator`` and a fixed
number of uniforms per step, drawn ahead in blocks. Agent ``k``'s ``n``-th step always
reads the same numbers, whatever the other agents do and however many there are.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numba import njit

from hrl_teach.deep.networks import SparseRows
from hrl_teach.envs import kernels
from hrl_teach.envs.continuous import ContinuousMazeVectorEnv

__all__ = ["PoseObserver", "PoseReplay", "UniformStream", "observations_at", "sparse_observations_at"]


@njit(cache=True)
def observations_at(poses, walls, sensors, floor, out, row0):
    """Observations of robots at ``poses (K, B, 3)`` (x, y, heading) into ``out[:, row0:row0 + B]``.

    ``out`` is ``(K, R, dim)`` float32 (any strides). Values below ``floor`` are written
    as 0 (see :class:`PoseObserver`). jit-compiled by Numba.
    """
    scratch = kernels.make_scratch(sensors)
    for k in range(poses.shape[0]):
        for b in range(poses.shape[1]):
            row = out[k, row0 + b]
            kernels.write_observation(poses[k, b, 0], poses[k, b, 1], poses[k, b, 2], walls, sensors, row, scratch)
            if floor > 0.0:
                for i in range(row.shape[0]):
                    if row[i] < floor and row[i] > -floor:
                        row[i] = 0.0
    return out


@njit(cache=True)
def _sparse_place_cells(px, py, sensors, floor, scratch, idx, val):
    """The place-cell observation at ``(px, py)`` straight into sparse form; returns the entry count.

    The same float32 values, in the same order, as :func:`kernels.write_observation`
    followed by a scan of its 1024 values: cell ``j·n_x + i`` is ``float32(g_x[i] · g_y[j])``
    of the two 1-D factors (:func:`kernels.place_cells_grid`), and only the products of
    non-zero factors are formed. Entries beyond ``len(idx)`` are counted, not written.
    """
    gx, gy = scratch.x, scratch.y
    kernels.place_cells_grid_factors(px, py, sensors.pc_xs, sensors.pc_ys, sensors.pc_k, gx, gy)
    nx = gx.shape[0]
    cap = idx.shape[0]
    # Both factors are at most 1, so a factor under floor/2 makes every product it enters
    # round below the floor: only the (contiguous, the factors being unimodal) range of x
    # factors above it, and the rows whose y factor is above it, can give entries.
    half = 0.5 * floor
    lo, hi = nx, 0
    for i in range(nx):
        if gx[i] != 0.0 and gx[i] >= half:
            lo = min(lo, i)
            hi = i + 1
    c = 0
    for j in range(gy.shape[0]):
        wy = gy[j]
        if wy == 0.0 or wy < half:
            continue
        for i in range(lo, hi):
            v = np.float32(gx[i] * wy)
            if v != 0.0 and abs(v) >= floor:
                if c < cap:
                    idx[c] = j * nx + i
                    val[c] = v
                c += 1
    return c


@njit(cache=True)
def sparse_observations_at(poses, walls, sensors, floor, row, idx, val, count):
    """Observations at ``poses (K, B, 3)`` as sparse rows: entries ≥ ``floor`` in magnitude into ``idx``/``val``.

    ``row`` is a work array of one observation; ``idx``/``val`` are ``(K, B, cap)`` (zeros
    beyond ``count``). Returns True when some row had more than ``cap`` entries (then
    ``count`` holds the true counts and the caller retries with a larger ``cap``).
    jit-compiled by Numba.
    """
    scratch = kernels.make_scratch(sensors)
    cap = idx.shape[2]
    overflow = False
    cells_only = sensors.pc_offset == 0 and sensors.xy_offset < 0 and sensors.lidar_offset < 0
    for k in range(poses.shape[0]):
        for b in range(poses.shape[1]):
            if cells_only:
                c = _sparse_place_cells(poses[k, b, 0], poses[k, b, 1], sensors, floor, scratch, idx[k, b], val[k, b])
                count[k, b] = c
                overflow = overflow or c > cap
                continue
            kernels.write_observation(poses[k, b, 0], poses[k, b, 1], poses[k, b, 2], walls, sensors, row, scratch)
            c = 0
            for i in range(row.shape[0]):
                v = row[i]
                if v != 0.0 and abs(v) >= floor:
                    if c < cap:
                        idx[k, b, c] = i
                        val[k, b, c] = v
                    c += 1
            count[k, b] = c
            if c > cap:
                overflow = True
    return overflow


class PoseObserver:
    """What the environment would observe at given poses, by the environment's kernel.

    Built from the public description of a :class:`ContinuousMazeVectorEnv` (its maze, its
    observation layout ``obs_slices``) and the arguments the env was made with; checked
    against the env's own first observation.
    """

    def __init__(
        self,
        env: ContinuousMazeVectorEnv,
        place_cell_radius: float,
        place_cells_per_side: int | None = None,
        lidar_rays: int = 64,
        lidar_range: float = 12.0,
    ) -> None:
        maze = env.maze
        slices = env.obs_slices
        n_side = maze.place_cells_per_side if place_cells_per_side is None else int(place_cells_per_side)
        x_min, x_max, y_min, y_max = maze.arena
        self.walls = maze.segments
        self.arena = maze.arena
        self.dim = int(env.single_observation_space.shape[0])
        self.sensors = kernels.Sensors(
            pc_xs=np.linspace(x_min, x_max, n_side),
            pc_ys=np.linspace(y_min, y_max, n_side),
            pc_k=float(kernels.place_cell_gain(float(place_cell_radius))),
            pc_offset=slices["place_cells"].start if "place_cells" in slices else -1,
            xy_offset=slices["xy"].start if "xy" in slices else -1,
            lidar_offset=slices["lidar"].start if "lidar" in slices else -1,
            n_rays=int(lidar_rays),
            lidar_range=float(lidar_range),
        )
        self.place_cells = slices.get("place_cells")
        probe = ContinuousMazeVectorEnv(
            1,
            maze,
            observation=tuple(slices),
            place_cell_radius=place_cell_radius,
            place_cells_per_side=place_cells_per_side,
            lidar_rays=lidar_rays,
            lidar_range=lidar_range,
        )
        expected, info = probe.reset()
        pose = np.array([[*info["position"][0], info["heading"][0]]])
        if not np.array_equal(self(pose), expected):
            raise RuntimeError("PoseObserver disagrees with the environment's observation; the env has changed")

    def __call__(self, poses: np.ndarray, out: np.ndarray | None = None, row0: int = 0, floor: float = 0.0):
        """Observations of the poses ``(K, B, 3)`` as ``(K, B, dim)`` float32, or written into ``out[:, row0:]``.

        With ``floor > 0`` entries of magnitude below it are set to 0 (the network's input floor).
        """
        poses = np.asarray(poses, dtype=np.float64)
        squeeze = poses.ndim == 2
        if squeeze:
            poses = poses[None]
        if out is None:
            out = np.empty((*poses.shape[:-1], self.dim), dtype=np.float32)
        observations_at(poses, self.walls, self.sensors, float(floor), out, int(row0))
        return out[0] if squeeze else out

    def sparse(self, poses: np.ndarray, floor: float = 0.0, cap: int = 128) -> SparseRows:
        """Observations of the poses ``(K, B, 3)`` as :class:`SparseRows` (entries ≥ ``floor`` in magnitude)."""
        poses = np.ascontiguousarray(poses, dtype=np.float64)
        row = np.empty(self.dim, dtype=np.float32)
        cap = min(cap, self.dim)
        while True:
            idx = np.zeros((*poses.shape[:2], cap), dtype=np.int32)
            val = np.zeros((*poses.shape[:2], cap), dtype=np.float32)
            count = np.zeros(poses.shape[:2], dtype=np.int32)
            if not sparse_observations_at(poses, self.walls, self.sensors, float(floor), row, idx, val, count):
                m = max(1, int(count.max()))
                return SparseRows(idx[:, :, :m], val[:, :, :m], count)
            cap = self.dim

    def place_cells_at(self, points: Sequence[Sequence[float]]) -> np.ndarray:
        """The place-cell part of the observation at each point ``(x, y)``: ``(len(points), n_cells)``."""
        if self.place_cells is None:
            raise ValueError("the observation has no place cells")
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        poses = np.concatenate([pts, np.zeros((len(pts), 1))], axis=1)
        return self(poses)[:, self.place_cells]


class PoseReplay:
    """K replay buffers of ``capacity`` transitions each, stored as robot poses.

    All agents of a lockstep batch add one transition per step, so they share ``size``
    and the write position; everything else is per agent (axis 0).
    """

    def __init__(self, n_agents: int, capacity: int) -> None:
        self.capacity = int(capacity)
        self.pose = np.zeros((n_agents, capacity, 3))
        """``(K, C, 3)`` pose ``(x, y, heading)`` where the action was taken."""
        self.option = np.zeros((n_agents, capacity), dtype=np.int64)
        self.reward = np.zeros((n_agents, capacity), dtype=np.float32)
        self.next_pose = np.zeros((n_agents, capacity, 3))
        self.terminated = np.zeros((n_agents, capacity), dtype=np.bool_)
        """True when ``s′`` is terminal (no bootstrap); a truncated step is not."""
        self.size = 0
        self.cursor = 0

    def add(self, pose, option, reward, next_pose, terminated) -> None:
        """Append one transition per agent, overwriting the oldest once full."""
        i = self.cursor
        self.pose[:, i] = pose
        self.option[:, i] = option
        self.reward[:, i] = reward
        self.next_pose[:, i] = next_pose
        self.terminated[:, i] = terminated
        self.cursor = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, uniforms: np.ndarray) -> dict[str, np.ndarray]:
        """A minibatch per agent; ``uniforms (K, B)`` in [0, 1) pick the indices ``⌊u·size⌋``."""
        index = np.minimum((uniforms * self.size).astype(np.int64), self.size - 1)
        rows = np.arange(index.shape[0])[:, None]
        return {
            "pose": self.pose[rows, index],
            "option": self.option[rows, index],
            "reward": self.reward[rows, index],
            "next_pose": self.next_pose[rows, index],
            "terminated": self.terminated[rows, index],
        }

    def select(self, keep: np.ndarray) -> None:
        """Keep only the agents ``keep`` (when others stop)."""
        for name in ("pose", "option", "reward", "next_pose", "terminated"):
            setattr(self, name, getattr(self, name)[keep])

    def state_dict(self) -> dict:
        return {name: getattr(self, name) for name in ("pose", "option", "reward", "next_pose", "terminated")} | {
            "size": self.size,
            "cursor": self.cursor,
            "capacity": self.capacity,
        }

    @classmethod
    def from_state_dict(cls, state: dict) -> PoseReplay:
        new = cls(state["pose"].shape[0], state["capacity"])
        for name in ("pose", "option", "reward", "next_pose", "terminated"):
            setattr(new, name, state[name].copy())
        new.size, new.cursor = int(state["size"]), int(state["cursor"])
        return new


class UniformStream:
    """Per-agent uniforms in [0, 1): ``width`` numbers per agent per step, from each agent's own generator.

    ``next()`` returns the ``(K, width)`` row of the current step. Blocks of ``block`` steps
    are drawn ahead; agent k's block comes from ``generators[k]`` alone, so its sequence
    does not depend on the other agents.
    """

    def __init__(self, generators: Sequence[np.random.Generator], width: int, block: int = 512) -> None:
        self.generators = list(generators)
        self.width = int(width)
        self.block = int(block)
        self._buffer = np.empty((len(self.generators), self.block, self.width))
        self._cursor = self.block

    def next(self) -> np.ndarray:
        if self._cursor == self.block:
            for k, rng in enumerate(self.generators):
                self._buffer[k] = rng.random((self.block, self.width))
            self._cursor = 0
        row = self._buffer[:, self._cursor]
        self._cursor += 1
        return row

    def select(self, keep: np.ndarray) -> None:
        self.generators = [self.generators[k] for k in keep]
        self._buffer = self._buffer[keep]

    def state_dict(self) -> dict:
        return {
            "states": [g.bit_generator.state for g in self.generators],
            "buffer": self._buffer.copy(),
            "cursor": self._cursor,
            "width": self.width,
            "block": self.block,
        }

    @classmethod
    def from_state_dict(cls, state: dict) -> UniformStream:
        generators = []
        for s in state["states"]:
            g = np.random.Generator(np.random.PCG64())
            g.bit_generator.state = s
            generators.append(g)
        new = cls(generators, state["width"], state["block"])
        new._buffer = state["buffer"].copy()
        new._cursor = int(state["cursor"])
        return new
