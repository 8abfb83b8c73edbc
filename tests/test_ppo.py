"""PPO (hrl_teach.deep.ppo): network sizes, batching over agents, exploration, bootstrapping, resume, learning."""

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
import torch

import hrl_teach.deep.ppo as ppo
from hrl_teach.deep.ppo import (
    EpsilonSchedule,
    PPOConfig,
    PPOTrainer,
    evaluate,
    explore_or_sample,
)
from hrl_teach.deep.ppo_networks import (
    MODEL_SIZES,
    PAPER_PARAMETER_COUNTS,
    StackedActorCritic,
    actor_critic_parameter_count,
    clip_grad_norm_per_agent_,
)
from hrl_teach.envs.continuous import ContinuousMaze
from hrl_teach.envs.mazes import get_maze
from hrl_teach.metrics import PPOStopping, convergence_time


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    """Small matrices: one thread is faster, and fair to the other tests sharing the machine."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


#: A tiny agent on the small maze with a short horizon: episodes end (by truncation) within a rollout.
TINY = PPOConfig(
    maze="one_room_large_obstacle",
    hidden=(16, 16),
    n_steps=64,
    batch_size=16,
    n_epochs=2,
    max_episode_steps=25,
    learning_rate=1e-3,
)


# ---------------------------------------------------------------------------------------------- networks
@pytest.mark.parametrize("name", ["V1", "V2", "V3", "V4"])
def test_parameter_counts_are_the_papers(name):
    hidden = MODEL_SIZES[name]
    net = StackedActorCritic(2, 1024, hidden, 8)
    assert net.parameters_per_agent() == PAPER_PARAMETER_COUNTS[name] == actor_critic_parameter_count(1024, hidden)
    # The same structure written with nn.Linear (as Stable-Baselines3 builds it) has the same count.
    layers = [torch.nn.Linear(a, b) for a, b in zip((1024, *hidden), (*hidden, 8), strict=True)]
    layers += [torch.nn.Linear(a, b) for a, b in zip((1024, *hidden), (*hidden, 1), strict=True)]
    assert sum(p.numel() for layer in layers for p in layer.parameters()) == PAPER_PARAMETER_COUNTS[name]


def test_paper_network_is_1024_256_512_512_with_separate_actor_and_critic():
    net = StackedActorCritic(1, 1024)
    assert [tuple(layer.weight.shape[1:]) for layer in net.actor.layers] == [
        (1024, 256),
        (256, 512),
        (512, 512),
        (512, 8),
    ]
    assert [tuple(layer.weight.shape[1:]) for layer in net.critic.layers][-1] == (512, 1)
    assert net.parameters_per_agent() == 1_317_897


def test_stacked_network_is_k_independent_networks():
    """Agent k's slice is what it would be alone (own generator), and its outputs use only its slice."""
    seeds = [5, 6, 7]
    batch = StackedActorCritic(3, 10, (6, 4), 8, [torch.Generator().manual_seed(s) for s in seeds])
    alone = StackedActorCritic(1, 10, (6, 4), 8, [torch.Generator().manual_seed(7)])
    for name, p in alone.agent_parameters(0).items():
        assert torch.equal(batch.agent_parameters(2)[name], p)
    x = torch.randn(3, 5, 10)
    assert torch.equal(batch.logits(x)[2:], alone.logits(x[2:]))  # the same bits, not only close
    assert torch.equal(batch.value(x)[2:], alone.value(x[2:]))
    # By hand with plain matrix products: ReLU between layers, none after the last.
    w = [layer.weight[0] for layer in alone.critic.layers]
    b = [layer.bias[0, 0] for layer in alone.critic.layers]
    h = torch.relu(x[2] @ w[0] + b[0])
    h = torch.relu(h @ w[1] + b[1])
    torch.testing.assert_close(alone.value(x[2:])[0], (h @ w[2] + b[2]).squeeze(-1))
    # The policy starts nearly uniform (output gain 0.01).
    assert torch.softmax(alone.logits(x[2:]), -1).max() < 0.2


