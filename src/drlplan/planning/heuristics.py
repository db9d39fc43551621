"""Heuristics of the Hybrid A* search.

``h(n) = max(h_2d(n), h_curve(n))``: the obstacle-aware 2D distance of the footprint's centre, a shortest
path over the grid's free cells (8-connected, no corner cutting) grown from the goal, and the obstacle-free
Reeds-Shepp (or Dubins) length to the goal.

The 2D grid is the map with every cell blocked where the car's inscribed disc cannot sit (see
:func:`inscribed_blocked`), so corridors narrower than the car are walls to it, and a goal whose free region
does not hold the start is refused before any search (:class:`FreeRegions`).

The 2D search is *lazy and resumable*, as Nav2's is, but ordered as A* towards the start instead of as a
Dijkstra wavefront (Silver's Reverse Resumable A*): the octile distance to the start cell is its own
heuristic, so the first lookup settles a band around the shortest path instead of a disc of that radius
around the goal (tens to thousands of times fewer cells on a 100 m map), and each later lookup of a cell off
that band resumes it until the cell is settled. A consistent heuristic settles every cell at its exact
distance, so the table is the same as the wavefront's.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from scipy import ndimage

SQRT2 = math.sqrt(2.0)
#: Ties of the 2D search's key go to the cell nearer the start: a key is ``g + h * (1 + TIE_BREAK)``. Distinct
#: keys of a 100 m grid differ by far more than ``TIE_BREAK * h``, so only exact ties are reordered.
TIE_BREAK = 1e-9
#: ``meta`` entries of the 2D search: heap size, then the row and column of the cell it heads for.
M_SIZE, M_ROW, M_COL = range(3)


class Wavefront(NamedTuple):
    """The arrays of a resumable 2D search, as the compiled kernels take them (see :class:`ObstacleHeuristic`)."""

    blocked: np.ndarray  # (h, w) bool
    distance: np.ndarray  # (h * w,) metres from the goal cell; inf until reached
    settled: np.ndarray  # (h * w,) bool: the distance is final
    heap_keys: np.ndarray  # (h * w,) float64: the keys of the queued cells, a binary heap
    heap_index: np.ndarray  # (2, h * w) int32: the cell in each heap slot; the heap slot of each cell (-1: none)
    meta: np.ndarray  # (3,) int64: heap size, row and column of the cell the search heads for
    resolution: float  # m per cell


class ObstacleHeuristic:
    """Resumable 2D distances (metres) from one goal cell over a grid's free cells (see the module doc)."""

    def __init__(self, blocked: np.ndarray, resolution: float, goal_cell: tuple[int, int],
                 towards: tuple[int, int] | None = None):
        h, w = blocked.shape
        self.blocked = np.ascontiguousarray(blocked, dtype=np.bool_)
        self.resolution = float(resolution)
        self.goal_cell = goal_cell
        self.dist = np.full(h * w, np.inf)
        self.settled = np.zeros(h * w, dtype=np.bool_)
        self.heap_keys = np.empty(h * w)
        # row 0: the cell in each heap slot; row 1: the heap slot of each cell (-1: not queued)
        self.heap_index = np.empty((2, h * w), dtype=np.int32)
        self.heap_index[1] = -1
        self.meta = np.zeros(3, dtype=np.int64)
        self.meta[M_ROW], self.meta[M_COL] = (goal_cell[1], goal_cell[0]) if towards is None else \
            (towards[1], towards[0])
        col, row = goal_cell
        if 0 <= row < h and 0 <= col < w and not self.blocked[row, col]:
            g = row * w + col
            self.dist[g] = 0.0
            _push(self.heap_keys, self.heap_index, self.meta, g, 0.0)

    @property
    def state(self) -> Wavefront:
        """The arrays the numba search kernels take."""
        return Wavefront(self.blocked, self.dist, self.settled, self.heap_keys, self.heap_index, self.meta,
                         self.resolution)

    def head_for(self, cell: tuple[int, int]) -> None:
        """Order the rest of the search towards ``cell`` (col, row), the start of the next plan to this goal;
        settled distances stay (they are exact whatever the order)."""
        col, row = cell
        if (self.meta[M_ROW], self.meta[M_COL]) != (row, col):
            self.meta[M_ROW], self.meta[M_COL] = row, col
            _rekey(self.blocked, self.dist, self.heap_keys, self.heap_index, self.meta, self.resolution)

    def distance(self, col: int, row: int) -> float:
        """Shortest 2D distance (m) from the goal to cell (col, row); inf if unreachable or blocked."""
        return float(wavefront_distance_nb(self.state, int(col), int(row)))

    def complete(self) -> np.ndarray:
        """Settle every reachable cell and return the ``(h, w)`` distance table."""
        _run_until(self.blocked, self.dist, self.settled, self.heap_keys, self.heap_index, self.meta,
                   self.resolution, -1)
        return self.dist.reshape(self.blocked.shape).copy()


