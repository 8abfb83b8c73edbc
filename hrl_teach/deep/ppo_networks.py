"""PPO's separate actor and critic, for K independent agents at once (parameters stacked on an agent axis).

Background
----------
The paper's PPO (docs/paper_setup.md §7) has two separate multilayer perceptrons with ReLU: an actor
``in → 256 → 512 → 512 → 8`` giving the logits of the 8 compass actions, and a critic
``in → 256 → 512 → 512 → 1`` giving V(s). With ``in = 1024`` place cells that is

    actor  (1024+1)·256 + (256+1)·512 + (512+1)·512 + (512+1)·8 = 660,744
    critic (1024+1)·256 + (256+1)·512 + (512+1)·512 + (512+1)·1 = 657,153
    total                                                       = 1,317,897

the paper's count exactly. Its model-size table names the other sizes by "layers" and
widths; counting ``Linear`` layers per network (the output layer included) reproduces all
four counts at 1024 inputs and 8 actions (see :data:`MODEL_SIZES`):

    ====  ======================  ==========================  ==========
    name  paper's description     hidden widths               parameters
    ====  ======================  ==========================  ==========
    V1    3 layers, 128/256       in → 128 → 256 → out        330,761
    V2    3 layers, 256/512       in → 256 → 512 → out        792,585
    V3    4 layers, 128/256       in → 128 → 256 → 256 → out  462,345
    V4    4 layers, 256/512       in → 256 → 512 → 512 → out  1,317,897
    ====  ======================  ==========================  ==========

Batching K agents
-----------------
To train K agents (seeds or settings) in lockstep, every layer keeps K separate weight
matrices ``W_k`` of shape ``(fan_in, fan_out)`` and biases ``b_k`` of shape ``(1, fan_out)``,
one pair of tensors per agent, and computes agent by agent with one ``torch.addmm`` each:

    y_k = b_k + x_k W_k        for k = 0 … K−1, then stacked to ``(K, B, fan_out)``.

Batch invariance: agent k's arithmetic is the same, bit for bit, whatever K is. Its tensors
have the same shapes for every K, every operation on them is the one it would be alone
(the same kernel, the same reduction order), and its inputs are copied into fresh memory
first (BLAS may choose its path by alignment). One batched ``torch.baddbmm`` over stacked
``(K, fan_in, fan_out)`` weights would be one call instead of K, but it picks kernels and
reduction orders by K, so an agent's numbers changed in the last bits with its batch, which
a long run amplifies (``tests/test_ppo_batch_invariance.py``; cost: ``benchmarks/README_ppo.md``).
Gradient-norm clipping is done per agent (:func:`clip_grad_norm_of_agent_`): a global norm
would couple the agents.

Initialisation (``init``): ``"orthogonal"`` (the default, our choice, that of
Stable-Baselines3, so the benchmark compares like with like): orthogonal weights with gain
√2 in the hidden layers, 0.01 in the actor's output layer (a nearly uniform first policy)
and 1 in the critic's; zero biases. ``"torch"``: what ``nn.Linear`` does by itself, which
is what the authors' code got (docs/paper_setup.md §10): weights and biases uniform in
``±1/√fan_in`` (Kaiming-uniform with ``a = √5``). Each agent's slices are drawn from its own
``torch.Generator``, so an agent's network does not depend on how many agents share the
batch.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from itertools import pairwise

import torch
from torch import nn

__all__ = [
    "INITIALISATIONS",
    "MODEL_SIZES",
    "PAPER_PARAMETER_COUNTS",
    "StackedActorCritic",
    "StackedLinear",
    "StackedMLP",
    "actor_critic_parameter_count",
    "clip_grad_norm_of_agent_",
    "clip_grad_norm_per_agent_",
    "mlp_parameter_count",
]

#: Hidden widths of the paper's four PPO sizes (its model-size table); V4 is the paper's main network.
MODEL_SIZES: dict[str, tuple[int, ...]] = {
    "V1": (128, 256),
    "V2": (256, 512),
    "V3": (128, 256, 256),
    "V4": (256, 512, 512),
}

#: The ways to draw the initial weights (see the module docstring).
INITIALISATIONS: tuple[str, ...] = ("orthogonal", "torch")

#: Parameters of actor + critic as the paper reports them (1024 inputs, 8 actions).
PAPER_PARAMETER_COUNTS: dict[str, int] = {"V1": 330_761, "V2": 792_585, "V3": 462_345, "V4": 1_317_897}


def mlp_parameter_count(sizes: Sequence[int]) -> int:
    """Weights and biases of an MLP with layer sizes ``sizes = (in, h1, ..., out)``: Σ (fan_in + 1)·fan_out."""
    return sum((fan_in + 1) * fan_out for fan_in, fan_out in pairwise(sizes))


def actor_critic_parameter_count(n_inputs: int, hidden: Sequence[int], n_actions: int = 8) -> int:
    """Parameters of one agent's separate actor ``in → hidden → n_actions`` and critic ``in → hidden → 1``."""
    return mlp_parameter_count((n_inputs, *hidden, n_actions)) + mlp_parameter_count((n_inputs, *hidden, 1))


