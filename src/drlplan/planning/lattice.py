"""The search lattice (position cells, heading bins, primitive length) derived from the car, not the map.

A lattice as fine as the map makes a long route hundreds of primitives deep on a fine map (0.03-0.05 m
cells), and the states inside the search's f-bound grow as one over the cell's square: a 45 m route on
Nav2's warehouse map needs over 2 million expansions. A lattice scaled to the car's turning radius ``R``
crosses it in a few thousand, but is too coarse for the manoeuvres of a tight parking spot. So
``xy_resolution: None`` (the default) gives two lattices, both independent of the map's cell size:

* the **fine** lattice, ``R / FINE_CELLS_PER_RADIUS`` but never finer than the map (collision is exact at the
  map's resolution either way, a finer lattice only adds states) nor coarser than the route lattice: the
  lattice of short problems;
* the **route** lattice, ``ROUTE_CELL_PER_RADIUS * R``, for problems whose 2D distance from start to goal
  exceeds ``LONG_ROUTE_RADII * R``; when it finds no path within ``ROUTE_ITERATION_SHARE`` of
  ``max_iterations`` (a passage its cells are too coarse for), the fine lattice searches again within the
  limits left (coarse to fine). Its open lists order nodes by cost plus ``route_heuristic_weight`` times the
  heuristic: with plain A*, the turn penalties put every state of a band metres wide along a 100 m route
  inside the f-bound.

Heading bins stay ``angle_quantization_bins``; the primitive length, unless set, follows Nav2's rule on the
lattice's cell (see :func:`~drlplan.planning.motion.default_primitive_length`). Every lattice parameter the
user sets is used as set, on every problem.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from drlplan.errors import InputError
from drlplan.planning.motion import default_primitive_length

#: The fine lattice's cell is the turning radius over this, at least the map's cell.
FINE_CELLS_PER_RADIUS = 32
#: The route lattice's cell, in turning radii.
ROUTE_CELL_PER_RADIUS = 0.3
#: Problems whose 2D start-goal distance exceeds this many turning radii search the route lattice first.
LONG_ROUTE_RADII = 20.0
#: The share of ``max_iterations`` the route lattice may spend before the fine lattice takes over (long routes on
#: the 100by100 maps needed up to 106k of 200k there, and the fine lattice rarely finishes what it could not).
ROUTE_ITERATION_SHARE = 0.75


@dataclass(frozen=True)
class Lattice:
    """One search lattice: cell size (m), heading bins and primitive arc length (m)."""

    xy_resolution: float
    angle_quantization_bins: int
    primitive_length: float

    def to_dict(self) -> dict:
        """Plain mapping of the three values."""
        return {"xy_resolution": self.xy_resolution, "angle_quantization_bins": self.angle_quantization_bins,
                "primitive_length": self.primitive_length}


def lattice_for(params, radius: float, map_resolution: float, route: bool = False) -> Lattice:
    """The lattice of ``params`` for a car turning on ``radius`` metres: the fine one, or (``route``) the one
    for long routes; parameters the user set are kept. Raises :class:`InputError` for a lattice that makes
    no sense for the car."""
    if params.xy_resolution is not None:
        cell = float(params.xy_resolution)
    elif route:
        cell = ROUTE_CELL_PER_RADIUS * radius
    else:  # a map much coarser than the car (MovingAI's 1 m cells for a 0.5 m robot) keeps the route cell
        cell = min(max(map_resolution, radius / FINE_CELLS_PER_RADIUS), ROUTE_CELL_PER_RADIUS * radius)
    bins = params.angle_quantization_bins
    if params.xy_resolution is not None and cell > radius:
        raise InputError(f"planner parameter 'xy_resolution' ({cell} m) is larger than the turning radius "
                         f"({radius:.4f} m): a cell would hold every turn the car can make")
    length = default_primitive_length(radius, cell, bins) if params.primitive_length is None \
        else float(params.primitive_length)
    if length > math.pi * radius:
        raise InputError(f"planner parameter 'primitive_length' ({length} m) is longer than half a full turn "
                         f"at the turning radius (pi * {radius:.4f} m)")
    return Lattice(cell, bins, length)


def has_route_lattice(params) -> bool:
    """Whether long routes get their own lattice: only when the user set no lattice parameter."""
    return params.xy_resolution is None and params.primitive_length is None
