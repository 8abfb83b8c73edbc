r"""The Option-Critic network of the paper, for one agent and for K agents at once.

The network (docs/paper_setup.md §5, the authors' code)
----------------------------------------
::

    x ──Linear(in, 32)──ReLU──Linear(32, 64)──ReLU──▶ φ(s)              shared features
    φ(s) ──Linear(64, n_options)───────────────────▶ Q_Ω(s, ·)          critic
    φ(s) ──Linear(64, n_options)──sigmoid──────────▶ β(s, ·)            terminations
    stop_gradient(φ(s)) ──W_ω φ + b_ω (per option)─▶ logits of π(·|s, ω) intra-option policies

The intra-option policies read the features *detached*: the policy gradient trains only
``W_ω, b_ω`` (zero-initialised, so every option starts uniform), never the shared layers.
``π(a|s, ω) = softmax(logits / T)`` with temperature ``T``. At 256 inputs the net has
12,936 parameters; the paper's 25,872 is that counted twice, online net and target copy.
In the variants without a learned termination (``every_step``, ``handset``) the β head
does not exist.

K agents at once
----------------
:class:`StackedParams` holds the parameters of K independent agents, every tensor with a
leading axis K: ``w1`` is ``(K, in, 32)``, and a forward pass is one ``torch.baddbmm`` per
layer, ``x (K, R, in) @ w1 (K, in, 32) + b1 (K, 1, 32)``: row ``r`` of agent ``k`` meets only
agent ``k``'s weights. :class:`OptionCriticNet` is the plain one-agent ``nn.Module`` of the
same network, the form a student writes first; ``StackedParams.from_modules`` and
``to_module`` convert, and a test checks that the two compute the same numbers.

The first layer by hand, on sparse inputs
-----------------------------------------
Place cells are local: of the 1024 activations at a position about 45 exceed 1e-20, the
rest are (numerically) zero. The first layer ``z = x W1`` is therefore computed over the
non-zero entries only, ``z = Σ_{i: x_i ≠ 0} x_i · W1[i, :]`` (:class:`SparseRows`,
:func:`sparse_linear`): the same sum without its zero terms. Its gradient is written by
hand instead of by autograd: ``z`` enters the autograd graph as a leaf, and after
``backward()`` ``∂L/∂W1[i, :] = Σ_rows x_i · ∂L/∂z`` is non-zero only in the rows ``i`` that
some input touched. RMSprop's running average of an untouched row only decays
(``v ← αv``, the weight does not move), so :class:`~hrl_teach.deep.rmsprop.StackedRMSprop` applies that decay
lazily, ``v ← α^gap v``, the next time the row is touched (:func:`hrl_teach.deep.rmsprop.rmsprop_touched_rows`).
Per step this moves a few kilobytes instead of the whole 1024 × 32 matrix of every agent
(7 MB for 55 agents, several times over: forward passes, gradient, optimiser), and it is
the reason the batched trainer is fast. Tests check it against the dense ``nn.Module``
trained by ``torch.optim.RMSprop``.

The same numbers for any K
--------------------------
An agent must get the same numbers alone as in a batch of 55. Matrix products over the
stacked weights and elementwise arithmetic (+, −, ×, ÷, √, correctly rounded by IEEE 754)
give bit-identical results per agent whatever K; transcendental functions do not: float32
``exp``/``sigmoid`` are computed by SIMD code for full vectors and by scalar code for the
tail, and the two differ in the last bit, so an agent's β would depend on its position in
the batch. Such functions are therefore evaluated in float64 and rounded to float32 (the
trainer does the same for the policy's softmax), which leaves a difference only when a
float64 result lies within 1e-16 of a float32 rounding boundary.

Initialisation follows ``torch.nn.Linear`` (weights and biases uniform in
``±1/sqrt(fan_in)``), but each agent draws from its own ``numpy.random.Generator``, so an
agent's initial weights depend on its seed only, not on how many agents share the batch.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import torch
from numba import njit
from torch import nn

__all__ = [
    "N_ACTIONS",
    "OptionCriticNet",
    "SparseRows",
    "StackedParams",
    "init_stacked_params",
    "parameter_count",
    "sparse_linear",
]

#: The robot's 8 compass headings (docs/paper_setup.md §1).
N_ACTIONS = 8


def parameter_count(
    in_dim: int, n_options: int = 4, hidden: tuple[int, int] = (32, 64), n_actions: int = N_ACTIONS, termination=True
) -> int:
    """Number of parameters of one network (online only); the paper's 25,872 is ``2 × parameter_count(256)``."""
    h1, h2 = hidden
    count = in_dim * h1 + h1 + h1 * h2 + h2 + (h2 * n_options + n_options) + n_options * (h2 * n_actions + n_actions)
    if termination:
        count += h2 * n_options + n_options
    return count


