"""Short closed-loop runs of the stack in the simulator, one per knowledge mode, and their determinism."""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from drlplan.errors import InputError
from drlplan.nav.pure_pursuit import PurePursuitParams
from drlplan.nav.runner import STUCK, SUCCESS, NavConfig, WindowPlanner, navigate
from drlplan.vehicle import get_vehicle
from drlplan.world.grid import OccupancyGrid
from drlplan.world.scenarios import make_scenario


@pytest.mark.parametrize("case, knowledge, tracker", [(("parking", 0), "full", "pure-pursuit"),
                                                       (("clutter", 1), "none", "pure-pursuit"),
                                                       (("pocket", 1), "none", "stanley")])
def test_closed_loop_reaches_the_goal_without_contact(case, knowledge, tracker):
    scn = make_scenario(*case)
    run = navigate(scn, NavConfig(knowledge=knowledge, tracker=tracker, time_limit=40.0))
    assert run["status"] == SUCCESS, run["status"]
    last = run["trajectory"][-1]
    assert math.hypot(last[1] - scn.goal[0], last[2] - scn.goal[1]) <= 0.3
    assert run["distance_m"] >= math.hypot(scn.goal[0] - scn.start[0], scn.goal[1] - scn.start[1]) - 0.3
    assert run["replans"] >= 1 and run["compute"]["cycle_ms"]["count"] == len(run["trajectory"]) - 1


def test_same_seed_same_run():
    scn = make_scenario("clutter", 1)
    a, b = (navigate(scn, NavConfig(knowledge="none", time_limit=20.0)) for _ in range(2))
    assert a["trajectory"] == b["trajectory"] and a["status"] == b["status"] and a["replans"] == b["replans"]


def test_bad_run_settings_are_refused():
    with pytest.raises(InputError, match="time limit"):
        NavConfig(time_limit=-1.0)
    with pytest.raises(InputError, match="tracker"):
        NavConfig(tracker="mpc")


def test_hidden_obstacles_are_driven_around_without_contact():
    # Part of this run used to end stuck: the gate refused, the replan failed, and the car stood still.
    scn = make_scenario("clutter", 2)
    run = navigate(scn, NavConfig(hidden_obstacles=3, time_limit=60.0))
    assert run["status"] == SUCCESS, (run["status"], run["reason"])
    assert run["min_clearance_m"] > 0.0


def test_a_maze_route_falls_back_to_the_grid_route_when_the_search_runs_out_of_time():
    # With a route budget far below what the two-way search needs over this whole maze, the grid route serves.
    scn = make_scenario("maze", 1)
    run = navigate(scn, NavConfig(time_limit=90.0, route_iterations=500))
    assert run["status"] == SUCCESS, (run["status"], run["reason"])
    assert run["global_sources"]["grid"] >= 1 and run["route_fallbacks"] >= run["global_sources"]["grid"]


def test_periodic_replans_are_stitched_on_and_do_not_slow_the_car():
    scn = make_scenario("clutter", 1)
    events = navigate(scn, NavConfig(replan_period=None, time_limit=40.0))
    periodic = navigate(scn, NavConfig(replan_period=1.0, time_limit=40.0))
    assert events["status"] == periodic["status"] == SUCCESS
    assert periodic["replans"] > events["replans"]
    assert periodic["time_s"] <= events["time_s"] * 1.05  # no dithering: about as fast as without


def test_an_unreachable_goal_ends_stuck_after_the_recoveries():
    scn = make_scenario("pocket", 1)
    data = scn.grid.data.copy()
    col, row = scn.grid.world_to_cell(scn.goal[0], scn.goal[1])
    ring = max(int(0.6 / scn.grid.resolution), 2)
    r0, r1, c0, c1 = int(row) - ring, int(row) + ring, int(col) - ring, int(col) + ring
    data[max(r0, 0):r1 + 1, max(c0, 0):c1 + 1] = 100
    data[max(r0, 0) + 1:r1, max(c0, 0) + 1:c1] = 0  # a closed box around the goal
    walled = dataclasses.replace(scn, grid=OccupancyGrid(data, scn.grid.resolution, scn.grid.origin))
    run = navigate(walled, NavConfig(time_limit=100.0))
    assert run["status"] == STUCK and run["recoveries"] >= 3 and run["time_s"] < 100.0


