r"""The numba backend: the Option-Critic step of K agents in one jitted call, differentiated by hand.

The torch backend (:mod:`hrl_teach.deep.oc_torch`) builds the losses of
:mod:`hrl_teach.deep.oc_losses` and lets autograd differentiate them: about a hundred small
tensor operations per step, each a few microseconds of dispatch, whatever K. This backend
computes the same step agent by agent in compiled loops. Each rule of the course is one small
jitted function below, tested term by term against its loss in :mod:`oc_losses`
(``tests/test_oc_losses.py``); :func:`learn_kernel` chains them in the order of the step:

* critic target (:func:`option_value_target`): ``g = r + γ_t[(1 − β(s′, ω)) Q′(s′, ω) + β(s′, ω) max Q′(s′)]``;
* intra-option policy (:func:`policy_logit_grad`): with ``p = softmax(z/T)`` and entropy ``H``,
  ``∂ℓ_π/∂z_j = [A (p_j − 1[j = a]) + η p_j (log p_j + H)] / T`` (features detached: this
  reaches ``W_ω, b_ω`` only);
* termination (:func:`termination_logit_grad`):
  ``∂ℓ_β/∂z_β = (Q(s, ω) − V_Ω(s) + ξ)(1 − terminated) · β(1 − β)`` on the running option's logit;
* critic (:func:`critic_q_grad`): ``∂ℓ_Q/∂Q(s_b, ω_b) = (Q(s_b, ω_b) − g_b)/B``;
* then through the heads to ``h2`` (``δh2 += δq W_Qᵀ + δz_β W_βᵀ``), ReLU, ``W2``, ``h1`` and
  ``W1``'s touched rows (``∂ℓ/∂W1[i] = Σ_rows x_i δz1``), and one RMSprop step
  (:mod:`hrl_teach.deep.rmsprop`) on what got a gradient.

Which tensors count as having a gradient follows PyTorch's structure, not the values: the
critic head only on critic steps, the shared layers when the critic or a learned termination
loss reaches them, the β head whenever it is learned, the policy heads always (all options:
autograd's gather gives a full-size, mostly zero, gradient), as ``torch.optim`` skips a
tensor whose ``.grad`` is None. Transcendental functions (``exp``, ``log``) are taken in
float64 with ``math``, as the torch path does, so an agent's numbers do not depend on K.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from hrl_teach.deep.networks import SparseRows, StackedParams
from hrl_teach.deep.oc_backend import Act, AgentCoefficients, LearnRows
from hrl_teach.deep.rmsprop import StackedRMSprop, rmsprop_step, rmsprop_touched_rows

__all__ = [
    "KernelCoefficients",
    "NetArrays",
    "NumbaBackend",
    "OptimiserArrays",
    "Scratch",
    "Switches",
    "act_kernel",
    "critic_q_grad",
    "learn_kernel",
    "make_scratch",
    "option_value_target",
    "policy_logit_grad",
    "termination_logit_grad",
]


class NetArrays(NamedTuple):
    """NumPy views of :class:`~hrl_teach.deep.networks.StackedParams` (shared memory), for the kernels.

    ``wb``/``bb`` are ``(K, h2, 0)``/``(K, 1, 0)`` when there is no β head.
    """

    w1: np.ndarray
    b1: np.ndarray
    w2: np.ndarray
    b2: np.ndarray
    wq: np.ndarray
    bq: np.ndarray
    wpi: np.ndarray
    bpi: np.ndarray
    wb: np.ndarray
    bb: np.ndarray


class OptimiserArrays(NamedTuple):
    """RMSprop state: running averages of each tensor of :class:`NetArrays` but ``w1`` (lazy, see rmsprop)."""

    b1: np.ndarray
    w2: np.ndarray
    b2: np.ndarray
    wq: np.ndarray
    bq: np.ndarray
    wpi: np.ndarray
    bpi: np.ndarray
    wb: np.ndarray
    bb: np.ndarray
    w1: np.ndarray
    """``(K, dim, h1)`` running averages of ``w1``, brought up to date lazily."""
    w1_last: np.ndarray
    """``(K, dim)`` int64 update number at which each row of ``w1`` was last brought up to date."""


class KernelCoefficients(NamedTuple):
    """The per-agent coefficients the learn kernel reads, ``(K,)`` float64 each (from :class:`AgentCoefficients`)."""

    gamma: np.ndarray
    xi: np.ndarray
    entropy_reg: np.ndarray
    temperature: np.ndarray
    learning_rate: np.ndarray


class Switches(NamedTuple):
    """The step's structure: which losses, which variant of each, and RMSprop's constants."""

    learned: bool
    """β is the network's head (its loss is trained); else :attr:`LearnRows.fixed_beta` holds β(s′, ω)."""
    critic: bool
    """A critic step: rows 1.. are the minibatch."""
    at_next: bool
    """The termination loss at s′ (Bacon et al.) rather than at s (the authors)."""
    expected: bool
    """V_Ω(s) under ε-greedy rather than max."""
    baseline: bool
    """The policy gradient's advantage g − Q(s, ω) rather than g."""
    w1_update: int
    """The update number of ``W1`` if it gets a gradient this step."""
    alpha: float
    eps: float


