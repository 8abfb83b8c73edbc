"""ContinuousMaze and its native vector env: the Gymnasium contract, rewards, sensors, errors."""

import math
import os
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import hrl_teach
from hrl_teach.envs import kernels
from hrl_teach.envs.continuous import ContinuousMaze, ContinuousMazeVectorEnv, parse_observation
from hrl_teach.envs.mazes import get_maze, save_maze
from hrl_teach.envs.rewards import RewardSpec
from hrl_teach.errors import UserError

E, NE, N, NW, W, SW, S, SE = range(8)


def direct_place_cells(x, y, maze, radius=0.4):
    xs, ys = maze.place_cell_axes
    cx, cy = np.meshgrid(xs, ys)
    k = math.log(0.001) / (radius + 0.01) ** 2
    a = np.exp(k * ((x - cx) ** 2 + (y - cy) ** 2)).ravel()
    return a / a.sum()


# ---------------------------------------------------------------------------- the Gymnasium contract
@pytest.mark.parametrize("env_id", [i for i in hrl_teach.ENV_IDS if "Grid" not in i and "Classic" not in i])
def test_check_env_passes_on_every_registered_continuous_env(env_id):
    check_env(gym.make(env_id, render_mode="rgb_array").unwrapped, skip_render_check=False)


@pytest.mark.parametrize("observation", ["xy", "lidar", "place_cells+xy+lidar"])
def test_check_env_passes_for_other_observations(observation):
    check_env(ContinuousMaze("one_room_small_obstacles", observation=observation))


def test_registration_is_idempotent():
    before = len(gym.registry)
    hrl_teach.envs.register_envs()
    hrl_teach.envs.register_envs()
    assert len(gym.registry) == before


def test_make_vec_builds_the_native_vector_env():
    envs = gym.make_vec("hrl_teach/FourRooms-v0", num_envs=3)
    assert isinstance(envs, ContinuousMazeVectorEnv)
    assert envs.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    obs, info = envs.reset(seed=0)
    assert obs.shape == (3, 1024) and obs.dtype == np.float32
    assert envs.observation_space.contains(obs)
    obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
    assert reward.shape == terminated.shape == truncated.shape == (3,)
    assert info["position"].shape == (3, 2)


def test_make_vec_sync_mode_agrees_with_native():
    native = gym.make_vec("hrl_teach/OneRoomLargeObstacle-v0", num_envs=2)
    sync = gym.make_vec("hrl_teach/OneRoomLargeObstacle-v0", num_envs=2, vectorization_mode="sync")
    a, _ = native.reset(seed=1)
    b, _ = sync.reset(seed=1)
    np.testing.assert_array_equal(a, b)
    rng = np.random.default_rng(0)
    for _ in range(30):
        act = rng.integers(0, 8, 2)
        for x, y in zip(native.step(act)[:4], sync.step(act)[:4], strict=True):
            np.testing.assert_array_equal(x, y)


# ---------------------------------------------------------------------------- dynamics and rewards
def test_first_steps_of_four_rooms_by_hand():
    env = ContinuousMaze("four_rooms")
    obs, info = env.reset(seed=0)
    assert info["position"] == pytest.approx((-4.0, -4.0)) and info["heading"] == pytest.approx(math.pi / 2)
    _, reward, terminated, truncated, info = env.step(N)
    assert info["position"] == pytest.approx((-4.0, -3.5)) and reward == -0.5
    assert not (terminated or truncated or info["blocked"])
    env.reset(options={"start": (-4.0, -4.6)})
    _, reward, _, _, info = env.step(S)  # the arena edge is 0.4 m away: blocked
    assert info["blocked"] and reward == -1.0 and info["position"] == pytest.approx((-4.0, -4.6))
    assert info["heading"] == pytest.approx(3 * math.pi / 2)


def test_goal_radius_checked_after_the_move():
    env = ContinuousMaze("four_rooms")
    env.reset(options={"start": (4.0, 2.69)})
    _, reward, terminated, _, info = env.step(N)  # lands 0.81 m from the goal
    assert not terminated and not info["at_goal"] and reward == -0.5
    env.reset(options={"start": (4.0, 2.71)})
    _, reward, terminated, truncated, info = env.step(N)  # lands 0.79 m from the goal
    assert terminated and not truncated and info["at_goal"] and reward == 10.0


