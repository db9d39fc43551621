"""The costmap: what the robot believes about its world, from its static map and its lidar.

Two layers, combined as in Nav2's layered costmap (a cell is lethal when either layer says so):

* the **static layer**, the robot's map. Its knowledge mode is ``full`` (the true map) or ``none`` (only the
  map's extent: every cell starts unknown, and unknown space is free for planning, like Nav2's
  ``allow_unknown: true``). ``hidden`` removes chosen obstacles from a ``full`` map: the robot must find them.
* the **obstacle layer**, marked and cleared from each lidar scan like Nav2's obstacle layer: a ray clears
  the cells it crosses on its way to the echo, and an echo within ``obstacle_max_range`` marks the cell it
  lies in. A max-range reading (no echo) only clears. Clearing never removes a static obstacle.

Scans are applied by one compiled kernel (an Amanatides-Woo walk per beam). The costmap keeps the Euclidean
distance field of its lethal cells, in the convention of :class:`~drlplan.world.distance_field.DistanceField`
(centre to centre, the map's border an obstacle), *capped* at ``distance_cap``: a capped field changes only
within the cap of a changed cell, so it is recomputed (exactly, by the separable transform of Felzenszwalb
and Huttenlocher) in a window around the cells that changed instead of over the whole map, when it is next
read: the control cycle's own tests read the lethal layer, so the scans between two plans cost one refresh.
Planners read clearance only up to their ``clearance_scale`` (1 m by default) and footprint discs much
less, so the cap changes no plan as long as it stays above those.

:meth:`Costmap.grid` hands planners an :class:`~drlplan.world.grid.OccupancyGrid` snapshot that carries this
field, so they do not recompute it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit
from scipy import ndimage

from drlplan.errors import InputError
from drlplan.world.distance_field import DistanceField
from drlplan.world.grid import FREE, OCCUPIED, OccupancyGrid

KNOWLEDGE_MODES = ("full", "none")

# Obstacle-layer cell states.
UNSEEN, CLEARED, MARKED = -1, 0, 1

#: How far past a reading (m) the marked point lies, and how far short of it clearing stops: an echo lies on
#: the face of the cell it hit, and the point must land inside that cell, not on the face.
HIT_DEPTH = 1e-6


@dataclass(frozen=True)
class CostmapParams:
    """Settings of the obstacle layer and the distance field (metres).

    Nav2's obstacle layer defaults to ``obstacle_max_range: 2.5`` and ``raytrace_max_range: 3.0``; here
    ``None`` means the lidar's own range, so that a robot without a map learns its surroundings from afar.
    """

    obstacle_max_range: float | None = None  # echoes closer than this mark obstacles; None: the lidar range
    raytrace_max_range: float | None = None  # rays clear at most this far; None: the lidar range
    distance_cap: float | None = 2.0  # distances beyond are stored as the cap; None: no cap (full recomputes)

    def __post_init__(self) -> None:
        for name in ("obstacle_max_range", "raytrace_max_range", "distance_cap"):
            value = getattr(self, name)
            if value is not None and not (isinstance(value, (int, float)) and not isinstance(value, bool)
                                          and math.isfinite(value) and value > 0):
                raise InputError(f"costmap: {name} must be a positive number or null, got {value!r}")


class Lidar(NamedTuple):
    """The sensor a scan comes from (the kernel's bundle): beam directions relative to the heading, the
    sensor's offset ahead of the rear axle and its maximum range, and the layer's two ranges."""

    beam_cos: np.ndarray
    beam_sin: np.ndarray
    offset: float  # m ahead of the rear axle
    max_range: float  # m; a reading this long is "no echo"
    obstacle_range: float  # m; shorter readings mark
    raytrace_range: float  # m; rays clear at most this far


class Layers(NamedTuple):
    """The costmap's cell arrays (the kernel's bundle), all ``(height, width)``."""

    static: np.ndarray  # bool: obstacles of the robot's map
    observed: np.ndarray  # int8: UNSEEN, CLEARED or MARKED by the obstacle layer
    lethal: np.ndarray  # bool: static | MARKED, what the robot treats as an obstacle


class Frame(NamedTuple):
    """Where the grid lies: cell size and the world position of its lower-left corner."""

    resolution: float
    origin_x: float
    origin_y: float


def lidar_geometry(beams: int, max_range: float, offset: float, params: CostmapParams = CostmapParams()) -> Lidar:
    """The :class:`Lidar` bundle of a 360-degree lidar of ``beams`` beams, beam ``k`` at ``2 pi k / beams``
    counter-clockwise from the heading (as :mod:`drlplan.sim.lidar` casts them)."""
    angles = 2.0 * math.pi * np.arange(beams) / beams
    obstacle = max_range if params.obstacle_max_range is None else min(params.obstacle_max_range, max_range)
    raytrace = max_range if params.raytrace_max_range is None else min(params.raytrace_max_range, max_range)
    return Lidar(np.cos(angles), np.sin(angles), float(offset), float(max_range), float(obstacle), float(raytrace))


class CostmapGrid(OccupancyGrid):
    """An :class:`OccupancyGrid` snapshot of a costmap whose :attr:`distance_field` is the costmap's own
    (capped) field instead of one computed again from the cells."""

    def __init__(self, data: np.ndarray, resolution: float, origin: tuple[float, float, float], source: str,
                 field: DistanceField):
        super().__init__(data, resolution, origin, source=source)
        self._field = field

    @property
    def distance_field(self) -> DistanceField:
        """The costmap's distance field at the time of the snapshot (capped at its ``distance_cap``)."""
        return self._field


