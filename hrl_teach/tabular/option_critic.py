r"""Tabular Option-Critic (Bacon, Harb & Precup 2017, "The Option-Critic Architecture", AAAI, Algorithm 1).

Background
----------
An *option* ω is a policy π_ω(a|s) with a termination probability β_ω(s). Option-Critic
learns both, for every option, by gradient ascent on the return, while a critic evaluates
them. The policy over options picks a new option whenever the current one terminates.

Parametrisation (tabular, all weights zero at the start, as in the paper):

* intra-option policies, Boltzmann: ``π(a|s,ω) = exp(θ[s,ω,a]/τ) / Σ_b exp(θ[s,ω,b]/τ)``;
* terminations, sigmoid: ``β_ω(s) = σ(ϑ[s,ω]) = 1 / (1 + exp(−ϑ[s,ω]))``;
* policy over options: ε-greedy on ``Q_Ω(s, ·)``.

Key equations (Bacon et al. 2017, §"Learning options" and Algorithm 1)
----------------------------------------------------------------------
* option value: ``Q_Ω(s,ω) = Σ_a π(a|s,ω) Q_U(s,ω,a)``
* value upon arrival: ``U(ω,s′) = (1 − β_ω(s′)) Q_Ω(s′,ω) + β_ω(s′) V_Ω(s′)``
* critic (intra-option TD on Q_U):
  ``δ = r + γ_t U(ω,s′) − Q_U(s,ω,a)``, ``Q_U(s,ω,a) ← Q_U(s,ω,a) + α_Q δ``
  (``γ_t = 0`` when s′ is terminal: no bootstrap; a time-limit truncation bootstraps)
* intra-option policy gradient (Theorem 1):
  ``θ[s,ω,·] ← θ[s,ω,·] + α_θ ∂log π(a|s,ω)/∂θ[s,ω,·] · (Q_U(s,ω,a) − b)``, with
  ``∂log π(a|s,ω)/∂θ[s,ω,b] = (1[a = b] − π(b|s,ω)) / τ``, and baseline ``b = 0``
  (Algorithm 1) or ``b = Q_Ω(s,ω)`` (the code's ``--baseline``)
* termination gradient (Theorem 2), at s′ for the option ω that was active:
  ``ϑ[s′,ω] ← ϑ[s′,ω] − α_ϑ ∂β_ω(s′)/∂ϑ · (Q_Ω(s′,ω) − V_Ω(s′) + ξ)``, with
  ``∂β/∂ϑ = β(1 − β)``; ``A_Ω = Q_Ω − V_Ω`` is the advantage of continuing, and ``ξ ≥ 0``
  a termination regulariser: larger ξ makes terminating look worse, so options last longer.
* ``V_Ω(s)``: ``"max"``: ``max_ω Q_Ω(s,ω)`` (intra-option Q-learning, Algorithm 1);
  ``"expected"``: ``Σ_ω π_Ω(ω|s) Q_Ω(s,ω)`` under the policy over options, for ε-greedy
  ``(1 − ε) max_ω Q_Ω(s,ω) + ε mean_ω Q_Ω(s,ω)``.

Pseudocode (Algorithm 1, ``update_order="paper"``)::

    s ← s₀;  ω ← ε-greedy(Q_Ω(s, ·))
    repeat
        a ~ π(·|s,ω);  take a, observe r, s′
        δ ← r + γ_t U(ω,s′) − Q_U(s,ω,a);  Q_U(s,ω,a) += α_Q δ          # critic_update
        θ[s,ω] += α_θ ∂log π(a|s,ω) (Q_U(s,ω,a) − b)                     # intra_option_policy_update
        ϑ[s′,ω] −= α_ϑ ∂β_ω(s′) (Q_Ω(s′,ω) − V_Ω(s′) + ξ)                # termination_update
        if β_ω(s′) terminates: ω ← ε-greedy(Q_Ω(s′, ·))
        s ← s′
    until s′ is terminal or the time limit

Hyperparameters and their sources
---------------------------------
"README" is ``fourrooms/README.md`` of the authors' code, https://github.com/jeanharb/option_critic
(the paper's four-rooms paragraph and the command
``python transfer.py --baseline --discount=0.99 --epsilon=0.01 --noptions=4 --lr_critic=0.5
--lr_intra=0.25 --lr_term=0.25 --nruns=100 --nsteps=1000``); "code" is ``fourrooms/transfer.py``
and ``fourrooms/fourrooms.py`` there; "paper" the AAAI text. (?) marks a value we could not
check against the paper's text itself.

=================  ==============  ==========================================================
name               default         source
=================  ==============  ==========================================================
``lr_critic``      0.5             README command (code's argparse default is 1e-2)
``lr_intra``       0.25            README command (code default 1e-3)
``lr_term``        0.25            README command (code default 1e-3)
``gamma``          0.99            paper ("The discount factor was 0.99"), README, code
``epsilon``        0.01            README command; paper: ε-soft policy over options (Alg. 1).
                                   The code never uses it (its policy over options is softmax)
``temperature``    1e-3            paper ("For all Boltzmann policies ... 0.001");
                                   code default 1e-2, which the README command keeps
``xi``             0.0             code and paper's four-rooms section: no regulariser
                                   (the paper's Atari runs add ξ = 0.01 (?))
``n_options``      4 (and 8)       paper's figure (4 and 8 options), README command (4)
max steps          1000            README command ``--nsteps=1000``; GridMaze's default
episodes           2000, switch    code switches at ``episode == 1000``; the paper's figure
                   after 1000      spans 2000 episodes (?) (code's default ``--nepisodes`` 250)
runs               350             the paper's figure caption, from memory (?); README: 100
initial weights    0               paper ("All the weights were initialized to zero"), code
=================  ==============  ==========================================================

Named deviations: paper (default) vs the authors' code (``preset="bacon_code"``)
----------------------------------------------------------------------------------
* ``temperature``: 1e-3 (paper) vs 1e-2 (code).
* ``baseline``: ``False`` (Algorithm 1 uses Q_U) vs ``True`` (README command: Q_U − Q_Ω).
* ``policy_over_options``: ``"epsilon_greedy"`` (Algorithm 1) vs ``"softmax"``: the code
  samples options from a Boltzmann distribution over Q_Ω with the same temperature (its
  ``EgreedyPolicy`` line is commented out), so ``--epsilon`` has no effect there.
* ``q_omega``: ``"from_q_u"`` (Q_Ω = Σ_a π Q_U, the paper's definition) vs ``"learned"``:
  the code learns a separate table Q_Ω(s,ω) by intra-option Q-learning with the same
  target U and learning rate, and Q_U bootstraps from that table.
* ``update_order``: ``"paper"`` (Algorithm 1, above) vs ``"code"``: the code first samples
  the termination at s′ and the next option ω′ and action a′, then updates the critic for
  (s, ω, a), and then takes the policy gradient at (s′, ω′, a′) with Q_U(s′,ω′,a′) and the
  termination gradient at s′ for the *new* option ω′ (Algorithm 1: at (s, ω, a), and for
  the option ω that was active when s′ was reached).
* ``intra_gradient``: ``"exact"`` (∂log π/∂θ includes 1/τ) vs ``"code"``: the code steps
  θ by ``α (1[a=b] − π_b) (Q_U − b)`` without the 1/τ, i.e. the exact gradient with
  ``α_θ·τ``; we implement it as that effective learning rate.
* dynamics: the 1999 dynamics of the paper's text vs :func:`bacon_code_dynamics`.
* Not reproduced (small): the code also updates θ and ϑ at the terminal state (never used
  until the goal moves), samples β once more after the last step, and the TD error of its
  Q_Ω table subtracts Q_Ω(s,ω) as read one step earlier (it differs from the current value
  only after a step that stayed in place with the same option).

The update functions take one transition (rlax-style names ``s_tm1, w_tm1, a_tm1, r_t,
discount_t``) and change only the entries the equations name; the episode loop
:func:`run_option_critic_episodes` is jitted with numba and draws only ``rng.random()``, so
``NUMBA_DISABLE_JIT=1`` gives identical results.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any, NamedTuple

import numpy as np
from numba import njit

from hrl_teach.envs.grid import GridMaze
from hrl_teach.tabular.model import GridModel, grid_model, njit_loop, sample_start, sample_step
from hrl_teach.tabular.policies import argmax_random_tie, row_max

__all__ = [
    "OPTION_CRITIC_PRESETS",
    "V_OMEGA_MODES",
    "OptionCriticConfig",
    "OptionCriticParams",
    "OptionCriticResult",
    "OptionCriticSettings",
    "bacon_code_dynamics",
    "boltzmann_probs",
    "choose_option",
    "critic_update",
    "init_params",
    "intra_option_policy_update",
    "option_critic",
    "option_critic_config",
    "option_value",
    "q_omega_update",
    "run_option_critic_episodes",
    "sample_from_probs",
    "sigmoid",
    "state_value",
    "termination_update",
    "train_option_critic",
    "utility_upon_arrival",
]

#: Estimates of V_Ω(s) (module docstring) → code used by the jitted loop.
V_OMEGA_MODES = {"max": 0, "expected": 1}
_POLICIES_OVER_OPTIONS = {"epsilon_greedy": 0, "softmax": 1}
_Q_OMEGA_MODES = ("from_q_u", "learned")
_UPDATE_ORDERS = ("paper", "code")
_INTRA_GRADIENTS = ("exact", "code")


# =========================================================================== pure updates (one transition)
@njit(cache=True, inline="always")
def sigmoid(x):
    """``σ(x) = 1 / (1 + exp(−x))`` (``σ(−∞) = 0``). jit-compiled by Numba."""
    if x >= 0.0:
        return 1.0 / (1.0 + math.exp(-x))
    z = math.exp(x)
    return z / (1.0 + z)


@njit(cache=True, inline="always")
def option_value(pi_row, q_u_row):
    """``Q_Ω(s,ω) = Σ_a π(a|s,ω) Q_U(s,ω,a)`` for one ``(s, ω)``. jit-compiled by Numba."""
    total = 0.0
    for a in range(pi_row.shape[0]):
        total += pi_row[a] * q_u_row[a]
    return total


@njit(cache=True, inline="always")
def boltzmann_probs(prefs, temperature, out):
    """``out_i = exp((h_i − max h)/τ) / Σ_j exp((h_j − max h)/τ)``; returns ``out``.

    The same numbers as :func:`hrl_teach.tabular.policies.softmax`, with :func:`row_max`
    for the maximum. jit-compiled by Numba.
    """
    top = row_max(prefs)
    total = 0.0
    for i in range(prefs.shape[0]):
        out[i] = math.exp((prefs[i] - top) / temperature)
        total += out[i]
    for i in range(prefs.shape[0]):
        out[i] /= total
    return out


@njit(cache=True, inline="always")
def _exp_sum(x, top, temperature):
    total = 0.0
    for i in range(x.shape[0]):
        total += math.exp((x[i] - top) / temperature)
    return total


@njit(cache=True, inline="always")
def state_value(q_omega_row, v_mode, choose_mode, epsilon, temperature):
    """``V_Ω(s)`` from ``Q_Ω(s, ·)``. jit-compiled by Numba.

    ``v_mode`` 0 (``"max"``): ``max_ω Q_Ω(s,ω)``. 1 (``"expected"``): the expectation under
    the policy over options: ``(1 − ε) max + ε mean`` for ε-greedy (``choose_mode`` 0), or
    ``Σ_ω softmax(Q_Ω/τ)_ω Q_Ω(s,ω)`` for the code's softmax (``choose_mode`` 1).
    """
    top = row_max(q_omega_row)
    if v_mode == 0:
        return top
    n = q_omega_row.shape[0]
    if choose_mode == 1:  # Σ_i p_i q_i with p = boltzmann_probs(q/τ), without allocating p
        total = _exp_sum(q_omega_row, top, temperature)
        value = 0.0
        for i in range(n):
            value += math.exp((q_omega_row[i] - top) / temperature) / total * q_omega_row[i]
        return value
    total = 0.0
    for i in range(n):
        total += q_omega_row[i]
    return (1.0 - epsilon) * top + epsilon * total / n


@njit(cache=True, inline="always")
def utility_upon_arrival(q_omega_row, w, beta, v):
    """``U(ω,s′) = (1 − β_ω(s′)) Q_Ω(s′,ω) + β_ω(s′) V_Ω(s′)`` (``q_omega_row`` is ``Q_Ω(s′,·)``).

    jit-compiled by Numba.
    """
    return (1.0 - beta) * q_omega_row[w] + beta * v


@njit(cache=True, inline="always")
def critic_update(q_u, s_tm1, w_tm1, a_tm1, r_t, discount_t, u_t, alpha):
    """``δ = r + γ_t U(ω,s′) − Q_U(s,ω,a)``; ``Q_U(s,ω,a) += α δ`` in place; returns δ.

    Only ``q_u[s_tm1, w_tm1, a_tm1]`` changes. jit-compiled by Numba.
    """
    td_error = r_t + discount_t * u_t - q_u[s_tm1, w_tm1, a_tm1]
    q_u[s_tm1, w_tm1, a_tm1] += alpha * td_error
    return td_error


@njit(cache=True, inline="always")
def q_omega_update(q_omega, s_tm1, w_tm1, r_t, discount_t, u_t, alpha):
    """Intra-option Q-learning of a separate Q_Ω table (the code's critic, ``q_omega="learned"``).

    ``δ = r + γ_t U(ω,s′) − Q_Ω(s,ω)``; ``Q_Ω(s,ω) += α δ`` in place; returns δ
    (Sutton, Precup & Singh 1999, intra-option Q-learning). jit-compiled by Numba.
    """
    td_error = r_t + discount_t * u_t - q_omega[s_tm1, w_tm1]
    q_omega[s_tm1, w_tm1] += alpha * td_error
    return td_error


@njit(cache=True, inline="always")
def intra_option_policy_update(theta_row, pi_row, a, signal, alpha, temperature):
    """One intra-option policy-gradient step on the preferences of one ``(s, ω)`` (Theorem 1).

    ``θ[s,ω,b] += α · signal · (1[a = b] − π(b|s,ω)) / τ`` for every action b, with
    ``signal = Q_U(s,ω,a) − baseline``; then ``pi_row`` is refreshed to
    ``softmax(θ[s,ω]/τ)``. ``theta_row``/``pi_row`` are the rows ``theta[s, ω]``,
    ``pi[s, ω]`` (views, changed in place). jit-compiled by Numba.
    """
    scale = alpha * signal / temperature
    changed = False
    for b in range(theta_row.shape[0]):
        indicator = 1.0 if b == a else 0.0
        updated = theta_row[b] + scale * (indicator - pi_row[b])
        changed = changed or updated != theta_row[b]
        theta_row[b] = updated
    if changed:  # a saturated policy (π(a) = 1) or a zero signal leaves θ, hence π, as they were
        boltzmann_probs(theta_row, temperature, pi_row)


@njit(cache=True, inline="always")
def termination_update(vartheta, s_t, w, advantage, xi, alpha):
    """``ϑ[s′,ω] −= α β(1 − β)(A_Ω(s′,ω) + ξ)`` with ``β = σ(ϑ[s′,ω])`` (Theorem 2); returns the new β.

    Only ``vartheta[s_t, w]`` changes. jit-compiled by Numba.
    """
    beta = sigmoid(vartheta[s_t, w])
    vartheta[s_t, w] -= alpha * beta * (1.0 - beta) * (advantage + xi)
    return sigmoid(vartheta[s_t, w])


# =========================================================================== sampling
@njit(cache=True, inline="always")
def sample_from_probs(probs, rng):
    """Index ``i`` with probability ``probs[i]`` (one ``rng.random()``). jit-compiled by Numba."""
    u = rng.random()
    acc = 0.0
    for i in range(probs.shape[0]):
        acc += probs[i]
        if u < acc:
            return i
    return probs.shape[0] - 1


@njit(cache=True, inline="always")
def choose_option(q_omega_row, choose_mode, epsilon, temperature, rng):
    """The policy over options: ε-greedy (``choose_mode`` 0) or softmax (1) on ``Q_Ω(s,·)``.

    With a single option nothing is drawn. jit-compiled by Numba.
    """
    n = q_omega_row.shape[0]
    if n == 1:
        return 0
    if choose_mode == 1:  # sample_from_probs(boltzmann_probs(q/τ)), the same numbers without allocating
        top = row_max(q_omega_row)
        total = _exp_sum(q_omega_row, top, temperature)
        u = rng.random()
        acc = 0.0
        for i in range(n):
            acc += math.exp((q_omega_row[i] - top) / temperature) / total
            if u < acc:
                return i
        return n - 1
    if rng.random() < epsilon:
        return min(n - 1, int(rng.random() * n))
    return argmax_random_tie(q_omega_row, rng)


# =========================================================================== parameters and settings
class OptionCriticParams(NamedTuple):
    """The learned tables (S states, O options, A actions); the loop changes them in place."""

    theta: np.ndarray
    """``(S, O, A)`` intra-option preferences θ: ``π(a|s,ω) ∝ exp(θ[s,ω,a]/τ)``."""
    vartheta: np.ndarray
    """``(S, O)`` termination logits ϑ: ``β_ω(s) = σ(ϑ[s,ω])``."""
    q_u: np.ndarray
    """``(S, O, A)`` critic Q_U(s, ω, a)."""
    q_omega: np.ndarray
    """``(S, O)`` Q_Ω(s, ω): kept equal to Σ_a π Q_U (``"from_q_u"``) or learned (``"learned"``)."""
    pi: np.ndarray
    """``(S, O, A)`` cache of ``softmax(θ[s,ω]/τ)``, refreshed whenever θ[s,ω] changes."""


class OptionCriticSettings(NamedTuple):
    """The scalars of :class:`OptionCriticConfig` in the form the jitted loop takes."""

    lr_critic: float
    lr_intra: float
    """Effective step of the exact gradient (``lr_intra·τ`` for ``intra_gradient="code"``)."""
    lr_term: float
    gamma: float
    epsilon: float
    temperature: float
    xi: float
    v_mode: int
    choose_mode: int
    baseline: bool
    learned_q_omega: bool
    code_order: bool


def init_params(n_states: int, n_options: int, n_actions: int, vartheta: float = 0.0) -> OptionCriticParams:
    """All weights zero (π uniform, β = σ(``vartheta``) = 1/2, Q_U = Q_Ω = 0), as in the paper."""
    return OptionCriticParams(
        theta=np.zeros((n_states, n_options, n_actions)),
        vartheta=np.full((n_states, n_options), float(vartheta)),
        q_u=np.zeros((n_states, n_options, n_actions)),
        q_omega=np.zeros((n_states, n_options)),
        pi=np.full((n_states, n_options, n_actions), 1.0 / n_actions),
    )


# =========================================================================== the episode loop
# The loops read the tables and settings into local variables first: numba then keeps them in
# registers, where reading NamedTuple fields inside branches costs reference counting per step.
@njit(cache=True)
def run_option_critic_episodes(model, params, settings, n_episodes, rng, steps, returns, terminations):
    """Run ``n_episodes`` of Option-Critic on ``model``, updating ``params`` in place.

    ``steps[e]``, ``returns[e]`` and ``terminations[e]`` receive each episode's length,
    undiscounted return and number of option terminations (a new option was chosen; the
    option running when the episode ends is not counted). ``settings.code_order`` picks
    the order of Algorithm 1 or of the authors' code (module docstring). jit-compiled by Numba.
    """
    theta, vartheta, q_u, q_omega, pi = params
    h = settings
    if h.code_order:
        _episodes_code_order(
            model, theta, vartheta, q_u, q_omega, pi, n_episodes, h.lr_critic, h.lr_intra, h.lr_term, h.gamma,
            h.epsilon, h.temperature, h.xi, h.v_mode, h.choose_mode, h.baseline, h.learned_q_omega,
            rng, steps, returns, terminations,
        )  # fmt: skip
    else:
        _episodes_paper_order(
            model, theta, vartheta, q_u, q_omega, pi, n_episodes, h.lr_critic, h.lr_intra, h.lr_term, h.gamma,
            h.epsilon, h.temperature, h.xi, h.v_mode, h.choose_mode, h.baseline, h.learned_q_omega,
            rng, steps, returns, terminations,
        )  # fmt: skip


@njit_loop
def _episodes_paper_order(
    model, theta, vartheta, q_u, q_omega, pi, n_episodes, lr_critic, lr_intra, lr_term, gamma,
    epsilon, tau, xi, v_mode, choose_mode, baseline, learned_q_omega, rng, steps, returns, terminations,
):  # fmt: skip
    """Algorithm 1 of Bacon et al. (2017), line by line. jit-compiled by Numba."""
    for e in range(n_episodes):
        s = sample_start(model, rng)
        w = choose_option(q_omega[s], choose_mode, epsilon, tau, rng)
        total = 0.0
        switches = 0
        t = 0
        while True:
            a = sample_from_probs(pi[s, w], rng)
            s_next, r, terminated, truncated = sample_step(model, s, a, t, rng)
            t += 1
            total += r
            discount = 0.0 if terminated else gamma
            # 1. options evaluation: the critic's target uses U(ω, s′)
            beta = sigmoid(vartheta[s_next, w])
            v_next = state_value(q_omega[s_next], v_mode, choose_mode, epsilon, tau)
            u = utility_upon_arrival(q_omega[s_next], w, beta, v_next)
            if learned_q_omega:
                q_omega_update(q_omega, s, w, r, discount, u, lr_critic)
            critic_update(q_u, s, w, a, r, discount, u, lr_critic)
            # 2. options improvement: intra-option policy at (s, ω, a) ...
            if not learned_q_omega:
                q_omega[s, w] = option_value(pi[s, w], q_u[s, w])
            signal = q_u[s, w, a]
            if baseline:
                signal -= q_omega[s, w]
            intra_option_policy_update(theta[s, w], pi[s, w], a, signal, lr_intra, tau)
            if not learned_q_omega:
                q_omega[s, w] = option_value(pi[s, w], q_u[s, w])
            # ... and termination at s′ for the option ω that brought us there
            if not terminated:
                v_next = state_value(q_omega[s_next], v_mode, choose_mode, epsilon, tau)
                beta = termination_update(vartheta, s_next, w, q_omega[s_next, w] - v_next, xi, lr_term)
            if terminated or truncated:
                break
            # 3. ω may terminate in s′ (β > 0 guards the draw: a never-ending option draws nothing)
            if beta > 0.0 and rng.random() < beta:
                w = choose_option(q_omega[s_next], choose_mode, epsilon, tau, rng)
                switches += 1
            s = s_next
        steps[e] = t
        returns[e] = total
        terminations[e] = switches


@njit_loop
def _episodes_code_order(
    model, theta, vartheta, q_u, q_omega, pi, n_episodes, lr_critic, lr_intra, lr_term, gamma,
    epsilon, tau, xi, v_mode, choose_mode, baseline, learned_q_omega, rng, steps, returns, terminations,
):  # fmt: skip
    """The order of the authors' ``transfer.py`` (module docstring). jit-compiled by Numba."""
    for e in range(n_episodes):
        s = sample_start(model, rng)
        w = choose_option(q_omega[s], choose_mode, epsilon, tau, rng)
        a = sample_from_probs(pi[s, w], rng)
        total = 0.0
        switches = 0
        t = 0
        while True:
            s_next, r, terminated, truncated = sample_step(model, s, a, t, rng)
            t += 1
            total += r
            discount = 0.0 if terminated else gamma
            # the code first lets ω terminate in s′ and picks the next option and action
            w_old = w
            beta = sigmoid(vartheta[s_next, w_old])
            if not terminated:
                if beta > 0.0 and rng.random() < beta:
                    w = choose_option(q_omega[s_next], choose_mode, epsilon, tau, rng)
                    switches += 1
                a_next = sample_from_probs(pi[s_next, w], rng)
            else:
                a_next = a
            # critic for (s, ω_old, a); Q_U's target reads Q_Ω after Q_Ω's own update
            v_next = state_value(q_omega[s_next], v_mode, choose_mode, epsilon, tau)
            u = utility_upon_arrival(q_omega[s_next], w_old, beta, v_next)
            if learned_q_omega:
                q_omega_update(q_omega, s, w_old, r, discount, u, lr_critic)
                v_next = state_value(q_omega[s_next], v_mode, choose_mode, epsilon, tau)
                u = utility_upon_arrival(q_omega[s_next], w_old, beta, v_next)
            critic_update(q_u, s, w_old, a, r, discount, u, lr_critic)
            if not learned_q_omega:
                q_omega[s, w_old] = option_value(pi[s, w_old], q_u[s, w_old])
            if terminated:
                break
            # improvement at (s′, ω′, a′): the option and action that act next
            signal = q_u[s_next, w, a_next]
            if baseline:
                signal -= q_omega[s_next, w]
            intra_option_policy_update(theta[s_next, w], pi[s_next, w], a_next, signal, lr_intra, tau)
            if not learned_q_omega:
                q_omega[s_next, w] = option_value(pi[s_next, w], q_u[s_next, w])
            v_next = state_value(q_omega[s_next], v_mode, choose_mode, epsilon, tau)
            termination_update(vartheta, s_next, w, q_omega[s_next, w] - v_next, xi, lr_term)
            if truncated:
                break
            s = s_next
            a = a_next
        steps[e] = t
        returns[e] = total
        terminations[e] = switches


# =========================================================================== configuration
@dataclass(frozen=True)
class OptionCriticConfig:
    """Hyperparameters and named deviations of tabular Option-Critic (sources: module docstring)."""

    n_options: int = 4
    """Number of learned options."""
    lr_critic: float = 0.5
    """α_Q, step size of the critic Q_U (and of the learned Q_Ω table)."""
    lr_intra: float = 0.25
    """α_θ, step size of the intra-option policy gradient."""
    lr_term: float = 0.25
    """α_ϑ, step size of the termination gradient."""
    gamma: float = 0.99
    """Discount factor γ."""
    epsilon: float = 0.01
    """ε of the ε-greedy policy over options."""
    temperature: float = 1e-3
    """τ of the Boltzmann intra-option policies (paper 1e-3, code 1e-2)."""
    xi: float = 0.0
    """ξ ≥ 0 added to the advantage in the termination gradient (longer options)."""
    v_omega: str = "max"
    """V_Ω estimate in U and in the advantage: ``"max"`` or ``"expected"``."""
    baseline: bool = False
    """Subtract Q_Ω(s,ω) from Q_U(s,ω,a) in the policy gradient (code: on)."""
    policy_over_options: str = "epsilon_greedy"
    """``"epsilon_greedy"`` (paper) or ``"softmax"`` with ``temperature`` (code)."""
    q_omega: str = "from_q_u"
    """``"from_q_u"``: Q_Ω = Σ_a π Q_U (paper); ``"learned"``: a separate table (code)."""
    update_order: str = "paper"
    """``"paper"`` (Algorithm 1) or ``"code"`` (where the gradients are taken in ``transfer.py``)."""
    intra_gradient: str = "exact"
    """``"exact"`` ∂log π/∂θ with its 1/τ, or ``"code"`` without it (step ``lr_intra·τ``)."""

    def __post_init__(self) -> None:
        if isinstance(self.n_options, bool) or not isinstance(self.n_options, (int, np.integer)) or self.n_options < 1:
            raise ValueError(f"n_options must be a positive integer, got {self.n_options!r}")
        for name in ("lr_critic", "lr_intra", "lr_term"):
            value = getattr(self, name)
            if not (0.0 <= value < math.inf):
                raise ValueError(f"{name} must be a finite number ≥ 0, got {value!r}")
        for name in ("gamma", "epsilon"):
            value = getattr(self, name)
            if not (0.0 <= value <= 1.0):
                raise ValueError(f"{name} must be in [0, 1], got {value!r}")
        if not (0.0 < self.temperature < math.inf):
            raise ValueError(f"temperature must be positive and finite, got {self.temperature!r}")
        if not (-math.inf < self.xi < math.inf):
            raise ValueError(f"xi must be finite, got {self.xi!r}")
        choices = (
            ("v_omega", tuple(V_OMEGA_MODES)),
            ("policy_over_options", tuple(_POLICIES_OVER_OPTIONS)),
            ("q_omega", _Q_OMEGA_MODES),
            ("update_order", _UPDATE_ORDERS),
            ("intra_gradient", _INTRA_GRADIENTS),
        )
        for name, allowed in choices:
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name} must be one of {list(allowed)}, got {getattr(self, name)!r}")
        if not isinstance(self.baseline, (bool, np.bool_)):
            raise ValueError(f"baseline must be True or False, got {self.baseline!r}")

    def settings(self) -> OptionCriticSettings:
        """The kernel form of this configuration."""
        lr_intra = self.lr_intra * (self.temperature if self.intra_gradient == "code" else 1.0)
        return OptionCriticSettings(
            lr_critic=float(self.lr_critic),
            lr_intra=float(lr_intra),
            lr_term=float(self.lr_term),
            gamma=float(self.gamma),
            epsilon=float(self.epsilon),
            temperature=float(self.temperature),
            xi=float(self.xi),
            v_mode=V_OMEGA_MODES[self.v_omega],
            choose_mode=_POLICIES_OVER_OPTIONS[self.policy_over_options],
            baseline=bool(self.baseline),
            learned_q_omega=self.q_omega == "learned",
            code_order=self.update_order == "code",
        )


