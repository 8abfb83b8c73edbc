r"""The classic results of Sutton, Precup & Singh (1999), "Between MDPs and semi-MDPs", one function per figure.

Each ``figure_*`` function computes its experiment, writes a PNG into ``outdir``
(default: the checkout's ``figures/`` folder, see :func:`hrl_teach.paths.default_figures_dir`)
and returns a :class:`~hrl_teach.experiments.result.Reproduction`: the numbers behind the
picture, the paper's claim and our verdict (the same sentence is printed under the figure),
as every reproduction of the library does. The algorithms it calls live in
:mod:`hrl_teach.tabular`. Sizes follow :func:`hrl_teach.budget.scaled`: ``HRL_TEACH_FAST=1`` shrinks
the learning experiments.

The rooms example (the paper's Fig. 2)
--------------------------------------
``GridMaze.classic_four_rooms()``: 104 cells in four rooms joined by four hallways;
actions E, N, W, S move to the intended neighbour with probability 2/3 and to each
other neighbour with 1/9 (a move into a wall stays put); reward 0 on every step and +1
on entering the goal, which ends the episode; ``γ = 0.9``.

* **G1** is the east hallway, cell ``(7, 9)`` (row 0 at the top), Bacon et al.'s state 62.
* **G2** lies inside the lower-right (SE) room. The paper draws it without coordinates;
  we take ``(9, 9)``, two cells below G1. Two moves from the hallway is what the caption
  of the paper's Fig. 5 implies ("by the third iteration room-to-room planning
  dominated": the primitive actions reach the hallway in two sweeps, the hallway options
  carry the values on from the third).
* Option sets: **A** the four primitive actions, **H** the eight hallway options
  (:func:`~hrl_teach.tabular.options.hallway_options`), **A∪H** both.
* SMDP Q-learning (Fig. 6): ε = 0.1, α = 1/8 except α = 1/16 for H with G1 and
  α = 1/4 for A∪H with G2 (the step sizes the paper reports as best to the nearest
  power of two); the first 100 episodes are shown one by one, later ones as means over
  groups of 10 episodes, as in the paper. Every episode starts in the upper-left corner
  cell ``(1, 1)`` (:data:`START_FIG6`; the start is an argument) and has no time limit.
  With that start all of the paper's statements hold; with uniformly random starts (as
  in Bacon et al.'s code) the primitive actions catch up with the options on G1 after
  about 1000 episodes.
  The curves are means over 100 runs (our choice).
* Intra-option Q-learning (Fig. 10): goal G1, uniformly random primitive actions from a
  uniformly random start, the eight hallway options learned without ever being
  executed; α = 1/8 (our choice), means over 30 runs.
* Planning (Fig. 4–5) uses the exact ``P``, ``R``; the goal pays +1 on entry and is then
  worth 0, so after one sweep a cell next to the goal is worth 2/3, the chance of
  moving into it (a convention with a terminal goal *value* of 1 instead would multiply
  every value by γ).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from hrl_teach.budget import scaled
from hrl_teach.envs.grid import GridMaze
from hrl_teach.envs.render import plot_grid
from hrl_teach.experiments.result import Reproduction, checked
from hrl_teach.figures import save_figure
from hrl_teach.tabular.intra_option import intra_option_q_learning
from hrl_teach.tabular.options import (
    CLASSIC_HALLWAYS,
    evaluate_option_policy,
    hallway_options,
    option_arrays,
    option_models,
    primitive_options,
    synchronous_value_iteration,
)
from hrl_teach.tabular.planning import value_iteration
from hrl_teach.tabular.smdp import smdp_q_learning
from hrl_teach.verdict import Verdict

__all__ = [
    "ALPHAS_FIG6",
    "EPSILON",
    "G1",
    "G2",
    "GAMMA",
    "START_FIG6",
    "Reproduction",
    "figure_4_svi_primitive_vs_hallway",
    "figure_5_svi_goal_in_room",
    "figure_6_smdp_q_learning",
    "figure_10_intra_option_values",
    "make_all_figures",
    "rooms_env",
    "smoothed_learning_curve",
]

#: The hallway goal G1 (the east hallway) and the room goal G2 (our reading of the paper's Fig. 2).
G1: tuple[int, int] = CLASSIC_HALLWAYS["east"]
G2: tuple[int, int] = (9, 9)
#: The paper's discount and exploration rate for the rooms example.
GAMMA = 0.9
EPSILON = 0.1
#: Start cell of the SMDP learning runs (Fig. 6): the upper-left corner.
START_FIG6: tuple[int, int] = (1, 1)
#: Step sizes of the paper's Fig. 6, per (goal, option set).
ALPHAS_FIG6: dict[tuple[str, str], float] = {
    ("G1", "A"): 1 / 8,
    ("G1", "H"): 1 / 16,
    ("G1", "A∪H"): 1 / 8,
    ("G2", "A"): 1 / 8,
    ("G2", "H"): 1 / 8,
    ("G2", "A∪H"): 1 / 4,
}

_SET_COLORS = {"A": "tab:blue", "H": "tab:orange", "A∪H": "tab:green"}


# =========================================================================== shared pieces
def rooms_env(goal: tuple[int, int] = G1, *, slip: float | None = None, start: Any = "random") -> GridMaze:
    """The paper's rooms example with ``goal`` (no time limit); ``slip=0`` makes it deterministic."""
    return GridMaze.classic_four_rooms(goal=goal, slip=slip, start=start, max_episode_steps=None)


