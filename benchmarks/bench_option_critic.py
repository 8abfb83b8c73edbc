"""Speed of the Option-Critic trainer against a straightforward implementation of the authors' per-step loop.

Run ``python benchmarks/bench_option_critic.py`` (about 2–3 minutes) or ``--quick`` (under a
minute); ``--json PATH`` saves the numbers. Everything runs on one thread
(``torch.set_num_threads(1)``; the BLAS and numba thread counts are set to 1 before the
libraries load). See ``benchmarks/README_option_critic.md`` for the table and its analysis.

1. **Cross-check.** The baseline below is the authors' loop (one transition at a time:
   separate forward passes for the current state, the next state and the target network,
   one optimiser step per environment step, ``torch.optim.RMSprop``, a ``deque`` replay).
   Fed the same random numbers and the same initial weights as the library, it must make
   the same decisions (options, actions, episode lengths) and end with the same weights
   (to float rounding) as ``OptionCriticTrainer`` for the first steps of a run; a
   disagreement stops the script before anything is timed.
2. **Timing.** Rows are timed in turns over several rounds (a burst of load from elsewhere
   then hits all rows alike), each round a fixed number of steps after a warm-up that
   starts learning; the median over rounds is reported, with the spread. ``× baseline`` is
   the rate divided by the baseline's rate in the same run.
3. **Floating-point work.** FLOPs per agent-step of the authors' dense computation and of
   ours, the single-core matrix-product rate of this machine measured in the same run,
   and what fraction of it each row reaches.
4. **Design micro-benchmark.** One actor+critic gradient for K agents by a Python loop over
   ``nn.Module``s, by ``torch.func.vmap`` + ``functional_call``, by stacked dense
   ``torch.baddbmm``, and by the library's sparse first layer.
"""

from __future__ import annotations

import os
import sys

if __name__ == "__main__":  # one thread, before numpy/numba/torch are imported
    for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ.setdefault(_var, "1")

import argparse
import copy
import datetime
import gc
import json
import math
import platform
import random
import statistics
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numba
import numpy as np
import torch
from torch import nn
from torch.distributions import Bernoulli, Categorical

from hrl_teach.deep.networks import SparseRows, StackedParams, init_stacked_params
from hrl_teach.deep.oc_config import OptionCriticConfig, preset
from hrl_teach.deep.oc_losses import epsilon_schedule
from hrl_teach.deep.option_critic import OptionCriticTrainer
from hrl_teach.deep.replay import PoseObserver, UniformStream
from hrl_teach.envs.continuous import ContinuousMaze, ContinuousMazeVectorEnv


# ===================================================================== the baseline: the authors' loop
class AuthorsNet(nn.Module):
    """The authors' network, written the way their agent is: ``get_state``, ``get_Q``, ... (docs/paper_setup.md §5)."""

    def __init__(self, in_features: int, num_options: int = 4, num_actions: int = 8, temperature: float = 1.0):
        super().__init__()
        self.features = nn.Sequential(nn.Linear(in_features, 32), nn.ReLU(), nn.Linear(32, 64), nn.ReLU())
        self.Q = nn.Linear(64, num_options)
        self.terminations = nn.Linear(64, num_options)
        self.options_W = nn.Parameter(torch.zeros(num_options, 64, num_actions))
        self.options_b = nn.Parameter(torch.zeros(num_options, num_actions))
        self.temperature = temperature

    def get_state(self, obs: torch.Tensor) -> torch.Tensor:
        return self.features(obs)

    def get_Q(self, state: torch.Tensor) -> torch.Tensor:
        return self.Q(state)

    def get_terminations(self, state: torch.Tensor) -> torch.Tensor:
        return self.terminations(state).sigmoid()

    def predict_option_termination(self, state, current_option, draws) -> tuple[bool, int]:
        termination = self.get_terminations(state)[:, current_option]
        terminate = draws.bernoulli(termination)
        return terminate, int(self.get_Q(state).argmax(dim=-1).item())

    def get_action(self, state, option, draws):
        logits = state.data @ self.options_W[option] + self.options_b[option]
        return draws.categorical(logits / self.temperature)

    def greedy_option(self, state) -> int:
        return int(self.get_Q(state).argmax(dim=-1).item())