class OptionCriticNet(nn.Module):
    """One agent's Option-Critic network as a plain ``nn.Module`` (the reference form).

    ``forward(x)`` returns ``(φ, Q_Ω, β)`` for a batch of observations ``x (B, in)``;
    ``logits(φ, option)`` the intra-option policy logits on the detached features.
    """

    def __init__(self, in_dim: int, n_options: int = 4, hidden: tuple[int, int] = (32, 64), termination: bool = True):
        super().__init__()
        h1, h2 = hidden
        self.features = nn.Sequential(nn.Linear(in_dim, h1), nn.ReLU(), nn.Linear(h1, h2), nn.ReLU())
        self.q = nn.Linear(h2, n_options)
        self.termination = nn.Linear(h2, n_options) if termination else None
        self.options_w = nn.Parameter(torch.zeros(n_options, h2, N_ACTIONS))
        self.options_b = nn.Parameter(torch.zeros(n_options, N_ACTIONS))

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None]:
        phi = self.features(x)
        beta = None if self.termination is None else torch.sigmoid(self.termination(phi))
        return phi, self.q(phi), beta

    def logits(self, phi: torch.Tensor, option: torch.Tensor) -> torch.Tensor:
        """Logits of ``π(·|s, ω)`` for ``phi (B, h2)`` and ``option (B,)``, features detached."""
        return torch.einsum("bh,bha->ba", phi.detach(), self.options_w[option]) + self.options_b[option]


@njit(cache=True)
def _compress(x, floor):
    k_n, r_n, d = x.shape
    count = np.zeros((k_n, r_n), dtype=np.int32)
    for k in range(k_n):
        for r in range(r_n):
            c = 0
            for i in range(d):
                v = x[k, r, i]
                if v != 0.0 and abs(v) >= floor:
                    c += 1
            count[k, r] = c
    m = max(1, count.max())
    idx = np.zeros((k_n, r_n, m), dtype=np.int32)
    val = np.zeros((k_n, r_n, m), dtype=np.float32)
    for k in range(k_n):
        for r in range(r_n):
            c = 0
            for i in range(d):
                v = x[k, r, i]
                if v != 0.0 and abs(v) >= floor:
                    idx[k, r, c] = i
                    val[k, r, c] = v
                    c += 1
    return idx, val, count