class Scratch(NamedTuple):
    """Work arrays of one agent's step (reused agent after agent)."""

    h1: np.ndarray
    """``(rows, h1)`` first hidden layer of the online net at the states of the minibatch (and s)."""
    h2: np.ndarray
    h1n: np.ndarray
    """``(h1,)`` online net at s′ of the current transition (termination at s′)."""
    h2n: np.ndarray
    d2: np.ndarray
    """``(h2,)`` gradient at the second hidden layer of one row."""
    d1: np.ndarray
    q: np.ndarray
    """``(n_options,)``."""
    zb: np.ndarray
    logits: np.ndarray
    """``(n_actions,)``."""
    g_b1: np.ndarray
    g_w2: np.ndarray
    g_b2: np.ndarray
    g_wq: np.ndarray
    g_bq: np.ndarray
    g_wpi: np.ndarray
    """``(h2, n_actions)``: the running option's slice (the others' gradient is zero)."""
    g_bpi: np.ndarray
    g_wb: np.ndarray
    g_bb: np.ndarray
    g_w1: np.ndarray
    """``(dim, h1)`` zeros between calls; rows touched by the step's inputs are filled, used, cleared."""
    seen: np.ndarray
    touched: np.ndarray
    """The rows of ``g_w1`` filled so far (the first ``n_touched[0]``)."""
    n_touched: np.ndarray
    target: np.ndarray
    """``(rows,)`` the one-step targets g."""


def make_scratch(dim: int, h1: int, h2: int, n_options: int, n_actions: int, rows: int) -> Scratch:
    f = np.float32
    return Scratch(
        h1=np.zeros((rows, h1), f),
        h2=np.zeros((rows, h2), f),
        h1n=np.zeros(h1, f),
        h2n=np.zeros(h2, f),
        d2=np.zeros(h2, f),
        d1=np.zeros(h1, f),
        q=np.zeros(n_options, f),
        zb=np.zeros(n_options, f),
        logits=np.zeros(n_actions, f),
        g_b1=np.zeros(h1, f),
        g_w2=np.zeros((h1, h2), f),
        g_b2=np.zeros(h2, f),
        g_wq=np.zeros((h2, n_options), f),
        g_bq=np.zeros(n_options, f),
        g_wpi=np.zeros((h2, n_actions), f),
        g_bpi=np.zeros(n_actions, f),
        g_wb=np.zeros((h2, n_options), f),
        g_bb=np.zeros(n_options, f),
        g_w1=np.zeros((dim, h1), f),
        seen=np.zeros(dim, np.bool_),
        touched=np.zeros(dim, np.int64),
        n_touched=np.zeros(1, np.int64),
        target=np.zeros(rows, np.float64),
    )