class AuthorsDraws:
    """The authors' randomness: torch distributions on the global torch generator, ``random.sample``, numpy."""

    def __init__(self, seed: int) -> None:
        torch.manual_seed(seed)
        self.rng = np.random.default_rng(seed)
        self.random = random.Random(seed)

    def next_step(self) -> None:
        pass

    def explore(self, epsilon: float) -> bool:
        return self.rng.random() < epsilon

    def random_option(self, n: int) -> int:
        return int(self.rng.choice(n))

    def categorical(self, logits):
        dist = Categorical(logits.softmax(dim=-1))
        action = dist.sample()
        return int(action.item()), dist.log_prob(action), dist.entropy()

    def bernoulli(self, p) -> bool:
        return bool(Bernoulli(p).sample().item())

    def minibatch(self, buffer: deque, size: int) -> list:
        return self.random.sample(buffer, size)


class LibraryDraws:
    """The library's random numbers for one agent (seed → SeedSequence → its uniform stream), for the cross-check."""

    def __init__(self, seed: int, batch_size: int) -> None:
        _, draw_seq = np.random.SeedSequence(seed).spawn(2)
        self.stream = UniformStream([np.random.Generator(np.random.PCG64(draw_seq))], width=4 + batch_size)
        self.u = None

    def next_step(self) -> None:
        self.u = self.stream.next()[0].copy()

    def explore(self, epsilon: float) -> bool:
        return self.u[0] < epsilon

    def random_option(self, n: int) -> int:
        return min(int(self.u[1] * n), n - 1)

    def categorical(self, logits):
        cdf = np.cumsum(torch.softmax(logits.detach(), dim=-1).numpy().reshape(-1))
        action = min(int((cdf < self.u[2]).sum()), logits.shape[-1] - 1)
        log_probs = torch.log_softmax(logits, dim=-1)
        return action, log_probs.reshape(-1)[action], -(log_probs.exp() * log_probs).sum(dim=-1)

    def bernoulli(self, p) -> bool:
        return bool(self.u[3] < float(p.item()))

    def minibatch(self, buffer: deque, size: int) -> list:
        index = np.minimum((self.u[4 : 4 + size] * len(buffer)).astype(np.int64), len(buffer) - 1)
        return [buffer[i] for i in index]


def to_tensor(obs) -> torch.Tensor:
    return torch.from_numpy(np.array(obs)).float()


def authors_critic_loss(model, model_prime, data_batch, cfg: OptionCriticConfig) -> torch.Tensor:
    obs, options, rewards, next_obs, dones = zip(*data_batch, strict=True)
    batch_idx = torch.arange(len(options)).long()
    options = torch.LongTensor(options)
    rewards = torch.FloatTensor(rewards)
    masks = 1 - torch.FloatTensor(dones)
    states = model.get_state(to_tensor(obs))
    Q = model.get_Q(states)
    next_states_prime = model_prime.get_state(to_tensor(next_obs))
    next_Q_prime = model_prime.get_Q(next_states_prime)
    next_states = model.get_state(to_tensor(next_obs))
    next_termination_probs = model.get_terminations(next_states).detach()
    next_options_term_prob = next_termination_probs[batch_idx, options]
    gt = rewards + masks * cfg.gamma * (
        (1 - next_options_term_prob) * next_Q_prime[batch_idx, options]
        + next_options_term_prob * next_Q_prime.max(dim=-1)[0]
    )
    return (Q[batch_idx, options] - gt.detach()).pow(2).mul(0.5).mean()


def authors_actor_loss(obs, option, logp, entropy, reward, done, next_obs, model, model_prime, cfg):
    state = model.get_state(to_tensor(obs)[None])
    next_state = model.get_state(to_tensor(next_obs)[None])
    next_state_prime = model_prime.get_state(to_tensor(next_obs)[None])
    option_term_prob = model.get_terminations(state)[:, option]
    next_option_term_prob = model.get_terminations(next_state)[:, option].detach()
    Q = model.get_Q(state).detach().squeeze()
    next_Q_prime = model_prime.get_Q(next_state_prime).detach().squeeze()
    gt = reward + (1 - done) * cfg.gamma * (
        (1 - next_option_term_prob) * next_Q_prime[option] + next_option_term_prob * next_Q_prime.max(dim=-1)[0]
    )
    termination_loss = option_term_prob * (Q[option].detach() - Q.max(dim=-1)[0].detach() + cfg.xi)
    termination_loss = termination_loss * (1 - done)
    policy_loss = -logp * (gt.detach() - Q[option]) - cfg.entropy_reg * entropy
    return (termination_loss + policy_loss).sum()