class StackedLinear(nn.Module):
    """K independent affine maps ``y_k = b_k + x_k W_k``, one ``torch.addmm`` per agent.

    ``weights[k]`` is ``(fan_in, fan_out)`` (input-major, so no transpose is needed) and
    ``biases[k]`` is ``(1, fan_out)``, separate tensors per agent; ``weight`` and ``bias`` are
    stacked read-only copies ``(K, fan_in, fan_out)`` and ``(K, 1, fan_out)``. ``forward`` maps
    ``(K, B, fan_in)`` to ``(K, B, fan_out)``.
    """

    def __init__(self, n_agents: int, fan_in: int, fan_out: int) -> None:
        super().__init__()
        self.weights = nn.ParameterList(nn.Parameter(torch.empty(fan_in, fan_out)) for _ in range(n_agents))
        self.biases = nn.ParameterList(nn.Parameter(torch.zeros(1, fan_out)) for _ in range(n_agents))

    @property
    def weight(self) -> torch.Tensor:
        """Every agent's weights stacked, ``(K, fan_in, fan_out)`` (a copy)."""
        return torch.stack([w.detach() for w in self.weights])

    @property
    def bias(self) -> torch.Tensor:
        """Every agent's biases stacked, ``(K, 1, fan_out)`` (a copy)."""
        return torch.stack([b.detach() for b in self.biases])

    def reset_parameters(self, generators: Sequence[torch.Generator], gain: float) -> None:
        """Orthogonal weights (gain ``gain``) and zero biases, agent k's drawn from ``generators[k]``."""
        with torch.no_grad():
            for weight, bias, generator in zip(self.weights, self.biases, generators, strict=True):
                fan_in, fan_out = weight.shape
                w = torch.empty(fan_out, fan_in)  # nn.Linear's layout, so the draw is the usual one
                nn.init.orthogonal_(w, gain=gain, generator=generator)
                weight.copy_(w.T)
                bias.zero_()

    def reset_parameters_torch_default(self, generators: Sequence[torch.Generator]) -> None:
        """``nn.Linear``'s own initialisation, agent k's drawn from ``generators[k]``.

        Weight ``U(−b, b)`` with ``b = gain·√(3/fan_in)``, ``gain = √(2/(1 + a²))``, ``a = √5``
        (Kaiming-uniform), i.e. ``b = 1/√fan_in``; then bias ``U(−1/√fan_in, 1/√fan_in)``; drawn in
        this order in ``nn.Linear``'s ``(fan_out, fan_in)`` layout, so the numbers are those an
        ``nn.Linear`` would get from the same generator.
        """
        with torch.no_grad():
            for weight, bias, generator in zip(self.weights, self.biases, generators, strict=True):
                fan_in, fan_out = weight.shape
                bound = 1.0 / math.sqrt(fan_in)
                w = torch.empty(fan_out, fan_in)
                nn.init.kaiming_uniform_(w, a=math.sqrt(5.0), generator=generator)
                weight.copy_(w.T)
                b = torch.empty(fan_out)
                nn.init.uniform_(b, -bound, bound, generator=generator)
                bias[0].copy_(b)

    def agent_forward(self, k: int, x: torch.Tensor) -> torch.Tensor:
        """Agent k's ``b_k + x W_k`` of ``(B, fan_in)`` inputs."""
        return torch.addmm(self.biases[k], x, self.weights[k])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.stack([self.agent_forward(k, _fresh(x[k])) for k in range(len(self.weights))])