class Costmap:
    """What the robot believes (see the module docstring).

    :param world: the true map; its extent and resolution are the costmap's.
    :param knowledge: ``full`` (the robot has the map) or ``none`` (it knows only the extent).
    :param hidden: optional boolean ``(height, width)`` mask of true obstacle cells left out of a ``full`` map.
    :param lidar: the sensor of the scans (:func:`lidar_geometry`).
    :param params: obstacle-layer ranges and the distance cap.
    """

    def __init__(self, world: OccupancyGrid, knowledge: str = "full", *, lidar: Lidar,
                 hidden: np.ndarray | None = None, params: CostmapParams = CostmapParams()):
        if knowledge not in KNOWLEDGE_MODES:
            raise InputError(f"map knowledge must be one of {', '.join(KNOWLEDGE_MODES)}, got {knowledge!r}")
        if hidden is not None:
            hidden = np.asarray(hidden, dtype=bool)
            if hidden.shape != world.data.shape:
                raise InputError(f"hidden obstacles: mask shape {hidden.shape} does not match the map "
                                 f"{world.data.shape}")
            if knowledge != "full":
                raise InputError("hidden obstacles need --map-knowledge full (with none, every obstacle is hidden)")
        self.world = world
        self.knowledge = knowledge
        self.lidar = lidar
        self.params = params
        self.frame = Frame(world.resolution, world.origin[0], world.origin[1])
        static = world.obstacles.copy() if knowledge == "full" else np.zeros(world.data.shape, dtype=bool)
        if hidden is not None:
            static &= ~hidden
        self.layers = Layers(static, np.full(world.data.shape, UNSEEN, dtype=np.int8), static.copy())
        self.cap = math.inf if params.distance_cap is None else float(params.distance_cap)
        self._distance = np.empty(world.data.shape)
        self._bbox = np.empty(4, dtype=np.int64)
        self._stale: list[int] | None = None  # the box of changed cells whose distances are not refreshed yet
        #: Counts the updates that changed a cell: snapshots and tests built on the costmap compare it.
        self.version = 0
        self._snapshot: tuple[int, CostmapGrid] | None = None
        self.recompute_distance()

    @property
    def lethal(self) -> np.ndarray:
        """Boolean ``(height, width)``: the cells the robot treats as obstacles now (do not write to it)."""
        return self.layers.lethal

    @property
    def seen(self) -> np.ndarray:
        """Boolean ``(height, width)``: cells the robot knows, from its map or its lidar."""
        if self.knowledge == "full":
            return np.ones(self.lethal.shape, dtype=bool)
        return self.layers.observed != UNSEEN

    @property
    def distance(self) -> np.ndarray:
        """The (capped) distance field, metres, brought up to date with the scans first (do not write to it)."""
        if self._stale is not None:
            self._refresh_distance(*self._stale)
            self._stale = None
        return self._distance

    def update(self, pose, ranges) -> int:
        """Apply one scan taken at rear-axle ``pose`` (x, y, theta); returns how many cells changed between
        free and lethal. The distance field around them is refreshed when it is next read (the control
        cycle's tests read the lethal cells only), so several scans between two plans cost one refresh."""
        ranges = np.ascontiguousarray(ranges, dtype=np.float64)
        if ranges.shape != self.lidar.beam_cos.shape:
            raise ValueError(f"a scan must have {self.lidar.beam_cos.shape[0]} ranges, got {ranges.shape}")
        x, y, th = (float(v) for v in pose[:3])
        changed = apply_scan_nb(self.layers, self.frame, self.lidar, x, y, th, ranges, self._bbox)
        if changed:
            box = [int(v) for v in self._bbox]
            if self._stale is not None:
                old = self._stale
                box = [min(old[0], box[0]), max(old[1], box[1]), min(old[2], box[2]), max(old[3], box[3])]
            self._stale = box
            self.version += 1
        return changed

    def recompute_distance(self) -> None:
        """Recompute the whole distance field from the lethal cells."""
        self._refresh_distance(0, self.lethal.shape[0] - 1, 0, self.lethal.shape[1] - 1)
        self._stale = None
        self.version += 1

    def _refresh_distance(self, r0: int, r1: int, c0: int, c1: int) -> None:
        h, w = self.lethal.shape
        if math.isinf(self.cap):
            r0, r1, c0, c1 = 0, h - 1, 0, w - 1
            grow = 0
        else:
            grow = int(math.ceil(self.cap / self.frame.resolution))
        distance_window_nb(self.lethal, self._distance, r0, r1, c0, c1, grow, self.frame.resolution, self.cap)

    def near_lethal(self, points: np.ndarray, clearance: float) -> np.ndarray:
        """Per world point ``(N, >=2)``: whether the centre of its cell is closer than ``clearance`` to a lethal
        cell's centre (or to the ring outside the map), as ``distance_field().at(x, y) < clearance`` says for a
        clearance under the cap, but read from the lethal layer, so it needs no refreshed distance field."""
        pts = np.ascontiguousarray(np.asarray(points, dtype=np.float64)[:, :2])
        out = np.zeros(pts.shape[0], dtype=np.bool_)
        _near_lethal_nb(self.lethal, self.frame, pts, float(clearance), out)
        return out

    def distance_field(self) -> DistanceField:
        """A snapshot of the (capped) distance field."""
        dist = self.distance.copy()
        dist.setflags(write=False)
        return DistanceField(dist, self.frame.resolution, (self.frame.origin_x, self.frame.origin_y))

    def grid(self) -> CostmapGrid:
        """A snapshot for planners: lethal cells occupied, everything else (unknown space too) free, with the
        costmap's distance field (made once per :attr:`version`)."""
        if self._snapshot is None or self._snapshot[0] != self.version:
            data = np.where(self.lethal, OCCUPIED, FREE).astype(np.int8)
            grid = CostmapGrid(data, self.world.resolution, self.world.origin, f"costmap of {self.world.source}",
                               self.distance_field())
            self._snapshot = (self.version, grid)
        return self._snapshot[1]


