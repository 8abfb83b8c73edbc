"""The paper-scale run committed beside the chapters (``chapters/full_size/``): read it, and write the README's
claims table from it, so that no number of that table is typed by hand.

``hrl-teach experiment all`` leaves, per experiment, ``agents.csv``, ``claims.csv``, ``paper_table.csv``,
``scale.json`` and ``environment.json`` in ``results/<experiment>-paper/``. ``scripts/commit_full_size.py`` copies
them to ``chapters/full_size/<experiment>/`` and adds ``about.json`` (the date the run last trained, the tasks'
training time, the command's wall time if its log is given). :func:`read_full_size` reads one folder back;
:func:`readme_claims_block` is the README's table (``tests/test_readme_tables.py`` keeps the two equal).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from hrl_teach.errors import UserError
from hrl_teach.experiments.ablations import blank_labels_restored, machine_lines, p_text
from hrl_teach.verdict import Verdict

__all__ = ["FILES", "FullSize", "judge_again", "read_full_size", "readme_claims_block"]

#: The files of an experiment's results folder that are committed (besides the written ``about.json``).
FILES = ("agents.csv", "claims.csv", "paper_table.csv", "scale.json", "environment.json")


@dataclass
class FullSize:
    """One experiment as measured at the paper's scale: its tables and where, when and how long it trained."""

    claims: pd.DataFrame
    """``claims.csv``: one line per claim, ours beside the paper's, each test and the verdict."""
    agents: pd.DataFrame
    """``agents.csv``: every agent of every condition (convergence, shortest path, option length, ...)."""
    paper_table: pd.DataFrame
    """``paper_table.csv``: the paper's table with our means beside its numbers."""
    about: dict[str, Any]
    """``about.json`` with ``scale.json`` (``"scale"``) and the machines of ``environment.json`` (``"machines"``)."""

    @property
    def experiment(self) -> int:
        return int(self.about["experiment"])

    def claim(self, metric: str, claim: str = "") -> pd.Series:
        """The one claims line whose metric is ``metric`` (and whose claim contains ``claim``)."""
        lines = self.claims[(self.claims.metric == metric) & self.claims.claim.str.contains(claim, regex=False)]
        if len(lines) != 1:
            raise KeyError(f"{len(lines)} claims lines for metric {metric!r}, claim {claim!r}")
        return lines.iloc[0]

    def provenance(self) -> str:
        """One line: date, machines, seeds, cap and the training time, as every measured table must carry."""
        scale = self.about.get("scale", {})
        seeds = scale.get("seeds", [])
        machines = "; ".join(self.about.get("machines", [])) or "?"
        which = f"seeds {seeds[0]}–{seeds[-1]} ({len(seeds)})" if seeds else "?"
        line = f"trained {self.about.get('trained')} on {machines}; {which}, cap {scale.get('step_cap', 0):,} steps"
        minutes, untimed = self.about.get("task_minutes"), self.about.get("untimed_tasks", 0)
        if untimed:
            return line + f"; training time not recorded for {untimed} task{'s' * (untimed != 1)}"
        return line + (f"; {minutes:,.0f} task-minutes of training" if isinstance(minutes, (int, float)) else "")


def read_full_size(folder: str | Path) -> FullSize:
    """Read ``chapters/full_size/<experiment>/`` (the files :data:`FILES` and ``about.json``)."""
    folder = Path(folder)
    try:
        claims = pd.read_csv(folder / "claims.csv")
        agents = pd.read_csv(folder / "agents.csv")
        paper_table = pd.read_csv(folder / "paper_table.csv")
        about = json.loads((folder / "about.json").read_text(encoding="utf-8"))
        about["scale"] = json.loads((folder / "scale.json").read_text(encoding="utf-8"))
        runs = json.loads((folder / "environment.json").read_text(encoding="utf-8")).get("runs", [])
    except (OSError, ValueError, AttributeError) as exc:
        raise UserError(
            f"cannot read the full-size run in {folder}: {exc}; copy it with scripts/commit_full_size.py"
        ) from None
    missing = [c for c in ("claim", "metric", "paper", "ours", "paper_p", "p_value", "verdict") if c not in claims]
    if missing:
        raise UserError(f"{folder}/claims.csv is not a claims table (no {', '.join(missing)})")
    about["machines"] = machine_lines(runs)
    return FullSize(claims, agents, paper_table, about)


