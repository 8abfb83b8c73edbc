"""The exercises of notebook 05 (the robot and its maze): each check accepts the reference and correct solutions
written differently, names each known mistake with its own message, and the references are what the env computes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from homework_helpers import assert_registered, case_tags, cases_twice

from hrl_teach import homework as hw
from hrl_teach.envs import ROBOT, ContinuousMaze, RobotGeometry, get_maze, kernels
from hrl_teach.envs.mazes import MAZE_NAMES
from hrl_teach.homework.exercises import robot as ex

NAMES = ["robot_move", "place_cell_activations", "lidar_ranges"]


def test_registered_with_checkers_and_the_notebook():
    assert_registered(NAMES, ex, "notebooks/05_the_robot_and_its_maze.ipynb")


def test_the_diagnostics_asked_for_are_there():
    names = {n: {d.name for d in hw.get_exercise(n).diagnostics} for n in NAMES}
    assert {"compass_bearing", "never_blocked", "no_early_stop", "no_clamp_at_zero", "one_cone", "paper_numbers"} <= (
        names["robot_move"]
    )
    assert {"not_normalised", "no_plus_0_01", "sigma_is_radius", "y_fastest"} <= names["place_cell_activations"]
    assert {"clockwise", "ignored_heading", "not_capped", "walls_behind", "walls_as_lines"} <= names["lidar_ranges"]


@pytest.mark.parametrize("name", NAMES)
def test_cases_are_deterministic_and_include_the_edge_cases(name):
    assert 6 <= len(cases_twice(name)) <= 20
    tags = case_tags(name)
    wanted = {
        "robot_move": {"blocked", "exactly block_distance", "advance 0", "stops early", "diagonal", "step 0.4"},
        "place_cell_activations": {"on a centre", "tie", "non-square", "narrow", "wide"},
        "lidar_ranges": {"one ray", "capped", "nothing to see", "parallel"},
    }[name]
    assert wanted <= tags, (name, tags)


def test_move_cases_start_on_free_points():
    exercise = hw.get_exercise("robot_move")
    for case in exercise.make_cases(np.random.default_rng(exercise.seed)):
        x, y = case.kwargs["position"]
        assert kernels.min_wall_distance(x, y, case.kwargs["walls"]) > 0.05, case.label


def test_the_move_cases_cover_every_branch_of_the_rule():
    """Blocked, a full step, an early stop and a zero advance all occur (else a variant could hide)."""
    exercise = hw.get_exercise("robot_move")
    seen = set()
    for case in exercise.make_cases(np.random.default_rng(exercise.seed)):
        new, _, blocked = ex.robot_move(*case.args())
        advance = float(np.hypot(*(new - case.kwargs["position"])))
        step = case.kwargs["motion"].step_length
        seen.add(
            "blocked" if blocked else "full" if math.isclose(advance, step) else "zero" if advance == 0 else "short"
        )
    assert seen == {"blocked", "full", "short", "zero"}


# =========================================================================== the references, by hand
def test_robot_move_by_hand():
    box = get_maze("one_room_large_obstacle").segments
    new, heading, blocked = ex.robot_move(np.array([-2.5, -2.5]), 2, box, ROBOT.motion)  # north, free
    np.testing.assert_allclose(new, [-2.5, -2.0])
    assert heading == pytest.approx(math.pi / 2) and blocked is False
    new, heading, blocked = ex.robot_move(np.array([-2.5, -2.5]), 6, box, ROBOT.motion)  # south, wall at 0.5 m
    np.testing.assert_allclose(new, [-2.5, -2.6])  # not blocked (0.5 is not < 0.5): creeps 0.5 − 0.4 = 0.1 m
    assert blocked is False
    new, heading, blocked = ex.robot_move(np.array([-2.5, -2.6]), 6, box, ROBOT.motion)  # now 0.4 m: blocked
    np.testing.assert_array_equal(new, [-2.5, -2.6])
    assert heading == pytest.approx(3 * math.pi / 2) and blocked is True
    webots = RobotGeometry(step_length=0.4).motion
    new, _, _ = ex.robot_move(np.array([0.0, 0.0]), 1, np.zeros((0, 4)), webots)
    np.testing.assert_allclose(new, [0.4 / math.sqrt(2)] * 2)


def test_place_cells_by_hand():
    xs = ys = np.array([-1.0, 1.0])
    k = math.log(0.001) / 1.01**2
    a = ex.place_cell_activations(np.array([-1.0, 1.0]), xs, ys, 1.0)  # on the centre (xs[0], ys[1]): cell 2
    raw = np.exp(k * np.array([4.0, 8.0, 0.0, 4.0]))  # squared distances to cells 0 (−1,−1), 1 (1,−1), 2, 3
    np.testing.assert_allclose(a, raw / raw.sum())
    assert a.argmax() == 2 and a.sum() == pytest.approx(1.0)
    assert kernels.place_cell_gain(1.0) == pytest.approx(k)
    assert math.exp(kernels.place_cell_gain(0.4) * 0.41**2) == pytest.approx(0.001)  # 0.001 at r + 0.01


def test_lidar_by_hand():
    square = np.array([[-1, -1, 1, -1], [1, -1, 1, 1], [1, 1, -1, 1], [-1, 1, -1, -1]], dtype=float)
    ranges = ex.lidar_ranges(np.array([0.5, 0.0]), math.pi / 2, square, 4, 12.0)
    np.testing.assert_allclose(ranges, [1.0, 1.5, 1.0, 0.5])  # N (ahead), W, S, E: counter-clockwise
    np.testing.assert_allclose(ex.lidar_ranges(np.array([0.5, 0.0]), 0.0, square, 1, 0.3), [0.3])  # capped


# =========================================================================== the references are the env
@pytest.mark.parametrize("maze", MAZE_NAMES)
def test_robot_move_replays_the_env(maze):
    env = ContinuousMaze(maze, max_episode_steps=None)
    env.reset(seed=0)
    rng = np.random.default_rng(3)
    walls = env.maze.segments
    position, n_blocked = env.position, 0
    for _ in range(300):
        action = int(rng.integers(8))
        new, heading, blocked = ex.robot_move(position, action, walls, ROBOT.motion)
        _, reward, terminated, _, info = env.step(action)
        np.testing.assert_array_equal(new, info["position"])
        assert heading == info["heading"] and blocked == info["blocked"]
        assert reward == (10.0 if terminated else -1.0 if blocked else -0.5)
        n_blocked += blocked
        position = new
        if terminated:
            env.reset()
            position = env.position
    assert n_blocked > 0  # the walk hit walls, so the blocking rule was compared too


@pytest.mark.parametrize("maze", MAZE_NAMES)
def test_place_cells_are_the_observation(maze):
    env = ContinuousMaze(maze, observation="place_cells", place_cell_radius=0.4)
    obs, info = env.reset(seed=0)
    xs, ys = env.maze.place_cell_axes
    rng = np.random.default_rng(1)
    for _ in range(60):
        expected = ex.place_cell_activations(info["position"], xs, ys, 0.4)
        assert expected.shape == obs.shape == (env.maze.place_cells_per_side**2,)
        np.testing.assert_array_equal(obs, expected.astype(np.float32))
        obs, _, terminated, _, info = env.step(int(rng.integers(8)))
        if terminated:
            obs, info = env.reset()


def test_place_cells_agree_with_the_direct_formula():
    """The grid kernel (the reference) and kernels.place_cells on the same centres, in the observation's order."""
    xs, ys = np.linspace(-3, 3, 16), np.linspace(-3, 3, 16)
    cx, cy = np.meshgrid(xs, ys)
    centres = np.column_stack([cx.ravel(), cy.ravel()])
    k = kernels.place_cell_gain(0.4)
    for p in np.random.default_rng(2).uniform(-3, 3, size=(20, 2)):
        direct = kernels.place_cells(p[0], p[1], centres, k, np.empty(256))
        np.testing.assert_allclose(ex.place_cell_activations(p, xs, ys, 0.4), direct, rtol=1e-9, atol=1e-30)


