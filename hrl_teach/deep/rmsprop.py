r"""RMSprop, written once: the elementwise step, its lazy form for the sparse first layer, and K agents at once.

The update (PyTorch's ``torch.optim.RMSprop`` with its defaults: no momentum, not centred)::

    v ← α v + (1 − α) g²,    θ ← θ − lr · g / (√v + ε)

:func:`rmsprop_step` is that line over flat float32 arrays, in place. A row of the first
layer that no input touched gets a zero gradient, so its ``v`` only decays (``v ← αv``) and
its weight stays put: :func:`rmsprop_touched_rows` applies those ``gap`` decays lazily, as
``v ← α^gap v``, the next time the row is touched, then the ordinary step
(docs: :mod:`hrl_teach.deep.networks`, "The first layer by hand"). Both are called by the
numba backend's learn kernel (:mod:`hrl_teach.deep.oc_numba`) and by :class:`StackedRMSprop`,
the optimiser of the torch backend; nothing else in the library implements RMSprop.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from numba import njit

from hrl_teach.deep.networks import SparseRows, StackedParams

__all__ = ["StackedRMSprop", "lazy_decay", "rmsprop_step", "rmsprop_touched_rows"]


@njit(cache=True, error_model="numpy")
def rmsprop_step(param, grad, square_avg, lr, alpha, eps, decay):
    """In place over flat float32 arrays: ``v ← α·(decay·v) + (1 − α)·g²``, ``θ ← θ − lr·g/(√v + ε)``.

    ``decay`` is 1 for an ordinary step (``decay·v = v`` exactly) and ``α^gap`` for a lazily
    decayed row (:func:`lazy_decay`). jit-compiled by Numba.
    """
    a = np.float32(alpha)
    b = np.float32(1.0 - alpha)
    e = np.float32(eps)
    step = np.float32(lr)
    d = np.float32(decay)
    for i in range(param.shape[0]):
        g = grad[i]
        v = a * (d * square_avg[i]) + b * g * g
        square_avg[i] = v
        param[i] = param[i] - step * (g / (np.sqrt(v) + e))


@njit(cache=True)
def lazy_decay(alpha, gap):
    """``α^gap`` as float32: the decays a row's running average missed in ``gap`` updates without a gradient."""
    return np.float32(alpha**gap) if gap > 0 else np.float32(1.0)


@njit(cache=True, error_model="numpy")
def rmsprop_touched_rows(w, square_avg, last, grad, touched, n_touched, seen, update, lr, alpha, eps):
    """RMSprop on the rows ``touched[:n_touched]`` of one agent's first layer ``w (dim, H)``, at update ``update``.

    Each row first catches up the decays it missed since ``last[i]`` (:func:`lazy_decay`),
    then takes the step with ``grad[i]``; ``grad[i]`` is zeroed, ``seen[i]`` cleared and
    ``last[i]`` set to ``update``, so the work arrays are left as the caller found them.
    jit-compiled by Numba.
    """
    for t in range(n_touched):
        i = touched[t]
        rmsprop_step(w[i], grad[i], square_avg[i], lr, alpha, eps, lazy_decay(alpha, update - last[i] - 1))
        grad[i, :] = 0.0
        last[i] = update
        seen[i] = False


@njit(cache=True, error_model="numpy")
def _stacked_step(params, grads, square_avgs, lr, alpha, eps):
    """:func:`rmsprop_step` for every agent (rows of ``(K, n_t)`` arrays) of every tensor ``t``."""
    for t in range(len(params)):
        for k in range(params[t].shape[0]):
            rmsprop_step(params[t][k], grads[t][k], square_avgs[t][k], lr[k], alpha, eps, 1.0)


@njit(cache=True, error_model="numpy")
def _sparse_first_layer_step(idx, val, count, dz, w, square_avg, last, update, lr, alpha, eps, scratch, seen, touched):
    """The first layer's gradient ``Σ_{r, j: idx[k,r,j] = i} val[k,r,j] · dz[k, r]`` into ``scratch``, then the step.

    ``dz = ∂L/∂(x W1)`` is ``(K, R, H)``; ``scratch (dim, H)`` zeros, ``seen (dim,)`` False and
    ``touched (dim,)`` are work arrays, left as found. jit-compiled by Numba.
    """
    h_n = w.shape[2]
    for k in range(idx.shape[0]):
        n_touched = 0
        for r in range(idx.shape[1]):
            grad_r = dz[k, r]
            for j in range(count[k, r]):
                i = idx[k, r, j]
                if not seen[i]:
                    seen[i] = True
                    touched[n_touched] = i
                    n_touched += 1
                x = val[k, r, j]
                row = scratch[i]
                for h in range(h_n):
                    row[h] += x * grad_r[h]
        rmsprop_touched_rows(w[k], square_avg[k], last[k], scratch, touched, n_touched, seen, update, lr[k], alpha, eps)