def test_fairis_preset_pays_no_goal_reward_and_ends_timeouts_as_terminal():
    env = ContinuousMaze("four_rooms", reward="fairis", max_episode_steps=5)
    env.reset(options={"start": (4.0, 2.71)})
    _, reward, terminated, _, _ = env.step(N)
    assert terminated and reward == -0.5
    env.reset()
    for _ in range(4):
        _, reward, terminated, truncated, _ = env.step(N)
        assert reward == -0.5 and not (terminated or truncated)
    _, reward, terminated, truncated, _ = env.step(N)
    assert reward == -1.0 and terminated and truncated


def test_paper_preset_time_limit_is_truncation_only():
    env = ContinuousMaze("one_room_large_obstacle")
    env.reset(seed=0)
    for t in range(1, 1001):
        _, reward, terminated, truncated, info = env.step(W)  # pushing into the west wall forever
        assert not terminated
        assert truncated == (t == 1000)
    assert info["elapsed_steps"] == 1000 and reward == -1.0


def test_user_reward_spec_and_dict():
    env = ContinuousMaze("four_rooms", reward={"step": -1.0, "blocked": -2.0, "goal": 100.0})
    env.reset(options={"start": (-4.0, -4.6)})
    assert env.step(S)[1] == -2.0
    assert env.step(N)[1] == -1.0
    env = ContinuousMaze("four_rooms", reward=RewardSpec(step=0.0, blocked=0.0, goal=1.0))
    env.reset(options={"start": (4.0, 2.71)})
    assert env.step(N)[1] == 1.0


def test_no_time_limit_when_max_episode_steps_is_none():
    env = ContinuousMaze("one_room_large_obstacle", max_episode_steps=None)
    env.reset()
    assert not any(env.step(W)[3] for _ in range(1500))


# ---------------------------------------------------------------------------- observations
def test_place_cells_against_the_formula():
    for name in ("one_room_small_obstacles", "four_rooms"):
        env = ContinuousMaze(name)
        obs, info = env.reset(seed=0)
        rng = np.random.default_rng(1)
        for _ in range(50):
            x, y = info["position"]
            np.testing.assert_allclose(obs, direct_place_cells(x, y, env.maze), rtol=1e-5, atol=1e-12)
            obs, _, terminated, truncated, info = env.step(int(rng.integers(8)))
            if terminated or truncated:
                obs, info = env.reset()


def test_place_cell_radius_and_grid_are_parameters():
    env = ContinuousMaze("one_room_large_obstacle", place_cell_radius=0.8, place_cells_per_side=32)
    obs, info = env.reset()
    assert obs.shape == (1024,)
    xs = np.linspace(-3, 3, 32)
    cx, cy = np.meshgrid(xs, xs)
    k = math.log(0.001) / 0.81**2
    a = np.exp(k * ((-2.5 - cx) ** 2 + (-2.5 - cy) ** 2)).ravel()
    np.testing.assert_allclose(obs, a / a.sum(), rtol=1e-5, atol=1e-12)


def test_xy_and_lidar_observations_and_their_slices():
    env = ContinuousMaze("four_rooms", observation="place_cells+xy+lidar", lidar_rays=8, lidar_range=3.0)
    assert env.obs_slices == {"place_cells": slice(0, 1024), "xy": slice(1024, 1026), "lidar": slice(1026, 1034)}
    obs, info = env.reset(options={"start": (-4.0, -4.0), "heading": 0.0})
    np.testing.assert_allclose(obs[1024:1026], (-4.0, -4.0))
    # Rays E, NE, N, NW, W, SW, S, SE from (−4, −4): walls 1 m west and south, far east/north (capped at 3 m).
    expected = [3.0, 3.0, 3.0, math.sqrt(2), 1.0, math.sqrt(2), 1.0, math.sqrt(2)]
    np.testing.assert_allclose(obs[1026:], expected, rtol=1e-6)
    np.testing.assert_allclose(env.lidar(), expected, rtol=1e-6)
    xy = ContinuousMaze("four_rooms", observation=("xy",))
    assert xy.observation_space.shape == (2,)
    np.testing.assert_array_equal(xy.observation_space.low, [-5, -5])


def test_lidar_rotates_with_heading():
    env = ContinuousMaze("four_rooms", observation="lidar", lidar_rays=4, lidar_range=12.0)
    obs, _ = env.reset(options={"start": (-4.0, -4.0), "heading": 0.0})
    obs_north, _, _, _, _ = env.step(N)  # turns north, advances 0.5 m
    # heading N: ray 0 north (to the wall at y = 0: 3.5 m), ray 1 west (1 m), ray 2 south (1.5 m), ray 3 east (4 m)
    np.testing.assert_allclose(obs_north, [3.5, 1.0, 1.5, 4.0], rtol=1e-6)


