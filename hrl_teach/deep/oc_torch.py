"""The torch backend: the Option-Critic step as the readable losses of :mod:`hrl_teach.deep.oc_losses` and autograd.

The reference for :mod:`hrl_teach.deep.oc_numba`. Forward passes are ``torch.baddbmm`` over
the stacked weights of K agents (:class:`~hrl_teach.deep.networks.StackedParams`); the losses
are *summed* over agents, so each agent's gradient stays its own, and one RMSprop step over
the stacked weights is exactly K independent steps (:class:`~hrl_teach.deep.rmsprop.StackedRMSprop`).
The first layer's product ``z1 = x W1`` enters autograd as a leaf; its gradient updates ``W1``
by hand (:mod:`hrl_teach.deep.networks`, "The first layer by hand"). Transcendental functions
of the policy are taken in float64, so an agent's numbers do not depend on K.
"""

from __future__ import annotations

import numpy as np
import torch

from hrl_teach.deep import oc_losses as L
from hrl_teach.deep.networks import SparseRows, StackedParams
from hrl_teach.deep.oc_backend import Act, AgentCoefficients, LearnRows
from hrl_teach.deep.rmsprop import StackedRMSprop

__all__ = ["TorchBackend"]


class TorchBackend:
    """The Option-Critic step by autograd over the losses of :mod:`hrl_teach.deep.oc_losses`."""

    def __init__(self, config) -> None:
        self.cfg = config

    def bind(
        self, params: StackedParams, target: StackedParams, optimiser: StackedRMSprop, coef: AgentCoefficients
    ) -> None:
        self.params, self.target, self.optimiser = params, target, optimiser
        # the coefficients in the dtypes and shapes the losses take
        self.xi = torch.from_numpy(coef.xi.astype(np.float32))
        self.entropy_reg = torch.from_numpy(coef.entropy_reg)
        self.temperature = torch.from_numpy(coef.temperature)[:, None]
        self.gamma = coef.gamma.astype(np.float32)[:, None]
        self.agents = torch.arange(params.n_agents)

    def act(self, x: SparseRows) -> Act:
        """The online net at s, kept with its autograd graph: the next actor loss needs exactly these values."""
        params = self.params
        z1 = params.first_layer(x).requires_grad_()
        phi = params.features_from(z1)
        q = params.option_values(phi)[:, 0]
        beta = None if params.wb is None else params.terminations(phi)[:, 0]
        with torch.no_grad():
            logits = params.all_option_logits(phi)[:, 0].double() / self.temperature[:, :, None]
            probs = torch.softmax(logits, dim=-1).numpy()  # float64: the same bits for any K (networks docstring)
        return Act(
            x=x,
            q=q.detach().numpy(),
            beta_head=None if beta is None else beta.detach().numpy(),
            probs=probs,
            graph={"z1": z1, "phi": phi, "q_t": q, "beta_t": beta},
        )

    def learn(self, act: Act, rows: LearnRows, critic: bool, epsilon: np.ndarray) -> None:
        """One RMSprop step on the summed losses of all agents (actor, plus critic on critic steps)."""
        cfg, params = self.cfg, self.params
        option_t, reward_t = torch.from_numpy(rows.option), torch.from_numpy(rows.reward)
        not_terminal = torch.from_numpy(rows.alive)
        discount = torch.from_numpy(self.gamma * rows.alive)  # γ·(1 − terminated): no bootstrap from a terminal s′
        graph = act.graph
        q0 = graph["q_t"].detach()
        if critic:  # online net at the minibatch's states, with gradient
            z1_batch = params.first_layer(rows.xb).requires_grad_()
            q_batch = params.option_values(params.features_from(z1_batch))
        # Online β at s′ (no gradient, unless the termination loss is taken at s′) and the target's Q′(s′, ·).
        learned = params.wb is not None
        next_grad = learned and cfg.termination_state == "s_next"
        z1_next = phi_next = beta_next_all = None
        if learned:
            z1_next = params.first_layer(rows.xn).requires_grad_(next_grad)
            with torch.set_grad_enabled(next_grad):
                phi_next = params.features_from(z1_next)
                beta_next_all = params.terminations(phi_next)
        with torch.no_grad():
            q_next_target = self.target.option_values(self.target.features(rows.xn))
            if learned:
                beta_next = beta_next_all.detach().gather(-1, option_t.unsqueeze(-1)).squeeze(-1)
            else:
                beta_next = torch.from_numpy(rows.fixed_beta)
            g = L.option_value_target(reward_t, discount, q_next_target, beta_next, option_t)

        # Actor, on the current transition (row 0).
        advantage = g[:, 0] - q0.gather(1, option_t[:, :1]).squeeze(1) if cfg.policy_baseline else g[:, 0]
        logits = params.option_logits(graph["phi"], option_t[:, 0], self.agents)[:, 0]
        policy, _ = L.intra_option_policy_loss(  # in float64: the same bits for any K (networks docstring)
            logits.double(), torch.from_numpy(rows.action), advantage.double(), self.entropy_reg, self.temperature
        )
        loss = policy.float()
        if learned:
            if cfg.termination_state == "s":
                beta_at, q_at = graph["beta_t"], q0
            else:  # Bacon et al.: at s′, and only where s′ is not terminal
                beta_at = beta_next_all[:, 0]
                with torch.no_grad():
                    q_at = params.option_values(phi_next[:, :1])[:, 0]
            v = L.option_state_value(q_at, cfg.option_value, torch.from_numpy(epsilon.astype(np.float32)))
            loss = loss + L.termination_loss(beta_at, q_at, option_t[:, 0], self.xi, not_terminal[:, 0], v)

        # Critic, on the minibatch (rows 1..).
        if critic:
            loss = loss + L.critic_loss(q_batch, option_t[:, 1:], g[:, 1:])

        # Sum over agents (never a mean: each agent's gradient must stay its own), one RMSprop step.
        self.optimiser.zero_grad()
        loss.sum().backward()
        self.optimiser.step()
        first_layer = [(act.x, graph["z1"])]
        if critic:
            first_layer.append((rows.xb, z1_batch))
        if next_grad:
            first_layer.append((rows.xn, z1_next))
        first_layer = [(x, z.grad) for x, z in first_layer if z.grad is not None]
        if first_layer:  # W1 by hand, from every input that reached the loss
            xs, grads = zip(*first_layer, strict=True)
            self.optimiser.step_first_layer(SparseRows.concat(*xs), torch.cat(grads, dim=1))
