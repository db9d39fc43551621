"""Planning on maps as users have them: the lattice derived from the car, the heuristic that knows the car's
width, and limits that give the same answer on every run."""

from __future__ import annotations

import heapq
import math

import numpy as np
import pytest

from drlplan.errors import InputError
from drlplan.io.plan_file import plan_document
from drlplan.planning import HybridAStar, PlannerParams, TwoWayHybridAStar, warm_up
from drlplan.planning import search as core
from drlplan.planning.heuristics import inscribed_blocked, shut_narrow_cells
from drlplan.planning.lattice import (FINE_CELLS_PER_RADIUS, LONG_ROUTE_RADII, ROUTE_CELL_PER_RADIUS,
                                     ROUTE_ITERATION_SHARE, lattice_for)
from drlplan.planning.motion import default_primitive_length
from drlplan.vehicle import PRESETS, get_vehicle
from drlplan.world.grid import OccupancyGrid
from drlplan.world.scenarios import make_scenario

CAR = get_vehicle("default")
GRID_STRETCH = math.sqrt(4 - 2 * math.sqrt(2))


@pytest.fixture(autouse=True, scope="module")
def _compiled():
    warm_up()  # the plans' times below are of the search, not of compiling it


def boxed(width_m: float, height_m: float, res: float) -> np.ndarray:
    data = np.zeros((round(height_m / res), round(width_m / res)), dtype=np.int8)
    data[[0, -1], :] = data[:, [0, -1]] = 100
    return data


@pytest.mark.parametrize("name", sorted(PRESETS))
@pytest.mark.parametrize("res", [0.03, 0.1, 1.0])  # 1 m: MovingAI's cells, wider than the small car's turns
def test_the_lattice_follows_the_car_not_the_map(name, res):
    car = get_vehicle(name)
    radius = car.min_turning_radius
    grid = OccupancyGrid(boxed(12 * radius, 4 * radius, res), res)
    planner = HybridAStar(grid, car)
    fine = min(max(res, radius / FINE_CELLS_PER_RADIUS), ROUTE_CELL_PER_RADIUS * radius)
    assert planner.lattice.xy_resolution == pytest.approx(fine)
    assert planner.lattice.primitive_length < math.pi * radius / 2  # a turn of less than 90 degrees
    assert planner.lattice.angle_quantization_bins == 72
    assert planner.lattice.primitive_length == pytest.approx(default_primitive_length(radius, fine, 72))
    route = lattice_for(planner.params, radius, res, route=True)
    assert route.xy_resolution == pytest.approx(ROUTE_CELL_PER_RADIUS * radius)
    assert route.primitive_length == pytest.approx(default_primitive_length(radius, route.xy_resolution, 72))
    # the car turns a whole number of heading bins per primitive, and leaves its cell
    for lattice in (planner.lattice, route):
        turn = lattice.primitive_length / radius / (2 * math.pi / 72)
        assert turn == pytest.approx(round(turn)) and turn >= 1
        assert 2 * radius * math.sin(lattice.primitive_length / radius / 2) >= math.sqrt(2) * lattice.xy_resolution * 0.999


def test_a_long_route_searches_the_route_lattice_and_a_set_cell_is_kept():
    res = 0.05
    grid = OccupancyGrid(boxed(20.0, 3.0, res), res)
    start, goal = (1.0, 1.5, 0.0), (19.0, 1.5, 0.0)
    assert goal[0] - start[0] > LONG_ROUTE_RADII * CAR.min_turning_radius
    result = TwoWayHybridAStar(grid, CAR).plan(start, goal)
    assert result.success
    assert result.stats.lattice["xy_resolution"] == pytest.approx(ROUTE_CELL_PER_RADIUS * CAR.min_turning_radius)
    short = TwoWayHybridAStar(grid, CAR).plan(start, (5.0, 1.5, 0.0))
    assert short.success and short.stats.lattice["xy_resolution"] == pytest.approx(res)
    kept = TwoWayHybridAStar(grid, CAR, xy_resolution=0.1).plan(start, goal)
    assert kept.success and kept.stats.lattice["xy_resolution"] == pytest.approx(0.1)
    doc = plan_document(result, CAR, start, goal, PlannerParams())
    assert doc["params"]["xy_resolution"] is None
    assert doc["params"]["derived"] == pytest.approx(result.stats.lattice)