def hidden_obstacles(world: OccupancyGrid, count: int, rng: np.random.Generator) -> np.ndarray:
    """A mask of ``count`` obstacles of ``world`` chosen at random to hide from the robot's map: connected
    groups of obstacle cells (8-neighbours) that do not touch the map's border (walls stay known).
    Fewer are hidden when the map has fewer such obstacles."""
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 0:
        raise InputError(f"hidden obstacles: the count must be a non-negative integer, got {count!r}")
    labels, n = ndimage.label(world.obstacles, structure=np.ones((3, 3), dtype=bool))
    edge = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    candidates = np.setdiff1d(np.arange(1, n + 1), edge)
    chosen = rng.choice(candidates, size=min(int(count), candidates.size), replace=False)
    return np.isin(labels, chosen)


@njit(cache=True)
def _clear_ray(layers, frame, gx, gy, dx, dy, length, bbox, changed):
    """Clear the cells the segment from ``(gx, gy)`` (in cells) along unit ``(dx, dy)`` crosses within
    ``length`` cells (Amanatides-Woo); returns the updated count of cells turned free."""
    static, observed, lethal = layers
    h, w = lethal.shape
    c, r = int(math.floor(gx)), int(math.floor(gy))
    step_c = 1 if dx > 0.0 else -1
    step_r = 1 if dy > 0.0 else -1
    t_dc = abs(1.0 / dx) if dx != 0.0 else math.inf
    t_dr = abs(1.0 / dy) if dy != 0.0 else math.inf
    t_c = ((c + 1 - gx) if dx > 0.0 else (gx - c)) * t_dc if dx != 0.0 else math.inf
    t_r = ((r + 1 - gy) if dy > 0.0 else (gy - r)) * t_dr if dy != 0.0 else math.inf
    while 0 <= r < h and 0 <= c < w:
        if observed[r, c] != CLEARED:
            observed[r, c] = CLEARED
            if lethal[r, c] and not static[r, c]:
                lethal[r, c] = False
                changed = _grow_bbox(bbox, changed, r, c)
        if t_c < t_r:
            if t_c >= length:
                break
            c += step_c
            t_c += t_dc
        else:
            if t_r >= length:
                break
            r += step_r
            t_r += t_dr
    return changed


