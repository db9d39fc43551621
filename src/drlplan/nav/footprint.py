"""The car's footprint swept along a commanded arc, tested exactly against what the costmap believes.

A command ``(speed, steer)`` held for ``t`` seconds drives the rear axle along one circular arc (eq. 1 with
constant controls), so the footprint's sweep over that time is the exact swept test of
:func:`drlplan.world.sweep.swept_hit_nb` along that arc, on the costmap's lethal cells (the map's border an
obstacle). The tracker's collision-ahead check and the safety gate both ask this one question.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from drlplan.nav.costmap import Costmap
from drlplan.vehicle import Vehicle
from drlplan.world.collision import exact_cell_inputs, exact_hit_nb
from drlplan.world.sweep import swept_hit_nb


class SweptFootprint:
    """Exact sweep tests of ``vehicle``'s footprint (grown by ``inflation`` metres) on a live costmap."""

    def __init__(self, costmap: Costmap, vehicle: Vehicle, inflation: float = 0.0):
        self.costmap = costmap
        self.vehicle = vehicle
        self.inflation = float(inflation)
        #: The exact test's kernel inputs, on the costmap's live lethal layer (every test reads it as it is).
        self.inputs = exact_cell_inputs(costmap.lethal, costmap.world, vehicle, self.inflation)
        self._corners = np.empty((4, 2))

    def pose_hits(self, pose) -> bool:
        """Whether the footprint at ``pose`` touches a lethal cell or leaves the map."""
        arrays, scalars = self.inputs
        return bool(exact_hit_nb(float(pose[0]), float(pose[1]), float(pose[2]), arrays, scalars, self._corners))

    def arc_hits(self, pose, speed: float, steer: float, duration: float) -> bool:
        """Whether the footprint touches a lethal cell (or leaves the map) anywhere along the arc that
        ``(speed, steer)`` drives from ``pose`` in ``duration`` seconds, its end included; a command that does
        not move tests the pose itself."""
        arrays, scalars = self.inputs
        ds = float(speed) * float(duration)
        kappa = math.tan(float(steer)) / self.vehicle.wheelbase
        return bool(_arc_hits(float(pose[0]), float(pose[1]), float(pose[2]), kappa, ds, arrays, scalars,
                              self._corners))


@njit(cache=True)
def _arc_hits(x, y, th, kappa, ds, arrays, scalars, corners):
    if ds == 0.0:
        return exact_hit_nb(x, y, th, arrays, scalars, corners)
    return swept_hit_nb(x, y, th, kappa, ds, arrays, scalars, corners)
