"""Where a reproduction writes its figure.

Every reproduction (the classic ones, the paper's experiments) draws a
:class:`matplotlib.figure.Figure`, writes it with :func:`save_figure` and returns a
:class:`~hrl_teach.experiments.result.Reproduction` whose ``path`` is the PNG. With
``outdir=None`` the PNG goes to :func:`~hrl_teach.paths.default_figures_dir`.
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

from hrl_teach.paths import default_figures_dir

__all__ = ["default_figures_dir", "save_figure"]

_DPI = 120


def save_figure(figure: Figure, outdir: str | Path | None, name: str) -> Path:
    """Write ``figure`` as ``outdir/name`` (the folder is created; ``None``: :func:`default_figures_dir`)."""
    folder = default_figures_dir() if outdir is None else Path(outdir)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    figure.savefig(path, dpi=_DPI, bbox_inches="tight")
    figure.clear()
    return path
