"""Pictures of a navigation run: the true world (grey), the costmap as the robot saw it (red), the global
route (purple, dotted), the local path (orange; dashed in reverse), the scan's echoes (blue dots), the car's
footprint and its trail. :func:`save_run_plot` draws the last cycle, :func:`save_run_gif` the run."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from drlplan.nav.runner import Frame
from drlplan.sim.config import SimConfig
from drlplan.viz import save_figure
from drlplan.world.scenarios import Scenario

MAX_GIF_FRAMES = 80


def _draw(ax, scenario: Scenario, run: dict, frame: Frame) -> None:
    from drlplan.viz import draw_car, draw_map, draw_path

    car, world = scenario.vehicle, frame.world
    draw_map(ax, world)
    overlay = np.zeros((*frame.lethal.shape, 4))
    overlay[frame.lethal] = (0.85, 0.1, 0.1, 0.5)
    ax.imshow(overlay, origin="lower", extent=world.extent, interpolation="nearest")
    if frame.route is not None:
        ax.plot(frame.route[:, 0], frame.route[:, 1], ":", color="#9467bd", lw=1.5, label="global route")
    draw_path(ax, frame.path, color="#ff7f0e", label="local path", lw=1.5)
    traj = np.asarray(run["trajectory"])
    done = traj[traj[:, 0] <= frame.t]
    ax.plot(done[:, 1], done[:, 2], color="#1f77b4", lw=1.0, alpha=0.7, label="driven")
    x, y, th = frame.pose
    offset = SimConfig(vehicle=car.name).sensor_offset
    angles = th + 2.0 * math.pi * np.arange(frame.ranges.size) / frame.ranges.size
    echo = frame.ranges < np.max(frame.ranges) - 1e-9
    sx, sy = x + offset * math.cos(th), y + offset * math.sin(th)
    ax.scatter(sx + frame.ranges[echo] * np.cos(angles[echo]), sy + frame.ranges[echo] * np.sin(angles[echo]),
               s=2, color="#17becf", label="scan")
    draw_car(ax, car, scenario.goal, "#2ca02c", "goal")
    draw_car(ax, car, frame.pose, "#1f77b4", "car", alpha=0.6)
    ax.set_title(f"t = {frame.t:.1f} s, {run['status']} at {run['time_s']:.1f} s", fontsize=9)


def _figure(scenario: Scenario, dpi: int):
    import matplotlib.pyplot as plt

    xmin, xmax, ymin, ymax = scenario.grid.extent
    aspect = (ymax - ymin) / max(xmax - xmin, 1e-9)
    return plt.subplots(figsize=(6, max(2.5, min(6 * aspect, 10))), dpi=dpi)


def save_run_plot(scenario: Scenario, run: dict, frames: list[Frame], out: str | Path) -> Path:
    """A PNG of the run's last control cycle, with the whole trail."""
    import matplotlib.pyplot as plt

    fig, ax = _figure(scenario, 120)
    _draw(ax, scenario, run, frames[-1])
    ax.legend(loc="upper right", fontsize=7)
    try:
        return save_figure(fig, out)
    finally:
        plt.close(fig)


def save_run_gif(scenario: Scenario, run: dict, frames: list[Frame], out: str | Path, fps: float = 8.0) -> Path:
    """A GIF of the run, at most :data:`MAX_GIF_FRAMES` evenly spaced control cycles (the last included)."""
    import matplotlib.pyplot as plt

    from drlplan.sim.render import save_gif

    picks = np.unique(np.linspace(0, len(frames) - 1, min(len(frames), MAX_GIF_FRAMES)).round().astype(int))
    fig, ax = _figure(scenario, 60)
    images = []
    for k in picks:
        ax.clear()
        _draw(ax, scenario, run, frames[k])
        fig.tight_layout()
        fig.canvas.draw()
        images.append(np.asarray(fig.canvas.buffer_rgba())[:, :, :3].copy())
    plt.close(fig)
    return save_gif(images, out, fps)