#: Presets: ``"paper"`` (Algorithm 1 and the paper's text) and ``"bacon_code"`` (the authors'
#: ``transfer.py`` run with the README command; use it with :func:`bacon_code_dynamics`).
OPTION_CRITIC_PRESETS: dict[str, dict[str, Any]] = {
    "paper": {},
    "bacon_code": {
        "temperature": 1e-2,
        "baseline": True,
        "policy_over_options": "softmax",
        "q_omega": "learned",
        "update_order": "code",
        "intra_gradient": "code",
    },
}


def option_critic_config(preset: str = "paper", **overrides: Any) -> OptionCriticConfig:
    """The configuration of ``preset`` (:data:`OPTION_CRITIC_PRESETS`) with ``overrides`` applied."""
    if preset not in OPTION_CRITIC_PRESETS:
        raise ValueError(f"unknown preset {preset!r}; choose one of {sorted(OPTION_CRITIC_PRESETS)}")
    names = {f.name for f in fields(OptionCriticConfig)}
    unknown = sorted(set(overrides) - names)
    if unknown:
        raise ValueError(f"unknown Option-Critic setting(s) {unknown}; allowed: {sorted(names)}")
    return replace(OptionCriticConfig(**OPTION_CRITIC_PRESETS[preset]), **overrides)


