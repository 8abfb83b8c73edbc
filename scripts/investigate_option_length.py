"""Why are our options at ξ = 0.01 about four times shorter than the paper's? (issue 8, item 2)

At the paper's settings on four rooms our deep Option-Critic averages about 1.2 steps per
option at ξ = 0.01; the paper reports 4.96 (docs/paper_setup.md §9). This script trains small
fixed-seed batches (four rooms, agents in lockstep, one thread) and measures every agent the
same way, so that each hypothesis is one command and one CSV::

    python scripts/investigate_option_length.py averaging          # ξ = 0, 0.01, 0.1 (the baseline)
    python scripts/investigate_option_length.py scale              # rewards ÷ 4 at ξ = 0.01; ξ = 0.04
    python scripts/investigate_option_length.py epsilon            # ε over options decaying 5x faster
    python scripts/investigate_option_length.py step_length        # 0.42 m steps (Webots' 0.40-0.45)
    python scripts/investigate_option_length.py place_cells        # wider place cells (β's inputs)
    python scripts/investigate_option_length.py fairis             # the authors' rewards and counting
    python scripts/investigate_option_length.py seed_spread --seeds 3 4 5 6 7 8   # more seeds at ξ = 0.01
    ... --seeds 0 1 2 --cap 150000
    python scripts/investigate_option_length.py scale epsilon      # both in one lockstep batch

The hypotheses, and what each run measures (docs/option_length_gap.md has the results):

* ``averaging`` (a): the paper's number is some other reduction of the same training run.
  From one baseline run the script computes a dozen candidate reductions: ours (completed
  options, mean per episode, over the whole run), the authors' logged list with its leading 0,
  pooled over options, late episodes only, per option, the time between option *switches*
  (re-choosing the same option merged), the authors' per-episode maximum option length (which
  their script also saved), and the option length of the final policy (rollouts, no learning).
  The same run gives the diagnostics of (b): how often the running option is not the greedy one
  at s, how large the advantage A(s, ω) = Q(s, ω) − max Q(s, ·) is then, and the break-even
  ξ* = −E[w·A] / E[w] with w = β(1 − β), the ξ at which the termination gradient
  β(1 − β)·(A + ξ) would average zero over the visited states.
* ``scale`` (b): ξ only counts relative to the advantage's size. Rewards ÷ 4 at ξ = 0.01, and
  ξ = 0.04 at the paper's rewards: do options at ξ = 0.01 lengthen when A shrinks?
* ``epsilon`` (f): random option choices (ε over options) keep A negative and push β up; with
  ε decaying 5 times faster (10,000 steps instead of 50,000) that push stops early.
* ``step_length`` (d): 0.42 m steps, the length the Webots robot really drove.
* ``place_cells`` (c): the β head sees place cells of radius 0.4 m (our choice; the authors'
  radius is not in their code); 0.8 m cells let β generalise over a wider area.
* ``seed_spread``: the paper's settings at ξ = 0.01 only, for more seeds: is there a lottery, an
  occasional seed with long options that lifts a mean of five?
* ``fairis`` (e): the authors' rewards (no goal reward, time limit terminal), 1001-step
  episodes, 0.42 m steps and counting.

Numbers are printed as a table and written to ``results/option_length_gap/<hypothesis>.csv``
(one row per agent); per-step termination diagnostics go to ``<hypothesis>_advantage.csv``.
"""

from __future__ import annotations

import os

if __name__ == "__main__":  # one thread, before numpy/numba/torch are imported
    for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ.setdefault(_var, "1")

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from hrl_teach.deep import OptionCriticTrainer, preset
from hrl_teach.deep.oc_config import check_batch
from hrl_teach.deep.rollout import rollout
from hrl_teach.errors import UserError
from hrl_teach.metrics import option_durations

OUT_DIR = Path("results/option_length_gap")
PAPER_OPTION_LENGTH = {0.0: 1.033, 0.01: 4.960, 0.04: 5.786, 0.1: 33.392}  # the paper's table (§9)
DIAGNOSTIC_BIN = 10_000  # steps per bin of the advantage diagnostics


