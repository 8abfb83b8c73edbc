"""Mazes: the paper's three as specified, JSON round trips, and every kind of bad maze refused."""

import json
import math

import numpy as np
import pytest

from hrl_teach.envs.mazes import MAZE_NAMES, Maze, MazeError, get_maze, load_maze, resolve_maze, save_maze


def simple(**overrides):
    fields = dict(name="t", walls=[], start=(-2.5, -2.5), goal=(2.5, 2.5))
    fields.update(overrides)
    return Maze(**fields)


def test_paper_mazes_as_in_the_spec():
    assert MAZE_NAMES == ("one_room_small_obstacles", "one_room_large_obstacle", "four_rooms")
    small = get_maze("one_room_small_obstacles")
    assert small.walls.shape == (10, 4) and small.arena == (-3.0, 3.0, -3.0, 3.0)
    np.testing.assert_allclose(
        np.hypot(small.walls[:, 2] - small.walls[:, 0], small.walls[:, 3] - small.walls[:, 1]), 0.5
    )
    large = get_maze("one_room_large_obstacle")
    assert large.walls.tolist() == [[2.0, -2.0, -2.0, 2.0]]
    rooms = get_maze("four_rooms")
    assert rooms.arena == (-5.0, 5.0, -5.0, 5.0) and rooms.walls.shape == (6, 4)
    assert rooms.start == (-4.0, -4.0) and rooms.goal == (4.0, 4.0) and rooms.place_cells_per_side == 32
    for maze in (small, large, rooms):
        assert maze.goal_radius == 0.8 and maze.start_heading == pytest.approx(math.pi / 2)
        assert maze.segments.shape == (maze.walls.shape[0] + 4, 4)
    assert small.start == large.start == (-2.5, -2.5) and small.goal == large.goal == (2.5, 2.5)


def test_four_rooms_doorways_are_one_metre_gaps():
    rooms = get_maze("four_rooms")
    for door in [(-2.5, 0.0), (2.5, 0.0), (0.0, -2.5), (0.0, 2.5)]:
        assert rooms.clearance(*door) == pytest.approx(0.5)


def test_paper_mazes_are_reachable():
    for name in MAZE_NAMES:
        assert get_maze(name).goal_is_reachable()


def test_get_maze_unknown_name_lists_the_names():
    with pytest.raises(MazeError, match="unknown maze 'five_rooms'.*four_rooms"):
        get_maze("five_rooms")


def test_json_round_trip(tmp_path):
    for name in MAZE_NAMES:
        maze = get_maze(name)
        path = save_maze(maze, tmp_path / f"{name}.json")
        assert load_maze(path) == maze
    data = json.loads((tmp_path / "four_rooms.json").read_text())
    assert data["arena"] == [-5.0, 5.0, -5.0, 5.0] and len(data["walls"]) == 6


def test_walls_are_read_only_so_a_maze_cannot_be_changed_under_an_env():
    maze = get_maze("four_rooms")
    with pytest.raises(ValueError):
        maze.walls[0, 0] = 1.0
    with pytest.raises(ValueError):
        maze.segments[0, 0] = 1.0


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (dict(walls=[[0, 0, 4, 0]]), r"walls\[0\].*outside the arena"),
        (dict(walls=[[1, 1, 1, 1]]), r"walls\[0\].*zero length"),
        (dict(walls=[[0, 0, float("nan"), 1]]), r"walls\[0\].*NaN"),
        (dict(walls=[[0, 0, 1]]), r"shape \(W, 4\)"),
        (dict(walls="abc"), "walls must be"),
        (dict(start=(-2.5, -2.5), walls=[[-2.5, -3, -2.5, 0]]), "start .* lies on a wall"),
        (dict(goal=(2.5, 2.5), walls=[[2.0, 2.5, 2.8, 2.5]]), "goal .* lies on a wall"),
        (dict(goal=(4.0, 0.0)), "goal .* outside the arena"),
        (dict(start=(1.0,)), "start must be a pair"),
        (dict(start="here"), "start must be a pair"),
        (dict(goal=(2.0, float("inf"))), "goal must be finite"),
        (dict(goal_radius=0.0), "goal_radius must be positive"),
        (dict(goal_radius="big"), "goal_radius must be a number"),
        (dict(arena=(3, -3, -3, 3)), "x_min < x_max"),
        (dict(arena=(1, 2)), "arena must be four"),
        (dict(name=""), "name must be"),
        (dict(name="../../elsewhere"), "name must be 1 to 64 letters, digits, '_', '-' or '.' .it names files"),
        (dict(name="x" * 65), "name must be 1 to 64 letters"),
        (dict(place_cells_per_side=1.5), "place_cells_per_side"),
        (dict(goal=(-2.0, -2.0)), "already within goal_radius"),
    ],
)
def test_bad_mazes_are_refused_with_the_field_named(overrides, message):
    with pytest.raises(MazeError, match=message):
        simple(**overrides)


