"""``drlplan bench nav``: the navigation stack in closed loop against the policy driving alone.

    drlplan bench nav --out DIR [--cases 5] [--first-seed 1000] [--suites kinds,none,pose,nav2,cylinders]
                      [--arms policy,search-stack,paper-stack,one-way] [--time-limit 100]

Arms: ``policy`` (the shipped policy driving alone on its own lidar view, as it was trained), ``search-stack``
(global route by the two-way search, local two-way search, Regulated Pure Pursuit), ``paper-stack`` (the
policy's route, local two-way search, RPP: the paper's system) and ``one-way`` (the paper's stack with a
one-way Hybrid A* as local planner: the ablation). Suites, ``--cases`` seeded held-out cases each (seeds from
``--first-seed``): ``kinds`` (every built-in scenario kind, medium and hard, full map), ``none`` (the same
with ``--map-knowledge none``), ``pose`` (the same cases on the full map with a final-pose tolerance asked:
goal radius 0.25 m and yaw tolerance 0.25 rad; stack arms only, as the policy has no heading goal), ``nav2``
(Nav2 maps with 2 hidden and 2 appearing obstacles, seeded start and goal pairs) and ``cylinders`` (dense
cylinder worlds, no map, start and goal 10 m apart, 1 m goal radius, 100 s). Per suite and arm: success /
collision / timeout / stuck (and success per scenario kind), median time to goal, SPL, least clearance,
cross-track RMS, cycle and local-plan compute (CPU time), route time per source and CPU-seconds per metre;
for suites that ask a yaw tolerance, the final position and heading errors of the runs that arrived (p95,
max). Writes ``DIR/nav.json`` and ``DIR/nav.md``.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from drlplan.bench.common import write_results
from drlplan.cli.args import positive_float, positive_int
from drlplan.nav.cylinders import cylinder_world
from drlplan.nav.route import GridRoute, SearchRoute
from drlplan.nav.runner import SUCCESS, NavConfig, navigate
from drlplan.nav.warmup import warm_up
from drlplan.rl.policy_file import load_default_policy
from drlplan.sim.config import SimConfig
from drlplan.sim.simulator import NavSim
from drlplan.vehicle import get_vehicle
from drlplan.world.ros_map import load_ros_map
from drlplan.world.scenarios import (DIFFICULTIES, Scenario, list_scenarios, make_scenario, validity_problem)

ARMS = ("policy", "search-stack", "paper-stack", "one-way")
SUITES = ("kinds", "none", "pose", "nav2", "cylinders")
#: The final-pose tolerance the ``pose`` suite asks (m, rad): the issue's "within 0.25 m / 0.25 rad".
POSE_TOLERANCE = {"goal_radius": 0.25, "goal_yaw_tolerance": 0.25}
NAV2_MAPS = ("tb3_sandbox.yaml", "depot_speed.yaml")
STATUSES = ("success", "collision", "timeout", "stuck")


def nav2_case(path: Path, seed: int) -> Scenario:
    """A seeded start / goal pair 4 to 10 m apart on a Nav2 map, for the default car."""
    grid, car = load_ros_map(path), get_vehicle("default")
    rng = np.random.default_rng(seed)
    x0, x1, y0, y1 = grid.extent
    free = np.argwhere(~grid.obstacles)
    for _ in range(2000):
        poses = []
        for row, col in free[rng.integers(len(free), size=2)]:
            x, y = grid.cell_center(col, row)
            poses.append((float(x), float(y), float(rng.uniform(-math.pi, math.pi))))
        a, b = poses
        if 4.0 <= math.dist(a[:2], b[:2]) <= 10.0 and validity_problem(grid, car, a, b) is None:
            return Scenario(path.stem, grid, a, b, car, seed, None)
    raise RuntimeError(f"{path}: no valid start / goal pair for seed {seed}")


def cases(suite: str, count: int, first_seed: int, maps_dir: Path) -> list[tuple[str, Scenario, dict]]:
    """``(label, scenario, NavConfig overrides)`` of a suite."""
    seeds = range(first_seed, first_seed + count)
    if suite in ("kinds", "none", "pose"):
        overrides = {"knowledge": "none"} if suite == "none" else {"knowledge": "full"}
        if suite == "pose":
            overrides.update(POSE_TOLERANCE)
        return [(f"{kind}/{level}", make_scenario(kind, seed, None, level), overrides)
                for kind in list_scenarios() for level in DIFFICULTIES[1:] for seed in seeds]
    if suite == "nav2":
        return [(name, nav2_case(maps_dir / name, seed), {"hidden_obstacles": 2, "appearing_obstacles": 2})
                for name in NAV2_MAPS for seed in seeds]
    return [("cylinders", cylinder_world(seed), {"knowledge": "none", "goal_radius": 1.0})
            for seed in seeds]


def policy_alone(scn: Scenario, policy, goal_radius: float, time_limit: float) -> dict:
    """The policy driving alone from the start to the goal on the simulator settings it was trained with."""
    cfg = SimConfig.resolve(policy.sim_config, goal_radius=goal_radius,
                            max_steps=int(math.ceil(time_limit / policy.sim_config.get("dt", 0.1))) + 1)
    sim = NavSim(1, cfg, scenarios=[scn])
    sim.seed([0])
    obs = sim.place([0], np.asarray(scn.start)[None], np.asarray(scn.goal)[None], [0])
    cpu0, status, steps = time.process_time(), "timeout", 0
    for steps in range(1, int(round(time_limit / cfg.dt)) + 1):
        obs = sim.step(np.asarray(policy(obs), dtype=np.float64).reshape(1, 2)).obs
        if sim.collided[0]:
            status = "collision"
            break
        if sim.reached[0]:
            status = "success"
            break
    return {"status": status, "time_s": steps * cfg.dt, "distance_m": float(sim.distance[0]),
            "cpu_s": time.process_time() - cpu0}


def reference_length(scn: Scenario) -> float:
    """The shortest known drivable length: the two-way search on the true map (the grid route if it fails)."""
    route = SearchRoute(scn.vehicle, max_planning_time=5.0).plan(scn.grid, scn.start, scn.goal)
    if route is None:
        route = GridRoute(scn.vehicle).plan(scn.grid, scn.start, scn.goal)
    return float(np.hypot(*np.diff(route[:, :2], axis=0).T).sum()) if route is not None else math.nan


def run_arm(arm: str, scn: Scenario, overrides: dict, policy, time_limit: float) -> dict:
    goal_radius = overrides.get("goal_radius", NavConfig.goal_radius)
    if arm == "policy":
        return policy_alone(scn, policy, goal_radius, time_limit)
    config = NavConfig(global_planner="search" if arm == "search-stack" else "policy",
                       local_planner="hybrid-astar" if arm == "one-way" else "two-way",
                       time_limit=time_limit, seed=scn.seed or 0, **overrides)
    run = navigate(scn, config, policy=policy)
    run.pop("trajectory")
    run["cpu_s"] = run["compute"]["cpu_s"]
    return run


def summarise(rows: list[dict]) -> list[dict]:
    out = []
    for suite in dict.fromkeys(r["suite"] for r in rows):
        for arm in dict.fromkeys(r["arm"] for r in rows if r["suite"] == suite):
            sel = [r for r in rows if r["suite"] == suite and r["arm"] == arm]
            ok = [r for r in sel if r["status"] == SUCCESS]
            stack = [r for r in sel if "compute" in r]

            def median(values):
                values = [v for v in values if v is not None and not math.isnan(v)]
                return float(np.median(values)) if values else None

            def worst(values):
                values = [v for v in values if v is not None]
                return float(max(values)) if values else None

            spl = [(r["status"] == SUCCESS) * r["reference_m"] / max(r["reference_m"], r["distance_m"])
                   for r in sel if not math.isnan(r["reference_m"])]
            routes: dict[str, list[float]] = {}
            for r in stack:
                for source, pct in r["compute"]["route_ms"].items():
                    if pct["p50"] is not None:
                        routes.setdefault(source, []).append(pct["p50"])
            metres = sum(r["distance_m"] for r in sel)
            kinds: dict[str, list[int]] = {}
            for r in sel:
                tally = kinds.setdefault(r["case"].split("/")[0], [0, 0])
                tally[0] += r["status"] == SUCCESS
                tally[1] += 1
            arrived = [r for r in ok if "final_yaw_error_rad" in r]  # the stack arms' runs
            out.append({
                "suite": suite, "arm": arm, "cases": len(sel),
                **{status: sum(r["status"] == status for r in sel) for status in STATUSES},
                "median_time_s": median([r["time_s"] for r in ok]),
                "time_vs_reference": median([r["time_s"] / (r["reference_m"] / r["max_speed"]) for r in ok]),
                "spl": float(np.mean(spl)) if spl else None,
                "min_clearance_m": min((r["min_clearance_m"] for r in stack), default=None),
                "cross_track_rms_m": median([r["cross_track_rms_m"] for r in stack]),
                "cycle_cpu_p99_ms": median([r["compute"]["cycle_cpu_ms"]["p99"] for r in stack]),
                "cycle_cpu_p99_worst_ms": worst([r["compute"]["cycle_cpu_ms"]["p99"] for r in stack]),
                "local_plan_cpu_p95_ms": median([r["compute"]["local_plan_cpu_ms"]["p95"] for r in stack]),
                "local_plan_cpu_p95_worst_ms": worst([r["compute"]["local_plan_cpu_ms"]["p95"] for r in stack]),
                "local_plan_expansions_p95": median([r["compute"]["local_plan_expansions"]["p95"] for r in stack]),
                "local_plan_expansions_p95_worst": worst([r["compute"]["local_plan_expansions"]["p95"] for r in stack]),
                "local_plan_p95_ms": median([r["compute"]["local_plan_ms"]["p95"] for r in stack]),
                "local_plan_p95_worst_ms": worst([r["compute"]["local_plan_ms"]["p95"] for r in stack]),
                "route_p50_ms": {k: median(v) for k, v in routes.items()},
                "fallbacks": sum(r.get("route_fallbacks", 0) for r in stack),
                "cpu_s_per_m": sum(r["cpu_s"] for r in sel) / metres if metres > 0 else None,
                "success_by_kind": kinds,
                "goal_radius": sel[0]["goal_radius"],
                "goal_yaw_tolerance": sel[0]["goal_yaw_tolerance"],
                "final_position_error_m": _p95_max([r["final_position_error_m"] for r in arrived]),
                "final_yaw_error_rad": _p95_max([r["final_yaw_error_rad"] for r in arrived]),
            })
    return out


def _p95_max(values: list[float]) -> dict | None:
    return {"p95": float(np.percentile(values, 95)), "max": float(max(values))} if values else None


def _fmt(value, digits: int = 2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def table(summary: list[dict]) -> str:
    lines = ["| suite | arm | cases | success | collision | timeout | stuck | time (s) | time / ref | SPL | "
             "min clear (m) | xtrack RMS (m) | cycle p99 (ms CPU) | local plan p95 (ms CPU) | route p50 (ms) | "
             "CPU-s / m |", "|---|---|" + "---:|" * 14]
    for s in summary:
        routes = ", ".join(f"{k} {v:.0f}" for k, v in s["route_p50_ms"].items() if v is not None) or "-"
        lines.append(f"| {s['suite']} | {s['arm']} | {s['cases']} | {s['success']} | {s['collision']} | "
                     f"{s['timeout']} | {s['stuck']} | {_fmt(s['median_time_s'], 1)} | "
                     f"{_fmt(s['time_vs_reference'])} | {_fmt(s['spl'])} | {_fmt(s['min_clearance_m'], 3)} | "
                     f"{_fmt(s['cross_track_rms_m'], 3)} | {_fmt(s['cycle_cpu_p99_ms'])} "
                     f"({_fmt(s['cycle_cpu_p99_worst_ms'])}) | {_fmt(s['local_plan_cpu_p95_ms'], 1)} "
                     f"({_fmt(s['local_plan_cpu_p95_worst_ms'], 0)}) | {routes} | {_fmt(s['cpu_s_per_m'], 3)} |")
    lines += ["", "Compute: median over the runs of each run's percentile (worst run in brackets), in the "
              "thread's CPU time, which other work on the machine does not inflate (the wall-clock figures are "
              "in the JSON). Time / ref: "
              "time to goal over the reference path's length (the two-way search on the true map) at top "
              "speed; a goal radius of 1 m ends runs before the reference does. The policy alone needs no "
              "map, so its rows repeat across knowledge modes."]
    lines += ["", "Success by scenario kind (map, for the Nav2 suite):", "",
              "| suite | arm | " + " | ".join(_kinds(summary)) + " |", "|---|---|" + "---:|" * len(_kinds(summary))]
    for s in summary:
        cells = [f"{s['success_by_kind'][k][0]}/{s['success_by_kind'][k][1]}" if k in s["success_by_kind"] else ""
                 for k in _kinds(summary)]
        lines.append(f"| {s['suite']} | {s['arm']} | " + " | ".join(cells) + " |")
    posed = [s for s in summary if s["goal_yaw_tolerance"] is not None]
    if posed:
        lines += ["", "Final pose of the runs that arrived, where a yaw tolerance was asked:", "",
                  "| suite | arm | arrived | tolerance (m / rad) | position error p95 / max (m) | "
                  "yaw error p95 / max (rad) |", "|---|---|---:|---:|---:|---:|"]
        for s in posed:
            pos, yaw = s["final_position_error_m"] or {}, s["final_yaw_error_rad"] or {}
            lines.append(f"| {s['suite']} | {s['arm']} | {s['success']}/{s['cases']} | "
                         f"{_fmt(s['goal_radius'])} / {_fmt(s['goal_yaw_tolerance'])} | "
                         f"{_fmt(pos.get('p95'), 3)} / {_fmt(pos.get('max'), 3)} | "
                         f"{_fmt(yaw.get('p95'), 3)} / {_fmt(yaw.get('max'), 3)} |")
    return "\n".join(lines)


def _kinds(summary: list[dict]) -> list[str]:
    return list(dict.fromkeys(k for s in summary for k in s["success_by_kind"]))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="drlplan bench nav", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--cases", type=positive_int, default=5, help="cases per scenario kind and level, map or suite")
    p.add_argument("--first-seed", type=int, default=1000, help="first seed (held out from training)")
    p.add_argument("--suites", default=",".join(SUITES), help="comma-separated: " + ", ".join(SUITES))
    p.add_argument("--arms", default=",".join(ARMS), help="comma-separated: " + ", ".join(ARMS))
    p.add_argument("--time-limit", type=positive_float, default=100.0, help="s per run")
    p.add_argument("--maps", default="tests/data/ros", help="folder of the Nav2 maps " + ", ".join(NAV2_MAPS))
    args = p.parse_args(argv)
    suites, arms = args.suites.split(","), args.arms.split(",")
    for name, chosen, known in (("suite", suites, SUITES), ("arm", arms, ARMS)):
        bad = [c for c in chosen if c not in known]
        if bad:
            p.error(f"unknown {name} {', '.join(bad)}; choose from {', '.join(known)}")
    policy = load_default_policy()
    warm_up()  # compile the stack's kernels first, so that the first run's cycles are timed like the others
    rows = []
    for suite in suites:
        for label, scn, overrides in cases(suite, args.cases, args.first_seed, Path(args.maps)):
            ref = reference_length(scn)
            tolerance = {"goal_radius": overrides.get("goal_radius", NavConfig.goal_radius),
                         "goal_yaw_tolerance": overrides.get("goal_yaw_tolerance")}
            for arm in arms:
                if arm == "policy" and tolerance["goal_yaw_tolerance"] is not None:
                    continue  # the policy alone has no heading goal
                run = run_arm(arm, scn, overrides, policy, args.time_limit)
                rows.append({"suite": suite, "case": label, "seed": scn.seed, "arm": arm, "reference_m": ref,
                             "max_speed": scn.vehicle.max_speed, **tolerance, **run})
                print(f"{suite:9s} {label:18s} {scn.seed:5d} {arm:12s} {run['status']:9s} {run['time_s']:6.1f} s",
                      flush=True)
    summary = summarise(rows)
    text = table(summary)
    write_results(args.out, "nav", {"cases": args.cases, "first_seed": args.first_seed, "summary": summary,
                                    "runs": rows}, text)
    print(text)
    return 0
