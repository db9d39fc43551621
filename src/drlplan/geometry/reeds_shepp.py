"""Reeds-Shepp shortest paths for a car that drives forwards and backwards with a minimum turning radius.

The solver follows Reeds & Shepp (1990), section 8: eight base formulas (8.1, 8.2, 8.3/8.4, 8.7, 8.8, 8.9,
8.10, 8.11) give the words L+S+L+, L+S+R+, L+R-L (last arc either way), L+R+L-R-, L+R-L-R+, L+R-S-L-, L+R-S-R-
and L+R-S-L-R+; the time-flip (drive it backwards), reflect (swap left and right) and backwards (reverse the
word) symmetries turn them into all 48 words. Conventions and rounding follow OMPL's ``ReedsSheppStateSpace``
operation for operation, so lengths agree to the last bits: candidate angles are wrapped to [-pi, pi] and sign
conditions allow ``_ZERO`` (10 eps) of slack.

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

_ZERO = 10.0 * np.finfo(np.float64).eps
# Lengths below this (unit radius) are rounding noise; they are returned as 0 so they add no spurious cusps.
_NOISE = 1e-12
_PI = math.pi
_TWO_PI = 2.0 * math.pi
_HALF_PI = 0.5 * math.pi

# Families as (base word, backwards), numbered as _best reports them.
_FAMILIES = np.array(
    [[0, 0], [1, 0], [2, 0], [2, 1], [3, 0], [4, 0], [5, 0], [6, 0], [5, 1], [6, 1], [7, 0]], dtype=np.int64
)
# Segment kinds of the eight base words (8.1, 8.2, 8.3, 8.7, 8.8, 8.9, 8.10, 8.11), padded to five.
_WORDS = np.array(
    [
        [SEG_L, SEG_S, SEG_L, 0, 0],
        [SEG_L, SEG_S, SEG_R, 0, 0],
        [SEG_L, SEG_R, SEG_L, 0, 0],
        [SEG_L, SEG_R, SEG_L, SEG_R, 0],
        [SEG_L, SEG_R, SEG_L, SEG_R, 0],
        [SEG_L, SEG_R, SEG_S, SEG_L, 0],
        [SEG_L, SEG_R, SEG_S, SEG_R, 0],
        [SEG_L, SEG_R, SEG_S, SEG_L, SEG_R],
    ],
    dtype=np.int8,
)
_WORD_SIZES = np.array([3, 3, 3, 4, 4, 4, 4, 5], dtype=np.int64)


@njit(cache=True)
def _wrap(a: float) -> float:
    """Wrap to the closed interval [-pi, pi] as the paper's formulas (and OMPL) do; +pi stays +pi."""
    v = a if -_TWO_PI < a < _TWO_PI else np.fmod(a, _TWO_PI)  # fmod is the identity there, and slow
    if v < -_PI:
        v += _TWO_PI
    elif v > _PI:
        v -= _TWO_PI
    return v


@njit(cache=True)
def _tau_omega(u: float, v: float, xi: float, eta: float, phi: float):
    """Angles tau and omega of Reeds & Shepp's formulas 8.7 and 8.8."""
    delta = _wrap(u - v)
    a = math.sin(u) - math.sin(delta)
    b = math.cos(u) - math.cos(delta) - 1.0
    t1 = math.atan2(eta * a - xi * b, xi * a + eta * b)
    t2 = 2.0 * (math.cos(delta) - math.cos(v) - math.cos(u)) + 3.0
    tau = _wrap(t1 + _PI) if t2 < 0.0 else _wrap(t1)
    return tau, _wrap(tau - u + v - phi)


_FAIL = (False, 0.0, 0.0, 0.0, 0.0)

# Each base formula maps a goal (x, y, phi) with s, c = sin(phi), cos(phi) to (ok, t, u, v, total unit length).
# It gives up (ok False) as soon as a lower bound on the total reaches ``bound``, the best length so far. Where
# a ``turn`` argument is taken it is |wrap(phi)| or |wrap(phi - pi/2)|: the arcs' signed turns add up to the
# heading change, so it bounds the two free arcs t and v from below.


@njit(cache=True)
def _lpsplp(x, y, phi, s, c, turn, bound):
    """8.1: L+ S+ L+."""
    xi, eta = x - s, y - 1.0 + c
    u = math.sqrt(xi * xi + eta * eta)
    if u + turn >= bound:
        return _FAIL
    t = math.atan2(eta, xi)
    v = _wrap(phi - t)
    return t >= -_ZERO and v >= -_ZERO, t, u, v, abs(t) + u + abs(v)


