"""The switches of PPOConfig that reproduce the authors' PPO (docs/paper_setup.md §10), each on a hand-computed case."""

import copy
import math
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
import torch
from torch import nn

from hrl_teach.deep.ppo import (
    PPO_PRESETS,
    EpsilonSchedule,
    PPOConfig,
    PPOLosses,
    PPOTrainer,
    _agent_generators,
    _Minibatch,
    evaluate,
    ppo_preset,
)
from hrl_teach.deep.ppo_authors import carried_positions, padded_rows, window_minibatches, window_starts
from hrl_teach.deep.ppo_losses import gae_advantages, leaky_gae_advantages
from hrl_teach.deep.ppo_networks import StackedActorCritic, StackedLinear, clip_grad_norm_per_agent_
from hrl_teach.envs.continuous import ContinuousMaze
from hrl_teach.envs.rewards import REWARD_PRESETS
from hrl_teach.errors import UserError


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def _episodes(trainer):
    """The episode table (the trainer's own rows, whatever its results API)."""
    return pd.DataFrame(trainer._episode_rows)


#: The authors' PPO on a small network and a short horizon: episodes end often, so windows and carrying matter.
TINY_FAIRIS = ppo_preset("fairis", maze="one_room_large_obstacle", hidden=(16, 16), max_episode_steps=12)


# ---------------------------------------------------------------------------------------------- presets
def test_presets_paper_is_the_default_and_fairis_switches_every_difference():
    assert ppo_preset("paper") == PPOConfig() == PPO_PRESETS["paper"]
    f = ppo_preset("fairis")
    expected = {
        "reward": "fairis_ppo",
        "max_episode_steps": 2500,
        "step_length": 0.42,
        "n_steps": 5,
        "memory": "windows",
        "gae": "leaky",
        "normalize_advantage": False,
        "max_grad_norm": math.inf,
        "init": "torch",
        "adam_eps": 1e-8,
        "random_action_logp": "uniform",
        "epsilon_thresholds": (1500.0, 750.0, 150.0),
        "epsilon_window": (4, 5, 5),
        "epsilon_statistic": "max",
        "epsilon_restart": False,
        "epsilon_min_episodes": 6,
        "step_cap": 1_000_000,
    }
    for name, value in expected.items():
        assert getattr(f, name) == value, name
        assert getattr(PPOConfig(), name) != value, name  # each is a real difference from the default
    # what both share: the paper's hyperparameters and network
    for name in ("learning_rate", "gamma", "gae_lambda", "clip_range", "n_epochs", "batch_size", "hidden"):
        assert getattr(f, name) == getattr(PPOConfig(), name)
    assert ppo_preset("fairis", maze="four_rooms", seed=4).seed == 4
    with pytest.raises(UserError, match="unknown PPO preset 'nope'"):
        ppo_preset("nope")


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("memory", "buffer", "memory must be one of"),
        ("gae", "td", "gae must be one of"),
        ("init", "xavier", "init must be one of"),
        ("epsilon_statistic", "median", "epsilon_statistic must be one of"),
        ("random_action_logp", "zero", "random_action_logp must be one of"),
        ("epsilon_decay", 1.5, "epsilon_decay must lie in"),
        ("carried_endings", -1, "carried_endings must be an integer"),
        ("device", "gpu-please", "not a torch device"),
        ("epsilon_window", (4, 5), "one entry per threshold"),
        ("step_length", -0.1, "step_length"),
    ],
)
def test_bad_switch_values_are_one_line_errors(field, value, message):
    with pytest.raises(ValueError, match=message):
        replace(PPOConfig(), **{field: value})


# ---------------------------------------------------------------------------------------------- environment
def test_fairis_ppo_reward_minus_one_minus_two_plus_hundred_and_zero_at_the_time_limit():
    spec = REWARD_PRESETS["fairis_ppo"]
    assert (spec.step, spec.blocked, spec.goal, spec.timeout, spec.timeout_is_terminal) == (-1, -2, 100, 0, True)
    env = ContinuousMaze("one_room_large_obstacle", reward="fairis_ppo", max_episode_steps=3)
    env.reset()
    # From the start (−2.5, −2.5) heading west: the wall x = −3 is 0.5 m away, so the robot stops 0.4 m short of
    # it (a 0.1 m step, an ordinary step: −1), then the next move west is refused (−2), then the time limit (0).
    rewards, ends = [], []
    for _ in range(3):
        _, r, terminated, truncated, info = env.step(4)
        rewards.append(r)
        ends.append((terminated, truncated))
    assert rewards == [-1.0, -2.0, 0.0]
    assert ends == [(False, False), (False, False), (True, True)]  # the time limit counts as done