def test_tracker_distances_scale_with_the_car():
    small, big = get_vehicle("default"), get_vehicle("tpcap")
    a, b = PurePursuitParams.for_vehicle(small), PurePursuitParams.for_vehicle(big)
    ratio = big.min_turning_radius / small.min_turning_radius
    assert a.min_lookahead_dist == pytest.approx(PurePursuitParams().min_lookahead_dist, rel=1e-3)
    assert b.max_lookahead_dist == pytest.approx(a.max_lookahead_dist * ratio ** 0.5, rel=1e-3)
    assert b.regulated_linear_scaling_min_radius == pytest.approx(a.regulated_linear_scaling_min_radius * ratio,
                                                                  rel=1e-3)
    assert b.regulated_linear_scaling_min_speed > a.regulated_linear_scaling_min_speed


def test_a_yaw_tolerance_asked_is_met_at_the_end():
    scn = make_scenario("parking", 0)
    run = navigate(scn, NavConfig(goal_radius=0.25, goal_yaw_tolerance=0.25, time_limit=40.0))
    assert run["status"] == SUCCESS, (run["status"], run["reason"])
    _, x, y, theta = run["trajectory"][-1][:4]
    position, yaw = math.hypot(x - scn.goal[0], y - scn.goal[1]), abs(math.remainder(theta - scn.goal[2], math.tau))
    assert position <= 0.25 and yaw <= 0.25
    assert run["final_position_error_m"] == pytest.approx(position)
    assert run["final_yaw_error_rad"] == pytest.approx(yaw)


def test_after_the_warm_up_a_first_run_compiles_and_loads_no_kernel():
    # Loading the cycle's kernels once put some 20 ms of CPU into the first cycles of a process's first run:
    # after warm_up(), no compiled kernel of the package gains a signature during a run.
    script = ("import sys\n"
              "from numba.core.registry import CPUDispatcher\n"
              "from drlplan.nav.warmup import warm_up\n"
              "from drlplan.nav.runner import NavConfig, navigate\n"
              "from drlplan.world.scenarios import make_scenario\n"
              "def compiled():\n"
              "    return {f'{o.py_func.__module__}.{o.py_func.__qualname__}': len(o.signatures)\n"
              "            for n, m in list(sys.modules.items()) if n.startswith('drlplan')\n"
              "            for o in vars(m).values() if isinstance(o, CPUDispatcher)}\n"
              "warm_up()\n"
              "before = compiled()\n"
              "run = navigate(make_scenario('open', 1000, None, 'medium'), NavConfig(time_limit=10.0))\n"
              "after = compiled()\n"
              "print(run['status'], len(before), *sorted(k for k in after if after[k] != before.get(k, 0)))\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True,
                          env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    words = done.stdout.split()
    assert words[0] == "success" and int(words[1]) > 20  # the run arrived, and the kernels were seen
    assert words[2:] == []  # none compiled or loaded during the run


def test_a_local_replans_searches_share_one_budget():
    # The one-way search needs ~10 000 expansions into this pocket, a pose 1 m ahead of the car a handful.
    scn = make_scenario("pocket", 1)
    local = WindowPlanner(scn.vehicle, "hybrid-astar", max_iterations=2_000)
    x, y, th = scn.start
    ahead = np.array([x + math.cos(th), y + math.sin(th), th])
    path, target = local.plan_any(scn.grid, scn.start, [ahead])
    assert path is not None and (target == ahead).all() and local.expansions < 2_000
    path, target = local.plan_any(scn.grid, scn.start, [scn.goal, ahead])
    assert path is None and target is None  # the pocket used the whole budget: no second search
    assert 2_000 <= local.expansions < 2_100
    path, target = local.plan_any(scn.grid, scn.start, [scn.goal, ahead], patience=16)
    assert path is not None and np.allclose(target, scn.goal) and 2_000 < local.expansions <= 32_000


def test_local_replans_in_a_maze_without_a_map_keep_to_their_budget():
    scn = make_scenario("maze", 1)
    config = NavConfig(knowledge="none", time_limit=100.0)
    run = navigate(scn, config)
    assert run["status"] == SUCCESS, (run["status"], run["reason"])
    expansions = run["compute"]["local_plan_expansions"]
    assert expansions["count"] == run["replans"] >= 10
    assert expansions["p95"] <= config.local_iterations
    # Only plans from the car after failed ones (4x, 16x) or in the wide-window recovery (4x) get more.
    assert expansions["max"] <= 4 * 16 * config.local_iterations