@njit(cache=True)
def _lpsprp(x, y, phi, s, c, turn, bound):
    """8.2: L+ S+ R+."""
    xi, eta = x + s, y - 1.0 - c
    rho = math.sqrt(xi * xi + eta * eta)
    rho2 = rho * rho  # squaring the root (not xi^2 + eta^2) rounds as OMPL does; t hangs on it for tiny u
    if rho2 < 4.0:
        return _FAIL
    u = math.sqrt(rho2 - 4.0)
    if u + turn >= bound:
        return _FAIL
    t = _wrap(math.atan2(eta, xi) + math.atan2(2.0, u))
    v = _wrap(t - phi)
    return t >= -_ZERO and v >= -_ZERO, t, u, v, abs(t) + u + abs(v)


@njit(cache=True)
def _lprml(x, y, phi, s, c, bound):
    """8.3 / 8.4: L+ R- L, the last arc of either sign."""
    xi, eta = x - s, y - 1.0 + c
    rho = math.sqrt(xi * xi + eta * eta)
    if rho > 4.0 or 0.5 * rho >= bound:  # |u| = 2 asin(rho / 4) >= rho / 2
        return _FAIL
    u = -2.0 * math.asin(0.25 * rho)
    t = _wrap(math.atan2(eta, xi) + 0.5 * u + _PI)
    v = _wrap(phi - t + u)
    return t >= -_ZERO and u <= _ZERO, t, u, v, abs(t) + abs(u) + abs(v)


@njit(cache=True)
def _lprupulumrm(x, y, phi, s, c, bound):
    """8.7: L+ R+ L- R-, middle arcs u and -u."""
    xi, eta = x + s, y - 1.0 - c
    rho = 0.25 * (2.0 + math.sqrt(xi * xi + eta * eta))
    if rho > 1.0:
        return _FAIL
    u = math.acos(rho)
    if 2.0 * u >= bound:
        return _FAIL
    t, v = _tau_omega(u, -u, xi, eta, phi)
    return t >= -_ZERO and v <= _ZERO, t, u, v, abs(t) + 2.0 * abs(u) + abs(v)


@njit(cache=True)
def _lprumlumrp(x, y, phi, s, c, bound):
    """8.8: L+ R- L- R+, middle arcs u and u (u <= 0)."""
    xi, eta = x + s, y - 1.0 - c
    rho = (20.0 - xi * xi - eta * eta) / 16.0
    if rho < 0.0 or rho > 1.0:
        return _FAIL
    u = -math.acos(rho)
    if u < -_HALF_PI or -2.0 * u >= bound:
        return _FAIL
    t, v = _tau_omega(u, u, xi, eta, phi)
    return t >= -_ZERO and v >= -_ZERO, t, u, v, abs(t) + 2.0 * abs(u) + abs(v)


@njit(cache=True)
def _lprmsmlm(x, y, phi, s, c, turn, bound):
    """8.9: L+ R-(pi/2) S- L-."""
    xi, eta = x - s, y - 1.0 + c
    rho = math.sqrt(xi * xi + eta * eta)
    if rho < 2.0:
        return _FAIL
    r = math.sqrt(rho * rho - 4.0)
    u = 2.0 - r
    if abs(u) + _HALF_PI + turn >= bound:
        return _FAIL
    t = _wrap(math.atan2(eta, xi) + math.atan2(r, -2.0))
    v = _wrap(phi - _HALF_PI - t)
    return t >= -_ZERO and u <= _ZERO and v <= _ZERO, t, u, v, abs(t) + abs(u) + abs(v) + _HALF_PI


@njit(cache=True)
def _lprmsmrm(x, y, phi, s, c, turn, bound):
    """8.10: L+ R-(pi/2) S- R-."""
    xi, eta = x + s, y - 1.0 - c
    rho = math.sqrt(xi * xi + eta * eta)
    if rho < 2.0:
        return _FAIL
    u = 2.0 - rho
    if abs(u) + _HALF_PI + turn >= bound:
        return _FAIL
    t = math.atan2(xi, -eta)
    v = _wrap(t + _HALF_PI - phi)
    return t >= -_ZERO and u <= _ZERO and v <= _ZERO, t, u, v, abs(t) + abs(u) + abs(v) + _HALF_PI


@njit(cache=True)
def _lprmslmrp(x, y, phi, s, c, turn, bound):
    """8.11: L+ R-(pi/2) S- L-(pi/2) R+."""
    xi, eta = x + s, y - 1.0 - c
    rho = math.sqrt(xi * xi + eta * eta)
    if rho < 2.0:
        return _FAIL
    u = 4.0 - math.sqrt(rho * rho - 4.0)
    if u > _ZERO or abs(u) + _PI + turn >= bound:
        return _FAIL
    t = _wrap(math.atan2((4.0 - u) * xi - 2.0 * eta, -2.0 * xi + (u - 4.0) * eta))
    v = _wrap(t - phi)
    return t >= -_ZERO and v >= -_ZERO, t, u, v, abs(t) + abs(u) + abs(v) + _PI