def test_step_length_reaches_the_env_and_evaluate():
    trainer = PPOTrainer(PPOConfig(maze="one_room_large_obstacle", hidden=(8,), n_steps=8, step_length=0.3))
    assert trainer.env._world.robot.step_length == 0.3
    rows = evaluate(trainer, 2, epsilon=1.0, paths=True, max_episode_steps=40)
    steps = np.concatenate([np.linalg.norm(np.diff(p, axis=0), axis=1) for p in rows.positions])
    assert steps.max() == pytest.approx(0.3) and steps.max() <= 0.3 + 1e-12


# ---------------------------------------------------------------------------------------------- windows
def test_window_starts_on_a_synthetic_memory():
    dones = np.zeros(15, dtype=bool)
    dones[[3, 10]] = True
    # episode ends 3 and 10 with L = 5: windows from max(0, 3 − 4) = 0 and 10 − 4 = 6; recent: range(15 − 2·5, 15, 5)
    assert window_starts(dones, 5, 2).tolist() == [0, 6, 5, 10]
    # the recent windows never start before 0, and with no episode end there are only recent ones
    assert window_starts(np.zeros(7, dtype=bool), 5, 10).tolist() == [0, 5]


def test_window_minibatches_shuffle_cut_and_expand():
    starts = np.array([0, 6, 5, 10, 12])
    rng = np.random.default_rng(3)
    order = np.array(starts)[np.random.default_rng(3).permutation(5)]
    batches = window_minibatches(starts, 15, 5, 2, rng)
    assert len(batches) == 3  # 5 starts in groups of 2
    expected = [np.concatenate([np.arange(s, min(s + 5, 15)) for s in order[i : i + 2]]) for i in (0, 2, 4)]
    for got, want in zip(batches, expected, strict=True):
        np.testing.assert_array_equal(got, want)
    assert sum(len(b) for b in batches) == 5 + 5 + 5 + 5 + 3  # the window at 12 is cut at the memory's end


def test_carried_positions_keep_the_last_endings_with_the_steps_before_them():
    dones = np.zeros(25, dtype=bool)
    dones[[2, 5, 12, 20]] = True
    assert carried_positions(dones, 2, 3).tolist() == [10, 11, 12, 18, 19, 20]
    assert carried_positions(dones, 8, 3).tolist() == [0, 1, 2, 3, 4, 5, 10, 11, 12, 18, 19, 20]
    overlapping = np.zeros(8, dtype=bool)
    overlapping[[4, 6]] = True
    assert carried_positions(overlapping, 8, 4).tolist() == [1, 2, 3, 4, 5, 6]  # counted once
    early = np.zeros(4, dtype=bool)
    early[1] = True
    assert carried_positions(early, 8, 9).tolist() == [0, 1]
    assert carried_positions(np.zeros(5, dtype=bool), 8, 9).size == 0  # no episode end: nothing is kept
    assert carried_positions(dones, 0, 9).size == 0


def test_padded_rows():
    index, mask = padded_rows([np.array([4, 5, 6]), np.array([], dtype=np.int64), np.array([9])])
    assert index.tolist() == [[4, 5, 6], [0, 0, 0], [9, 0, 0]]
    assert mask.tolist() == [[True, True, True], [False, False, False], [True, False, False]]


# ---------------------------------------------------------------------------------------------- leaky GAE
def _authors_double_loop(rewards, values, dones, gamma, lam):
    """The authors' GAE, written as their double loop: Â_t = Σ_{k=t}^{T−2} (γλ)^{k−t} δ_k, Â_{T−1} = 0."""
    n = len(rewards)
    advantages = np.zeros(n)
    for t in range(n - 1):
        discount, a = 1.0, 0.0
        for k in range(t, n - 1):
            a += discount * (rewards[k] + gamma * values[k + 1] * (1 - int(dones[k])) - values[k])
            discount *= gamma * lam
        advantages[t] = a
    return advantages


