"""The compiled search core shared by one-way Hybrid A* and the two-way search.

Two trees live side by side: tree 0 grows from the start with the primitives driven forward in time, tree 1
grows from the goal with the primitives driven backward in time (a node of tree 1 is a pose from which its
parent is reached by the primitive stored in it). One-way Hybrid A* only ever expands tree 0; tree 1 then
holds just the goal. A *bridge* is an exact Reeds-Shepp / Dubins shot from a tree-0 pose to a tree-1 pose,
collision-checked along its length; the analytic expansion of Hybrid A* is the bridge to the other tree's
root. Every collision-free bridge is a candidate path ``start -> node0 -> bridge -> node1 -> goal``.

:func:`run_search` expands up to ``chunk`` nodes and returns, so the Python driver can check the clock and
grow the arrays between calls. All state lives in the arrays passed in.

Speed: in compiled code every array handed to a function (inlined or not), and every view of one, costs an
atomic reference count, which profiling showed to be a quarter to a third of a plan. So the small helpers are
inlined, rows are read as scalars rather than views, the per-pose disc test takes only the two arrays it reads,
and the exact footprint test and the wavefront's growth are called only when they are needed.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types
from numba.typed import Dict

from drlplan.geometry.angles import wrap_angle_nb
from drlplan.geometry.curve_path import advance_nb, to_local_nb
from drlplan.geometry.dubins import dubins_length_nb, dubins_solve_into_nb
from drlplan.geometry.reeds_shepp import rs_length_nb, rs_length_upper_nb, rs_solve_into_nb
from drlplan.planning.heuristics import obstacle_distance_nb
from drlplan.world.collision import disc_reach_nb, discs_clear_nb, pose_clearance_nb, sweep_allowance_nb
from drlplan.world.sweep import step_hits_nb

# Node fields (float64 columns of ``nodes[tree]``).
# NLEN: length driven from the root; NTRIED: 1 + the expansion count when last tried as a bridge partner (0: never)
NX, NY, NTH, NG, NH, NPARENT, NPRIM, NKEY, NLEN, NTRIED = range(10)
NODE_FIELDS = 10
# Per-tree counters.
T_NODES, T_HEAP, T_EXPANDED, T_SINCE_SHOT, T_BEST = range(5)
TREE_COUNTERS = 5
# Global counters.
G_EXPANSIONS, G_CANDIDATES, G_FIRST, G_SHOTS, G_BRIDGE_SHOTS = range(5)
GLOBAL_COUNTERS = 5
# Scalar parameters (``params`` array).
(P_REV, P_NONSTRAIGHT, P_CHANGE, P_CUSP, P_COSTPEN, P_CLEARSCALE, P_RATIO, P_MAXSHOT, P_TOL, P_YAWTOL,
 P_BRIDGE_R, P_FACTOR, P_MAXITER, P_STEP, P_TRIES, P_HOFF, P_PROBE, P_SHARE, P_D0START, P_GAP,
 P_RETRY) = range(21)
N_PARAMS = 21
# Candidate fields.
C_NODE0, C_NODE1, C_COST, C_NSEG, C_FOUND, C_LEN = range(6)
CANDIDATE_FIELDS = 6
# Return codes of run_search.
RUNNING, DONE, EXHAUSTED, ITERATION_LIMIT = range(4)
BUCKET_SLOTS = 8


@njit(cache=True)
def new_visited():
    """The two trees' empty cell-key -> node tables (made compiled: much cheaper than from Python)."""
    return (Dict.empty(key_type=types.int64, value_type=types.int64),
            Dict.empty(key_type=types.int64, value_type=types.int64))


@njit(cache=True, inline="always")
def _heap_push(keys, vals, tc, t, key, val):
    i = int(tc[t, T_HEAP])
    tc[t, T_HEAP] = i + 1
    while i > 0:
        parent = (i - 1) >> 1
        if keys[t, parent] <= key:
            break
        keys[t, i] = keys[t, parent]
        vals[t, i] = vals[t, parent]
        i = parent
    keys[t, i] = key
    vals[t, i] = val


@njit(cache=True, inline="always")
def _heap_pop(keys, vals, tc, t):
    top = vals[t, 0]
    n = int(tc[t, T_HEAP]) - 1
    tc[t, T_HEAP] = n
    if n > 0:
        key, val = keys[t, n], vals[t, n]
        i = 0
        while True:
            child = 2 * i + 1
            if child >= n:
                break
            if child + 1 < n and keys[t, child + 1] < keys[t, child]:
                child += 1
            if keys[t, child] >= key:
                break
            keys[t, i] = keys[t, child]
            vals[t, i] = vals[t, child]
            i = child
        keys[t, i] = key
        vals[t, i] = val
    return top