# ---------------------------------------------------------------------------------------------------------------
# Training with a recorder: the trainer as it is, plus a copy of what each step and episode saw.
# ---------------------------------------------------------------------------------------------------------------
class RecordingTrainer(OptionCriticTrainer):
    """:class:`OptionCriticTrainer` that also keeps each episode's options and the termination loss's inputs.

    It changes nothing in the learning; ``reward_scale`` (one factor per agent) multiplies the
    rewards the agents receive, for the ``scale`` hypothesis.
    """

    def __init__(self, configs, reward_scale=None):
        super().__init__(configs)
        self.episode_options: list[tuple[int, np.ndarray, np.ndarray]] = []  # (agent, options, ended)
        n = len(self.configs)
        n_bins = max(c.cap for c in self.configs) // DIAGNOSTIC_BIN + 2
        # per agent and bin: steps, steps whose option is not greedy at s, Σ|A| over those, Σw, Σw·A, Σβ
        self.diag = np.zeros((6, n, n_bins))
        if reward_scale is not None:
            scale = np.asarray(reward_scale, dtype=np.float64)
            env_step = self.env.step

            def scaled_step(actions):
                obs, reward, terminated, truncated, info = env_step(actions)
                return obs, reward * scale, terminated, truncated, info

            self.env.step = scaled_step

    def step(self) -> None:
        agents = self.slot_agent.copy()
        q = self._act.q.astype(np.float64)  # Q_Ω(s, ·) and β(s, ·) where this step's action is taken
        beta = self._act.beta_head.astype(np.float64)
        bin_ = self.steps // DIAGNOSTIC_BIN
        super().step()
        # self.option is now the option that acted in this step (for the agents still training)
        keep = np.searchsorted(agents, self.slot_agent)
        agents, q, beta = agents[keep], q[keep], beta[keep]
        rows = np.arange(len(agents))
        advantage = q[rows, self.option] - q.max(axis=1)
        b = beta[rows, self.option]
        w = b * (1.0 - b)
        not_greedy = advantage < 0
        for i, value in enumerate((1.0, not_greedy, np.abs(advantage) * not_greedy, w, w * advantage, b)):
            self.diag[i, agents, bin_] += value

    def _finish_episodes(self, slots, at_goal, truncated, epsilon) -> None:
        for s in slots:
            length = int(self.ep_steps[s])
            ended = self.ep_ended[s, :length].copy()
            ended[-1] = False  # as the trainer counts: the episode's end does not complete the option
            self.episode_options.append((int(self.slot_agent[s]), self.ep_options[s, :length].copy(), ended))
        super()._finish_episodes(slots, at_goal, truncated, epsilon)


# ---------------------------------------------------------------------------------------------------------------
# Candidate reductions of one agent's episodes to "the average option length" (hypothesis a)
# ---------------------------------------------------------------------------------------------------------------
def switch_durations(options: np.ndarray) -> np.ndarray:
    """Steps between option *switches* (re-choosing the same option does not end it), the last run left out."""
    if options.size == 0:
        return np.zeros(0, dtype=np.int64)
    change = np.flatnonzero(options[1:] != options[:-1]) + 1
    bounds = np.concatenate([[0], change, [options.size]])
    return np.diff(bounds)[:-1]


def authors_max_length(durations: np.ndarray, episode_length: int) -> int:
    """The authors' ``max_op_len``: the largest of [0, d_1, …], or the episode's length when that is 0."""
    longest = int(durations.max()) if durations.size else 0
    return longest if longest > 0 else episode_length


def authors_per_option_means(options: np.ndarray, ended: np.ndarray, n_options: int) -> list[float]:
    """The authors' ``options_lengths_ave`` of one episode: per option, the mean of its durations.

    Their loop appends the leading 0 to option 0's list (the episode starts "in" option 0); an option
    without durations gives nothing (their None). Options change only where one ends, so the runs
    are split at ``ended``; the last run is cut off by the episode's end and not counted.
    """
    starts = np.concatenate([[0], np.flatnonzero(ended[:-1]) + 1])
    durations = np.diff(np.concatenate([starts, [options.size]]))[:-1]
    lists: dict[int, list[int]] = {o: [] for o in range(n_options)}
    lists[0].append(0)
    for option, duration in zip(options[starts[:-1]], durations, strict=True):
        lists[int(option)].append(int(duration))
    return [float(np.mean(v)) for v in lists.values() if v]


