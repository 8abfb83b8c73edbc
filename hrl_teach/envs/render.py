"""Pictures of the worlds: continuous mazes, the robot and its lidar, paths coloured by option, gridworlds.

Everything here uses matplotlib's object-oriented API. Each ``plot_*`` function draws on
the Axes it is given (or on a new one from ``plt.subplots`` when ``ax`` is ``None``) and
returns that Axes, so pictures compose::

    ax = plot_maze(get_maze("four_rooms"))
    plot_path(ax, positions, options)        # an episode, each step coloured by its option
    plot_robot(ax, positions[-1], heading)

Conventions
-----------
* **Continuous mazes** are drawn in metres, x east, y north, equal aspect (docs/paper_setup.md §1).
* **Gridworlds** draw cell ``(row, col)`` at ``x = col``, ``y = −row``: row 0 is the
  northern (top) row and north is up, so an action's move ``(Δeast, Δnorth)`` is also its
  arrow ``(Δx, Δy)`` on the picture. The y tick labels show the row numbers.
* :func:`render_rgb` is the off-screen renderer behind Gymnasium's
  ``render_mode="rgb_array"``. It draws a maze once per ``(maze, size)``, keeps the
  pixels, and per frame only restores them and draws the robot, lidar and path on top
  ("blitting"), which is several times faster than redrawing the figure. The cache is
  shared by all callers in a process and is not thread-safe.
* :func:`draw_maze_figures` writes the maze pictures of ``figures/``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.colors import Colormap, ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, FancyArrow, Rectangle
from matplotlib.ticker import FuncFormatter, MaxNLocator

from hrl_teach.envs import kernels
from hrl_teach.envs.mazes import MAZE_NAMES, Maze, get_maze
from hrl_teach.errors import UserError

__all__ = [
    "ROBOT_RADIUS",
    "draw_maze_figures",
    "option_colors",
    "plot_greedy_arrows",
    "plot_grid",
    "plot_grid_values",
    "plot_lidar",
    "plot_maze",
    "plot_path",
    "plot_robot",
    "render_rgb",
    "rgb_pixel",
]

#: Body radius of the original robot, metres (drawn only; the simulated robot is a point).
ROBOT_RADIUS = 0.3086

WALL_COLOR = "#222222"
FREE_COLOR = "#f4f4f0"
START_COLOR = "tab:green"
GOAL_COLOR = "tab:orange"
ROBOT_COLOR = "tab:blue"
LIDAR_COLOR = "tab:red"

_WALL_WIDTH = 3.0  # points
_START_PAD = 0.4  # half-side of the square drawn at the start, metres (it shows around the robot)
_MARGIN = 0.03  # fraction of the arena's span left around it
_FIGURE_DPI = 120


# =========================================================================== helpers
def _new_axes(ax: Axes | None, figsize: tuple[float, float] = (6.0, 5.0)) -> Axes:
    """The given Axes, or a fresh one on a new pyplot figure (so notebooks show it)."""
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt  # only here: library code never touches pyplot's state otherwise

    _, ax = plt.subplots(figsize=figsize)
    return ax


def _legend_outside(ax: Axes, **kwargs: Any) -> None:
    """A legend to the right of the Axes, where it covers nothing."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, frameon=False, **kwargs)


def option_colors(n_options: int, cmap: str | Colormap = "tab10") -> np.ndarray:
    """``(n_options, 4)`` RGBA colours, one per option.

    A qualitative (listed) colour map with enough entries gives its first ``n_options``
    colours, so option 0 is always the same colour; any other map is sampled evenly.
    """
    if n_options < 1:
        raise UserError(f"n_options must be at least 1, got {n_options}")
    cmap = matplotlib.colormaps[cmap] if isinstance(cmap, str) else cmap
    if isinstance(cmap, ListedColormap) and cmap.N >= n_options and cmap.N <= 20:
        return np.asarray(cmap(np.arange(n_options)))
    return np.asarray(cmap(np.linspace(0.0, 1.0, n_options)))


# =========================================================================== continuous maze
def _arena_rectangle(ax: Axes, maze: Maze) -> Rectangle:
    """The arena as a rectangle in ``ax``'s data coordinates (a clip path)."""
    x_min, x_max, y_min, y_max = maze.arena
    return Rectangle((x_min, y_min), x_max - x_min, y_max - y_min, transform=ax.transData)


