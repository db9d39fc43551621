"""The compiled search core shared by one-way Hybrid A* and the two-way search.

Two trees live side by side: tree 0 grows from the start with the primitives driven forward in time, tree 1
grows from the goal with the primitives driven backward in time (a node of tree 1 is a pose from which its
parent is reached by the primitive stored in it). One-way Hybrid A* only ever expands tree 0; tree 1 then
holds just the goal. A *bridge* is an exact Reeds-Shepp / Dubins shot from a tree-0 pose to a tree-1 pose,
collision-checked along its length; the analytic expansion of Hybrid A* is the bridge to the other tree's
root. Every collision-free bridge is a candidate path ``start -> node0 -> bridge -> node1 -> goal``.

:func:`run_search` expands up to ``chunk`` nodes and returns, so the Python driver can check the clock and
grow the arrays between calls. All state lives in the arrays passed in, in named bundles (``typing.NamedTuple``,
which numba passes as a plain tuple): :class:`Trees` (nodes, open lists, cell tables, bridge partners), the
search counters (a one-row :data:`SEARCH_COUNTS` array), :class:`Candidates`, the heuristic's
:class:`~drlplan.planning.heuristics.Wavefront`, the footprint checker's arrays, the
:class:`~drlplan.planning.motion.MotionTable`, the :class:`SearchGrid` and the :class:`SearchSettings`. Nodes and
counters are numpy structured arrays, so the kernels read and write them by field name.

Speed: in compiled code every array handed to a function (inlined or not), and every view of one, costs an
atomic reference count, which profiling showed to be a quarter to a third of a plan. So the bundles are
unpacked once per call of :func:`run_search` and the small helpers, inlined, take only the arrays they use;
scalars travel in named tuples of plain numbers (settings, grid, poses) and single nodes and counters as
records (pointers into their array), neither of which is reference counted; the per-pose disc test takes only
the two arrays it reads, and the exact footprint test and the wavefront's growth are called only when they
are needed.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, types
from numba.typed import Dict

from drlplan.geometry.angles import wrap_angle_nb
from drlplan.geometry.curve_path import advance_nb, to_local_nb
from drlplan.geometry.dubins import dubins_length_nb, dubins_solve_into_nb
from drlplan.geometry.reeds_shepp import rs_length_nb, rs_length_upper_nb, rs_solve_into_nb
from drlplan.planning.cost import CostModel, clearance_factor_nb, motion_cost_nb
from drlplan.planning.heuristics import obstacle_distance_nb, wavefront_distance_nb
from drlplan.world.collision import disc_reach_nb, discs_clear_nb, pose_clearance_nb, sweep_allowance_nb
from drlplan.world.sweep import step_hits_nb

#: A tree node. ``parent`` is -1 at the root, ``primitive`` the motion primitive that reaches the node from its
#: parent (tree 0) or its parent from it (tree 1; -1 at the root), ``cell`` the search cell; ``length`` is the
#: arc length driven from the root; ``tried`` is 1 + the expansion count when the node was last tried as a
#: bridge partner (0: never).
NODE = np.dtype([("x", np.float64), ("y", np.float64), ("theta", np.float64), ("cost", np.float64),
                 ("heuristic", np.float64), ("parent", np.int64), ("primitive", np.int64), ("cell", np.int64),
                 ("length", np.float64), ("tried", np.int64)])
#: The counters of one tree: nodes stored, entries in its open list (a binary heap), nodes expanded,
#: expansions since its last analytic shot, and its node of lowest heuristic (tree 0: the partial path's end).
TREE_COUNTS = np.dtype([("nodes", np.int64), ("heap", np.int64), ("expanded", np.int64),
                        ("since_shot", np.int64), ("closest", np.int64)])
#: The counters of a whole search: expansions of both trees, candidates found, the expansions when the first
#: was found, analytic shots (at the other tree's root) and bridge shots (at other nodes) tried.
SEARCH_COUNTS = np.dtype([("expansions", np.int64), ("candidates", np.int64), ("first_solution", np.int64),
                          ("analytic_shots", np.int64), ("bridge_shots", np.int64)])
#: A candidate path ``start -> node0 (tree 0) -> exact curve of ``segments`` segments -> node1 (tree 1) -> goal``
#: with its search cost, the expansion count when it was found and its length.
CANDIDATE = np.dtype([("node0", np.int64), ("node1", np.int64), ("cost", np.float64), ("segments", np.int64),
                      ("found_at", np.int64), ("length", np.float64)])
#: Segments of an exact Reeds-Shepp / Dubins curve, at most.
MAX_SEGMENTS = 5
# Return codes of run_search.
RUNNING, DONE, EXHAUSTED, ITERATION_LIMIT = range(4)
#: Recent nodes each bucket of the bridge-partner table keeps (a ring).
BUCKET_SLOTS = 8


class Pose(NamedTuple):
    """A pose (m, m, rad)."""

    x: float
    y: float
    theta: float


class SearchGrid(NamedTuple):
    """The search lattice (cells of ``cell`` metres, ``headings`` heading bins) and the bridge-partner buckets
    over the same extent."""

    origin_x: float
    origin_y: float
    cell: float
    width: int
    height: int
    headings: int
    bucket_size: float
    buckets_x: int
    buckets_y: int


class SearchSettings(NamedTuple):
    """The scalars of one search (a plain tuple of numbers in compiled code: free to pass around)."""

    cost: CostModel
    start: Pose
    goal: Pose
    turning_radius: float  # m
    allow_reverse: bool  # Reeds-Shepp (True) or Dubins curves and primitives
    goal_tree_grows: bool  # the goal tree is expanded and bridged to (two-way search); else it is just the goal
    analytic_expansion_ratio: float
    max_shot_length: float  # m; longer exact curves are not tried
    check_step: float  # m; poses along a motion are checked at most this far apart
    goal_tolerance: float  # m; with yaw_tolerance, a node this close to the goal is a candidate (0: exact)
    yaw_tolerance: float  # rad
    bridge_radius: float  # m (plus the heading mismatch times the radius)
    bridge_tries: int  # nearest bridge partners tried per expansion (at most BUCKET_SLOTS)
    bridge_retry_interval: int  # expansions before a partner is tried again
    max_iterations: int  # expansions, both trees together
    candidate_expansion_factor: float  # stop at this many times the first solution's expansions
    candidate_gap_tolerance: float  # ... or once the shortest candidate is this close to the start's heuristic
    goal_tree_share: float  # of the expansions after the probe
    goal_tree_probe: float  # start-tree expansions before the goal tree grows
    centre_offset: float  # m from the rear axle to the footprint's centre, where the 2D heuristic is read
    start_distance: float  # m; the 2D wavefront's distance from the goal to the start
    heuristic_weight: float  # the open lists order nodes by cost + weight * heuristic (1: A*)


class Trees(NamedTuple):
    """Both search trees (index 0: from the start, 1: from the goal), their open lists and bridge partners.

    (Their cell tables, typed dicts, travel beside the bundle: a typed dict inside a tuple makes numba's
    dispatch of every call take a millisecond.)"""

    nodes: np.ndarray  # (2, N) NODE
    closed: np.ndarray  # (2, N) bool: expanded
    heap_keys: np.ndarray  # (2, N) f = cost + heuristic of each open-list entry (a binary heap per tree)
    heap_nodes: np.ndarray  # (2, N) int64: the node of each entry
    counts: np.ndarray  # (2,) TREE_COUNTS
    partners: np.ndarray  # (2, B, BUCKET_SLOTS) int64: recent nodes of each bucket (bridge partners)
    partner_counts: np.ndarray  # (2, B) int64: nodes ever added to each bucket


class Candidates(NamedTuple):
    """The candidate paths found so far (``SearchCounts.candidates`` of them) and the exact curves joining them."""

    found: np.ndarray  # (K,) CANDIDATE
    segment_types: np.ndarray  # (K, MAX_SEGMENTS) int8: -1 right, 0 straight, 1 left
    segment_lengths: np.ndarray  # (K, MAX_SEGMENTS): signed, in turning radii


class ShotScratch(NamedTuple):
    """The arrays :func:`shot` writes into (kernels trying many shots reuse them rather than allocate)."""

    segment_types: np.ndarray  # (MAX_SEGMENTS,) int8
    segment_lengths: np.ndarray  # (MAX_SEGMENTS,)
    work: np.ndarray  # (4, MAX_SEGMENTS): each segment's start pose and step count
    corners: np.ndarray  # (4, 2): the footprint corners of the exact test


def new_candidates(count: int) -> Candidates:
    """Room for ``count`` candidates."""
    return Candidates(np.zeros(count, dtype=CANDIDATE), np.zeros((count, MAX_SEGMENTS), dtype=np.int8),
                      np.zeros((count, MAX_SEGMENTS)))


@njit(cache=True)
def new_cell_tables():
    """The two trees' empty search-cell -> node tables (made compiled: much cheaper than from Python)."""
    return (Dict.empty(key_type=types.int64, value_type=types.int64),
            Dict.empty(key_type=types.int64, value_type=types.int64))


