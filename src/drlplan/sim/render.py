"""Frames of the simulator: the map as the robot sees it, lidar rays, the car's footprint, its goal and its
trail, drawn with Pillow; episodes written as animated GIFs.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from drlplan.errors import InputError
from drlplan.io.atomic import write_atomic
from drlplan.sim.lidar import beam_angles

#: Target length (pixels) of a frame's longer side; maps are scaled by a whole number of pixels per cell.
FRAME_SIZE = 480
FREE_RGB, OBSTACLE_RGB = (246, 246, 246), (45, 45, 45)
RAY_RGB, HIT_RGB = (255, 150, 150), (220, 30, 30)
CAR_RGB, GOAL_RGB, TRAIL_RGB, START_RGB = (255, 140, 0), (40, 160, 40), (31, 119, 180), (120, 120, 220)


class EpisodeRenderer:
    """Draws robot ``robot`` of a :class:`~drlplan.sim.simulator.NavSim` and remembers its trail this episode."""

    def __init__(self, sim, robot: int = 0, size: int = FRAME_SIZE):
        self.sim = sim
        self.robot = robot
        self.size = size
        self.trail: list[tuple[float, float]] = []
        self._backgrounds: dict[int, tuple[Image.Image, int]] = {}
        self._figure = None  # the "human" window and its image, made on first show()
        self._image = None

    def restart(self) -> None:
        """Start a new trail at the robot's current pose (call after a reset)."""
        self.trail = [tuple(self.sim.pose[self.robot, :2])]

    def record(self) -> None:
        """Extend the trail by the robot's current pose (call after a step)."""
        self.trail.append(tuple(self.sim.pose[self.robot, :2]))

    def _background(self, m: int) -> tuple[Image.Image, int]:
        if m not in self._backgrounds:
            obstacles = self.sim.maps.grid(m).obstacles
            scale = max(1, self.size // max(obstacles.shape))
            rgb = np.where(obstacles[::-1, :, None], np.array(OBSTACLE_RGB, np.uint8), np.array(FREE_RGB, np.uint8))
            image = Image.fromarray(np.ascontiguousarray(rgb)).resize(
                (obstacles.shape[1] * scale, obstacles.shape[0] * scale), Image.NEAREST)
            self._backgrounds[m] = (image, scale)
        return self._backgrounds[m]

    def frame(self) -> np.ndarray:
        """The current frame ``(H, W, 3)`` uint8."""
        sim, i = self.sim, self.robot
        m = int(sim.map_index[i])
        grid = sim.maps.grid(m)
        background, scale = self._background(m)
        image = background.copy()
        draw = ImageDraw.Draw(image)
        height = image.size[1]

        def px(x: float, y: float) -> tuple[float, float]:
            return ((x - grid.origin[0]) / grid.resolution * scale,
                    height - (y - grid.origin[1]) / grid.resolution * scale)

        car, cfg = sim.vehicle, sim.config
        x, y, theta = sim.pose[i]
        gx, gy, gtheta = sim.goal[i]
        radius = cfg.goal_radius / grid.resolution * scale
        cx, cy = px(gx, gy)
        draw.ellipse([cx - radius, cy - radius, cx + radius, cy + radius], outline=GOAL_RGB, width=2)
        draw.polygon([px(*p) for p in car.footprint(gx, gy, gtheta)], outline=GOAL_RGB, width=2)
        sx, sy = px(*sim.start[i, :2])
        draw.ellipse([sx - 3, sy - 3, sx + 3, sy + 3], fill=START_RGB)
        sensor = (x + cfg.sensor_offset * math.cos(theta), y + cfg.sensor_offset * math.sin(theta))
        for angle, r in zip(theta + beam_angles(cfg.beams), sim.ranges[i]):
            hit = px(sensor[0] + r * math.cos(angle), sensor[1] + r * math.sin(angle))
            draw.line([px(*sensor), hit], fill=RAY_RGB, width=1)
            draw.ellipse([hit[0] - 2, hit[1] - 2, hit[0] + 2, hit[1] + 2], fill=HIT_RGB)
        if len(self.trail) > 1:
            draw.line([px(*p) for p in self.trail], fill=TRAIL_RGB, width=2)
        draw.polygon([px(*p) for p in car.footprint(x, y, theta)], fill=CAR_RGB, outline=(0, 0, 0))
        nose = px(x + car.front * math.cos(theta), y + car.front * math.sin(theta))
        draw.line([px(x, y), nose], fill=(0, 0, 0), width=2)
        return np.asarray(image)

    def show(self, fps: float) -> None:
        """Show the current frame in a matplotlib window (``render_mode="human"``)."""
        import matplotlib.pyplot as plt

        if self._figure is None:
            self._figure = plt.figure("drlplan")
            self._image = self._figure.gca().imshow(self.frame())
            self._figure.gca().set_axis_off()
        else:
            self._image.set_data(self.frame())
        plt.pause(1.0 / fps)

    def close(self) -> None:
        """Close the window, if one was opened."""
        if self._figure is not None:
            import matplotlib.pyplot as plt

            plt.close(self._figure)
            self._figure = None


def save_gif(frames: list[np.ndarray], path: str | Path, fps: float = 10.0) -> Path:
    """Write frames as a looping GIF; frames of different sizes are padded to the largest (top-left)."""
    if not frames:
        raise InputError(f"{path}: no frames to write")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    height = max(f.shape[0] for f in frames)
    width = max(f.shape[1] for f in frames)
    images = []
    for f in frames:
        canvas = np.full((height, width, 3), 255, dtype=np.uint8)
        canvas[:f.shape[0], :f.shape[1]] = f
        images.append(Image.fromarray(canvas))
    return write_atomic(path, lambda fh: images[0].save(fh, format="GIF", save_all=True, append_images=images[1:],
                                                        duration=max(20, round(1000 / fps)), loop=0))