def judge_again(folder: str | Path) -> pd.DataFrame:
    """Recompute a committed run's ``claims.csv`` from its ``agents.csv`` with today's tests (no training).

    The experiment's ``claims`` on the agents, written as :func:`~hrl_teach.experiments.base.write_tables` does;
    for a change of the statistics (capped runs judged by a log-rank test) to reach the committed tables.
    """
    from hrl_teach.experiments.base import write_claims
    from hrl_teach.experiments.paper import get_experiment

    measured = read_full_size(folder)
    claims = get_experiment(measured.experiment).claims(blank_labels_restored(measured.agents))
    write_claims(claims, Path(folder) / "claims.csv")
    return claims


def _model_sizes(measured: FullSize) -> list[str]:
    """Experiment 1's PPO sizes on four rooms (the paper's model-size table), if the run trained them."""
    table = measured.paper_table
    if "algorithm" not in table or not table.algorithm.str.startswith("PPO V").any():
        return []
    sizes = table[(table.maze == "four_rooms") & table.algorithm.str.startswith("PPO")]
    lines = [
        "",
        "PPO's four network sizes on four rooms (the paper's model-size table; V4 is the network above):",
        "",
        "| size | converged | convergence (ours) | convergence (paper) | shortest path (ours) |",
        "|---|---:|---:|---:|---:|",
    ]
    for row in sizes.to_dict("records"):
        size = row["algorithm"].split()[-1] if " " in row["algorithm"] else "V4"
        lines.append(
            f"| {size} | {row['converged']} of {row['seeds']} | {row['convergence (ours)']:,.0f} "
            f"| {row['convergence (paper)']:,.0f} | {row['shortest path (ours)']:.1f} |"
        )
    return lines


def readme_claims_block(folders: Sequence[str | Path]) -> str:
    """The README's claims table: per experiment a provenance line, then one line per claim (the paper's numbers
    and p, ours and our p, the verdict), and for experiment 1 its model-size table."""
    runs = [read_full_size(folder) for folder in folders]  # each folder read once
    parts: list[str] = []
    walls = set()
    for measured in runs:
        parts.append(f"Experiment {measured.experiment}: {measured.provenance()}.")
        if "command_wall_minutes" in measured.about:
            about = measured.about
            wall = (
                f"`{about['command']}`: {about['command_wall_minutes']:.0f} min on {about['command_workers']} workers"
            )
            commands = about.get("command_parts_minutes") or []
            if len(commands) > 1:
                each = " + ".join(f"{m:.0f}" for m in commands)
                wall += f", in {len(commands)} commands (stopped and resumed: {each} min)"
            walls.add(wall)
    if len(walls) == 1:
        parts.insert(
            0, f"Wall time of {walls.pop()} (experiments {', '.join(str(m.experiment) for m in runs)} together)."
        )
    parts += [
        "",
        "| exp | claim | metric | paper | ours | p paper | p ours | verdict |",
        "|---|---|---|---|---|---|---|---|",
    ]
    sizes: list[str] = []
    for measured in runs:
        for line in measured.claims.itertuples(index=False):
            verdict = Verdict.parse(line.verdict)
            paper = line.paper if isinstance(line.paper, str) and line.paper else "—"
            reason = str(line.reason).replace("|", "∣")  # a "|" would end the table cell
            parts.append(
                f"| {measured.experiment} | {line.claim} | {line.metric} | {paper} | {line.ours} "
                f"| {p_text(line.paper_p)} | {p_text(line.p_value)} | {verdict.symbol} {reason} |"
            )
        sizes = sizes or _model_sizes(measured)
    return "\n".join(parts + sizes + _where_the_time_went(runs)) + "\n"


def _where_the_time_went(runs: Sequence[FullSize]) -> list[str]:
    """The conditions' training time (task-minutes, summed over resumes), longest first: where a run's hours go."""
    minutes = []
    for measured in runs:
        for condition, value in measured.about.get("condition_minutes", {}).items():
            if isinstance(value, (int, float)) and value > 0:
                minutes.append((value, f"{measured.about.get('name', measured.experiment)}/{condition}"))
    if not minutes:
        return []
    lines = ["", "Training time per condition (task-minutes, one worker each; longest first):", ""]
    lines += ["| condition | task-minutes |", "|---|---:|"]
    lines += [f"| {name} | {value:,.0f} |" for value, name in sorted(minutes, reverse=True)]
    return lines