@njit(cache=True)
def add_cell(cells, key, node):
    """``cells[key] = node`` compiled and cached: done from Python, numba compiles the typed dict's insertion
    anew in every process (about 0.7 s of a command's start-up)."""
    cells[key] = node


@njit(cache=True)
def new_shot_scratch():
    """A :class:`ShotScratch` for :func:`shot` to write into."""
    return ShotScratch(np.zeros(MAX_SEGMENTS, dtype=np.int8), np.zeros(MAX_SEGMENTS), np.zeros((4, MAX_SEGMENTS)),
                       np.empty((4, 2)))


@njit(cache=True, inline="always")
def _heap_push(heap_keys, heap_nodes, tree_counts, t, key, node):
    i = tree_counts[t].heap
    tree_counts[t].heap = i + 1
    while i > 0:
        parent = (i - 1) >> 1
        if heap_keys[t, parent] <= key:
            break
        heap_keys[t, i] = heap_keys[t, parent]
        heap_nodes[t, i] = heap_nodes[t, parent]
        i = parent
    heap_keys[t, i] = key
    heap_nodes[t, i] = node


@njit(cache=True, inline="always")
def _heap_pop(heap_keys, heap_nodes, tree_counts, t):
    top = heap_nodes[t, 0]
    n = tree_counts[t].heap - 1
    tree_counts[t].heap = n
    if n > 0:
        key, node = heap_keys[t, n], heap_nodes[t, n]
        i = 0
        while True:
            child = 2 * i + 1
            if child >= n:
                break
            if child + 1 < n and heap_keys[t, child + 1] < heap_keys[t, child]:
                child += 1
            if heap_keys[t, child] >= key:
                break
            heap_keys[t, i] = heap_keys[t, child]
            heap_nodes[t, i] = heap_nodes[t, child]
            i = child
        heap_keys[t, i] = key
        heap_nodes[t, i] = node
    return top


