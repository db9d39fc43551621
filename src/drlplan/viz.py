"""Pictures: maps, the car's footprint, poses and paths.

Figures are made with matplotlib's object API (``matplotlib.figure.Figure``), not ``pyplot``: they are written
to files without a GUI backend, so this module chooses no backend and leaves pyplot's state alone.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from drlplan.errors import InputError
from drlplan.io.atomic import write_atomic
from drlplan.world.grid import OccupancyGrid

# Occupancy shown as in RViz's "map" scheme: free light, occupied dark, unknown mid grey.
FREE_SHADE, UNKNOWN_SHADE = 0.97, 0.72


def grid_image(grid: OccupancyGrid) -> np.ndarray:
    """A gray-level image (row 0 at the bottom) of the grid: occupancy darkens, unknown is mid grey."""
    data = grid.data.astype(np.float64)
    shade = FREE_SHADE - (FREE_SHADE - 0.05) * np.clip(data, 0, 100) / 100.0
    shade[grid.data < 0] = UNKNOWN_SHADE
    return shade


def draw_map(ax, grid: OccupancyGrid) -> None:
    """Draw the grid (and its exact polygons, if any) in world coordinates."""
    ax.imshow(grid_image(grid), cmap="gray", vmin=0, vmax=1, origin="lower", extent=grid.extent,
              interpolation="nearest")
    for poly in grid.polygons or []:
        ax.add_patch(Polygon(poly, closed=True, facecolor="none", edgecolor="#333333", linewidth=0.8))
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def draw_car(ax, vehicle, pose, color: str, label: str | None = None, alpha: float = 0.35) -> None:
    """Draw the footprint at a pose with an arrow along the heading."""
    x, y, theta = pose
    ax.add_patch(Polygon(vehicle.footprint(x, y, theta), closed=True, facecolor=color, edgecolor=color,
                         alpha=alpha, linewidth=1.2, label=label))
    arrow = 0.8 * vehicle.front
    ax.annotate("", xy=(x + arrow * np.cos(theta), y + arrow * np.sin(theta)), xytext=(x, y),
                arrowprops={"arrowstyle": "->", "color": color, "lw": 1.5})


def _map_figure(grid: OccupancyGrid, dpi: int):
    """A figure 7 inches wide, as tall as the map's aspect asks (within limits), with the map drawn."""
    xmin, xmax, ymin, ymax = grid.extent
    aspect = (ymax - ymin) / max(xmax - xmin, 1e-9)
    fig = Figure(figsize=(7, max(2.5, min(7 * aspect, 12))), dpi=dpi)
    ax = fig.subplots()
    draw_map(ax, grid)
    return fig, ax


def picture_format(out: str | Path) -> str:
    """The picture format ``out``'s suffix names (``png``, ``svg``, ...); an :class:`InputError` naming the
    formats there are otherwise, so that a bad name is refused before the work that makes the picture."""
    formats = Figure().canvas.get_supported_filetypes()
    suffix = Path(out).suffix.lower().lstrip(".")
    if suffix not in formats:
        raise InputError(f"{out}: pictures are written as {', '.join('.' + f for f in sorted(formats))}")
    return suffix


def save_figure(fig, out: str | Path) -> Path:
    """Write ``fig`` to ``out`` atomically, in the format its suffix names (see :func:`picture_format`)."""
    out = Path(out)
    fmt = picture_format(out)
    fig.tight_layout()
    return write_atomic(out, lambda fh: fig.savefig(fh, format=fmt))


def save_map_picture(grid: OccupancyGrid, out: str | Path, *, vehicle=None, start=None, goal=None,
                     title: str | None = None) -> Path:
    """Write a PNG of the map, with the car drawn at ``start`` and ``goal`` when given."""
    fig, ax = _map_figure(grid, dpi=120)
    if vehicle is not None and start is not None:
        draw_car(ax, vehicle, start, "#1f77b4", "start")
    if vehicle is not None and goal is not None:
        draw_car(ax, vehicle, goal, "#2ca02c", "goal")
    if start is not None or goal is not None:
        ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title or Path(grid.source).name, fontsize=10)
    return save_figure(fig, out)


def draw_path(ax, path: np.ndarray, color: str = "#d62728", label: str | None = None, lw: float = 1.8,
              alpha: float = 1.0) -> None:
    """Draw a path (N, 4): solid where it drives forward, dashed in reverse."""
    if path is None or len(path) < 2:
        return
    direction = path[:, 3]
    breaks = np.flatnonzero(direction[1:] != direction[:-1]) + 1
    for k, piece in enumerate(np.split(np.arange(len(path)), breaks)):
        seg = path[piece]
        style = "-" if seg[0, 3] > 0 else "--"
        ax.plot(seg[:, 0], seg[:, 1], style, color=color, lw=lw, alpha=alpha, label=label if k == 0 else None)


def save_plan_picture(grid: OccupancyGrid, vehicle, result, start, goal, out: str | Path,
                      title: str | None = None, footprint_every: float = 1.0) -> Path:
    """Write a PNG of a planning result: map, both search trees, every candidate, the chosen path and the
    footprint along it (one every ``footprint_every`` metres)."""
    fig, ax = _map_figure(grid, dpi=130)
    for tree, color, label in ((result.trees[0], "#9ecae1", "start tree"), (result.trees[1], "#fdae6b", "goal tree")):
        if len(tree) > 1:
            ax.plot(tree[:, 0], tree[:, 1], ".", ms=1.2, color=color, label=label)
    for k, cand in enumerate(result.candidates):
        if cand.path is not result.path:
            draw_path(ax, cand.path, color="#7f7f7f", lw=0.9, alpha=0.7, label="candidates" if k < 2 else None)
    if result.path is not None:
        path = result.path
        dist = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(path[:, 0]), np.diff(path[:, 1])))])
        marks = np.searchsorted(dist, np.arange(0.0, dist[-1], footprint_every))
        for i in marks:
            ax.add_patch(Polygon(vehicle.footprint(*path[i, :3]), closed=True, fill=False, edgecolor="#d62728",
                                 alpha=0.35, linewidth=0.6))
        draw_path(ax, path, label=f"{result.planner} path")
    draw_car(ax, vehicle, start, "#1f77b4", "start")
    draw_car(ax, vehicle, goal, "#2ca02c", "goal")
    ax.legend(loc="upper right", fontsize=7, markerscale=6)
    ax.set_title(title or f"{result.planner}: {result.status}", fontsize=10)
    return save_figure(fig, out)
