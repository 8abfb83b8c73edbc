r"""The Option-Critic update of K agents in one jitted call, differentiated by hand (``backend="numba"``).

The trainer's reference update (``backend="torch"``) builds the losses of
:mod:`hrl_teach.deep.oc_losses` in PyTorch and lets autograd differentiate them: about a
hundred small tensor operations per step, each costing a few microseconds of dispatch,
whatever K. This module computes the same step — forward passes, gradients, RMSprop —
agent by agent in compiled loops, QuantEcon style: the Python reference and the kernel
are tested to agree (same decisions, weights to float rounding).

The backward pass by hand
-------------------------
Per agent, with ``h1 = relu(x W1 + b1)``, ``h2 = relu(h1 W2 + b2)`` (``x`` sparse):

* critic, minibatch row b (only on critic steps): ``∂ℓ_Q/∂Q(s_b, ω_b) = (Q(s_b, ω_b) − g_b)/B``;
* termination, row 0 at s (or s′): ``∂ℓ_β/∂z_β = (Q(s, ω) − V_Ω(s) + ξ)(1 − terminated) · β(1 − β)``
  on the running option's logit ``z_β`` (Q detached);
* intra-option policy, row 0: with ``p = softmax(z/T)`` and entropy ``H``,
  ``∂ℓ_π/∂z_j = [A (p_j − 1[j = a]) + η p_j (log p_j + H)] / T`` (features detached: this
  reaches ``W_ω, b_ω`` only);
* then through the heads to ``h2`` (``δh2 += δq W_Qᵀ + δz_β W_βᵀ``), ReLU (``δ ← δ · 1[h > 0]``),
  ``W2``, ``h1``, and ``W1``'s touched rows (``∂ℓ/∂W1[i] = Σ_rows x_i δz1``).

Which tensors count as having a gradient follows PyTorch's structure, not the values:
the critic head only on critic steps, the shared layers when the critic or a learned
termination loss reaches them, the β head whenever it is learned, the policy heads always
(all options: autograd's gather gives a full-size, mostly zero, gradient). RMSprop then
updates exactly those, as ``torch.optim`` skips a tensor whose ``.grad`` is None; ``W1``
with the lazy decay of :func:`hrl_teach.deep.networks.sparse_rmsprop_kernel`.

Transcendental functions (``exp``, ``log``) are taken in float64 with ``math``, as the
torch path does, so an agent's numbers do not depend on K.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

__all__ = ["Coefficients", "NetArrays", "OptimiserArrays", "Scratch", "act_kernel", "learn_kernel", "make_scratch"]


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
    """RMSprop state: running averages of each tensor of :class:`NetArrays` but ``w1`` (lazy, see networks)."""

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


class Coefficients(NamedTuple):
    """Per-agent coefficients, ``(K,)`` float64 each."""

    gamma: np.ndarray
    xi: np.ndarray
    eta: np.ndarray
    temperature: np.ndarray
    lr: np.ndarray
    epsilon: np.ndarray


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


@njit(cache=True, error_model="numpy")
def _rmsprop(p, g, v, lr, alpha, eps):
    """``v ← αv + (1−α)g²``, ``p ← p − lr·g/(√v + ε)`` elementwise over flat arrays."""
    a = np.float32(alpha)
    b = np.float32(1.0 - alpha)
    e = np.float32(eps)
    step = np.float32(lr)
    for i in range(p.shape[0]):
        gi = g[i]
        vi = a * v[i] + b * gi * gi
        v[i] = vi
        p[i] = p[i] - step * (gi / (np.sqrt(vi) + e))


@njit(cache=True)
def _flat(a):
    return a.reshape(a.size)


@njit(cache=True, error_model="numpy")
def learn_kernel(
    net,
    target,
    opt,
    coef,
    x0_idx,
    x0_val,
    x0_count,
    xb_idx,
    xb_val,
    xb_count,
    xn_idx,
    xn_val,
    xn_count,
    option,
    action,
    reward,
    alive,
    hand_beta,
    mode,
    critic,
    at_next,
    expected,
    baseline,
    w1_update,
    alpha,
    eps,
    s,
):
    """One RMSprop step of K agents on actor (row 0) + critic (rows 1.., on critic steps) losses.

    ``x0`` the states s (row 0), ``xb`` the minibatch's states ``(K, B)``, ``xn`` the next
    states ``(K, 1 + B)``; ``option``, ``reward``, ``alive`` (1 − terminated) are ``(K, 1 + B)``,
    ``action (K,)``; ``hand_beta (K, 1 + B)`` the hand-set β(s′, ω) (``mode`` 2). ``mode``:
    0 learned, 1 every step, 2 hand-set. ``w1_update``: the update number of ``W1`` if it
    gets a gradient this step. See the module docstring for the formulas. jit-compiled by Numba.
    """
    n_agents = net.w1.shape[0]
    n_rows = xn_idx.shape[1]
    n_batch = n_rows - 1 if critic else 0
    n_options = net.wq.shape[2]
    n_actions = net.bpi.shape[2]
    learned = mode == 0
    features_grad = critic or learned
    for k in range(n_agents):
        # ---------------------------------------------------------------- one-step targets g at every s′ row
        for r in range(n_rows):
            w = option[k, r]
            _agent_features(xn_idx[k, r], xn_val[k, r], xn_count[k, r], target, k, s.h1[0], s.h2[0])
            _head(s.h2[0], target.wq[k], target.bq[k, 0], s.q)
            if learned:
                _agent_features(xn_idx[k, r], xn_val[k, r], xn_count[k, r], net, k, s.h1n, s.h2n)
                _head(s.h2n, net.wb[k], net.bb[k, 0], s.zb)
                beta = _sigmoid(s.zb[w])
            elif mode == 1:
                beta = np.float32(1.0)
            else:
                beta = np.float32(hand_beta[k, r])
            discount = np.float32(coef.gamma[k]) * np.float32(alive[k, r])
            cont = (np.float32(1.0) - beta) * s.q[w] + beta * _max(s.q)
            s.target[r] = np.float32(reward[k, r]) + discount * cont
        # ---------------------------------------------------------------- zero the gradients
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
        # ---------------------------------------------------------------- actor, row 0: online net at s
        w0 = option[k, 0]
        _agent_features(x0_idx[k, 0], x0_val[k, 0], x0_count[k, 0], net, k, s.h1[0], s.h2[0])
        h1_0, h2_0 = s.h1[0], s.h2[0]
        _head(h2_0, net.wq[k], net.bq[k, 0], s.q)
        g0 = np.float32(s.target[0])
        advantage = float(g0 - s.q[w0]) if baseline else float(g0)
        # intra-option policy: ∂ℓ_π/∂z_j = [A (p_j − 1[j=a]) + η p_j (log p_j + H)] / T
        _head(h2_0, net.wpi[k, w0], net.bpi[k, w0], s.logits)
        temperature = coef.temperature[k]
        top = -np.inf
        for a in range(n_actions):
            top = max(top, float(s.logits[a]) / temperature)
        total = 0.0
        for a in range(n_actions):
            total += math.exp(float(s.logits[a]) / temperature - top)
        log_total = math.log(total)
        entropy = 0.0
        for a in range(n_actions):
            logp = float(s.logits[a]) / temperature - top - log_total
            entropy -= math.exp(logp) * logp
        for a in range(n_actions):
            logp = float(s.logits[a]) / temperature - top - log_total
            p = math.exp(logp)
            dz = (advantage * (p - (1.0 if a == action[k] else 0.0)) + coef.eta[k] * p * (logp + entropy)) / temperature
            s.g_bpi[a] = np.float32(dz)
        for o in range(h2_0.shape[0]):
            for a in range(n_actions):
                s.g_wpi[o, a] = h2_0[o] * s.g_bpi[a]
        # termination: ∂ℓ_β/∂z_β = (Q(s,ω) − V + ξ)(1 − terminated) β(1 − β), at s or at s′
        if learned:
            if at_next:
                _agent_features(xn_idx[k, 0], xn_val[k, 0], xn_count[k, 0], net, k, s.h1n, s.h2n)
                h_beta = s.h2n
            else:
                h_beta = h2_0
            _head(h_beta, net.wq[k], net.bq[k, 0], s.q)
            _head(h_beta, net.wb[k], net.bb[k, 0], s.zb)
            beta = _sigmoid(s.zb[w0])
            v = _state_value(s.q, expected, coef.epsilon[k])
            coeff = (s.q[w0] - v + np.float32(coef.xi[k])) * np.float32(alive[k, 0])
            dzb = coeff * beta * (np.float32(1.0) - beta)
            s.g_bb[w0] += dzb
            for o in range(h_beta.shape[0]):
                s.g_wb[o, w0] += h_beta[o] * dzb
                s.d2[o] = dzb * net.wb[k, o, w0]
            if at_next:
                _backprop_features(xn_idx[k, 0], xn_val[k, 0], xn_count[k, 0], s.h1n, s.h2n, s.d2, net.w2[k], s)
            else:
                _backprop_features(x0_idx[k, 0], x0_val[k, 0], x0_count[k, 0], h1_0, h2_0, s.d2, net.w2[k], s)
        # ---------------------------------------------------------------- critic, rows 1..: ½ mean (Q − g)²
        for b in range(n_batch):
            w = option[k, b + 1]
            _agent_features(xb_idx[k, b], xb_val[k, b], xb_count[k, b], net, k, s.h1[1], s.h2[1])
            _head(s.h2[1], net.wq[k], net.bq[k, 0], s.q)
            dq = (s.q[w] - np.float32(s.target[b + 1])) / np.float32(n_batch)
            s.g_bq[w] += dq
            for o in range(s.h2.shape[1]):
                s.g_wq[o, w] += s.h2[1, o] * dq
                s.d2[o] = dq * net.wq[k, o, w]
            _backprop_features(xb_idx[k, b], xb_val[k, b], xb_count[k, b], s.h1[1], s.h2[1], s.d2, net.w2[k], s)
        # ---------------------------------------------------------------- RMSprop on what got a gradient
        lr = coef.lr[k]
        # intra-option policies: all options (the others' gradient is zero, as autograd's gather gives)
        _rmsprop(_flat(net.wpi[k, w0]), _flat(s.g_wpi), _flat(opt.wpi[k, w0]), lr, alpha, eps)
        _rmsprop(net.bpi[k, w0], s.g_bpi, opt.bpi[k, w0], lr, alpha, eps)
        s.g_wpi[:] = 0.0
        s.g_bpi[:] = 0.0
        for o in range(n_options):
            if o != w0:
                _rmsprop(_flat(net.wpi[k, o]), _flat(s.g_wpi), _flat(opt.wpi[k, o]), lr, alpha, eps)
                _rmsprop(net.bpi[k, o], s.g_bpi, opt.bpi[k, o], lr, alpha, eps)
        if critic:
            _rmsprop(_flat(net.wq[k]), _flat(s.g_wq), _flat(opt.wq[k]), lr, alpha, eps)
            _rmsprop(_flat(net.bq[k]), s.g_bq, _flat(opt.bq[k]), lr, alpha, eps)
        if learned:
            _rmsprop(_flat(net.wb[k]), _flat(s.g_wb), _flat(opt.wb[k]), lr, alpha, eps)
            _rmsprop(_flat(net.bb[k]), s.g_bb, _flat(opt.bb[k]), lr, alpha, eps)
        if features_grad:
            _rmsprop(_flat(net.w2[k]), _flat(s.g_w2), _flat(opt.w2[k]), lr, alpha, eps)
            _rmsprop(_flat(net.b2[k]), s.g_b2, _flat(opt.b2[k]), lr, alpha, eps)
            _rmsprop(_flat(net.b1[k]), s.g_b1, _flat(opt.b1[k]), lr, alpha, eps)
            # W1: the touched rows, with the lazy decay of the untouched updates in between
            a32 = np.float32(alpha)
            b32 = np.float32(1.0 - alpha)
            e32 = np.float32(eps)
            step = np.float32(lr)
            for t in range(s.n_touched[0]):
                i = s.touched[t]
                gap = w1_update - opt.w1_last[k, i] - 1
                decay = np.float32(alpha**gap) if gap > 0 else np.float32(1.0)
                g_row = s.g_w1[i]
                v_row = opt.w1[k, i]
                w_row = net.w1[k, i]
                for h in range(g_row.shape[0]):
                    g = g_row[h]
                    vv = a32 * (decay * v_row[h]) + b32 * g * g
                    v_row[h] = vv
                    w_row[h] = w_row[h] - step * (g / (np.sqrt(vv) + e32))
                    g_row[h] = 0.0
                opt.w1_last[k, i] = w1_update
                s.seen[i] = False