def test_leaky_gae_equals_the_direct_double_loop_and_leaks_across_episode_ends():
    rng = np.random.default_rng(0)
    k, n = 3, 17
    rewards, values = rng.normal(size=(k, n)), rng.normal(size=(k, n))
    dones = rng.random((k, n)) < 0.25
    gamma = torch.tensor([[0.99], [0.9], [0.5]], dtype=torch.float64)
    adv, ret = leaky_gae_advantages(
        torch.from_numpy(rewards), torch.from_numpy(values), torch.from_numpy(dones), gamma, 0.95
    )
    for i in range(k):
        expected = _authors_double_loop(rewards[i], values[i], dones[i], float(gamma[i]), 0.95)
        np.testing.assert_allclose(adv[i].numpy(), expected, rtol=1e-12, atol=1e-12)
    assert (adv[:, -1] == 0).all()
    torch.testing.assert_close(ret, adv + torch.from_numpy(values))
    # by hand, T = 3 with an episode end at 0: Â_0 = δ_0 + γλ δ_1 (the next episode's δ leaks in), Â_1 = δ_1
    r, v, d = torch.tensor([1.0, 2.0, 3.0]), torch.tensor([0.5, 0.25, 4.0]), torch.tensor([True, False, False])
    a, _ = leaky_gae_advantages(r, v, d, 0.9, 0.5)
    delta0, delta1 = 1.0 - 0.5, 2.0 + 0.9 * 4.0 - 0.25
    torch.testing.assert_close(a, torch.tensor([delta0 + 0.45 * delta1, delta1, 0.0]))
    episodic, _ = gae_advantages(
        r, v, torch.cat([v[1:], torch.zeros(1)]), d, torch.zeros(3, dtype=torch.bool), 0.9, 0.5
    )
    assert episodic[0] == pytest.approx(delta0)  # the usual GAE cuts at the end instead


# ---------------------------------------------------------------------------------------------- ε rule
def test_authors_epsilon_rule_max_of_the_last_episodes_not_restarted_after_more_than_five():
    s = EpsilonSchedule(thresholds=(1500.0, 750.0, 150.0), window=(4, 5, 5), statistic="max", restart=False,
                        min_episodes=6)  # fmt: skip
    for _ in range(5):
        assert s.update(1000) == 0.9  # the longest of the last 4 is < 1500, but only 5 episodes so far
    assert s.update(1000) == 0.8  # the sixth episode
    for _ in range(4):
        assert s.update(700) == 0.8  # a 1000 is still among the last 5
    assert s.update(700) == 0.5  # the last 5 all < 750
    for length in (100, 100, 100, 100):
        assert s.update(length) == 0.5  # a 700 among the last 5
    assert s.update(2000) == 0.5  # mean of the last 5 would be 480, but the max is what counts
    for _ in range(4):
        assert s.update(100) == 0.5
    assert s.update(100) == 0.2
    # not restarted: with short episodes from the start, the steps come on consecutive episodes
    fast = EpsilonSchedule(thresholds=(1500.0, 750.0, 150.0), window=(4, 5, 5), statistic="max", restart=False,
                           min_episodes=6)  # fmt: skip
    assert [fast.update(100) for _ in range(8)] == [0.9] * 5 + [0.8, 0.5, 0.2]


def _old_rule(lengths, levels=(0.9, 0.8, 0.5, 0.2), thresholds=(500.0, 200.0, 100.0), window=20):
    """The rule before the switches existed: mean of the last ``window`` episodes at the level, restarted."""
    level, recent, out = 0, [], []
    for x in lengths:
        recent = [*recent, int(x)][-window:]
        if level < len(thresholds) and len(recent) == window and np.mean(recent) < thresholds[level]:
            level, recent = level + 1, []
        out.append(levels[level])
    return out


def test_default_epsilon_rule_is_unchanged_by_the_new_options():
    rng = np.random.default_rng(1)
    lengths = (rng.integers(20, 700, size=300) * np.linspace(1.0, 0.1, 300)).astype(int)  # episodes get shorter
    schedule = EpsilonSchedule()
    assert [schedule.update(x) for x in lengths] == _old_rule(lengths)
    assert schedule.level == 3  # it went through every level


