"""The exercises of notebook 08 (PPO): each check accepts the reference and correct solutions written differently,
names each known mistake with its own message, insists on a differentiable loss, and the checked functions train the
library's PPOTrainer as its own do."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from homework_helpers import assert_registered, case_tags, cases_twice

from hrl_teach import homework as hw
from hrl_teach.deep import ppo, ppo_losses
from hrl_teach.deep.ppo import PPOConfig, PPOLosses, PPOTrainer
from hrl_teach.homework.exercises import ppo as ex

NAMES = ["gae_advantages", "clipped_policy_loss", "normalize_advantages"]


@pytest.fixture(autouse=True)
def _one_thread():
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def _t(*values):
    return torch.tensor(values, dtype=torch.float64)


def _flags(*values):
    return torch.tensor(values, dtype=torch.bool)


# =========================================================================== the registry
def test_registered_with_checkers_and_the_notebook():
    assert_registered(NAMES, ex, "notebooks/08_ppo.ipynb")


def test_the_references_are_the_library_functions_the_trainer_calls():
    for name in NAMES:
        assert hw.reference(name) is getattr(ppo_losses, name) is getattr(ppo, name)


def test_the_diagnostics_asked_for_are_there():
    names = {n: {d.name for d in hw.get_exercise(n).diagnostics} for n in NAMES}
    assert {
        "no_reset_at_episode_end",
        "bootstrapped_terminal",
        "truncation_as_termination",
        "no_lambda",
        "forward_recursion",
    } <= names["gae_advantages"]
    assert {"max_instead_of_min", "clipped_advantage", "wrong_sign", "clipped_log_ratio", "no_mean"} <= names[
        "clipped_policy_loss"
    ]
    assert {"population_std", "not_centred", "single_sample_nan"} <= names["normalize_advantages"]


@pytest.mark.parametrize("name", NAMES)
def test_cases_are_small_deterministic_and_include_the_edge_cases(name):
    for case in cases_twice(name):
        for key, value in case.kwargs.items():
            if isinstance(value, torch.Tensor):
                assert value.shape[-1] <= 8 and value.numel() <= 16, (name, case.label, key)
    tags = case_tags(name)
    wanted = {
        "gae_advantages": {"terminated", "truncated", "terminated and truncated", "λ = 0", "λ = 1", "batched"},
        "clipped_policy_loss": {"ratio 1", "zero advantages", "Â > 0", "Â < 0", "batched"},
        "normalize_advantages": {"single sample", "constant", "batched", "large eps", "default eps"},
    }[name]
    assert wanted <= tags, (name, tags)


def test_gae_cases_are_rollouts_as_the_trainer_builds_them():
    """Within an episode next_values[t] = values[t + 1]; after a truncation V(final obs) differs from it."""
    exercise = hw.get_exercise("gae_advantages")
    truncations = 0
    for case in exercise.make_cases(np.random.default_rng(exercise.seed)):
        values, next_values = case.kwargs["values"], case.kwargs["next_values"]
        done = case.kwargs["terminated"] | case.kwargs["truncated"]
        inside = ~done[..., :-1]
        torch.testing.assert_close(next_values[..., :-1][inside], values[..., 1:][inside])
        cut = case.kwargs["truncated"][..., :-1] & ~case.kwargs["terminated"][..., :-1]
        assert (next_values[..., :-1][cut] != values[..., 1:][cut]).all()
        truncations += int(cut.sum())
    assert truncations >= 4


def test_loss_cases_have_ratios_on_both_sides_of_the_clip_for_both_signs():
    exercise = hw.get_exercise("clipped_policy_loss")
    corners = set()
    for case in exercise.make_cases(np.random.default_rng(exercise.seed)):
        assert case.kwargs["logp"].requires_grad and not case.kwargs["logp_old"].requires_grad
        ratio = torch.exp(case.kwargs["logp"] - case.kwargs["logp_old"]).detach()
        eps = torch.as_tensor(case.kwargs["clip_range"], dtype=ratio.dtype)
        advantages = case.kwargs["advantages"]
        for side, mask in (("above", ratio > 1 + eps), ("below", ratio < 1 - eps)):
            for sign, positive in (("+", advantages > 0), ("-", advantages < 0)):
                if (mask & positive).any():
                    corners.add((side, sign))
    assert corners == {("above", "+"), ("above", "-"), ("below", "+"), ("below", "-")}


# =========================================================================== the references, by hand
def test_gae_by_hand():
    gamma, lam = 0.9, 0.5
    rewards, values = _t(1.0, 2.0, 3.0), _t(0.5, 1.0, 1.5)
    next_values = _t(1.0, 1.5, 4.0)
    none = _flags(False, False, False)
    adv, ret = hw.reference("gae_advantages")(rewards, values, next_values, none, none, gamma, lam)
    d = [1 + 0.9 * 1.0 - 0.5, 2 + 0.9 * 1.5 - 1.0, 3 + 0.9 * 4.0 - 1.5]
    a2 = d[2]
    a1 = d[1] + 0.45 * a2
    a0 = d[0] + 0.45 * a1
    torch.testing.assert_close(adv, _t(a0, a1, a2))
    torch.testing.assert_close(ret, adv + values)
    # the goal at step 1: no bootstrap there, and the trace stops
    term = _flags(False, True, False)
    adv, _ = hw.reference("gae_advantages")(rewards, values, next_values, term, none, gamma, lam)
    torch.testing.assert_close(adv, _t(d[0] + 0.45 * (2 - 1.0), 2 - 1.0, d[2]))
    # the time limit at step 1: bootstrap from next_values[1] = V(final obs), and the trace stops
    adv, _ = hw.reference("gae_advantages")(rewards, values, next_values, none, term, gamma, lam)
    torch.testing.assert_close(adv, _t(d[0] + 0.45 * d[1], d[1], d[2]))


def test_gae_lambda_0_is_td_and_lambda_1_is_monte_carlo():
    rng = np.random.default_rng(3)
    rewards, values = torch.from_numpy(rng.normal(size=6)), torch.from_numpy(rng.normal(size=6))
    next_values = torch.cat([values[1:], torch.zeros(1)])
    terminated, truncated = _flags(*[False] * 5, True), _flags(*[False] * 6)
    gamma = 0.95
    td, _ = hw.reference("gae_advantages")(rewards, values, next_values, terminated, truncated, gamma, 0.0)
    torch.testing.assert_close(td, rewards + gamma * next_values * (~terminated) - values)
    mc, returns = hw.reference("gae_advantages")(rewards, values, next_values, terminated, truncated, gamma, 1.0)
    g = [sum(gamma**k * rewards[t + k].item() for k in range(6 - t)) for t in range(6)]
    torch.testing.assert_close(returns, torch.tensor(g, dtype=torch.float64))
    torch.testing.assert_close(mc, returns - values)


def test_clipped_loss_by_hand():
    logp_old = _t(-1.0, -1.0, -1.0, -1.0)
    ratio = _t(1.5, 0.5, 1.5, 0.5)
    advantages = _t(1.0, 1.0, -1.0, -1.0)
    logp = (logp_old + torch.log(ratio)).requires_grad_(True)
    loss = hw.reference("clipped_policy_loss")(logp, logp_old, advantages, 0.2)
    # min(ρÂ, clip(ρ)Â): 1.2 (capped), 0.5 (kept), −1.5 (kept), −0.8 (capped)
    assert loss.item() == pytest.approx(-(1.2 + 0.5 - 1.5 - 0.8) / 4)
    (grad,) = torch.autograd.grad(loss, logp)
    torch.testing.assert_close(grad, _t(0.0, -0.5, 1.5, 0.0) / 4)  # zero where clipped: ∂(−ρÂ/4)/∂logp elsewhere


def test_normalisation_by_hand():
    out = hw.reference("normalize_advantages")(_t(1.0, 2.0, 3.0), 0.0)
    torch.testing.assert_close(out, _t(-1.0, 0.0, 1.0))  # sample std of (1, 2, 3) is 1
    torch.testing.assert_close(hw.reference("normalize_advantages")(_t(4.0), 1e-8), _t(0.0))


# =========================================================================== as students write them
def gae_numpy(rewards, values, next_values, terminated, truncated, gamma, lam):
    """Correct, in NumPy, with its own loop over agents; returns NumPy arrays."""
    r, v, nv = (np.atleast_2d(x.numpy()) for x in (rewards, values, next_values))
    term, trunc = np.atleast_2d(terminated.numpy()), np.atleast_2d(truncated.numpy())
    g = np.broadcast_to(np.asarray(gamma, dtype=float).reshape(-1, 1), (r.shape[0], 1))
    lam_ = np.broadcast_to(np.asarray(lam, dtype=float).reshape(-1, 1), (r.shape[0], 1))
    adv = np.zeros_like(r)
    for k in range(r.shape[0]):
        last = 0.0
        for t in range(r.shape[1] - 1, -1, -1):
            target = r[k, t] if term[k, t] else r[k, t] + g[k, 0] * nv[k, t]
            if term[k, t] or trunc[k, t]:
                last = 0.0
            last = target - v[k, t] + g[k, 0] * lam_[k, 0] * last
            adv[k, t] = last
    shape = rewards.shape
    return adv.reshape(shape), (adv + v).reshape(shape)


def gae_torch_where(rewards, values, next_values, terminated, truncated, gamma, lam):
    deltas = rewards + gamma * torch.where(terminated, 0.0, next_values) - values
    decay = torch.where(terminated | truncated, 0.0, gamma * lam * torch.ones_like(rewards))
    advantages = torch.zeros_like(rewards)
    last = torch.zeros_like(rewards[..., 0])
    for t in range(rewards.shape[-1] - 1, -1, -1):
        last = deltas[..., t] + decay[..., t] * last
        advantages[..., t] = last
    return advantages, advantages + values


def loss_torch_where(logp, logp_old, advantages, clip_range):
    ratio = (logp - logp_old).exp()
    capped = torch.where(advantages >= 0, ratio.clamp(max=1 + clip_range), ratio.clamp(min=1 - clip_range))
    return -(capped * advantages).mean(dim=-1)


def normalise_by_hand(advantages, eps=1e-8):
    n = advantages.shape[-1]
    centred = advantages - advantages.sum(-1, keepdim=True) / n
    if n == 1:
        return centred
    std = ((centred**2).sum(-1, keepdim=True) / (n - 1)).sqrt()
    return centred / (std + eps)


def test_correct_solutions_written_differently_pass():
    assert hw.check(gae_numpy, "gae_advantages").passed
    assert hw.check(gae_torch_where, "gae_advantages").passed
    assert hw.check(loss_torch_where, "clipped_policy_loss").passed
    assert hw.check(normalise_by_hand, "normalize_advantages").passed


def test_a_loss_computed_in_numpy_is_told_it_has_no_gradient():
    def clipped_policy_loss(logp, logp_old, advantages, clip_range):  # right values, no graph
        ratio = np.exp(logp.detach().numpy() - logp_old.numpy())
        eps = np.asarray(clip_range)
        a = advantages.numpy()
        return -np.minimum(ratio * a, np.clip(ratio, 1 - eps, 1 + eps) * a).mean(-1)

    result = hw.check(clipped_policy_loss)
    assert result.diagnostic == "no_gradient"
    assert result.message.startswith("Returned a loss without a gradient.")
    detached = hw.check(lambda *a: ppo_losses.clipped_policy_loss(*a).detach(), "clipped_policy_loss")
    assert detached.diagnostic == "no_gradient"


def test_a_loss_without_gradient_and_a_wrong_shape_is_told_about_the_gradient_first():
    def clipped_policy_loss(logp, logp_old, advantages, clip_range):
        return float(ppo_losses.clipped_policy_loss(logp, logp_old, advantages, clip_range).detach().mean())

    result = hw.check(clipped_policy_loss)
    assert not result.passed and result.message.startswith("Returned a loss without a gradient.")


def test_gae_that_treats_the_time_limit_as_the_goal():
    def gae_advantages(rewards, values, next_values, terminated, truncated, gamma, lam):
        done = (terminated | truncated).to(rewards.dtype)
        deltas = rewards + gamma * (1 - done) * next_values - values
        decay = gamma * lam * (1 - done)
        advantages = torch.zeros_like(rewards)
        last = 0.0
        for t in reversed(range(rewards.shape[-1])):
            last = deltas[..., t] + decay[..., t] * last
            advantages[..., t] = last
        return advantages, advantages + values

    result = hw.check(gae_advantages)
    assert result.diagnostic == "truncation_as_termination"
    assert result.message.startswith("Treated truncation as termination.")


def test_gae_on_bool_arithmetic_says_where():
    def gae_advantages(rewards, values, next_values, terminated, truncated, gamma, lam):
        deltas = rewards + gamma * (1 - terminated) * next_values - values  # bool tensors do not subtract
        return deltas, deltas + values

    result = hw.check(gae_advantages)
    assert result.status == "error" and "bool" in result.message


def test_gae_that_slices_before_broadcasting_gamma_fails_on_the_batch():
    """γ of shape (K, 1) against a slice [..., t] of shape (K,) broadcasts to (K, K): only the batched case breaks."""

    def gae_advantages(rewards, values, next_values, terminated, truncated, gamma, lam):
        advantages = torch.zeros_like(rewards)
        last = torch.zeros_like(rewards[..., 0])
        for t in reversed(range(rewards.shape[-1])):
            keep = (~terminated[..., t]).to(rewards.dtype)
            go_on = (~(terminated | truncated)[..., t]).to(rewards.dtype)
            delta = rewards[..., t] + gamma * keep * next_values[..., t] - values[..., t]
            last = delta + gamma * lam * go_on * last
            advantages[..., t] = last
        return advantages, advantages + values

    result = hw.check(gae_advantages)
    assert result.status == "error" and "2 agents" in result.message


def test_normalisation_without_a_default_eps_is_told_how_the_trainer_calls_it():
    def normalize_advantages(advantages, eps):
        return ppo_losses.normalize_advantages(advantages, eps)

    result = hw.check(normalize_advantages)
    assert result.status == "error" and "without eps" in result.message


def test_population_std_written_naturally():
    def normalize_advantages(advantages, eps=1e-8):
        a = advantages.numpy()
        return torch.from_numpy((a - a.mean(-1, keepdims=True)) / (a.std(-1, keepdims=True) + eps))

    assert hw.check(normalize_advantages).diagnostic == "population_std"


# =========================================================================== in the trainer
TINY = PPOConfig(
    maze="one_room_large_obstacle",
    hidden=(16, 16),
    n_steps=64,
    batch_size=16,
    n_epochs=2,
    max_episode_steps=25,
    learning_rate=1e-3,
)


_LOSS_FIELDS = {"gae_advantages": "gae", "clipped_policy_loss": "policy", "normalize_advantages": "normalize"}


def _train(functions, iterations=3):
    """Train the tiny batch with some of the trainer's functions replaced (``PPOLosses``, as the notebook does)."""
    losses = PPOLosses(**{_LOSS_FIELDS[name]: fn for name, fn in functions.items()})
    trainer = PPOTrainer.from_seeds(TINY, [0, 1], losses=losses)
    trainer.advance(iterations * trainer.configs[0].n_steps)
    return trainer


def test_students_functions_train_the_library_trainer_as_its_own():
    """The notebook swaps the trainer's functions for the student's: correct ones give the same agents."""
    library = _train({})
    students = _train(
        {
            "gae_advantages": gae_torch_where,
            "clipped_policy_loss": loss_torch_where,
            "normalize_advantages": normalise_by_hand,
        }
    )
    for a, b in zip(library.net.parameters(), students.net.parameters(), strict=True):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-6)
    assert library.results().episodes.equals(students.results().episodes)


def test_a_wrong_function_in_the_trainer_shows():
    """And a mistake the check names changes what the trainer learns (so the notebook's comparison means something)."""
    library = _train({})
    wrong = next(d for d in hw.get_exercise("gae_advantages").diagnostics if d.name == "truncation_as_termination")
    broken = _train({"gae_advantages": wrong.variant})
    pairs = zip(library.net.parameters(), broken.net.parameters(), strict=True)
    assert max((a - b).abs().max().item() for a, b in pairs) > 1e-4
