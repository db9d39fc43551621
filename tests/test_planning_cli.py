"""The plan verb's outcomes: the status of a search stopped at a limit, and no stale --csv after a failure."""

from __future__ import annotations

import json
import subprocess
import sys


def plan(*args):
    return subprocess.run([sys.executable, "-m", "drlplan", "plan", *map(str, args)], capture_output=True, text=True)


def test_a_plan_stopped_at_max_iterations_says_so_and_exits_1(tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text("max_iterations: 20\nmax_planning_time: 60\n")
    out = tmp_path / "plan.json"
    res = plan("--map", "builtin:pocket:0", "--planner", "hybrid-astar", "--params", params, "--out", out)
    assert res.returncode == 1, res.stderr
    doc = json.loads(out.read_text())
    assert doc["status"] == "max_iterations" and doc["stats"]["limit"] == "max_iterations"
    assert doc["stats"]["expansions"] == 20 and doc["path"] == []
    assert "max_iterations" in res.stdout.splitlines()[0]


def test_a_failed_plan_leaves_no_csv_of_an_earlier_run(tmp_path):
    out, csv = tmp_path / "plan.json", tmp_path / "path.csv"
    res = plan("--map", "builtin:pocket:1", "--out", out, "--csv", csv)
    assert res.returncode == 0 and csv.read_text().startswith("x,y,theta,direction")
    params = tmp_path / "params.yaml"
    params.write_text("max_iterations: 5\n")
    res = plan("--map", "builtin:pocket:1", "--params", params, "--out", out, "--csv", csv)
    assert res.returncode == 1 and json.loads(out.read_text())["status"] == "max_iterations"
    assert not csv.exists()
    assert f"no path, so no {csv}" in res.stdout


def test_bench_planners_results_carry_their_provenance(tmp_path):
    from drlplan.bench.planners import main

    assert main(["--suite", "pocket", "--cases", "1", "--repeats", "1", "--no-ompl", "--out", str(tmp_path)]) == 0
    doc = json.loads((tmp_path / "planners_pocket.json").read_text())
    assert set(doc["provenance"]) == {"commit", "host", "command", "date"}
    assert {r["group"] for r in doc["rows"]} == {"pocket", "open", "clutter"}
    assert all(r["status"] == "success" for r in doc["rows"])
    assert (tmp_path / "planners_pocket.md").read_text().startswith("Command: `drlplan bench planners --suite pocket")
