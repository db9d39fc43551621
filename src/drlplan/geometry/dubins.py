"""Dubins shortest paths for a car that only drives forwards with a minimum turning radius.

The six words LSL, RSR, RSL, LSR, RLR and LRL are solved in closed form (Shkel & Lumelsky 2001) in the frame
where the goal lies on the x axis at distance ``d``; ``alpha`` and ``beta`` are the start and goal headings
there. Conventions follow OMPL's (non-symmetric) ``DubinsStateSpace`` so lengths agree: arcs are wrapped to
[0, 2pi), an arc within ``_EPS / 2`` below 2pi or ``_ZERO`` below 0 counts as 0, and poses closer than
``_EPS`` (unit radius) in position and heading give a straight segment of length ``d``.

Numba kernels work in unit-radius coordinates of the goal in the start frame: ``x, y`` divided by the radius,
``phi`` the heading change.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from drlplan.errors import InputError
from drlplan.geometry.curve_path import (
    SEG_L,
    SEG_R,
    SEG_S,
    CurvePath,
    check_pose,
    check_pose_batch,
    check_radius,
    to_local_nb,
)

_EPS = 1e-6
_ZERO = -1e-7
_PI = math.pi
_TWO_PI = 2.0 * math.pi
_FAIL = (False, 0.0, 0.0, 0.0)

# Words in the order they are tried (on equal lengths the first is kept), as segment kinds.
_WORDS = np.array(
    [
        [SEG_L, SEG_S, SEG_L],
        [SEG_R, SEG_S, SEG_R],
        [SEG_R, SEG_S, SEG_L],
        [SEG_L, SEG_S, SEG_R],
        [SEG_R, SEG_L, SEG_R],
        [SEG_L, SEG_R, SEG_L],
    ],
    dtype=np.int8,
)


@njit(cache=True)
def _mod2pi(a: float) -> float:
    """Wrap to [0, 2pi), snapping values just below 0 or 2pi to 0."""
    if _ZERO < a < 0.0:
        return 0.0
    m = a - _TWO_PI * math.floor(a / _TWO_PI)
    return 0.0 if _TWO_PI - m < 0.5 * _EPS else m


@njit(cache=True)
def _word(w: int, d: float, alpha: float, beta: float, sa: float, ca: float, sb: float, cb: float,
          bound: float):
    """Word ``w`` of ``_WORDS`` for (d, alpha, beta): (ok, t, p, q), all three lengths >= 0.

    Gives up (ok False) once the middle segment alone reaches ``bound``, the best length so far.
    """
    cab = ca * cb + sa * sb  # cos(alpha - beta)
    if w == 0:  # LSL
        p2 = 2.0 + d * d - 2.0 * (cab - d * (sa - sb))
        if p2 < _ZERO:
            return _FAIL
        p = math.sqrt(max(p2, 0.0))
        if p >= bound:
            return _FAIL
        theta = math.atan2(cb - ca, d + sa - sb)
        return True, _mod2pi(theta - alpha), p, _mod2pi(beta - theta)
    if w == 1:  # RSR
        p2 = 2.0 + d * d - 2.0 * (cab - d * (sb - sa))
        if p2 < _ZERO:
            return _FAIL
        p = math.sqrt(max(p2, 0.0))
        if p >= bound:
            return _FAIL
        theta = math.atan2(ca - cb, d - sa + sb)
        return True, _mod2pi(alpha - theta), p, _mod2pi(theta - beta)
    if w == 2:  # RSL
        p2 = d * d - 2.0 + 2.0 * (cab - d * (sa + sb))
        if p2 < _ZERO:
            return _FAIL
        p = math.sqrt(max(p2, 0.0))
        if p >= bound:
            return _FAIL
        theta = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        return True, _mod2pi(alpha - theta), p, _mod2pi(beta - theta)
    if w == 3:  # LSR
        p2 = d * d - 2.0 + 2.0 * (cab + d * (sa + sb))
        if p2 < _ZERO:
            return _FAIL
        p = math.sqrt(max(p2, 0.0))
        if p >= bound:
            return _FAIL
        theta = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        return True, _mod2pi(theta - alpha), p, _mod2pi(theta - beta)
    if _PI >= bound:  # the middle arc of RLR and LRL is longer than pi
        return _FAIL
    if w == 4:  # RLR: the middle arc is the long way round the circle tangent to both
        c = 0.125 * (6.0 - d * d + 2.0 * (cab + d * (sa - sb)))
        if abs(c) >= 1.0:
            return _FAIL
        p = _TWO_PI - math.acos(c)
        theta = math.atan2(ca - cb, d - sa + sb)
        t = _mod2pi(alpha - theta + 0.5 * p)
        return True, t, p, _mod2pi(alpha - beta - t + p)
    # LRL
    c = 0.125 * (6.0 - d * d + 2.0 * (cab - d * (sa - sb)))
    if abs(c) >= 1.0:
        return _FAIL
    p = _TWO_PI - math.acos(c)
    theta = math.atan2(cb - ca, d + sa - sb)
    t = _mod2pi(theta - alpha + 0.5 * p)
    return True, t, p, _mod2pi(beta - alpha - t + p)


@njit(cache=True)
def _best(x: float, y: float, phi: float):
    """Shortest word for goal (x, y, phi), unit radius, start frame: (length, word, t, p, q)."""
    d = math.sqrt(x * x + y * y)
    th = math.atan2(y, x)
    alpha = _mod2pi(-th)
    beta = _mod2pi(phi - th)
    if d < _EPS and abs(alpha - beta) < _EPS:
        return d, 0, 0.0, d, 0.0
    sa, ca, sb, cb = math.sin(alpha), math.cos(alpha), math.sin(beta), math.cos(beta)
    best, best_w, bt, bp, bq = np.inf, -1, 0.0, 0.0, 0.0
    for w in range(6):
        ok, t, p, q = _word(w, d, alpha, beta, sa, ca, sb, cb, best)
        if ok:
            total = t + p + q
            if total < best:
                best, best_w, bt, bp, bq = total, w, t, p, q
    return best, best_w, bt, bp, bq


@njit(cache=True)
def dubins_length_nb(x: float, y: float, phi: float) -> float:
    """Length of the shortest Dubins path to goal (x, y, phi), unit radius, start frame."""
    return _best(x, y, phi)[0]


@njit(cache=True)
def dubins_solve_nb(x: float, y: float, phi: float):
    """Shortest Dubins path to goal (x, y, phi), unit radius, start frame.

    Returns ``(n, types, lengths)`` with n = 3: segment kinds (int8[3], ``SEG_L/S/R``) and unit-radius lengths
    (float64[3], all >= 0).
    """
    types = np.zeros(3, dtype=np.int8)
    lengths = np.zeros(3)
    return dubins_solve_into_nb(x, y, phi, types, lengths), types, lengths


@njit(cache=True)
def dubins_solve_into_nb(x: float, y: float, phi: float, types: np.ndarray, lengths: np.ndarray) -> int:
    """:func:`dubins_solve_nb` writing into ``types`` and ``lengths`` (at least 3 long; entries past the
    third are set to 0); returns n = 3."""
    _, w, t, p, q = _best(x, y, phi)
    for i in range(types.shape[0]):
        types[i] = _WORDS[w, i] if i < 3 else 0
        lengths[i] = 0.0
    lengths[0], lengths[1], lengths[2] = t, p, q
    return 3


@njit(cache=True, parallel=True)
def _lengths_kernel(starts, goals, radius):
    out = np.empty(starts.shape[0])
    for i in prange(starts.shape[0]):
        x, y, phi = to_local_nb(starts[i, 0], starts[i, 1], starts[i, 2], goals[i, 0], goals[i, 1], goals[i, 2],
                                radius)
        out[i] = radius * dubins_length_nb(x, y, phi)
    return out


def dubins_path(start, goal, radius: float) -> CurvePath:
    """Shortest forward-only (Dubins) path from ``start`` to ``goal`` (x, y, theta) with turning ``radius``."""
    s, g, r = check_pose("start", start), check_pose("goal", goal), check_radius(radius)
    n, types, lengths = dubins_solve_nb(*to_local_nb(*s, *g, r))
    return CurvePath.from_arrays(s, r, types, lengths, n)


def dubins_length(start, goal, radius: float) -> float:
    """Length in metres of the shortest Dubins path from ``start`` to ``goal`` with turning ``radius``."""
    s, g, r = check_pose("start", start), check_pose("goal", goal), check_radius(radius)
    return float(r * dubins_length_nb(*to_local_nb(*s, *g, r)))


def dubins_lengths(starts, goals, radius: float) -> np.ndarray:
    """Shortest Dubins lengths (metres) for each pair of rows of ``starts`` and ``goals`` ((N, 3) arrays)."""
    s, g, r = check_pose_batch("starts", starts), check_pose_batch("goals", goals), check_radius(radius)
    if s.shape != g.shape:
        raise InputError(f"goals must have the same shape as starts {s.shape}, got {g.shape}")
    return _lengths_kernel(s, g, r)