def _fresh(x: torch.Tensor) -> torch.Tensor:
    """A copy of ``x`` in newly allocated memory: the same alignment for every agent, whatever its batch."""
    return x.clone(memory_format=torch.contiguous_format)


class StackedMLP(nn.Module):
    """K independent MLPs ``sizes[0] → ... → sizes[-1]`` with ReLU between layers (none after the last)."""

    def __init__(self, n_agents: int, sizes: Sequence[int]) -> None:
        super().__init__()
        if len(sizes) < 2:
            raise ValueError(f"an MLP needs at least an input and an output size, got {list(sizes)}")
        self.n_agents = n_agents
        self.layers = nn.ModuleList(StackedLinear(n_agents, fan_in, fan_out) for fan_in, fan_out in pairwise(sizes))

    def reset_parameters(
        self, generators: Sequence[torch.Generator], output_gain: float, init: str = "orthogonal"
    ) -> None:
        """Draw every layer's parameters, layer by layer (see the module docstring for ``init``)."""
        if init == "torch":
            for layer in self.layers:
                layer.reset_parameters_torch_default(generators)
            return
        for layer in self.layers[:-1]:
            layer.reset_parameters(generators, gain=math.sqrt(2.0))
        self.layers[-1].reset_parameters(generators, gain=output_gain)

    def agent_forward(self, k: int, x: torch.Tensor) -> torch.Tensor:
        """Agent k's network on ``(B, sizes[0])`` inputs (copied first, see :func:`_fresh`)."""
        *hidden, last = self.layers
        x = _fresh(x)
        for layer in hidden:
            x = torch.relu(layer.agent_forward(k, x))
        return last.agent_forward(k, x)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.stack([self.agent_forward(k, x[k]) for k in range(self.n_agents)])