def test_per_agent_gradient_clipping_equals_torch_clipping_of_each_agent_alone():
    g = torch.Generator().manual_seed(0)
    params = [torch.zeros(3, 4, 5, requires_grad=True), torch.zeros(3, 1, 5, requires_grad=True)]
    for p, scale in zip(params, (1.0, 0.1), strict=True):
        p.grad = torch.randn(p.shape, generator=g) * scale * torch.tensor([0.01, 1.0, 100.0]).view(3, 1, 1)
    alone = [[p.grad[k].clone().requires_grad_() for p in params] for k in range(3)]
    max_norm = torch.tensor([0.5, 0.5, 1.0])
    norms = clip_grad_norm_per_agent_(params, max_norm)
    for k in range(3):
        copies = [torch.zeros_like(a, requires_grad=True) for a in alone[k]]
        for c, a in zip(copies, alone[k], strict=True):
            c.grad = a.detach().clone()
        expected_norm = torch.nn.utils.clip_grad_norm_(copies, float(max_norm[k]))
        torch.testing.assert_close(norms[k], expected_norm)
        for p, c in zip(params, copies, strict=True):
            torch.testing.assert_close(p.grad[k], c.grad)
    assert norms[0] < 0.5 and torch.equal(params[0].grad[0], alone[0][0].detach())  # small gradient: untouched


def test_one_adam_over_stacked_parameters_equals_independent_adams():
    """Adam is elementwise: stacking agents and summing their losses changes nothing for any agent."""
    g = torch.Generator().manual_seed(1)
    targets = torch.randn(3, 4, generator=g)
    stacked = torch.zeros(3, 4, requires_grad=True)
    singles = [torch.zeros(4, requires_grad=True) for _ in range(3)]
    opt = torch.optim.Adam([stacked], lr=0.1, eps=1e-5, fused=True)
    opts = [torch.optim.Adam([s], lr=0.1, eps=1e-5) for s in singles]
    weights = torch.tensor([1.0, 10.0, 0.1])  # very different loss scales per agent
    for _ in range(5):
        opt.zero_grad()
        (weights * ((stacked - targets) ** 3).abs().sum(1)).sum().backward()
        opt.step()
        for k, (s, o) in enumerate(zip(singles, opts, strict=True)):
            o.zero_grad()
            (weights[k] * ((s - targets[k]) ** 3).abs().sum()).backward()
            o.step()
    for k in range(3):
        torch.testing.assert_close(stacked.detach()[k], singles[k].detach())


# ---------------------------------------------------------------------------------------------- exploration
def test_explore_or_sample_by_hand_and_in_distribution():
    probs = np.array([[0.1, 0.2, 0.7]])
    eps0 = np.array([0.0])
    for u, expected in [(0.05, 0), (0.25, 1), (0.95, 2), (0.999999, 2)]:
        assert explore_or_sample(probs, eps0, np.array([[0.5, 0.0, u]]))[0] == expected
    # explore (u0 < ε): the action is ⌊u1·A⌋ whatever π says
    assert explore_or_sample(probs, np.array([0.3]), np.array([[0.29, 0.4, 0.95]]))[0] == 1
    assert explore_or_sample(probs, np.array([0.3]), np.array([[0.31, 0.4, 0.95]]))[0] == 2
    # Frequencies: with ε = 0.5, P(a) = 0.5/3 + 0.5·π(a)
    rng = np.random.default_rng(0)
    n = 60_000
    actions = explore_or_sample(np.repeat(probs, n, 0), np.full(n, 0.5), rng.random((n, 3)))
    freq = np.bincount(actions, minlength=3) / n
    np.testing.assert_allclose(freq, 0.5 / 3 + 0.5 * probs[0], atol=0.01)