def reductions(episodes: list[tuple[np.ndarray, np.ndarray]], n_options: int, late: int = 20) -> dict[str, float]:
    """Every candidate reduction of one agent's episodes (in training order) to one number."""
    per_episode = {k: [] for k in ("completed", "logged", "run", "switch", "max", "per_option")}
    pooled_steps = pooled_count = 0
    lengths = []
    for options, ended in episodes:
        d = option_durations(options, ended)
        runs = option_durations(options, ended, unfinished=True)
        per_episode["completed"].append(d.mean() if d.size else np.nan)
        per_episode["logged"].append(np.mean(np.concatenate([[0.0], d])))
        per_episode["run"].append(runs.mean())
        sw = switch_durations(options)
        per_episode["switch"].append(sw.mean() if sw.size else np.nan)
        per_episode["max"].append(authors_max_length(d, options.size))
        per_option = authors_per_option_means(options, ended, n_options)
        per_episode["per_option"].append(np.mean(per_option) if per_option else np.nan)
        pooled_steps += int(d.sum())
        pooled_count += d.size
        lengths.append(options.size)
    arr = {k: np.asarray(v, dtype=np.float64) for k, v in per_episode.items()}
    best = int(np.argmin(lengths))
    half = len(lengths) // 2
    return {
        "ours_completed": np.nanmean(arr["completed"]),  # the library's mean_option_length over the run
        "logged_leading0": np.nanmean(arr["logged"]),  # the authors' ave_op_length, averaged over the run
        "every_run": np.nanmean(arr["run"]),  # the library's mean_option_run
        "pooled_completed": pooled_steps / pooled_count if pooled_count else np.nan,
        "late20_completed": np.nanmean(arr["completed"][-late:]),
        "late20_logged": np.nanmean(arr["logged"][-late:]),
        "second_half_completed": np.nanmean(arr["completed"][half:]),
        "best_episode_logged": arr["logged"][best],
        "between_switches": np.nanmean(arr["switch"]),
        "per_option_authors": np.nanmean(arr["per_option"]),
        "max_per_episode_authors": np.nanmean(arr["max"]),
        "max_at_best_episode_authors": arr["max"][best],  # their saved shortest_op_lengths
    }


def final_policy_length(trainer: OptionCriticTrainer, agent: int, n: int = 5) -> tuple[float, float]:
    """Mean completed-option length and path length of ``n`` rollouts of the final network (no learning).

    Options greedy on Q_Ω (ε = 0), actions and terminations drawn from π and β, as in training.
    """
    lengths, paths = [], []
    for seed in range(n):
        r = rollout(trainer, agent, epsilon=0.0, actions="sample", terminations="sample", seed=seed)
        if r.option_lengths.size:
            lengths.append(r.option_lengths.mean())
        paths.append(r.length)
    return (float(np.mean(lengths)) if lengths else np.nan), float(np.mean(paths))


# ---------------------------------------------------------------------------------------------------------------
# The hypotheses: each a list of batches (configs trained in one lockstep batch, reward factor per agent, labels)
# ---------------------------------------------------------------------------------------------------------------
def batches(hypothesis: str, seeds: list[int], cap: int) -> list[tuple[list, list[float] | None, list[str]]]:
    base = preset("paper", maze="four_rooms", step_cap=cap)
    at = {xi: [replace(base, seed=s, xi=xi) for s in seeds] for xi in (0.0, 0.01, 0.04, 0.1)}
    if hypothesis == "averaging":
        configs = at[0.0] + at[0.01] + at[0.1]
        return [(configs, None, [f"paper, ξ={c.xi:g}" for c in configs])]
    if hypothesis == "scale":
        configs = at[0.01] + at[0.04]
        factors = [0.25] * len(seeds) + [1.0] * len(seeds)
        return [(configs, factors, ["rewards ÷ 4, ξ=0.01"] * len(seeds) + ["ξ=0.04"] * len(seeds))]
    if hypothesis == "epsilon":
        configs = [replace(c, epsilon_decay=10_000.0) for c in at[0.01]]
        return [(configs, None, ["ε decay 10k, ξ=0.01"] * len(seeds))]
    if hypothesis == "step_length":
        configs = [replace(c, step_length=0.42) for c in at[0.01]]
        return [(configs, None, ["0.42 m steps, ξ=0.01"] * len(seeds))]
    if hypothesis == "place_cells":
        configs = [replace(c, place_cell_radius=0.8) for c in at[0.01]]
        return [(configs, None, ["place cells r=0.8, ξ=0.01"] * len(seeds))]
    if hypothesis == "seed_spread":
        return [(at[0.01], None, ["paper, ξ=0.01"] * len(seeds))]
    if hypothesis == "fairis":
        configs = [preset("fairis", maze="four_rooms", step_cap=cap, seed=s) for s in seeds]
        return [(configs, None, ["fairis preset, ξ=0.01"] * len(seeds))]
    raise SystemExit(f"unknown hypothesis {hypothesis!r}")


HYPOTHESES = ("averaging", "seed_spread", "scale", "epsilon", "step_length", "place_cells", "fairis")


def merged_batches(hypotheses: list[str], seeds: list[int], cap: int) -> list[tuple[list, list, list, list]]:
    """The batches of several hypotheses, merged where their agents may share one lockstep batch.

    Agents that differ only in per-agent fields (ξ, ε, seed, ...; ``PER_AGENT_FIELDS``) train together,
    which costs much less than separate runs; each agent's numbers do not depend on its batch.
    """
    merged: list[tuple[list, list, list, list]] = []  # configs, reward factors, labels, hypothesis names
    for hypothesis in hypotheses:
        for configs, factors, labels in batches(hypothesis, seeds, cap):
            factors = factors or [1.0] * len(configs)
            for group in merged:
                try:
                    check_batch(group[0] + configs)
                except UserError:
                    continue
                for part, new in zip(group, (configs, factors, labels, [hypothesis] * len(configs)), strict=True):
                    part.extend(new)
                break
            else:
                merged.append((list(configs), list(factors), list(labels), [hypothesis] * len(configs)))
    return merged