def _compass(heading: float) -> str:
    """``"north (90°)"`` for a heading on the 8-point compass, else ``"123.4°"``."""
    degrees = math.degrees(heading) % 360.0
    names = ("east", "north-east", "north", "north-west", "west", "south-west", "south", "south-east")
    k = round(degrees / 45.0)
    if abs(degrees - 45.0 * k) < 1e-6:
        return f"{names[k % 8]} ({degrees:g}°)"
    return f"{degrees:.1f}°"


def _maze_artists(
    ax: Axes, maze: Maze, *, show_start: bool, show_goal: bool, show_place_cells: bool, place_cell_alpha: float = 0.5
) -> None:
    """Walls, start, goal region and place cells of ``maze`` on ``ax``, limits and aspect set."""
    segments = maze.segments.reshape(-1, 2, 2)
    walls = LineCollection(
        segments, colors=WALL_COLOR, linewidths=_WALL_WIDTH, capstyle="round", zorder=3, label="walls"
    )
    ax.add_collection(walls)
    if show_place_cells:
        xs, ys = maze.place_cell_axes
        gx, gy = np.meshgrid(xs, ys)
        ax.scatter(
            gx.ravel(),
            gy.ravel(),
            s=3,
            color="0.45",
            alpha=place_cell_alpha,
            linewidths=0,
            zorder=1,
            label=f"place-cell centres ({len(xs)} × {len(ys)})",
        )
    if show_goal:
        region = Circle(
            maze.goal,
            maze.goal_radius,
            facecolor=GOAL_COLOR,
            edgecolor=GOAL_COLOR,
            alpha=0.25,
            zorder=2,
            label=f"goal region (r = {maze.goal_radius:g} m)",
        )
        ax.add_patch(region)
        region.set_clip_path(_arena_rectangle(ax, maze))  # the part outside the arena cannot be reached
        ax.plot(
            *maze.goal, marker="*", markersize=13, color=GOAL_COLOR, mec="0.2", mew=0.6, ls="", zorder=6, label="goal"
        )
    if show_start:
        side = 2.0 * _START_PAD
        pad = Rectangle(
            (maze.start[0] - side / 2, maze.start[1] - side / 2),
            side,
            side,
            facecolor=START_COLOR,
            edgecolor=START_COLOR,
            alpha=0.35,
            linewidth=1.5,
            zorder=2,
            label="start",
        )
        ax.add_patch(pad)
        ax.plot(*maze.start, marker="+", markersize=8, color=START_COLOR, mew=1.5, ls="", zorder=2)
    x_min, x_max, y_min, y_max = maze.arena
    pad = _MARGIN * max(x_max - x_min, y_max - y_min)
    ax.set_xlim(x_min - pad, x_max + pad)
    ax.set_ylim(y_min - pad, y_max + pad)
    ax.set_aspect("equal")


def plot_maze(
    maze: Maze,
    ax: Axes | None = None,
    *,
    show_start: bool = True,
    show_goal: bool = True,
    show_place_cells: bool = False,
    legend: bool = True,
) -> Axes:
    """Draw a continuous maze: walls (arena edges included), start, goal and its region.

    The goal is a star inside a translucent disc of radius ``maze.goal_radius`` (the
    episode ends once the robot is inside it), clipped to the arena; the start is a
    translucent green square 0.8 m a side, so it shows around a robot standing on it.
    ``show_place_cells`` adds the place-cell centres as small grey dots. Axes in metres,
    title the maze's name, legend to the right (``legend=False`` leaves it out).
    """
    ax = _new_axes(ax)
    _maze_artists(ax, maze, show_start=show_start, show_goal=show_goal, show_place_cells=show_place_cells)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(maze.name)
    if legend:
        _legend_outside(ax)
    return ax


def _robot_artists(
    ax: Axes, position: Sequence[float], heading: float, *, color: Any, radius: float, label: str | None
) -> list[Artist]:
    """Add the robot's body and heading arrow to ``ax``; returns them."""
    x, y = float(position[0]), float(position[1])
    body = Circle((x, y), radius, facecolor=color, edgecolor="0.1", linewidth=1.0, alpha=0.9, zorder=7, label=label)
    length = 1.6 * radius
    arrow = FancyArrow(
        x,
        y,
        length * math.cos(heading),
        length * math.sin(heading),
        width=0.22 * radius,
        head_width=0.7 * radius,
        head_length=0.6 * radius,
        length_includes_head=True,
        facecolor="white",
        edgecolor="0.1",
        linewidth=0.8,
        zorder=8,
    )
    ax.add_patch(body)
    ax.add_patch(arrow)
    return [body, arrow]