class SparseRows(NamedTuple):
    """A batch of input rows ``(K, R, dim)`` as their non-zero entries: ``x[k, r, idx[k, r, j]] = val[k, r, j]``."""

    idx: np.ndarray
    """``(K, R, M)`` int32 column of each kept entry (padding beyond ``count`` is unused)."""
    val: np.ndarray
    """``(K, R, M)`` float32 its value."""
    count: np.ndarray
    """``(K, R)`` int32 entries kept per row."""

    @classmethod
    def from_dense(cls, x: np.ndarray, floor: float = 0.0) -> SparseRows:
        """Keep the entries of ``x (K, R, dim)`` that are non-zero and of magnitude ≥ ``floor``."""
        return cls(*_compress(np.ascontiguousarray(x, dtype=np.float32), float(floor)))

    @staticmethod
    def concat(*parts: SparseRows) -> SparseRows:
        """The parts side by side along the row axis R."""
        if len(parts) == 1:
            return parts[0]
        k = parts[0].idx.shape[0]
        rows = sum(p.idx.shape[1] for p in parts)
        m = max(p.idx.shape[2] for p in parts)
        idx = np.zeros((k, rows, m), dtype=np.int32)
        val = np.zeros((k, rows, m), dtype=np.float32)
        r = 0
        for p in parts:
            n, w = p.idx.shape[1:]
            idx[:, r : r + n, :w], val[:, r : r + n, :w] = p.idx, p.val
            r += n
        return SparseRows(idx, val, np.concatenate([p.count for p in parts], axis=1))


@njit(cache=True)
def sparse_linear(idx, val, count, w, out):
    """``out[k, r] = Σ_j val[k, r, j] · w[k, idx[k, r, j]]`` (``out`` zero on entry): x W over the non-zeros.

    ``w (K, dim, H)`` float32, ``out (K, R, H)``. jit-compiled by Numba.
    """
    h_n = w.shape[2]
    for k in range(idx.shape[0]):
        for r in range(idx.shape[1]):
            acc = out[k, r]
            for j in range(count[k, r]):
                x = val[k, r, j]
                row = w[k, idx[k, r, j]]
                for h in range(h_n):
                    acc[h] += x * row[h]
    return out


