"""The safety gate refuses a command whose swept footprint would touch a known obstacle and lets a clear one
through; the goal and progress checkers decide as Nav2's simple checkers do."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drlplan.errors import InputError
from drlplan.nav.costmap import Costmap, lidar_geometry
from drlplan.nav.footprint import SweptFootprint
from drlplan.nav.safety import GATED, GoalChecker, ProgressChecker, SafetyGate
from drlplan.nav.tracker import TRACKING, Command
from drlplan.sim.lidar import cast_rays
from drlplan.vehicle import bicycle_step, get_vehicle
from drlplan.world.collision import exact_collides_cells
from drlplan.world.grid import OccupancyGrid

CAR = get_vehicle("default")


def _room(wall_col: int | None = None) -> OccupancyGrid:
    data = np.zeros((60, 100), dtype=np.int8)  # 5 m x 3 m at 0.05 m
    if wall_col is not None:
        data[20:40, wall_col] = 100  # a thin wall, one cell thick
    return OccupancyGrid(data, 0.05)


def _gate(world, knowledge="full", horizon=1.0):
    costmap = Costmap(world, knowledge, lidar=lidar_geometry(360, 5.0, 0.2))
    return costmap, SafetyGate(SweptFootprint(costmap, CAR), horizon=horizon)


def test_gate_refuses_a_command_that_would_pass_through_a_thin_wall_and_allows_a_clear_one():
    world = _room(wall_col=50)  # the wall at x = 2.50 .. 2.55 m
    _, gate = _gate(world)
    pose = (1.5, 1.5, 0.0)  # front bumper at 1.91 m
    forward = Command(1.0, 0.0, TRACKING)
    # After 1 s the car stands beyond the wall (rear at 2.41 m .. front 2.91 m: over it); after 2 s it would be
    # clear of it again, so only a swept test sees the contact.
    far = bicycle_step(*pose, 1.0, 0.0, 2.5, CAR.wheelbase)
    assert not exact_collides_cells(world, CAR, [pose, far]).any()
    long_gate = SafetyGate(gate.footprint, horizon=2.5)
    assert not long_gate.allows(pose, forward)
    stopped = long_gate.filter(pose, forward)
    assert stopped.speed == 0.0 and stopped.status == GATED and long_gate.refused == 1
    # Backing away, turning away, or standing still is fine.
    for clear in (Command(-0.5, 0.0, TRACKING), Command(0.0, 0.3, TRACKING)):
        assert long_gate.filter(pose, clear) is clear
    assert SafetyGate(gate.footprint, horizon=0.2).allows(pose, forward)  # 0.2 m ahead: clear of the wall


def test_gate_sees_only_what_the_costmap_knows_and_learns_from_the_lidar():
    world = _room(wall_col=50)
    costmap, gate = _gate(world, knowledge="none", horizon=2.5)
    pose = (1.5, 1.5, 0.0)
    forward = Command(1.0, 0.0, TRACKING)
    assert gate.allows(pose, forward)  # no map: the wall is unknown
    costmap.update(pose, cast_rays(world, [pose], 360, 5.0, 0.2)[0])
    assert not gate.allows(pose, forward)


def test_gate_agrees_with_densely_sampled_arcs_on_random_commands():
    rng = np.random.default_rng(0)
    data = np.where(rng.random((60, 60)) < 0.01, 100, 0).astype(np.int8)
    world = OccupancyGrid(data, 0.05)
    _, gate = _gate(world, horizon=1.0)
    refused = allowed = 0
    for _ in range(150):
        pose = (rng.uniform(0.8, 2.2), rng.uniform(0.8, 2.2), rng.uniform(-math.pi, math.pi))
        if exact_collides_cells(world, CAR, [pose]).any():
            continue
        speed, steer = rng.uniform(-0.5, 1.0), rng.uniform(-CAR.max_steer, CAR.max_steer)
        arc = np.array([bicycle_step(*pose, speed, steer, t, CAR.wheelbase) for t in np.linspace(0, 1, 301)])
        ok = gate.allows(pose, Command(speed, steer, TRACKING))
        if exact_collides_cells(world, CAR, arc).any():
            assert not ok  # never lets through a command that touches an obstacle
            refused += 1
        elif not exact_collides_cells(world, CAR, arc, inflation=0.005).any():
            assert ok  # and lets through one that clears it by a few millimetres
            allowed += 1
    assert refused > 20 and allowed > 20


def test_gate_stops_non_finite_commands():
    _, gate = _gate(_room())
    assert gate.filter((1.5, 1.5, 0.0), Command(math.nan, 0.0, TRACKING)).speed == 0.0


def test_goal_checker_radius_and_optional_yaw():
    goal = (1.0, 2.0, 0.5)
    assert GoalChecker(0.3).reached((1.2, 2.1, -2.0), goal)
    assert not GoalChecker(0.3).reached((1.4, 2.0, 0.5), goal)
    assert not GoalChecker(0.3, 0.25).reached((1.2, 2.1, -2.0), goal)
    assert GoalChecker(0.3, 0.25).reached((1.2, 2.1, 0.7), goal)
    with pytest.raises(InputError, match="xy_goal_tolerance"):
        GoalChecker(-1.0)


def test_progress_checker_needs_half_a_metre_in_ten_seconds():
    checker = ProgressChecker()
    checker.reset((0.0, 0.0, 0.0), 0.0)
    assert checker.check((0.3, 0.0, 0.0), 9.0)
    assert not checker.check((0.4, 0.0, 0.0), 10.5)  # still within 0.5 m of the start after 10 s
    assert checker.check((0.6, 0.0, 0.0), 11.0)  # moved: progress again, the clock restarts
    assert checker.check((0.6, 0.0, 0.0), 20.0) and not checker.check((0.6, 0.0, 0.0), 21.5)
    with pytest.raises(InputError, match="movement_time_allowance"):
        ProgressChecker(movement_time_allowance=0)


def test_the_footprint_test_sees_an_obstacle_the_moment_a_scan_marks_it():
    car = CAR
    world = OccupancyGrid(np.zeros((80, 80), dtype=np.int8), 0.05)
    costmap = Costmap(world, "none", lidar=lidar_geometry(36, 3.0, 0.0))
    footprint = SweptFootprint(costmap, car)
    pose = np.array([2.0, 2.0, 0.0])
    assert not footprint.pose_hits(pose)
    ranges = np.full(36, 3.0)
    ranges[0] = 0.75 * car.front  # an echo inside the footprint, straight ahead of the rear axle
    assert costmap.update(pose, ranges) > 0
    assert footprint.pose_hits(pose)  # no snapshot to wait for
    assert costmap.distance[40, 40 + round(0.75 * car.front / 0.05)] == 0.0  # the field is brought up to date