def plot_robot(
    ax: Axes,
    position: Sequence[float],
    heading: float,
    *,
    color: Any = ROBOT_COLOR,
    radius: float = ROBOT_RADIUS,
    label: str | None = None,
) -> Axes:
    """Draw the robot at ``position`` (metres): a disc of ``radius`` and an arrow along ``heading`` (radians).

    The default radius is the original robot's body (0.3086 m); the simulated robot is a
    point at the disc's centre.
    """
    _robot_artists(ax, position, heading, color=color, radius=radius, label=label)
    return ax


def _ray_ends(position: Sequence[float], heading: float, ranges: np.ndarray) -> np.ndarray:
    """``(n, 2)`` end points of lidar rays: ray ``i`` at ``heading + 2π·i/n``, length ``ranges[i]``."""
    n = ranges.shape[0]
    angles = heading + 2.0 * np.pi * np.arange(n) / n
    return np.column_stack(
        [position[0] + ranges * np.cos(angles), position[1] + ranges * np.sin(angles)],
    )


def _lidar_artists(
    ax: Axes,
    position: Sequence[float],
    heading: float,
    ranges: Any,
    *,
    max_range: float | None,
    color: Any,
    label: str | None,
) -> list[Artist]:
    """Add lidar rays and their hit points to ``ax``; returns them."""
    ranges = np.asarray(ranges, dtype=float)
    if ranges.ndim != 1 or ranges.size == 0:
        raise UserError(f"ranges must be a non-empty 1-D array of metres, got shape {ranges.shape}")
    ends = _ray_ends(position, heading, ranges)
    origin = np.broadcast_to(np.asarray(position, dtype=float)[:2], ends.shape)
    rays = LineCollection(
        np.stack([origin, ends], axis=1), colors=color, linewidths=0.7, alpha=0.45, zorder=4, label=label
    )
    ax.add_collection(rays)
    limit = np.inf if max_range is None else float(max_range)
    hit = np.isfinite(ranges) & (ranges < limit)
    (dots,) = ax.plot(ends[hit, 0], ends[hit, 1], ls="", marker="o", markersize=2.5, color=color, zorder=5)
    return [rays, dots]


def plot_lidar(
    ax: Axes,
    position: Sequence[float],
    heading: float,
    ranges: Any,
    *,
    max_range: float | None = None,
    color: Any = LIDAR_COLOR,
    label: str | None = None,
) -> Axes:
    """Draw lidar rays from ``position``: ray ``i`` at ``heading + 2π·i/len(ranges)``, ``ranges[i]`` metres long.

    Rays that hit a wall (``range < max_range``) end in a dot; rays that saw nothing
    stop at ``max_range`` without one. With ``max_range=None`` every finite range is a hit.
    """
    _lidar_artists(ax, position, heading, ranges, max_range=max_range, color=color, label=label)
    return ax


def _validated_path(positions: Any, options: Any, n_options: int | None) -> tuple[np.ndarray, np.ndarray | None, int]:
    """Positions as ``(T, 2)`` floats and options as one int per segment, or ``None``; plus ``n_options``."""
    positions = np.asarray(positions, dtype=float)
    if positions.ndim != 2 or positions.shape[1] != 2:
        raise UserError(f"positions must have shape (T, 2) in metres, got {positions.shape}")
    if options is None:
        return positions, None, 0
    options = np.asarray(options)
    t = positions.shape[0]
    if options.ndim != 1 or options.shape[0] not in (t - 1, t):
        raise UserError(
            f"options must give one option per segment (T − 1 = {t - 1}) or per point (T = {t}), "
            f"got shape {options.shape}"
        )
    if options.size and (not np.issubdtype(options.dtype, np.integer) or options.min() < 0):
        raise UserError("options must be non-negative integers (the option active on each step)")
    options = options[: max(t - 1, 0)].astype(int)  # per point: segment i is driven by the option at point i
    inferred = int(options.max()) + 1 if options.size else 1
    if n_options is None:
        n_options = inferred
    elif n_options < inferred:
        raise UserError(f"n_options = {n_options} but the path uses option {inferred - 1}")
    return positions, options, n_options


