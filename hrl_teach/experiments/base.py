"""What the four experiments of Johnson & Weitzenfeld share: conditions, sizes, a resumable sweep.

An experiment is a handful of **conditions** (PPO vs Option-Critic on one maze; learned
terminations vs critic-created sub-goals; one value of ξ, ...), each trained for several
seeds. A :class:`Condition` is one batch of agents that can train in lockstep (same agent
kind and same batch-wide settings); its results land in their own run folder::

    out_dir/
      <condition>/      one train_resumable folder per condition (job.json, checkpoint.pt,
                        episodes.csv, agents.csv, maps.npz, ...)
      agents.csv        every agent of every condition, with the condition's labels
      claims.csv        the statistical tests, ours beside the paper's, each with its verdict
      summary.png       the experiment's figure (drawn by its module's ``figure``)

:func:`run_conditions` trains the conditions one after the other. Interrupted (Ctrl-C, a
closed laptop), the same call starts again where it stopped: finished conditions are read
back from their folders, the unfinished one resumes from its checkpoint.

Sizes come from :class:`Scale`: ``Scale.paper()`` (5 seeds, the paper's 500,000-step cap)
or ``Scale.fast()`` (a few seeds, a small cap: minutes on a laptop, statistics mostly
"inconclusive" and said so); :func:`default_scale` picks by ``HRL_TEACH_FAST``.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import pandas as pd
from matplotlib.figure import Figure

from hrl_teach.budget import fast_mode, smoke_mode
from hrl_teach.envs.mazes import RobotGeometry
from hrl_teach.errors import UserError
from hrl_teach.experiments.presets import apply_switches, check_preset, check_switches, preset_config
from hrl_teach.experiments.result import Reproduction
from hrl_teach.figures import save_figure
from hrl_teach.paths import results_root

__all__ = [
    "Condition",
    "ExperimentJob",
    "Reproduction",
    "Scale",
    "default_results_dir",
    "default_scale",
    "results_root",
    "run_conditions",
    "run_experiment",
    "run_experiments",
]


@dataclass(frozen=True)
class Scale:
    """How big an experiment is run: seeds per condition, each agent's step cap, and extras."""

    seeds: tuple[int, ...] = (0, 1, 2, 3, 4)
    """One agent per seed in every condition (the paper: 5; experiment 2 averaged 20, see :meth:`with_runs`)."""
    step_cap: int = 500_000
    """Each agent stops here if the authors' rule has not stopped it before (the paper: 500,000)."""
    four_rooms_step_cap: int | None = None
    """The cap of the agents on four rooms where it differs from :attr:`step_cap` (None: the same). The fast
    scale's experiment 3 runs there, where Option-Critic needs 97,000–188,000 steps (seeds 0–2), not 60,000."""
    mazes: tuple[str, ...] = ("one_room_small_obstacles", "one_room_large_obstacle", "four_rooms")
    """Mazes of experiment 1 (the others run on four rooms, as in the paper)."""
    xis: tuple[float, ...] = tuple(round(0.01 * i, 2) for i in range(11))
    """Termination regularisers of experiment 4 (the paper: 0.00, 0.01, …, 0.10)."""
    maze: str | None = None
    """The maze of experiments 2 and 4; None: four rooms, as in the paper. (Experiment 3 always runs on four rooms:
    its hand-set sub-goals are drawn for that maze.) The fast scale uses the large obstacle, where Option-Critic
    converges in about 25,000 steps instead of about 130,000, and says so in every claim."""
    model_sizes: bool = True
    """Experiment 1 also trains PPO's four network sizes on four rooms (the paper's model-size table)."""
    name: str = "paper"
    preset: str = "default"
    """``default`` (the paper's text) or ``fairis`` (the authors' code, docs/paper_setup.md §10), applied to every
    agent of every condition by :meth:`configure` (:mod:`hrl_teach.experiments.presets`)."""
    step_length: float | None = None
    """Metres of one robot move for every agent; None: the preset's (default 0.5, ``fairis`` 0.42)."""
    switches: tuple[tuple[str, Any], ...] = ()
    """Config fields set on every agent after the preset, as ``(target.field, value)`` pairs: target ``oc``
    (Option-Critic), ``ppo`` or ``*`` (both), e.g. ``("ppo.reward", "fairis_ppo")`` (:func:`~hrl_teach.experiments.
    presets.apply_switches`). An ablation's row (:mod:`hrl_teach.experiments.ablations`)."""
    variant: str | None = None
    """The name of :attr:`switches` in :attr:`tag` (required when there are switches)."""
    device: str | None = None
    """Torch device of every PPO agent (``"cuda"``, ``"cuda:1"``; None: the configs' own, the CPU). Option-Critic
    stays on the CPU (a numba kernel). A GPU rounds otherwise than a CPU, so its runs get their own folders
    (:attr:`tag`)."""

    def __post_init__(self) -> None:
        seeds = tuple(self.seeds)
        if not seeds or any(isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in seeds):
            raise ValueError(f"seeds must be one or more integers ≥ 0, got {self.seeds!r}")
        if len(set(seeds)) != len(seeds):
            raise ValueError(f"seeds must differ (one agent per seed), got {seeds!r}")
        if isinstance(self.step_cap, bool) or not isinstance(self.step_cap, int) or self.step_cap < 1:
            raise ValueError(f"step_cap must be a positive integer, got {self.step_cap!r}")
        if self.device is not None and (not isinstance(self.device, str) or not self.device.strip()):
            raise UserError(f"device must be a torch device such as 'cpu' or 'cuda', got {self.device!r}")
        rooms_cap = self.four_rooms_step_cap
        if rooms_cap is not None and (isinstance(rooms_cap, bool) or not isinstance(rooms_cap, int) or rooms_cap < 1):
            raise ValueError(f"four_rooms_step_cap must be a positive integer or None, got {rooms_cap!r}")
        if not self.xis or any(not (isinstance(x, (int, float)) and x >= 0) for x in self.xis):
            raise ValueError(f"xis must be one or more numbers ≥ 0, got {self.xis!r}")
        check_preset(self.preset)
        if self.maze is not None:
            from hrl_teach.envs.mazes import resolve_maze

            resolve_maze(self.maze)  # an unknown maze is a one-line error naming the known ones
        if self.step_length is not None:
            RobotGeometry(step_length=self.step_length)  # a bad length is a one-line UserError
            object.__setattr__(self, "step_length", float(self.step_length))
        object.__setattr__(self, "switches", check_switches(self.switches))
        if self.switches and not self.variant:
            raise UserError("a scale with switches needs a variant name (it names the results folder)")
        bad_name = not isinstance(self.variant, str) or not self.variant.strip() or "/" in self.variant
        if self.variant is not None and bad_name:
            raise UserError(f"variant must be a short name without '/', got {self.variant!r}")
        object.__setattr__(self, "seeds", seeds)
        object.__setattr__(self, "mazes", tuple(self.mazes))
        object.__setattr__(self, "xis", tuple(float(x) for x in self.xis))

    @property
    def tag(self) -> str:
        """The scale's name, then the preset and step length unless they are the defaults: ``paper-fairis-step0.42``.

        It names the results folders (:func:`default_results_dir`), so two presets never share one.
        """
        parts = [self.name]
        if self.preset != "default":
            parts.append(self.preset)
        if self.step_length is not None:
            parts.append(f"step{self.step_length:g}")
        if self.variant:
            parts.append(self.variant)
        if self.device is not None and self.device != "cpu":
            parts.append(self.device.replace(":", ""))
        return "-".join(parts)

    def cap_for(self, maze: str) -> int:
        """The step cap of an agent on ``maze``: :attr:`four_rooms_step_cap` on four rooms if set, else the cap."""
        if maze == "four_rooms" and self.four_rooms_step_cap is not None:
            return self.four_rooms_step_cap
        return self.step_cap

    def other_four_rooms_cap(self, trains_on_four_rooms: bool) -> int | None:
        """The four-rooms cap where agents train there and it differs from :attr:`step_cap`; else None (for text)."""
        cap = self.cap_for("four_rooms")
        return cap if trains_on_four_rooms and cap != self.step_cap else None

    def configure(self, conditions: Sequence[Condition]) -> list[Condition]:
        """``conditions`` with every agent's config under this scale's preset, step length and device (idempotent)."""

        def configured(cfg: Any) -> Any:
            cfg = preset_config(cfg, self.preset, step_length=self.step_length, step_cap=self.cap_for(cfg.maze))
            cfg = apply_switches(cfg, self.switches)
            if self.device is not None and "device" in {f.name for f in fields(cfg)}:  # PPO's; OC has none
                cfg = replace(cfg, device=self.device)
            return cfg

        return [replace(c, configs=tuple(configured(cfg) for cfg in c.configs)) for c in conditions]

    def with_runs(self, runs: int) -> Scale:
        """This scale with seeds 0 … ``runs`` − 1 in every condition, named ``<name>-<runs>runs``.

        The paper ran 5 seeds per condition, except experiment 2, which averaged 20 runs
        (docs/paper_setup.md §10): ``Scale.paper().with_runs(20)``, or ``hrl-teach experiment 2 --runs 20``.
        """
        if isinstance(runs, bool) or not isinstance(runs, int) or runs < 1:
            raise UserError(f"runs must be a positive whole number of seeds per condition, got {runs!r}")
        return replace(self, seeds=tuple(range(runs)), name=f"{self.name}-{runs}runs")

    @classmethod
    def paper(cls) -> Scale:
        """The paper's sizes: 5 seeds, 500,000 steps, every maze, all eleven ξ, the model-size table."""
        return cls()

    @classmethod
    def fast(cls) -> Scale:
        """Minutes on two cores, and verdicts: 3 seeds, a 60,000-step cap; experiment 1 on the small obstacles,
        experiments 2 and 4 on the large obstacle (converged well inside the cap), three values of ξ; experiment 3
        (four rooms) capped at 200,000, where its model-set agents converge (97,190–187,692 steps). (Experiments 2
        and 4 on four rooms at that cap: the same verdicts for 2, three "underpowered" ANOVAs for 4; README.)"""
        return cls(
            seeds=(0, 1, 2),
            step_cap=60_000,
            four_rooms_step_cap=200_000,
            mazes=("one_room_small_obstacles",),
            maze="one_room_large_obstacle",
            xis=(0.0, 0.05, 0.1),
            model_sizes=False,
            name="fast",
        )

    @classmethod
    def smoke(cls) -> Scale:
        """Seconds: 2 seeds, a 3,000-step cap (nothing converges, every claim inconclusive): how the tests run
        the chapters (``HRL_TEACH_FAST=smoke``)."""
        return cls(
            seeds=(0, 1),
            step_cap=3_000,
            mazes=("one_room_small_obstacles",),
            maze="one_room_large_obstacle",
            xis=(0.0, 0.1),
            model_sizes=False,
            name="smoke",
        )


