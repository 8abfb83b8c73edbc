"""The deep Option-Critic update rules (hrl_teach.deep.oc_losses) on hand-computed numbers, the numba kernel's rules
against them term by term, and the one RMSprop (hrl_teach.deep.rmsprop)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from hrl_teach.deep import oc_losses as L
from hrl_teach.deep import oc_numba as K
from hrl_teach.deep.networks import SparseRows, StackedParams, init_stacked_params
from hrl_teach.deep.rmsprop import StackedRMSprop, lazy_decay, rmsprop_step


def t(values, dtype=torch.float32):
    return torch.tensor(values, dtype=dtype)


def test_epsilon_schedule_decays_from_one_to_the_minimum():
    assert L.epsilon_schedule(0) == 1.0
    assert L.epsilon_schedule(50_000) == pytest.approx(math.exp(-1))
    assert L.epsilon_schedule(100_000, minimum=0.1) == pytest.approx(0.1 + 0.9 * math.exp(-2))
    per_agent = L.epsilon_schedule(10_000, np.array([1.0, 1.0]), np.array([0.0, 0.5]), np.array([10_000.0, 5_000.0]))
    np.testing.assert_allclose(per_agent, [math.exp(-1), 0.5 + 0.5 * math.exp(-2)])


def test_option_value_target_by_hand():
    q_next = t([[1.0, 2.0, 3.0, 0.5]])  # Q′(s′, ·)
    option = torch.tensor([0])
    # g = r + γ[(1 − β) Q′(s′, ω) + β max Q′(s′)] = −0.5 + 0.99 (0.75·1 + 0.25·3) = 0.985
    g = L.option_value_target(t([-0.5]), t([0.99]), q_next, t([0.25]), option)
    assert g.item() == pytest.approx(0.985)
    # terminal s′: discount 0, no bootstrap
    assert L.option_value_target(t([10.0]), t([0.0]), q_next, t([0.25]), option).item() == 10.0
    # β ≡ 1 (option ends every step): r + γ max Q′
    assert L.option_value_target(t([-1.0]), t([0.5]), q_next, t([1.0]), option).item() == pytest.approx(0.5)
    # β = 0: the running option's value
    assert L.option_value_target(t([0.0]), t([1.0]), q_next, t([0.0]), torch.tensor([1])).item() == 2.0


def test_option_value_target_batched_per_agent():
    q_next = torch.arange(2 * 3 * 2, dtype=torch.float32).reshape(2, 3, 2)  # K=2 agents, B=3, 2 options
    option = torch.tensor([[0, 1, 0], [1, 1, 0]])
    g = L.option_value_target(torch.zeros(2, 3), torch.ones(2, 3), q_next, torch.zeros(2, 3), option)
    np.testing.assert_array_equal(g.numpy(), [[0, 3, 4], [7, 9, 10]])


def test_critic_loss_and_its_gradient_by_hand():
    q = t([[[1.0, 9.0], [7.0, 2.0]]]).requires_grad_()  # one agent, B = 2, 2 options
    option = torch.tensor([[0, 1]])
    target = t([[0.0, 4.0]]).requires_grad_()
    loss = L.critic_loss(q, option, target)
    assert loss.shape == (1,)
    assert loss.item() == pytest.approx(0.5 * (1.0 + 4.0) / 2)  # ½ mean (Q − g)²
    loss.sum().backward()
    np.testing.assert_allclose(q.grad.numpy(), [[[0.5, 0.0], [0.0, -1.0]]])  # (Q − g)/B at the taken options
    assert target.grad is None  # the target is not trained


def test_termination_loss_by_hand():
    logits = t([[math.log(0.2 / 0.8), 0.0, 0.0, 0.0]]).requires_grad_()
    beta = torch.sigmoid(logits)  # β(s, 0) = 0.2
    q = t([[1.0, 3.0, 2.0, 0.0]]).requires_grad_()
    option = torch.tensor([0])
    loss = L.termination_loss(beta, q, option, 0.01, t([1.0]))
    assert loss.item() == pytest.approx(0.2 * (1.0 - 3.0 + 0.01))  # β (Q(s,ω) − max Q + ξ)
    loss.backward()
    assert logits.grad[0, 0].item() == pytest.approx(0.2 * 0.8 * -1.99)  # ∂β/∂logit (A + ξ)
    assert q.grad is None  # Q is detached: the termination loss does not train the critic
    assert L.termination_loss(beta, q, option, 0.01, t([0.0])).item() == 0.0  # terminal: nothing to learn
    # V_Ω "expected" under ε-greedy: (1 − ε) max + ε mean = 0.5·3 + 0.5·1.5 = 2.25
    v = L.option_state_value(q, "expected", 0.5)
    assert v.item() == pytest.approx(2.25)
    loss = L.termination_loss(beta, q, option, 0.0, t([1.0]), v)
    assert loss.item() == pytest.approx(0.2 * (1.0 - 2.25))
    with pytest.raises(ValueError):
        L.option_state_value(q, "mean")


def test_large_xi_makes_terminating_costly_and_zero_xi_rewards_switching():
    beta = torch.sigmoid(torch.zeros(1, 2, requires_grad=True))
    q = t([[1.0, 1.5]])  # option 0 is 0.5 worse than the best
    option = torch.tensor([0])
    assert L.termination_loss(beta, q, option, 0.0, t([1.0])).item() < 0  # descending raises β: switch
    assert L.termination_loss(beta, q, option, 1.0, t([1.0])).item() > 0  # ξ > 0.5: descending lowers β


def test_intra_option_policy_loss_by_hand():
    logits = t([[0.0, math.log(3.0)]]).requires_grad_()  # π = (0.25, 0.75)
    loss, entropy = L.intra_option_policy_loss(logits, torch.tensor([1]), t([2.0]), 0.01)
    h = -(0.25 * math.log(0.25) + 0.75 * math.log(0.75))
    assert entropy.item() == pytest.approx(h)
    assert loss.item() == pytest.approx(-math.log(0.75) * 2.0 - 0.01 * h, rel=1e-6)
    loss.backward()
    pi = np.array([0.25, 0.75])
    expected = 2.0 * (pi - [0.0, 1.0]) + 0.01 * pi * (np.log(pi) + h)  # A(π − e_a) + η π(log π + H)
    np.testing.assert_allclose(logits.grad.numpy()[0], expected, rtol=1e-5)
    # temperature T: softmax(logits / T); the same π from doubled logits at T = 2
    loss2, _ = L.intra_option_policy_loss(t([[0.0, 2 * math.log(3.0)]]), torch.tensor([1]), t([2.0]), 0.01, 2.0)
    assert loss2.item() == pytest.approx(loss.item(), rel=1e-6)


def test_policy_loss_does_not_train_the_advantage():
    advantage = t([1.0]).requires_grad_()
    loss, _ = L.intra_option_policy_loss(t([[0.0, 0.0]]).requires_grad_(), torch.tensor([0]), advantage, 0.0)
    loss.backward()
    assert advantage.grad is None


def test_rmsprop_step_matches_torch_including_a_lazy_decay():
    """The one RMSprop of the library (hrl_teach.deep.rmsprop) against torch.optim.RMSprop."""
    torch.manual_seed(0)
    p = torch.randn(5, requires_grad=True)
    opt = torch.optim.RMSprop([p], lr=5e-4)
    mine, v = p.detach().clone().numpy(), np.zeros(5, np.float32)
    for step in range(6):
        g = torch.randn(5) if step != 3 else torch.zeros(5)  # step 3: no gradient, v only decays
        p.grad = g.clone()
        opt.step()
        if step == 3:
            continue
        decay = lazy_decay(0.99, 1) if step == 4 else 1.0  # step 4 catches up the one decay of step 3
        rmsprop_step(mine, g.numpy(), v, 5e-4, 0.99, 1e-8, decay)
    torch.testing.assert_close(torch.from_numpy(mine), p.detach(), rtol=1e-6, atol=1e-8)
    torch.testing.assert_close(torch.from_numpy(v), opt.state[p]["square_avg"], rtol=1e-6, atol=1e-12)


# --------------------------------------------------------------------------- the numba kernel, rule by rule
def _random_case(seed, n_options=4, n_actions=8):
    rng = np.random.default_rng(seed)
    f = np.float32
    return {
        "q": rng.normal(size=n_options).astype(f),
        "q_next": rng.normal(size=n_options).astype(f),
        "logits": rng.normal(size=n_actions).astype(f),
        "logit_beta": f(rng.normal()),
        "option": int(rng.integers(n_options)),
        "action": int(rng.integers(n_actions)),
        "reward": f(rng.normal()),
        "discount": f(0.99 * rng.integers(2)),
        "beta": f(rng.random()),
        "xi": float(rng.choice([0.0, 0.01, 0.2])),
        "alive": f(rng.integers(2)),
        "epsilon": float(rng.random()),
        "eta": float(rng.choice([0.0, 0.01])),
        "temperature": float(rng.choice([1.0, 2.0])),
        "advantage": float(rng.normal()),
    }


@pytest.mark.parametrize("seed", range(6))
def test_kernel_critic_target_is_oc_losses_option_value_target(seed):
    c = _random_case(seed)
    g = K.option_value_target(c["reward"], c["discount"], c["q_next"], c["beta"], c["option"])
    ref = L.option_value_target(
        t([c["reward"]]),
        t([c["discount"]]),
        torch.from_numpy(c["q_next"])[None],
        t([c["beta"]]),
        torch.tensor([c["option"]]),
    )
    assert np.float32(g) == ref.numpy()[0]  # the same float32 operations in the same order: equal bits


@pytest.mark.parametrize("seed", range(6))
def test_kernel_policy_gradient_is_the_gradient_of_oc_losses_policy_loss(seed):
    c = _random_case(seed)
    out = np.zeros(8, np.float32)
    K.policy_logit_grad(c["logits"], c["action"], c["advantage"], c["eta"], c["temperature"], out)
    logits = torch.from_numpy(c["logits"]).double()[None].requires_grad_()
    loss, _ = L.intra_option_policy_loss(
        logits,
        torch.tensor([c["action"]]),
        torch.tensor([c["advantage"]], dtype=torch.float64),
        c["eta"],
        c["temperature"],
    )
    loss.sum().backward()
    np.testing.assert_allclose(out, logits.grad.numpy()[0], rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("expected", [False, True], ids=["max", "expected"])
def test_kernel_termination_gradient_is_the_gradient_of_oc_losses_termination_loss(seed, expected):
    c = _random_case(seed)
    v = K._state_value(c["q"], expected, c["epsilon"])
    dz = K.termination_logit_grad(c["q"], c["logit_beta"], c["option"], c["xi"], c["alive"], v)
    z = torch.zeros(1, 4)
    z[0, c["option"]] = float(c["logit_beta"])
    z.requires_grad_()
    q = torch.from_numpy(c["q"])[None]
    v_ref = L.option_state_value(q, "expected" if expected else "max", c["epsilon"])
    np.testing.assert_allclose(v, v_ref.numpy()[0], rtol=1e-6)
    beta = torch.sigmoid(z.double()).float()  # as StackedParams.terminations
    loss = L.termination_loss(beta, q, torch.tensor([c["option"]]), c["xi"], t([c["alive"]]), v_ref)
    loss.sum().backward()
    np.testing.assert_allclose(dz, z.grad.numpy()[0, c["option"]], rtol=1e-5, atol=1e-7)
    assert (z.grad.numpy()[0] != 0).sum() <= 1  # only the running option's logit


def test_kernel_critic_gradient_is_the_gradient_of_oc_losses_critic_loss():
    rng = np.random.default_rng(0)
    q = rng.normal(size=(5, 4)).astype(np.float32)
    option, target = rng.integers(4, size=5), rng.normal(size=5)
    q_t = torch.from_numpy(q)[None].requires_grad_()
    L.critic_loss(
        q_t, torch.from_numpy(option)[None], torch.from_numpy(target.astype(np.float32))[None]
    ).sum().backward()
    for b in range(5):
        dq = K.critic_q_grad(q[b, option[b]], target[b], 5)
        np.testing.assert_allclose(dq, q_t.grad.numpy()[0, b, option[b]], rtol=1e-6)


def _random_sparse(rng, k, rows, dim, nnz):
    x = np.zeros((k, rows, dim), dtype=np.float32)
    for a in range(k):
        for r in range(rows):
            x[a, r, rng.choice(dim, nnz, replace=False)] = rng.random(nnz)
    return x


def test_stacked_rmsprop_is_k_independent_torch_optimisers_including_the_sparse_first_layer():
    """K agents, one stacked optimiser, different learning rates, steps where some tensors get no gradient."""
    rng = np.random.default_rng(0)
    k, dim = 3, 40
    lrs = np.array([5e-4, 1e-3, 2e-2])
    params = init_stacked_params([np.random.default_rng(i) for i in range(k)], dim, hidden=(6, 5), n_options=2)
    nets = [params.to_module(i) for i in range(k)]
    refs = [torch.optim.RMSprop(n.parameters(), lr=lr) for n, lr in zip(nets, lrs, strict=True)]
    opt = StackedRMSprop(params, lrs)
    for step in range(12):
        x = _random_sparse(rng, k, 4, dim, 6)
        with_q = step % 3 == 0  # the critic head gets a gradient only on some steps (None otherwise)
        first = step % 4 != 1  # and on some steps the first layer gets none at all
        # library: first layer by hand, the rest by autograd, losses summed over agents
        z1 = params.first_layer(SparseRows.from_dense(x)).requires_grad_(first)
        phi = params.features_from(z1) if first else params.features_from(z1).detach()
        loss = params.terminations(phi).sum(dim=(1, 2)) + (
            params.option_values(phi).pow(2).sum(dim=(1, 2)) if with_q else 0
        )
        loss = loss + params.option_logits(phi, torch.tensor([step % 2] * k)).pow(2).sum(dim=(1, 2))
        opt.zero_grad()
        loss.sum().backward()
        opt.step()
        if first:
            opt.step_first_layer(SparseRows.from_dense(x), z1.grad)
        # reference: each agent alone, dense, nn.Module + torch.optim.RMSprop
        for a, (net, ref) in enumerate(zip(nets, refs, strict=True)):
            xa = torch.from_numpy(x[a])
            feats = net.features(xa) if first else net.features(xa).detach()
            loss_a = torch.sigmoid(net.termination(feats)).sum() + (net.q(feats).pow(2).sum() if with_q else 0)
            loss_a = loss_a + net.logits(feats, torch.tensor([step % 2] * 4)).pow(2).sum()
            ref.zero_grad(set_to_none=True)
            loss_a.backward()
            ref.step()
    for a, net in enumerate(nets):
        mine = params.to_module(a)
        for (name, p_ref), p_mine in zip(net.named_parameters(), mine.parameters(), strict=True):
            torch.testing.assert_close(p_mine, p_ref, rtol=1e-5, atol=1e-6, msg=name)
        v_ref = refs[a].state[net.features[0].weight]["square_avg"]
        np.testing.assert_allclose(opt.dense_w1_square_avg()[a].T, v_ref.numpy(), rtol=1e-5, atol=1e-12)


def test_sparse_rows_round_trip_and_floor():
    x = np.array([[[0.0, 0.5, 1e-30, -2.0], [0.0, 0.0, 0.0, 0.0]]], dtype=np.float32)
    rows = SparseRows.from_dense(x, floor=1e-20)
    assert rows.count.tolist() == [[2, 0]]
    assert rows.idx[0, 0, :2].tolist() == [1, 3] and rows.val[0, 0, :2].tolist() == [0.5, -2.0]
    assert SparseRows.from_dense(x).count.tolist() == [[3, 0]]  # floor 0 keeps every non-zero
    w = torch.arange(4 * 3, dtype=torch.float32).reshape(1, 4, 3)
    params = StackedParams(w, *[torch.zeros(1)] * 9)
    np.testing.assert_allclose(params.first_layer(rows).numpy(), (torch.from_numpy(x) @ w).numpy(), atol=1e-6)
