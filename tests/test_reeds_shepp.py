"""Reeds-Shepp shortest paths: agreement with OMPL, optimality, the batch kernel and input checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drlplan.errors import InputError
from drlplan.geometry import (
    advance_nb,
    reeds_shepp_length,
    reeds_shepp_lengths,
    reeds_shepp_path,
    rs_length_nb,
    rs_solve_nb,
    sample_segments_nb,
)
from drlplan.geometry.reeds_shepp import _best, rs_length_upper_nb

import curve_support
from curve_support import PI, ompl_lengths, pose_error, random_pairs

RADII = (1.0, 2.5, 0.6)


def degenerate_pairs(rng: np.random.Generator, n: int, lateral=(1e-6, 0.1, 1.0, 2.0, 4.0)):
    """Goals that sit on the formulas' boundaries: identical poses, pure translations forwards and backwards,
    rotations in place, goals straight behind (same and opposite heading), goals beside, mirrored headings."""
    starts = np.column_stack([rng.uniform(-10, 10, (n, 2)), rng.uniform(-PI, PI, n)])
    starts[: n // 5, 2] = rng.choice([0.0, PI, -PI, PI / 2, -PI / 2, PI - 1e-12, -PI + 1e-12], n // 5)
    x, y, th = starts.T
    c, s = np.cos(th), np.sin(th)
    kind = np.arange(n) % 6
    ahead = rng.choice([-1, 1], n) * rng.choice([1e-9, 1e-3, 0.5, 1.0, 2.0, 4.0, 7.5], n)
    turn = rng.choice([PI, -PI, PI / 2, -PI / 2, 1e-9, -1e-9, 1e-3, 2.0, -2.5, 2 * PI, 3 * PI], n)
    behind = rng.choice([0.5, 1.0, 2.0, 3.0, 6.0], n)
    side = rng.choice([-1, 1], n) * rng.choice(lateral, n)
    goals = starts.copy()
    m = kind == 1
    goals[m] = np.column_stack([x + ahead * c, y + ahead * s, th])[m]
    m = kind == 2
    goals[m, 2] = (th + turn)[m]
    m = kind == 3
    flip = rng.choice([0.0, PI], n)
    goals[m] = np.column_stack([x - behind * c, y - behind * s, th + flip])[m]
    m = kind == 4
    goals[m] = np.column_stack([x - side * s, y + side * c, th + rng.choice([0.0, PI, PI / 2], n)])[m]
    m = kind == 5
    goals[m, 2] = -th[m]
    return starts, goals


def check_against_ompl(ob, starts, goals, radius):
    space = ob.ReedsSheppStateSpace(radius)
    curve_support.check_against_ompl(space, starts, goals, radius, reeds_shepp_lengths, reeds_shepp_path)


@pytest.mark.parametrize("radius", RADII)
def test_matches_ompl_on_random_pairs(ob, radius):
    starts, goals = random_pairs(np.random.default_rng(int(radius * 1000)), 4000)
    check_against_ompl(ob, starts, goals, radius)


@pytest.mark.parametrize("radius", RADII)
def test_matches_ompl_on_degenerate_pairs(ob, radius):
    starts, goals = degenerate_pairs(np.random.default_rng(7 + int(radius * 1000)), 300)
    check_against_ompl(ob, starts, goals, radius)


def test_tiny_straight_moves_inherit_ompl_rounding(ob):
    """A known limitation, shared bit for bit with OMPL: for a goal a few centimetres straight ahead, the first
    arc of L+S+L+ comes out as rounding noise of about 1e-13 rad, beyond the 10 eps slack of the sign checks, so
    the candidate is dropped and a 2.4 times longer four-arc path with two cusps wins (in about 1 of 10 such
    pairs at 1 to 5 cm with radius 1)."""
    start = (6.554, -1.816, 0.298)
    goal = (6.554 + 0.01 * math.cos(0.298), -1.816 + 0.01 * math.sin(0.298), 0.298)
    path = reeds_shepp_path(start, goal, 1.0)
    assert path.word == "L+R-L-R+" and path.length == pytest.approx(0.0241419712702, abs=1e-12)
    assert path.length == ompl_lengths(ob.ReedsSheppStateSpace(1.0), np.array([start]), np.array([goal]))[0]


def test_known_paths():
    assert reeds_shepp_path((1.0, 2.0, 0.0), (4.0, 2.0, 0.0), 1.5).segments == (("S", 3.0),)
    back = reeds_shepp_path((0.0, 0.0, PI / 2), (0.0, -2.0, PI / 2), 1.0)
    assert back.word == "S-" and back.length == pytest.approx(2.0, abs=1e-15) and back.cusps == 0
    quarter = reeds_shepp_path((0.0, 0.0, 0.0), (2.0, 2.0, PI / 2), 2.0)
    assert quarter.word == "L+" and quarter.length == pytest.approx(PI, abs=1e-12)
    assert reeds_shepp_path((5.0, 5.0, 1.0), (5.0, 5.0, 1.0), 3.0).segments == ()
    assert reeds_shepp_length((5.0, 5.0, 1.0), (5.0, 5.0, 1.0 + 2 * PI), 3.0) == 0.0


def test_batch_equals_scalar():
    starts, goals = random_pairs(np.random.default_rng(11), 1500)
    d_starts, d_goals = degenerate_pairs(np.random.default_rng(12), 300)
    starts, goals = np.vstack([starts, d_starts]), np.vstack([goals, d_goals])
    scalar = [reeds_shepp_length(s, g, 2.5) for s, g in zip(starts, goals)]
    np.testing.assert_array_equal(reeds_shepp_lengths(starts, goals, 2.5), scalar)
    assert reeds_shepp_lengths(np.empty((0, 3)), np.empty((0, 3)), 1.0).shape == (0,)


def test_length_is_symmetric():
    starts, goals = random_pairs(np.random.default_rng(13), 3000)
    forward = reeds_shepp_lengths(starts, goals, 1.3)
    np.testing.assert_allclose(reeds_shepp_lengths(goals, starts, 1.3), forward, rtol=1e-9, atol=1e-9)


def test_no_longer_than_any_driven_path():
    """Drive random sequences of arcs and lines; the shortest path to where they end cannot be longer."""
    rng = np.random.default_rng(14)
    radius = 1.7
    for _ in range(3000):
        n = rng.integers(1, 6)
        kinds = rng.integers(-1, 2, n)
        lengths = rng.choice([-1, 1], n) * rng.uniform(0.0, 2.0, n)
        x, y, th = 0.3, -0.2, rng.uniform(-PI, PI)
        start = (x, y, th)
        for k, u in zip(kinds, lengths):
            x, y, th = advance_nb(x, y, th, k, u, radius)
        assert reeds_shepp_length(start, (x, y, th), radius) <= radius * np.abs(lengths).sum() + 1e-9


def test_the_cheap_upper_bound_is_never_below_the_length_and_is_it_where_an_lsl_word_wins():
    rng = np.random.default_rng(16)
    ties = 0
    for x, y, phi in zip(rng.uniform(-4, 4, 20000), rng.uniform(-4, 4, 20000), rng.uniform(-PI, PI, 20000)):
        length, family, *_ = _best(x, y, phi)
        upper = rs_length_upper_nb(x, y, phi)
        assert upper >= length
        if family == 0:  # an L S L word is the shortest: the bound is exact
            assert upper == length
            ties += 1
    assert ties > 100


def test_every_formula_and_symmetry_wins_somewhere():
    """All 11 families (8 base formulas, 3 of them also backwards) x 4 symmetries are the shortest somewhere."""
    rng = np.random.default_rng(15)
    winners = set()
    for x, y, phi in zip(rng.uniform(-4, 4, 20000), rng.uniform(-4, 4, 20000), rng.uniform(-PI, PI, 20000)):
        _, family, sym, *_ = _best(x, y, phi)
        winners.add((family, sym))
    assert winners == {(f, s) for f in range(11) for s in range(4)}


def rs_words() -> set[str]:
    """The 48 Reeds-Shepp words: 12 base words under time-flip (signs swap) and reflection (L and R swap)."""
    base = ["L+S+L+", "L+S+R+", "L+R-L+", "L+R-L-", "L+R+L-", "L+R+L-R-", "L+R-L-R+", "L+R-S-L-", "L+R-S-R-",
            "L-S-R-L+", "R-S-R-L+", "L+R-S-L-R+"]
    timeflip = str.maketrans("+-", "-+")
    reflect = str.maketrans("LR", "RL")
    return {w2 for w in base for w1 in (w, w.translate(timeflip)) for w2 in (w1, w1.translate(reflect))}


def test_solver_core_in_unit_coordinates():
    words = rs_words()
    assert len(words) == 48
    rng = np.random.default_rng(16)
    for x, y, phi in zip(rng.uniform(-5, 5, 3000), rng.uniform(-5, 5, 3000), rng.uniform(-PI, PI, 3000)):
        n, types, lengths = rs_solve_nb(x, y, phi)
        assert 3 <= n <= 5 and types.dtype == np.int8 and lengths.shape == (5,)
        assert np.abs(lengths[:n]).sum() == pytest.approx(rs_length_nb(x, y, phi), abs=1e-11)
        dist, dth = pose_error(sample_segments_nb(0.0, 0.0, 0.0, 1.0, types, lengths, n, 0.1)[-1], (x, y, phi))
        assert dist <= 1e-9 and dth <= 1e-9
        # A zero-length segment may carry either sign; the rest must spell one of the 48 words.
        pattern = "".join("RSL"[k + 1] + ("." if v == 0 else "+-"[int(v < 0)]) for k, v in zip(types[:n], lengths[:n]))
        assert any(len(w) == len(pattern) and all(p in (c, ".") for p, c in zip(pattern, w)) for w in words)


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: reeds_shepp_path((0, 0, 0), (1, 1, 1), 0.0), "radius"),
        (lambda: reeds_shepp_path((0, 0, 0), (1, 1, 1), -2.0), "radius"),
        (lambda: reeds_shepp_length((0, 0, 0), (1, 1, 1), math.nan), "radius"),
        (lambda: reeds_shepp_length((0, 0, 0), (1, 1, 1), math.inf), "radius"),
        (lambda: reeds_shepp_length((0, math.nan, 0), (1, 1, 1), 1.0), "start"),
        (lambda: reeds_shepp_path((0, 0, 0), (1, 1, math.inf), 1.0), "goal"),
        (lambda: reeds_shepp_path((0, 0), (1, 1, 1), 1.0), "start"),
        (lambda: reeds_shepp_lengths(np.zeros((3, 3)), np.zeros((3, 3)), -1.0), "radius"),
        (lambda: reeds_shepp_lengths(np.zeros((3, 2)), np.zeros((3, 3)), 1.0), "starts"),
        (lambda: reeds_shepp_lengths(np.zeros((3, 3)), np.full((3, 3), np.nan), 1.0), "goals"),
        (lambda: reeds_shepp_lengths(np.zeros((3, 3)), np.zeros((2, 3)), 1.0), "goals"),
    ],
)
def test_invalid_input_raises_one_line_input_error(call, name):
    with pytest.raises(InputError) as err:
        call()
    assert name in str(err.value) and "\n" not in str(err.value)