@pytest.mark.parametrize("bad", ["pixels", "xy+xy", "", 3, ["xy", 4]])
def test_unknown_observations_are_refused(bad):
    with pytest.raises(ValueError, match="observation"):
        parse_observation(bad)


# ---------------------------------------------------------------------------- reset options and errors
def test_reset_start_and_heading_option_applies_to_one_episode():
    env = ContinuousMaze("four_rooms")
    _, info = env.reset(options={"start": (1.0, -1.0), "heading": 0.3})
    assert info["position"] == pytest.approx((1.0, -1.0)) and info["heading"] == pytest.approx(0.3)
    _, info = env.reset()
    assert info["position"] == pytest.approx((-4.0, -4.0))


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"start": (0.0, 0.0)}, "not a free point"),  # on the inner wall crossing
        ({"start": (6.0, 0.0)}, "not a free point"),
        ({"start": (4.0, 4.2)}, "within 0.8 m of the goal"),
        ({"start": (1.0,)}, "pair of finite numbers"),
        ({"start": "somewhere"}, "pair of finite numbers"),
        ({"heading": "north"}, "heading"),
        ({"heading": float("nan")}, "finite"),
        ({"speed": 2}, r"unknown reset option.*'speed'.*allowed"),
    ],
)
def test_bad_reset_options(options, message):
    env = ContinuousMaze("four_rooms")
    with pytest.raises(ValueError, match=message):
        env.reset(options=options)


@pytest.mark.parametrize("action", [8, -1, 1.0, True, "N", None, np.float32(2)])
def test_bad_actions_are_refused(action):
    env = ContinuousMaze("four_rooms")
    env.reset()
    with pytest.raises(ValueError, match=r"action must be an integer in \[0, 8\)"):
        env.step(action)


