"""The batched deep Option-Critic trainer (hrl_teach.deep.option_critic), its backends, network and replay.

Shapes and parameter counts; the stacked network against the one-agent module; observations
rebuilt from poses against the environment; one agent alone equal to the same agent inside a
batch of 8; determinism and exact resume; the three termination modes; the ε schedule; and a
learning smoke test against a random policy measured in the same test.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
import torch

from hrl_teach.deep import OptionCriticTrainer, parameter_count, preset
from hrl_teach.deep.networks import OptionCriticNet, SparseRows, StackedParams, init_stacked_params
from hrl_teach.deep.oc_config import FOUR_ROOMS_SUBGOALS, OptionCriticConfig
from hrl_teach.deep.oc_losses import epsilon_schedule
from hrl_teach.deep.oc_terminations import handset_region_radius, handset_targets, quadrant_room
from hrl_teach.deep.replay import PoseObserver, PoseReplay, UniformStream
from hrl_teach.deep.trainer import Trainer, TrainingResults
from hrl_teach.envs.continuous import ContinuousMazeVectorEnv
from hrl_teach.errors import UserError

SMALL = "one_room_small_obstacles"  # 256 inputs: the fastest maze for tests


@pytest.fixture(autouse=True)
def one_torch_thread():
    """Small networks run fastest on one thread (with two, each tiny op got 8× slower on a loaded CI machine)."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def _params_of(trainer: OptionCriticTrainer, agent: int) -> list[torch.Tensor]:
    return [t for t in trainer.all_params().select([agent], requires_grad=False) if t is not None]


# --------------------------------------------------------------------------- network
def test_parameter_count_matches_the_paper():
    assert 2 * parameter_count(256) == 25_872  # the paper's count: online + target net at 256 inputs
    net = OptionCriticNet(256)
    assert sum(p.numel() for p in net.parameters()) == parameter_count(256)
    assert parameter_count(1024, termination=False) == parameter_count(1024) - (64 * 4 + 4)


def test_stacked_forward_equals_the_one_agent_module_dense_and_sparse():
    rng = np.random.default_rng(0)
    params = init_stacked_params([np.random.default_rng(s) for s in (5, 6, 7)], 50)
    assert params.w1.shape == (3, 50, 32) and params.wpi.shape == (3, 4, 64, 8) and not params.w1.requires_grad
    x = rng.random((3, 5, 50)).astype(np.float32) * (rng.random((3, 5, 50)) < 0.2)
    option = torch.tensor([0, 3, 1])
    phi_dense = params.features(torch.from_numpy(x))
    phi_sparse = params.features(SparseRows.from_dense(x))
    torch.testing.assert_close(phi_sparse, phi_dense, rtol=1e-5, atol=1e-6)
    for k in range(3):
        net = params.to_module(k)
        phi, q, beta = net(torch.from_numpy(x[k]))
        torch.testing.assert_close(phi, phi_dense[k], rtol=1e-5, atol=1e-6)
        torch.testing.assert_close(q, params.option_values(phi_dense)[k], rtol=1e-5, atol=1e-6)
        torch.testing.assert_close(beta, params.terminations(phi_dense)[k], rtol=1e-5, atol=1e-6)
        logits = net.logits(phi, option[k].repeat(5))
        torch.testing.assert_close(logits, params.option_logits(phi_dense, option)[k], rtol=1e-5, atol=1e-6)
    again = StackedParams.from_modules([params.to_module(k) for k in range(3)])
    for a, b in zip(again.tensors(), params.tensors(), strict=True):
        torch.testing.assert_close(a, b)


def test_initial_weights_depend_on_the_agents_own_seed_only():
    alone = OptionCriticTrainer(preset(maze=SMALL, seed=11))
    batch = OptionCriticTrainer([preset(maze=SMALL, seed=s) for s in (3, 11, 4)])
    for a, b in zip(_params_of(alone, 0), _params_of(batch, 1), strict=True):
        assert torch.equal(a, b)
    assert not torch.equal(_params_of(batch, 0)[0], _params_of(batch, 1)[0])
    assert float(_params_of(alone, 0)[6].abs().max()) == 0.0  # intra-option policies start uniform (zero weights)