def _path_artists(
    ax: Axes,
    positions: np.ndarray,
    options: np.ndarray | None,
    n_options: int,
    *,
    cmap: str | Colormap,
    color: Any,
    label: str | None,
    linewidth: float = 2.2,
) -> tuple[list[Artist], list[Artist]]:
    """Add a path to ``ax``; returns ``(artists, legend_handles)``."""
    artists: list[Artist] = []
    handles: list[Artist] = []
    if positions.shape[0] == 0:
        return artists, handles
    if options is None:
        line_color = color if color is not None else option_colors(1, cmap)[0]
        (line,) = ax.plot(positions[:, 0], positions[:, 1], color=line_color, lw=linewidth, zorder=5, label=label)
        artists.append(line)
        handles.append(line)
        end_color = line_color
    else:
        palette = option_colors(n_options, cmap)
        segments = np.stack([positions[:-1], positions[1:]], axis=1)
        lines = LineCollection(segments, colors=palette[options], linewidths=linewidth, capstyle="round", zorder=5)
        ax.add_collection(lines)
        artists.append(lines)
        for k in np.unique(options):
            handles.append(Line2D([], [], color=palette[k], lw=linewidth, label=f"option {k}"))
        end_color = "0.2"
    (first,) = ax.plot(*positions[0], marker="o", ms=6, color=end_color, mec="white", mew=0.8, ls="", zorder=6)
    (last,) = ax.plot(*positions[-1], marker="X", ms=8, color=end_color, mec="white", mew=0.8, ls="", zorder=6)
    artists += [first, last]
    return artists, handles


def plot_path(
    ax: Axes,
    positions: Any,
    options: Any = None,
    *,
    n_options: int | None = None,
    cmap: str | Colormap = "tab10",
    label: str | None = None,
    color: Any = None,
) -> Axes:
    """Draw a path of positions ``(T, 2)`` (metres), a dot at its start and a cross at its end.

    With ``options`` — one int per segment (``T − 1``) or per point (``T``; segment ``i``
    then takes the option at point ``i``, the one that chose the move) — each segment is
    coloured by its option, the colours from :func:`option_colors` (``n_options`` of
    them, default ``max(options) + 1``), with a legend entry ``"option k"`` per option the
    path uses; ``label`` becomes the legend's title. Without options it is one line of
    ``color`` (default: the colour map's first), in the legend when ``label`` is given.
    """
    positions, options, n_options = _validated_path(positions, options, n_options)
    _, handles = _path_artists(ax, positions, options, n_options, cmap=cmap, color=color, label=label)
    if options is not None:
        ax.legend(handles=handles, title=label, loc="best", fontsize="small")
    elif label is not None:
        ax.legend(loc="best", fontsize="small")
    return ax


# =========================================================================== rgb_array
@dataclass
class _Stage:
    """A maze drawn once off-screen: the figure, its Axes and the saved background pixels."""

    figure: Figure
    canvas: FigureCanvasAgg
    ax: Axes
    background: Any
    shape: tuple[int, int]


def _checked_size(size: Sequence[int]) -> tuple[int, int]:
    """``size`` as ``(width, height)`` positive ints."""
    try:
        width, height = (int(v) for v in size)
    except (TypeError, ValueError, OverflowError):
        raise UserError(f"size must be (width, height) in pixels, got {size!r}") from None
    if width < 16 or height < 16:
        raise UserError(f"size must be at least 16 × 16 pixels, got {size!r}")
    if width > 8192 or height > 8192:
        raise UserError(f"size must be at most 8192 × 8192 pixels, got {size!r}")
    return width, height


