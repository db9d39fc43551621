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


def check_against_ompl(space, starts, goals, radius, lengths_fn, path_fn) -> None:
    """Batch lengths, scalar paths and their end poses against OMPL's ``space`` on every pair."""
    ref = ompl_lengths(space, starts, goals)
    ours = lengths_fn(starts, goals, radius)
    bad = np.abs(ours - ref) > 1e-9 * np.maximum(1.0, ref)
    assert not bad.any(), f"{bad.sum()} pairs differ, first: {starts[bad][0]} -> {goals[bad][0]}"
    for s, g, length in zip(starts, goals, ref):
        path = path_fn(s, g, radius)
        assert abs(path.length - length) <= 1e-9 * max(1.0, length), (s, g, path)
        for pose in (path.end, path.sample(0.25 * radius)[-1]):
            dist, dth = pose_error(pose, g)
            assert dist <= 1e-6 and dth <= 1e-6, (s, g, path)
