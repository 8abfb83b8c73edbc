"""The continuous-maze robot as Gymnasium environments: one robot, or N robots in one kernel call.

Both environments are thin Python shells around :func:`hrl_teach.envs.kernels.step_batch`:
they validate input, allocate arrays and build spaces; the kernel does the physics, the
rewards and the observations. The single env is the batch of one, so the two cannot
disagree.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from os import PathLike
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from hrl_teach.envs import kernels
from hrl_teach.envs.mazes import ROBOT, Maze, RobotGeometry, check_place_cells_per_side, resolve_maze
from hrl_teach.envs.rewards import RewardSpec, resolve_reward
from hrl_teach.errors import UserError

__all__ = ["OBSERVATION_PARTS", "ContinuousMaze", "ContinuousMazeVectorEnv", "parse_observation"]

#: The parts an observation can be made of, in any combination (docs/paper_setup.md §3).
OBSERVATION_PARTS = ("place_cells", "xy", "lidar")
_N_ACTIONS = 8


_MAX_LIDAR_RAYS = 100_000


def _is_real(value: Any) -> bool:
    return not isinstance(value, (bool, np.bool_)) and isinstance(value, (int, float, np.integer, np.floating))


def _check_place_cell_radius(radius: Any, maze: Maze) -> float:
    """``r`` of docs/paper_setup.md §3: positive, finite, at most the arena's diagonal (wider cells all fire alike)."""
    if not _is_real(radius) or not 0 < radius < math.inf:
        raise UserError(
            f"place_cell_radius must be a positive, finite number of metres (the paper's is 0.4), got {radius!r}"
        )
    diagonal = math.hypot(*maze.size)
    if radius > diagonal:
        raise UserError(
            f"place_cell_radius {radius:g} m exceeds the diagonal of the arena of maze {maze.name!r} "
            f"({diagonal:.3g} m), so every place cell would fire alike; give at most that (the paper's is 0.4)"
        )
    return float(radius)


def parse_observation(observation: str | Sequence[str]) -> tuple[str, ...]:
    """``"place_cells"``, ``"place_cells+lidar"`` or ``("xy", "lidar")`` as a tuple of parts."""
    if isinstance(observation, str):
        parts = tuple(p.strip() for p in observation.split("+"))
    elif isinstance(observation, Sequence) and all(isinstance(p, str) for p in observation):
        parts = tuple(observation)
    else:
        raise UserError(
            f"observation must be a string like 'place_cells' or 'place_cells+lidar', or a sequence of part names; "
            f"got {observation!r}"
        )
    unknown = [p for p in parts if p not in OBSERVATION_PARTS]
    if not parts or unknown:
        raise UserError(
            f"unknown observation part(s) {unknown or [observation]}; "
            f"choose from {list(OBSERVATION_PARTS)}, joined with '+' for combinations"
        )
    if len(set(parts)) != len(parts):
        raise UserError(f"observation lists a part twice: {parts}")
    return parts