@njit(cache=True, inline="always")
def _grow_bbox(bbox, changed, r, c):
    if changed == 0:
        bbox[0], bbox[1], bbox[2], bbox[3] = r, r, c, c
    else:
        bbox[0], bbox[1] = min(bbox[0], r), max(bbox[1], r)
        bbox[2], bbox[3] = min(bbox[2], c), max(bbox[3], c)
    return changed + 1


@njit(cache=True)
def apply_scan_nb(layers, frame, lidar, x, y, th, ranges, bbox):
    """Mark and clear the obstacle layer from one scan (every ray clears first, then every echo marks, as
    Nav2 does); returns the number of cells that changed between free and lethal, and writes their bounding
    box ``(row0, row1, col0, col1)`` to ``bbox``. Readings of 0 (a sensor in an obstacle or off the map)
    carry no information and are skipped."""
    _, observed, lethal = layers
    res, ox, oy = frame
    beam_cos, beam_sin, offset, max_range, obstacle_range, raytrace_range = lidar
    h, w = lethal.shape
    c, s = math.cos(th), math.sin(th)
    sx, sy = x + offset * c, y + offset * s
    gx, gy = (sx - ox) / res, (sy - oy) / res
    changed = 0
    for k in range(ranges.shape[0]):
        rng = ranges[k]
        if not rng > 0.0:
            continue
        dx, dy = c * beam_cos[k] - s * beam_sin[k], s * beam_cos[k] + c * beam_sin[k]
        echo = rng < max_range
        length = min(rng - HIT_DEPTH if echo else rng, raytrace_range)
        if length > 0.0:
            changed = _clear_ray(layers, frame, gx, gy, dx, dy, length / res, bbox, changed)
    for k in range(ranges.shape[0]):
        rng = ranges[k]
        if not (0.0 < rng < max_range and rng < obstacle_range):
            continue
        dx, dy = c * beam_cos[k] - s * beam_sin[k], s * beam_cos[k] + c * beam_sin[k]
        col = int(math.floor(gx + (rng + HIT_DEPTH) / res * dx))
        row = int(math.floor(gy + (rng + HIT_DEPTH) / res * dy))
        if 0 <= row < h and 0 <= col < w:
            observed[row, col] = MARKED
            if not lethal[row, col]:
                lethal[row, col] = True
                changed = _grow_bbox(bbox, changed, row, col)
    return changed