@pytest.mark.parametrize("seed", range(2))
def test_the_weighted_route_search_expands_far_less_for_a_path_within_its_factor(seed):
    rng = np.random.default_rng(seed)
    res = 0.05
    data = boxed(30.0, 30.0, res)
    for _ in range(120):  # blocks of 0.2-1.5 m, as on Nav2's 100by100 maps
        r, c = rng.integers(20, 580, 2)
        data[r:r + rng.integers(4, 30), c:c + rng.integers(4, 30)] = 100
    data[10:40, 10:40] = data[560:590, 560:590] = 0
    grid = OccupancyGrid(data, res)
    plain, weighted = (TwoWayHybridAStar(grid, CAR, route_heuristic_weight=w).plan((1.0, 1.0, 0.3), (28.5, 28.5, 2.0))
                       for w in (1.0, 1.05))
    assert plain.success and weighted.success
    for result in (plain, weighted):
        assert result.stats.lattice["xy_resolution"] == pytest.approx(ROUTE_CELL_PER_RADIUS * CAR.min_turning_radius)
    assert weighted.stats.expansions * 3 < plain.stats.expansions
    assert weighted.metrics["length"] <= 1.05 * plain.metrics["length"]


def test_the_fine_lattice_takes_over_when_the_route_lattice_spends_its_share():
    # a chicane of two walls with 0.4 m gaps: the route lattice's 0.18 m cells find no way through
    res = 0.05
    data = boxed(16.0, 3.0, res)
    data[:, 200:204] = data[:, 212:216] = 100
    data[28:36, 200:204] = data[5:13, 212:216] = 0
    grid = OccupancyGrid(data, res)
    result = TwoWayHybridAStar(grid, CAR, max_iterations=4000).plan((1.0, 1.5, 0.0), (14.5, 1.5, 0.0))
    assert result.stats.route.coarse_expansions == math.ceil(ROUTE_ITERATION_SHARE * 4000)
    assert result.stats.route.xy_resolution == pytest.approx(ROUTE_CELL_PER_RADIUS * CAR.min_turning_radius)
    assert result.stats.lattice["xy_resolution"] == pytest.approx(res)
    assert result.stats.expansions == 4000 and result.stats.limit == "max_iterations"


@pytest.mark.parametrize("override, name", [({"xy_resolution": 2.0}, "xy_resolution"),
                                            ({"primitive_length": 5.0}, "primitive_length")])
def test_a_lattice_that_makes_no_sense_for_the_car_is_refused(override, name):
    grid = OccupancyGrid(boxed(6.0, 4.0, 0.05), 0.05)
    with pytest.raises(InputError, match=name):
        HybridAStar(grid, CAR, **override)


def _wall_with_gap(gap_m: float, res: float = 0.05) -> OccupancyGrid:
    data = boxed(8.0, 6.0, res)
    wall = round(4.0 / res)
    data[:, wall:wall + 2] = 100
    lo = round(3.0 / res)
    data[lo:lo + round(gap_m / res), wall:wall + 2] = 0
    return OccupancyGrid(data, res)


@pytest.mark.parametrize("planner", [HybridAStar, TwoWayHybridAStar])
@pytest.mark.parametrize("gap, res", [(0.2, 0.05), (0.25, 0.05), (0.28, 0.02), (0.2, 0.1)])
def test_a_goal_behind_a_gap_narrower_than_the_car_is_refused_at_once(planner, gap, res):
    # the car is 0.30 m wide; 0.25 m and 0.28 m are gaps one cell narrower than it
    narrow = planner(_wall_with_gap(gap, res), CAR).plan((1.5, 3.0 + gap / 2, 0.0), (6.5, 3.0 + gap / 2, 0.0))
    assert narrow.status == "no_path" and narrow.stats.expansions == 0


@pytest.mark.parametrize("planner", [HybridAStar, TwoWayHybridAStar])
@pytest.mark.parametrize("gap, res", [(0.3, 0.05), (0.6, 0.05), (0.3, 0.1)])
def test_a_gap_as_wide_as_the_car_is_passed(planner, gap, res):
    assert planner(_wall_with_gap(gap, res), CAR).plan((1.5, 3.0 + gap / 2, 0.0), (6.5, 3.0 + gap / 2, 0.0)).success