class StackedActorCritic(nn.Module):
    """Separate actor and critic for ``n_agents`` agents, parameters stacked on a leading agent axis.

    Arguments:
        n_agents: K, the number of independent agents.
        n_inputs: size of an observation (1024 place cells on four rooms, 256 on the one-room mazes).
        hidden: hidden widths, shared by actor and critic (default the paper's ``(256, 512, 512)``;
            see :data:`MODEL_SIZES`).
        n_actions: number of discrete actions (8 compass headings).
        generators: one ``torch.Generator`` per agent for the initial weights (default: seeds 0..K−1).
        init: ``"orthogonal"`` (default, SB3's gains) or ``"torch"`` (``nn.Linear``'s own), see the module docstring.

    ``logits(obs)`` maps ``(K, B, n_inputs)`` to ``(K, B, n_actions)``; ``value(obs)`` to ``(K, B)``.
    """

    def __init__(
        self,
        n_agents: int,
        n_inputs: int,
        hidden: Sequence[int] = MODEL_SIZES["V4"],
        n_actions: int = 8,
        generators: Sequence[torch.Generator] | None = None,
        init: str = "orthogonal",
    ) -> None:
        super().__init__()
        if init not in INITIALISATIONS:
            raise ValueError(f"unknown initialisation {init!r}; choose one of {list(INITIALISATIONS)}")
        if generators is None:
            generators = [torch.Generator().manual_seed(k) for k in range(n_agents)]
        if len(generators) != n_agents:
            raise ValueError(f"need one generator per agent: {n_agents} agents, {len(generators)} generators")
        self.n_agents, self.n_inputs, self.hidden, self.n_actions = n_agents, n_inputs, tuple(hidden), n_actions
        self.actor = StackedMLP(n_agents, (n_inputs, *hidden, n_actions))
        self.critic = StackedMLP(n_agents, (n_inputs, *hidden, 1))
        # Draw order per agent: actor layers first, then critic layers (independent of K).
        self.actor.reset_parameters(generators, output_gain=0.01, init=init)
        self.critic.reset_parameters(generators, output_gain=1.0, init=init)

    def logits(self, obs: torch.Tensor) -> torch.Tensor:
        """Action logits ``(K, B, n_actions)`` of observations ``(K, B, n_inputs)``."""
        return self.actor(obs)

    def value(self, obs: torch.Tensor) -> torch.Tensor:
        """State values ``(K, B)`` of observations ``(K, B, n_inputs)``."""
        return self.critic(obs).squeeze(-1)

    def agent_logits(self, k: int, obs: torch.Tensor) -> torch.Tensor:
        """Agent k's action logits ``(B, n_actions)`` of its observations ``(B, n_inputs)``."""
        return self.actor.agent_forward(k, obs)

    def agent_value(self, k: int, obs: torch.Tensor) -> torch.Tensor:
        """Agent k's state values ``(B,)`` of its observations ``(B, n_inputs)``."""
        return self.critic.agent_forward(k, obs).squeeze(-1)

    def _agent_tensors(self, k: int) -> dict[str, torch.Tensor]:
        """Agent k's own parameter tensors, by the name of the stacked parameter (``actor.layers.0.weight``, …)."""
        tensors = {}
        for prefix, mlp in (("actor", self.actor), ("critic", self.critic)):
            for i, layer in enumerate(mlp.layers):
                tensors[f"{prefix}.layers.{i}.weight"] = layer.weights[k]
                tensors[f"{prefix}.layers.{i}.bias"] = layer.biases[k]
        return tensors

    def agent_parameter_list(self, k: int) -> list[nn.Parameter]:
        """Agent k's parameters (the tensors its optimiser steps and its gradient clipping sees)."""
        return list(self._agent_tensors(k).values())

    def parameters_per_agent(self) -> int:
        """Parameters of one agent (actor + critic)."""
        return sum(p.numel() for p in self.parameters()) // self.n_agents

    def agent_parameters(self, k: int) -> dict[str, torch.Tensor]:
        """A copy of agent ``k``'s parameters by name (as in :meth:`named_parameters` of a stacked layer)."""
        return {name: p.detach().clone() for name, p in self._agent_tensors(k).items()}

    def load_agent_parameters(self, k: int, slices: dict[str, torch.Tensor]) -> None:
        """Write agent ``k``'s slices (as returned by :meth:`agent_parameters`) back."""
        with torch.no_grad():
            for name, p in self._agent_tensors(k).items():
                p.copy_(slices[name])


def clip_grad_norm_of_agent_(grads: Sequence[torch.Tensor], max_norm: float | torch.Tensor) -> torch.Tensor:
    """Scale one agent's gradients so that their global norm is at most ``max_norm``; returns the norm before.

    ``‖g‖ = sqrt(Σ_p ‖g_p‖²)`` over the agent's tensors, each multiplied by
    ``min(1, max_norm / (‖g‖ + 1e-6))``: the formula of ``torch.nn.utils.clip_grad_norm_``.
    ``inf`` disables clipping. The same operations for every agent, whatever its batch.
    """
    norm = torch.linalg.vector_norm(torch.stack([torch.linalg.vector_norm(g) for g in grads]))
    scale = (torch.as_tensor(max_norm, dtype=norm.dtype, device=norm.device) / (norm + 1e-6)).clamp(max=1.0)
    if bool(scale < 1.0):  # a gradient inside the ball (or max_norm inf): times 1.0 would change no bit; skip it
        for g in grads:
            g.mul_(scale)
    return norm


def clip_grad_norm_per_agent_(parameters: Iterable[torch.Tensor], max_norm: torch.Tensor) -> torch.Tensor:
    """Clip stacked ``(K, …)`` gradients agent by agent (:func:`clip_grad_norm_of_agent_` on each slice ``[k]``).

    For agent k, ``‖g_k‖ = sqrt(Σ_p ‖∂L_k/∂p[k]‖²)`` over all its slices ``p[k]``, and its
    gradients are multiplied by ``min(1, max_norm[k] / (‖g_k‖ + 1e-6))``, so that one agent's
    large gradient never shrinks another's. ``max_norm`` is ``(K,)``; returns the ``(K,)`` norms.
    """
    grads = [p.grad for p in parameters if p.grad is not None]
    n_agents = grads[0].shape[0]
    return torch.stack([clip_grad_norm_of_agent_([g[k] for g in grads], max_norm[k]) for k in range(n_agents)])
