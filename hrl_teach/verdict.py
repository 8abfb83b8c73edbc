"""The one vocabulary in which every reproduction judges a claim of its paper.

Each claim gets one :class:`Verdict`; its symbol is what the command line prints, its label
what tables and sentences say. The words *why* (``"direction differs"``, ``"no agent
converged"``) travel beside it as a ``reason`` string, never instead of it.
"""

from __future__ import annotations

from collections.abc import Iterable
from enum import Enum

from hrl_teach.errors import UserError

__all__ = ["Verdict"]


class Verdict(Enum):
    """Our verdict on one claim of a paper, from best to worst news for the reproduction."""

    AGREES = ("✓", "agrees")
    """Ours says what the paper says (direction and significance, or every check passed)."""
    SAME_DIRECTION_NOT_SIGNIFICANT = ("~", "same direction, not significant")
    """The paper's direction, but our test does not reach its significance (or only some checks pass)."""
    INCONCLUSIVE = ("?", "inconclusive")
    """The data cannot say: too few runs, no variation, no agent converged, no paper number to compare."""
    UNDERPOWERED = ("!", "underpowered")
    """It would differ, but by less than the smallest effect our runs can detect at 80 % power."""
    DIFFERS = ("✗", "differs")
    """Ours contradicts the paper by an effect our runs are able to detect."""

    def __init__(self, symbol: str, label: str) -> None:
        self.symbol = symbol
        self.label = label

    def __str__(self) -> str:
        return self.label

    @classmethod
    def parse(cls, text: str | Verdict) -> Verdict:
        """The verdict named by ``text``: its name (``"AGREES"``), label (``"agrees"``) or symbol (``"✓"``)."""
        if isinstance(text, Verdict):
            return text
        for verdict in cls:
            if text in (verdict.name, verdict.label, verdict.symbol):
                return verdict
        names = ", ".join(v.label for v in cls)
        raise UserError(f"{text!r} is not a verdict; use one of: {names}")

    @classmethod
    def worst(cls, verdicts: Iterable[Verdict]) -> Verdict:
        """The least favourable of ``verdicts`` in the order above (AGREES for none)."""
        order = list(cls)
        return max(verdicts, key=order.index, default=cls.AGREES)
