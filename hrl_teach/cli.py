"""The ``hrl-teach`` command.

``hrl-teach demo`` draws the mazes, drives the robot through each of them and prints how
fast the simulator runs. ``hrl-teach figures`` reproduces the classic tabular results
(Sutton, Precup & Singh 1999; Bacon, Harb & Precup 2017), each with the paper's claim and
whether ours agrees. ``hrl-teach mazes`` lists the mazes, ``hrl-teach check-maze FILE``
validates a user maze, ``hrl-teach render`` draws one maze, ``hrl-teach homework ...`` is
``python -m hrl_teach.homework ...`` (check or grade exercises), ``hrl-teach train
option-critic|ppo`` trains deep agents batched over seeds into a resumable run folder,
``hrl-teach experiment 1|2|3|4|all`` reproduces the paper's experiments with their statistics.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from hrl_teach.errors import UserError

__all__ = ["main"]

#: What ``hrl-teach --help`` says first (the module docstring is for the docs, with markup).
_DESCRIPTION = (
    "Hierarchical reinforcement learning, from tabular options to deep Option-Critic and PPO: draw and check "
    "mazes, reproduce the classic tabular figures and the paper's experiments, train deep agents, check "
    "homework. 'hrl-teach COMMAND --help' explains each command."
)


class _Parser(argparse.ArgumentParser):
    """argparse, but a bad argument is one line (the problem, then where the options are listed), exit 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}; see '{self.prog} --help'\n")


def _output_folder(path: Path, flag: str) -> Path:
    """``path`` as a folder this process can write into, created with its parents if missing.

    A file in its place, or a folder that cannot be created or written, is a :class:`UserError`
    (checked before any work starts, so a long run never fails at its end).
    """
    for part in (path, *path.parents):
        if part.exists() and not part.is_dir():
            what = "is a file, not a folder" if part == path else f"cannot be a folder: {str(part)!r} is a file"
            raise UserError(f"{flag} {str(path)!r} {what}; give a folder (it is created if missing)")
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as exc:
        raise UserError(
            f"{flag} {str(path)!r} cannot be written ({exc.strerror or exc}); choose a folder you may write to"
        ) from None
    return path


def _output_file(path: Path, flag: str, formats: dict[str, str]) -> Path:
    """``path`` as a picture file to write: its folder must exist and be writable, its suffix a known format."""
    if not path.suffix:
        path = path.with_suffix(".png")
    if path.suffix[1:].lower() not in formats:
        raise UserError(
            f"{flag} {str(path)!r}: matplotlib cannot write {path.suffix!r} files; end the name with one of "
            f"{', '.join('.' + f for f in sorted(formats))}"
        )
    folder = path.parent
    if not folder.is_dir():
        what = "is a file" if folder.exists() else "does not exist"
        raise UserError(f"{flag} {str(path)!r}: its folder {str(folder)!r} {what}; create the folder or choose another")
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise UserError(
            f"{flag} {str(path)!r}: folder {str(folder)!r} cannot be written ({exc.strerror or exc}); "
            "choose a folder you may write to"
        ) from None
    return path


def _cmd_mazes(args: argparse.Namespace) -> int:
    from hrl_teach.envs.mazes import MAZE_NAMES, get_maze

    for name in MAZE_NAMES:
        maze = get_maze(name)
        width, height = maze.size
        print(
            f"{name:26s} {width:g} × {height:g} m, {len(maze.walls):2d} inner walls, "
            f"start {maze.start}, goal {maze.goal}  — {maze.description}"
        )
    print(f"{'classic_four_rooms':26s} 13 × 13 grid of Sutton, Precup & Singh (1999) (GridMaze only)")
    return 0


def _cmd_check_maze(args: argparse.Namespace) -> int:
    from hrl_teach.envs.mazes import load_maze

    maze = load_maze(args.path)  # a MazeError names the problem; main prints it
    walls = f"{len(maze.walls)} wall{'' if len(maze.walls) == 1 else 's'}"
    print(f"{args.path}: maze {maze.name!r} is valid ({walls}; the goal is reachable)")
    return 0


def _cmd_render(args: argparse.Namespace) -> int:
    from hrl_teach.envs.mazes import resolve_maze
    from hrl_teach.envs.render import plot_maze

    maze = resolve_maze(args.maze)  # a name or a .json file
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 5))
    out = Path(args.out or f"maze_{maze.name}.png")
    if out.is_dir():
        out = out / f"maze_{maze.name}.png"
    out = _output_file(out, "--out", fig.canvas.get_supported_filetypes())
    plot_maze(maze, fig.add_subplot(), show_place_cells=True)
    fig.savefig(out, dpi=120, bbox_inches="tight")
    print(f"wrote {out}")
    return 0


def _random_rollout(maze_name: str, steps: int, seed: int) -> dict:
    from hrl_teach.envs.continuous import ContinuousMaze

    env = ContinuousMaze(maze_name)
    _, info = env.reset(seed=seed)
    env.action_space.seed(seed)
    path, ret, blocked = [info["position"]], 0.0, 0
    for _ in range(steps):
        _, reward, terminated, truncated, info = env.step(env.action_space.sample())
        path.append(info["position"])
        ret += reward
        blocked += info["blocked"]
        if terminated or truncated:
            break
    return {"path": np.array(path), "return": ret, "blocked": blocked, "reached_goal": bool(info["at_goal"])}