def _option_sets(env: GridMaze) -> dict[str, list]:
    primitive, hallway = primitive_options(env), hallway_options(env)
    return {"A": primitive, "H": hallway, "A∪H": primitive + hallway}


def _ours(agrees: bool) -> str:
    """The verdict's label as the claim text under the figure says it."""
    return (Verdict.AGREES if agrees else Verdict.DIFFERS).label


def _claim_text(figure: Figure, claim: str, y: float = 0.0) -> None:
    figure.text(0.5, y, claim, ha="center", va="top", fontsize=9, wrap=True)


def _value_disks(ax, env: GridMaze, v: np.ndarray, title: str) -> None:
    """The paper's picture of a value function: a disk per cell, area ∝ value (a full cell = 1.0)."""
    plot_grid(env, ax, legend=False)
    for s in np.flatnonzero(v > 0):
        row, col = env.cells[s]
        radius = 0.5 * np.sqrt(min(float(v[s]), 1.0))
        ax.add_patch(Circle((col, -row), radius, color="tab:blue", zorder=4, lw=0))
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("")
    ax.set_ylabel("")
    ax.tick_params(which="both", labelbottom=False, labelleft=False, length=0)


def _bfs_distance(env: GridMaze) -> np.ndarray:
    """Fewest moves from every state to the nearest goal (intended moves, ignoring slip)."""
    dist = np.full(env.n_states, -1, dtype=np.int64)
    dist[env.goal_states] = 0
    frontier = list(env.goal_states)
    while frontier:
        nxt = []
        for t in frontier:
            for s in range(env.n_states):
                if dist[s] < 0 and np.any((env.move_to[s] == t) & ~env.move_blocked[s]):
                    dist[s] = dist[t] + 1
                    nxt.append(s)
        frontier = nxt
    return dist


def _svi(env: GridMaze, options: list, gamma: float, **kwargs):
    models = option_models(env.P, env.R, gamma, options)
    return synchronous_value_iteration(models, option_arrays(options).initiation, **kwargs)


