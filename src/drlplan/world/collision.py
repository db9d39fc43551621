"""Footprint collision checks for a rectangular car on a grid or against exact polygons.

Two kinds of test, both compiled and batched over poses:

* :class:`FootprintChecker` is the fast one used by search and simulation. It covers the footprint with a
  few discs and compares them with a conservative bound of the distance field; when a disc is too close to
  decide, it falls back to the exact rectangle-against-cells test. It is therefore never optimistic, and
  with the fallback on (the default) it is exact.
* :func:`exact_collides_cells` and :func:`exact_collides_polygons` are the exact tests that certify paths:
  the rectangle against every obstacle cell square (separating axes), or against every obstacle polygon.

Shapes are closed: touching an obstacle counts as a collision. The area outside the grid is an obstacle.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from drlplan.world.grid import OccupancyGrid
from drlplan.world.polygon import pack_polygons, polygon_rows_intersect, rectangle_corners


def _as_poses(poses) -> np.ndarray:
    arr = np.ascontiguousarray(np.atleast_2d(np.asarray(poses, dtype=np.float64))[:, :3])
    return arr


class FootprintChecker:
    """Fast, never optimistic footprint test of a vehicle on a grid (see the module docstring)."""

    def __init__(self, grid: OccupancyGrid, vehicle, *, exact_fallback: bool = True,
                 inflation: float = 0.0, discs: int | None = None):
        self.grid = grid
        self.vehicle = vehicle
        self.exact_fallback = exact_fallback
        self.inflation = float(inflation)
        half_w = vehicle.width / 2 + self.inflation
        front, rear = vehicle.front + self.inflation, vehicle.rear_overhang + self.inflation
        span = front + rear
        n = discs if discs is not None else max(1, math.ceil(span / half_w))
        seg = span / n
        self.disc_offsets = np.array([-rear + seg * (k + 0.5) for k in range(n)])
        self.disc_radius = math.hypot(seg / 2, half_w)
        field = grid.distance_field
        #: Arrays and scalars the compiled kernels take (see pose_collides_nb), in order.
        self.arrays, self.scalars = _kernel_inputs(grid, np.array([front, rear, half_w]), field.distance,
                                                   self.disc_offsets, field.margin, self.disc_radius)

    def collides(self, poses) -> np.ndarray:
        """Boolean per pose: True if the footprint (possibly) hits an obstacle or leaves the map."""
        return _fast_collides(_as_poses(poses), self.arrays, self.scalars, self.exact_fallback)

    def clearance(self, poses) -> np.ndarray:
        """A lower bound (metres) on each footprint's distance to the nearest obstacle, from the discs."""
        p = _as_poses(poses)
        out = np.empty(p.shape[0])
        for_each_clearance(p, self.arrays, self.scalars, out)
        return out


def _kernel_inputs(grid: OccupancyGrid, geom: np.ndarray, distance: np.ndarray, disc_offsets: np.ndarray,
                   margin: float, disc_radius: float) -> tuple[tuple, tuple]:
    # Maps made of polygons are decided exactly against the polygons, not their (conservative) raster.
    polygons = grid.polygons if grid.polygons else []
    verts, offsets = pack_polygons(polygons)
    arrays = (distance, np.ascontiguousarray(grid.obstacles), disc_offsets, geom, verts, offsets,
              _bounds(verts, offsets), np.array(grid.extent))
    return arrays, (grid.resolution, grid.origin[0], grid.origin[1], margin, disc_radius, len(polygons) > 0)


def exact_inputs(grid: OccupancyGrid, vehicle, inflation: float = 0.0) -> tuple[tuple, tuple]:
    """The ``(arrays, scalars)`` that :func:`exact_hit_nb` and the swept test take, without the distance
    field and discs that only the fast test reads (those entries are empty)."""
    geom = np.array([vehicle.front + inflation, vehicle.rear_overhang + inflation, vehicle.width / 2 + inflation])
    return _kernel_inputs(grid, geom, np.zeros((1, 1)), np.zeros(1), 0.0, 0.0)


