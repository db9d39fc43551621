"""Rebuild the Benchmarks section of README.md from benchmarks/results/*.md (run after `make bench`)."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
START, END = "<!-- benchmarks:start -->", "<!-- benchmarks:end -->"
#: How the seed tables name the arms of `drlplan bench train`.
ARM_NAMES = {"sb3": "SB3", "sac": "our SAC", "parallel": "PSAC parallel only", "psac": "PSAC"}

#: The README's tables, one per benchmark (the training benchmark has two: SB3 against PSAC, and the ablation),
#: each made by the command in its intro. Earlier runs are in docs/benchmark-notes.md.
SECTIONS = [
    ("geometry.md", "**Geometry** — `drlplan bench geometry`: Reeds-Shepp / Dubins lengths for 100,000 random "
                    "pairs against OMPL's C++ called per pair from Python, in the same run."),
    ("maps.md", "**Maps** — `drlplan bench maps --data DATA`: loading and distance field (target: warehouse "
                "< 0.5 s)."),
    ("planners_pocket.md", "**Narrow pocket, the paper's Table 1** — `drlplan bench planners --suite pocket`: 20 "
                           "seeded pocket scenarios plus open and clutter ones. The paper reports 3152 vs 845 "
                           "expansions (3.7x) and 45 vs 12 ms (3.75x) on a Jetson Nano."),
    ("planners_pythonrobotics.md", "**PythonRobotics demo** — `drlplan bench planners --suite pythonrobotics` "
                                   "(searched on 1 m cells of a 0.25 m map; PythonRobotics itself searches 2 m "
                                   "cells). OMPL's planners get 0.1 s each with the same footprint check, called "
                                   "from Python."),
    ("planners_tpcap.md", "**TPCAP parking** — `drlplan bench planners --suite tpcap --data DATA`: the 20 cases, "
                          "certified against the exact polygons."),
    ("planners_nav2.md", "**Nav2 benchmark maps** — `drlplan bench planners --suite nav2 --data DATA --repeats 1 "
                         "--no-ompl`: 100 seeded valid start/goal pairs (random headings) per map, the default "
                         "robot, planned on the maps downsampled to 0.1 m (conservatively), 5 s limit, one run "
                         "each."),
    ("planners_native.md", "**Maps at their own resolution** — `drlplan bench planners --suite native --data "
                           "DATA`: default parameters only."),
    ("nav_kinds.md", "**Navigation, closed loop** — `drlplan bench nav --cases 5 --suites kinds,none` (not run by "
                     "`make bench`: about 5 minutes): the policy alone, the search-only stack, the paper's stack "
                     "(policy route + local two-way search + tracker) and the one-way local planner as ablation, "
                     "on held-out seeded cases of every scenario kind (medium and hard, 5 seeds each), with the "
                     "true map (`kinds`) and with none (`none`: the robot maps with its lidar). What it shows: "
                     "the paper's stack arrives as often as the search-only one and never touches anything, "
                     "where the policy alone collides in about half the cases; it costs what the search-only stack "
                     "costs per metre (its policy route about what a global search costs here), so the paper's "
                     "'less computing resources' holds for the policy alone (5-29x less CPU per metre, the profile "
                     "below), not for the stack that makes it safe."),
    ("nav_worlds.md", "The same arms on cylinder worlds (robot starts with no map, dense cylinders, 10 m apart, 1 m "
                      "goal radius, 100 s) and Nav2 maps with 2 hidden and 2 appearing obstacles — `drlplan bench "
                      "nav --cases 50 --suites cylinders,nav2`:"),
    ("nav_pose.md", "Final pose with a heading asked (0.25 m / 0.25 rad) on the kinds cases — `drlplan bench nav "
                    "--cases 5 --suites pose --arms search-stack,paper-stack,one-way`:"),
    ("profile.md", "**Compute per decision, policy against search** (the paper's claim) — `drlplan profile --out "
                   "benchmarks/results --nav-results benchmarks/results/nav_kinds.json "
                   "benchmarks/results/nav_worlds.json`: one thread, batch 1; the per-metre rows come from the "
                   "bench nav results above:"),
    ("route.md", "**The policy as a planner** — `drlplan bench route`: the shipped policy rolled out from the "
                 "start only, or from both ends and joined where the halves meet (`drlplan.rl.route`), on 50 "
                 "held-out scenarios of each kind, medium difficulty."),
    ("sim.md", "**Simulator** — `drlplan bench sim`: env-steps/s of the array simulator against Gymnasium's "
               "`SyncVectorEnv` over N copies of `drlplan/Nav-v0` (which itself runs on the same compiled "
               "kernel), and lidar ranges against a brute-force ray/square reference."),
    ("sac_pendulum.md", "**SAC on Pendulum-v1** — `drlplan bench sac-pendulum --threads 2` (not run by `make "
                        "bench`: about 10 minutes): RL-Zoo settings, 20k steps, 3 seeds, SB3's SAC in the same "
                        "run, torch on both cores."),
    ("train_rr1_128_rerun_seed*.json", "**Training: SB3 against PSAC** — `drlplan bench train --arms sb3 psac "
                                       "--minutes 6 --eval-minutes 0.25 --set replay_ratio=0.0078125 --set "
                                       "seed=S --out benchmarks/results` for S = 0..4 (not run by `make bench`: "
                                       "an hour), wall-clock to 90 % evaluation success on the default task:"),
    ("train_rr1_128_ablation_seed*.json", "**Training: the PSAC ablation** — the same with `--arms parallel "
                                          "psac`: the parallel collector only against full PSAC (parallel + "
                                          "bidirectional), both arms in one run per seed:"),
]


def _minutes(row: dict) -> float:
    """Minutes to 90 % success, or infinity for a run that did not get there within its cap."""
    return math.inf if row["minutes_to_90"] is None else row["minutes_to_90"]


def _shown(minutes: float, cap: float) -> str:
    return f"not within {cap:g}" if math.isinf(minutes) else f"{minutes:.2f}"


def _ratio(base: float, other: float, cap: float) -> str:
    if math.isinf(other):
        return "-"
    return f"> {cap / other:.1f}x" if math.isinf(base) else f"{base / other:.2f}x"


def seed_table(pattern: str) -> str:
    """One row per seed of two-arm ``bench train`` runs (``pattern`` matches their JSON files; the first arm is
    the baseline): each arm's minutes and env steps to 90 % success, their ratio, and the medians (a run that
    hit its cap counts as slower than every run that did not)."""
    runs = sorted((json.loads(p.read_text()) for p in RESULTS.glob(pattern)), key=lambda run: run["config"]["seed"])
    arms = [r["arm"] for r in runs[0]["rows"]]
    base, other = (ARM_NAMES[a] for a in arms)
    lines = [f"| seed | {base}: minutes to 90 % (env steps) | {other}: minutes to 90 % (env steps) | "
             f"{base} / {other} |", "|---:|---:|---:|---:|"]
    times: dict[str, list[float]] = {arm: [] for arm in arms}
    cap = 0.0
    for run in runs:
        rows = {r["arm"]: r for r in run["rows"]}
        cap = run["minutes_cap"]
        cells = []
        for arm in arms:
            row = rows[arm]
            times[arm].append(_minutes(row))
            best = "" if row["minutes_to_90"] is not None else f", best {100 * row['best_success']:.1f} %"
            cells.append(f"{_shown(_minutes(row), cap)} ({row['env_steps']:,}{best})")
        lines.append(f"| {run['config']['seed']} | {cells[0]} | {cells[1]} | "
                     f"{_ratio(times[arms[0]][-1], times[arms[1]][-1], cap)} |")
    medians = [sorted(t)[len(t) // 2] if len(t) % 2 else math.nan for t in times.values()]
    if not any(math.isnan(m) for m in medians):
        lines.append(f"| median | {_shown(medians[0], cap)} | {_shown(medians[1], cap)} | "
                     f"{_ratio(medians[0], medians[1], cap)} |")
    return "\n".join(lines)


def provenance_line(name: str) -> str:
    """Which commit, host and command made the results behind table ``name`` (from its JSON file)."""
    files = sorted(RESULTS.glob(name if name.endswith(".json") else name.replace(".md", ".json")))
    made = json.loads(files[0].read_text()).get("provenance") if files else None
    if not made:
        return "<sub>made before results files recorded their commit, host and command</sub>"
    return f"<sub>commit {made['commit']} · {made['host']} · {made['date']} UTC · `{made['command']}`</sub>"


def table(name: str) -> str:
    if name.endswith("*.json"):
        return seed_table(name)
    text = (RESULTS / name).read_text().strip()
    text = re.sub(r"^Command: `[^`]*`\n\n", "", text)
    return first_table(text, name)


def first_table(text: str, name: str) -> str:
    """The first Markdown table of a results file with the text around it; the file's further tables (ratios,
    per case) are linked, not copied, to keep the README short."""
    blocks = text.split("\n\n")
    kept, tables, ompl = [], 0, False
    for block in blocks:
        is_table = block.lstrip().startswith("|")
        tables += is_table
        if block.strip().startswith("Per case:") or (is_table and tables > 1):
            continue
        if is_table:  # OMPL's rows stay in the results file
            rows = block.strip().splitlines()
            ompl = any("| ompl-" in row for row in rows)
            block = "\n".join(row for row in rows if "| ompl-" not in row)
        kept.append(block)
    link = f"[`benchmarks/results/{name}`](benchmarks/results/{name})"
    if ompl:
        kept.append(f"OMPL's AORRTC, RRT* and BIT* ran in the same run with the same footprint check; their rows and "
                    f"the further tables: {link}.")
    elif tables > 1 or "Per case:" in text:
        kept.append(f"More tables: {link}.")
    return "\n\n".join(b.strip() for b in kept if b.strip())


#: Tables kept in docs/benchmarks.md rather than the README: further suites of a benchmark the README shows.
MORE = ("planners_pythonrobotics.md", "planners_tpcap.md", "planners_nav2.md", "nav_worlds.md", "nav_pose.md",
        "train_rr1_128_ablation_seed*.json")
MORE_HEAD = ("# More benchmark tables\n\nThe further suites of the README's benchmarks, written by "
             "`python benchmarks/readme_tables.py` from `benchmarks/results/` with the README's tables.\n\n")


def section(name: str, intro: str) -> str:
    """A benchmark's intro with the provenance of its results under it, then its table."""
    return f"{intro}\n{provenance_line(name)}\n\n{table(name)}"


def main() -> None:
    readme = (ROOT / "README.md").read_text()
    present = [(name, intro) for name, intro in SECTIONS if any(RESULTS.glob(name))]
    body = "\n\n".join(section(n, i) for n, i in present if n not in MORE)
    body += "\n\nMore suites (PythonRobotics demo, TPCAP, Nav2 maps at 0.1 m, cylinder and Nav2 navigation, the final " \
            "pose, the PSAC ablation): [docs/benchmarks.md](docs/benchmarks.md)."
    head, rest = readme.split(START)
    _, tail = rest.split(END)
    (ROOT / "README.md").write_text(f"{head}{START}\n{body}\n{END}{tail}")
    more = "\n\n".join(section(n, i) for n, i in present if n in MORE)
    (ROOT / "docs" / "benchmarks.md").write_text(MORE_HEAD + more.replace("](benchmarks/results/", "](../benchmarks/results/") + "\n")


if __name__ == "__main__":
    main()
