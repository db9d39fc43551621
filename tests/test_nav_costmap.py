"""The costmap: scan marking and clearing against a brute-force reference, and its windowed distance field
against SciPy's exact transform."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage

from drlplan.errors import InputError
from drlplan.nav.costmap import (CLEARED, HIT_DEPTH, MARKED, UNSEEN, Costmap, CostmapParams, distance_window_nb,
                                 hidden_obstacles, lidar_geometry)
from drlplan.planning import make_planner
from drlplan.sim.lidar import cast_rays
from drlplan.world.distance_field import DistanceField
from drlplan.world.grid import OccupancyGrid
from drlplan.world.scenarios import make_scenario


def _world(seed: int = 0, size: int = 60, density: float = 0.04) -> OccupancyGrid:
    rng = np.random.default_rng(seed)
    data = np.where(rng.random((size, size)) < density, 100, 0).astype(np.int8)
    grown = ndimage.binary_dilation(data > 0) & (rng.random((size, size)) < 0.5)  # ragged clumps
    data[grown] = 100
    data[25:35, 25:35] = 0  # room for the sensor
    return OccupancyGrid(data, 0.05, (-1.0, 0.5, 0.0))


def _reference_update(cm: Costmap, pose, ranges) -> tuple[np.ndarray, np.ndarray]:
    """observed and lethal after one scan, cell by cell: every ray clears each cell square its segment meets
    (slab test), then each echo marks the cell a hair past it."""
    lid, res = cm.lidar, cm.world.resolution
    ox, oy = cm.world.origin[:2]
    observed, lethal = cm.layers.observed.copy(), cm.lethal.copy()
    static = cm.layers.static
    x, y, th = pose
    sx, sy = x + lid.offset * math.cos(th), y + lid.offset * math.sin(th)
    h, w = observed.shape
    rows, cols = np.mgrid[0:h, 0:w]
    lo_x, lo_y = ox + cols * res, oy + rows * res
    hi_x, hi_y = lo_x + res, lo_y + res
    directions = [(math.cos(th + a), math.sin(th + a)) for a in 2 * math.pi * np.arange(len(ranges)) / len(ranges)]
    for (dx, dy), r in zip(directions, ranges):
        if r <= 0:
            continue
        length = min(r - HIT_DEPTH if r < lid.max_range else r, lid.raytrace_range)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = [((lo - s) / d, (hi - s) / d) if d != 0 else None for lo, hi, s, d in
                 ((lo_x, hi_x, sx, dx), (lo_y, hi_y, sy, dy))]
        enter, leave = np.zeros((h, w)), np.full((h, w), length)
        for (lo, hi, s, d), tt in zip(((lo_x, hi_x, sx, dx), (lo_y, hi_y, sy, dy)), t):
            if tt is None:
                inside = (s >= lo) & (s <= hi)
                leave = np.where(inside, leave, -1.0)
            else:
                enter = np.maximum(enter, np.minimum(*tt))
                leave = np.minimum(leave, np.maximum(*tt))
        crossed = enter <= leave
        observed[crossed] = CLEARED
        lethal[crossed] = static[crossed]
    for (dx, dy), r in zip(directions, ranges):
        if 0 < r < min(lid.max_range, lid.obstacle_range):
            c = math.floor((sx + (r + HIT_DEPTH) * dx - ox) / res)
            rr = math.floor((sy + (r + HIT_DEPTH) * dy - oy) / res)
            if 0 <= rr < h and 0 <= c < w:
                observed[rr, c] = MARKED
                lethal[rr, c] = True
    return observed, lethal


def _random_poses(rng, n):
    return np.column_stack([rng.uniform(0.25, 0.7, n), rng.uniform(1.75, 2.2, n), rng.uniform(-math.pi, math.pi, n)])


@pytest.mark.parametrize("knowledge", ["none", "full"])
def test_scan_update_matches_the_cell_by_cell_reference(knowledge):
    world = _world()
    lidar = lidar_geometry(72, 1.2, 0.1, CostmapParams(obstacle_max_range=1.0))
    hidden = hidden_obstacles(world, 5, np.random.default_rng(0)) if knowledge == "full" else None
    cm = Costmap(world, knowledge, lidar=lidar, hidden=hidden)
    rng = np.random.default_rng(1)
    poses = _random_poses(rng, 6)
    scans = cast_rays(world, poses, 72, 1.2, 0.1)
    dropped = scans.copy()
    dropped[0, ::7] = 1.2  # some beams without echo (through obstacles): they only clear
    for pose, ranges in zip(poses, dropped):
        want_observed, want_lethal = _reference_update(cm, pose, ranges)
        before = cm.lethal.copy()
        changed = cm.update(pose, ranges)
        np.testing.assert_array_equal(cm.layers.observed, want_observed)
        np.testing.assert_array_equal(cm.lethal, want_lethal)
        assert changed == np.count_nonzero(before != want_lethal)
    # Noise-free scans mark only true obstacles and clear only free cells.
    cm = Costmap(world, knowledge, lidar=lidar, hidden=hidden)
    for pose, ranges in zip(poses, scans):
        cm.update(pose, ranges)
    assert not (world.obstacles & (cm.layers.observed == CLEARED)).any()
    assert world.obstacles[cm.layers.observed == MARKED].all()
    assert (cm.layers.observed == MARKED).sum() > 20 and (cm.layers.observed == UNSEEN).any()
    if hidden is not None:  # the hidden obstacles the lidar saw are back in the costmap
        assert (cm.lethal & hidden).any() and not (cm.layers.static & hidden).any()


def test_clearing_removes_an_obstacle_that_left_but_never_a_static_one():
    world = _world(seed=2)
    lidar = lidar_geometry(180, 1.0, 0.0)
    cm = Costmap(world, "full", lidar=lidar)
    pose = (0.5, 2.0, 0.3)
    ghost_free = OccupancyGrid(np.zeros_like(world.data), world.resolution, world.origin)
    # A reading as if a thing stood 0.4 m ahead, then the true (empty) world: the mark is cleared again.
    ranges = cast_rays(ghost_free, [pose], 180, 1.0)[0]
    ranges[0] = 0.4
    cm.update(pose, ranges)
    c, r = world.world_to_cell(pose[0] + 0.401 * math.cos(0.3), pose[1] + 0.401 * math.sin(0.3))
    assert cm.lethal[r, c] and not world.obstacles[r, c]
    cm.update(pose, cast_rays(ghost_free, [pose], 180, 1.0)[0])
    assert not cm.lethal[r, c]
    # Rays through static obstacles (an empty world's scan) leave the robot's map as it was.
    np.testing.assert_array_equal(cm.lethal, world.obstacles)


def _capped_reference(lethal: np.ndarray, res: float, cap: float) -> np.ndarray:
    grid = OccupancyGrid(np.where(lethal, 100, 0).astype(np.int8), res)
    return np.minimum(DistanceField.from_grid(grid).distance, cap)


@pytest.mark.parametrize("cap", [0.3, 1.0, math.inf])
def test_windowed_distance_field_is_exact(cap):
    rng = np.random.default_rng(3)
    h, w, res = 70, 90, 0.05
    lethal = rng.random((h, w)) < 0.01
    dist = np.empty((h, w))
    grow = 0 if math.isinf(cap) else math.ceil(cap / res)
    distance_window_nb(lethal, dist, 0, h - 1, 0, w - 1, grow, res, cap)
    np.testing.assert_allclose(dist, _capped_reference(lethal, res, cap), rtol=0, atol=1e-12)
    for _ in range(12):  # flip a few cells in a small box, update the window only
        r0, c0 = rng.integers(0, h - 5), rng.integers(0, w - 5)
        box = (slice(r0, r0 + 5), slice(c0, c0 + 5))
        lethal[box] = rng.random((5, 5)) < 0.5
        if math.isinf(cap):
            distance_window_nb(lethal, dist, 0, h - 1, 0, w - 1, 0, res, cap)
        else:
            distance_window_nb(lethal, dist, r0, r0 + 4, c0, c0 + 4, grow, res, cap)
        np.testing.assert_allclose(dist, _capped_reference(lethal, res, cap), rtol=0, atol=1e-12)


def test_empty_costmap_measures_the_border():
    world = OccupancyGrid(np.zeros((40, 30), dtype=np.int8), 0.1)
    cm = Costmap(world, "none", lidar=lidar_geometry(8, 2.0, 0.0), params=CostmapParams(distance_cap=None))
    np.testing.assert_allclose(cm.distance, DistanceField.from_grid(world).distance, atol=1e-12)


def test_costmap_grid_plans_like_the_true_map_when_the_map_is_known():
    scn = make_scenario("parking", 1)
    cm = Costmap(scn.grid, "full", lidar=lidar_geometry(360, 10.0, 0.2))
    grid = cm.grid()
    np.testing.assert_array_equal(grid.obstacles, scn.grid.obstacles)
    assert grid.distance_field is not None and grid.distance_field.distance.max() <= 2.0
    result = make_planner("two-way", grid, scn.vehicle).plan(scn.start, scn.goal)
    assert result.success


def test_bad_knowledge_and_hidden_masks_are_refused():
    world = _world()
    lidar = lidar_geometry(8, 1.0, 0.0)
    with pytest.raises(InputError, match="map knowledge"):
        Costmap(world, "partial", lidar=lidar)
    with pytest.raises(InputError, match="hidden"):
        Costmap(world, "full", lidar=lidar, hidden=np.zeros((3, 3), dtype=bool))
    with pytest.raises(InputError, match="distance_cap"):
        CostmapParams(distance_cap=-1.0)


def test_near_lethal_reads_what_the_distance_field_says_without_refreshing_it():
    rng = np.random.default_rng(3)
    data = np.zeros((60, 80), dtype=np.int8)
    data[rng.random(data.shape) < 0.03] = 100
    world = OccupancyGrid(data, 0.05, (-1.0, 2.0, 0.0))
    costmap = Costmap(world, "full", lidar=lidar_geometry(36, 3.0, 0.0))
    points = np.column_stack([rng.uniform(-1.2, 3.2, 5000), rng.uniform(1.8, 5.2, 5000)])
    for clearance in (0.04, 0.12, 0.3):
        expected = world.distance_field.at(points[:, 0], points[:, 1]) < clearance
        assert np.array_equal(costmap.near_lethal(points, clearance), expected)