def default_scale() -> Scale:
    """``Scale.fast()`` when ``HRL_TEACH_FAST=1`` (class, the main job), ``Scale.smoke()`` when it is ``smoke``
    (the tests), else ``Scale.paper()``."""
    if smoke_mode():
        return Scale.smoke()
    return Scale.fast() if fast_mode() else Scale.paper()


def default_results_dir(experiment: str, scale: Scale, root: str | Path | None = None) -> Path:
    """``<root>/<experiment>-<scale tag>`` (:attr:`Scale.tag`); ``root`` defaults to :func:`results_root`."""
    return (results_root() if root is None else Path(root)) / f"{experiment}-{scale.tag}"


@dataclass(frozen=True)
class Condition:
    """One batch of agents trained in lockstep, and the labels its rows carry in the tables."""

    name: str
    """Folder name and row label, e.g. ``ppo-four_rooms`` or ``hand_set-four_rooms``."""
    configs: tuple[Any, ...]
    """All :class:`~hrl_teach.deep.OptionCriticConfig` or all :class:`~hrl_teach.deep.PPOConfig`."""
    labels: dict[str, Any] = field(default_factory=dict)
    """Columns added to every row of this condition (``algorithm="PPO"``, ``variant=...``, ``maze=...``)."""

    def __post_init__(self) -> None:
        if not self.name or "/" in self.name or self.name.startswith("."):
            raise ValueError(f"a condition's name is a folder name; got {self.name!r}")
        if not self.configs:
            raise ValueError(f"condition {self.name!r} has no agents")
        object.__setattr__(self, "configs", tuple(self.configs))


