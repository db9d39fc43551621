"""Exact intersection tests between rectangles and polygons (compiled kernels).

Closed sets: shapes that only touch count as intersecting, which keeps every test on the safe side.
Polygons are simple (possibly non-convex) and given as ``(n, 2)`` vertex arrays in either orientation.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _orient(ax, ay, bx, by, cx, cy):
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@njit(cache=True)
def _on_segment(ax, ay, bx, by, px, py):
    return min(ax, bx) <= px <= max(ax, bx) and min(ay, by) <= py <= max(ay, by)


@njit(cache=True)
def segments_intersect(ax, ay, bx, by, cx, cy, dx, dy) -> bool:
    """True if the closed segments AB and CD share a point."""
    d1 = _orient(cx, cy, dx, dy, ax, ay)
    d2 = _orient(cx, cy, dx, dy, bx, by)
    d3 = _orient(ax, ay, bx, by, cx, cy)
    d4 = _orient(ax, ay, bx, by, dx, dy)
    if ((d1 > 0 and d2 < 0) or (d1 < 0 and d2 > 0)) and ((d3 > 0 and d4 < 0) or (d3 < 0 and d4 > 0)):
        return True
    if d1 == 0 and _on_segment(cx, cy, dx, dy, ax, ay):
        return True
    if d2 == 0 and _on_segment(cx, cy, dx, dy, bx, by):
        return True
    if d3 == 0 and _on_segment(ax, ay, bx, by, cx, cy):
        return True
    if d4 == 0 and _on_segment(ax, ay, bx, by, dx, dy):
        return True
    return False


@njit(cache=True, inline="always")
def _point_in_rows(px, py, verts, start, end) -> bool:
    """Even-odd test of a point against the simple polygon ``verts[start:end]`` (boundary points may go
    either way)."""
    inside = False
    j = end - 1
    for i in range(start, end):
        xi, yi = verts[i, 0], verts[i, 1]
        xj, yj = verts[j, 0], verts[j, 1]
        if (yi > py) != (yj > py):
            xcross = xi + (py - yi) * (xj - xi) / (yj - yi)
            if px < xcross:
                inside = not inside
        j = i
    return inside


@njit(cache=True, inline="always")
def polygons_intersect(a, b) -> bool:
    """True if two simple polygons (closed sets) intersect: crossing edges or one inside the other."""
    return polygon_rows_intersect(a, b, 0, b.shape[0])


@njit(cache=True, inline="always")
def polygon_rows_intersect(a, verts, start, end) -> bool:
    """:func:`polygons_intersect` of ``a`` and the polygon ``verts[start:end]``, read in place (in compiled
    loops a slice is a new array view, which costs an atomic reference count)."""
    na, nb = a.shape[0], end - start
    for i in range(na):
        i2 = (i + 1) % na
        for j in range(nb):
            j1, j2 = start + j, start + (j + 1) % nb
            if segments_intersect(a[i, 0], a[i, 1], a[i2, 0], a[i2, 1],
                                  verts[j1, 0], verts[j1, 1], verts[j2, 0], verts[j2, 1]):
                return True
    return _point_in_rows(a[0, 0], a[0, 1], verts, start, end) or \
        _point_in_rows(verts[start, 0], verts[start, 1], a, 0, na)


@njit(cache=True, inline="always")
def rectangle_corners(x, y, theta, front, rear, half_width, out):
    """Write the 4 corners of a rectangle spanning ``[-rear, front] x [-half_width, half_width]`` in the
    frame of pose (x, y, theta) into ``out`` (4, 2), counter-clockwise."""
    c, s = np.cos(theta), np.sin(theta)
    lx = (front, -rear, -rear, front)
    ly = (half_width, half_width, -half_width, -half_width)
    for k in range(4):
        out[k, 0] = x + c * lx[k] - s * ly[k]
        out[k, 1] = y + s * lx[k] + c * ly[k]


def pack_polygons(polygons: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Concatenate polygons into one ``(V, 2)`` vertex array and an ``(m + 1,)`` offsets array for kernels."""
    offsets = np.zeros(len(polygons) + 1, dtype=np.int64)
    offsets[1:] = np.cumsum([len(p) for p in polygons])
    verts = (np.concatenate(polygons).astype(np.float64) if polygons else np.zeros((0, 2)))
    return np.ascontiguousarray(verts), offsets