class AuthorsLoop:
    """The authors' per-step Option-Critic loop on the single ``ContinuousMaze``, resumable in chunks of steps."""

    def __init__(self, cfg: OptionCriticConfig, draws, init: StackedParams | None = None) -> None:
        self.cfg = cfg
        self.env = ContinuousMaze(cfg.maze, reward=cfg.reward, max_episode_steps=cfg.max_episode_steps)
        in_dim = self.env.observation_space.shape[0]
        self.model = AuthorsNet(in_dim, cfg.n_options, temperature=cfg.temperature)
        if init is not None:
            reference = init.to_module(0)
            with torch.no_grad():
                for mine, theirs in zip(self._ordered(self.model), self._ordered_reference(reference), strict=True):
                    mine.copy_(theirs)
        self.model_prime = copy.deepcopy(self.model)
        self.optim = torch.optim.RMSprop(self.model.parameters(), lr=cfg.learning_rate)
        self.buffer: deque = deque(maxlen=cfg.replay_capacity)
        self.draws = draws
        self.steps = 0
        self.episode_lengths: list[int] = []
        self.options: list[int] = []
        self.actions: list[int] = []
        self._new_episode()

    @staticmethod
    def _ordered(m: AuthorsNet):
        return [
            m.features[0].weight,
            m.features[0].bias,
            m.features[2].weight,
            m.features[2].bias,
            m.Q.weight,
            m.Q.bias,
            m.terminations.weight,
            m.terminations.bias,
            m.options_W,
            m.options_b,
        ]

    @staticmethod
    def _ordered_reference(n):
        return [
            n.features[0].weight,
            n.features[0].bias,
            n.features[2].weight,
            n.features[2].bias,
            n.q.weight,
            n.q.bias,
            n.termination.weight,
            n.termination.bias,
            n.options_w,
            n.options_b,
        ]

    def _new_episode(self) -> None:
        self.obs, _ = self.env.reset()
        self.state = self.model.get_state(to_tensor(self.obs)[None])
        self.greedy_option = self.model.greedy_option(self.state)
        self.current_option = 0
        self.option_termination = True
        self.ep_steps = 0

    def run(self, n_steps: int) -> int:
        cfg, model, draws = self.cfg, self.model, self.draws
        for _ in range(n_steps):
            draws.next_step()
            epsilon = epsilon_schedule(self.steps, cfg.epsilon_start, cfg.epsilon_min, cfg.epsilon_decay)
            if self.option_termination:
                explore = draws.explore(epsilon)
                random_option = draws.random_option(cfg.n_options)
                self.current_option = random_option if explore else self.greedy_option
            action, logp, entropy = model.get_action(self.state, self.current_option, draws)
            next_obs, reward, terminated, truncated, _ = self.env.step(action)
            self.options.append(self.current_option)
            self.actions.append(action)
            self.buffer.append((self.obs, self.current_option, reward, next_obs, float(terminated)))
            if len(self.buffer) > cfg.batch_size:
                loss = authors_actor_loss(
                    self.obs,
                    self.current_option,
                    logp,
                    entropy,
                    reward,
                    float(terminated),
                    next_obs,
                    model,
                    self.model_prime,
                    cfg,
                )
                if self.steps % cfg.update_frequency == 0:
                    batch = draws.minibatch(self.buffer, cfg.batch_size)
                    loss = loss + authors_critic_loss(model, self.model_prime, batch, cfg)
                self.optim.zero_grad()
                loss.backward()
                self.optim.step()
                if self.steps % cfg.freeze_interval == 0:
                    self.model_prime.load_state_dict(model.state_dict())
            self.state = model.get_state(to_tensor(next_obs)[None])
            self.option_termination, self.greedy_option = model.predict_option_termination(
                self.state, self.current_option, draws
            )
            self.steps += 1
            self.ep_steps += 1
            self.obs = next_obs
            if terminated or truncated:
                self.episode_lengths.append(self.ep_steps)
                self._new_episode()
        return n_steps


