"""CurvePath and its sampler, and the angle helpers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drlplan.errors import InputError
from drlplan.geometry import (
    SEG_L,
    SEG_R,
    SEG_S,
    CurvePath,
    angle_diff,
    dubins_path,
    reeds_shepp_path,
    sample_segments_nb,
    wrap_angle,
    wrap_angle_nb,
)

PI = math.pi


def check_samples(path: CurvePath, samples: np.ndarray, step: float) -> None:
    """Assert the sampler's contract for ``path``: spacing, ends, flags, and motion along each segment."""
    assert samples.ndim == 2 and samples.shape[1] == 4
    np.testing.assert_array_equal(samples[0, :2], path.start[:2])
    assert abs(angle_diff(samples[0, 2], path.start[2])) <= 1e-12
    np.testing.assert_array_equal(samples[-1, :3], path.end)
    assert np.all((samples[:, 2] >= -PI) & (samples[:, 2] < PI))
    assert set(np.unique(samples[:, 3])) <= {-1.0, 1.0}

    r = path.radius
    row = 0
    x, y, th = path.start
    for kind, length in path.segments:
        if length == 0.0:
            continue
        d = 1.0 if length > 0 else -1.0
        if samples[row, 3] != d:  # a cusp: the same pose again, with the new direction
            np.testing.assert_array_equal(samples[row + 1, :3], samples[row, :3])
            row += 1
        assert samples[row, 3] == d
        curvature = {"L": 1.0, "S": 0.0, "R": -1.0}[kind] / r
        travelled = 0.0
        while travelled < abs(length) - 1e-12:
            p, q = samples[row], samples[row + 1]
            assert q[3] == d
            dth = angle_diff(q[2], p[2])
            chord = math.hypot(q[0] - p[0], q[1] - p[1])
            if curvature == 0.0:
                ds = chord
                assert abs(dth) <= 1e-12
            else:
                ds = abs(dth) / abs(curvature)  # heading turns at 1/r per metre of arc
                assert dth * d * curvature >= -1e-12  # turning towards the segment's side
                assert chord == pytest.approx(2 * r * abs(math.sin(dth / 2)), abs=1e-9)
            assert 0 < ds <= step + 1e-9
            if chord > 1e-9:
                # Motion points along the mean heading, backwards when reversing.
                heading = math.atan2(q[1] - p[1], q[0] - p[0])
                expected = p[2] + dth / 2 + (0.0 if d > 0 else PI)
                assert abs(angle_diff(heading, expected)) <= 1e-6
            travelled += ds
            row += 1
        assert travelled == pytest.approx(abs(length), abs=1e-9)
        # The segment's own end is a row: compare with the closed-form end of the path so far.
        so_far = CurvePath((x, y, th), r, ((kind, length),)).end
        np.testing.assert_allclose(samples[row, :2], so_far[:2], atol=1e-12)
        assert abs(angle_diff(samples[row, 2], so_far[2])) <= 1e-12
        x, y, th = so_far
    assert row == len(samples) - 1


def test_wrap_angle_range_and_exactness():
    a = np.array([0.0, 1.0, -1.0, PI, -PI, 3 * PI, -3 * PI, 2 * PI, 1e-300, -1e-20, 7.5, -100.0, 1e6])
    w = wrap_angle(a)
    assert np.all((w >= -PI) & (w < PI))
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-9)
    np.testing.assert_allclose(np.sin(w), np.sin(a), atol=1e-9)
    assert wrap_angle(PI) == -PI and wrap_angle(-PI) == -PI
    assert wrap_angle(1.0) == 1.0 and wrap_angle(-1e-20) == -1e-20  # in-range angles are untouched
    assert isinstance(wrap_angle(4.0), float)
    assert all(wrap_angle_nb(v) == wv for v, wv in zip(a, w))


def test_angle_diff():
    assert angle_diff(PI - 0.1, -PI + 0.1) == pytest.approx(-0.2)
    assert angle_diff(0.25, 0.5) == pytest.approx(-0.25)
    np.testing.assert_allclose(angle_diff(np.array([3.0, -3.0]), np.array([-3.0, 3.0])),
                               [6.0 - 2 * PI, 2 * PI - 6.0])