@njit(cache=True)
def push_root(trees, t, key):
    """Put tree t's root (node 0) on its open list with priority ``key``."""
    _heap_push(trees.heap_keys, trees.heap_nodes, trees.counts, t, key, 0)


@njit(cache=True, inline="always")
def cell_key(x, y, th, grid):
    """Search-cell index of a pose, or -1 outside the search grid."""
    ix = int(math.floor((x - grid.origin_x) / grid.cell))
    iy = int(math.floor((y - grid.origin_y) / grid.cell))
    if ix < 0 or iy < 0 or ix >= grid.width or iy >= grid.height:
        return -1
    it = int(math.floor((wrap_angle_nb(th) + math.pi) / (2.0 * math.pi) * grid.headings)) % grid.headings
    return (iy * grid.width + ix) * grid.headings + it


@njit(cache=True, inline="always")
def curve_length(ax, ay, ath, bx, by, bth, radius, reverse):
    """Obstacle-free Reeds-Shepp (``reverse``) or Dubins length (m) from pose a to pose b."""
    x, y, phi = to_local_nb(ax, ay, ath, bx, by, bth, radius)
    return radius * (rs_length_nb(x, y, phi) if reverse else dubins_length_nb(x, y, phi))


@njit(cache=True, inline="always")
def heuristic(t, x, y, th, wavefront, grid, settings):
    """max(2D part, curve length of the rear axle) to tree t's target (the goal for tree 0, the start for 1).

    ``wavefront`` is the 2D wavefront from the goal, taken at the footprint's centre. Tree 1 needs the
    distance from the start instead; by the triangle inequality ``D(start, n) >= D(start, goal) - D(n, goal)``,
    so one wavefront serves both trees (``settings.start_distance`` is ``D(start, goal)``).
    """
    col, row = _centre_cell(x, y, th, wavefront.resolution, grid.origin_x, grid.origin_y, settings.centre_offset)
    return _combine(t, wavefront_distance_nb(wavefront, col, row), x, y, th, settings)


@njit(cache=True, inline="always")
def _centre_cell(x, y, th, resolution, origin_x, origin_y, centre_offset):
    return (int(math.floor((x + centre_offset * math.cos(th) - origin_x) / resolution)),
            int(math.floor((y + centre_offset * math.sin(th) - origin_y) / resolution)))


