"""Environments: the continuous-maze robot, its mazes, and the gridworlds (docs/paper_setup.md §1–4)."""

from hrl_teach.envs.continuous import OBSERVATION_PARTS, ContinuousMaze, ContinuousMazeVectorEnv
from hrl_teach.envs.grid import GRID_MAZE_NAMES, GridMaze
from hrl_teach.envs.mazes import MAZE_NAMES, ROBOT, Maze, MazeError, RobotGeometry, get_maze, load_maze, save_maze
from hrl_teach.envs.registration import register_envs
from hrl_teach.envs.rewards import REWARD_PRESETS, RewardSpec

ENV_IDS = register_envs()

__all__ = [
    "ENV_IDS",
    "GRID_MAZE_NAMES",
    "MAZE_NAMES",
    "OBSERVATION_PARTS",
    "REWARD_PRESETS",
    "ROBOT",
    "ContinuousMaze",
    "ContinuousMazeVectorEnv",
    "GridMaze",
    "Maze",
    "MazeError",
    "RewardSpec",
    "RobotGeometry",
    "get_maze",
    "load_maze",
    "save_maze",
]