# =========================================================================== Fig. 4
def figure_4_svi_primitive_vs_hallway(outdir: str | Path | None = None, *, gamma: float = GAMMA) -> Reproduction:
    """SVI with the primitive options vs with the hallway options, goal G1 (the paper's Fig. 4).

    Top row: synchronous value iteration over A (= ordinary value iteration), sweeps 1–3
    and the fixed point; bottom row: over H. Checked: after ``k`` sweeps over A exactly
    the cells at most ``k`` moves from G1 have a value; after 2 sweeps over H every state
    has one; without slip the H values are exact after 2 sweeps; with the paper's slip
    they are close, and SVI over H converges in far fewer sweeps than over A.
    """
    env = rooms_env(G1)
    sets = _option_sets(env)
    prim = _svi(env, sets["A"], gamma, history=True)
    hall = _svi(env, sets["H"], gamma, history=True)
    vi = value_iteration(env.P, env.R, gamma, history=True)
    dist = _bfs_distance(env)
    non_goal = dist > 0
    spread_ok = all(
        np.array_equal(prim.history[k] > 0, (dist >= 1) & (dist <= k)) for k in range(1, min(6, prim.n_iter) + 1)
    )
    reached_prim_2 = int((prim.history[2] > 0).sum())
    reached_hall_2 = int((hall.history[2] > 0).sum())
    err_hall_2 = float(np.max(np.abs(hall.history[2] - hall.v)))
    det = rooms_env(G1, slip=0.0)
    det_hall = _svi(det, hallway_options(det), gamma, history=True)
    det_exact_2 = bool(np.allclose(det_hall.history[2], det_hall.v, atol=1e-12, rtol=0.0))
    det_exact_1 = bool(np.allclose(det_hall.history[1], det_hall.v, atol=1e-12, rtol=0.0))
    checks = {
        "primitive values spread one cell per sweep": spread_ok,
        "SVI over A equals value iteration": bool(np.allclose(prim.history[:4], vi.history[:4], atol=1e-12)),
        "every state valued after 2 sweeps over H": reached_hall_2 == int(non_goal.sum()),
        "without slip, H exact after 2 sweeps (not 1)": det_exact_2 and not det_exact_1,
        "H converges in fewer sweeps": hall.n_iter < prim.n_iter,
    }
    agrees = all(checks.values())
    claim = (
        "Paper: with primitive actions values spread one cell per iteration; with hallway options room by room, "
        "the whole maze in two iterations. "
        f"Ours: {_ours(agrees)}: after k sweeps exactly the cells ≤ k moves from G1 have value "
        f"({reached_prim_2} states after 2 sweeps), with H all {reached_hall_2}; without slip H is exact after "
        f"2 sweeps, with slip 1/3 within {err_hall_2:.3f} of its fixed point (hallways loop back on themselves); "
        f"converged (|ΔV| < 1e-10) after {prim.n_iter} sweeps over A, {hall.n_iter} over H."
    )
    figure = Figure(figsize=(11.0, 6.9))
    axes = figure.subplots(2, 4)
    for row, (label, res) in enumerate((("primitive options A", prim), ("hallway options H", hall))):
        for col, k in enumerate((1, 2, 3)):
            _value_disks(axes[row, col], env, res.history[k], f"{label}: iteration #{k}")
        _value_disks(axes[row, 3], env, res.v, f"{label}: fixed point (#{res.n_iter})")
    figure.suptitle(
        f"Synchronous value iteration, rooms example, goal G1 = east hallway {G1}, γ = {gamma} "
        "(disk area ∝ value, full cell = 1)",
        fontsize=11,
    )
    figure.subplots_adjust(left=0.01, right=0.99, top=0.91, bottom=0.12, wspace=0.04, hspace=0.12)
    _claim_text(figure, claim, y=0.095)
    path = save_figure(figure, outdir, "sutton1999_fig4_svi_primitive_vs_hallway.png")
    data = {
        "primitive_history": prim.history,
        "hallway_history": hall.history,
        "primitive_n_iter": prim.n_iter,
        "hallway_n_iter": hall.n_iter,
        "distance_to_goal": dist,
        "hallway_error_after_2": err_hall_2,
        "deterministic_hallway_history": det_hall.history,
        "checks": checks,
    }
    return checked("sutton1999_fig4", claim, checks, path=path, data=data)