@njit(cache=True, inline="always")
def _combine(t, d, x, y, th, settings):
    """:func:`heuristic` once the 2D distance ``d`` of the node's centre cell is known."""
    s, g = settings.start, settings.goal
    radius, reverse = settings.turning_radius, settings.allow_reverse
    if t == 0:
        return _at_least_curve(d, x, y, th, g.x, g.y, g.theta, radius, reverse)
    if not math.isfinite(d):
        return d
    return _at_least_curve(settings.start_distance - d, s.x, s.y, s.theta, x, y, th, radius, reverse)


@njit(cache=True, inline="always")
def _at_least_curve(d, ax, ay, ath, bx, by, bth, radius, reverse):
    """``max(d, curve_length(a, b))``; the full Reeds-Shepp solve (about 1 us) is skipped when a cheap upper
    bound of the length is already below ``d``, as it often is where obstacles force a detour."""
    x, y, phi = to_local_nb(ax, ay, ath, bx, by, bth, radius)
    if not reverse:
        return max(d, radius * dubins_length_nb(x, y, phi))
    # (the bound is no shorter than the straight line, so it is only worth computing past that)
    if d > radius * math.hypot(x, y) and radius * rs_length_upper_nb(x, y, phi) < d * (1.0 - 1e-12):
        return d
    return max(d, radius * rs_length_nb(x, y, phi))


@njit(cache=True)
def shot(ax, ay, ath, bx, by, bth, dir_in, dir_out, max_cost, settings, collision_arrays, collision_scalars,
         scratch):
    """Try the exact curve from pose a to pose b; its ``n`` segments are written into ``scratch``'s segment
    arrays (unit radius; see :class:`ShotScratch`).

    Returns ``(ok, cost, n)``; ``dir_in`` / ``dir_out`` are the directions driven into a and out of b (0:
    none), charged a cusp penalty when the curve changes gear against them. A curve costing ``max_cost`` or
    more is refused before its collision check (and after it, with the clearance term, when that is on: each
    step of the check is then a piece of motion of the cost model).
    """
    types, lengths, work, corners = scratch
    radius, cost_model = settings.turning_radius, settings.cost
    x, y, phi = to_local_nb(ax, ay, ath, bx, by, bth, radius)
    if settings.allow_reverse:
        n = rs_solve_into_nb(x, y, phi, types, lengths)
    else:
        n = dubins_solve_into_nb(x, y, phi, types, lengths)
    total = 0.0
    for i in range(n):
        total += abs(lengths[i])
    if total * radius > settings.max_shot_length:
        return False, np.inf, n
    cost = _curve_cost(n, types, lengths, work, radius, cost_model, dir_in, dir_out, collision_arrays,
                       collision_scalars, False)
    if cost >= max_cost:
        return False, np.inf, n
    # Collision check in steps at most ``check_step`` metres long (segment i split into m_i equal parts), each
    # cleared by its probe's discs or else by the exact swept test, in bisection order over their sequence
    # (the middle first, then the quarters, ...): the ends are free tree nodes, and a shot that collides (most
    # do) mostly does so in between, which this order reaches soonest.
    # work rows: the pose where each segment starts (x, y, theta) and m_i.
    step = settings.check_step
    dist, discs = collision_arrays[0], collision_arrays[2]
    reach = disc_reach_nb(discs)
    px, py, pth = ax, ay, ath
    count = 0
    for i in range(n):
        work[0, i], work[1, i], work[2, i] = px, py, pth
        work[3, i] = 0.0
        if lengths[i] != 0.0:
            m_i = max(1, int(math.ceil(abs(lengths[i]) * radius / step)))
            work[3, i] = m_i
            count += m_i
            px, py, pth = advance_nb(px, py, pth, types[i], lengths[i], radius)
    span = 1
    while 2 * span <= count:
        span *= 2
    while span >= 1:
        for k in range(span, count + 1, 2 * span):  # the odd multiples of span: each pose once overall
            i, j = 0, k
            while j > work[3, i]:
                j -= int(work[3, i])
                i += 1
            kappa, ds = types[i] / radius, lengths[i] * radius / work[3, i]
            probe = j - 0.5 if types[i] != 0 else j  # the middle of a turning step, the end of a straight one
            qx, qy, qth = advance_nb(work[0, i], work[1, i], work[2, i], types[i], lengths[i] * (probe / work[3, i]),
                                     radius)
            if discs_clear_nb(qx, qy, qth, dist, discs, collision_scalars, sweep_allowance_nb(kappa, ds, reach)):
                continue
            qx, qy, qth = advance_nb(work[0, i], work[1, i], work[2, i], types[i],
                                     lengths[i] * ((j - 1) / work[3, i]), radius)
            if step_hits_nb(qx, qy, qth, kappa, ds, collision_arrays, collision_scalars, corners, reach):
                return False, np.inf, n
        span //= 2
    if cost_model.cost_penalty > 0.0:
        cost = _curve_cost(n, types, lengths, work, radius, cost_model, dir_in, dir_out, collision_arrays,
                           collision_scalars, True)
        if cost >= max_cost:
            return False, np.inf, n
    return True, cost, n


