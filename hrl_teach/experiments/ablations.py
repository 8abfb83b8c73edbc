"""Ablations: which of the authors' differences moves a claim where we disagree with the paper.

docs/paper_setup.md §10 lists what the authors' code did differently from the paper's text. Each
difference is a field of an agent's config, and :data:`GROUPS` gathers them into named
**switch groups** (the robot's step, Option-Critic's counting, PPO's environment, ...), whose
values are those of the ``fairis`` preset (:func:`~hrl_teach.experiments.presets.preset_switches`):
together the groups are exactly that preset. An :class:`Ablation` answers one disagreement: it
runs one experiment (restricted to the mazes or ξ the disagreement concerns) once per **row**:

* ``default``: today's settings (the paper's text);
* one row per relevant group, that group alone;
* ``fairis``: all of them (the authors' setup), and, where the authors' PPO update is in play (about 8× our
  arithmetic per step, 37× as the authors wrote it: ``benchmarks/README_ppo.md``), ``fairis-but-ppo_update``
  beside it;

and tabulates, per row, each claim's numbers, p-value and verdict. All rows train as one pool of
tasks (:func:`~hrl_teach.experiments.base.run_experiments`); conditions that are the same in two
rows (Option-Critic under a PPO-only switch) are trained once. ``hrl-teach ablation NAME``.
"""

from __future__ import annotations

import contextlib
import datetime
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import pandas as pd

from hrl_teach.errors import UserError
from hrl_teach.experiments.base import ExperimentJob, Scale, run_experiments
from hrl_teach.experiments.engine import SAME_AS_FILE
from hrl_teach.experiments.presets import FAIRIS_PPO_CAP_FACTOR, SWITCH_TARGETS, preset_switches
from hrl_teach.paths import results_root

__all__ = [
    "ABLATIONS",
    "GROUPS",
    "GROUP_WORDS",
    "Ablation",
    "AblationResult",
    "MeasuredAblation",
    "ablation_folder",
    "ablation_jobs",
    "ablation_rows",
    "get_ablation",
    "join_ablations",
    "read_ablation",
    "retabulate",
    "row_words",
    "run_ablation",
]

#: Switch group → (target, the ``fairis`` fields it sets). Target ``oc``, ``ppo`` or ``*`` (both agents).
GROUPS: dict[str, tuple[str, tuple[str, ...]]] = {
    "step_length": ("*", ("step_length",)),
    "oc_counting": ("oc", ("stop_counting", "path_counting")),
    "oc_option_length": ("oc", ("option_length_measure",)),
    "oc_rewards": ("oc", ("reward", "max_episode_steps")),
    "oc_handset_cap": ("oc", ("handset_step_cap",)),
    "oc_handset_choice": ("oc", ("handset_option_choice",)),
    "oc_one_room_decay": ("oc", ("one_room_epsilon_decay",)),
    "ppo_env": ("ppo", ("reward", "max_episode_steps")),
    "ppo_epsilon": (
        "ppo",
        ("epsilon_thresholds", "epsilon_window", "epsilon_statistic", "epsilon_min_episodes", "epsilon_restart"),
    ),
    "ppo_update": (
        "ppo",
        (
            "n_steps",
            "memory",
            "gae",
            "normalize_advantage",
            "max_grad_norm",
            "init",
            "adam_eps",
            "random_action_logp",
        ),
    ),
    "ppo_cap": ("ppo", ()),  # the step cap: FAIRIS_PPO_CAP_FACTOR × the scale's
}
"""What each group means, in words, is :data:`GROUP_WORDS`."""

GROUP_WORDS: dict[str, str] = {
    "step_length": "robot step 0.42 m (Webots drove 0.40–0.45 m; ours 0.5)",
    "oc_counting": "OC stopping rule and path counted in points (steps + 1)",
    "oc_option_length": "option length as logged (a leading 0 in each episode's list)",
    "oc_rewards": "OC rewards of the code (no goal reward, timeout terminal, 1,001-step horizon)",
    "oc_handset_cap": "hand-set runs stopped at 350,000 steps",
    "oc_handset_choice": "hand-set options chosen ε-greedily (not by room)",
    "oc_one_room_decay": "OC ε decay 100,000 on the one-room mazes",
    "ppo_env": "PPO's own environment (−1 / −2 / +100, 2,500-step horizon, timeout as done)",
    "ppo_epsilon": "PPO's ε rule of the code (thresholds 1,500 / 750 / 150 on the longest of the last episodes)",
    "ppo_update": "PPO's update of the code (every 5 steps on 20-step windows, leaky GAE, no normalisation or "
    "clipping, torch init, Adam ε 1e-8, log(1/8) for random actions)",
    "ppo_cap": f"PPO's cap {FAIRIS_PPO_CAP_FACTOR}× Option-Critic's (1,000,000 at the paper's scale)",
}