def test_input_floor_does_not_change_the_forward_pass():
    env = ContinuousMazeVectorEnv(1, "four_rooms")
    observer = PoseObserver(env, 0.4)
    rng = np.random.default_rng(1)
    poses = np.zeros((1, 500, 3))
    poses[0, :, :2] = rng.uniform(-4.9, 4.9, (500, 2))
    params = init_stacked_params([np.random.default_rng(0)], 1024)
    with torch.no_grad():
        exact = params.features(observer.sparse(poses, 0.0))
        floored = params.features(observer.sparse(poses, 1e-20))
    assert observer.sparse(poses, 1e-20).count.mean() < 0.6 * observer.sparse(poses, 0.0).count.mean()
    assert float((exact - floored).abs().max()) <= 1e-12


# --------------------------------------------------------------------------- replay and observations
def test_pose_observer_rebuilds_the_environments_observations_bit_for_bit():
    for maze, observation in ((SMALL, "place_cells"), ("four_rooms", "place_cells+xy+lidar")):
        env = ContinuousMazeVectorEnv(4, maze, observation=observation)
        observer = PoseObserver(env, 0.4)
        obs, info = env.reset()
        rng = np.random.default_rng(0)
        for _ in range(40):
            obs, *_, info = env.step(rng.integers(0, 8, 4))
            poses = np.concatenate([info["position"], info["heading"][:, None]], axis=1)
            np.testing.assert_array_equal(observer(poses), obs)
            rows = observer.sparse(poses[:, None])
            dense = np.zeros_like(obs)
            for k in range(4):
                dense[k, rows.idx[k, 0, : rows.count[k, 0]]] = rows.val[k, 0, : rows.count[k, 0]]
            np.testing.assert_array_equal(dense, obs)


@pytest.mark.parametrize("floor", [0.0, 1e-30, 1e-20, 1e-3])
def test_sparse_place_cells_are_the_dense_observation_scanned(floor):
    """The place-cell-only path (products of non-zero factors only) gives the scan of the dense row, entry for entry."""
    env = ContinuousMazeVectorEnv(1, "four_rooms")
    observer = PoseObserver(env, 0.4)
    x0, x1, y0, y1 = env.maze.arena
    rng = np.random.default_rng(7)
    poses = np.stack([rng.uniform(x0, x1, (3, 200)), rng.uniform(y0, y1, (3, 200)), rng.uniform(-4, 4, (3, 200))], -1)
    poses[0, :4, :2] = [[x0, y0], [x1, y1], [x0, y1], [0.0, 0.0]]  # corners and the centre
    dense = observer(poses)
    for cap in (128, 3):  # 3: every row overflows, the retry must give the same
        rows = observer.sparse(poses, floor, cap=cap)
        for k, b in np.ndindex(poses.shape[:2]):
            row = dense[k, b]
            keep = np.flatnonzero((row != 0) & (np.abs(row) >= floor))
            n = rows.count[k, b]
            np.testing.assert_array_equal(rows.idx[k, b, :n], keep)
            np.testing.assert_array_equal(rows.val[k, b, :n], row[keep])
    assert rows.count.min() > 0


def test_replay_wraps_around_and_samples_per_agent():
    replay = PoseReplay(2, capacity=3)
    for i in range(5):
        replay.add(np.full((2, 3), i), [i, 10 + i], [i, -i], np.full((2, 3), i + 0.5), [False, i == 4])
    assert replay.size == 3 and replay.cursor == 2
    batch = replay.sample(np.array([[0.0, 0.34, 0.99], [0.0, 0.4, 0.7]]))  # index ⌊u·size⌋; slots hold 3, 4, 2
    assert batch["option"].tolist() == [[3, 4, 2], [13, 14, 12]]
    assert batch["terminated"].tolist() == [[False, False, False], [False, True, False]]
    assert batch["reward"].tolist() == [[3, 4, 2], [-3, -4, -2]]


def test_uniform_streams_do_not_depend_on_the_other_agents():
    def gens(seeds):
        return [np.random.Generator(np.random.PCG64(np.random.SeedSequence(s))) for s in seeds]

    alone, batch = UniformStream(gens([7]), 5, block=4), UniformStream(gens([1, 7, 2]), 5, block=4)
    for _ in range(10):
        np.testing.assert_array_equal(alone.next()[0], batch.next()[1])
    batch.select(np.array([1]))
    np.testing.assert_array_equal(alone.next()[0], batch.next()[0])


