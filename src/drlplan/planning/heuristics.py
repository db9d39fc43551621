"""Heuristics of the Hybrid A* search.

``h(n) = max(h_2d(n), h_curve(n))``: the obstacle-aware 2D distance, a Dijkstra wavefront over the grid's
free cells (8-connected, no corner cutting) grown from the goal, and the obstacle-free Reeds-Shepp (or
Dubins) length to the goal. The wavefront is *lazy*, as in Nav2: it only grows until the cell asked about
is settled, and it keeps its state, so the same table serves later queries and later plans to that goal.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

SQRT2 = math.sqrt(2.0)


class ObstacleHeuristic:
    """Resumable Dijkstra distances (metres) from one goal cell over a grid's free cells."""

    def __init__(self, blocked: np.ndarray, resolution: float, goal_cell: tuple[int, int]):
        h, w = blocked.shape
        self.blocked = np.ascontiguousarray(blocked, dtype=np.bool_)
        self.resolution = float(resolution)
        self.goal_cell = goal_cell
        self.dist = np.full(h * w, np.inf)
        self.settled = np.zeros(h * w, dtype=np.bool_)
        self.heap = np.empty(h * w, dtype=np.int64)
        self.pos = np.full(h * w, -1, dtype=np.int64)
        self.size = np.zeros(1, dtype=np.int64)
        col, row = goal_cell
        if 0 <= row < h and 0 <= col < w and not self.blocked[row, col]:
            g = row * w + col
            self.dist[g] = 0.0
            _heap_push(self.heap, self.pos, self.size, self.dist, g)

    @property
    def state(self) -> tuple:
        """The arrays the numba search kernels take, in order."""
        return (self.blocked, self.dist, self.settled, self.heap, self.pos, self.size)

    def distance(self, col: int, row: int) -> float:
        """Shortest 2D distance (m) from the goal to cell (col, row); inf if unreachable or blocked."""
        return float(obstacle_distance_nb(*self.state, self.resolution, int(col), int(row)))

    def complete(self) -> np.ndarray:
        """Grow the wavefront over the whole grid and return the ``(h, w)`` distance table."""
        _run_until(*self.state, self.resolution, -1)
        return self.dist.reshape(self.blocked.shape).copy()


@njit(cache=True)
def _sift_up(heap, pos, dist, i):
    item = heap[i]
    key = dist[item]
    while i > 0:
        parent = (i - 1) >> 1
        other = heap[parent]
        if dist[other] <= key:
            break
        heap[i] = other
        pos[other] = i
        i = parent
    heap[i] = item
    pos[item] = i


@njit(cache=True)
def _sift_down(heap, pos, dist, n, i):
    item = heap[i]
    key = dist[item]
    while True:
        child = 2 * i + 1
        if child >= n:
            break
        if child + 1 < n and dist[heap[child + 1]] < dist[heap[child]]:
            child += 1
        if dist[heap[child]] >= key:
            break
        heap[i] = heap[child]
        pos[heap[i]] = i
        i = child
    heap[i] = item
    pos[item] = i


@njit(cache=True)
def _heap_push(heap, pos, size, dist, item):
    if pos[item] >= 0:  # already queued: its key decreased
        _sift_up(heap, pos, dist, pos[item])
        return
    n = size[0]
    heap[n] = item
    pos[item] = n
    size[0] = n + 1
    _sift_up(heap, pos, dist, n)


@njit(cache=True)
def _heap_pop(heap, pos, size, dist):
    top = heap[0]
    n = size[0] - 1
    size[0] = n
    pos[top] = -2  # popped: settled for good
    if n > 0:
        heap[0] = heap[n]
        pos[heap[0]] = 0
        _sift_down(heap, pos, dist, n, 0)
    return top


@njit(cache=True)
def _run_until(blocked, dist, settled, heap, pos, size, res, target):
    """Settle cells in order of distance until ``target`` is settled (or the queue empties; -1: all)."""
    h, w = blocked.shape
    diag = res * SQRT2
    while size[0] > 0:
        if target >= 0 and settled[target]:
            return
        cur = _heap_pop(heap, pos, size, dist)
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
                    _heap_push(heap, pos, size, dist, nxt)


@njit(cache=True, inline="always")
def obstacle_distance_nb(blocked, dist, settled, heap, pos, size, res, col, row):
    """Lazy lookup of the 2D distance of cell (col, row), growing the wavefront as far as needed."""
    h, w = blocked.shape
    if row < 0 or row >= h or col < 0 or col >= w or blocked[row, col]:
        return np.inf
    cell = row * w + col
    if not settled[cell]:
        _run_until(blocked, dist, settled, heap, pos, size, res, cell)
    return dist[cell]