EXPENSIVE = ("ppo_update",)
"""Groups whose cost per step is far above the defaults' (``ppo_update``: about 8× the matrix arithmetic)."""


def group_switches(group: str, scale: Scale) -> tuple[tuple[str, Any], ...]:
    """The ``(target.field, value)`` switches of ``group`` at ``scale`` (values: the ``fairis`` preset's)."""
    if group not in GROUPS:
        raise UserError(f"unknown switch group {group!r}; choose from {', '.join(GROUPS)}")
    target, names = GROUPS[group]
    if group == "ppo_cap":
        return (("ppo.step_cap", FAIRIS_PPO_CAP_FACTOR * scale.step_cap),)
    values = {}
    for kind in SWITCH_TARGETS[target]:
        fairis = preset_switches(kind)
        for name in names:
            values[name] = fairis[name]
    return tuple((f"{target}.{name}", value) for name, value in values.items())


@dataclass(frozen=True)
class Ablation:
    """One disagreement with the paper, and the switch groups that might explain it."""

    name: str
    experiment: int
    question: str
    """The disagreement, in words."""
    groups: tuple[str, ...]
    """The relevant switch groups, each run alone."""
    claims: tuple[str, ...] = ()
    """Substrings of the claims shown (empty: all of the experiment's)."""
    mazes: tuple[str, ...] | None = None
    """Experiment 1's mazes for this ablation (None: the scale's)."""
    xis: tuple[float, ...] | None = None
    """Experiment 4's ξ values for this ablation (None: the scale's)."""
    extra_runs: int | None = None
    """Also a ``default-<n>runs`` row with seeds 0 … n − 1 (experiment 2: the paper's 20)."""

    def scale(self, base: Scale) -> Scale:
        """``base`` restricted to this ablation's mazes / ξ, without PPO's extra model sizes, one cap on every maze
        (a row's switches, such as PPO's cap, are set from it)."""
        changes: dict[str, Any] = {"model_sizes": False, "four_rooms_step_cap": None}
        if self.mazes is not None:
            changes["mazes"] = self.mazes
        if self.xis is not None:
            changes["xis"] = self.xis
        return replace(base, **changes)


ABLATIONS: dict[str, Ablation] = {
    a.name: a
    for a in (
        Ablation(
            "exp1-four-rooms",
            1,
            "on four rooms our PPO converges sooner than our Option-Critic (the paper: much later), and PPO's "
            "path is longer than OC's (the paper: a little shorter)",
            ("step_length", "oc_counting", "ppo_env", "ppo_epsilon", "ppo_cap", "ppo_update"),
            claims=("four_rooms",),
            mazes=("four_rooms",),
        ),
        Ablation(
            "exp1-one-room-paths",
            1,
            "on the one-room mazes PPO's shortest path is longer than Option-Critic's (the paper: a little shorter)",
            ("step_length", "oc_counting", "oc_rewards", "oc_one_room_decay", "ppo_env", "ppo_epsilon", "ppo_update"),
            mazes=("one_room_small_obstacles", "one_room_large_obstacle"),
        ),
        Ablation(
            "exp2",
            2,
            "learned terminations converge sooner than critic-created sub-goals in both, significantly only in "
            "the paper",
            ("step_length", "oc_counting", "oc_rewards"),
            extra_runs=20,
        ),
        Ablation(
            "exp3",
            3,
            "hand-set sub-goals never converge for us; model-set paths are shorter, significantly only in the paper",
            ("step_length", "oc_counting", "oc_rewards", "oc_handset_cap", "oc_handset_choice"),
        ),
        Ablation(
            "exp4-option-length",
            4,
            "option lengths follow the paper's curve over ξ in shape, not size (ξ = 0.01: ours 1.2, the paper 5.0)",
            ("step_length", "oc_option_length", "oc_counting", "oc_rewards"),
            xis=(0.0, 0.01, 0.05, 0.1),
        ),
    )
}


