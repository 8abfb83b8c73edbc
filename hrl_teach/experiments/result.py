"""What every reproduction returns: its claims with our verdicts, the numbers behind them, its figure.

The classic reproductions (:mod:`~hrl_teach.experiments.classic_sutton1999`,
:mod:`~hrl_teach.experiments.classic_bacon2017`) and the paper's four experiments
(``exp1`` … ``exp4``) all return a :class:`Reproduction`. Its ``claims`` table has one row
per claim with at least the columns ``claim``, ``verdict`` (a :class:`~hrl_teach.verdict.Verdict`)
and ``reason`` (the words behind the verdict); the paper's experiments add their statistics
(:func:`hrl_teach.stats.claims_table`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from hrl_teach.errors import UserError
from hrl_teach.verdict import Verdict

__all__ = ["Reproduction", "Verdict", "checked", "claim_row"]


def claim_row(claim: str, verdict: Verdict, reason: str = "", **columns: Any) -> dict[str, Any]:
    """One row of a claims table: the claim, our verdict, the words behind it, and any statistics."""
    if not isinstance(verdict, Verdict):
        raise TypeError(f"verdict must be a Verdict, got {verdict!r}")
    return {"claim": claim, "verdict": verdict, "reason": reason or verdict.label, **columns}


def checked(
    name: str,
    claim: str,
    checks: dict[str, bool],
    *,
    path: Path | None = None,
    data: Any = None,
    details: dict[str, Any] | None = None,
) -> Reproduction:
    """A one-claim reproduction judged by named checks: AGREES when every check passes, else DIFFERS (naming them)."""
    failed = [name for name, ok in checks.items() if not ok]
    if failed:
        row = claim_row(claim, Verdict.DIFFERS, f"differs: {'; '.join(failed)}")
    else:
        row = claim_row(claim, Verdict.AGREES, "agrees")
    frame = pd.DataFrame([row])
    return Reproduction(name, frame, {} if data is None else data, path=path, details=dict(details or {}))


@dataclass
class Reproduction:
    """One reproduction's result: the claims and our verdicts, the data behind them, the figure it wrote."""

    name: str
    """What was reproduced (``"exp1_ppo_vs_oc"``, ``"sutton1999_fig4"``, ``"bacon2017_goal_switch"``)."""
    claims: pd.DataFrame
    """One row per claim: ``claim``, ``verdict`` (:class:`Verdict`), ``reason``, and the statistics behind them."""
    data: Any = field(default_factory=dict)
    """The numbers behind the figure: a dict of arrays, a tidy DataFrame, or (experiments) a dict of tables."""
    path: Path | None = None
    """The figure written (a PNG), if any."""
    details: dict[str, Any] = field(default_factory=dict)
    """The settings and test tables behind the verdicts."""
    scale: Any = None
    """The experiment's :class:`~hrl_teach.experiments.base.Scale` (None for the classic reproductions)."""
    out_dir: Path | None = None
    """Where the runs and tables were written (None when nothing but the figure is)."""

    def __post_init__(self) -> None:
        if "verdict" not in self.claims.columns or not all(isinstance(v, Verdict) for v in self.claims["verdict"]):
            raise TypeError("claims must have a 'verdict' column of Verdict members (one per claim)")

    # ------------------------------------------------------------------ the claims in brief
    @property
    def verdict(self) -> Verdict:
        """The least favourable verdict over the claims (the only one, for a one-claim reproduction)."""
        return Verdict.worst(self.claims["verdict"])

    @property
    def agrees(self) -> bool:
        """Whether every claim agrees with the paper."""
        return len(self.claims) > 0 and all(v is Verdict.AGREES for v in self.claims["verdict"])

    @property
    def claim(self) -> str:
        """The claim's text (one line per claim when there are several)."""
        return "\n".join(str(c) for c in self.claims["claim"])

    @property
    def reason(self) -> str:
        """The words behind the verdict(s), one line per claim."""
        return "\n".join(str(r) for r in self.claims["reason"])

    def summary(self) -> str:
        """What this result says, in Markdown computed from its own tables: how many agents converged, each verdict."""
        lines = []
        agents = self.data.get("agents") if isinstance(self.data, dict) else None
        if agents is not None and "converged" in agents.columns and self.scale is not None:
            on_rooms = "maze" in agents.columns and bool((agents["maze"] == "four_rooms").any())
            rooms_cap = self.scale.other_four_rooms_cap(on_rooms)
            rooms = f" ({rooms_cap:,} on four rooms)" if rooms_cap is not None else ""
            lines.append(
                f"{int(agents['converged'].sum())} of {len(agents)} agents met their stopping rule before the cap of "
                f"{self.scale.step_cap:,} steps{rooms} ({self.scale.name} scale, {len(self.scale.seeds)} seeds per "
                "condition)."
            )
            lines.append("")
        for row in self.claims.to_dict("records"):
            metric = f" ({row['metric']})" if isinstance(row.get("metric"), str) and row["metric"] else ""
            verdict = row["verdict"]
            lines.append(f"- {verdict.symbol} **{verdict.label}**: {row['claim']}{metric}: {row['reason']}")
        return "\n".join(lines)

    # ------------------------------------------------------------------ an experiment's tables
    def _table(self, name: str) -> pd.DataFrame:
        if not isinstance(self.data, dict) or name not in self.data:
            raise UserError(f"{self.name} has no {name!r} table; only the paper's experiments 1–4 keep one")
        return self.data[name]

    @property
    def agents(self) -> pd.DataFrame:
        """One row per agent: the condition's labels, seed, converged, convergence_steps, best_length, ..."""
        return self._table("agents")

    @property
    def episodes(self) -> pd.DataFrame:
        """One row per training episode per agent, with the condition's labels."""
        return self._table("episodes")

    @property
    def paper_table(self) -> pd.DataFrame:
        """The paper's table for this experiment beside ours (means over seeds)."""
        return self._table("paper_table")

    def __repr__(self) -> str:
        marks = "".join(v.symbol for v in self.claims["verdict"])
        parts = [repr(self.name)]
        if self.scale is not None:
            parts.append(f"scale={self.scale.name!r}")
        if isinstance(self.data, dict) and "agents" in self.data:
            parts.append(f"{len(self.data['agents'])} agents")
        parts.append(f"{len(self.claims)} claims {marks}")
        if self.out_dir is not None:
            parts.append(f"out_dir={str(self.out_dir)!r}")
        return f"Reproduction({', '.join(parts)})"