def test_an_enclosed_goal_is_unreachable():
    box = [[1.5, 1.5, 2.9, 1.5], [2.9, 1.5, 2.9, 2.9], [2.9, 2.9, 1.5, 2.9], [1.5, 2.9, 1.5, 1.5]]
    with pytest.raises(MazeError, match="cannot be reached"):
        simple(walls=box, goal=(2.2, 2.2), goal_radius=0.3)


def test_a_wall_across_the_room_is_unreachable_but_a_gap_in_it_is_not():
    # A wall across the room at x = 0, with a gap of `gap` metres above y = 0.
    def with_gap(gap):
        return simple(walls=[[0, -3, 0, 0.0], [0, gap, 0, 3]])

    with pytest.raises(MazeError, match="cannot be reached"):
        with_gap(0.0)
    assert with_gap(1.0).goal_is_reachable()
    # The robot is a point for motion (docs/paper_setup.md §1): a well-aligned 0.4 m gap lets it through.
    assert with_gap(0.4).goal_is_reachable()


def test_from_dict_refuses_unknown_and_missing_fields():
    with pytest.raises(MazeError, match="unknown maze field.*'colour'"):
        Maze.from_dict({"walls": [], "start": [0, 0], "goal": [1, 1], "colour": "red"})
    with pytest.raises(MazeError, match="missing required field.*goal"):
        Maze.from_dict({"walls": [], "start": [0, 0]})
    with pytest.raises(MazeError, match="JSON object"):
        Maze.from_dict([1, 2])


def test_load_maze_errors(tmp_path):
    with pytest.raises(MazeError, match="does not exist"):
        load_maze(tmp_path / "nope.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(MazeError, match="not valid JSON"):
        load_maze(bad)


def test_shortest_path_in_an_empty_room_by_hand():
    # From (−2.5, −2.5) east to (2.5, −2.5): 8 steps leave 1.0 m, the 9th lands 0.5 m < 0.8 m from the goal.
    actions, positions = simple(goal=(2.5, -2.5)).shortest_path()
    assert len(actions) == 9 and positions.shape == (10, 2)
    assert positions[-1] == pytest.approx((2.0, -2.5))
    # Diagonally across: 7.07 m, the goal radius reached after ⌈(7.07 − 0.8)/0.5⌉ = 13 steps.
    assert len(simple().shortest_path()[0]) == 13


def test_shortest_path_replays_exactly_in_the_env():
    from hrl_teach.envs.continuous import ContinuousMaze

    for name in MAZE_NAMES:
        actions, positions = get_maze(name).shortest_path()
        env = ContinuousMaze(name)
        env.reset()
        for t, a in enumerate(actions, start=1):
            _, _, terminated, _, info = env.step(a)
            np.testing.assert_array_equal(info["position"], positions[t])
            assert terminated == (t == len(actions))


def test_shortest_path_of_an_unreachable_goal_is_an_error():
    maze = simple(walls=[[0, -3, 0, 3]], check_reachable=False)
    with pytest.raises(MazeError, match="cannot be reached"):
        maze.shortest_path()


# ---------------------------------------------------------------------------- files a newcomer might give
def write_maze(tmp_path, **overrides):
    data = {"walls": [], "start": [-2.5, -2.5], "goal": [2.5, 2.5], **overrides}
    path = tmp_path / "m.json"
    path.write_text(json.dumps(data))
    return path


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (dict(goal_radius=int("9" * 401)), "goal_radius must be a finite number, got a 401-digit number"),
        (dict(start_heading=-int("9" * 401)), "start_heading must be a finite number, got a 401-digit number"),
        (dict(start=[int("9" * 401), 0]), "start must be a pair of numbers"),
        (dict(walls=[[0, 0, int("9" * 401), 0]]), "walls must be a list of .x1, y1, x2, y2. rows of numbers"),
        (dict(arena=[-(10**401), 3, -3, 3]), "arena must be four finite numbers"),
        (dict(arena=[-1e6, 1e6, -1e6, 1e6]), r"the arena is 2,000,000 × 2,000,000 m; its sides must be at most 40 m"),
        (dict(place_cells_per_side=int("9" * 401)), "place_cells_per_side a 401-digit number means about 10.801 place"),
        (dict(place_cells_per_side=100_000), r"10,000,000,000 place cells, 37.3 GiB .* at most 256 a side"),
        (dict(description=["a", "list"]), "description must be a string"),
        (dict(walls=[[0, 0, 0.1, 0]] * 1001), "the maze has 1,001 walls; at most 1,000 .every move checks every wall."),
    ],
)
def test_out_of_range_numbers_in_a_file_are_maze_errors(tmp_path, overrides, message):
    with pytest.raises(MazeError, match=message) as error:
        load_maze(write_maze(tmp_path, **overrides))
    assert "\n" not in str(error.value) and len(str(error.value)) < 300