def get_ablation(name: str) -> Ablation:
    """The ablation called ``name`` (one-line error listing them otherwise)."""
    if name not in ABLATIONS:
        raise UserError(f"unknown ablation {name!r}; choose one of {', '.join(ABLATIONS)}")
    return ABLATIONS[name]


def _uses_ppo(ablation: Ablation) -> bool:
    return ablation.experiment == 1


def ablation_rows(ablation: Ablation, base: Scale) -> dict[str, Scale]:
    """Row name → the scale it runs at: ``default``, each group alone, ``fairis`` (and the cheap fairis)."""
    scale = ablation.scale(base)
    rows = {"default": scale}
    if ablation.extra_runs:
        rows[f"default-{ablation.extra_runs}runs"] = scale.with_runs(ablation.extra_runs)
    for group in ablation.groups:
        rows[group] = replace(scale, switches=group_switches(group, scale), variant=group)
    rows["fairis"] = replace(scale, preset="fairis")
    cheap = [g for g in GROUPS if g not in EXPENSIVE]
    if _uses_ppo(ablation) and any(g in ablation.groups for g in EXPENSIVE):
        switches = tuple(s for g in cheap for s in group_switches(g, scale))
        rows["fairis-but-ppo_update"] = replace(scale, switches=switches, variant="fairis-but-ppo_update")
    return rows


@dataclass
class AblationResult:
    """An ablation's table (one row per ablation row and claim) and where it was written."""

    ablation: Ablation
    table: pd.DataFrame
    out_dir: Path

    def markdown(self) -> str:
        """The table as Markdown: a line per row, a column per claim (ours, p, verdict)."""
        return ablation_markdown(self.table)


def _select_claims(claims: pd.DataFrame, wanted: Sequence[str]) -> pd.DataFrame:
    if not wanted:
        return claims
    keep = claims["claim"].map(lambda text: any(w in text for w in wanted))
    return claims[keep]


def ablation_folder(ablation: Ablation, base: Scale, root: str | Path | None = None) -> Path:
    """``<root>/ablations/<name>[-<mazes>]-<scale tag>/`` (the mazes when they are not the ablation's own)."""
    own = ABLATIONS.get(ablation.name)
    mazes = "" if own is None or ablation.mazes == own.mazes else "-" + "-".join(ablation.mazes or ())
    return (results_root() if root is None else Path(root)) / "ablations" / f"{ablation.name}{mazes}-{base.tag}"


def run_ablation(
    name: str | Ablation,
    base: Scale | None = None,
    out_dir: str | Path | None = None,
    *,
    rows: Sequence[str] | None = None,
    progress: bool = True,
) -> AblationResult:
    """Train the ablation's rows (all, or ``rows``) into ``out_dir/<row>/`` (resuming), and tabulate them.

    ``name`` is an ablation's name or an :class:`Ablation` (e.g. one of :data:`ABLATIONS` with fewer mazes).

    ``base`` defaults to :meth:`Scale.paper`; the folder to ``results/ablations/<name>-<base tag>/``.
    Writes ``ablation.csv`` (one line per row and claim, with the verdict's ``p_value`` and, for a claim judged
    with capped runs, ``logrank_exact_p``), ``ablation.md``, ``tables.csv`` (every row's
    paper table: per condition the seeds, how many converged and the means), ``agents.csv`` (every agent
    of every row) and ``ablation.json`` (the scale, date and machines).
    """
    ablation = name if isinstance(name, Ablation) else get_ablation(name)
    base = base or Scale.paper()
    out = Path(out_dir) if out_dir is not None else ablation_folder(ablation, base)
    all_rows = ablation_rows(ablation, base)
    chosen = list(all_rows) if rows is None else list(rows)
    check_rows(ablation, all_rows, chosen)
    jobs = ablation_jobs(ablation, all_rows, chosen, out)
    results = run_experiments(jobs, progress=progress)
    table = pd.DataFrame(
        [
            line
            for row, job, result in zip(chosen, jobs, results, strict=True)
            for line in _table_lines(ablation, row, result.claims, len(job.scale.seeds), job.scale.step_cap)
        ]
    )
    out.mkdir(parents=True, exist_ok=True)
    files = _folder_files(out)
    _write_table(files, table)
    for name, key in (("paper_table", "tables"), ("agents", "agents")):  # every row's, under a leading "row" column
        frames = [getattr(result, name).assign(row=row) for row, result in zip(chosen, results, strict=True)]
        stacked = pd.concat(frames, ignore_index=True)
        stacked[["row", *frames[0].columns[:-1]]].to_csv(files[key], index=False)
    about = {
        "ablation": ablation.name,
        "question": ablation.question,
        "rows": chosen,
        "written": datetime.date.today().isoformat(),
        "scale": {"seeds": list(base.seeds), "step_cap": base.step_cap, "mazes": _trained_mazes(results)},
        "trained": {row: _last_trained(out / row) for row in chosen},
        "machines": sorted({line for row in chosen for line in _machines(out / row)}),
    }
    files["about"].write_text(json.dumps(about, indent=1), encoding="utf-8")
    return AblationResult(ablation, table, out)


