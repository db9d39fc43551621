"""``drlplan bench planners``: one-way Hybrid A* against the two-way search, and against their peers.

Suites:

* ``pocket``: 20 seeded narrow-pocket scenarios (the paper's Table 1 setting), plus open and clutter
  scenarios to show what the two-way search costs where it is not needed;
* ``pythonrobotics``: the PythonRobotics HybridAStar demo (60 m box, two walls, its car);
* ``tpcap``: the 20 TPCAP parking cases, certified against the exact polygons (needs ``--data``);
* ``nav2``: seeded start/goal pairs on Nav2's 100by100 benchmark maps, planned on a 0.1 m grid (``--data``);
* ``native``: users' maps as they are, default parameters only: the 100by100 maps at their 0.05 m, the
  warehouse and depot maps with long pairs, the PythonRobotics scene at 0.1 m (see
  :mod:`drlplan.bench.planner_cases`; ``--data``).

The planners are built once per map and serve all its cases, as a planner server would. Times are the best
of two rounds of ``--repeats`` runs in a row of the same (deterministic) plan, on one thread, the planners'
order swapped between rounds (``--repeats 1``: one run each). The default is 3, except in the ``native``
suite: there each pair is planned once, so that no plan finds its goal's heuristic already grown by an
earlier run. With the ``ompl`` package installed, OMPL's AORRTC, RRT* and BIT* run the same cases with the
same footprint check.
Results: ``DIR/planners_SUITE.json`` (every run) and ``DIR/planners_SUITE.md`` (the tables).
"""

from __future__ import annotations

import math
import statistics
import time
from pathlib import Path

import numpy as np

from drlplan.bench.common import versions, write_results
from drlplan.bench.planner_cases import NAV2_MAPS, native_cases, pythonrobotics_case, seeded_pairs
from drlplan.bench.ompl_planners import OMPL_PLANNERS, ompl_available, plan_with_ompl
from drlplan.cli.args import ArgumentParser, positive_float, positive_int
from drlplan.errors import InputError
from drlplan.planning import HybridAStar, PlannerParams, TwoWayHybridAStar, warm_up
from drlplan.vehicle import get_vehicle

SUITES = ("pocket", "pythonrobotics", "tpcap", "nav2", "native")
DATA_SUITES = ("tpcap", "nav2", "native")
PLANNERS = {"hybrid-astar": HybridAStar, "two-way": TwoWayHybridAStar}
#: PythonRobotics plans on 2 m cells; we search on 1 m cells of a 0.25 m map.
PYTHONROBOTICS_PARAMS = {"xy_resolution": 1.0}