def test_epsilon_schedule_steps_down_with_shorter_episodes_and_never_up():
    s = EpsilonSchedule()  # 0.9 → 0.8 → 0.5 → 0.2 at mean lengths 500, 200, 100 over 20 episodes
    assert s.epsilon == 0.9
    for _ in range(19):
        assert s.update(100) == 0.9  # short, but the window is not full yet
    assert s.update(100) == 0.8  # 20 episodes, mean 100 < 500
    for _ in range(19):
        assert s.update(150) == 0.8  # the window restarted at the new level
    assert s.update(150) == 0.5  # mean 150 < 200
    for _ in range(40):
        assert s.update(1000) == 0.5  # long episodes never raise ε again
    # The decision is on the mean of the window: with n episodes of 40 among the last 20 (the rest 1000), the
    # mean (40n + 1000(20 − n))/20 first drops below 100 at n = 19, not when all 20 are short.
    for _ in range(18):
        assert s.update(40) == 0.5
    assert s.update(40) == 0.2
    for _ in range(30):
        assert s.update(1000) == 0.2  # the last level stays


def test_epsilon_schedule_mean_not_max_and_validation():
    s = EpsilonSchedule(levels=(1.0, 0.0), thresholds=(50.0,), window=4)
    for length in (10, 10, 10, 160):  # mean 47.5 < 50 although one episode was long
        s.update(length)
    assert s.epsilon == 0.0
    with pytest.raises(ValueError, match="one threshold fewer"):
        EpsilonSchedule(levels=(0.9, 0.5), thresholds=(100.0, 50.0))
    with pytest.raises(ValueError, match="must not increase"):
        EpsilonSchedule(levels=(0.5, 0.9), thresholds=(100.0,))
    with pytest.raises(ValueError, match="epsilon"):
        PPOConfig(epsilon_levels=(0.9, 1.5), epsilon_thresholds=(100.0,))


# ---------------------------------------------------------------------------------------------- bootstrapping
def _replay_observations(config, actions):
    """Replay one agent's actions in a fresh single env: (obs before each step, obs after it, terminated, truncated)."""
    env = ContinuousMaze(config.maze, reward=config.reward, max_episode_steps=config.max_episode_steps)
    obs, _ = env.reset()
    before, after, term, trunc = [], [], [], []
    for a in actions:
        before.append(obs)
        obs, _, te, tr, _ = env.step(int(a))
        after.append(obs)
        term.append(te)
        trunc.append(tr)
        if te or tr:
            obs, _ = env.reset()
    return np.array(before), np.array(after), np.array(term), np.array(trunc)


def test_truncation_bootstraps_from_the_final_observation():
    cfg = replace(TINY, max_episode_steps=7, n_steps=20, epsilon_levels=(1.0,), epsilon_thresholds=())
    trainer = PPOTrainer(cfg)
    trainer._collect_rollout()
    buf = trainer.buffer
    before, after, term, trunc = _replay_observations(cfg, buf.actions[0])
    np.testing.assert_array_equal(buf.obs[0], before)
    np.testing.assert_array_equal(buf.truncated[0], trunc)
    assert np.flatnonzero(trunc).tolist() == [6, 13] and not term.any()
    with torch.no_grad():
        v_after = trainer.net.value(torch.from_numpy(after[None].astype(np.float32)))[0].numpy()
    # the stored bootstrap is V(final observation) at the truncations, nothing elsewhere
    np.testing.assert_allclose(buf.bootstrap[0, trunc], v_after[trunc], rtol=1e-5, atol=1e-6)
    assert (buf.bootstrap[0, ~trunc] == 0).all()
    adv, ret, values = trainer._advantages()
    v = values[0].numpy()
    r = buf.rewards[0]
    g = cfg.gamma
    # at a truncation the recursion is cut but the bootstrap is kept: Â_t = r_t + γ V(final obs) − V(s_t)
    np.testing.assert_allclose(adv[0, 6].item(), r[6] + g * v_after[6] - v[6], rtol=1e-5)
    # the step before it chains into it: Â_5 = δ_5 + γλ Â_6, with V(s_6) as the next value
    delta5 = r[5] + g * v[6] - v[5]
    np.testing.assert_allclose(adv[0, 5].item(), delta5 + g * cfg.gae_lambda * adv[0, 6].item(), rtol=1e-5)
    # the last step bootstraps from V of the observation the next rollout starts from
    with torch.no_grad():
        v_next = trainer.net.value(torch.from_numpy(trainer.obs[:, None]))[0, 0].item()
    assert not trunc[19]
    np.testing.assert_allclose(adv[0, 19].item(), r[19] + g * v_next - v[19], rtol=1e-5)