@lru_cache(maxsize=16)
def _stage(maze: Maze, size: tuple[int, int]) -> _Stage:
    """Draw ``maze`` full-bleed on an off-screen ``size`` canvas once, and keep its pixels."""
    width, height = size
    dpi = 100.0
    # The canvas truncates width·dpi to an int; the tiny excess guards against 399.99999 → 399.
    figure = Figure(figsize=((width + 1e-3) / dpi, (height + 1e-3) / dpi), dpi=dpi, facecolor="white")
    canvas = FigureCanvasAgg(figure)
    ax = figure.add_axes((0.0, 0.0, 1.0, 1.0))
    _maze_artists(ax, maze, show_start=True, show_goal=True, show_place_cells=False)
    ax.set_axis_off()
    canvas.draw()
    shape = (height, width)
    drawn = np.asarray(canvas.buffer_rgba()).shape[:2]
    if drawn != shape:  # pragma: no cover - a matplotlib rounding change would land here
        raise RuntimeError(f"off-screen canvas is {drawn}, expected {shape}")
    return _Stage(figure, canvas, ax, canvas.copy_from_bbox(figure.bbox), shape)


def rgb_pixel(maze: Maze, points: Any, *, size: Sequence[int] = (400, 400)) -> np.ndarray:
    """Pixel ``(row, col)`` of each point ``(x, y)`` (metres) in :func:`render_rgb`'s picture of ``maze``.

    ``points`` is ``(2,)`` or ``(N, 2)``; the result has the same shape, as ints.
    Row 0 is the top of the picture. Useful to annotate frames, and to test the renderer.
    """
    stage = _stage(maze, _checked_size(size))
    pts = np.asarray(points, dtype=float)
    display = stage.ax.transData.transform(pts.reshape(-1, 2))
    rows = stage.shape[0] - display[:, 1]
    cols = display[:, 0]
    pix = np.floor(np.column_stack([rows, cols])).astype(int)
    return pix.reshape(pts.shape)


def render_rgb(
    maze: Maze,
    position: Sequence[float],
    heading: float,
    *,
    lidar: Any = None,
    path: Any = None,
    size: Sequence[int] = (400, 400),
    lidar_range: float | None = None,
    options: Any = None,
) -> np.ndarray:
    """One frame as a ``uint8`` array of shape ``(height, width, 3)``, for ``render_mode="rgb_array"``.

    Draws the maze (walls, start, goal region), the robot at ``position`` facing
    ``heading``, and optionally its ``lidar`` ranges (hits where ``range < lidar_range``)
    and the ``path`` so far (``(T, 2)``, coloured by ``options`` as in :func:`plot_path`).
    ``size`` is ``(width, height)`` in pixels. The maze is drawn once per ``(maze, size)``
    and cached; each frame restores those pixels and draws only what moves.
    """
    stage = _stage(maze, _checked_size(size))
    stage.canvas.restore_region(stage.background)
    ax = stage.ax
    added: list[Artist] = []
    try:
        if path is not None:
            positions, opts, n_opts = _validated_path(path, options, None)
            added += _path_artists(ax, positions, opts, n_opts, cmap="tab10", color=None, label=None)[0]
        if lidar is not None:
            added += _lidar_artists(ax, position, heading, lidar, max_range=lidar_range, color=LIDAR_COLOR, label=None)
        added += _robot_artists(ax, position, heading, color=ROBOT_COLOR, radius=ROBOT_RADIUS, label=None)
        for artist in added:
            ax.draw_artist(artist)
        frame = np.asarray(stage.canvas.buffer_rgba())[:, :, :3].copy()
    finally:
        for artist in added:
            artist.remove()
    return frame


# =========================================================================== gridworld
def _grid_shape(grid: Any) -> tuple[int, int]:
    free = np.asarray(grid.free, dtype=bool)
    if free.ndim != 2:
        raise UserError(f"grid.free must be a 2-D (rows, cols) bool array, got shape {free.shape}")
    return free.shape