@dataclass(frozen=True)
class _World:
    """Everything the kernel needs that does not change between steps, and the spaces it implies."""

    maze: Maze
    robot: RobotGeometry
    reward: RewardSpec
    parts: tuple[str, ...]
    sensors: kernels.Sensors
    task: kernels.Task
    observation_space: spaces.Box
    obs_slices: dict[str, slice]

    @classmethod
    def build(
        cls,
        maze: str | Maze,
        observation: str | Sequence[str],
        reward: str | RewardSpec | dict,
        max_episode_steps: int | None,
        place_cell_radius: float,
        place_cells_per_side: int | None,
        lidar_rays: int,
        lidar_range: float,
        robot: RobotGeometry | None,
    ) -> _World:
        if isinstance(maze, (str, PathLike)):
            maze = resolve_maze(maze)  # a name, or the path of a .json maze file
        elif not isinstance(maze, Maze):
            raise TypeError(f"maze must be a maze name, a .json path or a Maze, got {type(maze).__name__}")
        robot = ROBOT if robot is None else robot
        if not isinstance(robot, RobotGeometry):
            raise TypeError(f"robot must be a RobotGeometry, got {type(robot).__name__}")
        parts = parse_observation(observation)
        try:
            reward = resolve_reward(reward)
        except UserError:
            raise
        except ValueError as exc:  # rewards' own checks, one line each
            raise UserError(str(exc)) from None
        if max_episode_steps is not None and (
            isinstance(max_episode_steps, bool) or not isinstance(max_episode_steps, (int, np.integer))
        ):
            raise UserError(f"max_episode_steps must be a positive integer or None, got {max_episode_steps!r}")
        if max_episode_steps is not None and max_episode_steps < 1:
            raise UserError(f"max_episode_steps must be a positive integer or None, got {max_episode_steps!r}")
        place_cell_radius = _check_place_cell_radius(place_cell_radius, maze)
        n_side = maze.place_cells_per_side if place_cells_per_side is None else place_cells_per_side
        n_side = check_place_cells_per_side(n_side)
        if isinstance(lidar_rays, bool) or not isinstance(lidar_rays, (int, np.integer)) or lidar_rays < 1:
            raise UserError(f"lidar_rays must be a positive integer, got {lidar_rays!r}")
        if lidar_rays > _MAX_LIDAR_RAYS:
            raise UserError(
                f"lidar_rays must be at most {_MAX_LIDAR_RAYS:,} (the real robot had 800), got {lidar_rays:,}"
            )
        if not (_is_real(lidar_range) and 0 < lidar_range < math.inf):
            raise UserError(f"lidar_range must be a positive, finite number of metres, got {lidar_range!r}")

        x_min, x_max, y_min, y_max = maze.arena
        pc_xs = np.linspace(x_min, x_max, int(n_side))
        pc_ys = np.linspace(y_min, y_max, int(n_side))
        sizes = {"place_cells": int(n_side) ** 2, "xy": 2, "lidar": int(lidar_rays)}
        lows = {"place_cells": 0.0, "xy": np.array([x_min, y_min]), "lidar": 0.0}
        highs = {"place_cells": 1.0, "xy": np.array([x_max, y_max]), "lidar": float(lidar_range)}
        offsets, low, high, at = {}, [], [], 0
        for part in parts:
            offsets[part] = at
            low.append(np.broadcast_to(lows[part], sizes[part]))
            high.append(np.broadcast_to(highs[part], sizes[part]))
            at += sizes[part]
        obs_space = spaces.Box(
            low=np.concatenate(low).astype(np.float32), high=np.concatenate(high).astype(np.float32), dtype=np.float32
        )
        sensors = kernels.Sensors(
            pc_xs=pc_xs,
            pc_ys=pc_ys,
            pc_k=float(kernels.place_cell_gain(float(place_cell_radius))),
            pc_offset=offsets.get("place_cells", -1),
            xy_offset=offsets.get("xy", -1),
            lidar_offset=offsets.get("lidar", -1),
            n_rays=int(lidar_rays),
            lidar_range=float(lidar_range),
        )
        task = kernels.Task(
            goal_x=maze.goal[0],
            goal_y=maze.goal[1],
            goal_radius=maze.goal_radius,
            r_step=float(reward.step),
            r_blocked=float(reward.blocked),
            r_goal=float(reward.goal),
            r_timeout=reward.timeout_or_nan,
            timeout_is_terminal=bool(reward.timeout_is_terminal),
            horizon=0 if max_episode_steps is None else int(max_episode_steps),
        )
        slices = {p: slice(offsets[p], offsets[p] + sizes[p]) for p in parts}
        return cls(maze, robot, reward, parts, sensors, task, obs_space, slices)

    def new_state(self, n: int) -> kernels.RobotState:
        starts = np.tile(np.array(self.maze.start, dtype=float), (n, 1))
        headings = np.full(n, self.maze.start_heading)
        return kernels.RobotState(starts.copy(), headings.copy(), np.zeros(n, dtype=np.int64), starts, headings)

    def new_output(self, n: int) -> kernels.StepOutput:
        dim = self.observation_space.shape[0]
        return kernels.StepOutput(
            obs=np.zeros((n, dim), dtype=np.float32),
            rewards=np.zeros(n),
            terminated=np.zeros(n, dtype=np.bool_),
            truncated=np.zeros(n, dtype=np.bool_),
            blocked=np.zeros(n, dtype=np.bool_),
            at_goal=np.zeros(n, dtype=np.bool_),
            final_obs=np.zeros((n, dim), dtype=np.float32),
        )

    def step(self, state, actions, reset_mask, out, same_step_reset=False) -> None:
        kernels.step_batch(
            state,
            actions,
            reset_mask,
            same_step_reset,
            self.maze.segments,
            self.robot.motion,
            self.task,
            self.sensors,
            out,
        )

    def reset(self, state, mask, out) -> None:
        kernels.reset_batch(state, mask, self.maze.segments, self.sensors, out)

    def check_start(self, start: Any, heading: Any) -> tuple[tuple[float, float], float]:
        """A user-given start pose, validated: a free point outside the goal, a finite heading."""
        try:
            xy = np.asarray(start, dtype=float)
        except (TypeError, ValueError):
            xy = None
        if xy is None or xy.shape != (2,) or not np.all(np.isfinite(xy)):
            raise UserError(f"reset option 'start' must be a pair of finite numbers (x, y) in metres, got {start!r}")
        x, y = float(xy[0]), float(xy[1])
        if not self.maze.is_free(x, y):
            raise UserError(
                f"reset option 'start' {(x, y)} is not a free point of maze {self.maze.name!r} "
                f"(arena {self.maze.arena}; it must lie strictly inside and touch no wall)"
            )
        if math.dist((x, y), self.maze.goal) < self.maze.goal_radius:
            raise UserError(
                f"reset option 'start' {(x, y)} is already within {self.maze.goal_radius} m of the goal "
                f"{self.maze.goal}; start elsewhere"
            )
        if isinstance(heading, bool) or not isinstance(heading, (int, float, np.integer, np.floating)):
            raise UserError(f"reset option 'heading' must be a number of radians, got {heading!r}")
        if not math.isfinite(heading):
            raise UserError(f"reset option 'heading' must be finite, got {heading!r}")
        return (x, y), float(heading)