# ===================================================================== forward pieces (one row of one agent)
@njit(cache=True)
def _features(idx, val, count, w1, b1, w2, b2, h1, h2):
    """``h1 = relu(Σ_j val_j W1[idx_j] + b1)``, ``h2 = relu(h1 W2 + b2)`` into ``h1``, ``h2``."""
    n1 = h1.shape[0]
    n2 = h2.shape[0]
    for i in range(n1):
        h1[i] = 0.0
    for j in range(count):
        x = val[j]
        row = w1[idx[j]]
        for i in range(n1):
            h1[i] += x * row[i]
    for i in range(n1):
        v = h1[i] + b1[i]
        h1[i] = v if v > 0.0 else 0.0
    for o in range(n2):
        h2[o] = 0.0
    for i in range(n1):
        a = h1[i]
        if a != 0.0:
            row = w2[i]
            for o in range(n2):
                h2[o] += a * row[o]
    for o in range(n2):
        v = h2[o] + b2[o]
        h2[o] = v if v > 0.0 else 0.0


@njit(cache=True)
def _agent_features(idx, val, count, net, k, h1, h2):
    """:func:`_features` with agent ``k``'s layers of ``net`` (:class:`NetArrays`)."""
    _features(idx, val, count, net.w1[k], net.b1[k, 0], net.w2[k], net.b2[k, 0], h1, h2)


@njit(cache=True)
def _head(h2, w, b, out):
    """``out = h2 W + b`` (a linear head; one dot product per output, summed in the order of ``h2``)."""
    n = out.shape[0]
    flat = w.reshape(w.size)
    for c in range(n):
        acc = np.float32(0.0)
        for o in range(h2.shape[0]):
            acc += h2[o] * flat[o * n + c]
        out[c] = acc + b[c]


@njit(cache=True)
def _sigmoid(z):
    """``1/(1 + exp(−z))`` in float64, rounded to float32."""
    return np.float32(1.0 / (1.0 + math.exp(-float(z))))


@njit(cache=True)
def _max(v):
    best = v[0]
    for i in range(1, v.shape[0]):
        if v[i] > best:
            best = v[i]
    return best


@njit(cache=True)
def _state_value(q, expected, epsilon):
    """``V_Ω(s)``: ``max_ω Q`` or, ``expected``, ``(1 − ε) max + ε mean`` (float32)."""
    best = _max(q)
    if not expected:
        return best
    mean = np.float32(0.0)
    for i in range(q.shape[0]):
        mean += q[i]
    mean = mean / np.float32(q.shape[0])
    eps = np.float32(epsilon)
    return (np.float32(1.0) - eps) * best + eps * mean


# ===================================================================== acting
@njit(cache=True)
def act_kernel(idx, val, count, net, has_beta, temperature, q_out, beta_out, probs_out, h1, h2, logits):
    """Q_Ω(s, ·), β(s, ·) and every option's π(·|s, ω) (float64) of K agents at row 0 of the sparse inputs.

    jit-compiled by Numba.
    """
    n_options = q_out.shape[1]
    for k in range(idx.shape[0]):
        _agent_features(idx[k, 0], val[k, 0], count[k, 0], net, k, h1, h2)
        _head(h2, net.wq[k], net.bq[k, 0], q_out[k])
        if has_beta:
            _head(h2, net.wb[k], net.bb[k, 0], beta_out[k])
            for o in range(n_options):
                beta_out[k, o] = _sigmoid(beta_out[k, o])
        for o in range(n_options):
            _head(h2, net.wpi[k, o], net.bpi[k, o], logits)
            top = -np.inf
            for a in range(logits.shape[0]):
                z = float(logits[a]) / temperature[k]
                probs_out[k, o, a] = z
                top = max(top, z)
            total = 0.0
            for a in range(logits.shape[0]):
                e = math.exp(probs_out[k, o, a] - top)
                probs_out[k, o, a] = e
                total += e
            for a in range(logits.shape[0]):
                probs_out[k, o, a] /= total


