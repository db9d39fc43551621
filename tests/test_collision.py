"""Collision checks against a simple shapely reference; the fast check is never optimistic."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from drlplan.vehicle import get_vehicle
from drlplan.world.collision import FootprintChecker, exact_collides_cells, exact_collides_polygons
from drlplan.world.grid import OccupancyGrid
from drlplan.world.tpcap import load_tpcap


def random_grid(seed=0, shape=(60, 80), density=0.03, res=0.05):
    rng = np.random.default_rng(seed)
    data = np.where(rng.random(shape) < density, 100, 0).astype(np.int8)
    return OccupancyGrid(data, res, (-1.0, 0.5, 0.0))


def reference_cells(grid, car, poses):
    rows, cols = np.nonzero(grid.obstacles)
    x0 = grid.origin[0] + cols * grid.resolution
    y0 = grid.origin[1] + rows * grid.resolution
    union = shapely.union_all(shapely.box(x0, y0, x0 + grid.resolution, y0 + grid.resolution))
    border = shapely.box(*np.array(grid.extent)[[0, 2, 1, 3]])
    out = []
    for x, y, th in poses:
        rect = shapely.Polygon(car.footprint(x, y, th))
        out.append(bool(rect.intersects(union) or not border.contains_properly(rect)))
    return np.array(out)


def random_poses(grid, n, seed):
    rng = np.random.default_rng(seed)
    xmin, xmax, ymin, ymax = grid.extent
    return np.column_stack([rng.uniform(xmin, xmax, n), rng.uniform(ymin, ymax, n), rng.uniform(-np.pi, np.pi, n)])


def test_exact_cells_matches_shapely():
    grid = random_grid(density=0.004)
    car = get_vehicle("default")
    poses = random_poses(grid, 1500, 1)
    got = exact_collides_cells(grid, car, poses)
    assert np.array_equal(got, reference_cells(grid, car, poses))
    assert 0.1 < got.mean() < 0.9  # both outcomes exercised


def test_fast_check_is_exact_with_fallback_and_conservative_without():
    grid = random_grid(seed=3, density=0.01)
    car = get_vehicle("default")
    poses = random_poses(grid, 4000, 2)
    exact = exact_collides_cells(grid, car, poses)
    assert np.array_equal(FootprintChecker(grid, car).collides(poses), exact)
    discs_only = FootprintChecker(grid, car, exact_fallback=False).collides(poses)
    assert not np.any(exact & ~discs_only), "the disc test said free where the car collides"
    assert discs_only.sum() > exact.sum()  # it is conservative, so it flags some free poses


def test_clearance_is_a_lower_bound():
    grid = random_grid(seed=4, density=0.005)
    car = get_vehicle("default")
    poses = random_poses(grid, 300, 5)
    lower = FootprintChecker(grid, car).clearance(poses)
    rows, cols = np.nonzero(grid.obstacles)
    x0 = grid.origin[0] + cols * grid.resolution
    y0 = grid.origin[1] + rows * grid.resolution
    union = shapely.union_all(shapely.box(x0, y0, x0 + grid.resolution, y0 + grid.resolution))
    border = shapely.box(*np.array(grid.extent)[[0, 2, 1, 3]]).exterior
    for (x, y, th), low in zip(poses, lower):
        rect = shapely.Polygon(car.footprint(x, y, th))
        true = min(rect.distance(union), rect.distance(border)) if border.disjoint(rect) else 0.0
        assert low <= true + 1e-9


def test_polygons_match_shapely(data_dir):
    case = load_tpcap(data_dir / "tpcap/Case19.csv")
    car = get_vehicle("tpcap")
    union = shapely.union_all([shapely.Polygon(p) for p in case.polygons])
    xmin, xmax, ymin, ymax = case.bounds(0.0)
    rng = np.random.default_rng(7)
    poses = np.column_stack([rng.uniform(xmin, xmax, 2000), rng.uniform(ymin, ymax, 2000),
                             rng.uniform(-np.pi, np.pi, 2000)])
    got = exact_collides_polygons(case.polygons, car, poses)
    expected = np.array([shapely.Polygon(car.footprint(*p)).intersects(union) for p in poses])
    assert np.array_equal(got, expected)
    assert 50 < got.sum() < len(got) - 50  # both outcomes exercised


def test_start_and_goal_of_tpcap_cases_are_free(data_dir):
    car = get_vehicle("tpcap")
    for name in ("Case1", "Case14", "Case19"):
        case = load_tpcap(data_dir / f"tpcap/{name}.csv")
        assert not exact_collides_polygons(case.polygons, car, [case.start, case.goal]).any(), name


@pytest.mark.parametrize("pose, hit", [((1.0, 1.0, 0.0), False), ((0.05, 1.0, 0.0), True), ((1.0, 1.0, 1.0), False)])
def test_map_border_is_an_obstacle(pose, hit):
    grid = OccupancyGrid(np.zeros((40, 40), dtype=np.int8), 0.05)
    car = get_vehicle("default")
    assert bool(exact_collides_cells(grid, car, [pose])[0]) is hit
    assert bool(FootprintChecker(grid, car).collides([pose])[0]) is hit