_ENV_ARGS_DOC = """
    Arguments:
        maze: a name from :data:`hrl_teach.envs.mazes.MAZE_NAMES` or a :class:`Maze`.
        observation: ``"place_cells"`` (default), ``"xy"``, ``"lidar"``, or parts joined by
            ``+`` (``"place_cells+lidar"``) or given as a sequence; concatenated in that order
            (``obs_slices`` says where each part lies).
        reward: preset ``"paper"`` (default) or ``"fairis"`` (docs/paper_setup.md §4), a ``RewardSpec`` or a dict.
        max_episode_steps: the horizon, reported as truncation (default 1000; None: no limit).
        place_cell_radius: ``r`` of docs/paper_setup.md §3 in metres (default 0.4).
        place_cells_per_side: grid of place cells (default: the maze's, 16 or 32).
        lidar_rays: rays of the lidar part, over 360° starting straight ahead (default 64;
            the original robot had 800).
        lidar_range: lidar range in metres (default 12).
        robot: a :class:`RobotGeometry` (default: the paper's robot, 0.5 m steps).
        render_mode: ``None`` or ``"rgb_array"``."""


def _validate_action(action: Any) -> int:
    if isinstance(action, np.ndarray) and action.ndim == 0:
        action = action[()]
    if isinstance(action, (bool, np.bool_)) or not isinstance(action, (int, np.integer)):
        raise UserError(
            f"action must be an integer in [0, {_N_ACTIONS}) (a compass heading), "
            f"got {type(action).__name__} {action!r}"
        )
    if not 0 <= action < _N_ACTIONS:
        raise UserError(f"action must be an integer in [0, {_N_ACTIONS}) (0 E, 1 NE, ..., 7 SE), got {action}")
    return int(action)


def _check_one_seed(seed: Any) -> int | None:
    if seed is None:
        return None
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise UserError(f"a reset seed must be None or an integer ≥ 0, got {seed!r}")
    return int(seed)


def _check_reset_options(options: dict | None, allowed: set[str]) -> dict:
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise UserError(f"reset options must be a dict, got {type(options).__name__}")
    unknown = sorted(set(options) - allowed)
    if unknown:
        raise UserError(f"unknown reset option(s) {unknown}; allowed options are {sorted(allowed)}")
    return options


_STATE_FORMAT = "hrl_teach.continuous_maze/1"


def _snapshot(env: Any, world: _World, state: kernels.RobotState, out: kernels.StepOutput) -> dict[str, Any]:
    """Copies of everything that evolves: the robots, the last step's outputs, the env's generator."""
    rng = getattr(env, "_np_random", None)
    return {
        "format": _STATE_FORMAT,
        "maze": world.maze.name,
        "num_envs": int(state.positions.shape[0]),
        "robots": {name: getattr(state, name).copy() for name in state._fields},
        "last_step": {name: getattr(out, name).copy() for name in out._fields},
        "np_random": None if rng is None else rng.bit_generator.state,
    }