@njit(cache=True)
def _best(x: float, y: float, phi: float):
    """Shortest candidate: (unit length, family, symmetry 0..3, t, u, v); length inf if none.

    Families 0-10 are, in the order tried (on equal lengths the first found is kept): 8.1, 8.2, 8.3, 8.3
    backwards, 8.7, 8.8, 8.9, 8.10, 8.9 backwards, 8.10 backwards, 8.11. Symmetry bit 0 is the time-flip
    (x -> -x, phi -> -phi), bit 1 the reflection (y -> -y, phi -> -phi).
    """
    sphi, cphi = math.sin(phi), math.cos(phi)
    # Backwards: the reversed path from the goal, expressed in the goal frame with y mirrored.
    xb = x * cphi + y * sphi
    yb = x * sphi - y * cphi
    # Per symmetry: goal x, y (and backwards), phi, sin(phi); cos(phi) never changes sign.
    xs = (x, -x, x, -x)
    ys = (y, y, -y, -y)
    xbs = (xb, -xb, xb, -xb)
    ybs = (yb, yb, -yb, -yb)
    ps = (phi, -phi, -phi, phi)
    ss = (sphi, -sphi, -sphi, sphi)
    t0 = abs(_wrap(phi))
    t90 = (abs(_wrap(phi - _HALF_PI)), abs(_wrap(-phi - _HALF_PI)))
    t90s = (t90[0], t90[1], t90[1], t90[0])
    best, fam, sym = np.inf, -1, 0
    bt = bu = bv = 0.0
    for k in range(4):
        ok, t, u, v, total = _lpsplp(xs[k], ys[k], ps[k], ss[k], cphi, t0, best)
        if ok and total < best:
            best, fam, sym, bt, bu, bv = total, 0, k, t, u, v
    for k in range(4):
        ok, t, u, v, total = _lpsprp(xs[k], ys[k], ps[k], ss[k], cphi, t0, best)
        if ok and total < best:
            best, fam, sym, bt, bu, bv = total, 1, k, t, u, v
    for k in range(4):
        ok, t, u, v, total = _lprml(xs[k], ys[k], ps[k], ss[k], cphi, best)
        if ok and total < best:
            best, fam, sym, bt, bu, bv = total, 2, k, t, u, v
    for k in range(4):
        ok, t, u, v, total = _lprml(xbs[k], ybs[k], ps[k], ss[k], cphi, best)
        if ok and total < best:
            best, fam, sym, bt, bu, bv = total, 3, k, t, u, v
    for k in range(4):
        ok, t, u, v, total = _lprupulumrm(xs[k], ys[k], ps[k], ss[k], cphi, best)
        if ok and total < best:
            best, fam, sym, bt, bu, bv = total, 4, k, t, u, v
    for k in range(4):
        ok, t, u, v, total = _lprumlumrp(xs[k], ys[k], ps[k], ss[k], cphi, best)
        if ok and total < best:
            best, fam, sym, bt, bu, bv = total, 5, k, t, u, v
    for k in range(4):
        ok, t, u, v, total = _lprmsmlm(xs[k], ys[k], ps[k], ss[k], cphi, t90s[k], best)
        if ok and total < best:
            best, fam, sym, bt, bu, bv = total, 6, k, t, u, v
    for k in range(4):
        ok, t, u, v, total = _lprmsmrm(xs[k], ys[k], ps[k], ss[k], cphi, t90s[k], best)
        if ok and total < best:
            best, fam, sym, bt, bu, bv = total, 7, k, t, u, v
    for k in range(4):
        ok, t, u, v, total = _lprmsmlm(xbs[k], ybs[k], ps[k], ss[k], cphi, t90s[k], best)
        if ok and total < best:
            best, fam, sym, bt, bu, bv = total, 8, k, t, u, v
    for k in range(4):
        ok, t, u, v, total = _lprmsmrm(xbs[k], ybs[k], ps[k], ss[k], cphi, t90s[k], best)
        if ok and total < best:
            best, fam, sym, bt, bu, bv = total, 9, k, t, u, v
    for k in range(4):
        ok, t, u, v, total = _lprmslmrp(xs[k], ys[k], ps[k], ss[k], cphi, t0, best)
        if ok and total < best:
            best, fam, sym, bt, bu, bv = total, 10, k, t, u, v
    return best, fam, sym, bt, bu, bv


@njit(cache=True)
def rs_length_nb(x: float, y: float, phi: float) -> float:
    """Length of the shortest Reeds-Shepp path to goal (x, y, phi), unit radius, start frame."""
    return _best(x, y, phi)[0]