def ablation_jobs(ablation: Ablation, all_rows: dict[str, Scale], chosen: Sequence[str], out: Path) -> list:
    """The chosen rows of ``ablation`` as experiment jobs, row ``r`` in ``out/r`` (as :func:`run_ablation` trains
    them, one pool; the CLI's dry run describes the same jobs)."""
    from hrl_teach.experiments.paper import get_experiment

    module = get_experiment(ablation.experiment)
    return [ExperimentJob(module, all_rows[r], Path(out) / r) for r in chosen]


#: The files of a measured ablation in a results folder (:func:`run_ablation`) and beside the chapters (a stem).
_FOLDER_FILES = {
    "claims": "ablation.csv",
    "markdown": "ablation.md",
    "about": "ablation.json",
    "tables": "tables.csv",
    "agents": "agents.csv",
}
_STEM_SUFFIXES = {
    "claims": ".csv",
    "markdown": ".md",
    "about": ".json",
    "tables": "-tables.csv",
    "agents": "-agents.csv",
}


def _folder_files(folder: Path) -> dict[str, Path]:
    """The paths of a measured ablation's files in its results folder."""
    return {k: Path(folder) / name for k, name in _FOLDER_FILES.items()}


def _ablation_files(stem: str | Path) -> dict[str, Path]:
    """The paths of a measured ablation's files: ``stem`` a results folder, or a stem (``chapters/ablations/x``)."""
    stem = Path(stem)
    if (stem / _FOLDER_FILES["claims"]).is_file():
        return _folder_files(stem)
    return {k: stem.with_name(stem.name + suffix) for k, suffix in _STEM_SUFFIXES.items()}


def _write_table(files: dict[str, Path], table: pd.DataFrame) -> None:
    """The claims table as CSV and as Markdown (:func:`ablation_markdown`)."""
    table.to_csv(files["claims"], index=False)
    files["markdown"].write_text(ablation_markdown(table), encoding="utf-8")


def _row_agents(agents: pd.DataFrame, row: str) -> pd.DataFrame:
    """One row's agents without the ``row`` column, as its experiment's ``claims`` and ``paper_table`` take them."""
    return blank_labels_restored(agents[agents["row"] == row].drop(columns="row"))


def _table_lines(ablation: Ablation, row: str, claims: pd.DataFrame, seeds: int, step_cap: int) -> list[dict]:
    """The ablation table's lines of one row: its experiment's claims that the ablation asks about."""
    return [
        {
            "row": row,
            "switches": row_words(row),
            "claim": claim.claim,
            "metric": claim.metric,
            "paper": claim.paper,
            "ours": claim.ours,
            "p_value": claim.p_value,
            "logrank_exact_p": claim.logrank_exact_p,
            "paper_p": claim.paper_p,
            "verdict": claim.verdict.symbol,
            "reason": claim.reason,
            "seeds": seeds,
            "step_cap": step_cap,
        }
        for claim in _select_claims(claims, ablation.claims).itertuples(index=False)
    ]


def retabulate(stem: str | Path) -> pd.DataFrame:
    """Judge a measured ablation's agents again with today's tests, without training: ``<stem>.csv`` and ``.md``.

    ``stem`` as in :func:`read_ablation`; its ``-agents.csv`` holds every agent of every row. Each row's claims
    are recomputed from its agents by the experiment's ``claims`` (what ``run_ablation`` does after training),
    its seeds and cap kept from the old table. For a change of the statistics (e.g. capped runs and the
    log-rank test) reaching every committed table.
    """
    from hrl_teach.experiments.paper import get_experiment

    measured = read_ablation(stem)
    if measured.agents.empty:
        raise UserError(f"{stem}-agents.csv is missing: an ablation is judged again from its agents")
    ablation = get_ablation(measured.about["ablation"])
    module = get_experiment(ablation.experiment)
    old = measured.claims.set_index("row")
    lines = []
    for row in measured.about["rows"]:
        first = old.loc[[row]].iloc[0]
        claims = module.claims(_row_agents(measured.agents, row))
        lines += _table_lines(ablation, row, claims, int(first.seeds), int(first.step_cap))
    table = pd.DataFrame(lines)
    _write_table(_ablation_files(stem), table)
    return table