# --------------------------------------------------------------------------- the trainer
@pytest.mark.slow
def test_one_agent_alone_equals_the_same_agent_in_a_batch_of_five_for_20000_steps():
    """The numba backend's per-agent arithmetic does not depend on K: the same bytes alone and in a batch.

    The batch shrinks on the way (two agents hit their step caps and are retired), its agents
    differ in ξ, learning rate and ε schedule, and the agent sits in the middle of it. Over
    20,000 steps any difference in one float would have grown into different episodes.
    """
    steps = 20_000
    mine = preset(maze=SMALL, seed=5, epsilon_decay=5000.0, stop_threshold=1, max_episode_steps=400)
    others = [
        replace(mine, seed=0, step_cap=3000),
        replace(mine, seed=9, xi=0.05, learning_rate=1e-3),
        replace(mine, seed=2, epsilon_decay=1000.0, step_cap=8000),
        replace(mine, seed=7, xi=0.0),
    ]
    alone = OptionCriticTrainer(mine).advance(steps)
    batch = OptionCriticTrainer([*others[:2], mine, *others[2:]]).advance(steps)
    assert len(batch.slot_agent) == 3  # two of the five were retired mid-run
    a = alone.results(maps=False).episodes.drop(columns="agent")
    b = batch.results(maps=False).episodes
    b = b[b.agent == 2].drop(columns="agent").reset_index(drop=True)
    assert len(a) >= 40
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    for x, y in zip(_params_of(alone, 0), _params_of(batch, 2), strict=True):
        assert torch.equal(x, y)
    slot = int(np.flatnonzero(batch.slot_agent == 2)[0])
    np.testing.assert_array_equal(alone.optimiser.w1_square_avg[0], batch.optimiser.w1_square_avg[slot])


def test_torch_backend_one_agent_alone_equals_the_same_agent_in_a_batch():
    steps = 1500
    mine = preset(maze=SMALL, seed=5, epsilon_decay=1500.0, backend="torch")
    alone = OptionCriticTrainer(mine).advance(steps)
    batch = OptionCriticTrainer([replace(mine, seed=0), mine, replace(mine, seed=9, xi=0.05)]).advance(steps)
    a = alone.results(maps=False).episodes
    b = batch.results(maps=False).episodes
    assert a["length"].tolist() == b[b.agent == 1]["length"].tolist()
    for x, y in zip(_params_of(alone, 0), _params_of(batch, 1), strict=True):
        torch.testing.assert_close(x, y, rtol=0, atol=1e-5)


def _fork(trainer: OptionCriticTrainer, path, backend: str) -> OptionCriticTrainer:
    """A copy of ``trainer``'s whole state that continues with another backend."""
    trainer.save(path)
    twin = OptionCriticTrainer.load(path)
    twin.use_backend(backend)
    return twin


@pytest.mark.parametrize(
    "variant",
    [
        {},
        {"termination_state": "s_next"},
        {"option_value": "expected", "policy_baseline": False, "temperature": 2.0},
        {"termination": "every_step"},
        {"termination": "handset", "handset_option_choice": "epsilon_greedy"},
    ],
    ids=["authors", "s_next", "expected_no_baseline_T2", "every_step", "handset"],
)
def test_numba_update_equals_the_autograd_reference(tmp_path, variant):
    """From the same state, 8 steps (two critic updates) by hand-differentiated kernels and by autograd agree."""
    maze = "four_rooms" if variant.get("termination") == "handset" else SMALL
    configs = [preset(maze=maze, seed=s, xi=xi, **variant) for s, xi in ((0, 0.01), (1, 0.2))]
    trainer = OptionCriticTrainer(configs).advance(41)
    fast, ref = _fork(trainer, tmp_path / "a.pt", "numba"), _fork(trainer, tmp_path / "b.pt", "torch")
    for _ in range(8):
        fast.step()
        ref.step()
        np.testing.assert_array_equal(fast.option, ref.option)
        np.testing.assert_array_equal(fast.pose, ref.pose)
    for agent in (0, 1):
        for x, y in zip(_params_of(fast, agent), _params_of(ref, agent), strict=True):
            torch.testing.assert_close(x, y, rtol=1e-4, atol=1e-6)
    before = _params_of(trainer, 0)
    assert any(not torch.equal(x, y) for x, y in zip(before, _params_of(fast, 0), strict=True))
    np.testing.assert_allclose(
        fast.optimiser.dense_w1_square_avg(), ref.optimiser.dense_w1_square_avg(), rtol=1e-4, atol=1e-12
    )