def test_fairis_time_limit_is_terminal_so_nothing_is_bootstrapped():
    cfg = replace(TINY, reward="fairis", max_episode_steps=7, n_steps=10, epsilon_levels=(1.0,), epsilon_thresholds=())
    trainer = PPOTrainer(cfg)
    trainer._collect_rollout()
    buf = trainer.buffer
    assert buf.terminated[0, 6] and buf.truncated[0, 6] and buf.bootstrap[0, 6] == 0
    adv, _, values = trainer._advantages()
    np.testing.assert_allclose(adv[0, 6].item(), buf.rewards[0, 6] - values[0, 6].item(), rtol=1e-5)


# ---------------------------------------------------------------------------------------------- batching
def _params(trainer, k):
    return trainer.net.agent_parameters(k)


def test_an_agent_alone_and_in_a_batch_of_five_agree():
    """Seed 3 alone, and seed 3 among four others (two of them with other settings): the same run."""
    alone = PPOTrainer(replace(TINY, seed=3))
    others = [replace(TINY, seed=0, clip_range=0.1), replace(TINY, seed=1, gamma=0.9)]
    batch = PPOTrainer([*others, replace(TINY, seed=3), replace(TINY, seed=4), replace(TINY, seed=5, ent_coef=0.1)])
    r1 = alone.advance(4 * alone.configs[0].n_steps).results()
    r5 = batch.advance(4 * batch.configs[0].n_steps).results()
    e1 = r1.episodes.drop(columns="agent").reset_index(drop=True)
    e5 = r5.episodes[r5.episodes.agent == 2].drop(columns="agent").reset_index(drop=True)
    assert len(e1) >= 8  # episodes ended, at truncations, inside the rollouts
    pd.testing.assert_frame_equal(e1, e5, check_exact=False, rtol=1e-5)
    u1 = r1.extras["updates"].drop(columns="agent").reset_index(drop=True)
    u5 = r5.extras["updates"][r5.extras["updates"].agent == 2].drop(columns="agent").reset_index(drop=True)
    pd.testing.assert_frame_equal(u1, u5, check_exact=False, rtol=1e-4, atol=1e-6)
    p1, p5 = _params(alone, 0), _params(batch, 2)
    for name in p1:
        torch.testing.assert_close(p1[name], p5[name], rtol=1e-5, atol=1e-6)
    # ... and the agents of the batch really are different runs
    assert not torch.equal(_params(batch, 0)["actor.layers.0.weight"], p5["actor.layers.0.weight"])


def test_same_seed_same_results_and_agents_in_a_batch_differ():
    a, b = PPOTrainer.from_seeds(TINY, [0, 1]), PPOTrainer.from_seeds(TINY, [0, 1])
    r_a, r_b = a.advance(2 * a.configs[0].n_steps).results(), b.advance(2 * b.configs[0].n_steps).results()
    pd.testing.assert_frame_equal(r_a.episodes, r_b.episodes, check_exact=True)
    pd.testing.assert_frame_equal(r_a.extras["updates"], r_b.extras["updates"], check_exact=True)
    assert not np.array_equal(a.buffer.actions[0], a.buffer.actions[1])  # two seeds, two different runs


def test_checkpoint_and_resume_give_the_same_result(tmp_path):
    straight = PPOTrainer.from_seeds(TINY, [0, 7])
    r_straight = straight.advance(4 * straight.configs[0].n_steps).results()
    first = PPOTrainer.from_seeds(TINY, [0, 7])
    first.advance(2 * first.configs[0].n_steps)
    path = first.save(tmp_path / "ppo.pt")
    del first
    resumed = PPOTrainer.load(path)
    r_resumed = resumed.advance(2 * resumed.configs[0].n_steps).results()
    pd.testing.assert_frame_equal(r_straight.episodes, r_resumed.episodes, check_exact=True)
    pd.testing.assert_frame_equal(r_straight.extras["updates"], r_resumed.extras["updates"], check_exact=True)
    pd.testing.assert_frame_equal(r_straight.agents, r_resumed.agents, check_exact=True)
    for k in range(2):
        for name, p in _params(straight, k).items():
            assert torch.equal(p, _params(resumed, k)[name])