# ===================================================================== the rules, one function each
@njit(cache=True)
def option_value_target(reward, discount, q_next, beta, option):
    """``g = r + γ_t[(1 − β) Q′(s′, ω) + β max_ω′ Q′(s′, ω′)]`` in float32 (:func:`oc_losses.option_value_target`)."""
    cont = (np.float32(1.0) - beta) * q_next[option] + beta * _max(q_next)
    return np.float32(reward) + discount * cont


@njit(cache=True)
def policy_logit_grad(logits, action, advantage, eta, temperature, out):
    """``∂ℓ_π/∂z_j = [A (p_j − 1[j = a]) + η p_j (log p_j + H)] / T`` into ``out`` (float32).

    The gradient of :func:`oc_losses.intra_option_policy_loss` with respect to the logits
    ``z`` of the running option, ``p = softmax(z/T)``; computed in float64.
    """
    n_actions = logits.shape[0]
    top = -np.inf
    for a in range(n_actions):
        top = max(top, float(logits[a]) / temperature)
    total = 0.0
    for a in range(n_actions):
        total += math.exp(float(logits[a]) / temperature - top)
    log_total = math.log(total)
    entropy = 0.0
    for a in range(n_actions):
        logp = float(logits[a]) / temperature - top - log_total
        entropy -= math.exp(logp) * logp
    for a in range(n_actions):
        logp = float(logits[a]) / temperature - top - log_total
        p = math.exp(logp)
        dz = (advantage * (p - (1.0 if a == action else 0.0)) + eta * p * (logp + entropy)) / temperature
        out[a] = np.float32(dz)


@njit(cache=True)
def termination_logit_grad(q, logit, option, xi, alive, v):
    """``∂ℓ_β/∂z_β = (Q(s, ω) − V_Ω(s) + ξ)(1 − terminated) · β(1 − β)``, ``β = sigmoid(z_β)`` (float32).

    The gradient of :func:`oc_losses.termination_loss` with respect to the running option's
    β logit ``z_β``; ``v`` is V_Ω(s) (:func:`_state_value`).
    """
    beta = _sigmoid(logit)
    coeff = (q[option] - v + np.float32(xi)) * np.float32(alive)
    return coeff * beta * (np.float32(1.0) - beta)


@njit(cache=True)
def critic_q_grad(q_w, target, n_batch):
    """``∂ℓ_Q/∂Q(s_b, ω_b) = (Q(s_b, ω_b) − g_b)/B``: the gradient of :func:`oc_losses.critic_loss` (float32)."""
    return (q_w - np.float32(target)) / np.float32(n_batch)


# ===================================================================== learning
@njit(cache=True)
def _backprop_features(idx, val, count, h1, h2, d2, w2, s):
    """From ``d2 = ∂ℓ/∂h2`` of one row: accumulate ``∂ℓ/∂(W2, b2, b1)`` and ``W1``'s touched rows into ``s``."""
    n1 = h1.shape[0]
    n2 = h2.shape[0]
    for o in range(n2):
        if h2[o] <= 0.0:
            d2[o] = 0.0
        s.g_b2[o] += d2[o]
    for i in range(n1):
        a = h1[i]
        if a > 0.0:  # an inactive unit adds exact zeros to ∂ℓ/∂W2 and passes no gradient down: skip it
            grow = s.g_w2[i]
            for o in range(n2):
                grow[o] += a * d2[o]
            row = w2[i]
            acc = np.float32(0.0)
            for o in range(n2):
                acc += row[o] * d2[o]
            s.d1[i] = acc
        else:
            s.d1[i] = 0.0
        s.g_b1[i] += s.d1[i]
    for j in range(count):
        i = idx[j]
        if not s.seen[i]:
            s.seen[i] = True
            s.touched[s.n_touched[0]] = i
            s.n_touched[0] += 1
        x = val[j]
        grow = s.g_w1[i]
        for h in range(n1):
            grow[h] += x * s.d1[h]


@njit(cache=True)
def _flat(a):
    return a.reshape(a.size)


@njit(cache=True)
def _step(p, g, v, lr, sw):
    """:func:`rmsprop_step` on whole tensors."""
    rmsprop_step(_flat(p), _flat(g), _flat(v), lr, sw.alpha, sw.eps, 1.0)


