"""Bicycle model (eq. 1 and its exact discrete form, eq. 2), footprint and presets."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from drlplan.errors import InputError
from drlplan.vehicle import PRESETS, Vehicle, bicycle_derivative, bicycle_step, get_vehicle


def test_presets():
    tp = get_vehicle("tpcap")
    assert tp.length == pytest.approx(4.689) and tp.front_overhang == pytest.approx(0.96)
    assert tp.min_turning_radius == pytest.approx(2.8 / math.tan(0.75))
    pr = get_vehicle("pythonrobotics")
    assert (pr.front, pr.rear_overhang, pr.width, pr.max_steer) == (3.3, 1.0, 2.0, 0.6)
    default = get_vehicle("default")
    assert default.min_turning_radius == pytest.approx(0.32 / math.tan(0.5))
    assert set(PRESETS) == {"default", "tpcap", "pythonrobotics"}


def test_unknown_preset():
    with pytest.raises(InputError, match="unknown vehicle 'bus'"):
        get_vehicle("bus")


@pytest.mark.parametrize("field, value, match", [
    ("wheelbase", 0.0, "wheelbase must be positive"),
    ("wheelbase", -1.0, "wheelbase must be positive"),
    ("max_steer", math.pi / 2, "max_steer must lie in"),
    ("max_steer", 2.0, "max_steer must lie in"),
    ("max_steer", 0.0, "max_steer must lie in"),
    ("width", float("nan"), "width must be a finite number"),
    ("length", 0.3, "shorter than wheelbase"),
])
def test_impossible_vehicles(field, value, match):
    with pytest.raises(InputError, match=match):
        get_vehicle("default").with_overrides(**{field: value})


def test_footprint_corners():
    car = Vehicle("box", wheelbase=2.0, length=4.0, width=2.0, rear_overhang=1.0, max_steer=0.5)
    corners = car.footprint(1.0, 2.0, math.pi / 2)
    expected = [[0.0, 5.0], [0.0, 1.0], [2.0, 1.0], [2.0, 5.0]]
    assert np.allclose(corners, expected)


@pytest.mark.parametrize("v, delta", [(1.0, 0.0), (1.0, 0.4), (-0.7, -0.3), (2.0, 1e-12), (0.0, 0.5)])
def test_exact_step_matches_the_ode(v, delta):
    wheelbase, dt = 0.32, 0.37

    def rhs(_t, s):
        return bicycle_derivative(s[2], v, delta, wheelbase)

    ref = solve_ivp(rhs, (0, dt), [0.3, -0.2, 0.9], rtol=1e-12, atol=1e-12).y[:, -1]
    got = bicycle_step(0.3, -0.2, 0.9, v, delta, dt, wheelbase)
    assert np.allclose(got, ref, atol=1e-9)


def test_step_is_vectorised_and_composes():
    rng = np.random.default_rng(0)
    n = 100
    x, y, th = rng.normal(size=(3, n))
    v, d = rng.uniform(-1, 1, n), rng.uniform(-0.5, 0.5, n)
    one = bicycle_step(x, y, th, v, d, 0.2, 0.32)
    two = bicycle_step(*bicycle_step(x, y, th, v, d, 0.1, 0.32), v, d, 0.1, 0.32)
    assert np.allclose(one, two, atol=1e-12)


def test_full_circle_returns_home():
    car = get_vehicle("default")
    circumference = 2 * math.pi * car.min_turning_radius
    x, y, th = bicycle_step(0.0, 0.0, 0.0, 1.0, car.max_steer, circumference, car.wheelbase)
    assert abs(x) < 1e-12 and abs(y) < 1e-12 and th == pytest.approx(2 * math.pi)