def join_ablations(
    parts: Sequence[str | Path], out: str | Path, seeds: Sequence[int], rows: Sequence[str] | None = None
) -> MeasuredAblation:
    """One measured ablation from several of the same ablation and cap (:func:`read_ablation` stems), over ``seeds``.

    Each agent (row, condition, seed) is taken from the first part that holds it; where a later part holds it too,
    the two must be the same agent in every column but its batch position ``agent`` (an agent computes alone,
    whatever its batch: a part trained with other seeds beside it gives the same bytes), else
    :class:`~hrl_teach.errors.UserError`. ``rows`` (default: every row of any part, in order of first appearance)
    must each have every condition at every seed. Agents are renumbered by seed; each row's claims and paper table
    are computed again by the experiment (as :func:`run_ablation` does); ``trained`` keeps every date a row's agents
    were trained on and ``joined`` names the parts. Writes ``out`` + ``.csv``, ``.md``, ``.json``, ``-tables.csv``,
    ``-agents.csv``.
    """
    from hrl_teach.experiments.paper import get_experiment

    measured = [read_ablation(part) for part in parts]
    if not measured:
        raise UserError("join_ablations needs at least one part")
    names = {m.about.get("ablation") for m in measured}
    caps = {m.about.get("scale", {}).get("step_cap") for m in measured}
    if len(names) != 1 or len(caps) != 1:
        raise UserError(f"the parts are of different ablations or caps ({sorted(map(str, names | caps))}); join one")
    step_cap = int(next(iter(caps)))
    if any(m.agents.empty for m in measured):
        raise UserError("every part needs its agents (-agents.csv, or agents.csv in a results folder): they are joined")
    columns = list(measured[0].agents.columns)
    for part, m in zip(parts, measured, strict=True):
        if sorted(m.agents.columns) != sorted(columns):
            raise UserError(f"the agents of {part} have other columns than those of {parts[0]}; copy them anew")
    rows = list(rows) if rows is not None else list(dict.fromkeys(r for m in measured for r in m.about.get("rows", [])))
    key = ["row", "condition", "seed"]
    chosen: dict[tuple, pd.Series] = {}
    source: dict[str, set[int]] = {row: set() for row in rows}
    for i, m in enumerate(measured):
        agents = m.agents[m.agents.row.isin(rows) & m.agents.seed.isin(list(seeds))]
        for _, agent in agents[columns].iterrows():
            k = tuple(agent[c] for c in key)
            if k not in chosen:
                chosen[k] = agent
                source[agent["row"]].add(i)
                continue
            first, again = chosen[k].drop("agent"), agent.drop("agent")
            if not first.equals(again):
                differs = [c for c in first.index if not pd.Series([first[c]]).equals(pd.Series([again[c]]))]
                raise UserError(
                    f"{parts[i]} and an earlier part hold different agents for {dict(zip(key, k, strict=True))} "
                    f"({', '.join(differs)}): not the same run; join parts trained by the same code on one CPU type"
                )
    joined = pd.DataFrame(list(chosen.values())).reset_index(drop=True)
    for row in rows:
        here = joined[joined.row == row]
        for condition, group in here.groupby("condition"):
            lacking = sorted(set(seeds) - set(group.seed))
            if lacking:
                raise UserError(f"no part holds row {row!r}, {condition}, seed(s) {lacking}; train them first")
        if here.empty:
            raise UserError(f"no part holds row {row!r} at seeds {list(seeds)}")
    joined = joined.sort_values(["row", "condition", "seed"], key=lambda c: c.map(rows.index) if c.name == "row" else c)
    joined["agent"] = joined.groupby(["row", "condition"]).cumcount()
    try:  # the columns' types as read (rows gathered one by one come back as objects)
        joined = joined.astype({c: measured[0].agents[c].dtype for c in columns})
    except (TypeError, ValueError):  # a part has values the first one's type cannot hold (e.g. NaN in integers)
        joined = joined.infer_objects()
    ablation = get_ablation(next(iter(names)))
    module = get_experiment(ablation.experiment)
    lines, tables = [], []
    for row in rows:
        agents = _row_agents(joined, row)
        lines += _table_lines(ablation, row, module.claims(agents), len(seeds), step_cap)
        table = module.paper_table(agents)
        tables.append(table.assign(row=row)[["row", *table.columns]])
    table = pd.DataFrame(lines)
    first_about = measured[0].about
    about = {
        "ablation": ablation.name,
        "question": ablation.question,
        "rows": rows,
        "written": datetime.date.today().isoformat(),
        "scale": {**first_about["scale"], "seeds": sorted(int(s) for s in seeds)},
        "trained": {
            row: ", ".join(
                sorted({d for i in source[row] for d in _days(measured[i].about.get("trained", {}).get(row))})
            )
            for row in rows
        },
        "machines": sorted({line for m in measured for line in m.about.get("machines", [])}),
        "joined": [Path(part).name for part in parts],
    }
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    files = _ablation_files(out)
    _write_table(files, table)
    files["about"].write_text(json.dumps(about, indent=1), encoding="utf-8")
    pd.concat(tables, ignore_index=True).to_csv(files["tables"], index=False)
    joined[columns].to_csv(files["agents"], index=False)
    return read_ablation(out)