def _grid_xy(cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Picture coordinates of cells ``(row, col)``: ``x = col``, ``y = −row`` (north up)."""
    cells = np.asarray(cells, dtype=int).reshape(-1, 2)
    return cells[:, 1].astype(float), -cells[:, 0].astype(float)


def _grid_axes(ax: Axes, grid: Any) -> None:
    """Limits, aspect, row-numbered y ticks and faint cell boundaries for ``grid``."""
    n_rows, n_cols = _grid_shape(grid)
    ax.set_xlim(-0.5, n_cols - 0.5)
    ax.set_ylim(-n_rows + 0.5, 0.5)
    ax.set_aspect("equal")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda y, _pos: f"{-y + 0.0:g}"))
    ax.set_xticks(np.arange(n_cols + 1) - 0.5, minor=True)
    ax.set_yticks(-np.arange(n_rows + 1) + 0.5, minor=True)
    ax.grid(which="minor", color="0.6", linewidth=0.4, alpha=0.5)
    ax.tick_params(which="minor", length=0)
    ax.set_xlabel("column (east →)")
    ax.set_ylabel("row (north ↑)")
    ax.set_title(str(getattr(grid, "name", "")))


def _grid_extent(grid: Any) -> tuple[float, float, float, float]:
    n_rows, n_cols = _grid_shape(grid)
    return (-0.5, n_cols - 0.5, -n_rows + 0.5, 0.5)


def _goal_and_start(ax: Axes, grid: Any, *, filled: bool = True) -> None:
    """Mark the goal cells (stars) and the start cell (hollow square) of ``grid``."""
    goals = np.asarray(grid.goal_states, dtype=int).reshape(-1)
    if goals.size:
        gx, gy = _grid_xy(np.asarray(grid.cells)[goals])
        ax.plot(
            gx,
            gy,
            ls="",
            marker="*",
            ms=12,
            mfc=GOAL_COLOR if filled else "none",
            mec="0.2" if filled else "white",
            mew=0.8,
            zorder=5,
            label="goal",
        )
    start = getattr(grid, "start_cell", None)
    if start is not None:
        sx, sy = _grid_xy(np.asarray(start))
        ax.plot(sx, sy, ls="", marker="s", ms=10, mfc="none", mec=START_COLOR, mew=2.0, zorder=5, label="start")


def plot_grid(grid: Any, ax: Axes | None = None, *, legend: bool = True) -> Axes:
    """Draw a gridworld: walls dark, free cells light, goal cells as stars, the start as a hollow square.

    ``grid`` needs ``free`` (rows, cols) bool (row 0 north, col 0 west), ``cells``
    (S, 2) ``(row, col)`` per state, ``goal_states``, ``start_cell`` (or ``None``) and
    ``name``. Cell ``(row, col)`` is drawn at ``x = col``, ``y = −row``, so north is up.
    """
    ax = _new_axes(ax)
    free = np.asarray(grid.free, dtype=bool)
    walls = ListedColormap([WALL_COLOR, FREE_COLOR])
    ax.imshow(free.astype(float), cmap=walls, vmin=0, vmax=1, origin="upper", extent=_grid_extent(grid), zorder=0)
    _goal_and_start(ax, grid)
    _grid_axes(ax, grid)
    if legend:
        _legend_outside(ax)
    return ax


def plot_grid_values(
    grid: Any,
    values: Any,
    ax: Axes | None = None,
    *,
    cmap: str | Colormap = "viridis",
    colorbar: bool = True,
    label: str = "value",
) -> Axes:
    """Paint one number per state (``values``, shape ``(S,)``) on the free cells; walls stay dark.

    State ``s`` colours cell ``grid.cells[s]``; goal cells get a hollow star. A colourbar
    titled ``label`` is added unless ``colorbar=False``.
    """
    ax = _new_axes(ax)
    values = np.asarray(values, dtype=float)
    cells = np.asarray(grid.cells, dtype=int)
    if values.shape != (cells.shape[0],):
        raise UserError(f"values must have one entry per state, shape ({cells.shape[0]},), got {values.shape}")
    n_rows, n_cols = _grid_shape(grid)
    image = np.full((n_rows, n_cols), np.nan)
    image[cells[:, 0], cells[:, 1]] = values
    painted = np.ma.masked_invalid(image)
    cmap = (matplotlib.colormaps[cmap] if isinstance(cmap, str) else cmap).with_extremes(bad=WALL_COLOR)
    im = ax.imshow(painted, cmap=cmap, origin="upper", extent=_grid_extent(grid), interpolation="nearest", zorder=0)
    _goal_and_start(ax, grid, filled=False)
    _grid_axes(ax, grid)
    if colorbar:
        ax.get_figure().colorbar(im, ax=ax, label=label, shrink=0.85)
    return ax


def plot_greedy_arrows(grid: Any, q: Any, ax: Axes | None = None, *, color: Any = "black") -> Axes:
    """An arrow in every non-goal state along its greedy action ``argmax_a q[s, a]`` (ties: the first).

    ``q`` has shape ``(S, A)``; the arrow of action ``a`` points along
    ``grid.action_vectors[a]`` = ``(Δeast, Δnorth)``, drawn with unit length (diagonal
    moves are not longer). With ``ax=None`` the grid is drawn first with :func:`plot_grid`.
    """
    q = np.asarray(q, dtype=float)
    cells = np.asarray(grid.cells, dtype=int)
    vectors = np.asarray(grid.action_vectors, dtype=float)
    if q.shape != (cells.shape[0], vectors.shape[0]):
        raise UserError(f"q must have shape (S, A) = ({cells.shape[0]}, {vectors.shape[0]}), got {q.shape}")
    if ax is None:
        ax = plot_grid(grid)
    states = np.setdiff1d(np.arange(cells.shape[0]), np.asarray(grid.goal_states, dtype=int))
    moves = vectors[np.argmax(q[states], axis=1)]
    norms = np.linalg.norm(moves, axis=1, keepdims=True)
    unit = np.divide(moves, norms, out=np.zeros_like(moves), where=norms > 0)
    x, y = _grid_xy(cells[states])
    ax.quiver(
        x - 0.3 * unit[:, 0],
        y - 0.3 * unit[:, 1],
        unit[:, 0],
        unit[:, 1],
        angles="xy",
        scale_units="xy",
        scale=1 / 0.6,
        width=0.006,
        headwidth=4,
        color=color,
        zorder=6,
    )
    return ax


# =========================================================================== figures
def _maze_figure(maze: Maze, *, n_rays: int = 64, lidar_range: float = 12.0) -> Figure:
    """The picture of one maze: walls, start, goal, faint place cells, the robot at the start with its lidar."""
    figure = Figure(figsize=(7.2, 5.2), dpi=_FIGURE_DPI)
    ax = figure.add_subplot()
    _maze_artists(ax, maze, show_start=True, show_goal=True, show_place_cells=True, place_cell_alpha=0.35)
    ranges = kernels.cast_rays(
        maze.start[0], maze.start[1], maze.start_heading, lidar_range, maze.segments, np.empty(n_rays)
    )
    plot_lidar(ax, maze.start, maze.start_heading, ranges, max_range=lidar_range, label=f"lidar ({n_rays} rays)")
    plot_robot(ax, maze.start, maze.start_heading, label=f"robot at start, heading {_compass(maze.start_heading)}")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{maze.name}\n{maze.description}" if maze.description else maze.name, fontsize=10)
    _legend_outside(ax, fontsize="small")
    figure.tight_layout()
    return figure


def _grid_figure() -> Figure | None:
    """``GridMaze.classic_four_rooms()`` drawn with :func:`plot_grid`, or ``None`` while it does not exist."""
    try:
        from hrl_teach.envs.grid import GridMaze

        grid = GridMaze.classic_four_rooms()
    except (ImportError, AttributeError):
        return None
    figure = Figure(figsize=(6.4, 5.2), dpi=_FIGURE_DPI)
    ax = figure.add_subplot()
    plot_grid(grid, ax)
    figure.tight_layout()
    return figure


def draw_maze_figures(outdir: str | Path) -> list[Path]:
    """Write ``maze_<name>.png`` for each paper maze (and the classic four-rooms gridworld) into ``outdir``.

    Each continuous maze shows its walls, start, goal region, faint place-cell centres and
    the robot at the start with its lidar (64 rays, 12 m, from :func:`kernels.cast_rays`).
    ``maze_classic_four_rooms.png`` comes from ``GridMaze.classic_four_rooms()`` and is
    skipped while that does not exist. Returns the paths written. The figures are plain
    :class:`~matplotlib.figure.Figure` objects, never registered with pyplot, so nothing is
    left open.
    """
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    figures: list[tuple[str, Figure]] = [(name, _maze_figure(get_maze(name))) for name in MAZE_NAMES]
    grid_figure = _grid_figure()
    if grid_figure is not None:
        figures.append(("classic_four_rooms", grid_figure))
    written = []
    for name, figure in figures:
        path = outdir / f"maze_{name}.png"
        figure.savefig(path, dpi=_FIGURE_DPI, bbox_inches="tight")
        figure.clear()
        written.append(path)
    return written
