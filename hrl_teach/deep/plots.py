r"""Pictures of what a deep Option-Critic agent learned: termination maps, greedy-option maps, option-coloured paths.

The maps come from :meth:`hrl_teach.deep.OptionCriticTrainer.maps` (also ``results().arrays``):
the networks evaluated on a grid of cell centres ``x (nx,)``, ``y (ny,)`` over the maze,
with ``free (ny, nx)`` marking the cells off the walls. Every function draws on the Axes it
is given (a new figure when ``None``) under the maze's walls, in metres, and returns what it
drew on, as :mod:`hrl_teach.envs.render` does::

    maps = trainer.maps()
    plot_greedy_option_map(maps, maze="four_rooms")          # argmax_ω Q_Ω(s, ω), one colour per option
    plot_termination_maps(maps, maze="four_rooms")           # β(s, ω), one panel per option
    plot_option_path(rollout(trainer), maze="four_rooms")    # an episode, coloured by option

Colours are :func:`~hrl_teach.envs.render.option_colors`, so option k has the same colour
in every picture (and in notebook 04's tabular ones).
"""

from __future__ import annotations

import math
from os import PathLike
from typing import Any

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import Colormap, ListedColormap
from matplotlib.image import AxesImage
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from hrl_teach.deep.rollout import Rollout
from hrl_teach.envs.mazes import Maze, resolve_maze
from hrl_teach.envs.render import option_colors, plot_maze, plot_path

__all__ = ["plot_greedy_option_map", "plot_option_path", "plot_termination_maps"]

_TERMINATION_MARKER = {"ls": "", "marker": "o", "ms": 7, "mfc": "none", "mec": "black", "mew": 1.3}


def _maze(maze: str | Maze) -> Maze:
    if isinstance(maze, Maze):
        return maze
    if isinstance(maze, (str, PathLike)):
        return resolve_maze(maze)
    raise TypeError(f"maze must be a maze name, a .json path or a Maze, got {type(maze).__name__}")


def _subplots(n: int, size: float = 4.2) -> np.ndarray:
    import matplotlib.pyplot as plt  # only here: library code does not touch pyplot's state otherwise

    _, axes = plt.subplots(1, n, figsize=(size * n + 1.0, size), squeeze=False, layout="constrained")
    return axes[0]


def _single_axes(ax: Axes | None, figsize: tuple[float, float] = (6.0, 5.0)) -> Axes:
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    _, ax = plt.subplots(figsize=figsize, layout="constrained")
    return ax


def _extent(maps: dict[str, np.ndarray]) -> tuple[float, float, float, float]:
    """Edges of the grid of cell centres ``x``, ``y``."""
    x, y = np.asarray(maps["x"]), np.asarray(maps["y"])
    dx = float(x[1] - x[0]) if x.size > 1 else 1.0
    dy = float(y[1] - y[0]) if y.size > 1 else 1.0
    return (float(x[0]) - dx / 2, float(x[-1]) + dx / 2, float(y[0]) - dy / 2, float(y[-1]) + dy / 2)


def _agent_count(maps: dict[str, np.ndarray], agent: int) -> None:
    for key in ("x", "y", "free", "greedy_option", "termination"):
        if key not in maps:
            raise ValueError(f"maps has no {key!r}; pass trainer.maps() or trainer.results().arrays")
    n = maps["greedy_option"].shape[0]
    if not 0 <= agent < n:
        raise ValueError(f"agent must lie in [0, {n}), got {agent}")


def _draw_map(ax: Axes, maps: dict[str, np.ndarray], values: np.ndarray, maze: Maze, **imshow: Any) -> AxesImage:
    """``values (ny, nx)`` as an image under the maze's walls, masked off the free space."""
    masked = np.ma.masked_where(~np.asarray(maps["free"], dtype=bool), values)
    image = ax.imshow(masked, origin="lower", extent=_extent(maps), interpolation="nearest", zorder=0, **imshow)
    plot_maze(maze, ax, show_start=False, show_goal=True, legend=False)
    return image