# =========================================================================== Fig. 5
def figure_5_svi_goal_in_room(outdir: str | Path | None = None, *, gamma: float = GAMMA) -> Reproduction:
    """SVI with A∪H when the goal G2 lies inside a room (the paper's Fig. 5).

    The hallway options do not lead to G2, so the first sweeps progress mostly through
    the primitive actions; once the values reach a hallway (G1, two moves from G2) the
    hallway options carry them room by room. Measured by the number of states holding
    at least half of their final value after each sweep; checked: in sweeps 1–2 A∪H is
    within a factor 2 of A, in sweep 3 it is more than 3 times A, it converges in fewer
    sweeps, and to the same values (the primitives make every policy available).
    """
    env = rooms_env(G2)
    sets = _option_sets(env)
    prim = _svi(env, sets["A"], gamma, history=True)
    both = _svi(env, sets["A∪H"], gamma, history=True)
    n_show = 6

    def half_way(history: np.ndarray, fixed: np.ndarray) -> list[int]:
        """Per sweep 1…n_show: how many states have at least half of their final value."""
        valued = fixed > 1e-9  # the goal is worth 0 (up to rounding)
        return [int(np.sum(valued & (history[k] >= 0.5 * fixed))) for k in range(1, n_show + 1)]

    reach_a = half_way(prim.history, prim.v)
    reach_ah = half_way(both.history, both.v)
    checks = {
        "sweeps 1–2: progress as with A (within 2×)": all(reach_ah[k] <= 2 * reach_a[k] for k in (0, 1)),
        "sweep 3: room-to-room (> 3× A)": reach_ah[2] > 3 * reach_a[2],
        "A∪H converges in fewer sweeps": both.n_iter < prim.n_iter,
        "same fixed point as A": bool(np.allclose(both.v, prim.v, atol=1e-8)),
    }
    agrees = all(checks.values())
    claim = (
        "Paper: with A∪H and a goal inside a room, initial progress is due to the primitive actions, but by the "
        "third iteration room-to-room planning dominates and greatly accelerates planning. "
        f"Ours: {_ours(agrees)}: states with at least half their final value after sweeps "
        f"1–{n_show}: A {reach_a}, A∪H {reach_ah} (of {int(np.sum(prim.v > 1e-9))}); converged after "
        f"{prim.n_iter} sweeps over A, {both.n_iter} over A∪H."
    )
    figure = Figure(figsize=(11.0, 3.4))
    axes = figure.subplots(1, 5)
    for col, k in enumerate((1, 2, 3, 4)):
        _value_disks(axes[col], env, both.history[k], f"A∪H: iteration #{k}")
    _value_disks(axes[4], env, both.v, f"A∪H: fixed point (#{both.n_iter})")
    figure.suptitle(f"Synchronous value iteration over A∪H, goal G2 {G2} inside the SE room, γ = {gamma}", fontsize=11)
    figure.subplots_adjust(left=0.01, right=0.99, top=0.86, bottom=0.2, wspace=0.04)
    _claim_text(figure, claim, y=0.17)
    path = save_figure(figure, outdir, "sutton1999_fig5_svi_goal_in_room.png")
    data = {
        "union_history": both.history,
        "primitive_history": prim.history,
        "reach_primitive": reach_a,
        "reach_union": reach_ah,
        "primitive_n_iter": prim.n_iter,
        "union_n_iter": both.n_iter,
        "checks": checks,
    }
    return checked("sutton1999_fig5", claim, checks, path=path, data=data)