# ===================================================================== cross-check
def cross_check(maze: str, n_steps: int, seed: int = 3, backend: str = "numba") -> str:
    """The baseline and the library, fed the same random numbers and weights, must agree step by step."""
    cfg = preset("paper", maze=maze, seed=seed, input_floor=0.0, epsilon_decay=2_000.0, backend=backend)
    trainer = OptionCriticTrainer([cfg])
    init = trainer.params.select([0], requires_grad=False)
    base = AuthorsLoop(cfg, LibraryDraws(seed, cfg.batch_size), init=init)
    trainer.advance(n_steps)
    base.run(n_steps)
    lib_lengths = [r["length"] for r in trainer.records]
    assert lib_lengths == base.episode_lengths[: len(lib_lengths)], (lib_lengths, base.episode_lengths)
    lib_params = trainer.all_params().to_module(0)
    diffs = [
        (a - b).abs().max().item()
        for a, b in zip(AuthorsLoop._ordered_reference(lib_params), AuthorsLoop._ordered(base.model), strict=True)
    ]
    assert max(diffs) < 1e-4, diffs
    return (
        f"baseline == library on {maze}: {n_steps} steps, {len(lib_lengths)} episodes "
        f"(lengths {lib_lengths[:6]}...), max |Δweight| {max(diffs):.1e}"
    )


# ===================================================================== timing
@dataclass
class Row:
    name: str
    agents: int
    run: Callable[[int], int]
    """Advance by n lockstep steps; returns agent-steps done."""
    steps: int
    rates: list[float] = field(default_factory=list)


def library_row(name: str, k: int, maze: str, steps: int, **overrides) -> Row:
    trainer = OptionCriticTrainer([preset("paper", maze=maze, seed=s, **overrides) for s in range(k)])

    def run(n: int) -> int:
        trainer.advance(n)
        return n * len(trainer.slot_agent)

    return Row(name, k, run, steps)


def baseline_row(maze: str, steps: int) -> Row:
    loop = AuthorsLoop(preset("paper", maze=maze), AuthorsDraws(0))
    return Row("baseline: authors' per-step loop", 1, loop.run, steps)


def time_rows(rows: list[Row], rounds: int, warmup: int) -> None:
    for row in rows:
        row.run(warmup)  # compile, fill the replay past one minibatch, start learning
    gc_was = gc.isenabled()
    gc.disable()
    try:
        for _ in range(rounds):
            for row in rows:
                t0 = time.perf_counter()
                done = row.run(row.steps)
                row.rates.append(done / (time.perf_counter() - t0))
    finally:
        if gc_was:
            gc.enable()


def matmul_rates(repeats: int = 5) -> dict[str, float]:
    """Single-core float32 matrix-product rates (GFLOP/s): a large square product and the trainer's shapes."""

    def rate(f: Callable[[], object], flops: float, n: int) -> float:
        f()
        best = math.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            for _ in range(n):
                f()
            best = min(best, (time.perf_counter() - t0) / n)
        return flops / best / 1e9

    a, b = torch.randn(1024, 1024), torch.randn(1024, 1024)
    out = {"sgemm 1024×1024×1024": rate(lambda: a @ b, 2 * 1024**3, 10)}
    for k in (1, 55):
        x, w = torch.rand(k, 33, 1024), torch.randn(k, 1024, 32)
        out[f"bmm K={k}: (33×1024)·(1024×32)"] = rate(lambda x=x, w=w: torch.bmm(x, w), 2 * k * 33 * 1024 * 32, 50)
    return out


def flops_per_agent_step(in_dim: int, nnz: float, cfg: OptionCriticConfig) -> dict[str, float]:
    """FLOPs of forward+backward per agent-step, dense (the authors') and over non-zero inputs only (ours).

    Per step the loop evaluates 4 states (the next state for acting, and for the actor loss
    the state, the next state and the target net at the next state) plus, every
    ``update_frequency`` steps, 3 × ``batch_size`` states for the critic; it back-propagates
    through 1 + ``batch_size``/``update_frequency`` of them (layer 1: weight gradient only).
    """
    h1, h2 = cfg.hidden
    heads = 2 * h2 * cfg.n_options * 2  # Q and β heads
    rest = 2 * h1 * h2 + heads
    forward_rows = 4 + 3 * cfg.batch_size / cfg.update_frequency
    backward_rows = 1 + cfg.batch_size / cfg.update_frequency
    policy = 2 * 2 * h2 * 8  # the running option's policy head, forward + backward, once per step

    def total(first: float) -> float:
        return forward_rows * (first + rest) + backward_rows * (first + 2 * rest) + policy

    return {"dense": total(2 * in_dim * h1), "sparse": total(2 * nnz * h1)}