def exact_cell_inputs(obstacles: np.ndarray, like: OccupancyGrid, vehicle, inflation: float = 0.0) -> tuple:
    """:func:`exact_inputs` for a boolean obstacle mask on ``like``'s cells (its extent, resolution and origin;
    its own cells and polygons are not used). The mask is held, not copied, so each test reads it as it is
    then: a costmap's live layer needs no snapshot per change."""
    if obstacles.shape != like.data.shape or obstacles.dtype != np.bool_ or not obstacles.flags.c_contiguous:
        raise ValueError("the obstacle mask must be a C-contiguous bool array of the grid's shape")
    arrays, scalars = exact_inputs(like, vehicle, inflation)
    if like.polygons:  # decide against the mask, not the polygons
        empty = pack_polygons([])
        arrays = arrays[:4] + (*empty, _bounds(*empty)) + arrays[7:]
        scalars = scalars[:5] + (False,)
    return arrays[:1] + (obstacles,) + arrays[2:], scalars


def exact_collides_cells(grid: OccupancyGrid, vehicle, poses, inflation: float = 0.0) -> np.ndarray:
    """Exact test of the footprint rectangle against the grid's obstacle squares and the map's border."""
    p = _as_poses(poses)
    geom = np.array([vehicle.front + inflation, vehicle.rear_overhang + inflation,
                     vehicle.width / 2 + inflation])
    out = np.empty(p.shape[0], dtype=np.bool_)
    _exact_cells(p, np.ascontiguousarray(grid.obstacles), grid.resolution, grid.origin[0], grid.origin[1],
                 geom, out)
    return out


def exact_collides_polygons(polygons: list[np.ndarray], vehicle, poses, inflation: float = 0.0) -> np.ndarray:
    """Exact test of the footprint rectangle against obstacle polygons (world coordinates)."""
    p = _as_poses(poses)
    verts, offsets = pack_polygons(polygons)
    geom = np.array([vehicle.front + inflation, vehicle.rear_overhang + inflation,
                     vehicle.width / 2 + inflation])
    return _exact_polygons(p, verts, offsets, geom)


@njit(cache=True, inline="always")
def _corner_bounds(corners):
    """(xmin, xmax, ymin, ymax) of 4 corners (scalar code: an array view here costs a reference count)."""
    xmin = xmax = corners[0, 0]
    ymin = ymax = corners[0, 1]
    for k in range(1, 4):
        xmin, xmax = min(xmin, corners[k, 0]), max(xmax, corners[k, 0])
        ymin, ymax = min(ymin, corners[k, 1]), max(ymax, corners[k, 1])
    return xmin, xmax, ymin, ymax


@njit(cache=True, inline="always")
def _rect_hits_cells(x, y, th, obstacles, res, ox, oy, geom, corners):
    front, rear, hw = geom[0], geom[1], geom[2]
    rectangle_corners(x, y, th, front, rear, hw, corners)
    h, w = obstacles.shape
    xmin, xmax, ymin, ymax = _corner_bounds(corners)
    if xmin <= ox or ymin <= oy or xmax >= ox + w * res or ymax >= oy + h * res:
        return True
    c0 = int(math.floor((xmin - ox) / res))
    c1 = int(math.floor((xmax - ox) / res))
    r0 = int(math.floor((ymin - oy) / res))
    r1 = int(math.floor((ymax - oy) / res))
    c, s = math.cos(th), math.sin(th)
    # Rectangle's own axes: u along the heading, n across it; its extent on them about (x, y).
    half_cell = 0.5 * res
    reach = half_cell * (abs(c) + abs(s))  # a cell square's half-extent on either rotated axis
    for r in range(r0, r1 + 1):
        cy = oy + (r + 0.5) * res
        for col in range(c0, c1 + 1):
            if not obstacles[r, col]:
                continue
            cx = ox + (col + 0.5) * res
            # x / y axes: the cell is in the bounding box by construction (closed intervals).
            if cx - half_cell > xmax or cx + half_cell < xmin or cy - half_cell > ymax or cy + half_cell < ymin:
                continue
            du = (cx - x) * c + (cy - y) * s
            dn = -(cx - x) * s + (cy - y) * c
            if du - reach > front or du + reach < -rear:
                continue
            if dn - reach > hw or dn + reach < -hw:
                continue
            return True
    return False