# =========================================================================== Fig. 6
def smoothed_learning_curve(steps: np.ndarray, *, raw: int = 100, group: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """The paper's smoothing: episodes ``1…raw`` as they are, then means over groups of ``group`` episodes.

    ``steps`` is ``(n_episodes,)`` (already averaged over runs). Returns ``(episode, value)``
    with each group plotted at its middle episode (1-based).
    """
    steps = np.asarray(steps, dtype=float)
    head = min(raw, steps.size)
    x = list(np.arange(1, head + 1, dtype=float))
    y = list(steps[:head])
    tail = steps[head:]
    n_groups = tail.size // group
    if n_groups:
        means = tail[: n_groups * group].reshape(n_groups, group).mean(axis=1)
        x += list(head + group * np.arange(n_groups) + (group + 1) / 2)
        y += list(means)
    return np.array(x), np.array(y)


def figure_6_smdp_q_learning(
    outdir: str | Path | None = None,
    *,
    n_runs: int | None = None,
    n_episodes: int | None = None,
    seed: int = 0,
    start: Any = START_FIG6,
) -> Reproduction:
    """SMDP Q-learning with option sets A, H, A∪H for goals G1 and G2 (the paper's Fig. 6).

    Steps per episode, averaged over ``n_runs`` runs (default 100, fast mode 4) of
    ``n_episodes`` episodes (default 10 000, fast 300), smoothed as in the paper, log-log;
    episodes start in ``start`` (default the upper-left corner; ``"random"``: uniform).
    Checked: multi-step options reach the goal much sooner in the first episodes (both
    goals); with G1 they keep an advantage over A at the end; with G2, H alone ends worse
    than A and A∪H (the hallway options cannot stop at G2).
    """
    n_runs = scaled(100, 4) if n_runs is None else int(n_runs)
    n_episodes = scaled(10_000, 300) if n_episodes is None else int(n_episodes)
    seeds = np.random.SeedSequence(seed).spawn(2 * 3 * n_runs)
    curves: dict[tuple[str, str], np.ndarray] = {}
    i = 0
    for goal_name, goal in (("G1", G1), ("G2", G2)):
        env = rooms_env(goal, start=start)
        for set_name, options in _option_sets(env).items():
            arrays = option_arrays(options)
            runs = np.zeros((n_runs, n_episodes))
            for run in range(n_runs):
                result = smdp_q_learning(
                    env,
                    arrays,
                    n_episodes,
                    alpha=ALPHAS_FIG6[(goal_name, set_name)],
                    gamma=GAMMA,
                    epsilon=EPSILON,
                    seed=np.random.default_rng(seeds[i]),
                )
                runs[run] = result.steps
                i += 1
            curves[(goal_name, set_name)] = runs.mean(axis=0)
    first = min(10, n_episodes)
    last = max(1, n_episodes // 10)
    early = {key: float(c[:first].mean()) for key, c in curves.items()}
    late = {key: float(c[-last:].mean()) for key, c in curves.items()}
    checks = {
        "options faster at first (G1)": max(early[("G1", "H")], early[("G1", "A∪H")]) < 0.5 * early[("G1", "A")],
        "options faster at first (G2)": max(early[("G2", "H")], early[("G2", "A∪H")]) < 0.5 * early[("G2", "A")],
        "G1: options keep an advantage": max(late[("G1", "H")], late[("G1", "A∪H")]) <= late[("G1", "A")],
        "G2: H worse in the long run": late[("G2", "H")] > max(late[("G2", "A")], late[("G2", "A∪H")]),
    }
    agrees = all(checks.values())

    def fmt(goal: str, table: dict) -> str:
        return ", ".join(f"{s} {table[(goal, s)]:.0f}" for s in ("A", "H", "A∪H"))

    claim = (
        "Paper: multi-step options reach the goal much sooner, even in the first episodes; with G1 they keep an "
        "advantage over A throughout; with G2 H alone is worse than the others in the long run. "
        f"Ours: {_ours(agrees)}: mean steps in episodes 1–{first}: G1 {fmt('G1', early)}; "
        f"G2 {fmt('G2', early)}; in the last {last}: G1 {fmt('G1', late)}; G2 {fmt('G2', late)}."
    )
    figure = Figure(figsize=(11.0, 4.8))
    axes = figure.subplots(1, 2, sharey=True)
    for ax, goal_name, goal in ((axes[0], "G1", G1), (axes[1], "G2", G2)):
        for set_name in ("A", "H", "A∪H"):
            x, y = smoothed_learning_curve(curves[(goal_name, set_name)])
            alpha = ALPHAS_FIG6[(goal_name, set_name)]
            ax.plot(x, y, color=_SET_COLORS[set_name], lw=1.2, label=f"{set_name} (α = 1/{round(1 / alpha)})")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("episodes")
        ax.set_title(f"goal {goal_name} {goal}" + (" (east hallway)" if goal_name == "G1" else " (in the SE room)"))
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(frameon=False)
    axes[0].set_ylabel(f"steps per episode (mean of {n_runs} runs)")
    figure.suptitle(
        f"SMDP Q-learning in the rooms example, start {start}, ε = {EPSILON}, γ = {GAMMA}; "
        "episodes 1–100 raw, then means of 10",
        fontsize=11,
    )
    figure.tight_layout(rect=(0, 0.1, 1, 0.96))
    _claim_text(figure, claim, y=0.09)
    path = save_figure(figure, outdir, "sutton1999_fig6_smdp_q_learning.png")
    data = {"curves": curves, "early": early, "late": late, "n_runs": n_runs, "checks": checks}
    return checked("sutton1999_fig6", claim, checks, path=path, data=data)


# =========================================================================== Fig. 10
def figure_10_intra_option_values(
    outdir: str | Path | None = None,
    *,
    n_runs: int | None = None,
    n_episodes: int | None = None,
    alpha: float = 0.125,
    seed: int = 0,
) -> Reproduction:
    """Intra-option Q-learning of the eight hallway options from random actions, goal G1 (the paper's Fig. 10).

    The behaviour picks primitive actions uniformly at random; no option is ever
    executed, yet every step updates all options consistent with it. Three panels, means
    over ``n_runs`` runs (default 30, fast 4) of ``n_episodes`` episodes (default 6000,
    fast 300): the RMS error of ``Q(s, o)`` against the exact ``Q*_H`` from the option
    models; the value of the greedy policy over options (exact, by a linear solve)
    averaged over states, against the optimal one; and the learned values of G2's two
    options (the "upper" = east hallway and "left" = south hallway options of the SE
    room) against their true values. Checked: the error falls by more than a factor 5
    and ends below 0.03; the greedy policy ends within 2 % of optimal; G2's values end
    within 0.05 of the truth.
    """
    n_runs = scaled(30, 4) if n_runs is None else int(n_runs)
    n_episodes = scaled(6000, 300) if n_episodes is None else int(n_episodes)
    env = rooms_env(G1)
    options = hallway_options(env)
    arrays = option_arrays(options)
    models = option_models(env.P, env.R, GAMMA, options)
    svi = synchronous_value_iteration(models, arrays.initiation)
    non_goal = ~np.isin(np.arange(env.n_states), env.goal_states)
    pairs = arrays.initiation.T & non_goal[:, None]  # (S, O) pairs that are compared
    q_true = np.where(pairs, svi.q, 0.0)
    points = np.unique(np.geomspace(1, n_episodes, 60).astype(np.int64))
    g2 = env.state_of(*G2)
    upper = next(i for i, o in enumerate(options) if o.name == "SE room → east hallway")
    left = next(i for i, o in enumerate(options) if o.name == "SE room → south hallway")
    rms = np.zeros((n_runs, points.size))
    greedy_value = np.zeros((n_runs, points.size))
    g2_values = np.zeros((n_runs, points.size, 2))
    for run, child in enumerate(np.random.SeedSequence(seed).spawn(n_runs)):
        result = intra_option_q_learning(
            env, arrays, n_episodes, alpha=alpha, gamma=GAMMA, seed=np.random.default_rng(child), checkpoints=points
        )
        for i, q in enumerate(result.q_history):
            rms[run, i] = np.sqrt(np.mean((q[pairs] - q_true[pairs]) ** 2))
            masked = np.where(arrays.initiation.T, q, -np.inf)
            mu = np.where(non_goal, np.argmax(masked, axis=1), -1)
            greedy_value[run, i] = evaluate_option_policy(models, mu)[non_goal].mean()
            g2_values[run, i] = q[g2, [upper, left]]
    optimal = float(svi.v[non_goal].mean())
    rms_mean, greedy_mean, g2_mean = rms.mean(axis=0), greedy_value.mean(axis=0), g2_values.mean(axis=0)
    true_g2 = svi.q[g2, [upper, left]]
    checks = {
        "error falls by > 5×": rms_mean[-1] < rms_mean[0] / 5,
        "final RMS error < 0.03": rms_mean[-1] < 0.03,
        "greedy policy within 2 % of optimal": greedy_mean[-1] > 0.98 * optimal,
        "G2 option values within 0.05": bool(np.all(np.abs(g2_mean[-1] - true_g2) < 0.05)),
    }
    agrees = all(checks.values())
    claim = (
        "Paper: from random actions alone, never executing the options, intra-option Q-learning learns the "
        "values of all options; the greedy policy approaches the optimal value and G2's option values their "
        f"true values. Ours: {_ours(agrees)}: RMS error {rms_mean[0]:.3f} → {rms_mean[-1]:.4f}; "
        f"greedy policy {greedy_mean[-1]:.4f} vs optimal {optimal:.4f}; G2: upper {g2_mean[-1, 0]:.3f} "
        f"(true {true_g2[0]:.3f}), left {g2_mean[-1, 1]:.3f} (true {true_g2[1]:.3f})."
    )
    figure = Figure(figsize=(12.0, 4.3))
    axes = figure.subplots(1, 3)
    axes[0].plot(points, rms_mean, color="tab:purple")
    axes[0].set_xscale("log")
    axes[0].set_yscale("log")
    axes[0].set_ylabel("RMS error of Q(s, o) vs exact")
    axes[0].set_title("error of all option values")
    axes[1].plot(points, greedy_mean, color="tab:blue", label="greedy policy over options")
    axes[1].axhline(optimal, color="0.3", ls="--", label="optimal (SVI over H)")
    axes[1].set_xscale("log")
    axes[1].set_ylabel("value, averaged over states")
    axes[1].set_title("value of the greedy policy")
    axes[1].legend(frameon=False, loc="lower right")
    legends = (
        ("upper hallway option (to G1)", "tab:orange"),
        ("left hallway option (to the south hallway)", "tab:green"),
    )
    for j, (label, color) in enumerate(legends):
        axes[2].plot(points, g2_mean[:, j], color=color, label=label)
        axes[2].axhline(true_g2[j], color=color, ls="--", lw=0.9)
    axes[2].set_xscale("log")
    axes[2].set_ylabel(f"Q(G2, o), G2 = {G2}")
    axes[2].set_title("option values at G2 (dashed: true)")
    axes[2].legend(frameon=False, loc="center right", fontsize="small")
    for ax in axes:
        ax.set_xlabel("episodes")
        ax.grid(True, which="both", alpha=0.3)
    figure.suptitle(
        f"Intra-option Q-learning of the 8 hallway options from uniformly random actions, goal G1 {G1}, "
        f"α = {alpha}, γ = {GAMMA}, mean of {n_runs} runs",
        fontsize=11,
    )
    figure.tight_layout(rect=(0, 0.12, 1, 0.95))
    _claim_text(figure, claim, y=0.11)
    path = save_figure(figure, outdir, "sutton1999_fig10_intra_option_values.png")
    data = {
        "episodes": points,
        "rms_error": rms_mean,
        "greedy_value": greedy_mean,
        "optimal_value": optimal,
        "g2_values": g2_mean,
        "g2_true": true_g2,
        "checks": checks,
    }
    return checked("sutton1999_fig10", claim, checks, path=path, data=data)


def make_all_figures(outdir: str | Path | None = None) -> list[Reproduction]:
    """Run every figure function of this module (sizes from :func:`hrl_teach.budget.scaled`)."""
    return [
        figure_4_svi_primitive_vs_hallway(outdir),
        figure_5_svi_goal_in_room(outdir),
        figure_6_smdp_q_learning(outdir),
        figure_10_intra_option_values(outdir),
    ]