def run(hypotheses: list[str], seeds: list[int], cap: int) -> tuple[pd.DataFrame, pd.DataFrame]:
    rows, diag_rows = [], []
    for configs, factors, labels, names in merged_batches(hypotheses, seeds, cap):
        print(f"one batch of {len(configs)} agents: {sorted(set(labels))}")
        t0 = time.perf_counter()
        trainer = RecordingTrainer(configs, reward_scale=None if set(factors) == {1.0} else factors)
        while not trainer.finished:
            trainer.advance(10_000)
            print(
                f"  {trainer.steps:,} steps, {len(trainer.slot_agent)} agents training, "
                f"{time.perf_counter() - t0:.0f} s",
                flush=True,
            )
        seconds = time.perf_counter() - t0
        agents = trainer.results(maps=False).agents
        n_options = trainer.cfg.n_options
        for k, cfg in enumerate(configs):
            mine = [(o, e) for a, o, e in trainer.episode_options if a == k]
            final_len, final_path = final_policy_length(trainer, k)
            d = trainer.diag[:, k]
            row = {
                "hypothesis": names[k],
                "condition": labels[k],
                "seed": cfg.seed,
                "xi": cfg.xi,
                "converged": bool(agents.converged[k]),
                "convergence_steps": int(agents.convergence_steps[k]),
                "best_length": agents.best_length[k],
                "episodes": len(mine),
                "library_mean_option_length": agents.mean_option_length[k],
                **reductions(mine, n_options),
                "final_policy_option_length": final_len,
                "final_policy_path": final_path,
                # termination-gradient diagnostics over the agent's whole run (hypothesis b)
                "not_greedy_fraction": d[1].sum() / d[0].sum(),
                "mean_abs_A_when_not_greedy": d[2].sum() / max(d[1].sum(), 1),
                "break_even_xi": -d[4].sum() / d[3].sum(),
                "mean_beta": d[5].sum() / d[0].sum(),
                "wall_seconds": seconds,
            }
            rows.append(row)
            for b in np.flatnonzero(d[0]):
                diag_rows.append(
                    {
                        "hypothesis": names[k],
                        "condition": labels[k],
                        "seed": cfg.seed,
                        "xi": cfg.xi,
                        "steps_from": int(b * DIAGNOSTIC_BIN),
                        "not_greedy_fraction": d[1, b] / d[0, b],
                        "mean_abs_A_when_not_greedy": d[2, b] / max(d[1, b], 1),
                        "break_even_xi": -d[4, b] / d[3, b] if d[3, b] > 0 else np.nan,
                        "mean_beta": d[5, b] / d[0, b],
                    }
                )
    return pd.DataFrame(rows), pd.DataFrame(diag_rows)


SHOWN = [
    "condition",
    "seed",
    "converged",
    "convergence_steps",
    "best_length",
    "ours_completed",
    "logged_leading0",
    "final_policy_option_length",
    "not_greedy_fraction",
    "mean_abs_A_when_not_greedy",
    "break_even_xi",
]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("hypothesis", choices=HYPOTHESES, nargs="+", help="one or more; compatible ones share a batch")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--cap", type=int, default=150_000, help="step cap per agent (default 150,000)")
    parser.add_argument("--out", type=Path, default=OUT_DIR)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    name = "+".join(args.hypothesis)
    print(f"{name}: four rooms, seeds {args.seeds}, cap {args.cap:,}")
    agents, diag = run(args.hypothesis, args.seeds, args.cap)
    args.out.mkdir(parents=True, exist_ok=True)
    agents.to_csv(args.out / f"{name}.csv", index=False)
    diag.to_csv(args.out / f"{name}_advantage.csv", index=False)
    with pd.option_context("display.width", 250, "display.max_columns", 50, "display.precision", 3):
        print(agents[SHOWN].to_string(index=False))
        print("\nevery measure, mean of the seeds (the paper's option length in the last row, where it has one):")
        table = agents.drop(columns=["hypothesis", "seed", "converged", "wall_seconds"])
        table = table.groupby("condition", sort=False).mean(numeric_only=True)
        table["paper"] = [PAPER_OPTION_LENGTH.get(xi, np.nan) for xi in table["xi"]]
        print(table.T.to_string())
    print(f"\nwrote {args.out / (name + '.csv')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