@njit(cache=True)
def _exact_cells(poses, obstacles, res, ox, oy, geom, out):
    corners = np.empty((4, 2))
    for i in range(poses.shape[0]):
        out[i] = _rect_hits_cells(poses[i, 0], poses[i, 1], poses[i, 2], obstacles, res, ox, oy, geom, corners)


@njit(cache=True)
def _exact_polygons(poses, verts, offsets, geom):
    out = np.zeros(poses.shape[0], dtype=np.bool_)
    corners = np.empty((4, 2))
    m = offsets.shape[0] - 1
    bounds = np.empty((m, 4))
    for k in range(m):
        poly = verts[offsets[k]:offsets[k + 1]]
        bounds[k, 0], bounds[k, 1] = poly[:, 0].min(), poly[:, 1].min()
        bounds[k, 2], bounds[k, 3] = poly[:, 0].max(), poly[:, 1].max()
    for i in range(poses.shape[0]):
        rectangle_corners(poses[i, 0], poses[i, 1], poses[i, 2], geom[0], geom[1], geom[2], corners)
        xmin, xmax, ymin, ymax = _corner_bounds(corners)
        for k in range(m):
            if bounds[k, 0] > xmax or bounds[k, 2] < xmin or bounds[k, 1] > ymax or bounds[k, 3] < ymin:
                continue
            if polygon_rows_intersect(corners, verts, offsets[k], offsets[k + 1]):
                out[i] = True
                break
    return out


@njit(cache=True, inline="always")
def _lookup_one(dist, res, ox, oy, x, y):
    c = int(math.floor((x - ox) / res))
    r = int(math.floor((y - oy) / res))
    h, w = dist.shape
    if 0 <= r < h and 0 <= c < w:
        return dist[r, c]
    return 0.0