def test_stopped_agent_keeps_its_parameters_and_its_records_end_at_the_stop():
    # agent 0 stops at its step cap (after its first episode that reaches 100 steps); agent 1 runs on
    trainer = PPOTrainer([replace(TINY, seed=0, step_cap=100), replace(TINY, seed=1)])
    trainer.advance(2 * trainer.configs[0].n_steps)
    frozen = _params(trainer, 0)
    result = trainer.advance(3 * trainer.configs[0].n_steps).results()
    for name, p in _params(trainer, 0).items():
        assert torch.equal(p, frozen[name])
    s = result.agents.set_index("agent")
    assert s.loc[0, "stopped"] and not s.loc[0, "converged"] and s.loc[0, "convergence_steps"] == 100
    assert not s.loc[1, "stopped"] and "step_cap" in s.columns  # the field that differs is listed
    e0 = result.episodes[result.episodes.agent == 0]
    assert e0.total_steps.iloc[-1] == 100 and len(e0) == 4
    updates = result.extras["updates"]
    assert updates[updates.agent == 0].iteration.max() == 2  # no update rows after the stop
    assert updates[updates.agent == 1].iteration.max() == 5


def test_batch_settings_that_must_be_shared_are_refused():
    with pytest.raises(ValueError, match="must share PPOConfig.maze"):
        PPOTrainer([TINY, replace(TINY, maze="four_rooms")])
    with pytest.raises(ValueError, match="must share PPOConfig.learning_rate"):
        PPOTrainer([TINY, replace(TINY, learning_rate=1e-4)])
    with pytest.raises(ValueError, match="batch_size"):
        PPOConfig(batch_size=0)


# ---------------------------------------------------------------------------------------------- metrics
def test_episode_metrics_are_the_ppo_rule_applied_to_the_episode_lengths():
    # A 15-step horizon: every episode is truncated at 15 < 50 steps, so the PPO rule converges after 20 episodes
    # (which is why the horizon must exceed the rule's threshold for the rule to mean anything).
    trainer = PPOTrainer.from_seeds(replace(TINY, max_episode_steps=15), [2])
    result = trainer.advance(10 * trainer.configs[0].n_steps).results()
    assert trainer.finished and trainer.iteration == 5  # 20 × 15 = 300 steps: stopped inside the fifth rollout of 64
    e = result.episodes
    assert list(e.episode) == list(range(20)) and (e.length == 15).all() and e.truncated.all()
    np.testing.assert_array_equal(e.total_steps, np.cumsum(e.length))
    np.testing.assert_array_equal(e.best_length, np.minimum.accumulate(e.length))
    assert (e.best_at_step == 15).all()  # the first 15-step episode stays the best
    assert convergence_time(e.length, PPOStopping(step_cap=TINY.step_cap)) == (300, True)
    s = result.agents.iloc[0]
    assert s.converged and s.stopped and s.convergence_steps == 300 and s.best_length == 15 and s.episodes == 20
    updates = result.extras["updates"]
    assert set(updates.columns) >= {"policy_loss", "value_loss", "entropy", "approx_kl", "explained_variance"}


# ---------------------------------------------------------------------------------------------- learning
def test_ppo_learns_the_large_obstacle_room():
    """~20k steps of a small network; its policy (sampled, no ε) against the random policy, measured here.

    Measured while writing this test, seeds 0–4: the random policy needs 580–775 steps on
    average, the learnt policy 82–154 (0.14–0.24 of random); the same agent with the
    advantage's sign flipped learns to avoid the goal and runs into the time limit (1000,
    1.3–1.7× random, next test). The bound, half the random policy's mean, leaves a wide
    margin on both sides.
    """
    cfg = PPOConfig(maze="one_room_large_obstacle", hidden=(64, 64), n_steps=512, batch_size=64, learning_rate=1e-3)
    trainer = PPOTrainer(cfg)
    random_policy = evaluate(trainer, 20, epsilon=1.0).length.mean()
    trainer.advance(40 * trainer.configs[0].n_steps)
    learnt = evaluate(trainer, 20).length.mean()
    assert learnt < 0.5 * random_policy, (learnt, random_policy)