def _days(trained: Any) -> list[str]:
    """The days of one row's ``trained`` entry in ``ablation.json``: one day, or several joined by ", " (a joined
    row, :func:`join_ablations`); none for an empty entry."""
    return [day for day in str(trained or "").split(", ") if day]


def blank_labels_restored(agents: pd.DataFrame) -> pd.DataFrame:
    """Agents read back from CSV with experiment 1's empty ``size`` label (Option-Critic's) restored: CSV reads it as
    NaN, and the claims select the main agents by ``size in ("", "V4")``."""
    if "size" not in agents:
        return agents
    return agents.assign(size=agents["size"].astype(object).where(agents["size"].notna(), ""))


def check_rows(ablation: Ablation, all_rows: Sequence[str], chosen: Sequence[str]) -> None:
    """Refuse (:class:`UserError`) a chosen row that is not one of the ablation's ``all_rows``."""
    unknown = [r for r in chosen if r not in all_rows]
    if unknown:
        raise UserError(f"ablation {ablation.name} has no row {unknown[0]!r}; its rows are {', '.join(all_rows)}")


def _last_trained(folder: Path) -> str | None:
    """The UTC date of the last training step of a row: its newest checkpoint, following ``same_as.json`` to the
    folder a shared condition trained in (a run read back rewrites its results, never its checkpoint)."""
    stamps = []
    for condition in (p for p in folder.iterdir() if p.is_dir()) if folder.is_dir() else ():
        same = condition / SAME_AS_FILE
        with contextlib.suppress(OSError, ValueError, TypeError, KeyError):
            condition = (condition / json.loads(same.read_text(encoding="utf-8"))["trained_in"]).resolve()
        stamps += [p.stat().st_mtime for p in condition.rglob("checkpoint.pt")]
    if not stamps:
        return None
    return datetime.datetime.fromtimestamp(max(stamps), tz=datetime.timezone.utc).date().isoformat()


def _trained_mazes(results: Sequence[Any]) -> list[str]:
    """The mazes the rows' agents trained on, in order of first appearance."""
    return list(dict.fromkeys(m for r in results for m in r.agents["maze"]))


def _machines(folder: Path) -> list[str]:
    """The CPUs and torch versions that trained in ``folder`` (its ``environment.json``), one line each."""
    try:
        runs = json.loads((folder / "environment.json").read_text(encoding="utf-8")).get("runs", [])
    except (OSError, ValueError, AttributeError):
        return []
    return machine_lines(runs)


def machine_lines(runs: Sequence[dict[str, Any]]) -> list[str]:
    """The distinct machines of ``environment.json``'s run records, one line each (CPU, cores, torch, numba)."""
    return sorted(
        {f"{r.get('cpu')}, {r.get('cores')} cores, torch {r.get('torch')}, numba {r.get('numba')}" for r in runs}
    )


def row_words(row: str) -> str:
    """What an ablation row switches, in words."""
    if row in GROUP_WORDS:
        return GROUP_WORDS[row]
    if row == "default":
        return "today's defaults (the paper's text)"
    if row == "fairis":
        return "all of them: the authors' code (preset fairis)"
    if row == "fairis-but-ppo_update":
        return "all but PPO's update of the code"
    if row.startswith("default-") and row.endswith("runs"):
        return f"today's defaults, {row[len('default-') : -len('runs')]} runs per variant (the paper's count)"
    return row