@njit(cache=True)
def _curve_cost(n, types, lengths, work, radius, cost_model, dir_in, dir_out, collision_arrays, collision_scalars,
                clearance):
    """The cost of :func:`shot`'s curve: each segment one piece of motion, or (``clearance``) each of its checked
    steps (``work``) a piece with the clearance term; the gear change against ``dir_in`` / ``dir_out``."""
    cost = 0.0
    prev_dir = dir_in
    prev_kappa = 0.0
    has_prev = dir_in != 0.0
    for i in range(n):
        if lengths[i] == 0.0:
            continue
        d = 1.0 if lengths[i] > 0.0 else -1.0
        kappa = types[i] / radius
        if not clearance:
            cost += motion_cost_nb(cost_model, abs(lengths[i]) * radius, kappa, d, prev_kappa, prev_dir, has_prev)
        else:
            m_i = int(work[3, i])
            ds = abs(lengths[i]) * radius / m_i
            for j in range(1, m_i + 1):  # the segment's steps: its penalties, the cusp on the first alone
                x, y, th = advance_nb(work[0, i], work[1, i], work[2, i], types[i], lengths[i] * (j / m_i), radius)
                cost += motion_cost_nb(cost_model, ds, kappa, d, prev_kappa, prev_dir if j == 1 else d, has_prev) \
                    * clearance_factor_nb(cost_model, pose_clearance_nb(x, y, th, collision_arrays,
                                                                        collision_scalars))
        prev_dir, prev_kappa, has_prev = d, kappa, True
    if dir_out != 0.0 and has_prev and dir_out != prev_dir:
        cost += cost_model.cusp_penalty
    return cost


@njit(cache=True, inline="always")
def _add_candidate(found, segment_types, segment_lengths, search, node0, node1, cost, length, n, types, lengths):
    k = search.candidates
    for i in range(k):  # the same path found twice is not a new candidate
        if abs(found[i].cost - cost) <= 1e-9 * max(1.0, cost):
            return False
    if k >= found.shape[0]:
        return False
    c = found[k]
    c.node0, c.node1, c.cost, c.segments = node0, node1, cost, n
    c.found_at, c.length = search.expansions, length
    segment_types[k, :] = types
    segment_lengths[k, :] = lengths
    search.candidates = k + 1
    if k == 0:
        search.first_solution = search.expansions
    return True


@njit(cache=True, inline="always")
def _shortest(found, search):
    best = np.inf
    for k in range(search.candidates):
        best = min(best, found[k].length)
    return best


@njit(cache=True, inline="always")
def _bucket_index(x, y, grid):
    bx = int(math.floor((x - grid.origin_x) / grid.bucket_size))
    by = int(math.floor((y - grid.origin_y) / grid.bucket_size))
    if bx < 0 or by < 0 or bx >= grid.buckets_x or by >= grid.buckets_y:
        return -1
    return by * grid.buckets_x + bx


@njit(cache=True, inline="always")
def _bucket_add(partners, partner_counts, t, b, node):
    if b < 0:
        return
    k = partner_counts[t, b]
    partners[t, b, k % BUCKET_SLOTS] = node
    partner_counts[t, b] = k + 1


@njit(cache=True, inline="always")
def _node_dir(nodes, t, i, primitive_direction):
    p = nodes[t, i].primitive
    return 0.0 if p < 0 else primitive_direction[p]