class StackedParams(NamedTuple):
    """The parameters of K agents' networks, each tensor with a leading axis K.

    ``w1`` is updated by hand (see "The first layer by hand" above) and does not require
    grad; the others are autograd leaves. ``wb``/``bb`` (the termination head) are None in
    the variants without one.
    """

    w1: torch.Tensor
    """``(K, in, h1)`` first shared layer (no autograd)."""
    b1: torch.Tensor
    """``(K, 1, h1)``."""
    w2: torch.Tensor
    """``(K, h1, h2)`` second shared layer."""
    b2: torch.Tensor
    """``(K, 1, h2)``."""
    wq: torch.Tensor
    """``(K, h2, n_options)`` critic head Q_Ω."""
    bq: torch.Tensor
    """``(K, 1, n_options)``."""
    wpi: torch.Tensor
    """``(K, n_options, h2, n_actions)`` intra-option policy weights (zero at the start)."""
    bpi: torch.Tensor
    """``(K, n_options, n_actions)``."""
    wb: torch.Tensor | None
    """``(K, h2, n_options)`` termination head β, or None."""
    bb: torch.Tensor | None
    """``(K, 1, n_options)``, or None."""

    # ----------------------------------------------------------------- the forward pass
    def first_layer(self, x: SparseRows) -> torch.Tensor:
        """``z = x W1`` over the non-zero inputs, ``(K, R, h1)``, outside autograd (a fresh tensor)."""
        out = np.zeros((*x.count.shape, self.w1.shape[2]), dtype=np.float32)
        sparse_linear(x.idx, x.val, x.count, self.w1.detach().numpy(), out)
        return torch.from_numpy(out)

    def features_from(self, z1: torch.Tensor) -> torch.Tensor:
        """Shared features from the first layer's product: ``φ = relu(relu(z1 + b1) W2 + b2)``."""
        h = torch.relu(z1 + self.b1)
        return torch.relu(torch.baddbmm(self.b2, h, self.w2))

    def features(self, x: SparseRows | torch.Tensor) -> torch.Tensor:
        """Shared features ``φ = relu(relu(x W1 + b1) W2 + b2)``, ``x (K, R, in) → (K, R, h2)``.

        ``x`` as :class:`SparseRows` (the trainer) or a dense tensor (tests, teaching).
        """
        if isinstance(x, SparseRows):
            return self.features_from(self.first_layer(x))
        return self.features_from(torch.bmm(x, self.w1))

    def option_values(self, phi: torch.Tensor) -> torch.Tensor:
        """``Q_Ω(s, ·)``, ``(K, R, h2) → (K, R, n_options)``."""
        return torch.baddbmm(self.bq, phi, self.wq)

    def terminations(self, phi: torch.Tensor) -> torch.Tensor:
        """``β(s, ·) = sigmoid(φ Wβ + bβ)``, ``(K, R, h2) → (K, R, n_options)``.

        The sigmoid is taken in float64 and rounded to float32: PyTorch's float32 ``exp`` gives
        a vectorised and a scalar result that differ in the last bit, and which one an agent
        gets would depend on how many agents share the tensor (see the module docstring).
        """
        return torch.sigmoid(torch.baddbmm(self.bb, phi, self.wb).double()).float()

    def option_logits(
        self, phi: torch.Tensor, option: torch.Tensor, agents: torch.Tensor | None = None
    ) -> torch.Tensor:
        """Logits of ``π(·|s, ω_k)`` for one option per agent: ``phi (K, R, h2)``, ``option (K,)`` → ``(K, R, A)``.

        The features are detached here, so the policy loss trains only ``wpi``/``bpi``.
        ``agents`` is ``torch.arange(K)`` (pass it to save making it).
        """
        agents = torch.arange(phi.shape[0]) if agents is None else agents
        return torch.baddbmm(self.bpi[agents, option].unsqueeze(1), phi.detach(), self.wpi[agents, option])

    def all_option_logits(self, phi: torch.Tensor) -> torch.Tensor:
        """Logits of every option's policy, ``(K, R, h2) → (K, R, n_options, A)``."""
        logits = torch.matmul(phi.detach().unsqueeze(1), self.wpi) + self.bpi.unsqueeze(2)  # (K, n_options, R, A)
        return logits.transpose(1, 2)

    # ----------------------------------------------------------------- bookkeeping
    @property
    def n_agents(self) -> int:
        return self.w1.shape[0]

    def tensors(self) -> list[torch.Tensor]:
        """The parameter tensors that exist (the β head left out when absent), ``w1`` first."""
        return [t for t in self if t is not None]

    def autograd_tensors(self) -> list[torch.Tensor]:
        """The tensors trained through autograd: all but ``w1``."""
        return self.tensors()[1:]

    def detached_copy(self) -> StackedParams:
        """A copy with no gradient (the target network)."""
        return StackedParams(*(None if t is None else t.detach().clone() for t in self))

    def copy_(self, other: StackedParams) -> None:
        """Overwrite these tensors in place with ``other``'s (the hard target update)."""
        with torch.no_grad():
            for mine, theirs in zip(self, other, strict=True):
                if mine is not None:
                    mine.copy_(theirs)

    def select(self, keep, requires_grad: bool | None = None) -> StackedParams:
        """The agents ``keep`` only, as new tensors (``requires_grad``: force it; None: as here)."""
        keep = torch.as_tensor(np.asarray(keep), dtype=torch.long)
        out = []
        for t in self:
            if t is None:
                out.append(None)
                continue
            new = t.detach()[keep].clone()
            out.append(new.requires_grad_(t.requires_grad if requires_grad is None else requires_grad))
        return StackedParams(*out)

    def trainable(self) -> StackedParams:
        """This net as the trainer holds it: ``w1`` without grad, every other tensor a leaf with grad."""
        return StackedParams(
            *(None if t is None else t.detach().clone().requires_grad_(i > 0) for i, t in enumerate(self))
        )

    def to_module(self, k: int) -> OptionCriticNet:
        """Agent ``k``'s network as an :class:`OptionCriticNet` (a copy)."""
        in_dim, h1 = self.w1.shape[1:]
        h2, n_options = self.wq.shape[1:]
        net = OptionCriticNet(in_dim, n_options, (h1, h2), termination=self.wb is not None)
        with torch.no_grad():
            net.features[0].weight.copy_(self.w1[k].T)
            net.features[0].bias.copy_(self.b1[k, 0])
            net.features[2].weight.copy_(self.w2[k].T)
            net.features[2].bias.copy_(self.b2[k, 0])
            net.q.weight.copy_(self.wq[k].T)
            net.q.bias.copy_(self.bq[k, 0])
            net.options_w.copy_(self.wpi[k])
            net.options_b.copy_(self.bpi[k])
            if self.wb is not None:
                net.termination.weight.copy_(self.wb[k].T)
                net.termination.bias.copy_(self.bb[k, 0])
        return net

    @classmethod
    def from_modules(cls, nets: Sequence[OptionCriticNet]) -> StackedParams:
        """Stack one-agent networks (as :meth:`trainable` holds them)."""

        def stack(get) -> torch.Tensor:
            return torch.stack([get(n).detach() for n in nets]).contiguous()

        has_beta = nets[0].termination is not None
        return cls(
            w1=stack(lambda n: n.features[0].weight.T),
            b1=stack(lambda n: n.features[0].bias[None]),
            w2=stack(lambda n: n.features[2].weight.T),
            b2=stack(lambda n: n.features[2].bias[None]),
            wq=stack(lambda n: n.q.weight.T),
            bq=stack(lambda n: n.q.bias[None]),
            wpi=stack(lambda n: n.options_w),
            bpi=stack(lambda n: n.options_b),
            wb=stack(lambda n: n.termination.weight.T) if has_beta else None,
            bb=stack(lambda n: n.termination.bias[None]) if has_beta else None,
        ).trainable()