def p_text(value: Any) -> str:
    try:
        value = float(value)
    except (TypeError, ValueError):
        return "—"
    return "—" if value != value else f"{value:.2g}"


def p_cell(line: Any) -> str:
    """A table line's p: the verdict's, then, where capped runs made it a log-rank test, the same test by
    permutation (``logrank_exact_p``; tables written before that column have none)."""
    text = p_text(line.p_value)
    exact = p_text(getattr(line, "logrank_exact_p", math.nan))
    return text if exact == "—" else f"{text}; {exact} by permutation"


def ablation_markdown(table: pd.DataFrame) -> str:
    """One Markdown table per claim: row, what it switches, ours (paper), p (paper), verdict."""
    parts = []
    for claim, lines in table.groupby("claim", sort=False):
        first = lines.iloc[0]
        parts.append(
            f"**{claim}** ({first['metric']}; the paper {first['paper'] or '—'}, p {p_text(first['paper_p'])})\n"
        )
        parts.append("| row | switched | ours | p | verdict |")
        parts.append("|---|---|---|---:|:---:|")
        for line in lines.itertuples(index=False):
            parts.append(f"| {line.row} | {line.switches} | {line.ours} | {p_cell(line)} | {line.verdict} |")
        parts.append("")
    return "\n".join(parts)


@dataclass
class MeasuredAblation:
    """An ablation as committed beside the chapters (:func:`read_ablation`): claims, paper tables, provenance."""

    claims: pd.DataFrame
    """``ablation.csv`` with the two groups' means split out of ``ours`` as ``first`` and ``second`` (the order
    the claim names them, e.g. PPO then OC), NaN where a claim has no two groups (experiment 4)."""
    tables: pd.DataFrame
    """``tables.csv``: every row's paper table, with a ``row`` column (empty if the file is absent)."""
    agents: pd.DataFrame
    """``agents.csv``: every agent of every row, with a ``row`` column (empty if the file is absent)."""
    about: dict[str, Any]
    """``ablation.json``: the ablation, its rows, the date written, the scale and the machines."""

    def claim(self, row: str, metric: str, claim: str = "") -> pd.Series:
        """The one claims line of ``row`` whose metric is ``metric`` (and whose claim contains ``claim``)."""
        lines = self.claims[
            (self.claims.row == row) & (self.claims.metric == metric) & self.claims.claim.str.contains(claim)
        ]
        if len(lines) != 1:
            raise KeyError(f"{len(lines)} claims lines for row {row!r}, metric {metric!r}, claim {claim!r}")
        return lines.iloc[0]

    def summary(self) -> pd.DataFrame:
        """Per row (in the order run) and group (algorithm, variant or ξ): seeds converged and our means."""
        tables = self.tables
        group = next(c for c in ("algorithm", "variant", "xi") if c in tables.columns)
        values = [c for c in tables.columns if c == "converged" or c.endswith("(ours)")]
        wide = tables.pivot(index="row", columns=group, values=values)
        return wide.loc[list(dict.fromkeys(tables.row))].round(1)

    def provenance(self) -> str:
        """One line: date, machines, seeds and cap, as every measured table must carry."""
        scale = self.about.get("scale", {})
        seeds = scale.get("seeds", [])
        if not seeds:
            return f"measured {self.about.get('written')}"
        which = f"seeds {seeds[0]}–{seeds[-1]} ({len(seeds)})"
        per_row = self.claims.groupby("row", sort=False)["seeds"].first() if "seeds" in self.claims else None
        if per_row is not None and (per_row != len(seeds)).any():  # a row with its own runs, e.g. default-20runs
            others = ", ".join(f"{row}: {n}" for row, n in per_row.items() if n != len(seeds))
            which += f" ({others} seeds from 0)"
        machines = "; ".join(self.about.get("machines", [])) or "?"
        return f"{self._when()} on {machines}; {which}, cap {scale.get('step_cap', 0):,} steps"

    def _when(self) -> str:
        """``measured <date>``, or per date the rows trained then when they trained on several days (a joined row,
        :func:`join_ablations`, lists each of its days)."""
        trained = {row: _days(days) for row, days in self.about.get("trained", {}).items() if _days(days)}
        days = sorted({day for row_days in trained.values() for day in row_days})
        if len(days) < 2:
            return f"measured {days[0] if days else self.about.get('written')}"
        parts = [f"{day} ({', '.join(row for row, d in trained.items() if day in d)})" for day in days]
        return "rows trained " + ", ".join(parts)


