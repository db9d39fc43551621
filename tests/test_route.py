"""The policy route: rollouts from both ends joined where they meet."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from drlplan.errors import InputError
from drlplan.sim.config import SimConfig
from drlplan.rl.policy_file import load_default_policy
from drlplan.rl.route import policy_route, segment_is_clear
from drlplan.sim.simulator import throttle_for
from drlplan.world.grid import OccupancyGrid
from drlplan.world.scenarios import make_scenario

CONFIG = SimConfig(allow_reverse=False, min_speed=0.3)


def field(wall: bool = False) -> OccupancyGrid:
    """An empty walled 10 m x 6 m field (0.05 m cells), optionally split by a wall at x = 5 m."""
    data = np.zeros((120, 200), dtype=np.int8)
    data[:2, :] = data[-2:, :] = data[:, :2] = data[:, -2:] = 100
    if wall:
        data[:, 99:101] = 100
    return OccupancyGrid(data, 0.05)


def homing(obs: np.ndarray) -> np.ndarray:
    """Drive at 0.6 m/s and steer at the goal bearing (a batch policy)."""
    beams = CONFIG.beams
    bearing = np.arctan2(obs[:, beams + 1], obs[:, beams + 2])
    steer = np.clip(bearing / CONFIG.car.max_steer, -1.0, 1.0)
    return np.stack([np.full(len(obs), throttle_for(CONFIG, 0.6)), steer], axis=1)


def test_the_two_halves_meet_in_the_middle_of_an_open_field():
    start, goal = (1.0, 3.0, 0.0), (9.0, 3.0, 0.0)
    both = policy_route(field(), start, goal, homing, CONFIG)
    assert both.status == "success" and both.joined
    assert np.allclose(both.points[0], start[:2]) and np.allclose(both.points[-1], goal[:2])
    assert both.length == pytest.approx(8.0, abs=0.2)
    meet = both.trails[0][-1]
    assert 4.0 < meet[0] < 6.0  # both cars drove at the same speed
    one = policy_route(field(), start, goal, homing, CONFIG, bidirectional=False)
    assert one.status == "success" and not one.joined
    assert one.steps > 1.7 * both.steps  # alone, the car drives the whole way
    assert math.dist(one.points[-1], goal[:2]) == 0.0


def test_halves_are_not_joined_through_a_wall():
    grid = field(wall=True)
    assert not segment_is_clear(grid, (4.5, 3.0), (5.5, 3.0), 0.15)
    assert segment_is_clear(grid, (1.0, 3.0), (4.0, 3.0), 0.15)
    route = policy_route(grid, (4.0, 3.0, 0.0), (6.0, 3.0, 0.0), homing, CONFIG, max_steps=60)
    assert route.status == "failed" and route.points is None and route.length == math.inf
    assert all(t[:, 0].max() < 5.0 for t in route.trails[:1]) and route.trails[1][:, 0].min() > 5.0


def test_the_shipped_policy_routes_across_cluttered_fields():
    policy = load_default_policy()
    config = SimConfig.resolve(policy.sim_config)
    routes = []
    for seed in range(10):
        scn = make_scenario("clutter", seed, config.car)
        routes.append((scn.grid, policy_route(scn.grid, scn.start, scn.goal, policy, config)))
    found = [(grid, r) for grid, r in routes if r.status == "success"]
    assert len(found) >= 8
    longest_step = max(config.car.length, config.car.max_speed * config.dt) + 1e-9
    for grid, route in found:  # consecutive points are close and joined through free space
        points = route.points
        assert np.hypot(*np.diff(points, axis=0).T).max() <= longest_step
        assert all(segment_is_clear(grid, a, b, 0.0) for a, b in zip(points[:-1], points[1:]))


def test_bad_route_arguments_are_named():
    with pytest.raises(InputError, match="max_steps"):
        policy_route(field(), (1, 3, 0), (9, 3, 0), homing, CONFIG, max_steps=0)
    with pytest.raises(InputError, match="join_radius"):
        policy_route(field(), (1, 3, 0), (9, 3, 0), homing, CONFIG, join_radius=-1.0)


def test_bench_route_writes_results(tmp_path):
    from drlplan.bench.route import main

    assert main(["--out", str(tmp_path), "--seeds", "2"]) == 0
    result = json.loads((tmp_path / "route.json").read_text())
    kinds = {s["kind"] for s in result["summary"]}
    assert len(result["rows"]) == 2 * 2 * len(kinds) and "pocket" in kinds
    for s in result["summary"]:
        rows = [r for r in result["rows"] if r["kind"] == s["kind"] and r["bidirectional"] == s["bidirectional"]]
        assert s["success"] == sum(r["status"] == "success" for r in rows)
        assert s["bidirectional"] or s["joined"] == 0  # only two halves can be joined
    assert "| scenario | both ends: success |" in (tmp_path / "route.md").read_text()