@pytest.mark.parametrize("seed", range(4))
def test_the_refusal_never_shuts_a_cell_that_holds_a_clear_disc_centre(seed):
    """Brute force: random points of random maps whose distance to every obstacle square (and to the map's
    edge) is above the car's inscribed radius lie in cells the refusal keeps open; the gaps it shuts are
    ones the one-obstacle bound left open."""
    rng = np.random.default_rng(seed)
    res = (0.05, 0.1)[seed % 2]
    data = np.zeros((40, 50), dtype=np.int8)
    for _ in range(25):
        r, c = rng.integers(0, 40), rng.integers(0, 50)
        data[r:r + rng.integers(1, 4), c:c + rng.integers(1, 3)] = 100
    grid = OccupancyGrid(data, res)
    radius = 0.5 * CAR.width
    loose = inscribed_blocked(grid.distance_field.distance, res, radius, 0.5 * (math.sqrt(2) - 1)) | grid.obstacles
    shut = shut_narrow_cells(loose, grid.obstacles, grid.distance_field.distance, res, radius)
    assert (shut >= loose).all()
    rows, cols = np.nonzero(data)
    h, w = data.shape
    ring = [(r, c) for r in range(-1, h + 1) for c in range(-1, w + 1) if r in (-1, h) or c in (-1, w)]
    squares = np.array(list(zip(rows, cols)) + ring, dtype=float)  # (row, col) of every obstacle square
    points = rng.uniform([0, 0], [w, h], size=(20000, 2))  # (x, y) in cells
    dx = np.maximum(np.abs(points[:, None, 0] - (squares[None, :, 1] + 0.5)) - 0.5, 0.0)
    dy = np.maximum(np.abs(points[:, None, 1] - (squares[None, :, 0] + 0.5)) - 0.5, 0.0)
    clearance = np.sqrt(dx ** 2 + dy ** 2).min(axis=1) * res
    clear = points[clearance > radius].astype(int)
    assert len(clear) > 1000
    assert not shut[clear[:, 1], clear[:, 0]].any()


def _brute_force_costs(planner, goal) -> dict:
    """Search cost from every lattice state to ``goal`` along the planner's own primitives driven backwards
    from the goal (Dijkstra, footprint checked every centimetre): a feasible path's cost (turn and reverse
    penalties, no cusp penalty), no heuristic."""
    m, checker = planner.motion, planner.checker
    steps = np.linspace(0.0, 1.0, max(2, math.ceil(m.length / 0.01)) + 1)[1:]
    from drlplan.planning.motion import arc_offset

    moves = [arc_offset(k, -d * m.length * steps) for k, d in zip(m.curvature, m.direction)]
    p = planner.params
    prices = [m.length * (p.non_straight_penalty if k else 1.0) * (p.reverse_penalty if d < 0 else 1.0)
              for k, d in zip(m.curvature, m.direction)]
    cell, bins = planner.cell, planner.params.angle_quantization_bins

    def key(p):
        return (math.floor(p[0] / cell), math.floor(p[1] / cell), math.floor((p[2] + math.pi) / (2 * math.pi) * bins) % bins)

    best = {key(goal): (0.0, goal)}
    queue = [(0.0, goal)]
    done = {}
    while queue:
        cost, pose = heapq.heappop(queue)
        k = key(pose)
        if k in done:
            continue
        done[k] = (cost, pose)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        for move, price in zip(moves, prices):
            poses = np.column_stack([pose[0] + c * move[:, 0] - s * move[:, 1], pose[1] + s * move[:, 0] + c * move[:, 1],
                                     pose[2] + move[:, 2]])
            if checker.collides(poses).any():
                continue
            nxt = (float(poses[-1, 0]), float(poses[-1, 1]), math.remainder(float(poses[-1, 2]), 2 * math.pi))
            nk = key(nxt)
            if nk not in done and (nk not in best or best[nk][0] > cost + price):
                best[nk] = (cost + price, nxt)
                heapq.heappush(queue, (cost + price, nxt))
    return done