def test_the_largest_allowed_mazes_are_accepted():
    assert simple(arena=(-20, 20, -20, 20), check_reachable=False).size == (40.0, 40.0)
    with pytest.raises(MazeError, match=r"the arena is 40.2 × 6 m; its sides must be at most 40 m"):
        simple(arena=(-20.2, 20, -3, 3), check_reachable=False)
    assert simple(place_cells_per_side=256).place_cells_per_side == 256
    with pytest.raises(MazeError, match="place_cells_per_side 257 means 66,049 place cells"):
        simple(place_cells_per_side=257)


def test_files_that_are_not_mazes_are_named_with_the_fix(tmp_path):
    binary = tmp_path / "binary.json"
    binary.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(MazeError, match=r"'.*binary.json' is not a text file \(byte 128 is not UTF-8\)"):
        load_maze(binary)
    nested = tmp_path / "nested.json"
    nested.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(MazeError, match="nested too deeply to be a maze"):
        load_maze(nested)
    folder = tmp_path / "folder.json"
    folder.mkdir()
    with pytest.raises(MazeError, match="is a folder; give the path of a .json maze file"):
        load_maze(folder)
    huge_digits = tmp_path / "digits.json"
    huge_digits.write_text('{"walls": [], "start": [0, 0], "goal": [' + "1" * 5000 + ", 0]}")
    with pytest.raises(MazeError, match="holds a number JSON cannot read"):
        load_maze(huge_digits)
    big = tmp_path / "big.json"
    with big.open("wb") as f:
        f.truncate(11 * 2**20)
    with pytest.raises(MazeError, match=r"is 11 MiB; a maze file is at most 10 MiB"):
        load_maze(big)
    not_a_dict = tmp_path / "list.json"
    not_a_dict.write_text("[1, 2]")
    with pytest.raises(MazeError, match="must be a JSON object"):
        load_maze(not_a_dict)


def test_resolve_maze_takes_a_name_a_json_path_or_a_maze(tmp_path):
    path = save_maze(get_maze("four_rooms"), tmp_path / "rooms.json")
    assert resolve_maze(str(path)) == resolve_maze(path) == resolve_maze("four_rooms") == get_maze("four_rooms")
    maze = simple()
    assert resolve_maze(maze) is maze


def test_a_json_maze_works_in_the_gridworld_too(tmp_path):
    from hrl_teach.envs.grid import GridMaze

    path = save_maze(get_maze("one_room_large_obstacle"), tmp_path / "large.json")
    by_name, by_path = GridMaze.from_maze("one_room_large_obstacle"), GridMaze.from_maze(path)
    assert by_path.n_states == by_name.n_states and (by_path.move_to == by_name.move_to).all()
    with pytest.raises(MazeError, match="does not exist"):
        GridMaze.from_maze(tmp_path / "missing.json")
    with pytest.raises(MazeError, match="unknown maze 'five_rooms'; choose one of"):
        GridMaze.from_maze("five_rooms")