def _bounds(verts: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    out = np.zeros((max(len(offsets) - 1, 0), 4))
    for k in range(len(offsets) - 1):
        poly = verts[offsets[k]:offsets[k + 1]]
        out[k] = (poly[:, 0].min(), poly[:, 1].min(), poly[:, 0].max(), poly[:, 1].max())
    return out


@njit(cache=True, inline="always")
def _rect_hits_polygons(corners, verts, offsets, bounds, extent):
    xmin, xmax, ymin, ymax = _corner_bounds(corners)
    if xmin <= extent[0] or xmax >= extent[1] or ymin <= extent[2] or ymax >= extent[3]:
        return True
    for k in range(offsets.shape[0] - 1):
        if bounds[k, 0] > xmax or bounds[k, 2] < xmin or bounds[k, 1] > ymax or bounds[k, 3] < ymin:
            continue
        if polygon_rows_intersect(corners, verts, offsets[k], offsets[k + 1]):
            return True
    return False


@njit(cache=True)
def exact_hit_nb(x, y, th, arrays, scalars, corners):
    """Exact footprint test of one pose (cells, or polygons for polygon maps); the border is an obstacle."""
    _, obstacles, _, geom, verts, offsets, bounds, extent = arrays
    res, ox, oy, _, _, use_polygons = scalars
    if use_polygons:
        rectangle_corners(x, y, th, geom[0], geom[1], geom[2], corners)
        return _rect_hits_polygons(corners, verts, offsets, bounds, extent)
    return _rect_hits_cells(x, y, th, obstacles, res, ox, oy, geom, corners)


@njit(cache=True)
def _exact_hits(poses, arrays, scalars, out):
    corners = np.empty((4, 2))
    for i in range(poses.shape[0]):
        out[i] = exact_hit_nb(poses[i, 0], poses[i, 1], poses[i, 2], arrays, scalars, corners)


def exact_hits(arrays: tuple, scalars: tuple, poses) -> np.ndarray:
    """:func:`exact_hit_nb` of each pose, with inputs from :func:`exact_inputs`: one boolean per pose."""
    p = _as_poses(poses)
    out = np.empty(p.shape[0], dtype=np.bool_)
    _exact_hits(p, arrays, scalars, out)
    return out


@njit(cache=True, inline="always")
def discs_clear_nb(x, y, th, dist, disc_off, scalars, extra=0.0) -> bool:
    """The fast test's first stage: True when the discs covering the footprint are all clear of obstacles,
    by ``extra`` metres more when given (see :func:`sweep_allowance_nb`).

    Loops that test many poses call this with the two arrays it reads and :func:`exact_hit_nb` only when it
    cannot decide: in compiled code every array handed to an inlined helper costs an atomic reference count.
    """
    res, ox, oy, margin, radius, _ = scalars
    c, s = math.cos(th), math.sin(th)
    for k in range(disc_off.shape[0]):
        if _lookup_one(dist, res, ox, oy, x + c * disc_off[k], y + s * disc_off[k]) - margin <= radius + extra:
            return False
    return True


@njit(cache=True, inline="always")
def disc_reach_nb(disc_off) -> float:
    """The largest distance of a footprint disc's centre from the rear axle (the offsets ascend), the
    ``reach`` that :func:`sweep_allowance_nb` takes."""
    return max(abs(disc_off[0]), abs(disc_off[disc_off.shape[0] - 1]))


@njit(cache=True, inline="always")
def sweep_allowance_nb(kappa, ds, reach) -> float:
    """The extra clearance with which discs tested at the middle pose of a step (signed arc length ``ds``
    at curvature ``kappa``) clear the whole step; ``reach`` is the largest disc offset along the axis.

    A disc centre at ``d`` turns about the turning centre at distance ``hypot(d, R)``, so in half a step it
    moves at most ``hypot(d * half_turn, half_travel)``. A straight step has none: test its end instead.
    """
    if kappa == 0.0:
        return 0.0
    return 0.5 * math.hypot(reach * kappa * ds, ds)


@njit(cache=True, inline="always")
def circle_clear_nb(x, y, radius, dist, scalars) -> bool:
    """True when the circle of ``radius`` around ``(x, y)`` is clear of obstacles by the distance field: one
    lookup where the footprint's discs take several (a circle around the whole footprint, say)."""
    res, ox, oy, margin, _, _ = scalars
    return _lookup_one(dist, res, ox, oy, x, y) - margin > radius


@njit(cache=True, inline="always")
def pose_collides_nb(x, y, th, arrays, scalars, exact_fallback, corners):
    """Disc test of one pose against the distance field, with the exact test when the discs cannot decide."""
    if discs_clear_nb(x, y, th, arrays[0], arrays[2], scalars):
        return False
    return exact_hit_nb(x, y, th, arrays, scalars, corners) if exact_fallback else True


@njit(cache=True)
def pose_clearance_nb(x, y, th, arrays, scalars):
    """Lower bound on the footprint's clearance from its discs (metres, >= 0)."""
    dist, _, disc_off, _, _, _, _, _ = arrays
    res, ox, oy, margin, radius, _ = scalars
    c, s = math.cos(th), math.sin(th)
    best = np.inf
    for k in range(disc_off.shape[0]):
        d = _lookup_one(dist, res, ox, oy, x + c * disc_off[k], y + s * disc_off[k]) - margin - radius
        best = min(best, d)
    return max(best, 0.0)


@njit(cache=True)
def _fast_collides(poses, arrays, scalars, exact_fallback):
    out = np.empty(poses.shape[0], dtype=np.bool_)
    corners = np.empty((4, 2))
    for i in range(poses.shape[0]):
        out[i] = pose_collides_nb(poses[i, 0], poses[i, 1], poses[i, 2], arrays, scalars, exact_fallback, corners)
    return out


@njit(cache=True)
def for_each_clearance(poses, arrays, scalars, out):
    """Fill ``out`` with :func:`pose_clearance_nb` of every pose."""
    for i in range(poses.shape[0]):
        out[i] = pose_clearance_nb(poses[i, 0], poses[i, 1], poses[i, 2], arrays, scalars)
