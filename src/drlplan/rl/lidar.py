"""A 360-degree 2D lidar by exact ray casting on an occupancy grid.

A beam's range is the distance from the sensor to the first point of an obstacle cell (a closed square) or of
the map's border along the beam, capped at the maximum range. :func:`scan_nb` walks the cells each ray
crosses exactly (Amanatides-Woo DDA) and, where the distance field shows free space around the current
point, jumps ahead by a lower bound of the clearance (the jump cannot pass an obstacle, so the result is still
exact). Beam ``k`` of ``B`` points ``2 pi k / B`` counter-clockwise from the heading.

:func:`reference_ranges` is the slow brute-force check: every ray against every obstacle square (slab test)
and the border, in plain numpy.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from drlplan.world.grid import OccupancyGrid

#: Jump along the ray only when the clearance bound exceeds this many cells (smaller jumps cost more than DDA).
_MIN_JUMP = 1.0
#: Cells taken off the clearance bound so that its float32 rounding can never make a jump too long.
_ROUNDING_SLACK = 1e-3


def beam_angles(beams: int) -> np.ndarray:
    """Beam directions relative to the heading: ``2 pi k / beams`` for ``k = 0 .. beams-1``."""
    return 2.0 * math.pi * np.arange(beams) / beams


def ray_field(grid: OccupancyGrid) -> np.ndarray:
    """The one array the ray caster reads: ``(height + 2, width + 2)`` float32, padded by a ring of cells.

    Obstacle cells and the ring (the map's border) hold -1; a free cell holds a lower bound, in cells, on
    the distance from any of its points to the nearest obstacle square or the border (the distance field
    less a cell diagonal), so a ray may jump that far without missing anything.
    """
    field = grid.distance_field
    clear = np.maximum(field.distance / grid.resolution - math.sqrt(2.0) - _ROUNDING_SLACK, 0.0)
    clear[grid.obstacles] = -1.0
    return np.pad(clear, 1, constant_values=-1.0).astype(np.float32)


# A ray's state while it is cast, in cells of the padded ray field (cell (r, c) spans [c, c + 1) x [r, r + 1)):
# (t along the ray, column, row, t of the next vertical boundary, t of the next horizontal boundary, whether
# those two must be recomputed, finished). When finished, t is the range in cells.
_DONE = 6


@njit(cache=True, inline="always")
def _ray_start(gx, gy, dx, dy, t):
    return (t, int(gx + t * dx), int(gy + t * dy), np.inf, np.inf, True, False)  # coordinates > 0: int is floor


@njit(cache=True, inline="always")
def _ray_step(state, field, base, width, gx, gy, dx, dy, inv_x, inv_y, reach):
    """One jump or one DDA cell step of the ray from ``(gx, gy)`` along the unit vector ``(dx, dy)``, whose
    range is capped at ``reach`` cells; ``field`` holds the ray field row-major from index ``base``."""
    t, c, r, next_x, next_y, restart, done = state
    if done:
        return state
    clear = field[base + r * width + c]
    if clear < 0.0:
        return (min(t, reach), c, r, next_x, next_y, restart, True)
    if t >= reach:
        return (reach, c, r, next_x, next_y, restart, True)
    if clear > _MIN_JUMP:
        t += clear
        return (t, int(gx + t * dx), int(gy + t * dy), next_x, next_y, True, False)
    if restart:  # ray parameters of the next vertical and horizontal cell boundaries
        next_x = ((c + (dx > 0)) - gx) * inv_x if dx != 0.0 else np.inf
        next_y = ((r + (dy > 0)) - gy) * inv_y if dy != 0.0 else np.inf
    if next_x < next_y:
        return (next_x, c + (1 if dx > 0 else -1), r, next_x + abs(inv_x), next_y, False, False)
    return (next_y, c, r + (1 if dy > 0 else -1), next_x, next_y + abs(inv_y), False, False)


@njit(cache=True)
def _inverse(d):
    return 1.0 / d if d != 0.0 else np.inf


@njit(cache=True)
def scan_nb(field, base, height, width, res, ox, oy, x, y, theta, offset, beam_cos, beam_sin, max_range, out):
    """Fill ``out`` with the ranges (m) of all beams of a lidar ``offset`` ahead of a rear-axle pose (numba).

    The map (resolution ``res``, origin ``(ox, oy)``) is given by its :func:`ray_field` of ``height x width``
    cells stored flat in ``field`` from index ``base``. A sensor outside the map reads 0. ``beam_cos`` and
    ``beam_sin`` are the cosines and sines of :func:`beam_angles`, rotated here by ``theta``.
    """
    c, s = math.cos(theta), math.sin(theta)
    gx = (x + offset * c - ox) / res + 1.0
    gy = (y + offset * s - oy) / res + 1.0
    if not (1.0 <= gx < width - 1 and 1.0 <= gy < height - 1):
        out[:] = 0.0
        return
    reach = max_range / res
    first = field[base + int(gy) * width + int(gx)]  # every beam starts with the same jump
    if first < 0.0:
        out[:] = 0.0
        return
    first = first if first > _MIN_JUMP else 0.0
    beams = beam_cos.shape[0]
    # Two beams at a time: their independent steps overlap in the CPU (each step waits for a memory load).
    for k in range(0, beams, 2):
        j = min(k + 1, beams - 1)
        dxa, dya = c * beam_cos[k] - s * beam_sin[k], s * beam_cos[k] + c * beam_sin[k]
        dxb, dyb = c * beam_cos[j] - s * beam_sin[j], s * beam_cos[j] + c * beam_sin[j]
        ixa, iya, ixb, iyb = _inverse(dxa), _inverse(dya), _inverse(dxb), _inverse(dyb)
        a = _ray_start(gx, gy, dxa, dya, first)
        b = _ray_start(gx, gy, dxb, dyb, first)
        while not (a[_DONE] and b[_DONE]):
            a = _ray_step(a, field, base, width, gx, gy, dxa, dya, ixa, iya, reach)
            b = _ray_step(b, field, base, width, gx, gy, dxb, dyb, ixb, iyb, reach)
        out[k] = a[0] * res
        out[j] = b[0] * res


@njit(cache=True, parallel=True)
def _cast_many(poses, beam_cos, beam_sin, field, height, width, res, ox, oy, max_range, offset, out):
    for i in prange(poses.shape[0]):
        scan_nb(field, 0, height, width, res, ox, oy, poses[i, 0], poses[i, 1], poses[i, 2], offset, beam_cos,
                beam_sin, max_range, out[i])


def cast_rays(grid: OccupancyGrid, poses, beams: int, max_range: float, offset: float = 0.0) -> np.ndarray:
    """Ranges ``(n, beams)`` in metres seen from rear-axle poses ``(n, 3)`` by a lidar ``offset`` m ahead."""
    poses = np.ascontiguousarray(np.atleast_2d(np.asarray(poses, dtype=np.float64))[:, :3])
    out = np.empty((poses.shape[0], beams))
    angles = beam_angles(beams)
    field = ray_field(grid)
    _cast_many(poses, np.cos(angles), np.sin(angles), field.ravel(), field.shape[0], field.shape[1],
               grid.resolution, grid.origin[0], grid.origin[1], float(max_range), float(offset), out)
    return out


def reference_ranges(grid: OccupancyGrid, poses, beams: int, max_range: float, offset: float = 0.0) -> np.ndarray:
    """Brute-force ranges ``(n, beams)``: each ray against every obstacle square and the border (numpy)."""
    poses = np.atleast_2d(np.asarray(poses, dtype=np.float64))
    rows, cols = np.nonzero(grid.obstacles)
    res, (ox, oy) = grid.resolution, grid.origin[:2]
    box_lo = np.stack([ox + cols * res, oy + rows * res])  # (2, m)
    box_hi = box_lo + res
    xmin, xmax, ymin, ymax = grid.extent
    out = np.empty((poses.shape[0], beams))
    with np.errstate(divide="ignore", invalid="ignore"):
        for i, (x, y, th) in enumerate(poses):
            sensor = np.array([x + offset * math.cos(th), y + offset * math.sin(th)])
            if not grid.contains(*sensor):
                out[i] = 0.0
                continue
            for k, a in enumerate(th + beam_angles(beams)):
                d = np.array([math.cos(a), math.sin(a)])
                t1 = (box_lo - sensor[:, None]) / d[:, None]
                t2 = (box_hi - sensor[:, None]) / d[:, None]
                # An axis the ray runs parallel to: inside the slab for all t or for none.
                inside = (sensor[:, None] >= box_lo) & (sensor[:, None] <= box_hi)
                near = np.where(d[:, None] == 0, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
                far = np.where(d[:, None] == 0, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
                enter, leave = near.max(axis=0), far.min(axis=0)
                hit = (leave >= enter) & (leave >= 0)
                t_obstacle = np.maximum(enter[hit], 0.0).min() if hit.any() else np.inf
                exits = [((xmax if d[0] > 0 else xmin) - sensor[0]) / d[0] if d[0] != 0 else np.inf,
                         ((ymax if d[1] > 0 else ymin) - sensor[1]) / d[1] if d[1] != 0 else np.inf]
                out[i, k] = min(t_obstacle, min(exits), max_range)
    return out
