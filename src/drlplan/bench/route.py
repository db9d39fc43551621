"""``drlplan bench route``: the policy as a planner, rolled out from both ends and joined, against one end only.

    drlplan bench route --out DIR [--policy FILE] [--seeds 50] [--first-seed 1000] [--difficulty medium]

For every built-in scenario kind, ``--seeds`` scenarios (seeds from ``--first-seed``, not those of the
training pool) from their own start to their own goal: :func:`drlplan.rl.route.policy_route` with and
without the goal-side rollout, the policy on the simulator settings it was trained with. Reports the
success rate, the share of routes that were joined and the median route length and time. Writes
``DIR/route.json`` and ``DIR/route.md``.
"""

from __future__ import annotations

import time

import numpy as np

from drlplan.bench.common import versions, write_results
from drlplan.cli.args import ArgumentParser, positive_int
from drlplan.sim.config import SimConfig
from drlplan.rl.route import policy_route
from drlplan.rl.policy_file import load_default_policy, load_policy
from drlplan.world.scenarios import list_scenarios, make_scenario


def run(policy_name: str, seeds: int, first_seed: int, difficulty: str) -> list[dict]:
    policy = load_default_policy() if policy_name == "default" else load_policy(policy_name)
    config = SimConfig.resolve(policy.sim_config)
    rows = []
    for kind in list_scenarios():
        for seed in range(first_seed, first_seed + seeds):
            scn = make_scenario(kind, seed, config.car, difficulty)
            for both in (True, False):
                t0 = time.perf_counter()
                r = policy_route(scn.grid, scn.start, scn.goal, policy, config, bidirectional=both)
                rows.append({"kind": kind, "seed": seed, "bidirectional": both, "status": r.status,
                             "joined": r.joined, "length": r.length if r.status == "success" else None,
                             "steps": r.steps, "time_s": time.perf_counter() - t0})
    return rows


def summarise(rows: list[dict]) -> list[dict]:
    out = []
    for kind in dict.fromkeys(r["kind"] for r in rows):
        for both in (True, False):
            sel = [r for r in rows if r["kind"] == kind and r["bidirectional"] == both]
            ok = [r for r in sel if r["status"] == "success"]
            out.append({"kind": kind, "bidirectional": both, "cases": len(sel), "success": len(ok),
                        "joined": sum(r["joined"] for r in ok),
                        "median_length": float(np.median([r["length"] for r in ok])) if ok else None,
                        "median_time_ms": 1e3 * float(np.median([r["time_s"] for r in sel]))})
    return out


def table(summary: list[dict], command: str) -> str:
    """One row per scenario kind: the rollout from both ends beside the rollout from the start only."""
    lines = [f"Command: `{command}`", "",
             "| scenario | both ends: success | joined | median length | median time "
             "| start only: success | median length | median time |",
             "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for kind in dict.fromkeys(s["kind"] for s in summary):
        both, start = (next(s for s in summary if s["kind"] == kind and s["bidirectional"] == b) for b in (True, False))
        cells = []
        for s in (both, start):
            length = f"{s['median_length']:.2f} m" if s["median_length"] is not None else "—"
            joined = [str(s["joined"])] if s is both else []
            cells += [f"{s['success']}/{s['cases']}", *joined, length, f"{s['median_time_ms']:.1f} ms"]
        lines.append(f"| {kind} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; returns the exit code."""
    parser = ArgumentParser(prog="drlplan bench route", description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="output folder for route.json and route.md")
    parser.add_argument("--policy", default="default", help="policy file .npz (default: the shipped policy)")
    parser.add_argument("--seeds", type=positive_int, default=50, help="scenarios per kind")
    parser.add_argument("--first-seed", type=int, default=1000)
    parser.add_argument("--difficulty", default="medium", choices=("easy", "medium", "hard"))
    args = parser.parse_args(argv)
    rows = run(args.policy, args.seeds, args.first_seed, args.difficulty)
    summary = summarise(rows)
    command = "drlplan bench route" + ("" if args.policy == "default" else f" --policy {args.policy}")
    text = table(summary, command)
    write_results(args.out, "route", {"benchmark": "route", "policy": args.policy, "difficulty": args.difficulty,
                                      "summary": summary, "rows": rows, "versions": versions("numpy")}, text)
    print(text)
    return 0


if __name__ == "__main__":
    from drlplan.cli.process import configure_process  # as the drlplan command does

    configure_process()
    raise SystemExit(main())