@pytest.mark.parametrize("seed", range(3))
def test_the_inflated_heuristic_stays_below_a_brute_force_cost(seed):
    """Wherever the car can go, the heuristic is finite (the inflation never blocks a place a footprint fits),
    and no higher than the brute-force cost, up to what a grid distance may overstate: 8-connected moves
    (up to ``sqrt(4 - 2 sqrt(2))`` = 1.082 times the straight line) between cell centres (half a diagonal
    from the points at either end). That slack is Nav2's too; removing it from the search's heuristic made
    the native suite's long routes take about 8 times more expansions."""
    rng = np.random.default_rng(seed)
    res = 0.1
    data = boxed(3.0, 2.4, res)
    for _ in range(3):
        r, c = rng.integers(3, data.shape[0] - 5), rng.integers(3, data.shape[1] - 5)
        data[r:r + rng.integers(1, 4), c:c + rng.integers(1, 4)] = 100
    grid = OccupancyGrid(data, res)
    planner = HybridAStar(grid, CAR, angle_quantization_bins=24, xy_resolution=0.2)
    poses = np.array([[x, y, 0.0] for x in np.arange(0.45, 2.6, 0.1) for y in np.arange(0.45, 2.0, 0.1)])
    free = poses[~planner.checker.collides(poses)]
    goal = tuple(float(v) for v in free[rng.integers(len(free))])
    costs = _brute_force_costs(planner, goal)
    assert len(costs) > 100  # the brute force reached much of the map
    state = planner._new_search(goal, goal)  # the search's own grid, settings and 2D table for this goal
    checked = 0
    for cost, pose in costs.values():
        h = core.heuristic(0, pose[0], pose[1], pose[2], state.wavefront.state, state.grid, state.settings)
        assert h <= GRID_STRETCH * (cost + math.sqrt(2) * planner.res2d) + 1e-9, (pose, h, cost)
        checked += 1
    assert checked == len(costs)


def test_iteration_limited_plans_are_the_same_on_every_run():
    scn = make_scenario("pocket", 0)
    runs = [HybridAStar(scn.grid, scn.vehicle, max_iterations=300, terminal_partial=True).plan(scn.start, scn.goal)
            for _ in range(3)]
    for run in runs:
        assert run.stats.limit == "max_iterations" and run.stats.expansions == 300
        assert run.status == runs[0].status == "max_iterations"
        assert np.array_equal(run.partial, runs[0].partial)
        for tree_a, tree_b in zip(run.trees, runs[0].trees):
            assert np.array_equal(tree_a, tree_b)
    clock = HybridAStar(scn.grid, scn.vehicle, max_planning_time=1e-9).plan(scn.start, scn.goal)
    assert clock.status == "timeout" and clock.stats.limit == "max_planning_time"


def test_default_iteration_limit_binds_before_the_clock():
    params = PlannerParams()
    # at 100k expansions per second (a loaded 2-core machine gives about that), the iterations run out first
    assert params.max_iterations / 100_000 < params.max_planning_time


def test_the_native_suite_plans_maps_at_their_own_resolution(shared_data):
    from drlplan.bench.planner_cases import MIN_SEPARATION, native_cases
    from drlplan.world.scenarios import validity_problem

    cases = list(native_cases(shared_data / "maps" / "ros", 2))
    groups = {group: grid.resolution for _, group, grid, *_ in cases}
    assert groups == {"100by100_10": 0.05, "100by100_15": 0.05, "100by100_20": 0.05, "warehouse": 0.03,
                      "depot": 0.05, "pythonrobotics-0.1m": pytest.approx(0.1)}
    for name, group, grid, car, start, goal, params in cases:
        assert params == {}  # default parameters only
        if group in ("warehouse", "depot"):
            assert math.dist(start[:2], goal[:2]) >= MIN_SEPARATION
            assert validity_problem(grid, car, start, goal) is None
        if group == "pythonrobotics-0.1m":
            assert car.name == "pythonrobotics" and start == (10.0, 10.0, math.radians(90))


def test_a_wide_car_gets_a_coarser_heuristic_grid_that_keeps_thin_walls_and_narrow_gaps_shut():
    car = get_vehicle("pythonrobotics")  # 2 m wide
    res = 0.1
    data = boxed(40.0, 20.0, res)
    data[:, 200] = 100  # a wall one cell thick at x = 20 m ...
    data[90:106, 200] = 0  # ... with a 1.6 m gap
    grid = OccupancyGrid(data, res)
    planner = TwoWayHybridAStar(grid, car)
    assert planner.res2d == pytest.approx(res * 4)  # 0.4 m cells: 0.4 inscribed radii
    result = planner.plan((8.0, 9.8, 0.0), (30.0, 9.8, 0.0))
    assert result.status == "no_path" and result.stats.expansions == 0
    data[84:112, 200] = 0  # a 2.8 m gap: open
    assert TwoWayHybridAStar(OccupancyGrid(data, res), car).plan((8.0, 9.8, 0.0), (30.0, 9.8, 0.0)).success