def read_ablation(stem: str | Path) -> MeasuredAblation:
    """Read ``<stem>.csv``, ``<stem>.json`` and, if present, ``<stem>-tables.csv`` and ``<stem>-agents.csv``.

    ``stem`` is a path without suffix, e.g. ``Path("ablations") / "exp2"`` (``chapters/ablations``). The files are
    an ablation folder's ``ablation.csv``, ``ablation.json``, ``tables.csv`` and ``agents.csv`` under these names
    (:func:`run_ablation` writes them); ``stem`` may also be that folder itself.
    """
    files = _ablation_files(stem)
    try:
        claims = pd.read_csv(files["claims"])
        about = json.loads(files["about"].read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise UserError(f"cannot read the ablation {stem}: {exc}; copy it from its results folder first") from None
    missing = [c for c in ("row", "claim", "metric", "ours", "p_value", "verdict") if c not in claims]
    if missing:
        raise UserError(
            f"{files['claims']} is not an ablation table (no {', '.join(missing)}); copy ablation.csv there"
        )
    pairs = claims["ours"].astype(str).str.replace(",", "").str.split(" / ", expand=True)
    if pairs.shape[1] == 2:
        claims["first"] = pd.to_numeric(pairs[0], errors="coerce")
        claims["second"] = pd.to_numeric(pairs[1], errors="coerce")
    else:
        claims["first"] = claims["second"] = float("nan")
    optional = [pd.read_csv(files[part]) if files[part].exists() else pd.DataFrame() for part in ("tables", "agents")]
    return MeasuredAblation(claims, *optional, about)


#: Short column names for the claims' metrics in :func:`readme_block`.
_METRIC_SHORT = {
    "convergence time (steps)": "convergence",
    "shortest path (steps)": "shortest path",
    "average option length (steps)": "option length",
}


#: What the two numbers of a claims cell are, per experiment (the order the claims name the groups).
_GROUP_ORDER = {
    1: "PPO / OC",
    2: "learned / every-step",
    3: "model-set / hand-set",
    4: "the lowest … the highest mean over ξ",
}


def readme_block(stems: Sequence[str | Path]) -> str:
    """The README's measured-ablations block: per committed ablation a heading line with its provenance, then one
    line per row and one column per claim (ours, p, verdict). Generated, so that every number is the CSV's
    (``tests/test_readme_tables.py`` keeps the README's copy equal to this)."""
    parts = []
    for stem in stems:
        measured = read_ablation(stem)
        claims = measured.claims
        about = measured.about
        mazes = ", ".join(about.get("scale", {}).get("mazes", []))  # where the agents trained (run_ablation)
        own = ABLATIONS.get(about.get("ablation"))
        groups = _GROUP_ORDER.get(own.experiment if own else 0, "ours")
        parts.append(
            f"**`{Path(stem).name}`** ({about.get('ablation')}: {mazes}; {measured.provenance()}; cells: {groups})\n"
        )
        order = list(dict.fromkeys(claims["claim"]))
        paper = claims.drop_duplicates("claim").set_index("claim")
        header = " | ".join(
            f"{_METRIC_SHORT.get(paper.loc[c, 'metric'], paper.loc[c, 'metric'])}: {c.split(': ')[-1]}" for c in order
        )
        parts.append(f"| row | {header} |")
        parts.append("|---|" + "---|" * len(order))
        papers = " | ".join(
            f"{paper.loc[c, 'paper'] if pd.notna(paper.loc[c, 'paper']) and paper.loc[c, 'paper'] else '—'} "
            f"(p {p_text(paper.loc[c, 'paper_p'])})"
            for c in order
        )
        parts.append(f"| the paper | {papers} |")
        for row in dict.fromkeys(claims["row"]):
            cells = []
            for c in order:
                line = claims[(claims.row == row) & (claims.claim == c)]
                if line.empty:
                    cells.append("—")
                    continue
                line = line.iloc[0]
                cells.append(f"{line.ours} (p {p_cell(line)}) {line.verdict}")
            parts.append(f"| `{row}` | " + " | ".join(cells) + " |")
        parts.append("")
    return "\n".join(parts).rstrip("\n") + "\n"