@njit(cache=True)
def _envelope_row(f, out, z, v):
    """Felzenszwalb-Huttenlocher 1D squared distance transform of ``f`` (inf: no site) into ``out``;
    ``z`` and ``v`` are scratch of ``len(f) + 1`` and ``len(f)``."""
    n = f.shape[0]
    k = -1
    for q in range(n):
        if f[q] == math.inf:
            continue
        if k < 0:
            k = 0
            v[0] = q
            z[0] = -math.inf
            z[1] = math.inf
            continue
        while True:
            p = v[k]
            sq = ((f[q] + q * q) - (f[p] + p * p)) / (2.0 * (q - p))
            if sq <= z[k]:
                k -= 1
                if k < 0:
                    break
            else:
                break
        k += 1
        v[k] = q
        z[k] = -math.inf if k == 0 else sq
        z[k + 1] = math.inf
    if k < 0:
        out[:] = math.inf
        return
    j = 0
    for q in range(n):
        while z[j + 1] < q:
            j += 1
        d = q - v[j]
        out[q] = d * d + f[v[j]]


@njit(cache=True)
def _near_lethal_nb(lethal, frame, points, clearance, out):
    h, w = lethal.shape
    res = frame.resolution
    reach = int(math.ceil(clearance / res))
    limit = (clearance / res) ** 2
    for k in range(points.shape[0]):
        c = int(math.floor((points[k, 0] - frame.origin_x) / res))
        r = int(math.floor((points[k, 1] - frame.origin_y) / res))
        if not (0 <= r < h and 0 <= c < w):
            out[k] = True  # outside the map: the distance field reads 0 there
            continue
        for rr in range(r - reach, r + reach + 1):
            for cc in range(c - reach, c + reach + 1):
                if (rr - r) ** 2 + (cc - c) ** 2 >= limit:
                    continue
                if not (0 <= rr < h and 0 <= cc < w) or lethal[rr, cc]:
                    if rr >= -1 and rr <= h and cc >= -1 and cc <= w:  # the ring outside counts, no further
                        out[k] = True
                        break
            if out[k]:
                break


@njit(cache=True)
def distance_window_nb(lethal, distance, r0, r1, c0, c1, grow, res, cap):
    """Recompute ``distance`` (m, centre to centre, capped at ``cap``) on the cells within ``grow`` cells of
    the box ``[r0, r1] x [c0, c1]``, from the lethal cells within ``2 grow`` cells of it and the map's border
    (the ring of cells outside the map counts as obstacle). With ``grow >= cap / res`` that is exact: no
    other obstacle lies within the cap of a rewritten cell, and no other cell's capped distance changed."""
    h, w = lethal.shape
    # The computation window, one cell wider on each side: where it reaches past the map, that ring is the
    # map's border (obstacles); elsewhere its cells lie too far away to matter, and are read as they are.
    er0, er1 = max(r0 - 2 * grow - 1, -1), min(r1 + 2 * grow + 1, h)
    ec0, ec1 = max(c0 - 2 * grow - 1, -1), min(c1 + 2 * grow + 1, w)
    nh, nw = er1 - er0 + 1, ec1 - ec0 + 1
    g = np.empty((nh, nw))
    # Columns: the squared distance to the nearest site in the same column (two sweeps).
    for j in range(nw):
        c = ec0 + j
        last = -1
        for i in range(nh):
            r = er0 + i
            if not (0 <= r < h and 0 <= c < w) or lethal[r, c]:
                last = i
                g[i, j] = 0.0
            else:
                g[i, j] = math.inf if last < 0 else float(i - last)
        last = -1
        for i in range(nh - 1, -1, -1):
            if g[i, j] == 0.0:
                last = i
            elif last >= 0 and float(last - i) < g[i, j]:
                g[i, j] = float(last - i)
        for i in range(nh):
            g[i, j] = g[i, j] * g[i, j]
    # Rows: the lower envelope of parabolas over the column results.
    out = np.empty(nw)
    z = np.empty(nw + 1)
    v = np.empty(nw, dtype=np.int64)
    wr0, wr1 = max(r0 - grow, 0), min(r1 + grow, h - 1)
    wc0, wc1 = max(c0 - grow, 0), min(c1 + grow, w - 1)
    for r in range(wr0, wr1 + 1):
        i = r - er0
        _envelope_row(g[i], out, z, v)
        for c in range(wc0, wc1 + 1):
            d = math.sqrt(out[c - ec0]) * res
            distance[r, c] = d if d < cap else cap