def _throughput(maze_name: str, n_robots: int, steps: int) -> float:
    from hrl_teach.envs.continuous import ContinuousMaze, ContinuousMazeVectorEnv

    rng = np.random.default_rng(0)
    if n_robots == 1:
        env = ContinuousMaze(maze_name)
        env.reset(seed=0)
        actions = rng.integers(0, 8, steps)
        env.step(0)
        start = time.perf_counter()
        for a in actions:
            _, _, terminated, truncated, _ = env.step(int(a))
            if terminated or truncated:
                env.reset()
        return steps / (time.perf_counter() - start)
    vec = ContinuousMazeVectorEnv(n_robots, maze_name)
    vec.reset(seed=0)
    actions = rng.integers(0, 8, (steps, n_robots))
    vec.step(actions[0])
    start = time.perf_counter()
    for a in actions:
        vec.step(a)
    return steps * n_robots / (time.perf_counter() - start)


def _cmd_demo(args: argparse.Namespace) -> int:
    from matplotlib.figure import Figure

    from hrl_teach.envs.mazes import MAZE_NAMES, RobotGeometry, get_maze
    from hrl_teach.envs.render import draw_maze_figures, plot_maze, plot_path
    from hrl_teach.figures import default_figures_dir

    outdir = _output_folder(Path(args.figures or default_figures_dir()), "--figures" if args.figures else "figures/")
    print(f"hrl_teach demo: the simulator (figures in {outdir})\n")
    for path in draw_maze_figures(outdir):
        print(f"  drew {path.name}")
    print(f"\nIn each maze: a random robot ({args.steps} steps, seed {args.seed}) and the shortest drive to the goal")
    print("(breadth-first search over the robot's own moves; the paper's Webots steps were 0.40–0.45 m):")
    for name in MAZE_NAMES:
        maze = get_maze(name)
        result = _random_rollout(name, args.steps, args.seed)
        actions, best = maze.shortest_path()
        short_steps = len(maze.shortest_path(RobotGeometry(step_length=0.4))[0])
        fig = Figure(figsize=(7, 5))
        ax = plot_maze(maze, fig.add_subplot())
        plot_path(ax, result["path"], label="random robot", color="tab:gray")
        plot_path(ax, best, label=f"shortest drive ({len(actions)} steps)", color="tab:blue")
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, frameon=False)
        fig.savefig(outdir / f"rollout_{name}.png", dpi=120, bbox_inches="tight")
        goal = "reached" if result["reached_goal"] else "not reached"
        print(
            f"  {name:26s} random: {len(result['path']) - 1:4d} steps, return {result['return']:7.1f}, "
            f"{result['blocked']:3d} blocked, goal {goal};  shortest: {len(actions)} steps "
            f"({short_steps} with 0.4 m steps)  -> rollout_{name}.png"
        )
    print("\nSimulator throughput (one process; see benchmarks/ for the careful measurement):")
    steps = 300 if args.fast else 3000
    for name, n in [("four_rooms", 1), ("four_rooms", 1024), ("one_room_small_obstacles", 1024)]:
        rate = _throughput(name, n, steps if n == 1 else max(20, steps // 30))
        kind = "ContinuousMaze.step" if n == 1 else f"VectorEnv, {n} robots"
        print(f"  {name:26s} {kind:24s} {rate:12,.0f} robot-steps/s")
    return 0


_FIGURE_GROUPS = ("sutton1999", "bacon2017")


def _cmd_figures(args: argparse.Namespace) -> int:
    import os

    if args.fast:
        os.environ["HRL_TEACH_FAST"] = "1"
    from hrl_teach.figures import default_figures_dir

    outdir = Path(args.outdir) if args.outdir else default_figures_dir()
    outdir.mkdir(parents=True, exist_ok=True)
    groups = args.only.split(",") if args.only else list(_FIGURE_GROUPS)
    unknown = [g for g in groups if g not in _FIGURE_GROUPS]
    if unknown:
        print(f"error: unknown figure group(s) {unknown}; choose from {list(_FIGURE_GROUPS)}", file=sys.stderr)
        return 2
    mode = "fast mode (HRL_TEACH_FAST=1: fewer runs, claims may be inconclusive)" if args.fast else "full size"
    print(f"Classic tabular results, {mode}; figures in {outdir}\n")
    if "sutton1999" in groups:
        from hrl_teach.experiments import classic_sutton1999

        results = classic_sutton1999.make_all_figures(outdir)
    else:
        results = []
    if "bacon2017" in groups:
        from hrl_teach.experiments import classic_bacon2017

        results += [classic_bacon2017.figure_goal_switch(outdir), classic_bacon2017.figure_termination_maps(outdir)]
    for result in results:
        print(f"  {result.verdict.symbol} {result.path.name} ({result.reason})\n      {result.claim}")
    return 0


_AGENTS = ("option-critic", "ppo")


def _positive_int(text: str) -> int:
    """An argparse type: a whole number ≥ 1 (``50_000`` and ``50,000`` accepted)."""
    try:
        value = int(text.replace(",", "").replace("_", ""))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    if value > _MAX_COUNT:
        raise argparse.ArgumentTypeError(f"must be at most 10^12, got {_short_number(value)}")
    return value


_MAX_COUNT = 10**12  # more steps than any run takes; bigger numbers overflow the counters
_MAX_SEED = 2**32 - 1


def _short_number(value: int) -> str:
    return f"{value:,}" if abs(value) < 10**20 else f"a {len(str(abs(value)))}-digit number"


def _threads(text: str) -> int:
    """An argparse type: a number of threads, 1 to 256."""
    value = _positive_int(text)
    if value > 256:
        raise argparse.ArgumentTypeError(
            f"must be at most 256 (this machine has {os.cpu_count()} cores), got {value:,}"
        )
    return value


def _seed(text: str) -> int:
    """An argparse type: a seed, a whole number in [0, 2³² − 1]."""
    try:
        value = int(text.replace(",", "").replace("_", ""))
    except ValueError:
        raise argparse.ArgumentTypeError(f"a seed is a whole number ≥ 0, got {text!r}") from None
    if not 0 <= value <= _MAX_SEED:
        raise argparse.ArgumentTypeError(
            f"a seed is a whole number from 0 to {_MAX_SEED:,}, got {_short_number(value)}"
        )
    return value


def _xi(text: str) -> float:
    """An argparse type: a termination regulariser ξ, a finite number ≥ 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"ξ is a number ≥ 0 such as 0.01, got {text!r}") from None
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"ξ must be a finite number ≥ 0 such as 0.01, got {text!r}")
    return value


def _distinct(values: list, flag: str, what: str) -> list:
    """``values`` if no value repeats, else a UserError: a repeat would train the same agent twice."""
    repeated = sorted({v for v in values if values.count(v) > 1})
    if repeated:
        listed = ", ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in repeated)
        raise UserError(
            f"{flag} lists {listed} more than once; each {what} trains its own agents, so give distinct values"
        )
    return values


def _maze_spec(text: str) -> tuple[str, str]:
    """``(spec, label)`` of ``--maze``: a maze name, or the path of a .json maze file (checked here).

    The configs store the spec (the name, or the path as given); the label names the default run folder.
    """
    from hrl_teach.envs.mazes import MAZE_NAMES, resolve_maze

    resolve_maze(text)  # an unknown name or a bad file is a MazeError naming the fix
    return text, (text if text in MAZE_NAMES else Path(text).stem)


def _xi_field() -> str:
    """The Option-Critic config's field for ξ (``xi``; ``termination_reg`` in older checkouts)."""
    from dataclasses import fields

    from hrl_teach.deep import OptionCriticConfig

    return "xi" if "xi" in {f.name for f in fields(OptionCriticConfig)} else "termination_reg"


def _train_configs(args: argparse.Namespace) -> list:
    """One config per seed (× per ξ for Option-Critic), from the command line's settings."""
    from hrl_teach.deep import MODEL_SIZES, PPOConfig, preset

    _distinct(args.seeds, "--seeds", "seed")
    common = {"maze": _maze_spec(args.maze)[0]}
    if args.step_cap is not None:
        common["step_cap"] = args.step_cap
    if args.agent == "ppo":
        if args.xi is not None or args.termination is not None:
            raise UserError("--xi and --termination are Option-Critic settings; drop them for ppo")
        return [PPOConfig(seed=s, hidden=MODEL_SIZES[args.size], **common) for s in args.seeds]
    if args.size != "V4":
        raise UserError("--size picks a PPO network (V1–V4); Option-Critic uses the paper's network: drop --size")
    if args.termination is not None:
        common["termination"] = args.termination
        if args.termination == "handset" and args.maze != "four_rooms":
            raise UserError(
                "--termination handset knows its sub-goals in four_rooms only; use --maze four_rooms (other mazes "
                "need OptionCriticConfig(handset_subgoals=...) from Python)"
            )
    xis = [None] if args.xi is None else _distinct(args.xi, "--xi", "ξ")
    field = _xi_field()
    return [preset("paper", seed=s, **common, **({} if xi is None else {field: xi})) for xi in xis for s in args.seeds]


def _check_run_folder(out: Path) -> None:
    """A run folder's ``job.json`` and ``checkpoint.pt``, if there, must be what ``train`` wrote (else a UserError).

    The runner reads them; a damaged one would otherwise end in a JSON or unpickling traceback.
    """
    import json
    import zipfile

    fix = "delete the file, or run again with --fresh to start this run over"
    job = out / "job.json"
    if job.is_file():
        try:
            saved = json.loads(job.read_text(encoding="utf-8"))
        except (UnicodeDecodeError, ValueError, RecursionError):
            raise UserError(f"{job} is not the job description hrl-teach writes (not JSON); {fix}") from None
        if not (
            isinstance(saved, dict) and isinstance(saved.get("kind"), str) and isinstance(saved.get("configs"), list)
        ):
            raise UserError(f"{job} is not the job description hrl-teach writes (no kind and configs); {fix}")
    checkpoint = out / "checkpoint.pt"
    if checkpoint.is_file() and not zipfile.is_zipfile(checkpoint):
        raise UserError(f"{checkpoint} is not a checkpoint hrl-teach wrote (damaged or another file); {fix}")


#: What a run folder holds (``--fresh`` deletes these, nothing else).
_RUN_FILES = (
    "job.json",
    "checkpoint.pt",
    "checkpoint.pt.partial",
    "episodes.csv",
    "agents.csv",
    "updates.csv",
    "maps.npz",
    "learning_curves.png",
)


def _cmd_train(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hrl_teach.experiments.base import results_root
    from hrl_teach.experiments.plots import plot_learning_curves
    from hrl_teach.experiments.runner import train_resumable

    try:
        configs = _train_configs(args)
    except UserError:
        raise
    except ValueError as exc:  # a config's own check: one line naming the field
        raise UserError(str(exc)) from None
    import torch

    torch.set_num_threads(args.threads)  # the networks are small: more threads only add overhead
    label = _maze_spec(args.maze)[1]
    if args.out:
        out = _output_folder(Path(args.out), "--out")
    else:  # the results root: $HRL_TEACH_RESULTS, else the checkout's results/
        where = "the run folder (under $HRL_TEACH_RESULTS)" if os.environ.get("HRL_TEACH_RESULTS") else "the run folder"
        out = _output_folder(results_root() / f"{args.agent}-{label}", where)
    if args.fresh:
        for name in _RUN_FILES:
            (out / name).unlink(missing_ok=True)
    else:
        _check_run_folder(out)
    print(f"Training {len(configs)} {args.agent} agent(s) on {args.maze} in lockstep; run folder {out}")
    try:
        run = train_resumable(configs, out, checkpoint_every=args.checkpoint_every, max_steps=args.max_steps)
    except FileExistsError as exc:
        raise UserError(str(exc)) from None
    except KeyboardInterrupt:
        from hrl_teach.experiments.engine import ignore_interrupts

        ignore_interrupts()  # the process is ending: a second Ctrl-C must not print a traceback over the message
        print(f"\ninterrupted; the same command resumes from the last checkpoint in {out}", file=sys.stderr)
        return 130
    if run.resumed_from_step:
        print(f"(resumed from the checkpoint at step {run.resumed_from_step:,})")
    episodes = run.episodes
    xi_column = "xi" if "xi" in run.agents.columns else "termination_reg"
    if args.agent == "option-critic" and args.xi and len(args.xi) > 1:
        names = {a: f"agent {a} (ξ = {xi:g})" for a, xi in zip(run.agents["agent"], run.agents[xi_column], strict=True)}
        episodes = episodes.assign(run=episodes["agent"].map(names))
    ax = plot_learning_curves(episodes, label="run" if "run" in episodes.columns else "agent")
    ax.set_title(f"{args.agent} on {args.maze}")
    ax.figure.savefig(out / "learning_curves.png", dpi=120, bbox_inches="tight")
    plt.close(ax.figure)
    columns = [
        c
        for c in (
            "agent",
            "seed",
            "xi",
            "termination_reg",
            "converged",
            "convergence_steps",
            "best_length",
            "mean_option_length",
        )
        if c in run.agents.columns
    ]
    print(run.agents[columns].to_string(index=False))
    state = "finished" if run.finished else "not finished: run again with a larger --max-steps, or none, to go on"
    print(f"{run.steps:,} steps, {state}; episodes.csv, agents.csv and learning_curves.png in {out}")
    return 0


def _readable_number(value: float) -> str:
    return f"{value:,.0f}" if abs(value) >= 1000 else f"{value:.4g}"


def _scale_from_args(args: argparse.Namespace) -> Any:
    """The experiment scale the command line asks for (``--fast``, ``--runs``, ``--seeds``, ``--step-cap``, ...)."""
    from dataclasses import replace

    from hrl_teach.experiments.base import Scale, default_scale

    scale = Scale.fast() if args.fast else default_scale()
    overrides = {}
    if args.seeds is not None and args.runs is not None:
        raise ValueError("give --seeds (the seeds themselves) or --runs (seeds 0 … N − 1), not both")
    if args.runs is not None:
        scale = scale.with_runs(args.runs)
    if args.seeds is not None:
        overrides["seeds"] = tuple(args.seeds)
    if args.step_cap is not None:  # the user's cap, on every maze
        overrides.update(step_cap=args.step_cap, four_rooms_step_cap=None)
    if getattr(args, "xis", None) is not None:
        overrides["xis"] = tuple(_distinct(args.xis, "--xis", "ξ"))
    if overrides:
        scale = replace(scale, name=f"{scale.name}-custom", **overrides)
    device = getattr(args, "device", None)
    if device is not None:
        _check_device(device)
    return replace(
        scale,
        preset=getattr(args, "preset", "default"),
        step_length=getattr(args, "step_length", None),
        device=device,
    )


def _check_device(device: str) -> None:
    """A torch device this machine has, or a one-line error naming the fix."""
    import torch

    try:
        kind = torch.device(device).type
    except (RuntimeError, TypeError):
        raise ValueError(f"--device {device!r} is not a torch device; use cpu or cuda") from None
    if kind == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"--device {device}: torch sees no CUDA GPU here (a CPU build of torch?); drop --device")


def _rooms_cap(scale: Any, module: Any) -> str:
    """ ", <N> on four rooms" when the scale caps four rooms otherwise and the experiment trains there."""
    cap = scale.other_four_rooms_cap(any(c.configs[0].maze == "four_rooms" for c in module.conditions(scale)))
    return f", {cap:,} on four rooms" if cap is not None else ""


def _print_experiment(number: int, result: Any) -> None:
    from hrl_teach.stats import judging_words

    print(f"\nExperiment {number}: {result.scale.tag} → {result.out_dir}")
    print(result.paper_table.to_string(index=False))
    for row in result.claims.itertuples(index=False):
        print(
            f"  {row.verdict.symbol} {row.claim} — {row.metric}: ours {row.ours}, "
            f"paper {row.paper or '—'}; p = {row.p_value:.3g} (paper {row.paper_p:.3g}); {row.reason}"
        )
        if judged := judging_words(row._asdict()):
            print(f"      {judged}")
    print(f"  (tables, claims and summary.png in {result.out_dir})", flush=True)


def _short(text: Any, width: int) -> str:
    text = "—" if text is None or text == "" or (isinstance(text, float) and text != text) else str(text)
    return text if len(text) <= width else text[: width - 1] + "…"


def _print_summary(results: list[tuple[int, Any]]) -> None:
    """One screen: every claim of every experiment run, the paper's numbers beside ours, the verdict."""
    from collections import Counter

    from hrl_teach.verdict import Verdict

    print("\nSummary (✓ agrees · ~ same direction, not significant · ? inconclusive · ! underpowered · ✗ differs)")
    print(f"  {'exp':<3} {'claim':<58} {'paper':>19} {'ours':>19}  verdict")
    counts: Counter = Counter()
    for number, result in results:
        for row in result.claims.itertuples(index=False):
            counts[row.verdict] += 1
            print(
                f"  {number:<3} {_short(row.claim, 58):<58} {_short(row.paper, 19):>19} {_short(row.ours, 19):>19}  "
                f"{row.verdict.symbol}"
            )
    total = sum(counts.values())
    said = ", ".join(f"{counts[v]} {v.symbol}" for v in Verdict if counts[v])
    conclusive = total - counts[Verdict.INCONCLUSIVE] - counts[Verdict.UNDERPOWERED]
    print(f"  {total} claims: {said}; {conclusive} of {total} conclusive (neither ? nor !)", flush=True)


def _cmd_experiment(args: argparse.Namespace) -> int:
    import matplotlib
    import pandas as pd

    matplotlib.use("Agg")

    from hrl_teach.experiments.base import ExperimentJob, default_results_dir, run_experiments
    from hrl_teach.experiments.engine import EngineSpec, using_engine
    from hrl_teach.experiments.paper import EXPERIMENTS, get_experiment
    from hrl_teach.paths import default_figures_dir

    numbers = sorted(EXPERIMENTS) if args.which == "all" else [int(args.which)]
    try:
        if args.xis is not None and 4 not in numbers:
            raise ValueError(f"--xis chooses experiment 4's ξ; experiment {args.which} has none (drop --xis)")
        scale = _scale_from_args(args)
        spec = EngineSpec(args.engine, args.workers, args.address)
    except (TypeError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.dry_run:
        _print_plan(numbers, scale, args.out, spec.n_workers)
        return 0
    import torch

    torch.set_num_threads(args.threads)
    jobs = []
    for number in numbers:
        module = get_experiment(number)
        folder = default_results_dir(module.NAME, scale, args.out)
        if args.fresh and folder.exists():
            shutil.rmtree(folder)
        print(
            f"Experiment {number}: {EXPERIMENTS[number][1]} ({scale.tag}: {len(scale.seeds)} seeds, "
            f"cap {scale.step_cap:,} steps{_rooms_cap(scale, module)}) → {folder}",
            flush=True,
        )
        jobs.append(ExperimentJob(module, scale, folder))
    if len(jobs) > 1:
        print(f"(the {len(jobs)} experiments train together, one pool of tasks over {spec.n_workers} workers)")
    by_module = {job.module.NAME: number for job, number in zip(jobs, numbers, strict=True)}
    done: list[tuple[int, Any]] = []

    def report(result: Any) -> None:
        number = by_module[result.name]
        if scale.tag == "paper" and not args.out:  # the paper's scale and preset: also the checkout's figures/
            default_figures_dir().mkdir(parents=True, exist_ok=True)
            shutil.copyfile(result.path, default_figures_dir() / f"{result.name}.png")
        _print_experiment(number, result)
        done.append((number, result))

    started = time.monotonic()
    with (
        pd.option_context("display.width", 160, "display.max_columns", 20, "display.float_format", _readable_number),
        using_engine(spec),
    ):
        try:
            run_experiments(jobs, progress=not args.quiet, on_result=report)
        except FileExistsError as exc:
            print(f"error: {exc} (or run the same command with --fresh)", file=sys.stderr)
            return 2
    if len(done) > 1:
        _print_summary(done)
    _print_time(time.monotonic() - started, [job.out_dir for job in jobs], spec.n_workers)
    return 0


def _ablation_plan(ablation: Any, rows: dict[str, Any], chosen: Sequence[str], out: Path, workers: int) -> Any:
    """The chosen rows' conditions as the engine would train them together over ``workers`` (read only): per row,
    :func:`~hrl_teach.experiments.engine.describe_condition_sets`'s rows (a condition another row trains is
    ``served_by`` it, with that one's state)."""
    from hrl_teach.experiments.ablations import ablation_jobs
    from hrl_teach.experiments.engine import describe_condition_sets

    sets = [job.condition_set() for job in ablation_jobs(ablation, rows, chosen, out)]
    return dict(zip(chosen, describe_condition_sets(sets, workers), strict=True))


def _ablation_row_state(states: Sequence[dict[str, Any]]) -> str:
    """An ablation row's training state from its conditions' (:func:`_ablation_plan`): new, finished, started (with
    how far its conditions are), or holding another run."""
    kinds = {row["state"] for row in states}
    if "another run" in kinds:
        return "holds another run: delete its folder to start it over"
    if kinds <= {"new"} or kinds <= {"finished"}:
        return kinds.pop() if kinds else "new"
    parts = []
    for row in states:
        done = row["state"]
        if done == "started":
            done = f"{row['trained'] / row['step_cap']:.0%} of its cap" if row["step_cap"] else "started"
        parts.append(f"{row['condition']} {done}")
    return "started: " + ", ".join(parts)


def _ablation_split(plan: dict[str, Sequence[dict[str, Any]]], workers: int) -> str:
    """One line: how many tasks the chosen rows leave to train over ``workers``, and which conditions are split."""
    own = [
        (row, c)
        for row, conditions in plan.items()
        for c in conditions
        if "served_by" not in c and c["state"] != "finished"
    ]
    split = [f"{row} {c['condition']} in {c['tasks']} tasks" for row, c in own if c["tasks"] > 1]
    where = f"{sum(c['tasks'] for _, c in own)} tasks to train on {workers} worker{'s' if workers > 1 else ''}"
    return f"{where}: " + ("; ".join(split) if split else "every condition one task")


def _cmd_ablation(args: argparse.Namespace) -> int:
    from dataclasses import replace

    import matplotlib
    import pandas as pd

    matplotlib.use("Agg")

    from hrl_teach.envs.mazes import resolve_maze
    from hrl_teach.experiments.ablations import (
        ABLATIONS,
        ablation_folder,
        ablation_rows,
        check_rows,
        get_ablation,
        row_words,
        run_ablation,
    )
    from hrl_teach.experiments.engine import EngineSpec, using_engine

    if args.name == "list":
        for ablation in ABLATIONS.values():
            print(f"{ablation.name:<22} experiment {ablation.experiment}: {ablation.question}")
            print(f"{'':<22} switches: {', '.join(ablation.groups)}")
        return 0
    try:
        ablation = get_ablation(args.name)
        if args.mazes:
            if ablation.experiment != 1:
                raise ValueError(
                    f"--mazes is for experiment 1's ablations; {ablation.name} runs experiment {ablation.experiment}"
                )
            for maze in args.mazes:  # an unknown name or a bad file: its one-line error, before anything runs
                resolve_maze(maze)
            ablation = replace(ablation, mazes=tuple(args.mazes))
        if args.xis is not None and ablation.experiment != 4:
            raise ValueError(
                f"--xis chooses experiment 4's ξ; ablation {ablation.name} runs experiment {ablation.experiment} "
                "(drop --xis)"
            )
        scale = _scale_from_args(args)
        if args.xis is not None:  # the ablation's own ξ would replace the scale's
            ablation = replace(ablation, xis=scale.xis)
        spec = EngineSpec(args.engine, args.workers, args.address)
        rows = ablation_rows(ablation, scale)
        chosen = args.rows or list(rows)
        check_rows(ablation, list(rows), chosen)
    except (TypeError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.dry_run:
        first = rows[chosen[0]] if chosen and chosen[0] in rows else next(iter(rows.values()))
        where = f"ξ {', '.join(f'{x:g}' for x in first.xis)}" if ablation.experiment == 4 else ""
        if ablation.experiment == 1:
            where = f"mazes {', '.join(first.mazes)}"
        print(f"  {len(first.seeds)} seeds, cap {first.step_cap:,} steps{'; ' + where if where else ''}")
        out = ablation_folder(ablation, scale, args.out)
        plan = _ablation_plan(ablation, rows, chosen, out, spec.n_workers)
        for row in rows:
            mark = "run" if row in chosen else "skip"
            state = f" [{_ablation_row_state(plan[row])}]" if row in chosen else ""
            print(f"  [{mark}] {row:<24} {row_words(row)}{state}")
        print(f"  {_ablation_split(plan, spec.n_workers)}")
        return 0
    import torch

    torch.set_num_threads(args.threads)
    out = ablation_folder(ablation, scale, args.out)
    print(f"Ablation {ablation.name} (experiment {ablation.experiment}): {ablation.question}")
    print(f"  rows: {', '.join(chosen)}; {len(scale.seeds)} seeds, cap {scale.step_cap:,} steps", flush=True)
    started = time.monotonic()
    with pd.option_context("display.width", 160), using_engine(spec):
        try:
            result = run_ablation(ablation, scale, out, rows=chosen, progress=not args.quiet)
        except FileExistsError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
    print()
    print(result.markdown())
    print(f"(ablation.csv and ablation.md in {result.out_dir})")
    _print_time(time.monotonic() - started, [out / row for row in chosen], spec.n_workers)
    return 0


def _print_plan(numbers: list[int], scale: Any, out: str | None, workers: int) -> None:
    """What ``experiment`` would train (``--dry-run``): each condition, its agents, state and tasks, the totals."""
    from hrl_teach.experiments.base import ExperimentJob, default_results_dir
    from hrl_teach.experiments.engine import describe_condition_sets
    from hrl_teach.experiments.paper import EXPERIMENTS, get_experiment

    modules = [get_experiment(n) for n in numbers]
    sets = [ExperimentJob(m, scale, default_results_dir(m.NAME, scale, out)).condition_set() for m in modules]
    names = {"option_critic": "Option-Critic", "ppo": "PPO"}
    to_train: dict[str, int] = {}
    conditions = agents = 0
    for number, (_, folder), rows in zip(numbers, sets, describe_condition_sets(sets, workers), strict=True):
        print(f"Experiment {number}: {EXPERIMENTS[number][1]} ({scale.tag}) → {folder}")
        for row in rows:
            if "served_by" in row:
                state = f"trained once, in {Path(row['served_by']).parent.name}/{Path(row['served_by']).name}"
            elif row["state"] == "another run":
                state = "holds another run (other settings): --fresh starts it over"
            elif row["state"] == "started":
                state = f"started ({row['trained'] / row['step_cap']:.0%} of the cap)" if row["step_cap"] else "started"
            else:
                state = row["state"]
            trains_here = "served_by" not in row and row["state"] != "finished"
            if trains_here and row["tasks"] > 1:
                state += f", in {row['tasks']} tasks"
            print(f"  {row['condition']:<34} {row['agents']:>3} {names[row['kind']]:<13} {state}")
            if trains_here:
                conditions, agents = conditions + 1, agents + row["agents"]
                steps = row["agents"] * (row["step_cap"] or 0) * (1 - min(1.0, row["trained"] / (row["step_cap"] or 1)))
                to_train[row["kind"]] = to_train.get(row["kind"], 0) + int(steps)
    if not conditions:
        print("Nothing to train: every condition is finished (the command reads them back).")
        return
    parts = ", ".join(f"{names[k]} {v / 1e6:.1f}M" for k, v in to_train.items())
    print(
        f"To train: {conditions} condition{'s' * (conditions != 1)}, {agents} agents, at most "
        f"{sum(to_train.values()) / 1e6:.1f}M agent-steps ({parts}); an agent stops early once it converges."
    )


def _print_time(wall: float, folders: list[Path], workers: int) -> None:
    """This command's wall time, and the training time its folders record over every run that trained them."""
    from hrl_teach.experiments.engine import training_seconds, untimed_tasks

    trained = sum(training_seconds(folder) for folder in folders)
    untimed = sum(untimed_tasks(folder) for folder in folders)
    unknown = f" (and {untimed} task{'s' * (untimed != 1)} trained before times were recorded)" if untimed else ""
    print(
        f"Wall time of this command: {wall / 60:.1f} min on {workers} worker{'s' * (workers != 1)}; the tasks' "
        f"training time over every run of these folders: {trained / 60:.1f} task-minutes{unknown}",
        flush=True,
    )


def _cmd_homework(args: argparse.Namespace) -> int:
    from hrl_teach.homework.__main__ import main as homework_main

    return int(homework_main(args.rest))


def build_parser() -> argparse.ArgumentParser:
    from hrl_teach import __version__

    parser = _Parser(prog="hrl-teach", description=_DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"hrl-teach {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    demo = sub.add_parser("demo", help="draw the mazes, drive the robot through each, measure the simulator")
    demo.add_argument("--figures", help="where to write PNGs (default: the checkout's figures/)")
    demo.add_argument("--steps", type=_positive_int, default=300, help="steps of each random rollout (default 300)")
    demo.add_argument("--seed", type=_seed, default=0, help="random seed (default 0)")
    demo.add_argument("--fast", action="store_true", help="shorter throughput measurement")
    demo.set_defaults(func=_cmd_demo)
    mazes = sub.add_parser("mazes", help="list the mazes")
    mazes.set_defaults(func=_cmd_mazes)
    check = sub.add_parser("check-maze", help="validate a maze JSON file")
    check.add_argument("path")
    check.set_defaults(func=_cmd_check_maze)
    render = sub.add_parser("render", help="draw one maze (a name or a .json file) to PNG")
    render.add_argument("maze")
    render.add_argument(
        "--out", help="output picture: .png (default maze_<name>.png), .svg, .pdf, ...; a folder: that file in it"
    )
    render.set_defaults(func=_cmd_render)
    figures = sub.add_parser("figures", help="reproduce the classic tabular figures (Sutton 1999, Bacon 2017)")
    figures.add_argument("--fast", action="store_true", help="small sizes (HRL_TEACH_FAST=1)")
    figures.add_argument("--outdir", help="where to write PNGs (default: the checkout's figures/)")
    figures.add_argument("--only", help=f"comma-separated subset of {','.join(_FIGURE_GROUPS)}")
    figures.set_defaults(func=_cmd_figures)
    train = sub.add_parser(
        "train",
        help="train deep agents (Option-Critic or PPO), batched over seeds; resumable",
        description="Train one agent per seed (× per ξ) in lockstep into a run folder. Interrupted, the same "
        "command resumes from the last checkpoint and ends where an uninterrupted run would.",
    )
    train.add_argument("agent", choices=_AGENTS)
    train.add_argument(
        "--maze", default="four_rooms", help="a maze name (hrl-teach mazes) or a .json maze file (default four_rooms)"
    )
    train.add_argument("--seeds", type=_seed, nargs="+", default=[0], help="one agent per seed (default 0)")
    train.add_argument("--xi", type=_xi, nargs="+", help="Option-Critic termination regulariser(s) ξ ≥ 0")
    train.add_argument("--termination", choices=("learned", "every_step", "handset"), help="Option-Critic mode")
    train.add_argument("--size", default="V4", choices=("V1", "V2", "V3", "V4"), help="PPO network (default V4)")
    train.add_argument("--step-cap", type=_positive_int, help="stop each agent after this many steps (default 500,000)")
    train.add_argument("--max-steps", type=_positive_int, help="stop this call after this many steps (resume later)")
    train.add_argument("--checkpoint-every", type=_positive_int, default=50_000, help="steps between checkpoints")
    train.add_argument(
        "--out", help="run folder (default RESULTS/<agent>-<maze>, RESULTS: $HRL_TEACH_RESULTS, else results/)"
    )
    train.add_argument("--fresh", action="store_true", help="start over: delete the folder's run files first")
    train.add_argument("--threads", type=_threads, default=1, help="torch threads (default 1: fastest for these nets)")
    train.set_defaults(func=_cmd_train)
    experiment = sub.add_parser(
        "experiment",
        help="reproduce the paper's experiments 1–4 with their statistics (resumable)",
        description="Train every condition of an experiment of Johnson & Weitzenfeld (5 seeds, 500,000-step cap; "
        "--fast: minutes), then print the paper's table beside ours and each claim's test. Results go to "
        "OUT/<experiment>-<scale>/; run the same command again to resume an interrupted run.",
    )
    experiment.add_argument("which", choices=["1", "2", "3", "4", "all"], help="experiment number, or all")
    experiment.add_argument("--fast", action="store_true", help="the fast scale (also HRL_TEACH_FAST=1)")
    experiment.add_argument("--seeds", type=int, nargs="+", help="override the scale's seeds")
    experiment.add_argument(
        "--runs", type=_positive_int, help="seeds 0 … N−1 per condition (the paper ran 20 for experiment 2; default 5)"
    )
    experiment.add_argument("--step-cap", type=_positive_int, help="override the scale's step cap")
    experiment.add_argument("--xis", type=_xi, nargs="+", help="experiment 4: only these ξ (default 0.00 … 0.10)")
    experiment.add_argument(
        "--preset",
        default="default",
        help="default (the paper's text) or fairis (what the authors' code did: docs/paper_setup.md §10); "
        "results go to <experiment>-<scale>-fairis/",
    )
    experiment.add_argument(
        "--step-length", type=float, help="metres of one robot move for every agent (default: the preset's, 0.5/0.42)"
    )
    experiment.add_argument(
        "--device",
        help="torch device of the PPO agents, e.g. cuda (default: the CPU; Option-Critic always runs there); "
        "results go to <...>-cuda/",
    )
    experiment.add_argument("--out", help="results root (default: the checkout's results/)")
    experiment.add_argument("--fresh", action="store_true", help="start over: delete the experiment's folder first")
    experiment.add_argument(
        "--dry-run", action="store_true", help="list the conditions, which are shared or finished; train nothing"
    )
    experiment.add_argument("--quiet", action="store_true", help="no progress bars")
    experiment.add_argument("--threads", type=_positive_int, default=1, help="torch threads (default 1)")
    experiment.add_argument(
        "--workers", type=_positive_int, help="tasks trained at once, one process each (default: every core)"
    )
    experiment.add_argument(
        "--engine",
        choices=("local", "dask"),
        default="local",
        help="local: a process pool on this machine (default); dask: a Dask cluster (--address, else a local one)",
    )
    experiment.add_argument("--address", help="the Dask scheduler to use, e.g. tcp://host:8786 (with --engine dask)")
    experiment.set_defaults(func=_cmd_experiment)
    ablation = sub.add_parser(
        "ablation",
        help="which of the authors' differences moves a claim we disagree on (hrl-teach ablation list)",
        description="Run one experiment once per row: today's defaults, each relevant switch of the authors' code "
        "alone (docs/paper_setup.md §10), and all of them (preset fairis); print each claim per row. "
        "Resumable like experiment; results in OUT/ablations/<name>-<scale>/.",
    )
    ablation.add_argument("name", help="the ablation (list: show them)")
    ablation.add_argument("--mazes", nargs="+", help="experiment 1's ablations: only these mazes")
    ablation.add_argument("--rows", nargs="+", help="only these rows (default: all; --dry-run lists them)")
    ablation.add_argument("--dry-run", action="store_true", help="list the rows and what each switches, train nothing")
    ablation.add_argument("--fast", action="store_true", help="the fast scale (also HRL_TEACH_FAST=1)")
    ablation.add_argument("--seeds", type=int, nargs="+", help="override the scale's seeds")
    ablation.add_argument("--runs", type=_positive_int, help="seeds 0 … N−1 per condition")
    ablation.add_argument("--step-cap", type=_positive_int, help="override the scale's step cap")
    ablation.add_argument("--xis", type=_xi, nargs="+", help="experiment 4's ablation: only these ξ")
    ablation.add_argument(
        "--device",
        help="torch device of the PPO agents, e.g. cuda (default: the CPU; Option-Critic always runs there); "
        "results go to <...>-cuda/",
    )
    ablation.add_argument("--out", help="results root (default: the checkout's results/)")
    ablation.add_argument("--quiet", action="store_true", help="no progress bars")
    ablation.add_argument("--threads", type=_positive_int, default=1, help="torch threads (default 1)")
    ablation.add_argument("--workers", type=_positive_int, help="tasks trained at once (default: every core)")
    ablation.add_argument("--engine", choices=("local", "dask"), default="local", help="as for experiment")
    ablation.add_argument("--address", help="the Dask scheduler to use (with --engine dask)")
    ablation.set_defaults(func=_cmd_ablation)
    homework = sub.add_parser(
        "homework",
        help="check or grade exercises (python -m hrl_teach.homework)",
        description="Check or grade exercises: 'hrl-teach homework list', 'hrl-teach homework check --help', "
        "'hrl-teach homework grade --help'.",
    )
    homework.add_argument("rest", nargs=argparse.REMAINDER, help="arguments of python -m hrl_teach.homework")
    homework.set_defaults(func=_cmd_homework)
    from hrl_teach.course.cli import add_course_parser

    add_course_parser(sub)  # hrl-teach course release|build|check (hrl_teach/course/cli.py)
    return parser


def _path_problem(exc: OSError) -> str:
    """One line for an OSError about a path: what the system said, and what to do about it."""
    import errno

    fixes = {
        errno.ENOENT: "check the path (a folder on the way may be missing)",
        errno.EEXIST: "a file is where a folder is needed; give another path",
        errno.ENOTDIR: "a file is where a folder is needed; give another path",
        errno.EISDIR: "a folder is where a file is needed; give a file's path",
        errno.EACCES: "choose a path you may write to, or fix its permissions",
        errno.EPERM: "choose a path you may write to, or fix its permissions",
        errno.EROFS: "the disk is read-only; choose a path on another disk",
        errno.ENOSPC: "the disk is full; free some space or choose another disk",
    }
    fix = fixes.get(exc.errno, "check the path and its permissions")
    return f"cannot use {str(exc.filename)!r} ({exc.strerror or exc}); {fix}"


def _fail(message: str) -> int:
    """Print ``hrl-teach: error: <message>`` (one line) and return the exit status 2."""
    print(f"hrl-teach: error: {' '.join(str(message).split())}", file=sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    """Run one command; bad input (any :class:`UserError`, or a path the system refuses) is one line and exit 2."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except UserError as exc:
        return _fail(str(exc))
    except KeyboardInterrupt:
        from hrl_teach.experiments.engine import ignore_interrupts

        ignore_interrupts()  # the process is ending: a second Ctrl-C must not print a traceback over the message
        print("\nhrl-teach: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away (``hrl-teach ... | head``): stop quietly, as Unix tools do
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:
        if exc.filename is None:  # not about a path: a bug, keep its traceback
            raise
        return _fail(_path_problem(exc))


if __name__ == "__main__":
    raise SystemExit(main())