@njit(cache=True, inline="always")
def cell_key(x, y, th, ox, oy, cell, gw, gh, bins):
    """Search-cell index of a pose, or -1 outside the search grid."""
    ix = int(math.floor((x - ox) / cell))
    iy = int(math.floor((y - oy) / cell))
    if ix < 0 or iy < 0 or ix >= gw or iy >= gh:
        return -1
    it = int(math.floor((wrap_angle_nb(th) + math.pi) / (2.0 * math.pi) * bins)) % bins
    return (iy * gw + ix) * bins + it


@njit(cache=True, inline="always")
def curve_length(ax, ay, ath, bx, by, bth, radius, reverse):
    """Obstacle-free Reeds-Shepp (``reverse``) or Dubins length (m) from pose a to pose b."""
    x, y, phi = to_local_nb(ax, ay, ath, bx, by, bth, radius)
    return radius * (rs_length_nb(x, y, phi) if reverse else dubins_length_nb(x, y, phi))


@njit(cache=True, inline="always")
def heuristic(t, x, y, th, field, res2d, start, goal, radius, reverse, cell_ox, cell_oy, centre_offset,
              start_distance):
    """max(2D part, curve length of the rear axle) to tree t's target (the goal for tree 0, the start for 1).

    ``field`` is the 2D wavefront from the goal, taken at the footprint's centre. Tree 1 needs the distance
    from the start instead; by the triangle inequality ``D(start, n) >= D(start, goal) - D(n, goal)``, so one
    wavefront serves both trees (``start_distance`` is ``D(start, goal)``).
    """
    col, row = _centre_cell(x, y, th, res2d, cell_ox, cell_oy, centre_offset)
    d = obstacle_distance_nb(field[0], field[1], field[2], field[3], field[4], field[5], res2d, col, row)
    return _combine(t, d, x, y, th, start[0], start[1], start[2], goal[0], goal[1], goal[2], radius, reverse,
                    start_distance)


@njit(cache=True, inline="always")
def _centre_cell(x, y, th, res2d, cell_ox, cell_oy, centre_offset):
    return (int(math.floor((x + centre_offset * math.cos(th) - cell_ox) / res2d)),
            int(math.floor((y + centre_offset * math.sin(th) - cell_oy) / res2d)))


@njit(cache=True, inline="always")
def _combine(t, d, x, y, th, sx, sy, sth, gx, gy, gth, radius, reverse, start_distance):
    """:func:`heuristic` once the 2D distance ``d`` of the node's centre cell is known."""
    if t == 0:
        return _at_least_curve(d, x, y, th, gx, gy, gth, radius, reverse)
    if not math.isfinite(d):
        return d
    return _at_least_curve(start_distance - d, sx, sy, sth, x, y, th, radius, reverse)


@njit(cache=True)
def _grown_distance(field, res2d, col, row):
    """The wavefront's distance of a cell it has not settled yet (grown as far as needed; not inlined: the
    search's hot loop reads settled cells itself, see run_search)."""
    return obstacle_distance_nb(field[0], field[1], field[2], field[3], field[4], field[5], res2d, col, row)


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


@njit(cache=True, inline="always")
def _motion_cost(length, kappa, direction, prev_kappa, prev_dir, has_prev, pr):
    mult = 1.0
    if kappa != 0.0:
        mult = pr[P_NONSTRAIGHT]
        if has_prev and prev_kappa * kappa < 0.0:
            mult += pr[P_CHANGE]
    if direction < 0.0:
        mult *= pr[P_REV]
    cost = length * mult
    if has_prev and prev_dir != direction:
        cost += pr[P_CUSP]
    return cost


@njit(cache=True)
def new_shot_scratch():
    """The arrays :func:`shot` writes into: segment kinds int8[5], lengths float64[5], work float64[4, 5]."""
    return np.zeros(5, dtype=np.int8), np.zeros(5), np.zeros((4, 5))


