"""``drlplan navigate``: a short run per knowledge mode, exit codes, bad input, determinism."""

from __future__ import annotations

import json

import pytest

from drlplan.cli import main

WALL_CLOCK = ("compute",)


def _run(tmp_path, *extra, name="run.json"):
    out = tmp_path / name
    code = main(["navigate", "--map", "builtin:clutter:1", "--out", str(out), *extra])
    return code, (json.loads(out.read_text()) if out.exists() else None)


@pytest.mark.parametrize("knowledge", ["full", "none"])
def test_a_run_per_knowledge_mode_reaches_the_goal(tmp_path, knowledge):
    code, run = _run(tmp_path, "--map-knowledge", knowledge, "--time-limit", "40")
    assert code == 0 and run["status"] == "success"
    for key in ("time_s", "distance_m", "min_clearance_m", "replans", "global_sources", "trajectory",
                "cross_track_rms_m"):
        assert key in run
    assert set(run["compute"]["cycle_ms"]) >= {"p50", "p95", "p99", "max"} and run["compute"]["cpu_s"] > 0
    assert len(run["trajectory"][0]) == 6 and run["config"]["knowledge"] == knowledge
    assert run["global_sources"]["policy"] >= 1  # the default global route is the policy's


def test_a_run_out_of_time_exits_1_and_still_writes_its_record(tmp_path):
    code, run = _run(tmp_path, "--time-limit", "1", "--global", "search")
    assert code == 1 and run["status"] == "timeout" and run["time_s"] == pytest.approx(1.0)


def test_same_seed_same_record_apart_from_wall_clock(tmp_path):
    args = ("--hidden-obstacles", "2", "--appearing-obstacles", "1", "--seed", "3", "--time-limit", "30")
    _, a = _run(tmp_path, *args, name="a.json")
    _, b = _run(tmp_path, *args, name="b.json")
    for key in WALL_CLOCK:
        a.pop(key), b.pop(key)
    assert a == b


@pytest.mark.parametrize("extra, message", [
    (("--start", "100", "1", "0"), "outside the map"),
    (("--goal", "0.02", "0.02", "0"), "touches an obstacle"),
    (("--start", "nan", "1", "0"), "finite"),
    (("--vehicle", "tpcap"), "trained for vehicle"),
    (("--plot", "run.xyz"), "pictures are written as"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, extra, message):
    code, run = _run(tmp_path, *extra)
    err = capsys.readouterr().err.strip()
    assert code == 2 and run is None and message in err and len(err.splitlines()) == 1


def test_a_negative_time_limit_is_refused_by_the_parser(tmp_path, capsys):
    with pytest.raises(SystemExit) as stop:
        _run(tmp_path, "--time-limit", "-3")
    assert stop.value.code == 2 and "--time-limit" in capsys.readouterr().err