def test_properties_of_a_hand_built_path():
    path = CurvePath((1.0, 2.0, 0.0), 2.0, (("L", 2 * PI), ("S", -3.0), ("R", -PI), ("S", 0.0), ("L", 1.0)))
    assert path.length == pytest.approx(3 * PI + 4.0, abs=1e-12)
    assert path.word == "L+S-R-S+L+"
    assert path.cusps == 2
    # Half a left turn of radius 2: (1, 6) facing -x; 3 m back: (4, 6); a quarter right turn in reverse ends
    # at (6, 8) facing -pi/2; then 1 m of left turn.
    q = CurvePath((1.0, 2.0, 0.0), 2.0, path.segments[:3]).end
    np.testing.assert_allclose(q, (6.0, 8.0, -PI / 2), atol=1e-12)
    x, y, th = path.end
    assert (x, y) == pytest.approx((6.0 + 2 * (1 - math.cos(0.5)), 8.0 - 2 * math.sin(0.5)), abs=1e-12)
    assert th == pytest.approx(-PI / 2 + 0.5, abs=1e-12)


@pytest.mark.parametrize("step", [0.05, 0.3, 1.0, 10.0])
def test_sample_contract(step):
    path = CurvePath((1.0, -2.0, 3.0), 1.5, (("R", 2.0), ("L", -1.0), ("S", -0.7), ("S", 2.0), ("R", 4.0)))
    check_samples(path, path.sample(step), step)


def test_sample_cusp_is_repeated_with_both_directions():
    path = CurvePath((0.0, 0.0, 0.0), 1.0, (("S", 1.0), ("S", -1.0)))
    np.testing.assert_allclose(path.sample(0.5), [[0, 0, 0, 1], [0.5, 0, 0, 1], [1, 0, 0, 1], [1, 0, 0, -1],
                                                  [0.5, 0, 0, -1], [0, 0, 0, -1]], atol=1e-15)


def test_sample_reverse_first_and_empty_path():
    path = CurvePath((0.0, 0.0, 0.5), 1.0, (("L", -0.4),))
    samples = path.sample(0.1)
    assert np.all(samples[:, 3] == -1.0)
    check_samples(path, samples, 0.1)
    empty = CurvePath((3.0, 4.0, 7.0), 1.0, ())
    np.testing.assert_allclose(empty.sample(0.1), [[3.0, 4.0, 7.0 - 2 * PI, 1.0]])
    assert empty.end == pytest.approx((3.0, 4.0, 7.0 - 2 * PI)) and empty.cusps == 0 and empty.word == ""


def test_sample_spacing_when_step_divides_the_length():
    path = CurvePath((0.0, 0.0, 0.0), 1.0, (("S", 0.3), ("L", 0.3)))
    samples = path.sample(0.1)
    assert len(samples) == 7
    check_samples(path, samples, 0.1)


@pytest.mark.parametrize("solver", [reeds_shepp_path, dubins_path])
def test_sampled_solver_paths(solver):
    """Solver output samples as the contract says: arcs of curvature 1/r and lines, flags following the signs."""
    rng = np.random.default_rng(8)
    for _ in range(200):
        start = (*rng.uniform(-5, 5, 2), rng.uniform(-PI, PI))
        goal = (*rng.uniform(-5, 5, 2), rng.uniform(-PI, PI))
        step = float(rng.choice([0.05, 0.2, 1.0]))
        path = solver(start, goal, float(rng.choice([0.5, 1.0, 2.5])))
        assert {kind for kind, _ in path.segments} <= {"L", "S", "R"}
        check_samples(path, path.sample(step), step)


def test_numba_sampler_takes_unit_radius_lengths():
    path = CurvePath((0.5, 0.5, -1.0), 2.5, (("L", 2.5), ("S", -5.0), ("R", 1.0)))
    types = np.array([SEG_L, SEG_S, SEG_R], dtype=np.int8)
    unit = np.array([1.0, -2.0, 0.4])
    np.testing.assert_allclose(sample_segments_nb(0.5, 0.5, -1.0, 2.5, types, unit, 3, 0.2), path.sample(0.2),
                               atol=1e-12)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"start": (0, 0, math.nan)}, "start"),
        ({"start": (0, 0)}, "start"),
        ({"start": "abc"}, "start"),
        ({"radius": 0.0}, "radius"),
        ({"radius": -1.0}, "radius"),
        ({"radius": math.inf}, "radius"),
        ({"radius": math.nan}, "radius"),
        ({"segments": (("X", 1.0),)}, "segments"),
        ({"segments": (("L", math.inf),)}, "segments"),
        ({"segments": (("L",),)}, "segments"),
    ],
)
def test_invalid_paths_raise_one_line_input_errors(kwargs, name):
    args = {"start": (0.0, 0.0, 0.0), "radius": 1.0, "segments": (("S", 1.0),)} | kwargs
    with pytest.raises(InputError) as err:
        CurvePath(**args)
    assert name in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("step", [0.0, -1.0, math.nan, math.inf])
def test_invalid_step(step):
    with pytest.raises(InputError, match="step"):
        CurvePath((0.0, 0.0, 0.0), 1.0, (("S", 1.0),)).sample(step)