def _uniform(rng: np.random.Generator, fan_in: int, shape: tuple[int, ...]) -> np.ndarray:
    bound = 1.0 / math.sqrt(fan_in)
    return rng.uniform(-bound, bound, size=shape).astype(np.float32)


def init_stacked_params(
    rngs: Sequence[np.random.Generator],
    in_dim: int,
    n_options: int = 4,
    hidden: tuple[int, int] = (32, 64),
    termination: bool = True,
    n_actions: int = N_ACTIONS,
) -> StackedParams:
    """Fresh parameters for ``len(rngs)`` agents, agent ``k`` drawn from ``rngs[k]`` only.

    Linear layers as ``torch.nn.Linear`` initialises them (uniform in ``±1/sqrt(fan_in)``,
    weight then bias, layer by layer); the intra-option policies are zero.
    """
    h1, h2 = hidden
    per_agent = []
    for rng in rngs:
        arrays = {
            "w1": _uniform(rng, in_dim, (in_dim, h1)),
            "b1": _uniform(rng, in_dim, (1, h1)),
            "w2": _uniform(rng, h1, (h1, h2)),
            "b2": _uniform(rng, h1, (1, h2)),
            "wq": _uniform(rng, h2, (h2, n_options)),
            "bq": _uniform(rng, h2, (1, n_options)),
        }
        if termination:
            arrays["wb"] = _uniform(rng, h2, (h2, n_options))
            arrays["bb"] = _uniform(rng, h2, (1, n_options))
        per_agent.append(arrays)

    def stack(name: str) -> torch.Tensor:
        return torch.from_numpy(np.stack([a[name] for a in per_agent]))

    k = len(rngs)
    return StackedParams(
        w1=stack("w1"),
        b1=stack("b1"),
        w2=stack("w2"),
        b2=stack("b2"),
        wq=stack("wq"),
        bq=stack("bq"),
        wpi=torch.zeros(k, n_options, h2, n_actions),
        bpi=torch.zeros(k, n_options, n_actions),
        wb=stack("wb") if termination else None,
        bb=stack("bb") if termination else None,
    ).trainable()
