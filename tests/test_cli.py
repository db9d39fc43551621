"""The command line as a user runs it: real files in, files and one-line errors out."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from drlplan.cli import main


def run(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "drlplan", *map(str, args)], capture_output=True, text=True)


def test_map_info_json(data_dir, capsys):
    assert main(["map", "info", str(data_dir / "ros/testmap.yaml"), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert {k: info[k] for k in ("width", "height", "resolution", "origin")} == \
        {"width": 10, "height": 10, "resolution": 0.1, "origin": [2.0, 3.0, 1.0]}
    assert (info["occupied"], info["free"], info["unknown"]) == (29, 71, 0)


@pytest.mark.parametrize("name, extra, size", [
    ("movingai/Berlin_0_256.map", [], (256, 256)),
    ("tpcap/Case1.csv", ["--resolution", "0.2"], None),
    ("ros/testmap.png", ["--resolution", "0.1"], (10, 10)),
])
def test_map_info_other_formats(data_dir, capsys, name, extra, size):
    assert main(["map", "info", str(data_dir / name), "--json", *extra]) == 0
    info = json.loads(capsys.readouterr().out)
    if size:
        assert (info["width"], info["height"]) == size
    assert info["occupied"] + info["free"] + info["unknown"] == info["width"] * info["height"]


def test_map_convert_and_show(data_dir, tmp_path):
    out = tmp_path / "berlin.yaml"
    assert main(["map", "convert", str(data_dir / "movingai/Berlin_0_256.map"), str(out)]) == 0
    assert main(["map", "info", str(out), "--json"]) == 0
    png = tmp_path / "m.png"
    assert main(["map", "show", str(data_dir / "tpcap/Case14.csv"), "--out", str(png)]) == 0
    assert Image.open(png).size[0] > 100


def test_convert_round_trip_keeps_cells(data_dir, tmp_path):
    from drlplan.world.loader import load_map

    out = tmp_path / "c.yaml"
    assert main(["map", "convert", str(data_dir / "tpcap/Case19.csv"), str(out)]) == 0
    assert np.array_equal(load_map(out).data, load_map(data_dir / "tpcap/Case19.csv").data)


def test_missing_image_exit_2_one_line(data_dir):
    res = run("map", "info", data_dir / "ros/empty_room.yaml")
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "empty.pgm" in lines[0] and "Traceback" not in res.stderr


@pytest.mark.parametrize("args, words", [
    (["map", "info", "nowhere.yaml"], ["nowhere.yaml", "does not exist"]),
    (["map", "info", "map.xyz"], ["unknown map type"]),
    (["map", "info", "builtin:nope"], ["unknown scenario"]),
    (["map", "info", "builtin:pocket:x"], ["seed must be an integer"]),
])
def test_bad_input_exit_2(args, words):
    res = run(*args)
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr and len(res.stderr.strip().splitlines()) == 1
    for word in words:
        assert word in res.stderr


def test_bad_resolution_is_rejected():
    res = run("map", "info", "x.map", "--resolution", "-1")
    assert res.returncode == 2 and "positive" in res.stderr
