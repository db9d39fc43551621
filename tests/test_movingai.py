"""MovingAI .map / .scen loading."""

from __future__ import annotations

import pytest

from drlplan.errors import InputError
from drlplan.world.movingai import load_movingai_map, load_movingai_scen

TINY = "type octile\nheight 3\nwidth 4\nmap\n@...\n.T..\n...G\n"


def test_berlin_map_and_scenarios(data_dir):
    grid = load_movingai_map(data_dir / "movingai/Berlin_0_256.map", resolution=2.0)
    assert (grid.width, grid.height, grid.resolution) == (256, 256, 2.0)
    tasks = load_movingai_scen(data_dir / "movingai/Berlin_0_256.map.scen")
    assert len(tasks) > 100
    for task in tasks[:200]:
        for x, y in (task.start_xy(grid), task.goal_xy(grid)):
            col, row = grid.world_to_cell(x, y)
            assert not grid.obstacles[row, col], "scenario endpoints must be on passable cells"


def test_rows_are_flipped_and_terrain_decoded(tmp_path):
    path = tmp_path / "tiny.map"
    path.write_text(TINY)
    grid = load_movingai_map(path)
    # top-left '@' is the last row of the data (row 0 is the bottom); 'T' blocks; 'G' passes
    assert grid.data.tolist() == [[0, 0, 0, 0], [0, 100, 0, 0], [100, 0, 0, 0]]


@pytest.mark.parametrize("text, match", [
    ("type octile\nheight 3\nwidth 4\n", "header must have 4 lines"),
    ("type octile\nheight x\nwidth 4\nmap\n", "line 2 must be 'height N'"),
    ("type octile\nheight 3\nwidth 0\nmap\n", "line 3 must be 'width N'"),
    ("type octile\nheight 3\nwidth 4\nmapp\n@...\n....\n....\n", "line 4 must be 'map'"),
    ("type octile\nheight 3\nwidth 4\nmap\n@...\n...\n....\n", r"map row 1 \(line 6\) has 3 characters"),
    ("type octile\nheight 3\nwidth 4\nmap\n@...\n....\n", "height 3 but the file has 2 map rows"),
    ("type octile\nheight 3\nwidth 4\nmap\n@...\n..x.\n....\n", "unknown terrain 'x' at row 1, column 2"),
])
def test_malformed_map_names_the_problem(tmp_path, text, match):
    path = tmp_path / "bad.map"
    path.write_text(text)
    with pytest.raises(InputError, match=match) as err:
        load_movingai_map(path)
    assert "bad.map" in str(err.value)


def test_scen_errors(tmp_path):
    path = tmp_path / "bad.scen"
    path.write_text("version 1\n0\tm.map\t4\t3\t9\t0\t1\t1\t2.0\n")
    with pytest.raises(InputError, match=r"line 2: start \(9, 0\) outside"):
        load_movingai_scen(path)
    path.write_text("version 2\n")
    with pytest.raises(InputError, match="version 1"):
        load_movingai_scen(path)


def test_every_shared_movingai_map(shared_data):
    for path in sorted((shared_data / "maps/movingai").glob("*.map")):
        grid = load_movingai_map(path)
        tasks = load_movingai_scen(path.with_name(path.name + ".scen"))
        assert tasks and all(t.map_name == path.name for t in tasks)
        assert grid.counts()["occupied"] > 0