def test_sign_flipped_advantages_fail_the_learning_bound():
    """The learning test's bound would catch a sign error (run short: the broken agent degrades fast)."""
    gae = ppo.gae_advantages

    def flipped(*args, **kwargs):
        advantages, returns = gae(*args, **kwargs)
        return -advantages, returns

    cfg = PPOConfig(maze="one_room_large_obstacle", hidden=(64, 64), n_steps=512, batch_size=64, learning_rate=1e-3)
    trainer = PPOTrainer(cfg, losses=ppo.PPOLosses(gae=flipped))
    random_policy = evaluate(trainer, 20, epsilon=1.0).length.mean()
    trainer.advance(20 * trainer.configs[0].n_steps)
    assert evaluate(trainer, 10).length.mean() > 0.5 * random_policy


# ---------------------------------------------------------------------------------------------- own losses
def test_own_loss_functions_are_used_and_equal_ones_train_identically():
    from hrl_teach.deep import PPOLosses
    from hrl_teach.deep import ppo_losses as L

    calls = {"gae": 0, "policy": 0}

    def my_gae(*args):
        calls["gae"] += 1
        return L.gae_advantages(*args)

    def my_policy(*args):
        calls["policy"] += 1
        return L.clipped_policy_loss(*args)

    library = PPOTrainer.from_seeds(TINY, [0, 1])
    mine = PPOTrainer.from_seeds(TINY, [0, 1], losses=PPOLosses(gae=my_gae, policy=my_policy))
    library.advance(2 * library.configs[0].n_steps)
    mine.advance(2 * mine.configs[0].n_steps)
    assert calls["gae"] == 2 * 2  # once per agent and iteration (agent by agent: batch invariance)
    assert calls["policy"] == 2 * 2 * TINY.n_epochs * (TINY.n_steps // TINY.batch_size)  # per agent and minibatch
    for a, b in zip(library.net.parameters(), mine.net.parameters(), strict=True):
        assert torch.equal(a, b)

    def td_only(rewards, values, next_values, terminated, truncated, gamma, lam):
        return L.gae_advantages(rewards, values, next_values, terminated, truncated, gamma, 0.0)

    other = PPOTrainer.from_seeds(TINY, [0, 1], losses=PPOLosses(gae=td_only))
    other.advance(2 * other.configs[0].n_steps)
    assert not all(torch.equal(a, b) for a, b in zip(library.net.parameters(), other.net.parameters(), strict=True))
    with pytest.raises(TypeError, match="PPOLosses of callables"):
        PPOTrainer(TINY, losses=PPOLosses(gae="not a function"))
    with pytest.raises(TypeError, match="PPOLosses of callables"):
        PPOTrainer(TINY, losses={"gae": my_gae})


def test_evaluate_records_paths_that_follow_the_robot():
    trainer = PPOTrainer.from_seeds(TINY, [0, 1])
    without = evaluate(trainer, 3, epsilon=1.0, seed=4)
    rows = evaluate(trainer, 3, epsilon=1.0, seed=4, paths=True)
    pd.testing.assert_frame_equal(without, rows.drop(columns="positions"))  # recording changes nothing
    start = np.array(get_maze(TINY.maze).start)
    for _, row in rows.iterrows():
        path = row["positions"]
        assert path.shape == (row["length"] + 1, 2)
        np.testing.assert_allclose(path[0], start)
        steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
        assert steps.max() <= 0.5 + 1e-9  # one move at most 0.5 m
        if row["at_goal"]:
            assert np.linalg.norm(path[-1] - np.array(get_maze(TINY.maze).goal)) < get_maze(TINY.maze).goal_radius