class StackedRMSprop:
    r"""RMSprop (PyTorch's defaults: α = 0.99, ε = 1e-8, no momentum) over stacked parameters.

    Why one optimiser over stacked parameters is K independent optimisers
    ----------------------------------------------------------------------
    The trainer minimises the *sum* of the agents' losses, ``L = Σ_k L_k(θ_k)``. Agent k's
    loss depends on its own slice ``θ_k`` only, so ``∂L/∂θ_k = ∂L_k/∂θ_k``: summing does not
    mix gradients (a *mean* over agents would scale each by 1/K, and a global gradient-norm
    clip would couple them; neither is done). RMSprop is elementwise: each weight's update
    ``v ← αv + (1−α)g²``, ``θ ← θ − lr·g/(√v + ε)`` reads only that weight's own gradient
    and running average. So one RMSprop step over the stacked tensors is, number for
    number, K separate RMSprop steps. Each agent may even have its own learning rate
    (``lr`` is a ``(K,)`` array).

    Like ``torch.optim``, a tensor whose ``.grad`` is None after the backward pass is
    skipped, running average included (in the authors' loop the critic head gets no
    gradient on steps without a critic update). The first layer ``w1`` is updated by
    :meth:`step_first_layer` from its sparse gradient, with the decay of untouched rows
    applied lazily (:func:`rmsprop_touched_rows`); a step where it gets no gradient does
    not count, as a skipped tensor in ``torch.optim``.
    """

    def __init__(self, params: StackedParams, lr: np.ndarray, alpha: float = 0.99, eps: float = 1e-8):
        self.params = params
        k, dim, h1 = params.w1.shape
        self.lr = np.asarray(lr, dtype=np.float32).reshape(k)
        self.alpha = float(alpha)
        self.eps = float(eps)
        self.square_avg = [torch.zeros_like(t, requires_grad=False) for t in params.autograd_tensors()]
        self.w1_square_avg = np.zeros((k, dim, h1), dtype=np.float32)
        self.w1_last = np.zeros((k, dim), dtype=np.int64)
        """Update number at which each row of ``w1`` was last brought up to date."""
        self.w1_updates = 0
        """How many times ``w1`` has received a gradient."""
        self._p_views = [t.detach().view(k, math.prod(t.shape[1:])).numpy() for t in params.autograd_tensors()]
        self._v_views = [v.view(k, math.prod(v.shape[1:])).numpy() for v in self.square_avg]
        self._scratch = np.zeros((dim, h1), dtype=np.float32)
        self._seen = np.zeros(dim, dtype=np.bool_)
        self._touched = np.zeros(dim, dtype=np.int64)

    def zero_grad(self) -> None:
        for t in self.params.autograd_tensors():
            t.grad = None

    @torch.no_grad()
    def step(self) -> None:
        """RMSprop on every autograd tensor that received a gradient (one kernel call for all of them)."""
        k = self.params.n_agents
        params, grads, avgs = [], [], []
        for t, p, v in zip(self.params.autograd_tensors(), self._p_views, self._v_views, strict=True):
            if t.grad is not None:
                params.append(p)
                grads.append(t.grad.reshape(k, -1).contiguous().numpy())
                avgs.append(v)
        if params:
            _stacked_step(tuple(params), tuple(grads), tuple(avgs), self.lr, self.alpha, self.eps)

    def step_first_layer(self, x: SparseRows, dz: torch.Tensor) -> None:
        """RMSprop on ``w1`` from the inputs ``x`` of the first layer and ``dz = ∂L/∂(x W1)``."""
        self.w1_updates += 1
        _sparse_first_layer_step(
            x.idx,
            x.val,
            x.count,
            np.ascontiguousarray(dz.detach().numpy()),
            self.params.w1.detach().numpy(),
            self.w1_square_avg,
            self.w1_last,
            self.w1_updates,
            self.lr,
            self.alpha,
            self.eps,
            self._scratch,
            self._seen,
            self._touched,
        )

    def dense_w1_square_avg(self) -> np.ndarray:
        """``w1``'s running averages as a dense optimiser would hold them now (lazy decays applied)."""
        gap = (self.w1_updates - self.w1_last).astype(np.float64)
        return (self.w1_square_avg * (self.alpha**gap)[..., None]).astype(np.float32)

    def select(self, keep: np.ndarray, params: StackedParams) -> StackedRMSprop:
        """The optimiser of the agents ``keep`` only, over their (already selected) ``params``."""
        new = StackedRMSprop(params, self.lr[keep], self.alpha, self.eps)
        for mine, old in zip(new.square_avg, self.square_avg, strict=True):
            mine.copy_(old[torch.as_tensor(keep)])
        new.w1_square_avg = self.w1_square_avg[keep].copy()
        new.w1_last = self.w1_last[keep].copy()
        new.w1_updates = self.w1_updates
        return new

    def state_dict(self) -> dict:
        return {
            "lr": self.lr.copy(),
            "alpha": self.alpha,
            "eps": self.eps,
            "square_avg": [v.clone() for v in self.square_avg],
            "w1_square_avg": self.w1_square_avg.copy(),
            "w1_last": self.w1_last.copy(),
            "w1_updates": self.w1_updates,
        }

    def load_state_dict(self, state: dict) -> None:
        self.lr = np.asarray(state["lr"], dtype=np.float32)
        self.alpha, self.eps = float(state["alpha"]), float(state["eps"])
        for mine, saved in zip(self.square_avg, state["square_avg"], strict=True):
            mine.copy_(saved)  # in place: the numpy views stay valid
        self.w1_square_avg = state["w1_square_avg"].copy()
        self.w1_last = state["w1_last"].copy()
        self.w1_updates = int(state["w1_updates"])