def test_per_random_action_decay_multiplies_epsilon_and_a_step_down_never_raises_it():
    s = EpsilonSchedule(levels=(0.9, 0.8), thresholds=(100.0,), window=1, decay=0.5)
    assert s.random_action() == pytest.approx(0.45) and s.random_action() == pytest.approx(0.225)
    assert s.update(10) == pytest.approx(0.225)  # the level 0.8 is above the decayed ε
    s2 = EpsilonSchedule(levels=(0.9, 0.8), thresholds=(100.0,), window=1, decay=0.99)
    s2.random_action()
    assert s2.update(10) == 0.8  # 0.891 > 0.8: the step down applies


def test_trainer_decays_epsilon_after_each_random_action():
    cfg = PPOConfig(
        maze="one_room_large_obstacle", hidden=(8,), n_steps=50, epsilon_levels=(0.9,), epsilon_thresholds=(),
        epsilon_decay=0.97,
    )  # fmt: skip
    trainer = PPOTrainer(cfg)
    trainer._collect_rollout()
    uniforms = _agent_generators(cfg.seed)[1].random((50, 3))  # the rollout's draws, replayed
    eps = 0.9
    for u in uniforms[:, 0]:
        if u < eps:
            eps *= 0.97
    assert trainer.epsilon[0] == pytest.approx(eps, rel=1e-12) and eps < 0.5