def mean_nnz(maze: str, floor: float, n: int = 2000, seed: int = 0) -> float:
    env = ContinuousMazeVectorEnv(1, maze)
    observer = PoseObserver(env, 0.4)
    rng = np.random.default_rng(seed)
    x_min, x_max, y_min, y_max = env.maze.arena
    points = [(x, y) for x, y in rng.uniform((x_min, y_min), (x_max, y_max), (4 * n, 2)) if env.maze.is_free(x, y)]
    poses = np.array([[x, y, 0.0] for x, y in points[:n]])[None]
    return float(observer.sparse(poses, floor).count.mean())


# ===================================================================== design micro-benchmark
def design_microbench(k: int, repeats: int) -> dict[str, float]:
    """Seconds for one learning update of K agents (critic-step shapes), four ways.

    Per agent: 33 rows through the online net with gradient, 33 without (β at s′) and 33
    through the target net; a loss of the critic's form; backward; one RMSprop step.
    """
    from torch.func import functional_call, grad, vmap

    from hrl_teach.deep.rmsprop import StackedRMSprop

    in_dim, rows = 1024, 33
    env = ContinuousMazeVectorEnv(1, "four_rooms")
    observer = PoseObserver(env, 0.4)
    rng = np.random.default_rng(1)
    poses = np.zeros((k, 3 * rows, 3))
    poses[..., :2] = rng.uniform(-4.5, 4.5, (k, 3 * rows, 2))
    floor = 1e-20
    dense = torch.from_numpy(observer(poses))
    dense[dense.abs() < floor] = 0.0  # every variant sees the same inputs (and the dense ones no subnormals)
    params = init_stacked_params([np.random.default_rng(i) for i in range(k)], in_dim)

    def loss_of(q, beta, q_next, beta_next):
        target = 0.99 * ((1 - beta_next[..., 0]) * q_next[..., 0] + beta_next[..., 0] * q_next.amax(-1))
        return 0.5 * (q[..., 0] - target).pow(2).mean(-1) + beta[..., 0].mean(-1)

    nets = [params.to_module(i) for i in range(k)]
    targets = [copy.deepcopy(n) for n in nets]
    opts = [torch.optim.RMSprop(n.parameters(), lr=5e-4) for n in nets]

    def loop():
        total = 0
        for i, (net, tgt) in enumerate(zip(nets, targets, strict=True)):
            x = dense[i]
            _, q, beta = net(x[:rows])
            with torch.no_grad():
                _, _, beta_next = net(x[rows : 2 * rows])
                _, q_next, _ = tgt(x[2 * rows :])
            total = total + loss_of(q, beta, q_next, beta_next)
        for o in opts:
            o.zero_grad(set_to_none=True)
        total.backward()
        for o in opts:
            o.step()

    base = nets[0]
    stacked = {
        name: torch.stack([dict(n.named_parameters())[name].detach() for n in nets])
        for name, _ in base.named_parameters()
    }
    stacked_target = {name: v.clone() for name, v in stacked.items()}
    avgs = {name: torch.zeros_like(v) for name, v in stacked.items()}

    def one(p, p_target, x):
        _, q, beta = functional_call(base, p, (x[:rows],))
        _, _, beta_next = functional_call(base, {n: v.detach() for n, v in p.items()}, (x[rows : 2 * rows],))
        _, q_next, _ = functional_call(base, p_target, (x[2 * rows :],))
        return loss_of(q, beta, q_next, beta_next)

    vgrad = vmap(grad(one))

    def vmapped():
        grads = vgrad(stacked, stacked_target, dense)
        names = list(stacked)
        ps, gs, vs = [stacked[n] for n in names], [grads[n] for n in names], [avgs[n] for n in names]
        torch._foreach_mul_(vs, 0.99)
        torch._foreach_addcmul_(vs, gs, gs, value=0.01)
        denom = torch._foreach_sqrt(vs)
        torch._foreach_add_(denom, 1e-8)
        torch._foreach_addcdiv_(ps, gs, denom, value=-5e-4)

    p_dense = params.trainable()
    p_dense.w1.requires_grad_(True)
    t_dense = p_dense.detached_copy()
    opt_dense = torch.optim.RMSprop(p_dense.tensors(), lr=5e-4)

    def stacked_dense():
        _, q, beta = _heads(p_dense, p_dense.features(dense[:, :rows]))
        with torch.no_grad():
            _, _, beta_next = _heads(p_dense, p_dense.features(dense[:, rows : 2 * rows]))
            _, q_next, _ = _heads(t_dense, t_dense.features(dense[:, 2 * rows :]))
        opt_dense.zero_grad(set_to_none=True)
        loss_of(q, beta, q_next, beta_next).sum().backward()
        opt_dense.step()

    x_rows = [SparseRows.from_dense(dense[:, i * rows : (i + 1) * rows].numpy(), floor) for i in range(3)]
    p_sparse = params.trainable()
    t_sparse = p_sparse.detached_copy()
    opt_sparse = StackedRMSprop(p_sparse, np.full(k, 5e-4))

    def stacked_sparse():
        z1 = p_sparse.first_layer(x_rows[0]).requires_grad_()
        _, q, beta = _heads(p_sparse, p_sparse.features_from(z1))
        with torch.no_grad():
            _, _, beta_next = _heads(p_sparse, p_sparse.features(x_rows[1]))
            _, q_next, _ = _heads(t_sparse, t_sparse.features(x_rows[2]))
        opt_sparse.zero_grad()
        loss_of(q, beta, q_next, beta_next).sum().backward()
        opt_sparse.step()
        opt_sparse.step_first_layer(x_rows[0], z1.grad)

    out = {}
    for name, f in (
        ("python loop over nn.Modules", loop),
        ("torch.func.vmap + functional_call", vmapped),
        ("stacked dense torch.baddbmm", stacked_dense),
        ("stacked, sparse first layer (ours)", stacked_sparse),
    ):
        f()
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            f()
            times.append(time.perf_counter() - t0)
        out[name] = statistics.median(times)
    return out