def test_backends_make_the_same_decisions_for_1500_steps():
    cfg = preset(maze=SMALL, seed=3, epsilon_decay=1000.0)
    fast = OptionCriticTrainer(cfg).advance(1500)
    ref = OptionCriticTrainer(replace(cfg, backend="torch")).advance(1500)
    a, b = fast.results(maps=False).episodes, ref.results(maps=False).episodes
    assert len(a) >= 4 and a["length"].tolist() == b["length"].tolist()
    for x, y in zip(_params_of(fast, 0), _params_of(ref, 0), strict=True):
        torch.testing.assert_close(x, y, rtol=0, atol=1e-4)


def test_deterministic_and_resume_gives_the_uninterrupted_run(tmp_path):
    configs = [preset(maze=SMALL, seed=1), preset(maze=SMALL, seed=2, step_cap=600, xi=0.0)]
    whole = OptionCriticTrainer(configs).advance(2400)
    first = OptionCriticTrainer(configs).advance(1200)
    assert len(first.slot_agent) == 1  # agent 1 hit its step cap and was retired
    path = first.save(tmp_path / "oc.pt")
    resumed = OptionCriticTrainer.load(path).advance(1200)
    r_whole, r_resumed = whole.results(), resumed.results()
    assert r_whole.episodes.equals(r_resumed.episodes)
    assert r_whole.agents.equals(r_resumed.agents)
    for agent in (0, 1):
        for x, y in zip(_params_of(whole, agent), _params_of(resumed, agent), strict=True):
            assert torch.equal(x, y)
    np.testing.assert_array_equal(r_whole.arrays["q"], r_resumed.arrays["q"])
    assert bool(r_whole.agents.loc[1, "stopped"]) and not bool(r_whole.agents.loc[1, "converged"])
    assert r_whole.agents.loc[1, "convergence_steps"] >= 600


