"""Helpers shared by the Reeds-Shepp and Dubins tests: random pose pairs and OMPL as the reference."""

from __future__ import annotations

import math

import numpy as np

from drlplan.geometry import wrap_angle

PI = math.pi


def random_pairs(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Start and goal poses with positions in [-10, 10]^2 and headings in [-pi, pi)."""
    def poses():
        return np.column_stack([rng.uniform(-10, 10, (n, 2)), rng.uniform(-PI, PI, n)])

    return poses(), poses()


def ompl_lengths(space, starts: np.ndarray, goals: np.ndarray) -> np.ndarray:
    a, b = space.allocState(), space.allocState()
    out = np.empty(len(starts))
    for i, (s, g) in enumerate(zip(starts.tolist(), goals.tolist())):
        a.setX(s[0])
        a.setY(s[1])
        a.setYaw(s[2])
        b.setX(g[0])
        b.setY(g[1])
        b.setYaw(g[2])
        out[i] = space.distance(a, b)
    return out


def pose_error(pose, goal) -> tuple[float, float]:
    return math.hypot(pose[0] - goal[0], pose[1] - goal[1]), abs(wrap_angle(pose[2] - goal[2]))