@njit(cache=True, inline="always")
def _try_join(t, i, j, analytic, nodes, primitive_direction, settings, collision_arrays, collision_scalars, scratch,
              found, segment_types, segment_lengths, search, max_cost):
    """Bridge node i of tree t with node j of the other tree (``analytic``: j is its root, the analytic
    expansion); record a candidate when it is free and the joined path costs less than ``max_cost``."""
    n0, n1 = (i, j) if t == 0 else (j, i)
    a, b = nodes[0, n0], nodes[1, n1]
    ok, cost, n = shot(a.x, a.y, a.theta, b.x, b.y, b.theta, _node_dir(nodes, 0, n0, primitive_direction),
                       _node_dir(nodes, 1, n1, primitive_direction), max_cost - a.cost - b.cost, settings,
                       collision_arrays, collision_scalars, scratch)
    if analytic:
        search.analytic_shots += 1
    else:
        search.bridge_shots += 1
    if ok:
        types, lengths = scratch.segment_types, scratch.segment_lengths
        bridge = 0.0
        for k in range(n):
            bridge += abs(lengths[k]) * settings.turning_radius
        _add_candidate(found, segment_types, segment_lengths, search, n0, n1, a.cost + b.cost + cost,
                       a.length + b.length + bridge, n, types, lengths)
    return ok


@njit(cache=True, inline="always")
def _partners_near(partners, partner_counts, nodes, o, x, y, grid, reach):
    """Whether tree o has a node (other than its root) within ``reach`` of (x, y) in the 3 x 3 buckets around
    it: most expansions of a big tree have none of a small one nearby, and then :func:`_bridge` (with its many
    arrays, each an atomic reference count) is not entered at all."""
    bx = int(math.floor((x - grid.origin_x) / grid.bucket_size))
    by = int(math.floor((y - grid.origin_y) / grid.bucket_size))
    for yy in range(max(by - 1, 0), min(by + 2, grid.buckets_y)):
        for xx in range(max(bx - 1, 0), min(bx + 2, grid.buckets_x)):
            b = yy * grid.buckets_x + xx
            for k in range(min(partner_counts[o, b], BUCKET_SLOTS)):
                j = partners[o, b, k]
                if j != 0 and math.hypot(nodes[o, j].x - x, nodes[o, j].y - y) <= reach:
                    return True
    return False


@njit(cache=True, inline="always")
def _bridge(t, i, nodes, partners, partner_counts, primitive_direction, grid, settings, collision_arrays,
            collision_scalars, scratch, found, segment_types, segment_lengths, search, best_j, best_d):
    """Try bridges from node i of tree t to the other tree's most promising recent nodes nearby."""
    node = nodes[t, i]
    x, y, th, g = node.x, node.y, node.theta, node.cost
    best_cost = np.inf
    for k in range(search.candidates):
        best_cost = min(best_cost, found[k].cost)
    o = 1 - t
    bx = int(math.floor((x - grid.origin_x) / grid.bucket_size))
    by = int(math.floor((y - grid.origin_y) / grid.bucket_size))
    tries = settings.bridge_tries
    for k in range(tries):  # scratch: the nearest partners so far, nearest first
        best_j[k] = -1
        best_d[k] = np.inf
    for yy in range(max(by - 1, 0), min(by + 2, grid.buckets_y)):
        for xx in range(max(bx - 1, 0), min(bx + 2, grid.buckets_x)):
            b = yy * grid.buckets_x + xx
            for s in range(min(partner_counts[o, b], BUCKET_SLOTS)):
                j = partners[o, b, s]
                if j == 0:
                    continue  # the root is the analytic expansion's business
                partner = nodes[o, j]
                # A partner tried a moment ago (most likely from this node's parent) is left to rest.
                if partner.tried > 0 and search.expansions - partner.tried < settings.bridge_retry_interval:
                    continue
                # A partner is close when the gap plus the heading mismatch (a misaligned bridge
                # needs turns or cusps) is within the bridge radius; partners are ranked by that
                # plus their cost to their root, a cheap estimate of the joined path's cost.
                d = math.hypot(partner.x - x, partner.y - y) \
                    + settings.turning_radius * abs(wrap_angle_nb(partner.theta - th))
                if d > settings.bridge_radius:
                    continue
                d += partner.cost
                if g + d >= best_cost:
                    continue
                # keep the nearest few (insertion into a tiny sorted list)
                k = tries - 1
                if d >= best_d[k]:
                    continue
                while k > 0 and best_d[k - 1] > d:
                    best_d[k] = best_d[k - 1]
                    best_j[k] = best_j[k - 1]
                    k -= 1
                best_d[k] = d
                best_j[k] = j
    for k in range(tries):
        if best_j[k] < 0:
            break
        nodes[o, best_j[k]].tried = search.expansions + 1
        _try_join(t, i, best_j[k], False, nodes, primitive_direction, settings, collision_arrays, collision_scalars,
                  scratch, found, segment_types, segment_lengths, search, best_cost)