# =========================================================================== Python API
@dataclass
class OptionCriticResult:
    """What :func:`option_critic` returns."""

    params: OptionCriticParams
    """The learned tables."""
    steps: np.ndarray
    """Length of each episode."""
    returns: np.ndarray
    """Undiscounted return of each episode."""
    terminations: np.ndarray
    """Option terminations in each episode."""
    config: OptionCriticConfig
    """The settings used."""

    @property
    def option_lengths(self) -> np.ndarray:
        """Mean option duration in each episode: ``steps / (1 + terminations)`` (the last option cut by the end)."""
        return self.steps / (1.0 + self.terminations)

    @property
    def termination_probs(self) -> np.ndarray:
        """``(S, O)`` β_ω(s) = σ(ϑ[s, ω])."""
        return 1.0 / (1.0 + np.exp(-self.params.vartheta))

    def as_dict(self) -> dict[str, Any]:
        """Steps, returns, terminations and the config as plain Python data."""
        return {
            "steps": self.steps.tolist(),
            "returns": self.returns.tolist(),
            "terminations": self.terminations.tolist(),
            "config": asdict(self.config),
        }


def _as_model(env_or_model: GridMaze | GridModel) -> GridModel:
    return env_or_model if isinstance(env_or_model, GridModel) else grid_model(env_or_model)