def _cases(suite: str, data: Path | None, count: int | None):
    """Yield ``(case_name, group, grid, vehicle, start, goal, params)``."""
    from drlplan.world.scenarios import make_scenario

    if suite == "pocket":
        total = count or 20
        groups = (("pocket", total), ("open", max(1, total // 4)), ("clutter", max(1, total // 4)))
        for name, n in groups:
            for seed in range(n):
                s = make_scenario(name, seed)
                yield f"{name}:{seed}", name, s.grid, s.vehicle, s.start, s.goal, {}
    elif suite == "pythonrobotics":
        grid, car, start, goal = pythonrobotics_case()
        yield "pythonrobotics", "pythonrobotics", grid, car, start, goal, PYTHONROBOTICS_PARAMS
    elif suite == "tpcap":
        from drlplan.world.loader import load_scenario

        folder = _data_folder(data, "parking/tpcap")
        paths = sorted(folder.glob("Case*.csv"), key=lambda p: int(p.stem[4:]))[:count]
        for path in paths:
            case = load_scenario(path)
            yield case.name, "tpcap", case.grid, case.vehicle, case.start, case.goal, {}
    elif suite == "nav2":
        yield from _nav2_cases(data, count or 100)
    elif suite == "native":
        yield from native_cases(_data_folder(data, "maps/ros"), count)
    else:
        raise InputError(f"unknown suite '{suite}'; choose from {', '.join(SUITES)}")


def _data_folder(data: Path | None, sub: str) -> Path:
    if data is None:
        raise InputError(f"this suite needs the data folder: pass --data DIR (with {sub} inside)")
    folder = Path(data) / sub
    if not folder.is_dir():
        raise InputError(f"{folder}: folder does not exist (pass --data DIR with {sub} inside)")
    return folder


def _nav2_cases(data: Path | None, count: int):
    from drlplan.world.grid import downsample
    from drlplan.world.ros_map import load_ros_map

    folder = _data_folder(data, "maps/ros")
    car = get_vehicle("default")
    for name in NAV2_MAPS:
        grid = downsample(load_ros_map(folder / f"{name}.yaml"), 2)
        for k, (start, goal) in enumerate(seeded_pairs(grid, car, count)):
            yield f"{name}:{k}", name, grid, car, start, goal, {"max_planning_time": 5.0}


def _run_ours(planners: list, start, goal, repeats: int) -> list[dict]:
    """Rows of both planners on one case. Each planner runs ``repeats`` times in a row (warm, as a replanning
    loop would; a sub-millisecond plan right after another planner's long search is slowed by cold caches),
    in two rounds with the order swapped, so that a burst of load elsewhere on the machine does not hit one
    planner only; each keeps its best time. One run (``repeats`` 1) is one plan each."""
    best, results = [math.inf] * len(planners), [None] * len(planners)
    for order in ([0, 1], [1, 0])[:1 if repeats == 1 else 2]:
        for k in order:
            for _ in range(repeats):
                t0 = time.perf_counter()
                results[k] = planners[k].plan(start, goal)
                best[k] = min(best[k], time.perf_counter() - t0)
    return [_row(planner.name, result, t, goal) for planner, result, t in zip(planners, results, best)]


def _row(name: str, result, best: float, goal) -> dict:
    row = {"planner": name, "status": result.status, "time_s": best,
           "expansions": result.stats.expansions, "candidates": result.stats.candidates,
           "expansions_per_s": result.stats.expansions / best if best > 0 else 0.0}
    if result.success:
        m = result.metrics
        end = result.path[-1]
        row.update(length=m["length"], cusps=m["cusps"], max_curvature=m["max_curvature"],
                   min_clearance=m.get("min_clearance"),
                   goal_error_m=math.hypot(end[0] - goal[0], end[1] - goal[1]),
                   goal_error_deg=abs(math.degrees(math.remainder(end[2] - goal[2], 2 * math.pi))))
    return row


def run_suite(suite: str, data: Path | None, repeats: int, count: int | None, with_ompl: bool,
              ompl_time: float) -> list[dict]:
    """Run every case of ``suite`` with both planners (and OMPL's when asked); one row per run."""
    rows = []
    built: dict = {}  # the planners of the current map (its cases come in a row)
    for case, group, grid, car, start, goal, params in _cases(suite, data, count):
        key = (id(grid), car, tuple(sorted(params.items())))
        if key not in built:
            built = {key: [cls(grid, car, PlannerParams(**params)) for cls in PLANNERS.values()]}
        for row in _run_ours(built[key], start, goal, repeats):
            rows.append({"case": case, "group": group, **row})
        if with_ompl:
            for name in OMPL_PLANNERS:
                rows.append({"case": case, "group": group,
                             **plan_with_ompl(name, grid, car, start, goal, ompl_time)})
        print(_progress(rows, case), flush=True)
    return rows


def _progress(rows: list[dict], case: str) -> str:
    parts = []
    for r in rows:
        if r["case"] != case:
            continue
        text = f"{r['planner']} {r['status']} {1e3 * r['time_s']:.1f} ms"
        if "expansions" in r:
            text += f" {r['expansions']} exp"
        if "length" in r:
            text += f" {r['length']:.1f} m"
        parts.append(text)
    return f"{case}: " + " | ".join(parts)


def _median(values):
    values = [v for v in values if v is not None and math.isfinite(v)]
    return statistics.median(values) if values else math.nan


def summarise(rows: list[dict]) -> tuple[str, dict]:
    """Markdown tables (per group: medians and one-way/two-way ratios) and the summary numbers."""
    groups = list(dict.fromkeys(r["group"] for r in rows))
    planners = list(dict.fromkeys(r["planner"] for r in rows))
    lines = ["| group | planner | cases | success | median time | mean time | p95 time | median expansions | "
             "median length | median cusps | expansions/s |", "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    summary = {}
    for group in groups:
        for planner in planners:
            sel = [r for r in rows if r["group"] == group and r["planner"] == planner]
            if not sel:
                continue
            ok = [r for r in sel if r["status"] == "success"]
            stats = {"cases": len(sel), "success": len(ok), "median_time_s": _median([r["time_s"] for r in sel]),
                     "mean_time_s": statistics.fmean(r["time_s"] for r in sel),
                     "p95_time_s": float(np.percentile([r["time_s"] for r in sel], 95)),
                     "median_expansions": _median([r.get("expansions") for r in sel]),
                     "median_length": _median([r.get("length") for r in ok]),
                     "median_cusps": _median([r.get("cusps") for r in ok]),
                     "expansions_per_s": _median([r.get("expansions_per_s") for r in sel])}
            summary[f"{group}/{planner}"] = stats
            exp = "" if math.isnan(stats["median_expansions"]) else f"{stats['median_expansions']:.0f}"
            eps = "" if math.isnan(stats["expansions_per_s"]) else f"{stats['expansions_per_s']:,.0f}"
            lines.append(f"| {group} | {planner} | {len(sel)} | {len(ok)}/{len(sel)} | "
                         f"{1e3 * stats['median_time_s']:.1f} ms | {1e3 * stats['mean_time_s']:.1f} ms | "
                         f"{1e3 * stats['p95_time_s']:.1f} ms | {exp} | "
                         f"{stats['median_length']:.2f} | {stats['median_cusps']:.0f} | {eps} |")
        one = {r["case"]: r for r in rows if r["group"] == group and r["planner"] == "hybrid-astar"}
        two = {r["case"]: r for r in rows if r["group"] == group and r["planner"] == "two-way"}
        common = [c for c in one if c in two]
        if common:
            summary[f"{group}/ratio"] = {
                "median_expansion_ratio": _median([one[c]["expansions"] / max(two[c]["expansions"], 1)
                                                   for c in common]),
                "median_time_ratio": _median([one[c]["time_s"] / two[c]["time_s"] for c in common]),
                "worst_time_ratio_two_over_one": max(two[c]["time_s"] / one[c]["time_s"] for c in common)}
    text = "\n".join(lines)
    ratio_lines = ["", "| group | one-way / two-way expansions (median) | one-way / two-way time (median) | "
                   "worst two-way / one-way time |", "|---|---:|---:|---:|"]
    for group in groups:
        r = summary.get(f"{group}/ratio")
        if r:
            ratio_lines.append(f"| {group} | {r['median_expansion_ratio']:.2f}x | {r['median_time_ratio']:.2f}x | "
                               f"{r['worst_time_ratio_two_over_one']:.2f}x |")
    return text + "\n" + "\n".join(ratio_lines), summary


def per_case_table(rows: list[dict]) -> str:
    """One line per case: expansions and time of both planners and their ratios."""
    lines = ["| case | one-way expansions | two-way expansions | ratio | one-way ms | two-way ms | ratio |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    cases = list(dict.fromkeys(r["case"] for r in rows))
    for case in cases:
        one = next((r for r in rows if r["case"] == case and r["planner"] == "hybrid-astar"), None)
        two = next((r for r in rows if r["case"] == case and r["planner"] == "two-way"), None)
        if one and two:
            lines.append(f"| {case} | {one['expansions']} | {two['expansions']} | "
                         f"{one['expansions'] / max(two['expansions'], 1):.1f}x | {1e3 * one['time_s']:.1f} | "
                         f"{1e3 * two['time_s']:.1f} | {one['time_s'] / two['time_s']:.1f}x |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``drlplan bench planners``."""
    parser = ArgumentParser(prog="drlplan bench planners", description=__doc__.splitlines()[0])
    parser.add_argument("--suite", default="pocket", choices=SUITES + ("all",))
    parser.add_argument("--data", type=Path, default=None, help="data folder (maps/ros, parking/tpcap inside)")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    parser.add_argument("--repeats", type=positive_int, default=None,
                        help="runs in a row per planner and round (two rounds); the best time is kept "
                             "(default 3; 1 in the native suite)")
    parser.add_argument("--cases", "--pairs", dest="cases", type=positive_int, default=None,
                        help="limit the number of cases (start / goal pairs) per group")
    parser.add_argument("--no-ompl", action="store_true", help="skip OMPL's planners even when installed")
    parser.add_argument("--ompl-time", type=positive_float, default=0.1, help="seconds given to each OMPL planner")
    args = parser.parse_args(argv)
    _pin_threads()
    warm_up()
    suites = SUITES if args.suite == "all" else (args.suite,)
    for suite in suites:
        if suite in DATA_SUITES and args.data is None and args.suite == "all":
            continue
        repeats = args.repeats or (1 if suite == "native" else 3)
        rows = run_suite(suite, args.data, repeats, args.cases, ompl_available() and not args.no_ompl,
                         args.ompl_time)
        table, summary = summarise(rows)
        command = "drlplan bench planners --suite " + suite + (" --data DATA" if suite in DATA_SUITES else "") \
            + (f" --pairs {args.cases}" if args.cases else "")
        md = f"Command: `{command}`\n\n{table}\n"
        if suite == "pocket":
            md += "\nPer case:\n\n" + per_case_table([r for r in rows if r["group"] == "pocket"]) + "\n"
        print("\n" + md)
        write_results(args.out, f"planners_{suite}", {"suite": suite, "rows": rows, "summary": summary,
                                                      "repeats": repeats, "threads": 1,
                                                      "versions": versions("numpy", "numba", "ompl", "drlplan")},
                      md.rstrip("\n"))
    return 0


def _pin_threads() -> None:
    """One thread for numba's parallel kernels, so the timings are of one core."""
    import numba

    numba.set_num_threads(1)


