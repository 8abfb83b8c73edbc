"""Property-based tests: whatever the maze and the actions, the robot never touches or crosses a wall."""

import json
import math

import numpy as np
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

from hrl_teach.envs import kernels as K
from hrl_teach.envs.continuous import ContinuousMaze, ContinuousMazeVectorEnv
from hrl_teach.envs.mazes import ROBOT, Maze, MazeError, load_maze
from hrl_teach.errors import UserError

HALF = 3.0
BORDER = np.array(
    [[-HALF, -HALF, HALF, -HALF], [HALF, -HALF, HALF, HALF], [HALF, HALF, -HALF, HALF], [-HALF, HALF, -HALF, -HALF]]
)

coordinate = st.floats(min_value=-HALF, max_value=HALF, allow_nan=False, allow_infinity=False)
point = st.tuples(coordinate, coordinate)


@st.composite
def wall(draw):
    (x1, y1), (x2, y2) = draw(point), draw(point)
    assume(math.hypot(x2 - x1, y2 - y1) > 1e-3)
    return (x1, y1, x2, y2)


walls_strategy = st.lists(wall(), min_size=0, max_size=8)
actions_strategy = st.lists(st.integers(min_value=0, max_value=7), min_size=1, max_size=80)


def check_move(x0, y0, x1, y1, segments):
    assert -HALF < x1 < HALF and -HALF < y1 < HALF, f"left the arena: {(x1, y1)}"
    assert K.min_wall_distance(x1, y1, segments) > 0.0, f"touching a wall at {(x1, y1)}"
    if (x0, y0) != (x1, y1):
        for w in segments:
            assert not K.segments_touch(x0, y0, x1, y1, *w), f"crossed wall {w} going {(x0, y0)} -> {(x1, y1)}"


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(walls=walls_strategy, start=point, actions=actions_strategy, step_length=st.sampled_from([0.5, 0.42, 1.5]))
def test_move_never_crosses_or_touches_a_wall(walls, start, actions, step_length):
    segments = np.vstack([np.array(walls).reshape(-1, 4), BORDER])
    x, y = start
    assume(-HALF < x < HALF and -HALF < y < HALF and K.min_wall_distance(x, y, segments) > 1e-9)
    motion = ROBOT.motion._replace(step_length=step_length)
    for a in actions:
        nx, ny, heading, blocked = K.move(x, y, a, segments, motion)
        assert heading == a * math.pi / 4
        if blocked:
            assert (nx, ny) == (x, y)
        else:
            assert math.hypot(nx - x, ny - y) <= step_length + 1e-12
        check_move(x, y, nx, ny, segments)
        x, y = nx, ny


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])
@given(walls=st.lists(wall(), min_size=1, max_size=5), actions=actions_strategy)
def test_env_on_random_valid_mazes_keeps_the_robot_in_free_space(walls, actions):
    try:
        maze = Maze(name="random", walls=walls, start=(-2.5, -2.5), goal=(2.5, 2.5))
    except MazeError:
        assume(False)
    env = ContinuousMaze(maze, observation="xy")
    obs, info = env.reset()
    for a in actions:
        before = info["position"]
        obs, _, terminated, truncated, info = env.step(a)
        np.testing.assert_array_equal(obs, info["position"].astype(np.float32))
        check_move(*before, *info["position"], maze.segments)
        if terminated or truncated:
            break


# ---------------------------------------------------------------------------- whatever a maze file holds
json_scalar = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(),
    st.integers(min_value=10**300, max_value=10**400),
    st.floats(),  # NaN and ±inf included, as Python's json reads them
    st.floats(min_value=-6, max_value=6),
    st.text(max_size=4),
)
json_value = st.recursive(
    json_scalar, lambda inner: st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=4), inner, max_size=3)
)
small = st.floats(min_value=-4, max_value=4, allow_nan=False)
inside = st.lists(st.floats(min_value=-2.9, max_value=2.9), min_size=2, max_size=2)


def mostly(plausible):
    """Two draws in three from ``plausible``, else any JSON value: most files are nearly right."""
    return st.one_of(plausible, plausible, json_value)


maze_fields = st.fixed_dictionaries(
    {
        "walls": mostly(st.lists(st.lists(st.floats(min_value=-3, max_value=3), min_size=4, max_size=4), max_size=2)),
        "start": mostly(inside),
        "goal": mostly(inside),
    },
    optional={
        "name": mostly(st.from_regex(r"[a-z_]{1,8}", fullmatch=True)),
        "arena": mostly(st.sampled_from([[-3, 3, -3, 3], [-4.0, 4.0, -3.5, 3.5], [-3, 3, 3, -3], [-1e6, 1e6, -1, 1]])),
        "goal_radius": mostly(st.floats(min_value=0.1, max_value=1.5)),
        "start_heading": mostly(small),
        "place_cells_per_side": mostly(st.integers(-3, 300)),
        "description": mostly(st.text(max_size=8)),
    },
)


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.one_of(maze_fields, maze_fields, json_value))
def test_any_maze_file_content_loads_or_is_a_maze_error(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("maze") / "m.json"
    path.write_text(json.dumps(data))
    try:
        maze = load_maze(path)
    except MazeError as error:
        event(f"refused: {str(error).split(' ')[0]}")
        assert "\n" not in str(error) and len(str(error)) < 400
    else:
        event("loaded")
        assert maze.is_free(*maze.start) and maze.goal_is_reachable()


env_arguments = st.fixed_dictionaries(
    {},
    optional={
        "observation": st.one_of(st.sampled_from(["place_cells", "xy+lidar", "lidar", "xy+xy", ""]), json_value),
        "reward": st.one_of(st.sampled_from(["paper", "fairis"]), json_value),
        "max_episode_steps": st.one_of(st.integers(-2, 2000), json_value),
        "place_cell_radius": st.one_of(st.floats(), json_value),
        "place_cells_per_side": st.one_of(st.integers(-2, 300), json_value),
        "lidar_rays": st.one_of(st.integers(-2, 200), json_value),
        "lidar_range": st.one_of(st.floats(), json_value),
        "render_mode": st.one_of(st.none(), st.just("rgb_array"), json_value),
    },
)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(kwargs=env_arguments, num_envs=st.one_of(st.integers(-1, 3), json_value), vector=st.booleans())
def test_any_env_arguments_build_an_env_or_are_a_user_error(kwargs, num_envs, vector):
    try:
        if vector:
            env = ContinuousMazeVectorEnv(num_envs, "one_room_small_obstacles", **kwargs)
        else:
            env = ContinuousMaze("one_room_small_obstacles", **kwargs)
    except UserError as error:
        event("refused")
        assert "\n" not in str(error)
    else:
        event("built")
        obs, _ = env.reset(seed=0)
        assert obs in env.observation_space