# ---------------------------------------------------------------------------------------------- log-probability
def test_random_actions_store_log_one_eighth_or_the_policys_log_probability():
    cfg = PPOConfig(maze="one_room_large_obstacle", hidden=(8,), n_steps=40, epsilon_levels=(0.5,),
                    epsilon_thresholds=())  # fmt: skip
    trainers = {mode: PPOTrainer(replace(cfg, random_action_logp=mode)) for mode in ("policy", "uniform")}
    for t in trainers.values():
        t._collect_rollout()
    explored = _agent_generators(cfg.seed)[1].random((40, 3))[:, 0] < 0.5
    assert 5 < explored.sum() < 35
    policy, uniform = trainers["policy"].buffer, trainers["uniform"].buffer
    np.testing.assert_array_equal(policy.actions, uniform.actions)  # the same run, only the stored number differs
    with torch.no_grad():
        logp = torch.log_softmax(trainers["policy"].net.logits(torch.from_numpy(policy.obs)), -1)[0].numpy()
    by_policy = logp[np.arange(40), policy.actions[0]]
    np.testing.assert_allclose(policy.logp[0], by_policy, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(uniform.logp[0, explored], math.log(1 / 8), rtol=1e-6)
    np.testing.assert_array_equal(uniform.logp[0, ~explored], policy.logp[0, ~explored])


# ---------------------------------------------------------------------------------------------- network, optimiser
def test_torch_initialisation_is_the_draw_of_nn_linear():
    layer = StackedLinear(1, 7, 5)
    layer.reset_parameters_torch_default([torch.Generator().manual_seed(123)])
    torch.manual_seed(123)
    reference = nn.Linear(7, 5)
    assert torch.equal(layer.weight[0], reference.weight.detach().T)
    assert torch.equal(layer.bias[0, 0], reference.bias.detach())
    net = StackedActorCritic(2, 64, (32,), 8, init="torch")
    for stacked in (*net.actor.layers, *net.critic.layers):
        bound = 1 / math.sqrt(stacked.weight.shape[1])
        assert stacked.weight.abs().max() <= bound and stacked.bias.abs().max() <= bound
        assert stacked.bias.abs().min() > 0  # not zero-initialised
    assert not torch.equal(net.actor.layers[0].weight, StackedActorCritic(2, 64, (32,), 8).actor.layers[0].weight)


def test_adam_eps_and_infinite_gradient_norm_leave_the_gradient_alone():
    trainer = PPOTrainer(replace(TINY_FAIRIS, seed=1))
    assert trainer.optimizer.param_groups[0]["eps"] == 1e-8
    params = [torch.zeros(2, 3, requires_grad=True)]
    params[0].grad = torch.tensor([[30.0, -40.0, 0.0], [1e-3, 0.0, 0.0]])
    before = params[0].grad.clone()
    norms = clip_grad_norm_per_agent_(params, torch.tensor([math.inf, math.inf]))
    assert torch.equal(params[0].grad, before) and norms[0] == pytest.approx(50.0)


# ---------------------------------------------------------------------------------------------- the windowed update
def _recording_losses():
    calls = []

    def policy(logp, logp_old, advantages, clip_range):
        calls.append((logp_old.detach().clone(), advantages.detach().clone()))
        return PPOLosses().policy(logp, logp_old, advantages, clip_range)

    return PPOLosses(policy=policy), calls


def test_windowed_update_learns_from_the_windows_of_its_memory_then_carries_the_endings():
    losses, calls = _recording_losses()
    trainer = PPOTrainer(TINY_FAIRIS, losses=losses)
    for _ in range(6):  # a few updates, so that the memory holds carried endings and several episode ends
        trainer.iterate()
    calls.clear()
    trainer._collect_rollout()
    buf = trainer.buffer
    memory = {name: np.concatenate([trainer._memory[0][name], getattr(buf, name)[0]]) for name in trainer._memory[0]}
    dones = memory["terminated"] | memory["truncated"]
    n = len(dones)
    assert dones[:-5].sum() >= 2  # carried episode ends are in the memory
    cfg = TINY_FAIRIS
    starts = window_starts(dones, cfg.window_length, cfg.recent_windows)
    rng = copy.deepcopy(trainer.rngs[0])
    expected = [window_minibatches(starts, n, cfg.window_length, cfg.batch_size, rng) for _ in range(cfg.n_epochs)]
    advantages, _ = leaky_gae_advantages(
        torch.from_numpy(memory["rewards"]), torch.from_numpy(memory["values"]), torch.from_numpy(dones), 0.99, 0.95
    )
    trainer._windows_update()
    assert len(calls) == cfg.n_epochs and all(len(e) == 1 for e in expected)  # one full-batch step per epoch
    for (logp_old, adv), (positions,) in zip(calls, expected, strict=True):
        np.testing.assert_array_equal(logp_old[0].numpy(), memory["logp"][positions])
        np.testing.assert_allclose(adv[0].numpy(), advantages[positions].numpy(), rtol=1e-5, atol=1e-6)  # raw Â
    keep = carried_positions(dones, cfg.carried_endings, cfg.carried_steps)
    for name, array in trainer._memory[0].items():
        np.testing.assert_array_equal(array, memory[name][keep])


def test_windowed_memory_stores_the_values_seen_when_acting():
    trainer = PPOTrainer(TINY_FAIRIS)
    trainer._collect_rollout()
    with torch.no_grad():
        v = trainer.net.value(torch.from_numpy(trainer.buffer.obs))[0].numpy()
    np.testing.assert_allclose(trainer.buffer.values[0], v, rtol=1e-5, atol=1e-6)


def test_a_minibatch_of_repeated_windows_steps_as_if_every_row_ran_through_the_networks():
    """Overlapping windows repeat positions; the networks run once per distinct one and their outputs are repeated.

    The step must equal the one on the repeated rows themselves (up to float32 rounding), for the repeats
    change the loss's weights: a minibatch that dropped them, or mapped rows to the wrong observations, differs.
    """
    trainer = PPOTrainer(replace(TINY_FAIRIS, seed=5))
    rng = np.random.default_rng(0)
    obs = torch.from_numpy(rng.random((6, trainer.net.actor.layers[0].weights[0].shape[0]), dtype=np.float32))
    positions = np.array([0, 1, 2, 3, 1, 2, 3, 4, 5, 3, 4, 5, 5])  # three windows that overlap, and a repeat
    actions = torch.from_numpy(rng.integers(0, 8, 13)).unsqueeze(0)
    logp_old = torch.full((1, 13), math.log(1 / 8))
    advantages = torch.from_numpy(rng.normal(size=(1, 13)).astype(np.float32))
    returns = torch.from_numpy(rng.normal(size=(1, 13)).astype(np.float32))
    distinct, rows = np.unique(positions, return_inverse=True)
    repeated = _Minibatch(obs[positions], actions, logp_old, advantages, returns)
    deduplicated = _Minibatch(obs[distinct], actions, logp_old, advantages, returns, torch.from_numpy(rows))
    dropped = _Minibatch(
        obs[distinct], actions[:, distinct], logp_old[:, distinct], advantages[:, distinct], returns[:, distinct]
    )
    before = [p.detach().clone() for p in trainer.net.parameters()]
    after = {}
    for name, mb in (("repeated", repeated), ("deduplicated", deduplicated), ("dropped", dropped)):
        twin = copy.deepcopy(trainer)
        stats = twin._minibatch_step([mb])[0]
        after[name] = ([p.detach().clone() for p in twin.net.parameters()], stats)
    for a, b in zip(after["repeated"][0], after["deduplicated"][0], strict=True):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-7)
    torch.testing.assert_close(after["repeated"][1], after["deduplicated"][1], rtol=1e-5, atol=1e-6)
    moved = sum(float((a - b).abs().max()) for a, b in zip(after["repeated"][0], before, strict=True))
    off = sum(float((a - b).abs().max()) for a, b in zip(after["dropped"][0], after["repeated"][0], strict=True))
    assert moved > 1e-3 and off > 1e-5  # the step moved the weights, and the repeats' weights matter