@pytest.mark.parametrize("maze", MAZE_NAMES)
def test_lidar_is_the_observation(maze):
    env = ContinuousMaze(maze, observation="place_cells+lidar", lidar_rays=32, lidar_range=12.0)
    obs, info = env.reset(seed=0)
    part = env.obs_slices["lidar"]
    rng = np.random.default_rng(4)
    for _ in range(60):
        expected = ex.lidar_ranges(info["position"], info["heading"], env.maze.segments, 32, 12.0)
        np.testing.assert_array_equal(obs[part], expected.astype(np.float32))
        np.testing.assert_array_equal(env.lidar(), expected)
        obs, _, terminated, _, info = env.step(int(rng.integers(8)))
        if terminated:
            obs, info = env.reset()


# =========================================================================== as students write them
def robot_move_plain(position, action, walls, motion):
    theta = action * math.pi / 4
    hx, hy = math.cos(theta), math.sin(theta)
    x, y = position
    if kernels.cone_clearance(x, y, hx, hy, motion.block_half_angle, walls) < motion.block_distance:
        return np.array([x, y]), theta, True
    d = kernels.cone_clearance(x, y, hx, hy, motion.stop_half_angle, walls)
    s = max(0.0, min(motion.step_length, d - motion.stop_distance))
    return np.array([x + s * hx, y + s * hy]), theta, False


