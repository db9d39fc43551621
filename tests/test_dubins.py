"""Dubins shortest paths: agreement with OMPL, optimality, forward-only output and the batch kernel."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drlplan.errors import InputError
from drlplan.geometry import (
    advance_nb,
    dubins_length,
    dubins_length_nb,
    dubins_lengths,
    dubins_path,
    dubins_solve_nb,
    reeds_shepp_lengths,
    sample_segments_nb,
)

import curve_support
from curve_support import PI, ompl_lengths, pose_error, random_pairs

RADII = (1.0, 2.5, 0.6)
WORDS = {"L+S+L+", "R+S+R+", "R+S+L+", "L+S+R+", "R+L+R+", "L+R+L+"}


def degenerate_pairs(rng: np.random.Generator, n: int, tiny: bool = True):
    """Identical poses, pure translations forwards and backwards, rotations in place, goals straight behind
    (same and opposite heading), goals beside (at least 0.1 m: see test_coincident_poses_give_a_straight).
    ``tiny`` adds moves and turns of 1e-9 and 1e-3."""
    starts = np.column_stack([rng.uniform(-10, 10, (n, 2)), rng.uniform(-PI, PI, n)])
    starts[: n // 5, 2] = rng.choice([0.0, PI, -PI, PI / 2, -PI / 2, PI - 1e-12, -PI + 1e-12], n // 5)
    x, y, th = starts.T
    c, s = np.cos(th), np.sin(th)
    kind = np.arange(n) % 5
    small = [1e-9, 1e-3] if tiny else []
    ahead = rng.choice([-1, 1], n) * rng.choice(small + [0.5, 1.0, 2.0, 4.0, 7.5], n)
    turn = rng.choice([-1, 1], n) * rng.choice(small + [PI, PI / 2, 2.0, 2.5, 2 * PI, 3 * PI], n)
    behind = rng.choice([0.5, 1.0, 2.0, 3.0, 6.0], n)
    side = rng.choice([-1, 1], n) * rng.choice([0.1, 1.0, 2.0, 4.0], n)
    goals = starts.copy()
    m = kind == 1
    goals[m] = np.column_stack([x + ahead * c, y + ahead * s, th])[m]
    m = kind == 2
    goals[m, 2] = (th + turn)[m]
    m = kind == 3
    goals[m] = np.column_stack([x - behind * c, y - behind * s, th + rng.choice([0.0, PI], n)])[m]
    m = kind == 4
    goals[m] = np.column_stack([x - side * s, y + side * c, th + rng.choice([0.0, PI, PI / 2], n)])[m]
    return starts, goals


def check_against_ompl(ob, starts, goals, radius):
    space = ob.DubinsStateSpace(radius)
    assert not space.hasSymmetricDistance()
    curve_support.check_against_ompl(space, starts, goals, radius, dubins_lengths, dubins_path)


@pytest.mark.parametrize("radius", RADII)
def test_matches_ompl_on_random_pairs(ob, radius):
    starts, goals = random_pairs(np.random.default_rng(100 + int(radius * 1000)), 4000)
    check_against_ompl(ob, starts, goals, radius)


@pytest.mark.parametrize("radius", RADII)
def test_matches_ompl_on_degenerate_pairs(ob, radius):
    starts, goals = degenerate_pairs(np.random.default_rng(107 + int(radius * 1000)), 300)
    check_against_ompl(ob, starts, goals, radius)


def test_where_ompl_picks_a_longer_word(ob):
    """OMPL classifies long-path cases (Shkel & Lumelsky) instead of comparing all six words. Here RSR's first arc
    is 2pi - 3e-7, which the 2pi snap turns into 0: the classification then takes that RSR, whose end misses the
    goal by 3e-7 rad, while LSR with a 3e-7 first arc reaches it exactly and is 9e-8 m shorter."""
    start, goal, radius = (-3.771851611581152, 4.3199982656894385, -1.1444398216948852), \
        (2.1116175166442925, -8.642111593490917, -1.3036238851418787), 0.3
    ref = ompl_lengths(ob.DubinsStateSpace(radius), np.array([start]), np.array([goal]))[0]
    path = dubins_path(start, goal, radius)
    assert path.word == "L+S+R+" and 0 < ref - path.length < 1e-7
    dist, dth = pose_error(path.end, goal)
    assert dist <= 1e-9 and dth <= 1e-9


def test_coincident_poses_give_a_straight():
    """As in OMPL, poses within 1e-6 (unit radius) in position and heading are joined by one straight segment
    of their distance, which need not end exactly at the goal."""
    path = dubins_path((1.0, 1.0, 0.3), (1.0 - 5e-7 * math.sin(0.3), 1.0 + 5e-7 * math.cos(0.3), 0.3), 1.0)
    assert path.word == "S+" and path.length == pytest.approx(5e-7, rel=1e-9)
    assert dubins_path((1.0, 1.0, 0.3), (1.0, 1.0, 0.3), 1.0).segments == ()


def test_known_paths():
    assert dubins_path((1.0, 2.0, 0.0), (4.0, 2.0, 0.0), 1.5).segments == (("S", 3.0),)
    quarter = dubins_path((0.0, 0.0, 0.0), (2.0, -2.0, -PI / 2), 2.0)
    assert quarter.word == "R+" and quarter.length == pytest.approx(PI, abs=1e-12)
    u_turn = dubins_path((0.0, 0.0, 0.0), (0.0, 3.0, PI), 1.5)
    assert u_turn.word == "L+" and u_turn.length == pytest.approx(1.5 * PI, abs=1e-12)


def test_forward_only_and_no_shorter_than_reeds_shepp():
    """Without tiny moves: Dubins calls poses within 1e-6 the same (length ~0), and Reeds-Shepp, like OMPL's,
    can miss the straight line to a goal a few centimetres ahead (see the report in test_reeds_shepp)."""
    starts, goals = random_pairs(np.random.default_rng(21), 3000)
    d_starts, d_goals = degenerate_pairs(np.random.default_rng(22), 500, tiny=False)
    starts, goals = np.vstack([starts, d_starts]), np.vstack([goals, d_goals])
    for radius in (1.0, 2.5):
        dubins = dubins_lengths(starts, goals, radius)
        assert np.all(reeds_shepp_lengths(starts, goals, radius) <= dubins + 1e-12)
    for s, g in zip(starts[:1000], goals[:1000]):
        path = dubins_path(s, g, 1.0)
        assert all(length > 0 for _, length in path.segments) and path.cusps == 0
        assert np.all(path.sample(0.1)[:, 3] == 1.0)


def test_batch_equals_scalar():
    starts, goals = random_pairs(np.random.default_rng(23), 1500)
    d_starts, d_goals = degenerate_pairs(np.random.default_rng(24), 300)
    starts, goals = np.vstack([starts, d_starts]), np.vstack([goals, d_goals])
    scalar = [dubins_length(s, g, 2.5) for s, g in zip(starts, goals)]
    np.testing.assert_array_equal(dubins_lengths(starts, goals, 2.5), scalar)


def test_no_longer_than_any_driven_path():
    """Drive random forward sequences of three arcs and lines; the shortest path there cannot be longer.

    When the optimum has touching circles (a pure arc, say) the closed forms, OMPL's too, take the square root
    of a difference that should be 0, so the length carries about sqrt(eps) = 1.5e-8 (unit radius) of error.
    """
    rng = np.random.default_rng(25)
    radius = 1.7
    for _ in range(3000):
        kinds = rng.integers(-1, 2, 3)
        lengths = rng.uniform(0.0, 4.0, 3)
        x, y, th = 0.3, -0.2, rng.uniform(-PI, PI)
        start = (x, y, th)
        for k, u in zip(kinds, lengths):
            x, y, th = advance_nb(x, y, th, k, u, radius)
        assert dubins_length(start, (x, y, th), radius) <= radius * (lengths.sum() + 5e-8)


def test_solver_core_in_unit_coordinates():
    rng = np.random.default_rng(26)
    words = set()
    for x, y, phi in zip(rng.uniform(-5, 5, 3000), rng.uniform(-5, 5, 3000), rng.uniform(-PI, PI, 3000)):
        n, types, lengths = dubins_solve_nb(x, y, phi)
        assert n == 3 and types.dtype == np.int8 and np.all(lengths >= 0)
        assert lengths.sum() == pytest.approx(dubins_length_nb(x, y, phi), abs=1e-12)
        dist, dth = pose_error(sample_segments_nb(0.0, 0.0, 0.0, 1.0, types, lengths, n, 0.1)[-1], (x, y, phi))
        assert dist <= 1e-9 and dth <= 1e-9
        words.add("".join("RSL"[k + 1] + "+" for k in types))
    assert words == WORDS


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: dubins_path((0, 0, 0), (1, 1, 1), 0.0), "radius"),
        (lambda: dubins_length((0, 0, 0), (1, 1, 1), -math.inf), "radius"),
        (lambda: dubins_length((math.inf, 0, 0), (1, 1, 1), 1.0), "start"),
        (lambda: dubins_path((0, 0, 0), (1, 1, math.nan), 1.0), "goal"),
        (lambda: dubins_lengths(np.zeros((3, 3)), np.zeros((3, 3)), math.nan), "radius"),
        (lambda: dubins_lengths(np.zeros(3), np.zeros((3, 3)), 1.0), "starts"),
        (lambda: dubins_lengths(np.zeros((3, 3)), np.zeros((4, 3)), 1.0), "goals"),
    ],
)
def test_invalid_input_raises_one_line_input_error(call, name):
    with pytest.raises(InputError) as err:
        call()
    assert name in str(err.value) and "\n" not in str(err.value)