def plot_greedy_option_map(
    maps: dict[str, np.ndarray],
    agent: int = 0,
    *,
    maze: str | Maze,
    ax: Axes | None = None,
    arrows: bool = True,
    arrow_spacing: float = 0.5,
    cmap: str | Colormap = "tab10",
    legend: bool = True,
    title: str | None = None,
) -> Axes:
    """Each free cell coloured by the greedy option ``argmax_ω Q_Ω(s, ω)``: the option the policy over options picks.

    With ``arrows``, an arrow every ``arrow_spacing`` metres along that option's most likely
    action (``maps["greedy_action"]``). The legend lists every option with its colour and the
    share of the free cells where it is greedy.
    """
    _agent_count(maps, agent)
    maze = _maze(maze)
    ax = _single_axes(ax)
    greedy = np.asarray(maps["greedy_option"][agent])
    n_options = int(maps["termination"].shape[1])
    colours = option_colors(n_options, cmap)
    values = np.where(greedy >= 0, greedy, 0).astype(float)
    _draw_map(ax, maps, values, maze, cmap=ListedColormap(colours), vmin=-0.5, vmax=n_options - 0.5)
    if arrows and "greedy_action" in maps:
        x, y = np.asarray(maps["x"]), np.asarray(maps["y"])
        step = max(1, round(arrow_spacing / float(x[1] - x[0]))) if x.size > 1 else 1
        rows, cols = np.arange(step // 2, y.size, step), np.arange(step // 2, x.size, step)
        rr, cc = np.meshgrid(rows, cols, indexing="ij")
        keep = greedy[rr, cc] >= 0
        rr, cc = rr[keep], cc[keep]
        action = np.asarray(maps["greedy_action"][agent])[greedy[rr, cc], rr, cc]
        angle = action * (math.pi / 4)
        ax.quiver(
            x[cc], y[rr], np.cos(angle), np.sin(angle), color="black", alpha=0.7, pivot="mid",
            scale=1.0 / (0.6 * step * float(x[1] - x[0])) if x.size > 1 else 1.0, scale_units="xy",
            width=0.004, zorder=4,
        )  # fmt: skip
    if legend:
        free = greedy >= 0
        share = [float((greedy[free] == w).mean()) if free.any() else 0.0 for w in range(n_options)]
        handles = [Patch(color=colours[w], label=f"option {w} ({share[w]:.0%})") for w in range(n_options)]
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), frameon=False, fontsize="small")
    ax.set_title(title if title is not None else "greedy option argmax_ω Q_Ω(s, ω)")
    return ax


def plot_termination_maps(
    maps: dict[str, np.ndarray],
    agent: int = 0,
    *,
    maze: str | Maze,
    axes: Any = None,
    cmap: str | Colormap = "viridis",
    outline_greedy: bool = True,
    colorbar: bool = True,
) -> np.ndarray:
    """One panel per option: its termination probability ``β(s, ω)`` on a shared 0–1 scale.

    With ``outline_greedy``, a white line around the region where the option is the greedy
    one (where it would be chosen, and where its β matters most). Returns the Axes, one per
    option (``axes`` may be given: as many Axes as options).
    """
    _agent_count(maps, agent)
    maze = _maze(maze)
    beta = np.asarray(maps["termination"][agent])
    n_options = beta.shape[0]
    axes = _subplots(n_options) if axes is None else np.asarray(axes, dtype=object).ravel()
    if len(axes) != n_options:
        raise ValueError(f"need one Axes per option: {n_options}, got {len(axes)}")
    greedy = np.asarray(maps["greedy_option"][agent])
    free = np.asarray(maps["free"], dtype=bool)
    cmap = matplotlib.colormaps[cmap] if isinstance(cmap, str) else cmap
    image = None
    for w, ax in enumerate(axes):
        image = _draw_map(ax, maps, beta[w], maze, cmap=cmap, vmin=0.0, vmax=1.0)
        region = (greedy == w).astype(float)
        if outline_greedy and 0.0 < region.sum() < region.size:
            ax.contour(maps["x"], maps["y"], region, levels=[0.5], colors="white", linewidths=1.2, zorder=2)
        mean = float(beta[w][free].mean()) if free.any() else math.nan
        ax.set_title(f"option {w}: β(s, ω), mean {mean:.2f}")
        if w > 0:
            ax.set_ylabel("")
    if colorbar and image is not None:
        axes[0].get_figure().colorbar(image, ax=list(axes), shrink=0.85, label="termination probability β(s, ω)")
    return axes


def plot_option_path(
    path: Rollout,
    *,
    maze: str | Maze,
    ax: Axes | None = None,
    mark_terminations: bool = True,
    cmap: str | Colormap = "tab10",
    title: str | None = None,
) -> Axes:
    """An episode (a :class:`~hrl_teach.deep.rollout.Rollout`) over the maze, each step coloured by its option.

    Uses :func:`~hrl_teach.envs.render.plot_path` (a dot at the start, a cross at the end);
    ``mark_terminations`` circles every point where an option ended (after which the policy
    over options chose again, perhaps the same option). The title counts steps, terminations
    and option switches.
    """
    if not isinstance(path, Rollout):
        raise TypeError(f"path must be a Rollout (hrl_teach.deep.rollout.rollout), got {type(path).__name__}")
    maze = _maze(maze)
    ax = _single_axes(ax)
    plot_maze(maze, ax, show_start=True, show_goal=True, legend=False)
    plot_path(ax, path.positions, path.options, n_options=path.n_options, cmap=cmap)
    handles = list(ax.get_legend().legend_handles) if ax.get_legend() is not None else []
    if mark_terminations:
        points = path.termination_points
        ax.plot(points[:, 0], points[:, 1], zorder=7, label="option ended", **_TERMINATION_MARKER)
        handles.append(Line2D([], [], label=f"option ended ({len(points)})", **_TERMINATION_MARKER))
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), frameon=False, fontsize="small")
    if title is None:
        end = "goal" if path.reached_goal else ("step limit" if path.truncated else "stopped")
        switches = int(path.switches.sum())
        title = f"{path.length} steps to the {end}: {path.n_terminations} terminations, {switches} option switches"
    ax.set_title(title)
    return ax
