"""The trackers on the planner's own paths: driving the bicycle model at the simulator's dt, they stay on the
path, stop at every cusp and change gear, arrive at the goal pose, and stop short of an obstacle ahead."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drlplan.errors import InputError
from drlplan.geometry.angles import wrap_angle
from drlplan.nav.costmap import Costmap, lidar_geometry
from drlplan.nav.footprint import SweptFootprint
from drlplan.nav.pure_pursuit import PurePursuitParams, RegulatedPurePursuit
from drlplan.nav.stanley import Stanley, StanleyParams
from drlplan.nav.tracker import ARRIVED, BLOCKED, CUSP
from drlplan.planning import make_planner
from drlplan.sim.config import SimConfig
from drlplan.vehicle import bicycle_step
from drlplan.world.scenarios import make_scenario

DT = SimConfig().dt
CASES = [("parking", 0), ("parking", 1), ("pocket", 1), ("pocket", 2), ("clutter", 2), ("corridor", 1),
         ("open", 3)]
TRACKERS = {"pure-pursuit": RegulatedPurePursuit, "stanley": Stanley}


@pytest.fixture(scope="module")
def plans():
    out = {}
    for name, seed in CASES:
        scn = make_scenario(name, seed)
        result = make_planner("two-way", scn.grid, scn.vehicle).plan(scn.start, scn.goal)
        assert result.success, (name, seed)
        out[(name, seed)] = (scn, result.path)
    return out


def _distance_to_path(path: np.ndarray, x: float, y: float) -> float:
    a, b = path[:-1, :2], path[1:, :2]
    ab = b - a
    t = np.clip(((x - a[:, 0]) * ab[:, 0] + (y - a[:, 1]) * ab[:, 1]) / np.maximum((ab ** 2).sum(1), 1e-18), 0, 1)
    return float(np.hypot(a[:, 0] + t * ab[:, 0] - x, a[:, 1] + t * ab[:, 1] - y).min())


def _cusps(path: np.ndarray) -> np.ndarray:
    flags = np.where(path[:, 3] < 0, -1, 1)
    return np.array([path[i, :3] for i in range(1, len(path) - 1) if flags[i + 1] != flags[i]]).reshape(-1, 3)


def _drive(tracker, path, car, limit_s=60.0):
    tracker.set_path(path)
    pose, speed = path[0, :3].copy(), 0.0
    errors, cusp_poses, status = [], [], None
    for _ in range(int(limit_s / DT)):
        cmd = tracker.compute(pose, speed)
        assert -car.max_reverse_speed <= cmd.speed <= car.max_speed and abs(cmd.steer) <= car.max_steer
        status = cmd.status
        if status == ARRIVED:
            break
        if status == CUSP:
            assert cmd.speed == 0.0
            cusp_poses.append(pose.copy())
        pose = np.array(bicycle_step(*pose, cmd.speed, cmd.steer, DT, car.wheelbase))
        speed = cmd.speed
        errors.append(_distance_to_path(path, pose[0], pose[1]))
    return np.array(errors), np.array(cusp_poses).reshape(-1, 3), pose, status


@pytest.mark.parametrize("tracker", sorted(TRACKERS))
def test_tracker_follows_the_planners_paths_through_their_cusps(plans, tracker):
    reverse_driven = 0
    for (name, seed), (scn, path) in plans.items():
        errors, cusp_poses, pose, status = _drive(TRACKERS[tracker](scn.vehicle), path, scn.vehicle)
        label = f"{tracker} on {name}:{seed}"
        assert status == ARRIVED, label
        assert math.sqrt((errors ** 2).mean()) <= 0.05, label
        assert errors.max() <= 0.15, label
        assert math.hypot(pose[0] - path[-1, 0], pose[1] - path[-1, 1]) <= 0.25, label
        assert abs(wrap_angle(pose[2] - path[-1, 2])) <= 0.25, label
        # Every cusp is reached (the car stops there) in order, and only there.
        want = _cusps(path)
        assert len(cusp_poses) == len(want), label
        if len(want):
            assert np.hypot(*(cusp_poses[:, :2] - want[:, :2]).T).max() <= 0.1, label
        reverse_driven += int((path[1:, 3] < 0).any())
    assert reverse_driven >= 3  # the cases do drive backwards


def test_collision_ahead_stops_the_car_before_an_obstacle_on_its_path(plans):
    scn, path = plans[("corridor", 1)]
    costmap = Costmap(scn.grid, "full", lidar=lidar_geometry(8, 1.0, 0.0))
    # An obstacle across the path 2 m along it (as if the lidar had seen it).
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path[:, :2], axis=0).T))])
    k = int(np.searchsorted(s, 2.0))
    col, row = scn.grid.world_to_cell(path[k, 0], path[k, 1])
    costmap.layers.lethal[row - 3:row + 4, col - 3:col + 4] = True
    costmap.recompute_distance()
    footprint = SweptFootprint(costmap, scn.vehicle)
    for cls in TRACKERS.values():
        tracker = cls(scn.vehicle, footprint=footprint)
        tracker.set_path(path)
        pose, speed = path[0, :3].copy(), 0.0
        for _ in range(200):
            cmd = tracker.compute(pose, speed)
            if cmd.status == BLOCKED:
                break
            pose = np.array(bicycle_step(*pose, cmd.speed, cmd.steer, DT, scn.vehicle.wheelbase))
            speed = cmd.speed
            assert not footprint.pose_hits(pose)
        assert cmd.status == BLOCKED and cmd.speed == 0.0
        assert footprint.arc_hits(pose, 0.5, 0.0, 2.0) or footprint.arc_hits(pose, 0.5, cmd.steer, 2.0)


def test_lookahead_scales_with_speed_within_its_bounds():
    car = make_scenario("open", 0).vehicle
    rpp = RegulatedPurePursuit(car, PurePursuitParams(lookahead_time=1.5))
    assert rpp.lookahead(0.0) == 0.3 and rpp.lookahead(0.4) == pytest.approx(0.6) and rpp.lookahead(2.0) == 0.9
    fixed = RegulatedPurePursuit(car, PurePursuitParams(use_velocity_scaled_lookahead_dist=False))
    assert fixed.lookahead(1.0) == 0.6


def test_bad_tracker_parameters_are_refused():
    with pytest.raises(InputError, match="lookahead_time"):
        PurePursuitParams(lookahead_time=-1.0)
    with pytest.raises(InputError, match="cross_track_gain"):
        StanleyParams(cross_track_gain=float("nan"))
    with pytest.raises(InputError, match="use_collision_detection"):
        StanleyParams(use_collision_detection=1)


@pytest.mark.parametrize("tracker", sorted(TRACKERS))
def test_a_back_off_shorter_than_the_transition_tolerance_is_driven_not_skipped(tracker):
    # A plan out of a tight spot may start with a reverse move of a couple of centimetres; from where it starts,
    # its end lay within transition_tolerance, so the car took the cusp at once and turned out at full lock
    # from 2 cm short of the planned place: the gate refused that, the same plan came back, and the run stuck.
    car = make_scenario("parking", 0).vehicle
    back = 0.015
    heading = 0.3
    cusp = np.array([-back * math.cos(heading), -back * math.sin(heading), heading])
    forward = [[cusp[0] + d * math.cos(heading), cusp[1] + d * math.sin(heading), heading, 1.0]
               for d in np.linspace(0.0, 1.0, 21)]
    path = np.array([[0.0, 0.0, heading, -1.0], [*(cusp / 2)[:2], heading, -1.0], [*cusp, -1.0], *forward])
    errors, cusp_poses, pose, status = _drive(TRACKERS[tracker](car), path, car, limit_s=10.0)
    assert status == ARRIVED and len(cusp_poses) == 1
    # The gear changed only after the car had backed up most of the way.
    assert math.hypot(*(cusp_poses[0, :2] - cusp[:2])) < back / 2
