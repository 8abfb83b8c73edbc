"""Where the library writes by default: the source checkout's folders when it runs from one.

:func:`checkout_root` is the one place that decides whether the package runs from a source
checkout (a folder with ``pyproject.toml`` above ``hrl_teach/``); figures and results go
there, so notebooks opened in any folder share them. Installed elsewhere, they go to the
current directory.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["checkout_root", "default_figures_dir", "results_root"]

_PACKAGE_PARENT = Path(__file__).resolve().parent.parent


def checkout_root() -> Path | None:
    """The source checkout holding this package, or None when it is installed (no ``pyproject.toml`` beside it)."""
    return _PACKAGE_PARENT if (_PACKAGE_PARENT / "pyproject.toml").exists() else None


def default_figures_dir() -> Path:
    """``figures/`` of the source checkout when run from one, else ``./hrl_teach_figures``."""
    root = checkout_root()
    return root / "figures" if root is not None else Path.cwd() / "hrl_teach_figures"


def results_root() -> Path:
    """Where experiments keep their runs: ``$HRL_TEACH_RESULTS`` if set, else ``results/`` of the source
    checkout when run from one, else ``./results``."""
    if os.environ.get("HRL_TEACH_RESULTS"):
        return Path(os.environ["HRL_TEACH_RESULTS"])
    root = checkout_root()
    return root / "results" if root is not None else Path.cwd() / "results"