def _restore(env: Any, world: _World, state: kernels.RobotState, out: kernels.StepOutput, saved: Any) -> None:
    """Copy a :func:`_snapshot` back in place, after checking it belongs to an env of this shape."""
    if not isinstance(saved, dict) or saved.get("format") != _STATE_FORMAT:
        raise UserError(
            "set_state expects the dict returned by get_state() "
            f"(format {_STATE_FORMAT!r}); got {type(saved).__name__}"
            + (f" with format {saved.get('format')!r}" if isinstance(saved, dict) else "")
        )
    n = int(state.positions.shape[0])
    if saved["maze"] != world.maze.name or saved["num_envs"] != n:
        raise UserError(
            f"this state is of {saved['num_envs']} robot(s) in maze {saved['maze']!r}; "
            f"this env has {n} in {world.maze.name!r}: restore it into an env built the same way"
        )
    pairs = [
        (getattr(target, name), np.asarray(saved[group][name]), f"state[{group!r}][{name!r}]")
        for group, target in (("robots", state), ("last_step", out))
        for name in target._fields
    ]
    for have, new, what in pairs:  # check everything before changing anything
        if new.shape != have.shape:
            raise UserError(
                f"{what} has shape {new.shape}, this env's has {have.shape} "
                "(was it saved from an env with other observation settings?)"
            )
    for have, new, _ in pairs:
        np.copyto(have, new, casting="same_kind")
    if saved["np_random"] is not None:
        env.np_random.bit_generator.state = saved["np_random"]


#: The most memory the observation buffers of one env may take (they are allocated at construction).
_MAX_BUFFER_BYTES = 8 * 2**30


def _check_buffer_size(num_envs: int, dim: int) -> None:
    """Refuse an env whose two float32 observation buffers (``obs``, ``final_obs``) exceed :data:`_MAX_BUFFER_BYTES`."""
    need = 2 * 4 * num_envs * dim
    if need > _MAX_BUFFER_BYTES:
        raise UserError(
            f"{num_envs:,} robots × {dim:,}-dimensional observations need {need / 2**30:,.1f} GiB of buffers "
            f"(at most {_MAX_BUFFER_BYTES // 2**30} GiB): use fewer robots or a smaller observation"
        )


class _WorldProperties:
    """What both envs say about their world (they hold it as ``self._world``)."""

    _world: _World

    @property
    def maze(self) -> Maze:
        """The maze this env simulates."""
        return self._world.maze

    @property
    def reward_spec(self) -> RewardSpec:
        """The rewards in force."""
        return self._world.reward

    @property
    def obs_slices(self) -> dict[str, slice]:
        """Where each observation part lies in the observation vector."""
        return dict(self._world.obs_slices)