@njit(cache=True)
def run_search(trees, start_cells, goal_cells, counts, candidates, wavefront, collision_arrays, collision_scalars,
               motion, grid, settings, chunk):
    """Expand up to ``chunk`` nodes; see the module docstring. ``start_cells`` / ``goal_cells`` map the search
    cells of trees 0 / 1 to their nodes (:func:`new_cell_tables`); ``counts`` is a one-row SEARCH_COUNTS
    array; ``motion`` a :class:`~drlplan.planning.motion.MotionTable`. Returns RUNNING, DONE, EXHAUSTED or
    ITERATION_LIMIT."""
    # The arrays are taken out of their bundles once per call: each handed on costs a reference count.
    nodes, closed, heap_keys, heap_nodes, tree_counts = trees.nodes, trees.closed, trees.heap_keys, \
        trees.heap_nodes, trees.counts
    partners, partner_counts = trees.partners, trees.partner_counts
    found, segment_types, segment_lengths = candidates
    primitive_curvature, primitive_direction = motion.curvature, motion.direction
    primitive_offsets, primitive_probes, primitive_length = motion.offsets, motion.probes, motion.length
    search = counts[0]
    scratch = new_shot_scratch()
    dist, discs = collision_arrays[0], collision_arrays[2]
    h_dist, h_settled = wavefront.distance, wavefront.settled
    h_rows, h_cols = wavefront.blocked.shape
    goal = settings.goal
    cost_model = settings.cost
    best_j = np.empty(BUCKET_SLOTS, dtype=np.int64)
    best_d = np.empty(BUCKET_SLOTS)
    n_prims = primitive_curvature.shape[0]
    step_len = primitive_length / primitive_offsets.shape[1]
    reach = disc_reach_nb(discs)
    max_iter = settings.max_iterations
    for _ in range(chunk):
        limit = max_iter
        if search.candidates > 0:
            limit = min(max_iter, math.ceil(settings.candidate_expansion_factor * max(search.first_solution, 1.0)))
            if search.candidates >= found.shape[0] or search.expansions >= limit \
                    or _shortest(found, search) <= (1.0 + settings.candidate_gap_tolerance) * nodes[0, 0].heuristic:
                return DONE
        elif search.expansions >= max_iter:
            return ITERATION_LIMIT
        # Pick the tree: after the probe, the goal tree gets its share of the expansions.
        t = 0
        if settings.goal_tree_grows and tree_counts[0].expanded >= settings.goal_tree_probe:
            if tree_counts[1].expanded < settings.goal_tree_share * (search.expansions - settings.goal_tree_probe + 1):
                t = 1
            if tree_counts[t].heap == 0:
                t = 1 - t
        if tree_counts[t].heap == 0:
            return DONE if search.candidates > 0 else EXHAUSTED
        i = _heap_pop(heap_keys, heap_nodes, tree_counts, t)
        if closed[t, i]:
            continue
        cells = start_cells if t == 0 else goal_cells
        node = nodes[t, i]
        key = node.cell
        if cells[key] != i:  # superseded by a cheaper node in the same cell
            continue
        closed[t, i] = True
        search.expansions += 1
        tree_counts[t].expanded += 1
        x, y, th, g = node.x, node.y, node.theta, node.cost
        h_cells = node.heuristic / grid.cell
        # Analytic expansion: a shot at the other tree's root, more often near it.
        tree_counts[t].since_shot += 1
        if tree_counts[t].since_shot >= max(1.0, math.floor(h_cells / max(settings.analytic_expansion_ratio, 1e-9))):
            tree_counts[t].since_shot = 0
            _try_join(t, i, 0, True, nodes, primitive_direction, settings, collision_arrays, collision_scalars,
                      scratch, found, segment_types, segment_lengths, search, np.inf)
        if settings.goal_tree_grows and _partners_near(partners, partner_counts, nodes, 1 - t, x, y, grid,
                                                       settings.bridge_radius):
            _bridge(t, i, nodes, partners, partner_counts, primitive_direction, grid, settings, collision_arrays,
                    collision_scalars, scratch, found, segment_types, segment_lengths, search, best_j, best_d)
        # Successors.
        p_in = node.primitive
        len_in = node.length
        has_prev = p_in >= 0
        prev_kappa = primitive_curvature[p_in] if has_prev else 0.0
        prev_dir = primitive_direction[p_in] if has_prev else 0.0
        c, s = math.cos(th), math.sin(th)
        sign = 1.0 if t == 0 else -1.0
        last = primitive_offsets.shape[1] - 1
        for p in range(n_prims):
            # Tree 1 drives the primitive backward in time: (dx, dy, dtheta) -> (-dx, dy, -dtheta).
            dxe, dye = sign * primitive_offsets[p, last, 0], primitive_offsets[p, last, 1]
            dthe = sign * primitive_offsets[p, last, 2]
            nx = x + c * dxe - s * dye
            ny = y + s * dxe + c * dye
            nth = wrap_angle_nb(th + dthe)
            nkey = cell_key(nx, ny, nth, grid)
            if nkey < 0 or nkey == key:
                continue
            step_cost = motion_cost_nb(cost_model, primitive_length, primitive_curvature[p], primitive_direction[p],
                                       prev_kappa, prev_dir, has_prev)
            if cost_model.cost_penalty > 0.0:
                step_cost *= clearance_factor_nb(cost_model, pose_clearance_nb(nx, ny, nth, collision_arrays,
                                                                               collision_scalars))
            ng = g + step_cost
            if nkey in cells:
                old = cells[nkey]
                if closed[t, old] or nodes[t, old].cost <= ng:
                    continue
            # The primitive's steps, each cleared by its probe's discs or else by the exact swept test.
            hit = False
            ds = sign * primitive_direction[p] * step_len
            extra = sweep_allowance_nb(primitive_curvature[p], ds, reach)
            for q in range(last + 1):
                qx, qy, qth = sign * primitive_probes[p, q, 0], primitive_probes[p, q, 1], \
                    sign * primitive_probes[p, q, 2]
                if discs_clear_nb(x + c * qx - s * qy, y + s * qx + c * qy, th + qth, dist, discs, collision_scalars,
                                  extra):
                    continue
                px, py, pth = x, y, th
                if q > 0:
                    qx, qy, qth = sign * primitive_offsets[p, q - 1, 0], primitive_offsets[p, q - 1, 1], \
                        sign * primitive_offsets[p, q - 1, 2]
                    px, py, pth = x + c * qx - s * qy, y + s * qx + c * qy, th + qth
                if step_hits_nb(px, py, pth, primitive_curvature[p], ds, collision_arrays, collision_scalars,
                                scratch.corners, reach):
                    hit = True
                    break
            if hit:
                continue
            # The heuristic, reading the wavefront's settled cells directly (each array handed to a helper in
            # this loop costs an atomic reference count) and growing it only when needed.
            col, row = _centre_cell(nx, ny, nth, wavefront.resolution, grid.origin_x, grid.origin_y,
                                    settings.centre_offset)
            if 0 <= row < h_rows and 0 <= col < h_cols and h_settled[row * h_cols + col]:
                d2 = h_dist[row * h_cols + col]
            else:
                d2 = wavefront_distance_nb(wavefront, col, row)
            h = _combine(t, d2, nx, ny, nth, settings)
            if not math.isfinite(h):
                continue
            k = tree_counts[t].nodes
            child = nodes[t, k]
            child.x, child.y, child.theta = nx, ny, nth
            child.cost, child.heuristic, child.parent = ng, h, i
            child.primitive, child.cell, child.length = p, nkey, len_in + primitive_length
            child.tried = 0
            closed[t, k] = False
            tree_counts[t].nodes = k + 1
            cells[nkey] = k
            _heap_push(heap_keys, heap_nodes, tree_counts, t, ng + settings.heuristic_weight * h, k)
            _bucket_add(partners, partner_counts, t, _bucket_index(nx, ny, grid), k)
            if t == 0 and h < nodes[0, tree_counts[0].closest].heuristic:
                tree_counts[0].closest = k
            if t == 0 and settings.goal_tolerance > 0.0 and math.hypot(nx - goal.x, ny - goal.y) <= \
                    settings.goal_tolerance and abs(wrap_angle_nb(nth - goal.theta)) <= settings.yaw_tolerance:
                _add_candidate(found, segment_types, segment_lengths, search, k, 0, ng, child.length, 0,
                               np.zeros(MAX_SEGMENTS, dtype=np.int8), np.zeros(MAX_SEGMENTS))
    return RUNNING