@njit(cache=True, error_model="numpy")
def _targets(net, target, coef, rows, sw, k, s):
    """The one-step targets g of agent ``k`` at every s′ row into ``s.target``."""
    xn = rows.xn
    for r in range(xn.idx.shape[1]):
        w = rows.option[k, r]
        _agent_features(xn.idx[k, r], xn.val[k, r], xn.count[k, r], target, k, s.h1[0], s.h2[0])
        _head(s.h2[0], target.wq[k], target.bq[k, 0], s.q)
        if sw.learned:  # β(s′, ω) of the online net, no gradient
            _agent_features(xn.idx[k, r], xn.val[k, r], xn.count[k, r], net, k, s.h1n, s.h2n)
            _head(s.h2n, net.wb[k], net.bb[k, 0], s.zb)
            beta = _sigmoid(s.zb[w])
        else:
            beta = np.float32(rows.fixed_beta[k, r])
        discount = np.float32(coef.gamma[k]) * np.float32(rows.alive[k, r])
        s.target[r] = option_value_target(rows.reward[k, r], discount, s.q, beta, w)


@njit(cache=True, error_model="numpy")
def _actor(net, coef, epsilon, rows, sw, k, s):
    """Gradients of the intra-option policy loss and (learned β) the termination loss of agent ``k``, row 0."""
    x0, xn = rows.x0, rows.xn
    w0 = rows.option[k, 0]
    _agent_features(x0.idx[k, 0], x0.val[k, 0], x0.count[k, 0], net, k, s.h1[0], s.h2[0])
    h1_0, h2_0 = s.h1[0], s.h2[0]
    _head(h2_0, net.wq[k], net.bq[k, 0], s.q)
    g0 = np.float32(s.target[0])
    advantage = float(g0 - s.q[w0]) if sw.baseline else float(g0)
    _head(h2_0, net.wpi[k, w0], net.bpi[k, w0], s.logits)
    policy_logit_grad(s.logits, rows.action[k], advantage, coef.entropy_reg[k], coef.temperature[k], s.g_bpi)
    for o in range(h2_0.shape[0]):
        for a in range(s.g_bpi.shape[0]):
            s.g_wpi[o, a] = h2_0[o] * s.g_bpi[a]
    if not sw.learned:
        return
    if sw.at_next:
        _agent_features(xn.idx[k, 0], xn.val[k, 0], xn.count[k, 0], net, k, s.h1n, s.h2n)
        h_beta = s.h2n
    else:
        h_beta = h2_0
    _head(h_beta, net.wq[k], net.bq[k, 0], s.q)
    _head(h_beta, net.wb[k], net.bb[k, 0], s.zb)
    v = _state_value(s.q, sw.expected, epsilon[k])
    dzb = termination_logit_grad(s.q, s.zb[w0], w0, coef.xi[k], rows.alive[k, 0], v)
    s.g_bb[w0] += dzb
    for o in range(h_beta.shape[0]):
        s.g_wb[o, w0] += h_beta[o] * dzb
        s.d2[o] = dzb * net.wb[k, o, w0]
    if sw.at_next:
        _backprop_features(xn.idx[k, 0], xn.val[k, 0], xn.count[k, 0], s.h1n, s.h2n, s.d2, net.w2[k], s)
    else:
        _backprop_features(x0.idx[k, 0], x0.val[k, 0], x0.count[k, 0], h1_0, h2_0, s.d2, net.w2[k], s)


@njit(cache=True, error_model="numpy")
def _critic(net, rows, k, s):
    """Gradients of the critic loss ``½ mean (Q − g)²`` of agent ``k`` over the minibatch rows 1.."""
    xb = rows.xb
    n_batch = xb.idx.shape[1]
    for b in range(n_batch):
        w = rows.option[k, b + 1]
        _agent_features(xb.idx[k, b], xb.val[k, b], xb.count[k, b], net, k, s.h1[1], s.h2[1])
        _head(s.h2[1], net.wq[k], net.bq[k, 0], s.q)
        dq = critic_q_grad(s.q[w], s.target[b + 1], n_batch)
        s.g_bq[w] += dq
        for o in range(s.h2.shape[1]):
            s.g_wq[o, w] += s.h2[1, o] * dq
            s.d2[o] = dq * net.wq[k, o, w]
        _backprop_features(xb.idx[k, b], xb.val[k, b], xb.count[k, b], s.h1[1], s.h2[1], s.d2, net.w2[k], s)