@njit(cache=True)
def shot(ax, ay, ath, bx, by, bth, radius, reverse, pr, coll, cf, corners, dir_in, dir_out, max_cost, types,
         lengths, work):
    """Try the exact curve from pose a to pose b; its ``n`` segments are written into ``types`` and
    ``lengths`` (unit radius), ``work`` is scratch (see :func:`new_shot_scratch`: kernels trying many shots
    reuse the arrays rather than allocate).

    Returns ``(ok, cost, n)``; ``dir_in`` / ``dir_out`` are the directions driven into a and out of b (0:
    none), charged a cusp penalty when the curve changes gear against them. A curve costing ``max_cost`` or
    more is refused before its collision check.
    """
    x, y, phi = to_local_nb(ax, ay, ath, bx, by, bth, radius)
    if reverse:
        n = rs_solve_into_nb(x, y, phi, types, lengths)
    else:
        n = dubins_solve_into_nb(x, y, phi, types, lengths)
    total = 0.0
    for i in range(n):
        total += abs(lengths[i])
    if total * radius > pr[P_MAXSHOT]:
        return False, np.inf, n
    cost = 0.0
    prev_dir = dir_in
    prev_kappa = 0.0
    has_prev = dir_in != 0.0
    for i in range(n):
        if lengths[i] == 0.0:
            continue
        d = 1.0 if lengths[i] > 0.0 else -1.0
        kappa = types[i] / radius
        cost += _motion_cost(abs(lengths[i]) * radius, kappa, d, prev_kappa, prev_dir, has_prev, pr)
        prev_dir, prev_kappa, has_prev = d, kappa, True
    if dir_out != 0.0 and has_prev and dir_out != prev_dir:
        cost += pr[P_CUSP]
    if cost >= max_cost:
        return False, np.inf, n
    # Collision check in steps at most ``step`` metres long (segment i split into m_i equal parts), each
    # cleared by its probe's discs or else by the exact swept test, in bisection order over their sequence
    # (the middle first, then the quarters, ...): the ends are free tree nodes, and a shot that collides (most
    # do) mostly does so in between, which this order reaches soonest.
    # work rows: the pose where each segment starts (x, y, theta) and m_i.
    step = pr[P_STEP]
    dist, discs = coll[0], coll[2]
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
            if discs_clear_nb(qx, qy, qth, dist, discs, cf, sweep_allowance_nb(kappa, ds, reach)):
                continue
            qx, qy, qth = advance_nb(work[0, i], work[1, i], work[2, i], types[i],
                                     lengths[i] * ((j - 1) / work[3, i]), radius)
            if step_hits_nb(qx, qy, qth, kappa, ds, coll, cf, corners, reach):
                return False, np.inf, n
        span //= 2
    return True, cost, n


@njit(cache=True, inline="always")
def _add_candidate(cand, ctypes, clens, gc, n0, n1, cost, length, n, types, lengths):
    k = int(gc[G_CANDIDATES])
    for i in range(k):  # the same path found twice is not a new candidate
        if abs(cand[i, C_COST] - cost) <= 1e-9 * max(1.0, cost):
            return False
    if k >= cand.shape[0]:
        return False
    cand[k, C_NODE0], cand[k, C_NODE1], cand[k, C_COST], cand[k, C_NSEG] = n0, n1, cost, n
    cand[k, C_FOUND], cand[k, C_LEN] = gc[G_EXPANSIONS], length
    ctypes[k, :] = types
    clens[k, :] = lengths
    gc[G_CANDIDATES] = k + 1
    if k == 0:
        gc[G_FIRST] = gc[G_EXPANSIONS]
    return True


@njit(cache=True, inline="always")
def _shortest(cand, gc):
    best = np.inf
    for k in range(int(gc[G_CANDIDATES])):
        best = min(best, cand[k, C_LEN])
    return best


@njit(cache=True, inline="always")
def _bucket_index(x, y, ox, oy, size, bw, bh):
    bx = int(math.floor((x - ox) / size))
    by = int(math.floor((y - oy) / size))
    if bx < 0 or by < 0 or bx >= bw or by >= bh:
        return -1
    return by * bw + bx


@njit(cache=True, inline="always")
def _bucket_add(buckets, bcount, t, b, node):
    if b < 0:
        return
    k = bcount[t, b]
    buckets[t, b, k % BUCKET_SLOTS] = node
    bcount[t, b] = k + 1


@njit(cache=True, inline="always")
def _node_dir(nodes, t, i, prim_dir):
    p = int(nodes[t, i, NPRIM])
    return 0.0 if p < 0 else prim_dir[p]