def _labelled(frame: pd.DataFrame, condition: Condition) -> pd.DataFrame:
    labels = {"condition": condition.name, **condition.labels}
    frame = frame.copy()
    for i, (key, value) in enumerate(labels.items()):
        if key in frame.columns:
            frame = frame.drop(columns=key)
        frame.insert(i, key, value)
    return frame


def _with_agent_settings(episodes: pd.DataFrame, agents: pd.DataFrame) -> pd.DataFrame:
    """Episodes with a ``steps`` column for either agent (PPO records ``total_steps``) and each agent's seed and ξ."""
    episodes = episodes.copy()
    if "steps" not in episodes.columns and "total_steps" in episodes.columns:
        episodes["steps"] = episodes["total_steps"]
    settings = [c for c in ("seed", "xi") if c in agents.columns and c not in episodes.columns]
    if settings:
        episodes = episodes.merge(agents[["agent", *settings]], on="agent", how="left", validate="many_to_one")
    return episodes


def run_conditions(
    conditions: Sequence[Condition],
    out_dir: str | Path,
    *,
    progress: bool = True,
    checkpoint_every: int | None = None,
    engine: Any = None,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Train every condition into ``out_dir/<name>`` (resuming any that were interrupted) on ``engine``.

    The conditions run as tasks of :mod:`hrl_teach.experiments.engine` (default: every core of this
    machine, or what :func:`~hrl_teach.experiments.engine.using_engine` set: a Dask cluster);
    ``checkpoint_every`` ``None`` checkpoints every 2 % of the step cap. Returns ``(agents, episodes)``:
    every condition's rows, each labelled with its condition, the same whatever the engine.
    """
    from hrl_teach.experiments.engine import train_conditions

    trained = train_conditions(conditions, out_dir, progress=progress, checkpoint_every=checkpoint_every, engine=engine)
    return _frames(conditions, trained)


def _frames(conditions: Sequence[Condition], trained: Sequence[Any]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The conditions' trained results as one ``(agents, episodes)`` pair, each row labelled with its condition."""
    agents = [_labelled(run.agents, c) for c, run in zip(conditions, trained, strict=True)]
    episodes = [
        _labelled(_with_agent_settings(run.episodes, run.agents), c) for c, run in zip(conditions, trained, strict=True)
    ]
    return pd.concat(agents, ignore_index=True), pd.concat(episodes, ignore_index=True)


def judged_with_caps(row: dict[str, Any], agents: pd.DataFrame, by: str) -> dict[str, Any]:
    """A convergence-time test's row on ``agents`` grouped by column ``by``, judged again where agents stopped at the
    step cap (:func:`hrl_teach.stats.with_capped_runs`): a capped time is only a lower bound, so with some capped
    the verdict rests on a log-rank test, and with all of them it is inconclusive."""
    from hrl_teach.stats import with_capped_runs

    return with_capped_runs(
        row,
        agents["convergence_steps"].to_numpy(dtype=float),
        agents["converged"].astype(bool).to_numpy(),
        agents[by].to_numpy(dtype=object),
    )


def write_claims(claims: pd.DataFrame, path: Path) -> None:
    """A claims table as ``claims.csv`` (each verdict by its label)."""
    claims.assign(verdict=[v.label for v in claims["verdict"]]).to_csv(path, index=False)


def write_tables(result: Reproduction) -> None:
    """``agents.csv``, ``claims.csv``, ``paper_table.csv`` and ``scale.json`` into the experiment's folder."""
    result.agents.to_csv(result.out_dir / "agents.csv", index=False)
    write_claims(result.claims, result.out_dir / "claims.csv")
    result.paper_table.to_csv(result.out_dir / "paper_table.csv", index=False)
    scale = {k: list(v) if isinstance(v, tuple) else v for k, v in result.scale.__dict__.items()}
    (result.out_dir / "scale.json").write_text(json.dumps(scale, indent=1), encoding="utf-8")


# --- two Option-Critic variants on one maze (experiments 2 and 3) ---------------------------------


def variant_conditions(scale: Scale, maze: str, variants: dict[str, dict[str, Any]]) -> list[Condition]:
    """One Option-Critic condition per variant (preset ``paper`` with the variant's overrides), labelled ``variant``."""
    from hrl_teach.deep import preset

    return [
        Condition(
            f"{variant}-{maze}",
            [preset("paper", maze=maze, seed=s, step_cap=scale.cap_for(maze), **overrides) for s in scale.seeds],
            {"variant": variant, "maze": maze},
        )
        for variant, overrides in variants.items()
    ]


def on_maze(text: str, agents: pd.DataFrame, paper_maze: str = "four_rooms") -> str:
    """``text``, prefixed with the maze the agents ran on when it is not the paper's (``Scale.maze``)."""
    mazes = sorted(set(agents["maze"])) if "maze" in agents.columns else []
    return text if mazes in ([], [paper_maze]) else f"on {', '.join(mazes)}: {text}"


def variant_claims(
    agents: pd.DataFrame,
    paper: pd.DataFrame,
    paper_p: dict[str, float],
    claim_texts: dict[str, str],
    labels: tuple[str, str],
) -> pd.DataFrame:
    """t-tests of the first variant against the second on convergence time and shortest path.

    ``paper`` is indexed by variant with columns ``convergence`` and ``path``; ``paper_p`` and
    ``claim_texts`` are keyed by ``convergence`` and ``path``.
    """
    from hrl_teach.stats import claims_table, t_test

    first, second = paper.index[:2]
    a, b = agents[agents.variant == first], agents[agents.variant == second]
    rows = [
        t_test(
            a[column],
            b[column],
            claim=on_maze(claim_texts[key], agents),
            metric=metric,
            labels=labels,
            paper_means=(paper.loc[first, key], paper.loc[second, key]),
            paper_p=paper_p[key],
        )
        for column, key, metric in (
            ("convergence_steps", "convergence", "convergence time (steps)"),
            ("best_length", "path", "shortest path (steps)"),
        )
    ]
    rows[0] = judged_with_caps(rows[0], pd.concat([a, b]), "variant")
    return claims_table(rows)


def variant_table(agents: pd.DataFrame, paper: pd.DataFrame) -> pd.DataFrame:
    """Per variant: seeds, converged, mean convergence time, shortest path and option length, beside the paper's."""
    return pd.DataFrame(
        [
            {
                "variant": variant,
                "seeds": len(mine),
                "converged": int(mine["converged"].sum()),
                "convergence (ours)": float(mine["convergence_steps"].mean()),
                "convergence (paper)": paper.loc[variant, "convergence"],
                "shortest path (ours)": float(mine["best_length"].mean()),
                "shortest path (paper)": paper.loc[variant, "path"],
                "option length (ours)": float(mine["mean_option_length"].mean()),
            }
            for variant, mine in agents.groupby("variant", sort=False)
        ]
    )


def run_experiment(
    name: str,
    conditions: Sequence[Condition],
    claims: Callable[[pd.DataFrame], pd.DataFrame],
    paper_table: Callable[[pd.DataFrame], pd.DataFrame],
    figure: Callable[[Reproduction], Figure],
    scale: Scale,
    out_dir: str | Path | None,
    progress: bool,
) -> Reproduction:
    """Train the conditions (under the scale's preset) into the experiment's folder (resuming), test its claims,
    write its tables and figure."""
    out_dir = Path(out_dir) if out_dir is not None else default_results_dir(name, scale)
    agents, episodes = run_conditions(scale.configure(conditions), out_dir, progress=progress)
    return _reproduction(name, agents, episodes, claims, paper_table, figure, scale, out_dir)


def _reproduction(
    name: str,
    agents: pd.DataFrame,
    episodes: pd.DataFrame,
    claims: Callable[[pd.DataFrame], pd.DataFrame],
    paper_table: Callable[[pd.DataFrame], pd.DataFrame],
    figure: Callable[[Reproduction], Figure],
    scale: Scale,
    out_dir: Path,
) -> Reproduction:
    data = {"agents": agents, "episodes": episodes, "paper_table": paper_table(agents)}
    result = Reproduction(name, claims(agents), data, scale=scale, out_dir=out_dir)
    write_tables(result)
    result.path = save_figure(figure(result), out_dir, "summary.png")
    return result


@dataclass(frozen=True)
class ExperimentJob:
    """One experiment (its module: ``NAME``, ``conditions``, ``claims``, ``paper_table``, ``figure``) at a scale."""

    module: Any
    scale: Scale
    out_dir: Path | None = None
    """None: :func:`default_results_dir` of the module's name and the scale."""

    @property
    def folder(self) -> Path:
        return Path(self.out_dir) if self.out_dir is not None else default_results_dir(self.module.NAME, self.scale)

    def condition_set(self) -> tuple[list[Any], Path]:
        """The experiment's conditions at its scale, and its folder: what the engine trains (and describes)."""
        return self.scale.configure(self.module.conditions(self.scale)), self.folder


def run_experiments(
    jobs: Sequence[ExperimentJob], *, progress: bool = True, on_result: Callable[[Reproduction], None] | None = None
) -> list[Reproduction]:
    """Several experiments trained as one pool of tasks (every core busy to the end), then each one's tables.

    The same results, byte for byte, as running them one by one (:func:`run_experiment`); a condition two
    experiments share is trained once (:func:`~hrl_teach.experiments.engine.train_condition_sets`).
    ``on_result`` is called with each experiment's :class:`Reproduction` as soon as its tables are written.
    """
    from hrl_teach.experiments.engine import train_condition_sets

    sets = [job.condition_set() for job in jobs]
    trained = train_condition_sets(sets, progress=progress)
    results = []
    for job, (conditions, folder), runs in zip(jobs, sets, trained, strict=True):
        agents, episodes = _frames(conditions, runs)
        m = job.module
        result = _reproduction(m.NAME, agents, episodes, m.claims, m.paper_table, m.figure, job.scale, folder)
        if on_result is not None:
            on_result(result)
        results.append(result)
    return results
