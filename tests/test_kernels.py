"""The numba kernels against hand-computed cases (docs/paper_setup.md §1, §3)."""

import math

import numpy as np
import pytest

from hrl_teach.envs import kernels as K
from hrl_teach.envs.mazes import ROBOT

MOTION = ROBOT.motion
BOX = np.array([[-3.0, -3.0, 3.0, -3.0], [3.0, -3.0, 3.0, 3.0], [3.0, 3.0, -3.0, 3.0], [-3.0, 3.0, -3.0, -3.0]])
E, NE, N, NW, W, SW, S, SE = range(8)


def polar(r, degrees):
    return r * math.cos(math.radians(degrees)), r * math.sin(math.radians(degrees))


def test_heading_table_is_counter_clockwise_from_east():
    for a in range(8):
        assert K.HEADING_UNIT[a] == pytest.approx(polar(1.0, 45 * a), abs=1e-15)


def test_point_segment_distance_interior_and_end():
    assert K.point_segment_distance(0.0, 1.0, -1.0, 0.0, 1.0, 0.0) == pytest.approx(1.0)
    assert K.point_segment_distance(4.0, 4.0, 0.0, 0.0, 1.0, 0.0) == pytest.approx(5.0)


def test_cone_clearance_sees_only_inside_the_cone():
    # A wall point at angle 19° and 0.45 m: outside the 18° cone, inside the 19.8° cone.
    (x1, y1), (x2, y2) = polar(0.45, 19.0), polar(0.7, 19.0)
    wall = np.array([[x1, y1, x2, y2]])
    assert K.cone_clearance(0.0, 0.0, 1.0, 0.0, math.radians(18.0), wall) == math.inf
    assert K.cone_clearance(0.0, 0.0, 1.0, 0.0, math.radians(19.8), wall) == pytest.approx(0.45)
    # Behind the robot: never in the cone.
    assert K.cone_clearance(0.0, 0.0, -1.0, 0.0, math.radians(19.8), wall) == math.inf


def test_cone_clearance_takes_nearest_point_of_the_clipped_wall():
    # A wall crossing the whole cone perpendicular to the heading at 1 m: the foot point.
    wall = np.array([[1.0, -5.0, 1.0, 5.0]])
    assert K.cone_clearance(0.0, 0.0, 1.0, 0.0, math.radians(18.0), wall) == pytest.approx(1.0)
    # A wall entering the cone only at its edge: nearest point on the cone's boundary ray.
    wall = np.array([[1.0, 1.0, 1.0, 5.0]])  # x = 1, y ≥ 1: at 45° and beyond, outside an 18° cone
    assert K.cone_clearance(0.0, 0.0, 1.0, 0.0, math.radians(18.0), wall) == math.inf
    wall = np.array([[1.0, 0.2, 1.0, 5.0]])  # enters at y = tan(18°) ≈ 0.325; nearest in-cone point is (1, 0.2)
    assert K.cone_clearance(0.0, 0.0, 1.0, 0.0, math.radians(18.0), wall) == pytest.approx(math.hypot(1.0, 0.2))


def test_blocked_just_inside_half_a_metre():
    x, y, heading, blocked = K.move(2.51, 0.0, E, BOX, MOTION)  # wall x = 3 at 0.49 m
    assert blocked and (x, y) == (2.51, 0.0) and heading == 0.0


def test_not_blocked_just_outside_half_a_metre_advances_to_stop_distance():
    x, y, _, blocked = K.move(2.49, 0.0, E, BOX, MOTION)  # D = 0.51: advance min(0.5, 0.51 − 0.4) = 0.11
    assert not blocked
    assert x == pytest.approx(2.60) and y == 0.0


def test_partial_and_full_advance():
    assert K.move(2.3, 0.0, E, BOX, MOTION)[:2] == pytest.approx((2.6, 0.0))  # D = 0.7: 0.3 m
    assert K.move(2.0, 0.0, E, BOX, MOTION)[:2] == pytest.approx((2.5, 0.0))  # D = 1.0: full 0.5 m
    assert K.move(0.0, 0.0, NE, BOX, MOTION)[:2] == pytest.approx(polar(0.5, 45.0))


def test_turning_happens_even_when_blocked():
    _, _, heading, blocked = K.move(0.0, 2.8, N, BOX, MOTION)
    assert blocked and heading == pytest.approx(math.pi / 2)


def test_stop_cone_wider_than_block_cone_shortens_the_step():
    # Wall point at 19° and 0.45 m: not blocked (outside 18°), but stops at D − 0.4 = 0.05 m.
    (x1, y1), (x2, y2) = polar(0.45, 19.0), polar(0.7, 19.0)
    walls = np.vstack([BOX, [[x1, y1, x2, y2]]])
    x, y, _, blocked = K.move(0.0, 0.0, E, walls, MOTION)
    assert not blocked
    assert (x, y) == pytest.approx((0.05, 0.0))