@njit(cache=True)
def rs_length_upper_nb(x: float, y: float, phi: float) -> float:
    """A cheap upper bound on :func:`rs_length_nb` (inf if none): the shortest valid L S L word of the four
    symmetries (formula 8.1, one of the candidates the full solver takes the minimum over)."""
    sphi, cphi = math.sin(phi), math.cos(phi)
    xs = (x, -x, x, -x)
    ys = (y, y, -y, -y)
    ps = (phi, -phi, -phi, phi)
    ss = (sphi, -sphi, -sphi, sphi)
    best = np.inf
    for k in range(4):
        ok, _, _, _, total = _lpsplp(xs[k], ys[k], ps[k], ss[k], cphi, 0.0, np.inf)
        if ok and total < best:
            best = total
    return best


@njit(cache=True)
def rs_solve_nb(x: float, y: float, phi: float):
    """Shortest Reeds-Shepp path to goal (x, y, phi), unit radius, start frame.

    Returns ``(n, types, lengths)``: the number of segments (3 to 5), their kinds (int8[5], ``SEG_L/S/R``) and
    signed unit-radius lengths (float64[5]); lengths below rounding noise are returned as 0.
    """
    types = np.zeros(5, dtype=np.int8)
    lengths = np.zeros(5)
    n = rs_solve_into_nb(x, y, phi, types, lengths)
    return n, types, lengths


@njit(cache=True)
def rs_solve_into_nb(x: float, y: float, phi: float, types: np.ndarray, lengths: np.ndarray) -> int:
    """:func:`rs_solve_nb` writing into ``types`` (int8[5]) and ``lengths`` (float64[5]); returns n. Kernels
    that solve many paths reuse the two arrays rather than allocate new ones."""
    _, k, sym, t, u, v = _best(x, y, phi)
    f, back = _FAMILIES[k, 0], _FAMILIES[k, 1]
    n = _WORD_SIZES[f]
    for i in range(5):
        types[i] = _WORDS[f, i]
        lengths[i] = 0.0
    if f <= 2:
        lengths[0], lengths[1], lengths[2] = t, u, v
    elif f <= 4:
        lengths[0], lengths[1], lengths[2], lengths[3] = t, u, -u if f == 3 else u, v
    elif f <= 6:
        lengths[0], lengths[1], lengths[2], lengths[3] = t, -_HALF_PI, u, v
    else:
        lengths[0], lengths[1], lengths[2], lengths[3], lengths[4] = t, -_HALF_PI, u, -_HALF_PI, v
    for i in range(n):
        if sym & 1:
            lengths[i] = -lengths[i]
        if sym & 2:
            types[i] = -types[i]
        if abs(lengths[i]) < _NOISE:
            lengths[i] = 0.0
    if back:
        for i in range(n // 2):
            j = n - 1 - i
            types[i], types[j] = types[j], types[i]
            lengths[i], lengths[j] = lengths[j], lengths[i]
    return n


@njit(cache=True, parallel=True)
def _lengths_kernel(starts, goals, radius):
    out = np.empty(starts.shape[0])
    for i in prange(starts.shape[0]):
        x, y, phi = to_local_nb(starts[i, 0], starts[i, 1], starts[i, 2], goals[i, 0], goals[i, 1], goals[i, 2],
                                radius)
        out[i] = radius * rs_length_nb(x, y, phi)
    return out


def reeds_shepp_path(start, goal, radius: float) -> CurvePath:
    """Shortest Reeds-Shepp path from ``start`` to ``goal`` (x, y, theta) with turning ``radius`` (metres)."""
    s, g, r = check_pose("start", start), check_pose("goal", goal), check_radius(radius)
    n, types, lengths = rs_solve_nb(*to_local_nb(*s, *g, r))
    return CurvePath.from_arrays(s, r, types, lengths, n)


def reeds_shepp_length(start, goal, radius: float) -> float:
    """Length in metres of the shortest Reeds-Shepp path from ``start`` to ``goal`` with turning ``radius``."""
    s, g, r = check_pose("start", start), check_pose("goal", goal), check_radius(radius)
    return float(r * rs_length_nb(*to_local_nb(*s, *g, r)))


def reeds_shepp_lengths(starts, goals, radius: float) -> np.ndarray:
    """Shortest Reeds-Shepp lengths (metres) for each pair of rows of ``starts`` and ``goals`` ((N, 3) arrays)."""
    s, g, r = check_pose_batch("starts", starts), check_pose_batch("goals", goals), check_radius(radius)
    if s.shape != g.shape:
        raise InputError(f"goals must have the same shape as starts {s.shape}, got {g.shape}")
    return _lengths_kernel(s, g, r)
