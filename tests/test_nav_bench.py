"""``drlplan bench nav`` on a tiny suite, and pictures of a run."""

from __future__ import annotations

import json

from drlplan.bench.nav import cases, summarise, table
from drlplan.cli import main
from drlplan.nav.cylinders import cylinder_world


def test_bench_nav_writes_a_row_per_arm(tmp_path):
    code = main(["bench", "nav", "--out", str(tmp_path), "--cases", "1", "--suites", "cylinders",
                 "--arms", "policy,search-stack", "--time-limit", "30"])
    assert code == 0
    doc = json.loads((tmp_path / "nav.json").read_text())
    assert [s["arm"] for s in doc["summary"]] == ["policy", "search-stack"]
    stack = doc["summary"][1]
    assert stack["cases"] == 1 and stack["success"] + stack["collision"] + stack["timeout"] + stack["stuck"] == 1
    assert stack["collision"] == 0 and stack["cycle_cpu_p99_ms"] > 0
    assert "| cylinders | search-stack |" in (tmp_path / "nav.md").read_text()


def test_cylinder_worlds_are_seeded_and_valid():
    a, b, c = cylinder_world(3), cylinder_world(3), cylinder_world(4)
    assert (a.grid.data == b.grid.data).all() and not (a.grid.data == c.grid.data).all()
    assert abs(((a.goal[0] - a.start[0]) ** 2 + (a.goal[1] - a.start[1]) ** 2) ** 0.5 - 10.0) < 1e-9
    assert (a.grid.data > 0).mean() > 0.03  # dense


def test_navigate_draws_a_plot_and_a_gif(tmp_path):
    out = tmp_path / "run.json"
    code = main(["navigate", "--map", "builtin:pocket:1", "--global", "search", "--time-limit", "3",
                 "--out", str(out), "--plot", str(tmp_path / "run.png"), "--gif", str(tmp_path / "run.gif")])
    assert code == 1  # 3 s is not enough: a timeout, still drawn
    assert (tmp_path / "run.png").read_bytes()[:4] == b"\x89PNG"
    assert (tmp_path / "run.gif").read_bytes()[:3] == b"GIF"


def test_the_pose_suite_asks_the_final_pose_tolerance_and_reports_the_errors(tmp_path):
    suite = cases("pose", 1, 1000, tmp_path)
    assert len(suite) == len(cases("kinds", 1, 1000, tmp_path))
    assert all(o == {"knowledge": "full", "goal_radius": 0.25, "goal_yaw_tolerance": 0.25} for _, _, o in suite)
    common = {"suite": "pose", "arm": "search-stack", "seed": 1, "reference_m": 5.0, "max_speed": 1.0,
              "goal_radius": 0.25, "goal_yaw_tolerance": 0.25, "distance_m": 5.0, "time_s": 6.0, "cpu_s": 0.1,
              "min_clearance_m": 0.1, "cross_track_rms_m": 0.01, "route_fallbacks": 0,
              "compute": {"cycle_cpu_ms": {"p99": 1.0}, "local_plan_ms": {"p95": 9.0},
                          "local_plan_cpu_ms": {"p95": 8.0}, "local_plan_expansions": {"p95": 300},
                          "route_ms": {}}}
    rows = [{**common, "case": "maze/hard", "status": "success", "final_position_error_m": 0.2,
             "final_yaw_error_rad": 0.1},
            {**common, "case": "maze/medium", "status": "success", "final_position_error_m": 0.1,
             "final_yaw_error_rad": 0.2},
            {**common, "case": "pocket/hard", "status": "timeout", "final_position_error_m": 3.0,
             "final_yaw_error_rad": 3.0}]
    [summary] = summarise(rows)
    assert summary["success_by_kind"] == {"maze": [2, 2], "pocket": [0, 1]}
    assert summary["final_position_error_m"]["max"] == 0.2 and summary["final_yaw_error_rad"]["max"] == 0.2
    text = table([summary])
    assert "| pose | search-stack | 2/2 | 0/1 |" in text
    assert "| pose | search-stack | 2/3 | 0.25 / 0.25 | 0.195 / 0.200 | 0.195 / 0.200 |" in text