def inscribed_blocked(distance: np.ndarray, resolution: float, inscribed_radius: float,
                      slack_cells: float) -> np.ndarray:
    """Cells where no point can be the centre of a disc of ``inscribed_radius`` clear of obstacles.

    ``distance`` is the centre-to-centre distance field. A point ``p`` in a cell whose centre is ``D`` from the
    nearest obstacle centre is at most ``D + slack_cells * resolution`` from an obstacle: half a cell diagonal
    to the cell's centre, less the half cell of the obstacle square (``(sqrt(2) - 1) / 2`` cells on a grid of
    squares), so a cell with ``D + slack <= r`` holds no centre of a clear disc of radius ``r``. A car's
    footprint contains the disc of half its width about the footprint's centre, so these cells never hold a
    collision-free footprint's centre: blocking them keeps the 2D distance a lower bound.
    """
    return distance + slack_cells * resolution <= inscribed_radius


class FreeRegions:
    """The 4-connected regions of a blocked mask (8-connected moves without corner cutting join the same
    cells), for a constant-time answer to "can any path join these two points?"."""

    def __init__(self, blocked: np.ndarray, resolution: float, origin: tuple[float, float]):
        self.labels, self.count = ndimage.label(~blocked)
        self.resolution, self.origin = resolution, origin

    def joined(self, a: tuple[float, float], b: tuple[float, float]) -> bool:
        """Whether world points ``a`` and ``b`` lie in free cells of one region."""
        h, w = self.labels.shape
        found = []
        for x, y in (a, b):
            c = int(math.floor((x - self.origin[0]) / self.resolution))
            r = int(math.floor((y - self.origin[1]) / self.resolution))
            found.append(int(self.labels[r, c]) if 0 <= r < h and 0 <= c < w else 0)
        return found[0] != 0 and found[0] == found[1]


#: :func:`shut_narrow_cells` looks this many cells around a cell at most; cars wider than this many cells gain
#: too little from it (its sub-cell of gap width) for the cost of the look.
NARROW_CHECK_MAX_CELLS = 8


def shut_narrow_cells(blocked: np.ndarray, obstacles: np.ndarray, distance: np.ndarray, resolution: float,
                      inscribed_radius: float) -> np.ndarray:
    """``blocked`` with the cells :func:`inscribed_blocked`'s one-obstacle bound leaves open but that no clear
    disc's centre can be in, found from all obstacle squares around the cell.

    The bound of :func:`inscribed_blocked` adds a half cell diagonal for the point's place in its cell, so a
    gap up to a cell narrower than the car stays open to it and a goal behind it is searched for until the
    limits. Here each quarter of a cell is bounded by its centre's distance to the nearest obstacle square
    around it, plus the quarter's half diagonal; a cell is shut when every quarter's bound is below the
    radius, which closes gaps more than a fifth of a cell narrower than the car (grid-aligned ones).
    """
    reach = math.ceil(inscribed_radius / resolution + 0.5 * SQRT2)
    if reach > NARROW_CHECK_MAX_CELLS:
        return blocked
    out = blocked.copy()
    _shut_narrow_cells(out, obstacles, distance, resolution, inscribed_radius, reach)
    return out


