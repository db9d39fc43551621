"""Euclidean distance field of a grid's obstacles, for clearance metrics and fast collision checks."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy import ndimage


@dataclass(frozen=True)
class DistanceField:
    """Distance in metres from every cell centre to the nearest obstacle cell centre.

    The area outside the grid counts as an obstacle (the grid is padded by one ring of obstacle cells), so
    the field also measures the distance to the map's border. ``safe_clearance(x, y)`` turns it into a lower
    bound on the true distance from a point to the obstacle *squares*: for a point in a cell whose centre
    is ``d`` from the nearest obstacle centre, the true clearance is at least ``d - resolution * sqrt(2)``
    (half a cell diagonal to the point's own centre, half a diagonal into the obstacle square).
    """

    distance: np.ndarray  # float64 (height, width), metres, centre to centre
    resolution: float
    origin_xy: tuple[float, float]

    @classmethod
    def from_grid(cls, grid) -> "DistanceField":
        """Compute the field of ``grid.obstacles`` with SciPy's exact Euclidean distance transform."""
        free = np.pad(~grid.obstacles, 1, constant_values=False)
        dist = ndimage.distance_transform_edt(free)[1:-1, 1:-1] * grid.resolution
        dist.setflags(write=False)
        return cls(dist, grid.resolution, (grid.origin[0], grid.origin[1]))

    @property
    def margin(self) -> float:
        """How much :meth:`safe_clearance` subtracts from the centre distance to stay conservative."""
        return self.resolution * math.sqrt(2.0)

    def at(self, x, y) -> np.ndarray:
        """Centre-to-centre distance of the cells containing world points (0 outside the grid)."""
        return _lookup(self.distance, self.resolution, self.origin_xy[0], self.origin_xy[1],
                       np.atleast_1d(np.asarray(x, dtype=np.float64)),
                       np.atleast_1d(np.asarray(y, dtype=np.float64)))

    def safe_clearance(self, x, y) -> np.ndarray:
        """A lower bound on the distance from world points to the nearest obstacle (never optimistic)."""
        return np.maximum(self.at(x, y) - self.margin, 0.0)


@njit(cache=True)
def _lookup(dist, res, ox, oy, x, y):
    out = np.empty(x.shape[0])
    h, w = dist.shape
    for i in range(x.shape[0]):
        c = int(math.floor((x[i] - ox) / res))
        r = int(math.floor((y[i] - oy) / res))
        out[i] = dist[r, c] if 0 <= r < h and 0 <= c < w else 0.0
    return out