class ContinuousMaze(_WorldProperties, gym.Env):
    __doc__ = (
        """A point robot with 8 compass headings in a maze of wall segments (the paper's robot).

    Description:
        Each action turns the robot to a compass heading and drives it up to 0.5 m; a wall
        within 0.5 m in a ±18° cone refuses the move (docs/paper_setup.md §1, :func:`kernels.move`). The
        episode starts at the maze's start pose (heading north) and ends at the goal.

    Action space:
        ``Discrete(8)``: heading ``a·45°``, 0 E, 1 NE, 2 N, 3 NW, 4 W, 5 SW, 6 S, 7 SE.

    Observation space:
        ``Box(float32)``: by default the normalised activations of a grid of Gaussian place
        cells at the true position (256 on the 6 × 6 m mazes, 1024 on four rooms); or ``x, y``
        in metres, lidar ranges, or a concatenation.

    Rewards:
        Preset ``paper``: −0.5 a step, −1 a blocked move, +10 at the goal. Preset ``fairis``:
        the authors' code (no goal reward; −1 and terminal at the time limit).

    Episode end:
        ``terminated`` when the robot is within ``goal_radius`` (0.8 m) of the goal after a
        move; ``truncated`` after ``max_episode_steps`` (1000).

    Info:
        ``position`` (x, y), ``heading`` (radians), ``blocked``, ``at_goal``, ``elapsed_steps``.
    """
        + _ENV_ARGS_DOC
    )

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        maze: str | Maze = "four_rooms",
        *,
        observation: str | Sequence[str] = "place_cells",
        reward: str | RewardSpec | dict = "paper",
        max_episode_steps: int | None = 1000,
        place_cell_radius: float = 0.4,
        place_cells_per_side: int | None = None,
        lidar_rays: int = 64,
        lidar_range: float = 12.0,
        robot: RobotGeometry | None = None,
        render_mode: str | None = None,
    ) -> None:
        self._world = _World.build(
            maze,
            observation,
            reward,
            max_episode_steps,
            place_cell_radius,
            place_cells_per_side,
            lidar_rays,
            lidar_range,
            robot,
        )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise UserError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode
        self.observation_space = self._world.observation_space
        self.action_space = spaces.Discrete(_N_ACTIONS)
        self._state = self._world.new_state(1)
        self._out = self._world.new_output(1)
        self._action = np.zeros(1, dtype=np.int64)
        self._no_reset = np.zeros(1, dtype=np.bool_)
        self._do_reset = np.ones(1, dtype=np.bool_)

    @property
    def position(self) -> np.ndarray:
        """The robot's position ``(x, y)`` in metres (a copy)."""
        return self._state.positions[0].copy()

    @property
    def heading(self) -> float:
        """The robot's heading in radians."""
        return float(self._state.headings[0])

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode; ``options={"start": (x, y), "heading": radians}`` overrides the start pose."""
        super().reset(seed=_check_one_seed(seed))
        options = _check_reset_options(options, {"start", "heading"})
        start = options.get("start", self.maze.start)
        heading = options.get("heading", self.maze.start_heading)
        if options:
            start, heading = self._world.check_start(start, heading)
        self._state.start_positions[0] = start
        self._state.start_headings[0] = heading
        self._world.reset(self._state, self._do_reset, self._out)
        return self._out.obs[0].copy(), self._info()

    def step(self, action):
        self._action[0] = _validate_action(action)
        self._world.step(self._state, self._action, self._no_reset, self._out)
        out = self._out
        return (
            out.obs[0].copy(),
            float(out.rewards[0]),
            bool(out.terminated[0]),
            bool(out.truncated[0]),
            self._info(),
        )

    def _info(self) -> dict[str, Any]:
        return {
            "position": self._state.positions[0].copy(),
            "heading": float(self._state.headings[0]),
            "blocked": bool(self._out.blocked[0]),
            "at_goal": bool(self._out.at_goal[0]),
            "elapsed_steps": int(self._state.elapsed[0]),
        }

    def get_state(self) -> dict[str, Any]:
        """The robot's pose, step count and start, the last step's outputs and the env's generator, as copies.

        A plain dict of NumPy arrays, picklable; :meth:`set_state` puts it back, so a run can be
        checkpointed and resumed mid-episode (``step`` continues exactly as it would have).
        """
        return _snapshot(self, self._world, self._state, self._out)

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`get_state` returned (from an env of the same maze and observation settings)."""
        _restore(self, self._world, self._state, self._out, state)

    def lidar(self, n_rays: int | None = None) -> np.ndarray:
        """Lidar ranges from the current pose (``n_rays`` rays, default the env's)."""
        rays = np.empty(self._world.sensors.n_rays if n_rays is None else int(n_rays))
        return kernels.cast_rays(
            self._state.positions[0, 0],
            self._state.positions[0, 1],
            self._state.headings[0],
            self._world.sensors.lidar_range,
            self.maze.segments,
            rays,
        )

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from hrl_teach.envs import render

        lidar = self.lidar() if "lidar" in self._world.parts else None
        return render.render_rgb(
            self.maze, self.position, self.heading, lidar=lidar, lidar_range=self._world.sensors.lidar_range
        )


