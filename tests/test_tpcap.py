"""TPCAP parking cases: exact polygons, recentring without precision loss, conservative rasterisation."""

from __future__ import annotations

from decimal import Decimal

import numpy as np
import pytest
import shapely

from drlplan.errors import InputError
from drlplan.world.tpcap import load_tpcap


def test_case1_poses_and_polygons(data_dir):
    case = load_tpcap(data_dir / "tpcap/Case1.csv")
    assert case.offset == (0, 0)
    assert case.start == pytest.approx((-16.0199004975124, -13.5074626865672, 0.200398553825878), abs=0)
    assert [len(p) for p in case.polygons] == [4, 4, 4]
    assert case.polygons[0][0].tolist() == [-27.4772772205217, -20.1206970670547]


def test_far_case_is_recentred_exactly(data_dir):
    path = data_dir / "tpcap/Case14.csv"
    fields = [Decimal(f) for f in path.read_text().strip().split(",")]
    case = load_tpcap(path)
    assert case.offset == (4508927529, -5511483895)
    assert max(np.abs(np.vstack(case.polygons)).max(), abs(case.start[0]), abs(case.goal[1])) < 100
    # each recentred number equals the file's digits minus the integer offset, to the last float64 bit
    assert case.goal[0] == float(fields[3] - case.offset[0])
    assert case.goal[1] == float(fields[4] - case.offset[1])
    m = int(fields[6])
    first_vertex = fields[7 + m:9 + m]
    assert case.polygons[0][0].tolist() == [float(first_vertex[0] - case.offset[0]),
                                            float(first_vertex[1] - case.offset[1])]


def test_rasterisation_never_misses_a_polygon(data_dir):
    case = load_tpcap(data_dir / "tpcap/Case19.csv")  # non-convex polygons
    grid = case.grid(resolution=0.25)
    union = shapely.union_all([shapely.Polygon(p) for p in case.polygons])
    col, row = np.meshgrid(np.arange(grid.width), np.arange(grid.height))
    x0 = grid.origin[0] + col.ravel() * grid.resolution
    y0 = grid.origin[1] + row.ravel() * grid.resolution
    cells = shapely.box(x0, y0, x0 + grid.resolution, y0 + grid.resolution)
    expected = shapely.intersects(cells, union).reshape(grid.height, grid.width)
    assert np.array_equal(grid.data == 100, expected)
    assert grid.polygons is not None and len(grid.polygons) == len(case.polygons)


@pytest.mark.parametrize("text, match", [
    ("1,2,3,4,5,6,1,4,0,0,1,0,1,1", "1 obstacles with 4 vertices need 16 numbers, found 14"),
    ("1,2,3,4,5,6,2,4", "says 2 obstacles but has only 1 vertex counts"),
    ("1,2,3,4,5,6,1.5,4", "obstacle count"),
    ("1,2,3,4,5,6,1,2,0,0,1,1", "vertex count >= 3"),
    ("1,2,nan,4,5,6,0", "NaN or infinite"),
    ("1,2,3,4,5,six,0", "'six' is not a number"),
    ("1,2,3", "at least 7 numbers"),
])
def test_bad_case_files(tmp_path, text, match):
    path = tmp_path / "CaseX.csv"
    path.write_text(text)
    with pytest.raises(InputError, match=match) as err:
        load_tpcap(path)
    assert "CaseX.csv" in str(err.value) and "\n" not in str(err.value)


def test_all_twenty_cases(shared_data):
    paths = sorted((shared_data / "parking/tpcap").glob("Case*.csv"))
    assert len(paths) == 20
    for path in paths:
        case = load_tpcap(path)
        grid = case.grid()
        assert all(abs(v) < 1e4 for v in case.start[:2] + case.goal[:2])
        assert grid.contains(case.start[0], case.start[1]) and grid.contains(case.goal[0], case.goal[1])