@njit(cache=True, inline="always")
def _try_join(t, i, nodes, prim_dir, j, start_goal_root, radius, reverse, pr, coll, cf, corners, scratch,
              cand, ctypes, clens, gc, max_cost):
    """Bridge node i of tree t with node j of the other tree; record a candidate when it is free and the
    joined path costs less than ``max_cost``. ``scratch`` is :func:`new_shot_scratch`."""
    types, lengths, work = scratch
    n0, n1 = (i, j) if t == 0 else (j, i)
    g0, g1 = nodes[0, n0, NG], nodes[1, n1, NG]
    ok, cost, n = shot(nodes[0, n0, NX], nodes[0, n0, NY], nodes[0, n0, NTH], nodes[1, n1, NX], nodes[1, n1, NY],
                       nodes[1, n1, NTH], radius, reverse, pr, coll, cf, corners, _node_dir(nodes, 0, n0, prim_dir),
                       _node_dir(nodes, 1, n1, prim_dir), max_cost - g0 - g1, types, lengths, work)
    if start_goal_root:
        gc[G_SHOTS] += 1
    else:
        gc[G_BRIDGE_SHOTS] += 1
    if ok:
        bridge = 0.0
        for k in range(n):
            bridge += abs(lengths[k]) * radius
        _add_candidate(cand, ctypes, clens, gc, n0, n1, g0 + g1 + cost,
                       nodes[0, n0, NLEN] + nodes[1, n1, NLEN] + bridge, n, types, lengths)
    return ok


@njit(cache=True, inline="always")
def _partners_near(buckets, bcount, nodes, o, x, y, ox, oy, bsize, bw, bh, reach):
    """Whether tree o has a node (other than its root) within ``reach`` of (x, y) in the 3 x 3 buckets around
    it: most expansions of a big tree have none of a small one nearby, and then :func:`_bridge` (with its many
    arrays, each an atomic reference count) is not entered at all."""
    bx = int(math.floor((x - ox) / bsize))
    by = int(math.floor((y - oy) / bsize))
    for yy in range(max(by - 1, 0), min(by + 2, bh)):
        for xx in range(max(bx - 1, 0), min(bx + 2, bw)):
            b = yy * bw + xx
            for k in range(min(bcount[o, b], BUCKET_SLOTS)):
                j = buckets[o, b, k]
                if j != 0 and math.hypot(nodes[o, j, NX] - x, nodes[o, j, NY] - y) <= reach:
                    return True
    return False


@njit(cache=True, inline="always")
def _bridge(t, i, nodes, buckets, bcount, prim_dir, grid, radius, reverse, pr, coll, cf, corners, scratch, cand,
            ctypes, clens, gc, best_j, best_d):
    """Try bridges from node i of tree t to the other tree's most promising recent nodes nearby."""
    ox, oy, _, _, _, _, bsize, bw, bh = grid
    x, y, th, g = nodes[t, i, NX], nodes[t, i, NY], nodes[t, i, NTH], nodes[t, i, NG]
    best_cost = np.inf
    for k in range(int(gc[G_CANDIDATES])):
        best_cost = min(best_cost, cand[k, C_COST])
    o = 1 - t
    bx = int(math.floor((x - ox) / bsize))
    by = int(math.floor((y - oy) / bsize))
    tries = int(pr[P_TRIES])
    for k in range(tries):  # scratch: the nearest partners so far, nearest first
        best_j[k] = -1
        best_d[k] = np.inf
    for yy in range(max(by - 1, 0), min(by + 2, bh)):
        for xx in range(max(bx - 1, 0), min(bx + 2, bw)):
            b = yy * bw + xx
            for s in range(min(bcount[o, b], BUCKET_SLOTS)):
                j = buckets[o, b, s]
                if j == 0:
                    continue  # the root is the analytic expansion's business
                # A partner tried a moment ago (most likely from this node's parent) is left to rest.
                tried = nodes[o, j, NTRIED]
                if tried > 0.0 and gc[G_EXPANSIONS] - tried < pr[P_RETRY]:
                    continue
                # A partner is close when the gap plus the heading mismatch (a misaligned bridge
                # needs turns or cusps) is within the bridge radius; partners are ranked by that
                # plus their cost to their root, a cheap estimate of the joined path's cost.
                d = math.hypot(nodes[o, j, NX] - x, nodes[o, j, NY] - y) \
                    + radius * abs(wrap_angle_nb(nodes[o, j, NTH] - th))
                if d > pr[P_BRIDGE_R]:
                    continue
                d += nodes[o, j, NG]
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
        nodes[o, best_j[k], NTRIED] = gc[G_EXPANSIONS] + 1.0
        _try_join(t, i, nodes, prim_dir, best_j[k], False, radius, reverse, pr, coll, cf, corners, scratch, cand,
                  ctypes, clens, gc, best_cost)