def test_fairis_agent_alone_and_in_a_batch_agree():
    """Memories of different lengths are padded to a common one; the padding changes nothing for any agent."""
    alone = PPOTrainer(replace(TINY_FAIRIS, seed=3))
    batch = PPOTrainer([replace(TINY_FAIRIS, seed=s) for s in (0, 3, 4)])
    for _ in range(40):
        alone.iterate()
        batch.iterate()
    e1 = _episodes(alone).drop(columns="agent").reset_index(drop=True)
    e3 = _episodes(batch)
    e3 = e3[e3.agent == 1].drop(columns="agent").reset_index(drop=True)
    assert len(e1) >= 10
    pd.testing.assert_frame_equal(e1, e3, check_exact=False, rtol=1e-5)
    for name, p in alone.net.agent_parameters(0).items():
        torch.testing.assert_close(p, batch.net.agent_parameters(1)[name], rtol=1e-4, atol=1e-6)


def test_leaky_gae_on_the_rollout_buffer_and_the_device_field():
    cfg = PPOConfig(maze="one_room_large_obstacle", hidden=(8,), n_steps=30, max_episode_steps=7, gae="leaky")
    trainer = PPOTrainer(cfg)
    trainer._collect_rollout()
    adv, _, values = trainer._advantages()
    buf = trainer.buffer
    expected = _authors_double_loop(buf.rewards[0], values[0].numpy(), buf.terminated[0] | buf.truncated[0], 0.99, 0.95)
    np.testing.assert_allclose(adv[0].numpy(), expected, rtol=1e-4, atol=1e-5)
    # device="cpu" spelled out is the default, bit for bit
    a, b = PPOTrainer(replace(cfg, device="cpu")), PPOTrainer(cfg)
    a.iterate()
    b.iterate()
    assert all(torch.equal(x, y) for x, y in zip(a.net.parameters(), b.net.parameters(), strict=True))
    assert a.device == torch.device("cpu")
    if not torch.cuda.is_available():
        with pytest.raises(UserError, match="no CUDA GPU"):
            PPOTrainer(replace(cfg, device="cuda"))


def test_fairis_checkpoint_and_resume_keep_the_memory(tmp_path):
    straight = PPOTrainer.from_seeds(TINY_FAIRIS, [0, 2])
    for _ in range(30):
        straight.iterate()
    first = PPOTrainer.from_seeds(TINY_FAIRIS, [0, 2])
    for _ in range(15):
        first.iterate()
    assert all(len(m["rewards"]) > 0 for m in first._memory)  # carried endings are part of the state
    resumed = PPOTrainer.load(first.save(tmp_path / "fairis.pt"))
    for _ in range(15):
        resumed.iterate()
    pd.testing.assert_frame_equal(_episodes(straight), _episodes(resumed), check_exact=True)
    for a, b in zip(straight.net.parameters(), resumed.net.parameters(), strict=True):
        assert torch.equal(a, b)