def test_diagonal_past_a_wall_end():
    # Vertical wall x = 0.35 ending at y = 0.25: its end is 9.5° off the NE heading, 0.43 m away → blocked.
    walls = np.vstack([BOX, [[0.35, 0.25, 0.35, -2.0]]])
    assert K.move(0.0, 0.0, NE, walls, MOTION)[3]
    # Ending at y = 0.1 with x = 0.5: the end is 33.7° off the heading → the robot passes it, full step.
    walls = np.vstack([BOX, [[0.5, 0.1, 0.5, -2.0]]])
    x, y, _, blocked = K.move(0.0, 0.0, NE, walls, MOTION)
    assert not blocked and (x, y) == pytest.approx(polar(0.5, 45.0))
    assert K.min_wall_distance(x, y, walls) > 0.1


def test_segments_touch():
    assert K.segments_touch(0, 0, 1, 1, 0, 1, 1, 0)  # an X
    assert K.segments_touch(0, 0, 1, 0, 1, 0, 1, 1)  # touching at an end
    assert K.segments_touch(0, 0, 2, 0, 1, 0, 3, 0)  # collinear overlap
    assert not K.segments_touch(0, 0, 1, 0, 0, 1, 1, 1)  # parallel
    assert not K.segments_touch(0, 0, 1, 1, 2, 0, 1.6, 0.5)  # would cross if extended


def test_lidar_ranges_in_a_box():
    out = np.empty(4)
    K.cast_rays(1.0, 0.5, 0.0, 12.0, BOX, out)  # rays E, N, W, S
    assert out == pytest.approx([2.0, 2.5, 4.0, 3.5])
    K.cast_rays(1.0, 0.5, math.pi / 2, 12.0, BOX, out)  # heading north: ray 0 is N
    assert out == pytest.approx([2.5, 4.0, 3.5, 2.0])
    K.cast_rays(1.0, 0.5, 0.0, 1.0, BOX, out)  # range caps
    assert out == pytest.approx([1.0, 1.0, 1.0, 1.0])


def test_place_cell_gain_gives_one_thousandth_at_r_plus_1cm():
    k = K.place_cell_gain(0.4)
    assert math.exp(k * 0.41**2) == pytest.approx(0.001)


FLT_MIN = float(np.finfo(np.float32).tiny)


def direct_place_cells(x, y, xs, ys, radius):
    """The formula of docs/paper_setup.md §3 in plain NumPy: a_i = exp(k|p − c_i|²), then divided by the sum."""
    cx, cy = np.meshgrid(xs, ys)  # row j = ys[j], column i = xs[i]
    k = math.log(0.001) / (radius + 0.01) ** 2
    a = np.exp(k * ((x - cx) ** 2 + (y - cy) ** 2)).ravel()
    return a / a.sum()


@pytest.mark.parametrize("n", [16, 32])
def test_place_cells_grid_matches_the_formula(n):
    xs = ys = np.linspace(-5.0, 5.0, n)
    k = K.place_cell_gain(0.4)
    rng = np.random.default_rng(0)
    for x, y in rng.uniform(-5, 5, size=(200, 2)):
        expected = direct_place_cells(x, y, xs, ys, 0.4)
        got = K.place_cells_grid(x, y, xs, ys, k, np.empty(n * n), np.empty(n), np.empty(n))
        # The grid kernel flushes per-axis factors below float32's smallest normal number to zero.
        np.testing.assert_allclose(got, expected, rtol=1e-9, atol=FLT_MIN)
        assert np.all((got > 0) | (expected < FLT_MIN))
        centres = np.column_stack([np.tile(xs, n), np.repeat(ys, n)])
        np.testing.assert_allclose(K.place_cells(x, y, centres, k, np.empty(n * n)), expected, rtol=1e-9, atol=1e-300)


def test_place_cells_peak_at_the_nearest_centre_and_sum_to_one():
    xs = ys = np.linspace(-3.0, 3.0, 16)
    out = K.place_cells_grid(1.0, -2.1, xs, ys, K.place_cell_gain(0.4), np.empty(256), np.empty(16), np.empty(16))
    j, i = divmod(int(np.argmax(out)), 16)
    assert (xs[i], ys[j]) == (xs[np.argmin(abs(xs - 1.0))], ys[np.argmin(abs(ys + 2.1))])
    assert out.sum() == pytest.approx(1.0)


def test_place_cells_grid_flushes_only_float32_subnormals():
    xs = ys = np.linspace(-5.0, 5.0, 32)
    got = K.place_cells_grid(-4.9, 4.9, xs, ys, K.place_cell_gain(0.4), np.empty(1024), np.empty(32), np.empty(32))
    expected = direct_place_cells(-4.9, 4.9, xs, ys, 0.4)
    flushed = got == 0.0
    assert flushed.sum() > 500  # far corners of a 10 m arena: most cells
    assert np.all(expected[flushed] < FLT_MIN)
    np.testing.assert_allclose(got[~flushed], expected[~flushed], rtol=1e-9)


def test_place_cells_do_not_underflow_far_from_every_centre():
    xs = ys = np.linspace(-3.0, 3.0, 4)  # 2 m spacing with a 5 cm radius: exp(k d²) underflows
    out = K.place_cells_grid(0.0, 0.0, xs, ys, K.place_cell_gain(0.05), np.empty(16), np.empty(4), np.empty(4))
    assert np.all(np.isfinite(out)) and out.sum() == pytest.approx(1.0)