@njit(cache=True)
def _shut_narrow_cells(blocked, obstacles, distance, res, radius, reach):
    h, w = blocked.shape
    quarter = 0.25 * SQRT2  # a quarter cell's half diagonal, in cells
    limit = radius / res - quarter  # every quarter's distance below this: no clear centre in the cell
    band = radius / res + 0.5 * SQRT2  # cells at least this far (centre to centre) keep a clear centre
    best = np.empty(4)
    for r in range(h):
        for c in range(w):
            if blocked[r, c] or distance[r, c] / res >= band:
                continue
            best[:] = np.inf
            for rr in range(max(r - reach, -1), min(r + reach, h) + 1):
                for cc in range(max(c - reach, -1), min(c + reach, w) + 1):
                    # cells past the map's edge are obstacles (as in the distance field)
                    if 0 <= rr < h and 0 <= cc < w and not obstacles[rr, cc]:
                        continue
                    for k in range(4):
                        qy = r + 0.25 * (2 * (k // 2) - 1)
                        qx = c + 0.25 * (2 * (k % 2) - 1)
                        dx = max(abs(qx - cc) - 0.5, 0.0)
                        dy = max(abs(qy - rr) - 0.5, 0.0)
                        d = math.sqrt(dx * dx + dy * dy)
                        if d < best[k]:
                            best[k] = d
            if best.max() < limit:
                blocked[r, c] = True


@njit(cache=True, inline="always")
def _octile(r, c, tr, tc, res):
    dr, dc = abs(r - tr), abs(c - tc)
    return res * ((dr + dc) + (SQRT2 - 2.0) * min(dr, dc))


@njit(cache=True)
def _sift_up(keys, index, i, key, cell):
    while i > 0:
        parent = (i - 1) >> 1
        if keys[parent] <= key:
            break
        keys[i] = keys[parent]
        index[0, i] = index[0, parent]
        index[1, index[0, i]] = i
        i = parent
    keys[i] = key
    index[0, i] = cell
    index[1, cell] = i


@njit(cache=True)
def _sift_down(keys, index, i, n, key, cell):
    while True:
        child = 2 * i + 1
        if child >= n:
            break
        if child + 1 < n and keys[child + 1] < keys[child]:
            child += 1
        if keys[child] >= key:
            break
        keys[i] = keys[child]
        index[0, i] = index[0, child]
        index[1, index[0, i]] = i
        i = child
    keys[i] = key
    index[0, i] = cell
    index[1, cell] = i


@njit(cache=True)
def _push(keys, index, meta, cell, key):
    """Queue ``cell`` with ``key``, or lower its key when it is queued already."""
    i = index[1, cell]
    if i < 0:
        i = meta[M_SIZE]
        meta[M_SIZE] = i + 1
    _sift_up(keys, index, i, key, cell)


@njit(cache=True)
def _rekey(blocked, dist, keys, index, meta, res):
    """Recompute every queued key for the current target and restore the heap."""
    w = blocked.shape[1]
    n = meta[M_SIZE]
    for i in range(n):
        cell = index[0, i]
        keys[i] = _key(dist[cell], cell // w, cell % w, meta, res)
    for i in range(n // 2 - 1, -1, -1):
        _sift_down(keys, index, i, n, keys[i], index[0, i])


@njit(cache=True, inline="always")
def _key(g, r, c, meta, res):
    return g + _octile(r, c, meta[M_ROW], meta[M_COL], res) * (1.0 + TIE_BREAK)


@njit(cache=True)
def _run_until(blocked, dist, settled, keys, index, meta, res, target):
    """Settle cells in key order until ``target`` is settled (or the queue empties; -1: all)."""
    h, w = blocked.shape
    diag = res * SQRT2
    while True:
        if target >= 0 and settled[target]:
            return
        n = meta[M_SIZE]
        if n == 0:
            return
        cur = index[0, 0]
        index[1, cur] = -1
        n -= 1
        meta[M_SIZE] = n
        if n > 0:
            _sift_down(keys, index, 0, n, keys[n], index[0, n])
        settled[cur] = True
        r, c = cur // w, cur % w
        d0 = dist[cur]
        for dr in range(-1, 2):
            for dc in range(-1, 2):
                if dr == 0 and dc == 0:
                    continue
                rr, cc = r + dr, c + dc
                if rr < 0 or rr >= h or cc < 0 or cc >= w or blocked[rr, cc]:
                    continue
                if dr != 0 and dc != 0 and (blocked[r, cc] or blocked[rr, c]):
                    continue  # no corner cutting
                nxt = rr * w + cc
                if settled[nxt]:
                    continue
                nd = d0 + (diag if dr != 0 and dc != 0 else res)
                if nd < dist[nxt]:
                    dist[nxt] = nd
                    _push(keys, index, meta, nxt, _key(nd, rr, cc, meta, res))


@njit(cache=True, inline="always")
def obstacle_distance_nb(blocked, dist, settled, keys, index, meta, res, col, row):
    """Lazy lookup of the 2D distance of cell (col, row), resuming the search as far as needed."""
    h, w = blocked.shape
    if row < 0 or row >= h or col < 0 or col >= w or blocked[row, col]:
        return np.inf
    cell = row * w + col
    if not settled[cell]:
        _run_until(blocked, dist, settled, keys, index, meta, res, cell)
    return dist[cell]


@njit(cache=True)
def wavefront_distance_nb(wavefront, col, row):
    """:func:`obstacle_distance_nb` of a :class:`Wavefront` (not inlined: the search's hot loop reads settled
    cells itself and calls this only for the others)."""
    w = wavefront
    return obstacle_distance_nb(w.blocked, w.distance, w.settled, w.heap_keys, w.heap_index, w.meta,
                                w.resolution, col, row)


#: The heuristic grid's cells are at most this many inscribed radii wide (see :func:`coarsening`).
COARSE_CELL_PER_RADIUS = 0.4
#: Goals whose 2D search a :class:`HeuristicGrid` (and whose compression test a planner) keeps, for replanning.
HEURISTIC_CACHE = 4


class HeuristicGrid:
    """The 2D heuristic's grid for one map and car: the blocked cells, their free regions and the 2D searches
    of the last few goals. Planners of one map and car (the lattices of one request) share it.

    As Nav2 does by default, the grid is twice as coarse as the map (``downsample``), or coarser for a car
    much wider than the map's cells (:func:`coarsening`); a coarse cell is blocked only when all its cells
    are, so the heuristic never rules out a pose the search may reach.
    """

    def __init__(self, grid, vehicle, downsample: bool = True):
        # A map rasterised from polygons marks every cell a polygon touches, up to a cell diagonal beyond the
        # outline the paths are checked against: there the slack is 1.5 diagonals.
        slack = 1.5 * SQRT2 if grid.polygons else 0.5 * (SQRT2 - 1.0)
        radius = 0.5 * min(vehicle.width, vehicle.length)
        blocked = inscribed_blocked(grid.distance_field.distance, grid.resolution, radius, slack) | grid.obstacles
        factor = coarsening(grid.resolution, radius) if downsample else 1
        self.resolution = grid.resolution * factor
        self.origin = (grid.origin[0], grid.origin[1])
        self.blocked = coarsen_all(blocked, factor)
        # The refusal looks at the map's own cells, where gaps narrower than the car are shut; the coarse
        # grid's 2D search keeps the one-obstacle bound, which its coarsening hides anyway.
        if not grid.polygons:
            blocked = shut_narrow_cells(blocked, grid.obstacles, grid.distance_field.distance, grid.resolution,
                                        radius)
        self.regions = FreeRegions(blocked, grid.resolution, self.origin)
        self._searches: dict[tuple[int, int], ObstacleHeuristic] = {}

    def cell(self, x: float, y: float) -> tuple[int, int]:
        """The (col, row) of the grid cell holding world point (x, y)."""
        return (int(math.floor((x - self.origin[0]) / self.resolution)),
                int(math.floor((y - self.origin[1]) / self.resolution)))

    def search(self, goal_cell: tuple[int, int], start_cell: tuple[int, int]) -> ObstacleHeuristic:
        """The 2D search from ``goal_cell`` (kept for the next plans to it), headed for ``start_cell``."""
        found = self._searches.get(goal_cell)
        if found is None:
            if len(self._searches) >= HEURISTIC_CACHE:
                self._searches.pop(next(iter(self._searches)))
            found = self._searches[goal_cell] = ObstacleHeuristic(self.blocked, self.resolution, goal_cell,
                                                                  start_cell)
        found.head_for(start_cell)
        return found


def coarsening(resolution: float, inscribed_radius: float) -> int:
    """How many map cells (per side) make one cell of the heuristic grid: 2 (Nav2's), or, for a car much wider
    than the map's cells, as many as fit in :data:`COARSE_CELL_PER_RADIUS` inscribed radii.

    A coarse cell is blocked only when all its cells are. Beside any obstacle the car's centre cannot come
    within its inscribed radius ``r``, a band ``2 r`` wide; in a gap of width ``g`` the shut part is
    ``2 sqrt(r^2 - (g / 2)^2)`` thick. Coarse cells of ``0.4 r`` fit in both for every gap narrower than
    ``0.92`` of the car's width, so those stay shut, at a fraction of the cells to search.
    """
    return max(2, int(COARSE_CELL_PER_RADIUS * inscribed_radius / resolution + 1e-9))


def coarsen_all(mask: np.ndarray, factor: int) -> np.ndarray:
    """A ``factor`` times coarser mask, True where every fine cell is True (cells past the edge count True)."""
    if factor == 1:
        return np.ascontiguousarray(mask)
    h, w = mask.shape
    hh, ww = -(-h // factor), -(-w // factor)
    padded = np.ones((hh * factor, ww * factor), dtype=np.bool_)
    padded[:h, :w] = mask
    return np.ascontiguousarray(padded.reshape(hh, factor, ww, factor).all(axis=(1, 3)))