def train_option_critic(
    model: GridModel,
    params: OptionCriticParams,
    config: OptionCriticConfig,
    n_episodes: int,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Continue training ``params`` (in place) for ``n_episodes``; returns ``(steps, returns, terminations)``.

    Calling it twice with the same ``params`` and ``rng`` equals one call with the sum of
    the episodes; between calls the model may change (Bacon et al.'s goal switch).
    """
    if int(n_episodes) != n_episodes or n_episodes < 0:
        raise ValueError(f"n_episodes must be a non-negative integer, got {n_episodes!r}")
    n_states, n_actions = model.direction_cdf.shape[:2]
    expected = (n_states, config.n_options, n_actions)
    if params.theta.shape != expected:
        raise ValueError(f"params are for shape {params.theta.shape}, the model and config need {expected}")
    steps = np.zeros(int(n_episodes), dtype=np.int64)
    returns = np.zeros(int(n_episodes))
    terminations = np.zeros(int(n_episodes), dtype=np.int64)
    run_option_critic_episodes(model, params, config.settings(), int(n_episodes), rng, steps, returns, terminations)
    return steps, returns, terminations


def option_critic(
    env_or_model: GridMaze | GridModel,
    n_episodes: int,
    *,
    n_options: int = 4,
    preset: str = "paper",
    seed: int | np.random.Generator | None = 0,
    params: OptionCriticParams | None = None,
    **overrides: Any,
) -> OptionCriticResult:
    """Tabular Option-Critic for ``n_episodes`` episodes on a gridworld (module docstring).

    ``preset`` picks the paper's text (``"paper"``, default) or the authors' code
    (``"bacon_code"``); ``overrides`` are fields of :class:`OptionCriticConfig`, e.g.
    ``xi=0.01`` or ``v_omega="expected"``. ``params`` continues from earlier tables
    (copied, not changed); ``seed`` is an int or a ``np.random.Generator``.
    """
    config = option_critic_config(preset, n_options=n_options, **overrides)
    model = _as_model(env_or_model)
    n_states, n_actions = model.direction_cdf.shape[:2]
    if params is None:
        params = init_params(n_states, config.n_options, n_actions)
    else:
        params = OptionCriticParams(*(np.array(x, dtype=np.float64) for x in params))
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    steps, returns, terminations = train_option_critic(model, params, config, n_episodes, rng)
    return OptionCriticResult(params, steps, returns, terminations, config)


# =========================================================================== Bacon et al.'s code's dynamics
_BACON_VARIANTS = ("authors", "port")


def bacon_code_dynamics(model_or_env: GridModel | GridMaze, variant: str = "authors") -> GridModel:
    """The four-rooms dynamics of Bacon et al.'s code as a :class:`GridModel` (goal, start, rewards kept).

    Both variants stay put (probability 1) when the intended neighbour is a wall, and
    otherwise slip with probability 1/3 (never into a wall):

    * ``"authors"``: ``fourrooms.py`` of https://github.com/jeanharb/option_critic: the agent
      first moves to the intended cell n, then with probability 1/3 moves on to a uniformly
      chosen free neighbour *of n* (which includes the cell it came from). A slip can thus
      end two cells away; the episode ends only if the *final* cell is the goal.
    * ``"port"``: later ports (e.g. L. Weitkamp's PyTorch Option-Critic) and the reading of
      ``hrl_teach.envs.grid``'s docstring: with probability 1/3 the agent moves instead to a
      uniformly chosen free neighbour of its *own* cell (the intended one included), so the
      intended cell has probability ``2/3 + 1/(3k)`` with k free neighbours.

    Both are expressed as a ``direction_cdf`` over "directions" d that index destination
    columns of ``move_to``: ``"port"`` keeps the four moves; ``"authors"`` adds the 16 two-move
    columns ``4 + 4·d₁ + d₂`` (move d₁, then d₂), with the reward and ``blocked`` flag of the
    second move. Apply it to a model built with the goal you want (it reads ``reward``).
    """
    if variant not in _BACON_VARIANTS:
        raise ValueError(f"unknown variant {variant!r}; choose one of {list(_BACON_VARIANTS)}")
    model = _as_model(model_or_env)
    n_states, n_actions, n_dirs = model.direction_cdf.shape
    if model.move_to.shape != (n_states, n_actions) or n_dirs != n_actions:
        raise ValueError(
            "bacon_code_dynamics needs a base model whose directions are its actions (D = A), "
            f"got move_to {model.move_to.shape} and direction_cdf {model.direction_cdf.shape}"
        )
    move_to, blocked, reward = model.move_to, model.blocked, model.reward
    free = ~blocked  # free[s, d]: the neighbour of s in direction d is a state
    if variant == "port":
        probs = np.zeros((n_states, n_actions, n_actions))
        for s in range(n_states):
            k = int(free[s].sum())
            for a in range(n_actions):
                if blocked[s, a]:
                    probs[s, a, a] = 1.0
                else:
                    probs[s, a, free[s]] = 1.0 / (3.0 * k)
                    probs[s, a, a] += 2.0 / 3.0
        new_move_to, new_blocked, new_reward = move_to, blocked, reward
    else:
        n_cols = n_actions + n_actions * n_actions
        new_move_to = np.empty((n_states, n_cols), dtype=np.int64)
        new_blocked = np.empty((n_states, n_cols), dtype=np.bool_)
        new_reward = np.empty((n_states, n_cols))
        new_move_to[:, :n_actions] = move_to
        new_blocked[:, :n_actions] = blocked
        new_reward[:, :n_actions] = reward
        probs = np.zeros((n_states, n_actions, n_cols))
        for s in range(n_states):
            for d1 in range(n_actions):
                mid = move_to[s, d1]
                cols = n_actions + n_actions * d1 + np.arange(n_actions)
                new_move_to[s, cols] = move_to[mid]
                new_blocked[s, cols] = blocked[mid]
                new_reward[s, cols] = reward[mid]
            for a in range(n_actions):
                if blocked[s, a]:
                    probs[s, a, a] = 1.0
                    continue
                mid = move_to[s, a]
                onward = np.flatnonzero(free[mid])
                probs[s, a, a] = 2.0 / 3.0
                probs[s, a, n_actions + n_actions * a + onward] = 1.0 / (3.0 * len(onward))
    cdf = np.cumsum(probs, axis=2)
    # guard against rounding: from the last possible direction on, the cdf is exactly 1
    last = probs.shape[2] - 1 - np.argmax(probs[:, :, ::-1] > 0.0, axis=2)
    columns = np.arange(probs.shape[2])[None, None, :]
    cdf = np.where(columns >= last[:, :, None], 1.0, cdf)
    return model._replace(
        move_to=_flags_like(np.ascontiguousarray(new_move_to, dtype=np.int64), model.move_to),
        blocked=_flags_like(np.ascontiguousarray(new_blocked, dtype=np.bool_), model.blocked),
        direction_cdf=_flags_like(np.ascontiguousarray(cdf), model.direction_cdf),
        reward=_flags_like(np.ascontiguousarray(new_reward, dtype=np.float64), model.reward),
    )


def _flags_like(new: np.ndarray, base: np.ndarray) -> np.ndarray:
    """``new``, read-only if ``base`` is: numba types read-only arrays apart, and a model whose
    arrays are typed like ``grid_model``'s reuses the compiled loops instead of compiling again."""
    if not base.flags.writeable:
        new.setflags(write=False)
    return new