@njit(cache=True, error_model="numpy")
def _rmsprop_agent(net, opt, coef, rows, sw, k, s):
    """RMSprop on what got a gradient (PyTorch's structure, see the module docstring)."""
    lr = coef.learning_rate[k]
    w0 = rows.option[k, 0]
    # intra-option policies: all options (the others' gradient is zero, as autograd's gather gives)
    _step(net.wpi[k, w0], s.g_wpi, opt.wpi[k, w0], lr, sw)
    _step(net.bpi[k, w0], s.g_bpi, opt.bpi[k, w0], lr, sw)
    s.g_wpi[:] = 0.0
    s.g_bpi[:] = 0.0
    for o in range(net.wq.shape[2]):
        if o != w0:
            _step(net.wpi[k, o], s.g_wpi, opt.wpi[k, o], lr, sw)
            _step(net.bpi[k, o], s.g_bpi, opt.bpi[k, o], lr, sw)
    if sw.critic:
        _step(net.wq[k], s.g_wq, opt.wq[k], lr, sw)
        _step(net.bq[k], s.g_bq, opt.bq[k], lr, sw)
    if sw.learned:
        _step(net.wb[k], s.g_wb, opt.wb[k], lr, sw)
        _step(net.bb[k], s.g_bb, opt.bb[k], lr, sw)
    if sw.critic or sw.learned:
        _step(net.w2[k], s.g_w2, opt.w2[k], lr, sw)
        _step(net.b2[k], s.g_b2, opt.b2[k], lr, sw)
        _step(net.b1[k], s.g_b1, opt.b1[k], lr, sw)
        rmsprop_touched_rows(
            net.w1[k], opt.w1[k], opt.w1_last[k], s.g_w1, s.touched, s.n_touched[0], s.seen,
            sw.w1_update, lr, sw.alpha, sw.eps,
        )  # fmt: skip


@njit(cache=True, error_model="numpy")
def learn_kernel(net, target, opt, coef, epsilon, rows, sw, s):
    """One RMSprop step of K agents on actor (row 0) + critic (rows 1.., on critic steps) losses.

    ``net``/``target`` :class:`NetArrays`, ``opt`` :class:`OptimiserArrays`, ``coef``
    :class:`KernelCoefficients`, ``epsilon (K,)`` this step's ε, ``rows``
    :class:`~hrl_teach.deep.oc_backend.LearnRows`, ``sw`` :class:`Switches`, ``s``
    :class:`Scratch`. Per agent, in the order of the step: targets, actor, critic, RMSprop.
    jit-compiled by Numba.
    """
    for k in range(net.w1.shape[0]):
        _targets(net, target, coef, rows, sw, k, s)
        s.g_b1[:] = 0.0
        s.g_w2[:] = 0.0
        s.g_b2[:] = 0.0
        s.g_wq[:] = 0.0
        s.g_bq[:] = 0.0
        s.g_wpi[:] = 0.0
        s.g_bpi[:] = 0.0
        s.g_wb[:] = 0.0
        s.g_bb[:] = 0.0
        s.n_touched[0] = 0
        _actor(net, coef, epsilon, rows, sw, k, s)
        if sw.critic:
            _critic(net, rows, k, s)
        _rmsprop_agent(net, opt, coef, rows, sw, k, s)


