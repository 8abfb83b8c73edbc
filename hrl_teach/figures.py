"""What every figure function of the library returns, and where it writes.

A figure function (``sutton1999.figure_*``, ``bacon2017.figure_*``) computes its
experiment, writes one PNG into ``outdir`` and returns a :class:`FigureResult`: the file,
the paper's claim, our verdict on it, and the numbers behind the picture as data. With
``outdir=None`` the PNG goes to :func:`default_figures_dir`: the ``figures/`` folder of the
source checkout when the package runs from one, else ``./hrl_teach_figures``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

__all__ = ["FigureResult", "default_figures_dir", "save_figure"]

_CHECKOUT = Path(__file__).resolve().parent.parent
_DPI = 120


def default_figures_dir() -> Path:
    """``figures/`` of the source checkout when run from one, else ``./hrl_teach_figures``."""
    return _CHECKOUT / "figures" if (_CHECKOUT / "pyproject.toml").exists() else Path.cwd() / "hrl_teach_figures"


def save_figure(figure: Figure, outdir: str | Path | None, name: str) -> Path:
    """Write ``figure`` as ``outdir/name`` (the folder is created; ``None``: :func:`default_figures_dir`)."""
    folder = default_figures_dir() if outdir is None else Path(outdir)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    figure.savefig(path, dpi=_DPI, bbox_inches="tight")
    figure.clear()
    return path


@dataclass
class FigureResult:
    """What a figure function returns."""

    path: Path
    """The PNG written."""
    claim: str
    """The paper's claim (also printed under the figure)."""
    agrees: bool
    """Whether ours agrees: every check of the claim passed."""
    verdict: str = ""
    """Our verdict in words ("agrees", "agrees weakly (...)", "inconclusive (...)", ...)."""
    data: Any = field(default_factory=dict)
    """The numbers behind the figure (a dict of arrays, or a tidy DataFrame)."""
    details: dict[str, Any] = field(default_factory=dict)
    """The statistics and settings behind the verdict (tests, window means, the run's settings)."""

    def __post_init__(self) -> None:
        if not self.verdict:
            self.verdict = "agrees" if self.agrees else "does not agree"