def _heads(p: StackedParams, phi: torch.Tensor):
    return phi, p.option_values(phi), p.terminations(phi)


# ===================================================================== main
def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return (
        f"{cpu}, {os.cpu_count()} cores; python {platform.python_version()}, torch {torch.__version__}, "
        f"numpy {np.__version__}, numba {numba.__version__}; torch threads {torch.get_num_threads()}; "
        f"{datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds')}"
    )


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="a smoke run (fewer steps and rounds)")
    parser.add_argument("--rounds", type=int, default=None, help="timing rounds (default 5, --quick 3)")
    parser.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    parser.add_argument("--maze", default="four_rooms")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    quick = args.quick
    rounds = args.rounds or (3 if quick else 5)
    print("machine:", machine())
    if hasattr(os, "getloadavg"):
        print("load average before the run: {:.2f}, {:.2f}, {:.2f}".format(*os.getloadavg()))

    print("cross-check before timing:")
    t0 = time.perf_counter()
    print(
        "  " + cross_check("one_room_small_obstacles", 600 if quick else 1500) + f" [{time.perf_counter() - t0:.1f} s]"
    )
    t0 = time.perf_counter()
    print("  " + cross_check(args.maze, 400 if quick else 1000) + f" [{time.perf_counter() - t0:.1f} s]")
    t0 = time.perf_counter()
    line = cross_check("one_room_small_obstacles", 600 if quick else 1500, backend="torch")
    print("  " + line.replace("library", "library (backend='torch')") + f" [{time.perf_counter() - t0:.1f} s]")

    scale = 0.4 if quick else 1.0
    rows = [
        baseline_row(args.maze, int(300 * scale)),
        library_row("OptionCriticTrainer (numba), K = 1", 1, args.maze, int(2000 * scale)),
        library_row("OptionCriticTrainer (numba), K = 5", 5, args.maze, int(800 * scale)),
        library_row("OptionCriticTrainer (numba), K = 55", 55, args.maze, int(100 * scale)),
        library_row("backend='torch' (autograd), K = 1", 1, args.maze, int(600 * scale), backend="torch"),
        library_row("backend='torch' (autograd), K = 5", 5, args.maze, int(300 * scale), backend="torch"),
        library_row("backend='torch' (autograd), K = 55", 55, args.maze, int(60 * scale), backend="torch"),
        library_row("numba, K = 55, input_floor = 0", 55, args.maze, int(100 * scale), input_floor=0.0),
    ]
    print(f"timing {len(rows)} rows, {rounds} rounds (rows in turns) ...")
    time_rows(rows, rounds, warmup=200 if quick else 400)
    base = statistics.median(rows[0].rates)
    cfg = preset("paper", maze=args.maze)
    in_dim = ContinuousMazeVectorEnv(1, args.maze).single_observation_space.shape[0]
    nnz = mean_nnz(args.maze, cfg.input_floor)
    flops = flops_per_agent_step(in_dim, nnz, cfg)
    rates = matmul_rates(3 if quick else 5)
    peak = rates["sgemm 1024×1024×1024"]

    print()
    print(f"## {args.maze}, {in_dim} place cells, paper hyperparameters; agent-steps/s, median of {rounds} rounds")
    header = f"{'implementation':44s} {'K':>3s} {'agent-steps/s':>14s} {'min–max':>17s} {'× baseline':>11s}"
    header += f" {'dense GFLOP/s':>14s} {'% of sgemm':>10s}"
    print(header)
    print("-" * len(header))
    table = []
    for row in rows:
        med = statistics.median(row.rates)
        dense_rate = med * flops["dense"] / 1e9
        line = (
            f"{row.name:44s} {row.agents:3d} {med:14,.0f} {min(row.rates):8,.0f}–{max(row.rates):<8,.0f} "
            f"{med / base:10.1f}× {dense_rate:14.2f} {100 * dense_rate / peak:9.1f}%"
        )
        print(line)
        table.append(
            {"name": row.name, "agents": row.agents, "median": med, "rates": row.rates, "x_baseline": med / base}
        )
    print()
    print("floating-point work per agent-step (forward + backward):")
    print(f"  dense, as the authors compute it: {flops['dense'] / 1e6:.2f} MFLOP")
    print(
        f"  over non-zero inputs only (mean {nnz:.1f} of {in_dim} place cells ≥ {cfg.input_floor:g}): "
        f"{flops['sparse'] / 1e6:.3f} MFLOP"
    )
    print("single-core float32 matrix products, measured now:")
    for name, value in rates.items():
        print(f"  {name}: {value:.1f} GFLOP/s")
    best = max(statistics.median(r.rates) for r in rows[1:])
    print(
        f"  at {peak:.0f} GFLOP/s the dense work allows {peak * 1e9 / flops['dense']:,.0f} agent-steps/s, "
        f"the sparse work {peak * 1e9 / flops['sparse']:,.0f}; the best row reaches {best:,.0f} "
        f"({100 * best * flops['sparse'] / (peak * 1e9):.1f}% of sgemm in the FLOPs it actually performs)"
    )

    print()
    micro = {}
    for k in (5, 55):
        micro[k] = design_microbench(k, 3 if quick else 7)
        print(
            f"design micro-benchmark, K = {k}: one learning update (critic-step shapes: 33 rows with grad, 66 without, "
            "backward, RMSprop), ms"
        )
        ref = micro[k]["python loop over nn.Modules"]
        for name, sec in micro[k].items():
            print(f"  {name:38s} {1e3 * sec:8.2f} ms  ({ref / sec:4.1f}× the loop)")

    print()
    print("targets of the issue (information, not asserted):")
    k1, k5, k55 = (statistics.median(rows[i].rates) / base for i in (1, 2, 3))
    t1, t5, t55 = (statistics.median(rows[i].rates) / base for i in (4, 5, 6))
    print(f"  one seed ≥ 3× baseline: {k1:.1f}×; K = 5 ≥ 10×: {k5:.1f}×; K = 55 ≥ 10×: {k55:.1f}×")
    print(f"  (backend='torch': {t1:.1f}×, {t5:.1f}×, {t55:.1f}×)")
    result = {"machine": machine(), "table": table, "flops": flops, "nnz": nnz, "matmul": rates, "micro": micro}
    if args.json:
        args.json.write_text(json.dumps(result, indent=2, default=float))
    return result


if __name__ == "__main__":
    sys.exit(0 if main() else 1)