@njit(cache=True, error_model="numpy")
def _learn_boundary(
    net, target, opt, coef, epsilon, x0_idx, x0_val, x0_count, xb_idx, xb_val, xb_count, xn_idx, xn_val, xn_count,
    option, action, reward, alive, fixed_beta, learned, critic, at_next, expected, baseline, w1_update, alpha, eps, s,
):  # fmt: skip
    """:func:`learn_kernel` with the step's rows and switches passed as arrays and numbers.

    Numba types a NamedTuple argument in Python, element by element, on every call (about a
    microsecond and a half per array), and an array argument in C: so the data that changes
    every step crosses into compiled code as plain arguments and is bundled here.
    """
    x0, xb = SparseRows(x0_idx, x0_val, x0_count), SparseRows(xb_idx, xb_val, xb_count)
    rows = LearnRows(x0, xb, SparseRows(xn_idx, xn_val, xn_count), option, action, reward, alive, fixed_beta)
    sw = Switches(learned, critic, at_next, expected, baseline, w1_update, alpha, eps)
    learn_kernel(net, target, opt, coef, epsilon, rows, sw, s)


# ===================================================================== the backend
class NumbaBackend:
    """The Option-Critic step by :func:`act_kernel` and :func:`learn_kernel` over NumPy views of the networks."""

    def __init__(self, config, n_inputs: int, n_actions: int) -> None:
        self.cfg = config
        h1, h2 = config.hidden
        self.scratch = make_scratch(n_inputs, h1, h2, config.n_options, n_actions, 1 + config.batch_size)
        self.n_actions = n_actions

    def bind(
        self, params: StackedParams, target: StackedParams, optimiser: StackedRMSprop, coef: AgentCoefficients
    ) -> None:
        k = params.n_agents
        h2 = self.cfg.hidden[1]

        def net_arrays(p: StackedParams) -> NetArrays:
            wb = p.wb.detach().numpy() if p.wb is not None else np.zeros((k, h2, 0), np.float32)
            bb = p.bb.detach().numpy() if p.bb is not None else np.zeros((k, 1, 0), np.float32)
            return NetArrays(*[t.detach().numpy() for t in p[:8]], wb, bb)

        self.params, self.optimiser, self.coef = params, optimiser, coef
        self.kernel_coef = KernelCoefficients(*(getattr(coef, name) for name in KernelCoefficients._fields))
        self.net, self.target = net_arrays(params), net_arrays(target)
        avgs = [v.numpy() for v in optimiser.square_avg]
        if params.wb is None:
            avgs += [np.zeros((k, h2, 0), np.float32), np.zeros((k, 1, 0), np.float32)]
        self.opt = OptimiserArrays(*avgs, optimiser.w1_square_avg, optimiser.w1_last)

    def act(self, x: SparseRows) -> Act:
        k, o = x.count.shape[0], self.cfg.n_options
        q = np.zeros((k, o), dtype=np.float32)
        beta = np.zeros((k, o), dtype=np.float32)
        probs = np.zeros((k, o, self.n_actions))
        s = self.scratch
        has_beta = self.params.wb is not None
        act_kernel(
            x.idx, x.val, x.count, self.net, has_beta, self.coef.temperature, q, beta, probs, s.h1[0], s.h2[0], s.logits
        )
        return Act(x=x, q=q, beta_head=beta if has_beta else None, probs=probs)

    def learn(self, act: Act, rows: LearnRows, critic: bool, epsilon: np.ndarray) -> None:
        cfg = self.cfg
        learned = self.params.wb is not None
        if critic or learned:
            self.optimiser.w1_updates += 1
        x0, xb, xn = rows.x0, rows.xb, rows.xn
        _learn_boundary(
            self.net, self.target, self.opt, self.kernel_coef, np.asarray(epsilon, dtype=np.float64),
            x0.idx, x0.val, x0.count, xb.idx, xb.val, xb.count, xn.idx, xn.val, xn.count,
            rows.option, rows.action, rows.reward, rows.alive, rows.fixed_beta,
            learned, bool(critic), cfg.termination_state == "s_next", cfg.option_value == "expected",
            bool(cfg.policy_baseline), int(self.optimiser.w1_updates), float(cfg.rmsprop_alpha), float(cfg.rmsprop_eps),
            self.scratch,
        )  # fmt: skip