def test_numpy_integer_actions_are_accepted():
    env = ContinuousMaze("four_rooms")
    env.reset()
    for a in (np.int64(2), np.int8(2), np.array(2)):
        assert env.step(a)[4]["heading"] == pytest.approx(math.pi / 2)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(maze="five_rooms"), "unknown maze"),
        (dict(reward="generous"), "unknown reward preset"),
        (dict(reward={"stp": 1}), "unknown reward field"),
        (dict(max_episode_steps=0), "max_episode_steps"),
        (dict(max_episode_steps=10.5), "max_episode_steps"),
        (dict(place_cell_radius=-1), "place_cell_radius"),
        (dict(lidar_rays=0), "lidar_rays"),
        (dict(render_mode="human"), "render_mode"),
    ],
)
def test_bad_constructor_arguments(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ContinuousMaze(**kwargs)


# ---------------------------------------------------------------------------- determinism
def rollout(env, seed, steps=300):
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    trace = [obs]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        trace.append(np.concatenate([obs, info["position"], [reward]]))
        if terminated or truncated:
            obs, _ = env.reset()
    return np.concatenate(trace)


def test_same_seed_same_trajectory():
    a = rollout(ContinuousMaze("one_room_small_obstacles"), 7)
    b = rollout(ContinuousMaze("one_room_small_obstacles"), 7)
    c = rollout(ContinuousMaze("one_room_small_obstacles"), 8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


_NO_JIT_SCRIPT = """
import numpy as np
from hrl_teach.envs.continuous import ContinuousMaze
env = ContinuousMaze("one_room_small_obstacles", observation="place_cells+xy+lidar", lidar_rays=16)
obs, _ = env.reset()
rng = np.random.default_rng(3)
out = [obs]
for _ in range(150):
    obs, r, te, tr, info = env.step(int(rng.integers(8)))
    out.append(np.concatenate([obs, info["position"], [r, te, tr, info["blocked"]]]))
    if te or tr:
        obs, _ = env.reset()
np.save({path!r}, np.concatenate(out).astype(np.float64))
"""


def test_jit_and_numba_disable_jit_agree(tmp_path):
    results = {}
    for flag in ("0", "1"):
        path = str(tmp_path / f"jit_off_{flag}.npy")
        env = dict(os.environ, NUMBA_DISABLE_JIT=flag)
        subprocess.run([sys.executable, "-c", _NO_JIT_SCRIPT.format(path=path)], check=True, env=env, timeout=300)
        results[flag] = np.load(path)
    np.testing.assert_array_equal(results["0"], results["1"])


# ---------------------------------------------------------------------------- the vector env
def test_vector_env_equals_single_envs_across_episode_ends():
    n, horizon = 5, 25
    vec = ContinuousMazeVectorEnv(n, "one_room_large_obstacle", max_episode_steps=horizon, observation="xy+lidar")
    singles = [
        ContinuousMaze("one_room_large_obstacle", max_episode_steps=horizon, observation="xy+lidar") for _ in range(n)
    ]
    vobs, _ = vec.reset(seed=0)
    for i, env in enumerate(singles):
        np.testing.assert_array_equal(vobs[i], env.reset()[0])
    rng = np.random.default_rng(0)
    needs_reset = np.zeros(n, dtype=bool)
    episodes_ended = 0
    for _ in range(120):
        actions = rng.integers(0, 8, n)
        vobs, vrew, vterm, vtrunc, _ = vec.step(actions)
        for i, env in enumerate(singles):
            if needs_reset[i]:  # next-step autoreset: this step only resets robot i
                obs, _ = env.reset()
                rew, term, trunc = 0.0, False, False
            else:
                obs, rew, term, trunc, _ = env.step(int(actions[i]))
            np.testing.assert_array_equal(vobs[i], obs)
            assert (vrew[i], vterm[i], vtrunc[i]) == (rew, term, trunc)
        needs_reset = vterm | vtrunc
        episodes_ended += needs_reset.sum()
    assert episodes_ended >= 2 * n  # the comparison really crossed episode boundaries


def test_same_step_autoreset_reports_final_observation():
    vec = ContinuousMazeVectorEnv(2, "four_rooms", observation="xy", max_episode_steps=3, autoreset_mode="SameStep")
    assert vec.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    vec.reset()
    for _ in range(2):
        obs, _, _, truncated, info = vec.step(np.array([N, E]))
        assert "final_obs" not in info
    obs, _, _, truncated, info = vec.step(np.array([N, E]))
    assert truncated.all() and info["_final_obs"].all()
    np.testing.assert_allclose(info["final_obs"][0], (-4.0, -2.5))
    np.testing.assert_allclose(info["final_obs"][1], (-2.5, -4.0))
    np.testing.assert_allclose(obs, [(-4.0, -4.0), (-4.0, -4.0)])  # already the next episode's start


def test_disabled_autoreset_and_partial_reset_mask():
    vec = ContinuousMazeVectorEnv(3, "four_rooms", observation="xy", autoreset_mode=AutoresetMode.DISABLED)
    vec.reset()
    vec.step(np.array([N, N, N]))
    obs, _ = vec.reset(options={"reset_mask": np.array([True, False, True])})
    np.testing.assert_allclose(obs, [(-4.0, -4.0), (-4.0, -3.5), (-4.0, -4.0)])


def test_vector_reset_start_option_per_robot():
    vec = ContinuousMazeVectorEnv(2, "four_rooms", observation="xy")
    obs, _ = vec.reset(options={"start": [(1.0, 1.0), (-1.0, 1.0)], "heading": [0.0, 1.0]})
    np.testing.assert_allclose(obs, [(1.0, 1.0), (-1.0, 1.0)])
    with pytest.raises(ValueError, match="not a free point"):
        vec.reset(options={"start": [(1.0, 1.0), (0.0, 1.0)]})


@pytest.mark.parametrize(
    ("actions", "message"),
    [
        (np.array([1, 2]), r"shape \(3,\)"),
        (np.array([1.0, 2.0, 3.0]), "integers"),
        (np.array([0, 1, 9]), "from 0 to 9"),
    ],
)
def test_vector_env_refuses_bad_actions(actions, message):
    vec = ContinuousMazeVectorEnv(3, "four_rooms")
    vec.reset()
    with pytest.raises(ValueError, match=message):
        vec.step(actions)


def test_vector_env_copy_false_returns_its_buffer():
    vec = ContinuousMazeVectorEnv(2, "four_rooms", copy=False)
    obs, _ = vec.reset()
    nxt, *_ = vec.step(np.array([N, E]))
    assert nxt is obs  # the documented fast path: overwritten in place
    vec = ContinuousMazeVectorEnv(2, "four_rooms")
    obs, _ = vec.reset()
    nxt, *_ = vec.step(np.array([N, E]))
    assert nxt is not obs and not np.array_equal(nxt, obs)


def test_kernel_step_batch_writes_what_the_env_reports():
    vec = ContinuousMazeVectorEnv(1, "four_rooms", observation="xy")
    vec.reset()
    state = vec._state
    before = state.positions.copy()
    vec.step(np.array([NE]))
    assert state.positions[0] == pytest.approx(before[0] + 0.5 * kernels.HEADING_UNIT[NE])


# --------------------------------------------------------------------------- get_state / set_state
def _drive(env, actions):
    return [env.step(a) for a in actions]


def test_single_env_state_round_trip_continues_exactly():
    rng = np.random.default_rng(3)
    actions = [int(a) for a in rng.integers(0, 8, size=60)]
    env = ContinuousMaze("four_rooms")
    env.reset(seed=1)
    _drive(env, actions[:25])
    saved = env.get_state()
    want = _drive(env, actions[25:])
    fresh = ContinuousMaze("four_rooms")
    fresh.set_state(saved)
    got = _drive(fresh, actions[25:])
    for (o1, r1, te1, tr1, i1), (o2, r2, te2, tr2, i2) in zip(want, got, strict=True):
        np.testing.assert_array_equal(o1, o2)
        assert (r1, te1, tr1, i1["elapsed_steps"]) == (r2, te2, tr2, i2["elapsed_steps"])
        np.testing.assert_array_equal(i1["position"], i2["position"])
    assert fresh.np_random.random() == env.np_random.random()


def test_get_state_is_a_copy():
    env = ContinuousMaze("one_room_small_obstacles")
    env.reset(seed=0)
    saved = env.get_state()
    before = saved["robots"]["positions"].copy()
    env.step(0)
    np.testing.assert_array_equal(saved["robots"]["positions"], before)


def test_vector_env_state_round_trip_across_autoresets():
    rng = np.random.default_rng(5)
    env = ContinuousMazeVectorEnv(4, "one_room_small_obstacles", max_episode_steps=7)
    env.reset(seed=2)
    actions = rng.integers(0, 8, size=(30, 4))
    for a in actions[:10]:
        env.step(a)
    saved = env.get_state()
    want = [env.step(a) for a in actions[10:]]
    fresh = ContinuousMazeVectorEnv(4, "one_room_small_obstacles", max_episode_steps=7)
    fresh.set_state(saved)
    got = [fresh.step(a) for a in actions[10:]]
    assert saved["needs_reset"].any() or any(w[3].any() for w in want), "the test must cross an episode end"
    for w, g in zip(want, got, strict=True):
        for a, b in zip(w[:4], g[:4], strict=True):
            np.testing.assert_array_equal(a, b)


def test_set_state_refuses_a_state_of_another_env():
    vec = ContinuousMazeVectorEnv(3, "four_rooms")
    vec.reset(seed=0)
    with pytest.raises(ValueError, match="3 robot"):
        ContinuousMazeVectorEnv(2, "four_rooms").set_state(vec.get_state())
    with pytest.raises(ValueError, match="'four_rooms'"):
        ContinuousMazeVectorEnv(3, "one_room_large_obstacle").set_state(vec.get_state())
    single = ContinuousMaze("four_rooms")
    single.reset(seed=0)
    with pytest.raises(ValueError, match="single ContinuousMaze"):
        ContinuousMazeVectorEnv(1, "four_rooms").set_state(single.get_state())
    with pytest.raises(ValueError, match="get_state"):
        single.set_state({"positions": np.zeros((1, 2))})
    lidar = ContinuousMaze("four_rooms", observation="place_cells+lidar")
    before = lidar.get_state()
    with pytest.raises(ValueError, match="other observation settings"):
        lidar.set_state(single.get_state())
    after = lidar.get_state()  # nothing was changed by the refused call
    np.testing.assert_array_equal(after["robots"]["positions"], before["robots"]["positions"])


# ---------------------------------------------------------------------------- arguments a newcomer might give
@pytest.mark.parametrize(
    ("radius", "message"),
    [
        (1e200, r"place_cell_radius 1e\+200 m exceeds the diagonal of the arena of maze 'four_rooms' \(14.1 m\)"),
        (0, "place_cell_radius must be a positive, finite number of metres"),
        (-0.4, "place_cell_radius must be a positive, finite number of metres"),
        (float("nan"), "place_cell_radius must be a positive, finite number of metres"),
        (float("inf"), "place_cell_radius must be a positive, finite number of metres"),
        ("0.4", "place_cell_radius must be a positive, finite number of metres"),
    ],
)
def test_place_cell_radius_must_be_a_usable_width(radius, message):
    with pytest.raises(UserError, match=message):
        ContinuousMaze("four_rooms", place_cell_radius=radius)
    with pytest.raises(UserError, match=message):
        ContinuousMazeVectorEnv(2, "four_rooms", place_cell_radius=radius)


def test_numpy_and_largest_place_cell_radii_work():
    env = ContinuousMaze("one_room_large_obstacle", place_cell_radius=np.float32(0.4))
    np.testing.assert_allclose(env.reset(seed=0)[0], direct_place_cells(-2.5, -2.5, env.maze), rtol=1e-5, atol=1e-7)
    wide = ContinuousMaze("one_room_large_obstacle", place_cell_radius=math.hypot(6, 6)).reset(seed=0)[0]
    assert np.all(np.isfinite(wide)) and wide.max() > wide.min()  # still tells positions apart


def test_place_cell_grid_is_bounded_by_memory():
    with pytest.raises(UserError, match=r"place_cells_per_side 100000 means 10,000,000,000 place cells, 37.3 GiB"):
        ContinuousMaze("four_rooms", place_cells_per_side=100_000)
    with pytest.raises(
        UserError,
        match=r"100,000,000 robots × 1,024-dimensional observations need 762.9 GiB of buffers \(at most 8 GiB\)",
    ):
        ContinuousMazeVectorEnv(100_000_000, "four_rooms")


@pytest.mark.parametrize(
    ("seed", "message"),
    [
        ([1, 2, 3], r"a list of 3 seeds for 4 robots; give one seed, or a list of exactly 4"),
        ([], r"a list of 0 seeds for 4 robots"),
        ([0, 1, 2, -3], r"a reset seed must be None or an integer ≥ 0, got -3"),
        ([None, 1, 2, 3], "seeded by the first entry; it is None"),
        (-1, r"a reset seed must be None or an integer ≥ 0, got -1"),
        (1.5, r"a reset seed must be None or an integer ≥ 0, got 1.5"),
    ],
)
def test_vector_reset_seed_of_the_wrong_length_or_kind_is_refused(seed, message):
    env = ContinuousMazeVectorEnv(4, "one_room_small_obstacles")
    with pytest.raises(UserError, match=message):
        env.reset(seed=seed)


def test_vector_reset_with_one_seed_per_robot_equals_its_first_seed():
    a = ContinuousMazeVectorEnv(3, "one_room_small_obstacles")
    b = ContinuousMazeVectorEnv(3, "one_room_small_obstacles")
    a.reset(seed=[7, 8, 9])
    b.reset(seed=7)
    assert a.np_random.integers(1 << 30) == b.np_random.integers(1 << 30)


def test_vector_reset_start_of_the_wrong_shape_is_named():
    env = ContinuousMazeVectorEnv(4, "one_room_small_obstacles")
    with pytest.raises(UserError, match=r"reset option 'start' must be \(x, y\) for every robot or an array of shape"):
        env.reset(options={"start": [1.0, 2.0, 3.0]})
    with pytest.raises(UserError, match="reset option 'heading' must be a number of radians for every robot"):
        env.reset(options={"heading": "north"})


def test_a_json_maze_path_works_wherever_a_name_does(tmp_path):
    path = save_maze(get_maze("one_room_large_obstacle"), tmp_path / "large.json")
    for spec in (path, str(path)):
        env = ContinuousMazeVectorEnv(2, spec)
        assert env.maze == get_maze("one_room_large_obstacle")
        np.testing.assert_array_equal(
            env.reset(seed=0)[0], ContinuousMazeVectorEnv(2, "one_room_large_obstacle").reset(seed=0)[0]
        )
    with pytest.raises(UserError, match="does not exist"):
        ContinuousMaze(tmp_path / "missing.json")


@pytest.mark.parametrize("size", [(10**6, 10**6), (float("inf"), 100), (8, 8)])
def test_render_sizes_are_bounded(size):
    from hrl_teach.envs.render import render_rgb

    with pytest.raises(UserError, match="size must be"):
        render_rgb(get_maze("four_rooms"), (0.0, -4.0), 0.0, size=size)
