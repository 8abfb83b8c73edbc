r"""Bacon, Harb & Precup (2017), four-rooms experiments: the goal switch and the termination maps.

The experiment (the paper's §"Experiments", four-rooms paragraph)
-----------------------------------------------------------------
Classic four-rooms (Sutton, Precup & Singh 1999), reward +1 at the goal and 0 otherwise,
γ = 0.99, at most 1000 steps per episode, the start uniform over the other cells. The goal
is the east hallway for the first 1000 episodes, then moves to a cell of the lower-right
room; the learners keep their parameters across the switch. Learners: Option-Critic with
4 and with 8 options, primitive actor-critic (AC-PG) and SARSA(0) with Boltzmann
exploration. The paper's claim: *option-critic recovers faster after the switch than AC-PG
and SARSA(0)*, and its options learn to terminate near the hallways.

Choices, with their sources (see also :mod:`hrl_teach.tabular.option_critic`)
-----------------------------------------------------------------------------
* ``preset="paper"`` (default): the paper's text: the 1999 dynamics (``dynamics="sutton1999"``),
  Option-Critic's ``"paper"`` preset, after the switch the start is uniform over all
  non-goal cells. (The 2017 text itself says only "Primitive movements can fail with
  probability 1/3, in which case the agent transitions randomly to one of the empty adjacent
  cells", which is closer to ``"bacon_port"``; we read it as the 1999 domain it cites.)
* ``preset="bacon_code"``: the authors' code (https://github.com/jeanharb/option_critic,
  ``fourrooms/``): :func:`~hrl_teach.tabular.option_critic.bacon_code_dynamics`
  (``"bacon_authors"``), Option-Critic's ``"bacon_code"`` preset, and the code's start list
  kept after the switch (every state but 62, so the old goal is never a start and an
  episode may start on the new goal).
* New goal: ``new_goal="random"`` (default, as the code): per run, uniform over the 21 cells
  of :data:`~hrl_teach.envs.grid.BACON_GOAL_SWITCH_CELLS`; the same cell for every learner of
  a run. ``"lower_right"``: always cell (11, 11).
* AC-PG uses Option-Critic's learning rates, temperature and baseline (the paper gives none
  for AC-PG) [choice]; SARSA(0): Boltzmann with the same temperature, α = ``sarsa_alpha``
  = 0.5, Option-Critic's critic step [choice: the paper gives no value].

Randomness and resumability
---------------------------
Run ``r`` of learner ``L`` draws from ``SeedSequence(seed, spawn_key=(r, k_L))`` (a spawn of
``SeedSequence(seed)``), and the run's new goal from ``spawn_key=(r, 0)``. Runs are
therefore independent, and a run's result does not depend on which other runs are
computed with it: ``runs=range(100, 200)`` gives rows 100–199 of the full experiment.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from scipy import stats
from statsmodels.stats.multitest import multipletests

from hrl_teach.budget import scaled
from hrl_teach.envs.grid import BACON_GOAL_SWITCH_CELLS, CLASSIC_GOALS, GridMaze
from hrl_teach.envs.render import plot_grid_values
from hrl_teach.experiments.result import Reproduction, claim_row
from hrl_teach.figures import save_figure
from hrl_teach.tabular.actor_critic import _kwargs_from_oc, init_actor_critic, run_actor_critic_episodes
from hrl_teach.tabular.model import GridModel, grid_model
from hrl_teach.tabular.option_critic import (
    OptionCriticConfig,
    bacon_code_dynamics,
    init_params,
    option_critic_config,
    train_option_critic,
)
from hrl_teach.tabular.td import BEHAVIOURS, run_td_episodes
from hrl_teach.verdict import Verdict

__all__ = [
    "DYNAMICS",
    "GOAL_SWITCH_CLAIM",
    "HALLWAY_CELLS",
    "LEARNERS",
    "TERMINATION_CLAIM",
    "figure_goal_switch",
    "figure_termination_maps",
    "goal_switch_data",
    "goal_switch_models",
    "hallway_termination_test",
    "recovery_test",
    "run_goal_switch",
    "termination_maps",
]

#: Learners of the goal-switch figure, and the seed stream ``k_L`` of each (0 is the goal's).
LEARNERS: dict[str, int] = {"OC 4 options": 1, "OC 8 options": 2, "AC-PG": 3, "SARSA(0)": 4}
_OC_OPTIONS = {"OC 4 options": 4, "OC 8 options": 8}
_GOAL_STREAM = 0
_MAP_STREAM = 10  # termination maps: spawn_key (run, 10 + n_options)

#: Dynamics of the four-rooms: the 1999 text (GridMaze's slip 1/3) or Bacon et al.'s code.
DYNAMICS = ("sutton1999", "bacon_authors", "bacon_port")

#: The classic four-rooms' hallways (row, col): north (3, 6), west (6, 2), east (7, 9), south (10, 6).
HALLWAY_CELLS: tuple[tuple[int, int], ...] = ((3, 6), (6, 2), (7, 9), (10, 6))

GOAL_SWITCH_CLAIM = (
    "Bacon et al. (2017): after the goal moves, option-critic (4 and 8 options) recovers faster than AC-PG and SARSA(0)"
)
TERMINATION_CLAIM = "Bacon et al. (2017): the learned options terminate more often near the hallways"

_PRESET_SETTINGS = {
    "paper": {"dynamics": "sutton1999", "starts_after_switch": "all_non_goal"},
    "bacon_code": {"dynamics": "bacon_authors", "starts_after_switch": "code"},
}


# =========================================================================== models
@lru_cache(maxsize=64)
def _base_model(goal: tuple[int, int], dynamics: str) -> GridModel:
    model = grid_model(GridMaze.classic_four_rooms(goal=goal))
    if dynamics == "bacon_authors":
        return bacon_code_dynamics(model, "authors")
    if dynamics == "bacon_port":
        return bacon_code_dynamics(model, "port")
    return model


def goal_switch_models(
    new_goal: tuple[int, int], *, dynamics: str = "sutton1999", starts_after_switch: str = "all_non_goal"
) -> tuple[GridModel, GridModel]:
    """``(before, after)``: the four-rooms with the east-hallway goal, and with ``new_goal``.

    ``starts_after_switch``: ``"all_non_goal"`` (the paper's text: uniform over the cells
    other than the goal) or ``"code"`` (the code keeps its start list: all states but 62).
    """
    if dynamics not in DYNAMICS:
        raise ValueError(f"unknown dynamics {dynamics!r}; choose one of {list(DYNAMICS)}")
    if starts_after_switch not in ("all_non_goal", "code"):
        raise ValueError(f"starts_after_switch must be 'all_non_goal' or 'code', got {starts_after_switch!r}")
    before = _base_model(CLASSIC_GOALS["east_hallway"], dynamics)
    after = _base_model(tuple(int(x) for x in new_goal), dynamics)
    if starts_after_switch == "code":
        after = after._replace(start_states=before.start_states)
    return before, after


def _new_goal(run: int, seed: int, new_goal: str | tuple[int, int]) -> tuple[int, int]:
    if new_goal == "random":
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(run, _GOAL_STREAM)))
        return BACON_GOAL_SWITCH_CELLS[int(rng.integers(len(BACON_GOAL_SWITCH_CELLS)))]
    if new_goal == "lower_right":
        return CLASSIC_GOALS["lower_right"]
    if isinstance(new_goal, str):
        raise ValueError(f"new_goal must be 'random', 'lower_right' or a (row, col), got {new_goal!r}")
    return (int(new_goal[0]), int(new_goal[1]))


def _run_rng(seed: int, run: int, stream: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(run, stream)))


# =========================================================================== one run of one learner
def _one_run(
    learner: str,
    models: tuple[GridModel, GridModel],
    config: OptionCriticConfig,
    n_episodes: int,
    switch_at: int,
    sarsa_alpha: float,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """Steps per episode and mean option length per episode (NaN for primitive learners)."""
    phases = [(models[0], switch_at), (models[1], n_episodes - switch_at)]
    n_states, n_actions = models[0].direction_cdf.shape[:2]
    steps = np.zeros(n_episodes, dtype=np.int64)
    lengths = np.full(n_episodes, np.nan)
    done = 0
    if learner in _OC_OPTIONS:
        cfg = option_critic_config(**{**asdict(config), "n_options": _OC_OPTIONS[learner]})
        params = init_params(n_states, cfg.n_options, n_actions)
        for model, n in phases:
            s, _, term = train_option_critic(model, params, cfg, n, rng)
            steps[done : done + n] = s
            lengths[done : done + n] = s / (1.0 + term)
            done += n
    elif learner == "AC-PG":
        kw = _kwargs_from_oc(config)
        theta, pi, q, v = init_actor_critic(n_states, n_actions)
        lr_actor = kw["lr_actor"] * (kw["temperature"] if kw["intra_gradient"] == "code" else 1.0)
        returns = np.zeros(n_episodes)
        for model, n in phases:
            run_actor_critic_episodes(
                model, theta, pi, q, v, n, float(kw["lr_critic"]), float(lr_actor), float(kw["gamma"]),
                float(kw["temperature"]), bool(kw["baseline"]), rng, steps[done : done + n], returns[done : done + n],
            )  # fmt: skip
            done += n
    elif learner == "SARSA(0)":
        q = np.zeros((n_states, n_actions))
        returns = np.zeros(n_episodes)
        for model, n in phases:
            run_td_episodes(
                model, q, n, float(sarsa_alpha), float(config.gamma), 0.0, float(config.temperature),
                BEHAVIOURS["boltzmann"], True, rng, steps[done : done + n], returns[done : done + n],
            )  # fmt: skip
            done += n
    else:
        raise ValueError(f"unknown learner {learner!r}; choose one of {list(LEARNERS)}")
    return steps, lengths


def _check_sizes(n_episodes: int, switch_at: int | None) -> int:
    if int(n_episodes) != n_episodes or n_episodes < 1:
        raise ValueError(f"n_episodes must be a positive integer, got {n_episodes!r}")
    switch_at = n_episodes // 2 if switch_at is None else switch_at
    if not (0 <= switch_at <= n_episodes):
        raise ValueError(f"switch_at must be in [0, n_episodes={n_episodes}], got {switch_at!r}")
    return int(switch_at)


def _setup(preset: str, dynamics: str | None, starts_after_switch: str | None, oc_overrides: dict[str, Any]):
    if preset not in _PRESET_SETTINGS:
        raise ValueError(f"unknown preset {preset!r}; choose one of {sorted(_PRESET_SETTINGS)}")
    base = _PRESET_SETTINGS[preset]
    dynamics = base["dynamics"] if dynamics is None else dynamics
    starts = base["starts_after_switch"] if starts_after_switch is None else starts_after_switch
    return option_critic_config(preset, **oc_overrides), dynamics, starts


def run_goal_switch(
    learner: str,
    *,
    n_runs: int | None = None,
    runs: Iterable[int] | None = None,
    n_episodes: int = 2000,
    switch_at: int | None = 1000,
    seed: int = 0,
    preset: str = "paper",
    dynamics: str | None = None,
    starts_after_switch: str | None = None,
    new_goal: str | tuple[int, int] = "random",
    sarsa_alpha: float = 0.5,
    **oc_overrides: Any,
) -> dict[str, np.ndarray]:
    """Runs of one learner of the goal-switch experiment (module docstring).

    Give ``n_runs`` (runs ``0 … n_runs − 1``) or ``runs`` (any run indices). Returns
    ``{"runs", "goals" (row, col per run), "steps" (runs × episodes), "option_lengths"}``.
    ``oc_overrides`` change Option-Critic's settings (and through them AC-PG's and SARSA's
    temperature), e.g. ``xi=0.01``.
    """
    if learner not in LEARNERS:
        raise ValueError(f"unknown learner {learner!r}; choose one of {list(LEARNERS)}")
    if (n_runs is None) == (runs is None):
        raise ValueError("give exactly one of n_runs or runs")
    run_ids = list(range(int(n_runs))) if runs is None else [int(r) for r in runs]
    switch_at = _check_sizes(n_episodes, switch_at)
    config, dynamics, starts = _setup(preset, dynamics, starts_after_switch, oc_overrides)
    steps = np.zeros((len(run_ids), n_episodes), dtype=np.int64)
    lengths = np.full((len(run_ids), n_episodes), np.nan)
    goals = np.zeros((len(run_ids), 2), dtype=np.int64)
    for i, run in enumerate(run_ids):
        goal = _new_goal(run, seed, new_goal)
        models = goal_switch_models(goal, dynamics=dynamics, starts_after_switch=starts)
        rng = _run_rng(seed, run, LEARNERS[learner])
        steps[i], lengths[i] = _one_run(learner, models, config, n_episodes, switch_at, sarsa_alpha, rng)
        goals[i] = goal
    return {"runs": np.array(run_ids), "goals": goals, "steps": steps, "option_lengths": lengths}


def goal_switch_data(
    *,
    n_runs: int,
    learners: Sequence[str] = tuple(LEARNERS),
    n_episodes: int = 2000,
    switch_at: int | None = 1000,
    seed: int = 0,
    preset: str = "paper",
    **kwargs: Any,
) -> pd.DataFrame:
    """Tidy data of the goal-switch experiment: one row per (learner, run, episode).

    Columns ``learner``, ``run``, ``episode`` (1-based), ``steps``, ``option_length`` (mean
    option duration in that episode, NaN for primitive learners) and ``goal_row``/``goal_col``
    (the run's new goal). Keyword arguments go to :func:`run_goal_switch`.
    """
    frames = []
    for learner in learners:
        out = run_goal_switch(
            learner, n_runs=n_runs, n_episodes=n_episodes, switch_at=switch_at, seed=seed, preset=preset, **kwargs
        )
        n_r, n_e = out["steps"].shape
        frames.append(
            pd.DataFrame(
                {
                    "learner": learner,
                    "run": np.repeat(out["runs"], n_e).astype(np.int32),
                    "episode": np.tile(np.arange(1, n_e + 1), n_r).astype(np.int32),
                    "steps": out["steps"].ravel().astype(np.int32),
                    "option_length": out["option_lengths"].ravel(),
                    "goal_row": np.repeat(out["goals"][:, 0], n_e).astype(np.int8),
                    "goal_col": np.repeat(out["goals"][:, 1], n_e).astype(np.int8),
                }
            )
        )
    data = pd.concat(frames, ignore_index=True)
    data["learner"] = pd.Categorical(data["learner"], categories=list(learners))
    return data


# =========================================================================== the claim, measured
def recovery_test(
    data: pd.DataFrame, *, window: tuple[int, int] = (1001, 1100), alpha: float = 0.05
) -> tuple[pd.DataFrame, Verdict, str]:
    """Does each OC learner need fewer steps than each primitive learner in episodes ``window``?

    Per run, the mean steps over the window (1-based, inclusive); then a one-sided
    Mann–Whitney U test per (OC, baseline) pair (H₁: OC's per-run means are smaller), Holm
    correction over the pairs. Returns the table, our verdict and its reason: AGREES (every
    pair significant), SAME_DIRECTION_NOT_SIGNIFICANT ("partly agrees": some pairs, none
    significant the other way), DIFFERS ("does not agree": some pair significant the other
    way) or INCONCLUSIVE (no significant difference either way, e.g. with few runs).
    """
    lo, hi = window
    in_window = data[(data["episode"] >= lo) & (data["episode"] <= hi)]
    per_run = in_window.groupby(["learner", "run"], observed=True)["steps"].mean()
    learners = list(per_run.index.get_level_values(0).unique())
    oc = [name for name in learners if name.startswith("OC")]
    base = [name for name in learners if not name.startswith("OC")]
    rows = []
    for a in oc:
        for b in base:
            x, y = per_run.loc[a].to_numpy(), per_run.loc[b].to_numpy()
            test = stats.mannwhitneyu(x, y, alternative="less")
            opposite = stats.mannwhitneyu(x, y, alternative="greater")
            rows.append(
                {
                    "oc": a,
                    "baseline": b,
                    "oc_mean_steps": float(x.mean()),
                    "baseline_mean_steps": float(y.mean()),
                    "oc_median_steps": float(np.median(x)),
                    "baseline_median_steps": float(np.median(y)),
                    "n_runs": len(x),
                    "U": float(test.statistic),
                    "p": float(test.pvalue),
                    "p_opposite": float(opposite.pvalue),
                }
            )
    table = pd.DataFrame(rows)
    if table.empty:
        return table, Verdict.INCONCLUSIVE, "not tested (needs an OC learner and a primitive learner)"
    table["p_holm"] = multipletests(table["p"], alpha=alpha, method="holm")[1]
    table["significant"] = table["p_holm"] < alpha
    table["p_opposite_holm"] = multipletests(table["p_opposite"], alpha=alpha, method="holm")[1]
    n_sig = int(table["significant"].sum())
    opposite = bool((table["p_opposite_holm"] < alpha).any())
    if n_sig == len(table):
        return table, Verdict.AGREES, "agrees"
    if opposite:
        return table, Verdict.DIFFERS, "does not agree" if n_sig == 0 else "partly agrees, partly the other way"
    if n_sig > 0:
        return table, Verdict.SAME_DIRECTION_NOT_SIGNIFICANT, f"partly agrees ({n_sig} of {len(table)} pairs)"
    runs = int(table["n_runs"].min())
    return table, Verdict.INCONCLUSIVE, f"inconclusive (no significant difference with {runs} runs)"


def _window_means(data: pd.DataFrame, lo: int, hi: int) -> dict[str, float]:
    sel = data[(data["episode"] >= lo) & (data["episode"] <= hi)]
    return {str(k): float(v) for k, v in sel.groupby("learner", observed=True)["steps"].mean().items()}


def _result(name: str, path: Path, data: pd.DataFrame, verdict: Verdict) -> Reproduction:
    """The figure's result: the claim and reason from the frame's ``attrs``, the rest as details."""
    details = {k: v for k, v in data.attrs.items() if k not in {"claim", "verdict", "reason", "path"}}
    claims = pd.DataFrame([claim_row(data.attrs["claim"], verdict, data.attrs["reason"])])
    return Reproduction(name, claims, data, path=path, details=details)


# =========================================================================== figure: goal switch
_COLORS = {"OC 4 options": "tab:blue", "OC 8 options": "tab:purple", "AC-PG": "tab:orange", "SARSA(0)": "tab:green"}


def figure_goal_switch(
    outdir: str | Path | None = None,
    n_runs: int | None = None,
    n_episodes: int = 2000,
    seed: int = 0,
    *,
    switch_at: int | None = 1000,
    preset: str = "paper",
    window: tuple[int, int] | None = None,
    filename: str | None = None,
    **kwargs: Any,
) -> Reproduction:
    """The goal-switch figure: mean steps per episode of OC (4, 8 options), AC-PG and SARSA(0).

    ``n_runs`` defaults to ``scaled(350, fast=6)``. Writes ``goal_switch_<preset>.png`` into
    ``outdir`` (default :func:`~hrl_teach.paths.default_figures_dir`) and returns a
    :class:`~hrl_teach.experiments.result.Reproduction` whose ``data`` is :func:`goal_switch_data`'s
    frame and whose ``details`` (also the frame's ``attrs``) hold the ``tests`` table of
    :func:`recovery_test` (as records) over ``window`` (default: the 100 episodes after the
    switch), the ``window_means`` before and after, and the settings. The figure shows the
    mean over runs with a band of ±1 standard error, on a log axis as in the paper.
    """
    n_runs = scaled(350, fast=6) if n_runs is None else int(n_runs)
    switch_at = _check_sizes(n_episodes, switch_at)
    data = goal_switch_data(
        n_runs=n_runs, n_episodes=n_episodes, switch_at=switch_at, seed=seed, preset=preset, **kwargs
    )
    window = (switch_at + 1, min(n_episodes, switch_at + 100)) if window is None else window
    table, verdict, reason = recovery_test(data, window=window)
    before = (max(1, switch_at - 99), switch_at)
    data.attrs.update(
        {
            "claim": GOAL_SWITCH_CLAIM,
            "verdict": verdict.label,
            "reason": reason,
            "test": "one-sided Mann–Whitney U on per-run mean steps in the window, Holm-corrected over the 4 pairs",
            "window": window,
            "tests": table.to_dict("records"),
            "window_means": _window_means(data, *window),
            "before_switch_means": _window_means(data, *before),
            "last_100_means": _window_means(data, max(1, n_episodes - 99), n_episodes),
            "settings": {"preset": preset, "n_runs": n_runs, "n_episodes": n_episodes, "switch_at": switch_at,
                         "seed": seed, **{k: v for k, v in kwargs.items()}},
        }
    )  # fmt: skip
    figure = _draw_goal_switch(data, switch_at, window, table, reason, preset)
    path = save_figure(figure, outdir, filename or f"goal_switch_{preset}.png")
    data.attrs["path"] = str(path)
    return _result(f"bacon2017_goal_switch_{preset}", path, data, verdict)


def _draw_goal_switch(
    data: pd.DataFrame, switch_at: int, window: tuple[int, int], table: pd.DataFrame, reason: str, preset: str
) -> Figure:
    figure = Figure(figsize=(10.0, 7.0))
    ax = figure.add_axes((0.08, 0.34, 0.62, 0.60))
    n_runs = data["run"].nunique()
    for learner, group in data.groupby("learner", observed=True):
        wide = group.pivot(index="run", columns="episode", values="steps").to_numpy(dtype=float)
        mean = wide.mean(axis=0)
        se = wide.std(axis=0, ddof=1) / math.sqrt(wide.shape[0]) if wide.shape[0] > 1 else np.zeros_like(mean)
        episodes = np.arange(1, wide.shape[1] + 1)
        color = _COLORS.get(str(learner))
        ax.plot(episodes, mean, lw=0.8, color=color, label=str(learner))
        ax.fill_between(episodes, np.maximum(mean - se, 1.0), mean + se, color=color, alpha=0.25, lw=0)
    ax.axvline(switch_at + 0.5, color="0.3", ls="--", lw=1.0, label=f"goal moves (after episode {switch_at})")
    ax.axvspan(window[0] - 0.5, window[1] + 0.5, color="0.85", alpha=0.5, lw=0, label=f"test window {window}")
    ax.set_yscale("log")
    ax.set_xlabel("episode")
    ax.set_ylabel(f"steps per episode (mean of {n_runs} runs, band ±1 s.e.)")
    ax.set_title(f"Four-rooms goal switch (Bacon et al. 2017), preset '{preset}'", fontsize=10)
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), frameon=False, fontsize="small")
    lines = [f"Paper's claim: {GOAL_SWITCH_CLAIM.split(': ', 1)[1]}.", f"Ours: {reason}."]
    lines.append(f"Mean steps in episodes {window[0]}–{window[1]} (per-run means; one-sided Mann–Whitney U, Holm):")
    means = _window_means(data, *window)
    lines.append("    " + ",  ".join(f"{k}: {v:.1f}" for k, v in means.items()))
    for row in table.itertuples():
        lines.append(
            f"    {row.oc} < {row.baseline}: p_holm = {row.p_holm:.2g}" + ("" if row.significant else "  (n.s.)")
        )
    n_episodes = int(data["episode"].max())
    for lo, hi in ((max(1, switch_at - 99), switch_at), (max(window[1] + 1, n_episodes - 99), n_episodes)):
        if lo <= hi and not (lo <= window[0] <= hi):
            context = _window_means(data, lo, hi)
            lines.append(f"For context, episodes {lo}–{hi}: " + ",  ".join(f"{k}: {v:.1f}" for k, v in context.items()))
    figure.text(0.08, 0.02, "\n".join(lines), fontsize=8, family="monospace", va="bottom")
    return figure


# =========================================================================== figure: termination maps
def termination_maps(
    n_options: int,
    *,
    n_runs: int = 1,
    n_episodes: int = 1000,
    seed: int = 0,
    preset: str = "paper",
    dynamics: str | None = None,
    **oc_overrides: Any,
) -> np.ndarray:
    """``(n_runs, S, n_options)`` termination probabilities β_ω(s) after ``n_episodes`` on the east-hallway goal."""
    config, dynamics, _ = _setup(preset, dynamics, None, {**oc_overrides, "n_options": n_options})
    model = _base_model(CLASSIC_GOALS["east_hallway"], dynamics)
    n_states, n_actions = model.direction_cdf.shape[:2]
    out = np.zeros((n_runs, n_states, n_options))
    for run in range(n_runs):
        params = init_params(n_states, n_options, n_actions)
        train_option_critic(model, params, config, n_episodes, _run_rng(seed, run, _MAP_STREAM + n_options))
        out[run] = 1.0 / (1.0 + np.exp(-params.vartheta))
    return out


def _near_hallway_mask(grid: GridMaze) -> np.ndarray:
    """States within one step of a hallway that is not the goal."""
    goal_cells = {tuple(grid.cells[g]) for g in grid.goal_states}
    hallways = [c for c in HALLWAY_CELLS if c not in goal_cells]
    mask = np.zeros(grid.n_states, dtype=bool)
    for s, (r, c) in enumerate(grid.cells):
        mask[s] = any(abs(r - hr) + abs(c - hc) <= 1 for hr, hc in hallways)
    return mask


def hallway_termination_test(
    betas: np.ndarray, grid: GridMaze, alpha: float = 0.05, min_difference: float = 0.05
) -> dict[str, Any]:
    """Mean β near the (non-goal) hallways vs elsewhere, per run (all options), one-sided Wilcoxon signed-rank.

    "Near" is a hallway cell or one of its neighbours; the goal is left out. ``verdict``:
    AGREES if significant (``reason`` "agrees" when the mean β differs by at least
    ``min_difference``, "agrees weakly" with a smaller difference), DIFFERS if significant
    the other way, else INCONCLUSIVE.
    """
    near = _near_hallway_mask(grid)
    other = ~near
    other[grid.goal_states] = False
    near_means = betas[:, near, :].mean(axis=(1, 2))
    other_means = betas[:, other, :].mean(axis=(1, 2))
    if len(near_means) >= 2 and np.any(near_means != other_means):
        p = float(stats.wilcoxon(near_means, other_means, alternative="greater").pvalue)
    else:
        p = math.nan
    difference = float(near_means.mean() - other_means.mean())
    if len(near_means) >= 2 and np.any(near_means != other_means):
        p_opposite = float(stats.wilcoxon(near_means, other_means, alternative="less").pvalue)
    else:
        p_opposite = math.nan
    if not p < alpha:
        if p_opposite < alpha:
            verdict, reason = Verdict.DIFFERS, "does not agree"
        else:
            verdict, reason = Verdict.INCONCLUSIVE, "inconclusive (no significant difference)"
    elif difference >= min_difference:
        verdict, reason = Verdict.AGREES, "agrees"
    else:
        verdict = Verdict.AGREES
        reason = f"agrees weakly (significant, but mean β differs by {difference:.3f} < {min_difference})"
    return {
        "mean_beta_near_hallways": float(near_means.mean()),
        "mean_beta_elsewhere": float(other_means.mean()),
        "runs_with_higher_beta_near_hallways": int((near_means > other_means).sum()),
        "n_runs": len(near_means),
        "p_wilcoxon": p,
        "difference": difference,
        "verdict": verdict,
        "reason": reason,
    }


def figure_termination_maps(
    outdir: str | Path | None = None,
    n_runs: int | None = None,
    n_episodes: int = 1000,
    seed: int = 0,
    *,
    option_counts: Sequence[int] = (4, 8),
    preset: str = "paper",
    filename: str | None = None,
    **oc_overrides: Any,
) -> Reproduction:
    """Termination maps β_ω(s) of a trained Option-Critic with 4 and with 8 options (run 0 drawn).

    Trains ``n_runs`` (default ``scaled(20, fast=3)``) agents per option count for
    ``n_episodes`` on the east-hallway goal, draws run 0's maps (one panel per option, a
    shared 0–1 colour scale), and tests the paper's claim with
    :func:`hallway_termination_test` over the runs. Writes ``termination_maps_<preset>.png``
    into ``outdir`` (default :func:`~hrl_teach.paths.default_figures_dir`) and returns a
    :class:`~hrl_teach.experiments.result.Reproduction` whose ``data`` is a tidy frame (n_options, run,
    option, state, row, col, beta) and whose ``details`` hold the ``tests`` and settings.
    """
    n_runs = scaled(20, fast=3) if n_runs is None else int(n_runs)
    _, dynamics, _ = _setup(preset, None, None, {})
    grid = GridMaze.classic_four_rooms(goal="east_hallway")
    frames, tests, maps = [], {}, {}
    for n_options in option_counts:
        betas = termination_maps(
            n_options, n_runs=n_runs, n_episodes=n_episodes, seed=seed, preset=preset, **oc_overrides
        )
        maps[n_options] = betas[0]
        tests[n_options] = hallway_termination_test(betas, grid)
        runs, states, options = np.meshgrid(np.arange(n_runs), np.arange(grid.n_states), np.arange(n_options),
                                             indexing="ij")  # fmt: skip
        frames.append(
            pd.DataFrame(
                {
                    "n_options": n_options,
                    "run": runs.ravel(),
                    "option": options.ravel(),
                    "state": states.ravel(),
                    "row": grid.cells[states.ravel(), 0],
                    "col": grid.cells[states.ravel(), 1],
                    "beta": betas.ravel(),
                }
            )
        )
    data = pd.concat(frames, ignore_index=True)
    verdict, reason = _combined([(t["verdict"], t["reason"]) for t in tests.values()])
    data.attrs.update(
        {
            "claim": TERMINATION_CLAIM,
            "verdict": verdict.label,
            "reason": reason,
            "tests": tests,
            "settings": {"preset": preset, "dynamics": dynamics, "n_runs": n_runs, "n_episodes": n_episodes,
                         "seed": seed, **oc_overrides},
        }
    )  # fmt: skip
    figure = _draw_termination_maps(grid, maps, tests, reason, preset, n_episodes)
    path = save_figure(figure, outdir, filename or f"termination_maps_{preset}.png")
    data.attrs["path"] = str(path)
    return _result(f"bacon2017_termination_maps_{preset}", path, data, verdict)


def _combined(verdicts: list[tuple[Verdict, str]]) -> tuple[Verdict, str]:
    """One verdict over the option counts: the common one, else "partly agrees" (DIFFERS if any does)."""
    kinds = {v for v, _ in verdicts}
    if kinds == {Verdict.AGREES}:
        weak = any(reason != "agrees" for _, reason in verdicts)
        return Verdict.AGREES, "agrees weakly (significant, small differences)" if weak else "agrees"
    if kinds == {Verdict.DIFFERS}:
        return Verdict.DIFFERS, "does not agree"
    if kinds == {Verdict.INCONCLUSIVE}:
        return Verdict.INCONCLUSIVE, "inconclusive (no significant difference)"
    if Verdict.DIFFERS in kinds:
        return Verdict.DIFFERS, "partly agrees, partly the other way"
    return Verdict.SAME_DIRECTION_NOT_SIGNIFICANT, "partly agrees"


def _draw_termination_maps(
    grid: GridMaze, maps: dict[int, np.ndarray], tests: dict[int, dict[str, Any]], reason: str, preset: str,
    n_episodes: int,
) -> Figure:  # fmt: skip
    n_cols = max(min(n, 4) for n in maps)
    n_rows = sum(math.ceil(n / n_cols) for n in maps)
    figure = Figure(figsize=(3.0 * n_cols + 1.0, 2.9 * n_rows + 1.4))
    grid_spec = figure.add_gridspec(n_rows, n_cols, left=0.04, right=0.88, top=0.93, bottom=0.16, hspace=0.35)
    row = 0
    image = None
    for n_options, betas in maps.items():
        for w in range(n_options):
            ax = figure.add_subplot(grid_spec[row + w // n_cols, w % n_cols])
            plot_grid_values(grid, betas[:, w], ax, colorbar=False, cmap="viridis")
            image = ax.images[0]
            image.set_clim(0.0, 1.0)
            ax.set_title(f"{n_options} options: option {w}", fontsize=9)
            ax.set_xlabel("")
            ax.set_ylabel("")
            ax.tick_params(labelsize=6)
        row += math.ceil(n_options / n_cols)
    if image is not None:
        cax = figure.add_axes((0.90, 0.25, 0.015, 0.6))
        figure.colorbar(image, cax=cax, label="termination probability β_ω(s)")
    figure.suptitle(
        f"Termination maps after {n_episodes} episodes, goal in the east hallway (run 0, preset '{preset}')",
        fontsize=10,
    )
    lines = [f"Paper's claim: {TERMINATION_CLAIM.split(': ', 1)[1]}.  Ours: {reason}."]
    for n_options, t in tests.items():
        lines.append(
            f"  {n_options} options: mean β near hallways {t['mean_beta_near_hallways']:.3f} vs elsewhere "
            f"{t['mean_beta_elsewhere']:.3f}; higher in {t['runs_with_higher_beta_near_hallways']}/{t['n_runs']} "
            f"runs; one-sided Wilcoxon p = {t['p_wilcoxon']:.2g}"
        )
    figure.text(0.04, 0.02, "\n".join(lines), fontsize=8, family="monospace", va="bottom")
    return figure