def place_cell_activations_numpy(position, xs, ys, radius):
    gx, gy = np.meshgrid(xs, ys)
    d2 = (gx - position[0]) ** 2 + (gy - position[1]) ** 2
    a = np.exp(np.log(0.001) / (radius + 0.01) ** 2 * d2)
    return (a / a.sum()).ravel()


def place_cell_activations_loops(position, xs, ys, radius):
    k = math.log(0.001) / (radius + 0.01) ** 2
    out = []
    for y in ys:
        for x in xs:
            out.append(math.exp(k * ((position[0] - x) ** 2 + (position[1] - y) ** 2)))
    return np.array(out) / sum(out)


def lidar_ranges_numpy(position, heading, walls, n_rays, max_range):
    angles = heading + 2 * np.pi * np.arange(n_rays) / n_rays
    d = np.column_stack([np.cos(angles), np.sin(angles)])[:, None, :]  # (n, 1, 2)
    a = walls[None, :, :2] - position  # (1, W, 2)
    e = walls[None, :, 2:] - walls[None, :, :2]
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = d[..., 0] * e[..., 1] - d[..., 1] * e[..., 0]
        t = (a[..., 0] * e[..., 1] - a[..., 1] * e[..., 0]) / denom
        u = (a[..., 0] * d[..., 1] - a[..., 1] * d[..., 0]) / denom
    hit = (denom != 0) & (t >= 0) & (u >= -1e-12) & (u <= 1 + 1e-12)
    return np.minimum(np.where(hit, t, np.inf).min(axis=1), max_range)


def test_correct_solutions_written_differently_pass():
    assert hw.check(robot_move_plain, "robot_move").passed
    assert hw.check(place_cell_activations_numpy, "place_cell_activations").passed
    assert hw.check(place_cell_activations_loops, "place_cell_activations").passed
    assert hw.check(lidar_ranges_numpy, "lidar_ranges").passed


def test_meshgrid_ij_is_y_fastest():
    def place_cell_activations(position, xs, ys, radius):
        gx, gy = np.meshgrid(xs, ys, indexing="ij")  # x as the row: the layout is transposed
        a = np.exp(kernels.place_cell_gain(radius) * ((gx - position[0]) ** 2 + (gy - position[1]) ** 2))
        return (a / a.sum()).ravel()

    result = hw.check(place_cell_activations)
    assert result.diagnostic == "y_fastest" and result.message.startswith("Laid the cells out y fastest.")


def test_a_robot_that_blocks_at_or_below_half_a_metre():
    def robot_move(position, action, walls, motion):
        new, theta, _ = robot_move_plain(position, action, walls, motion)
        hx, hy = math.cos(theta), math.sin(theta)
        if kernels.cone_clearance(*position, hx, hy, motion.block_half_angle, walls) <= motion.block_distance:
            return np.array(position, dtype=float), theta, True
        return new, theta, False

    result = hw.check(robot_move)
    assert result.diagnostic == "blocked_at_block_distance"


def test_lidar_with_linspace():
    def lidar_ranges(position, heading, walls, n_rays, max_range):
        angles = np.linspace(heading, heading + 2 * np.pi, n_rays)
        return np.array([lidar_ranges_numpy(position, a, walls, 1, max_range)[0] for a in angles])

    result = hw.check(lidar_ranges)
    assert result.diagnostic == "linspace_to_2pi"


def test_lidar_in_python_floats_divides_by_zero_on_the_parallel_case():
    def lidar_ranges(position, heading, walls, n_rays, max_range):
        out = np.empty(n_rays)
        for i in range(n_rays):
            dx, dy = math.cos(heading + 2 * math.pi * i / n_rays), math.sin(heading + 2 * math.pi * i / n_rays)
            best = max_range
            for x1, y1, x2, y2 in walls.tolist():  # Python floats: 1/0 raises
                ax, ay, ex_, ey = x1 - position[0], y1 - position[1], x2 - x1, y2 - y1
                denom = dx * ey - dy * ex_
                t = float(ax * ey - ay * ex_) / denom
                u = float(ax * dy - ay * dx) / denom
                if t >= 0 and 0 <= u <= 1:
                    best = min(best, t)
            out[i] = best
        return out

    result = hw.check(lidar_ranges)
    assert result.status == "error" and "ZeroDivisionError" in result.message
    assert "parallel" in result.details["case"]