@njit(cache=True)
def run_search(nodes, closed, hkeys, hvals, tc, gc, visited0, visited1, buckets, bcount, field, res2d, coll, cf,
               prim_curv, prim_dir, prim_offs, prim_probes, prim_len, grid, start, goal, radius, reverse, two_way,
               pr, cand, ctypes, clens, chunk):
    """Expand up to ``chunk`` nodes; see the module docstring. Returns RUNNING, DONE, EXHAUSTED or
    ITERATION_LIMIT."""
    ox, oy, cell, gw, gh, bins, bsize, bw, bh = grid
    corners = np.empty((4, 2))
    scratch = new_shot_scratch()
    dist, discs = coll[0], coll[2]
    h_dist, h_settled = field[1], field[2]
    h_rows, h_cols = field[0].shape
    sx, sy, sth, gx, gy, gth = start[0], start[1], start[2], goal[0], goal[1], goal[2]
    best_j = np.empty(BUCKET_SLOTS, dtype=np.int64)
    best_d = np.empty(BUCKET_SLOTS)
    n_prims = prim_curv.shape[0]
    step_len = prim_len / prim_offs.shape[1]
    reach = disc_reach_nb(discs)
    max_iter = pr[P_MAXITER]
    for _ in range(chunk):
        limit = max_iter
        if gc[G_CANDIDATES] > 0:
            limit = min(max_iter, math.ceil(pr[P_FACTOR] * max(gc[G_FIRST], 1.0)))
            if gc[G_CANDIDATES] >= cand.shape[0] or gc[G_EXPANSIONS] >= limit \
                    or _shortest(cand, gc) <= (1.0 + pr[P_GAP]) * nodes[0, 0, NH]:
                return DONE
        elif gc[G_EXPANSIONS] >= max_iter:
            return ITERATION_LIMIT
        # Pick the tree: after the probe, the goal tree gets its share of the expansions.
        t = 0
        if two_way and tc[0, T_EXPANDED] >= pr[P_PROBE]:
            if tc[1, T_EXPANDED] < pr[P_SHARE] * (gc[G_EXPANSIONS] - pr[P_PROBE] + 1):
                t = 1
            if tc[t, T_HEAP] == 0:
                t = 1 - t
        if tc[t, T_HEAP] == 0:
            return DONE if gc[G_CANDIDATES] > 0 else EXHAUSTED
        i = _heap_pop(hkeys, hvals, tc, t)
        if closed[t, i]:
            continue
        visited = visited0 if t == 0 else visited1
        key = int(nodes[t, i, NKEY])
        if visited[key] != i:  # superseded by a cheaper node in the same cell
            continue
        closed[t, i] = True
        gc[G_EXPANSIONS] += 1
        tc[t, T_EXPANDED] += 1
        # (scalar reads: a view of the node row would cost an atomic reference count on every expansion)
        x, y, th, g = nodes[t, i, NX], nodes[t, i, NY], nodes[t, i, NTH], nodes[t, i, NG]
        h_cells = nodes[t, i, NH] / cell
        # Analytic expansion: a shot at the other tree's root, more often near it.
        tc[t, T_SINCE_SHOT] += 1
        if tc[t, T_SINCE_SHOT] >= max(1.0, math.floor(h_cells / max(pr[P_RATIO], 1e-9))):
            tc[t, T_SINCE_SHOT] = 0
            _try_join(t, i, nodes, prim_dir, 0, True, radius, reverse, pr, coll, cf, corners, scratch, cand,
                      ctypes, clens, gc, np.inf)
        if two_way and _partners_near(buckets, bcount, nodes, 1 - t, x, y, ox, oy, bsize, bw, bh, pr[P_BRIDGE_R]):
            _bridge(t, i, nodes, buckets, bcount, prim_dir, grid, radius, reverse, pr, coll, cf, corners, scratch,
                    cand, ctypes, clens, gc, best_j, best_d)
        # Successors.
        p_in = int(nodes[t, i, NPRIM])
        len_in = nodes[t, i, NLEN]
        has_prev = p_in >= 0
        prev_kappa = prim_curv[p_in] if has_prev else 0.0
        prev_dir = prim_dir[p_in] if has_prev else 0.0
        c, s = math.cos(th), math.sin(th)
        sign = 1.0 if t == 0 else -1.0
        last = prim_offs.shape[1] - 1
        for p in range(n_prims):
            # Tree 1 drives the primitive backward in time: (dx, dy, dtheta) -> (-dx, dy, -dtheta).
            dxe, dye, dthe = sign * prim_offs[p, last, 0], prim_offs[p, last, 1], sign * prim_offs[p, last, 2]
            nx = x + c * dxe - s * dye
            ny = y + s * dxe + c * dye
            nth = wrap_angle_nb(th + dthe)
            nkey = cell_key(nx, ny, nth, ox, oy, cell, gw, gh, bins)
            if nkey < 0 or nkey == key:
                continue
            step_cost = _motion_cost(prim_len, prim_curv[p], prim_dir[p], prev_kappa, prev_dir, has_prev, pr)
            if pr[P_COSTPEN] > 0.0:
                clear = pose_clearance_nb(nx, ny, nth, coll, cf)
                step_cost *= 1.0 + pr[P_COSTPEN] * max(0.0, 1.0 - clear / pr[P_CLEARSCALE])
            ng = g + step_cost
            if nkey in visited:
                old = visited[nkey]
                if closed[t, old] or nodes[t, old, NG] <= ng:
                    continue
            # The primitive's steps, each cleared by its probe's discs or else by the exact swept test.
            hit = False
            ds = sign * prim_dir[p] * step_len
            extra = sweep_allowance_nb(prim_curv[p], ds, reach)
            for q in range(last + 1):
                qx, qy, qth = sign * prim_probes[p, q, 0], prim_probes[p, q, 1], sign * prim_probes[p, q, 2]
                if discs_clear_nb(x + c * qx - s * qy, y + s * qx + c * qy, th + qth, dist, discs, cf, extra):
                    continue
                px, py, pth = x, y, th
                if q > 0:
                    qx, qy, qth = sign * prim_offs[p, q - 1, 0], prim_offs[p, q - 1, 1], sign * prim_offs[p, q - 1, 2]
                    px, py, pth = x + c * qx - s * qy, y + s * qx + c * qy, th + qth
                if step_hits_nb(px, py, pth, prim_curv[p], ds, coll, cf, corners, reach):
                    hit = True
                    break
            if hit:
                continue
            # The heuristic, reading the wavefront's settled cells directly (each array handed to a helper in
            # this loop costs an atomic reference count) and growing it only when needed.
            col, row = _centre_cell(nx, ny, nth, res2d, ox, oy, pr[P_HOFF])
            if 0 <= row < h_rows and 0 <= col < h_cols and h_settled[row * h_cols + col]:
                d2 = h_dist[row * h_cols + col]
            else:
                d2 = _grown_distance(field, res2d, col, row)
            h = _combine(t, d2, nx, ny, nth, sx, sy, sth, gx, gy, gth, radius, reverse, pr[P_D0START])
            if not math.isfinite(h):
                continue
            k = int(tc[t, T_NODES])
            nodes[t, k, NX], nodes[t, k, NY], nodes[t, k, NTH] = nx, ny, nth
            nodes[t, k, NG], nodes[t, k, NH], nodes[t, k, NPARENT] = ng, h, i
            nodes[t, k, NPRIM], nodes[t, k, NKEY], nodes[t, k, NLEN] = p, nkey, len_in + prim_len
            nodes[t, k, NTRIED] = 0.0
            closed[t, k] = False
            tc[t, T_NODES] = k + 1
            visited[nkey] = k
            _heap_push(hkeys, hvals, tc, t, ng + h, k)
            _bucket_add(buckets, bcount, t, _bucket_index(nx, ny, ox, oy, bsize, bw, bh), k)
            if t == 0 and h < nodes[0, int(tc[0, T_BEST]), NH]:
                tc[0, T_BEST] = k
            if t == 0 and pr[P_TOL] > 0.0 and math.hypot(nx - goal[0], ny - goal[1]) <= pr[P_TOL] \
                    and abs(wrap_angle_nb(nth - goal[2])) <= pr[P_YAWTOL]:
                _add_candidate(cand, ctypes, clens, gc, k, 0, ng, nodes[0, k, NLEN], 0, np.zeros(5, dtype=np.int8),
                               np.zeros(5))
    return RUNNING