class ContinuousMazeVectorEnv(_WorldProperties, VectorEnv):
    __doc__ = (
        """``num_envs`` robots in the same maze, stepped together by one kernel call.

    A native :class:`gymnasium.vector.VectorEnv`: observations ``(num_envs, dim)`` float32,
    actions ``(num_envs,)`` integers in [0, 8). Spaces, rewards and episode ends are those of
    :class:`ContinuousMaze`. ``autoreset_mode`` is Gymnasium's ``NEXT_STEP`` by default (the
    step after an episode ends resets that robot and ignores its action); ``SAME_STEP``
    resets in the same step and puts the last observation in ``info["final_obs"]`` (with the
    mask ``info["_final_obs"]``); ``DISABLED`` leaves resets to ``reset(options={"reset_mask":
    mask})``. The mode is declared in ``metadata["autoreset_mode"]``.

    Info (arrays, one entry per robot): ``position``, ``heading``, ``blocked``, ``at_goal``,
    ``elapsed_steps``.

    Extra arguments:
        num_envs: number of robots.
        autoreset_mode: an ``AutoresetMode`` or its value string.
        copy: return copies of the observation buffer (default True); False returns the
            env's own buffer, overwritten by the next step (fastest, for training loops).
    """
        + _ENV_ARGS_DOC
    )

    def __init__(
        self,
        num_envs: int = 1,
        maze: str | Maze = "four_rooms",
        *,
        observation: str | Sequence[str] = "place_cells",
        reward: str | RewardSpec | dict = "paper",
        max_episode_steps: int | None = 1000,
        place_cell_radius: float = 0.4,
        place_cells_per_side: int | None = None,
        lidar_rays: int = 64,
        lidar_range: float = 12.0,
        robot: RobotGeometry | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        copy: bool = True,
        render_mode: str | None = None,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise UserError(f"num_envs must be a positive integer, got {num_envs!r}")
        try:
            autoreset_mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise UserError(
                f"autoreset_mode must be one of {[m.value for m in AutoresetMode]}, got {autoreset_mode!r}"
            ) from None
        if render_mode is not None and render_mode != "rgb_array":
            raise UserError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self._world = _World.build(
            maze,
            observation,
            reward,
            max_episode_steps,
            place_cell_radius,
            place_cells_per_side,
            lidar_rays,
            lidar_range,
            robot,
        )
        self.num_envs = int(num_envs)
        _check_buffer_size(self.num_envs, self._world.observation_space.shape[0])
        self.render_mode = render_mode
        self.metadata = {"autoreset_mode": autoreset_mode, "render_modes": ["rgb_array"], "render_fps": 10}
        self.single_observation_space = self._world.observation_space
        self.single_action_space = spaces.Discrete(_N_ACTIONS)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.copy = bool(copy)
        self._state = self._world.new_state(self.num_envs)
        self._out = self._world.new_output(self.num_envs)
        self._needs_reset = np.zeros(self.num_envs, dtype=np.bool_)
        self._no_reset = np.zeros(self.num_envs, dtype=np.bool_)

    @property
    def positions(self) -> np.ndarray:
        """``(num_envs, 2)`` robot positions (a copy)."""
        return self._state.positions.copy()

    def reset(self, *, seed: int | Sequence[int] | None = None, options: dict | None = None):
        """Reset robots. ``options``: ``start`` ((x, y) for all or ``(num_envs, 2)``), ``heading``
        (a number or ``(num_envs,)``), ``reset_mask`` (``(num_envs,)`` bool: reset only these)."""
        seed = self._check_seed(seed)
        if seed is not None:
            self._np_random, self._np_random_seed = gym.utils.seeding.np_random(seed)
        options = _check_reset_options(options, {"start", "heading", "reset_mask"})
        mask = np.ones(self.num_envs, dtype=np.bool_)
        if "reset_mask" in options:
            mask = np.asarray(options["reset_mask"])
            if mask.shape != (self.num_envs,) or mask.dtype != np.bool_:
                raise UserError(
                    f"reset option 'reset_mask' must be a bool array of shape ({self.num_envs},), "
                    f"got {mask.dtype} {mask.shape}"
                )
        starts = self._per_robot(options, "start", self.maze.start, (self.num_envs, 2), "(x, y)")
        headings = self._per_robot(options, "heading", self.maze.start_heading, (self.num_envs,), "a number of radians")
        if "start" in options or "heading" in options:
            for i in np.flatnonzero(mask):
                self._world.check_start(starts[i], float(headings[i]))
        self._state.start_positions[mask] = starts[mask]
        self._state.start_headings[mask] = headings[mask]
        self._world.reset(self._state, mask, self._out)
        self._needs_reset[mask] = False
        # Only the reset robots' start poses are overridden; the next episodes start at the maze start.
        self._state.start_positions[mask] = self.maze.start
        self._state.start_headings[mask] = self.maze.start_heading
        return self._obs(), self._info()

    @staticmethod
    def _per_robot(options: dict, name: str, default: Any, shape: tuple[int, ...], one: str) -> np.ndarray:
        """Reset option ``name`` broadcast to ``shape`` (one value for every robot, or one per robot)."""
        try:
            return np.broadcast_to(np.asarray(options.get(name, default), dtype=float), shape)
        except (TypeError, ValueError, OverflowError):
            raise UserError(
                f"reset option {name!r} must be {one} for every robot or an array of shape {shape}, "
                f"got {options[name]!r}"
            ) from None

    def _check_seed(self, seed: Any) -> int | None:
        """``None``, a seed ≥ 0, or one per robot (the robots share one generator: the first seeds it)."""
        if isinstance(seed, Sequence) and not isinstance(seed, str):
            if len(seed) != self.num_envs:
                raise UserError(
                    f"reset(seed=...) got a list of {len(seed)} seeds for {self.num_envs} robots; "
                    f"give one seed, or a list of exactly {self.num_envs}"
                )
            if any(s is not None for s in seed[1:]) and seed[0] is None:
                raise UserError(
                    "reset(seed=[...]): the robots share one generator, seeded by the first entry; it is None"
                )
            for s in seed:
                _check_one_seed(s)
            return seed[0] if len(seed) else None
        return _check_one_seed(seed)

    def step(self, actions):
        actions = self._validate_actions(actions)
        mode = self.metadata["autoreset_mode"]
        if mode is AutoresetMode.NEXT_STEP:
            reset_mask = self._needs_reset
        else:
            reset_mask = self._no_reset
        self._world.step(self._state, actions, reset_mask, self._out, same_step_reset=mode is AutoresetMode.SAME_STEP)
        out = self._out
        done = out.terminated | out.truncated
        info = self._info()
        if mode is AutoresetMode.NEXT_STEP:
            self._needs_reset = done
        elif mode is AutoresetMode.SAME_STEP and done.any():
            final = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(done):
                final[i] = out.final_obs[i].copy()
            info["final_obs"] = final
            info["_final_obs"] = done.copy()
        return self._obs(), out.rewards.copy(), out.terminated.copy(), out.truncated.copy(), info

    def get_state(self) -> dict[str, Any]:
        """Every robot's pose, step count and start, the last step's outputs, which robots reset next, the generator.

        A plain dict of NumPy arrays (copies), picklable; :meth:`set_state` puts it back, so a
        training run can be checkpointed and resumed to the same result.
        """
        saved = _snapshot(self, self._world, self._state, self._out)
        saved["needs_reset"] = self._needs_reset.copy()
        return saved

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`get_state` returned (from an env of the same maze, size and settings)."""
        if isinstance(state, dict) and "needs_reset" not in state:
            raise UserError("this state has no 'needs_reset': it was saved from a single ContinuousMaze env")
        _restore(self, self._world, self._state, self._out, state)
        self._needs_reset = np.array(state["needs_reset"], dtype=np.bool_)

    def _validate_actions(self, actions: Any) -> np.ndarray:
        arr = np.asarray(actions)
        if arr.shape != (self.num_envs,):
            raise UserError(f"actions must have shape ({self.num_envs},), one per robot; got shape {arr.shape}")
        if arr.dtype == np.bool_ or not np.issubdtype(arr.dtype, np.integer):
            raise UserError(f"actions must be integers in [0, {_N_ACTIONS}), got dtype {arr.dtype}")
        if arr.size and (arr.min() < 0 or arr.max() >= _N_ACTIONS):
            raise UserError(
                f"actions must be integers in [0, {_N_ACTIONS}), got values from {arr.min()} to {arr.max()}"
            )
        return arr.astype(np.int64, copy=False)

    def _obs(self) -> np.ndarray:
        return self._out.obs.copy() if self.copy else self._out.obs

    def _info(self) -> dict[str, Any]:
        return {
            "position": self._state.positions.copy(),
            "heading": self._state.headings.copy(),
            "blocked": self._out.blocked.copy(),
            "at_goal": self._out.at_goal.copy(),
            "elapsed_steps": self._state.elapsed.copy(),
        }

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from hrl_teach.envs import render

        return render.render_rgb(self.maze, self._state.positions[0], float(self._state.headings[0]))