def test_checkpoints_run_no_code_and_bad_files_are_one_line_errors(tmp_path):
    trainer = OptionCriticTrainer(preset(maze=SMALL, seed=1, max_episode_steps=100)).advance(150)
    path = trainer.save(tmp_path / "oc.pt")
    torch.load(path, weights_only=True)  # tensors and plain values only: nothing to unpickle that could run code
    good = path.read_bytes()
    (tmp_path / "cut.pt").write_bytes(good[: len(good) // 2])
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint at all")
    torch.save({"format": "something else", "configs": "[]"}, tmp_path / "other.pt")
    for name in ("cut.pt", "junk.pt", "other.pt", "missing.pt"):
        with pytest.raises(UserError, match=name) as caught:
            OptionCriticTrainer.load(tmp_path / name)
        assert "\n" not in str(caught.value)
    with pytest.raises(UserError, match="CPU only"):
        OptionCriticTrainer(preset(maze=SMALL), device="meta")


def test_the_trainer_interface():
    trainer = OptionCriticTrainer([preset(maze=SMALL, seed=0, step_cap=300), preset(maze=SMALL, seed=1)])
    assert isinstance(trainer, Trainer) and trainer.steps == 0 and not trainer.finished
    assert trainer.advance(120) is trainer and trainer.steps == 120
    res = trainer.results(maps=False)
    assert isinstance(res, TrainingResults) and res.extras == {} and res.arrays == {}
    assert list(res.agents["xi"]) == [0.01, 0.01]


def test_results_format_and_epsilon_schedule():
    cfg = preset(maze=SMALL, seed=0, epsilon_decay=700.0, epsilon_min=0.05)
    trainer = OptionCriticTrainer(cfg).advance(1500)
    res = trainer.results(resolution=0.25)
    ep = res.episodes
    assert {"length", "return", "best_length", "best_at_step", "mean_option_length", "usage_3"} <= set(ep.columns)
    assert (ep["steps"].diff().dropna() == ep["length"].iloc[1:].to_numpy()).all()
    np.testing.assert_allclose(ep["epsilon"], epsilon_schedule(ep["steps"].to_numpy() - 1, 1.0, 0.05, 700.0))
    usage = ep[[f"usage_{o}" for o in range(4)]].sum(axis=1)
    assert (usage == ep["length"]).all()
    assert (ep["best_length"] == ep["length"].cummin()).all()
    m = res.arrays
    assert m["q"].shape == (1, 4, 24, 24) and m["termination"].shape == (1, 4, 24, 24)
    assert m["greedy_option"].shape == (1, 24, 24) and (m["greedy_option"][0][~m["free"]] == -1).all()
    assert set(np.unique(m["greedy_action"])) <= set(range(8))
    assert ((m["termination"] > 0) & (m["termination"] < 1)).all()
    assert res.agents.loc[0, "episodes"] == len(ep)


def test_train_runs_until_every_agent_has_stopped():
    configs = [preset(maze=SMALL, seed=0, step_cap=700), preset(maze=SMALL, seed=1, step_cap=300)]
    trainer = OptionCriticTrainer(configs).advance()
    assert trainer.finished and trainer.params.n_agents == 0
    res = trainer.results(resolution=0.5)
    assert res.agents["stopped"].all() and (res.agents["convergence_steps"] >= [700, 300]).all()
    assert res.arrays["q"].shape[0] == 2
    steps_at_stop = res.episodes.groupby("agent")["steps"].max()
    assert steps_at_stop[1] < steps_at_stop[0]  # agent 1 stopped first; its robot's later steps were not counted


def test_every_step_variant_ends_every_option_after_one_step():
    trainer = OptionCriticTrainer(preset(maze=SMALL, seed=0, termination="every_step")).advance(1500)
    assert trainer.params.wb is None
    ep = trainer.results(maps=False).episodes
    assert (ep["mean_option_length"] == 1.0).all() and (ep["mean_option_run"] == 1.0).all()
    assert (ep["options_completed"] == ep["length"] - 1).all()  # the last one ends with the episode, not by β


def test_handset_terminations_at_hand_picked_positions():
    trainer = OptionCriticTrainer(preset(termination="handset", seed=0))
    observer = trainer.observer
    points = {
        (0.5, -2.5): [1, 0, 0, 0],  # just past the south doorway: option 0's sub-goal
        (-2.5, 0.5): [1, 0, 0, 0],  # just past the west doorway: also option 0's
        (2.5, 0.5): [0, 1, 0, 0],
        (0.5, 2.5): [0, 0, 1, 0],
        (4.0, 4.0): [0, 0, 0, 1],
        (-4.0, -4.0): [0, 0, 0, 0],  # the start: no sub-goal
        (0.5, -2.0): [0, 0, 0, 0],  # 0.5 m from a sub-goal: outside its region
    }
    poses = np.array([[[x, y, 0.0] for x, y in points]])
    beta = trainer.termination.beta(observer.sparse(poses, 1e-20))[0]
    np.testing.assert_array_equal(beta, np.array(list(points.values()), dtype=np.float32))
    # the threshold itself: cos just above 0.3 terminates, just below does not
    targets = handset_targets(observer, FOUR_ROOMS_SUBGOALS)
    xs = np.linspace(2.5, 3.5, 201)
    pcs = observer.place_cells_at([(x, 0.5) for x in xs]).astype(np.float64)
    cos = pcs @ targets[1] / (np.linalg.norm(pcs, axis=1) * np.linalg.norm(targets[1]))
    line = np.array([[[x, 0.5, 0.0] for x in xs]])
    ends = trainer.termination.beta(observer.sparse(line, 1e-20))[0, :, 1] > 0.5
    crossing = np.flatnonzero(np.diff(cos > 0.3))
    assert len(crossing) >= 1 and np.array_equal(ends, cos > 0.3)


def test_handset_run_chooses_options_by_room():
    assert quadrant_room(np.array([[-4, -4], [4, -4], [-4, 4], [4, 4]]), (-5, 5, -5, 5)).tolist() == [0, 1, 2, 3]
    trainer = OptionCriticTrainer(preset(termination="handset", seed=0, max_episode_steps=300)).advance(700)
    assert trainer.params.wb is None
    first_options = trainer.ep_options[0, 0]  # every episode starts in the south-west room: option 0
    assert first_options == 0
    ep = trainer.results(maps=False).episodes
    assert (ep["usage_0"] > 0).all()


def test_bacon_switches_change_the_run():
    base = preset(maze=SMALL, seed=0)
    runs = {}
    for name, cfg in {
        "authors": base,
        "s_next": replace(base, termination_state="s_next"),
        "expected": replace(base, option_value="expected"),
        "no_baseline": replace(base, policy_baseline=False),
    }.items():
        runs[name] = _params_of(OptionCriticTrainer(cfg).advance(300), 0)
        assert all(torch.isfinite(p).all() for p in runs[name])
    for name in ("s_next", "expected", "no_baseline"):
        assert any(not torch.equal(x, y) for x, y in zip(runs[name], runs["authors"], strict=True)), name


def test_config_validation():
    with pytest.raises(UserError, match="xi"):
        OptionCriticConfig(xi=-0.01)
    with pytest.raises(ValueError, match="termination"):
        OptionCriticConfig(termination="sometimes")
    with pytest.raises(ValueError, match="sub-goals"):
        OptionCriticConfig(maze=SMALL, termination="handset")
    with pytest.raises(ValueError, match="share 'maze'"):
        OptionCriticTrainer([preset(maze=SMALL), preset(maze="four_rooms")])
    assert preset("fairis").reward == "fairis" and preset("fairis", termination="handset").cap == 350_000


def test_learning_beats_a_random_policy_on_the_large_obstacle():
    """Four agents, paper settings, 8000 steps each, against a random policy run here too.

    A random policy's episodes on this maze last about 700 steps (a third hit the 1000-step
    limit). Measured the same way for both, as the episodes that end in the last 2000 steps
    (which favours short ones), the agents' episodes must average under 0.4 of the random
    policy's, and every agent's under 0.7 of it. In development the four averaged 0.25 of it
    (115–207 steps against about 600), and they converge by the authors' rule after about
    20,000 steps (scripts/check_oc_learning.py). A broken critic, policy or termination
    gradient leaves an agent near the random policy or worse.
    """
    maze, steps, window = "one_room_large_obstacle", 8000, 2000
    trainer = OptionCriticTrainer([preset(maze=maze, seed=s) for s in range(4)]).advance(steps)
    ep = trainer.results(maps=False).episodes
    learned = ep[ep["steps"] > steps - window]
    env = ContinuousMazeVectorEnv(64, maze, observation="xy")
    rng = np.random.default_rng(0)
    env.reset()
    random_lengths = []
    for t in range(steps):
        *_, terminated, truncated, info = env.step(rng.integers(0, 8, 64))
        done = terminated | truncated
        if t >= steps - window and done.any():
            random_lengths.extend(info["elapsed_steps"][done].tolist())
    random_mean = np.mean(random_lengths)
    assert len(learned) >= 20 and len(random_lengths) >= 100
    assert learned["length"].mean() < 0.4 * random_mean, (learned["length"].mean(), random_mean)
    per_agent = learned.groupby("agent")["length"].mean()
    assert len(per_agent) == 4 and (per_agent < 0.7 * random_mean).all(), (per_agent.tolist(), random_mean)


def test_degeneration_large_xi_gives_long_options_xi_zero_short_ones():
    """ξ pushes β down wherever an option is within ξ of the best: at ξ = 0.1 options run on, at ξ = 0 they end.

    Measured while writing this test (6000 steps, episodes ending after step 3000), every
    option run counted (``mean_option_run``): ξ = 0 agents 1.00 steps per option, ξ = 0.1
    agents 124 and 164. The bounds (ξ = 0 under 1.5, ξ = 0.1 over 10 and over 10× ξ = 0)
    leave wide margins; a termination gradient of the wrong sign, or one that ignores ξ,
    fails them. (By the authors' measure, completed options only, the ξ = 0.1 agents read
    18 and 1.7: the long options are the ones an episode's end cuts off.)
    """
    configs = [preset(maze="one_room_large_obstacle", seed=s, xi=xi) for xi in (0.0, 0.1) for s in (0, 1)]
    ep = OptionCriticTrainer(configs).advance(6000).results(maps=False).episodes
    late = ep[ep["steps"] > 3000].groupby("agent")["mean_option_run"].mean()
    short, long = late[[0, 1]], late[[2, 3]]
    assert (short < 1.5).all(), late.tolist()
    assert (long > 10).all() and long.min() > 10 * short.max(), late.tolist()


def test_runs_with_numba_jit_disabled():
    code = (
        "from hrl_teach.deep import OptionCriticTrainer, preset\n"
        "t = OptionCriticTrainer([preset(maze='one_room_small_obstacles', seed=s, batch_size=4) for s in (0, 1)])\n"
        "t.advance(60)\n"
        "print(len(t.records), t.steps)\n"
    )
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[-1] == "60"


def test_handset_region_grows_with_the_place_cell_radius():
    small, paper, large = (handset_region_radius(r) for r in (0.2, 0.4, 0.8))
    assert 0.1 < paper < 0.4 and small < paper < large
    assert large == pytest.approx(0.59 * 0.81, rel=0.35)  # the fine-grid formula ≈ 0.59 (r + 0.01)
    assert math.isfinite(small)
