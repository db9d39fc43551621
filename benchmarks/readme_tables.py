"""Rebuild the Benchmarks section of README.md from benchmarks/results/*.md (run after `make bench`)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
START, END = "<!-- benchmarks:start -->", "<!-- benchmarks:end -->"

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
                         "--no-ompl`: 100 seeded "
                         "valid start/goal pairs (random headings) per map, the default robot, planned on the maps "
                         "downsampled to 0.1 m (conservatively), 5 s limit, one run each."),
    ("sac_pendulum.md", "**SAC on Pendulum-v1** — `drlplan bench sac-pendulum --threads 2`: RL-Zoo settings, 20k "
                        "steps, 3 seeds, SB3's SAC in the same run, torch on both cores (the machine otherwise idle)."),
    ("train.md", "**Training ablation** — `drlplan bench train --minutes 8 --eval-minutes 0.5 --set "
                 "replay_ratio=0.1`: wall-clock to 90 % success on the default task (each arm capped at 8 "
                 "minutes, evaluated every half minute of training; seed 0; PSAC's collector in its own process). "
                 "The replay ratio of 0.1 was picked from two PSAC-only trial runs in an earlier session (0.1: "
                 "2.0 min, 0.05: 2.5 min; 0.25, the default task's value, took 3.0 min then) and is used by "
                 "every arm."),
    ("train_seed1.md", "The same for SB3 and PSAC with seed 1 — `drlplan bench train --arms sb3 psac --minutes 7 "
                       "--eval-minutes 0.5 --set replay_ratio=0.1 --set seed=1`:"),
    ("train_seed2.md", "And with seed 2 (`--set seed=2`):"),
    ("train_rr1_32.md", "At a lower replay ratio, one update per 32 env steps (one per vector step of SB3's 32 "
                        "robots), seed 0 — `drlplan bench train --arms psac sb3 --minutes 8 --eval-minutes 0.5 "
                        "--set replay_ratio=0.03125`. Collection is a larger share of SB3's time here, but SB3 "
                        "gains more from the extra data than PSAC does:"),
    ("train_rr1_32_seed1.md", "The same with seed 1 (`--minutes 7 --set seed=1`):"),
    ("train_rr1_128.md", "**At one update per 128 env steps**, PSAC's fastest replay ratio found so far (PSAC-only "
                         "trials, seed 0: 1.5 min at 1/64 and 1.25 min at 1/128, both before the learner stopped "
                         "waiting for a collector at its allowance, and 3.0 min at 1/256 after it), all four "
                         "arms, seed 0 — "
                         "`drlplan bench train --minutes 6 --eval-minutes 0.25 --set replay_ratio=0.0078125` "
                         "(evaluated every quarter minute). Here the collector process is busy, and SB3 "
                         "trains once every four vector steps. Our SAC on one robot is bound by collecting "
                         "alone. This run is from the Xeon VM, before the simulator tested collisions along "
                         "each step; the tables at 0.1 and 1/32 above are older still:"),
    ("train_rr1_128_seed0.md", "SB3 and PSAC, seeds 0 to 4, on the AMD EPYC VM with the code of commit 98e96b0 "
                               "(collisions tested along each step) — `drlplan bench train --arms sb3 psac "
                               "--minutes 6 --eval-minutes 0.25 --set replay_ratio=0.0078125 --set seed=S`, "
                               "the five runs one after the other. Seed 0:"),
    ("train_rr1_128_seed1.md", "Seed 1:"),
    ("train_rr1_128_seed2.md", "Seed 2:"),
    ("train_rr1_128_seed3.md", "Seed 3:"),
    ("train_rr1_128_seed4.md", "Seed 4:"),
    ("route.md", "**The policy as a planner** — `drlplan bench route`: the shipped policy rolled out from the "
                 "start only, or from both ends and joined where the halves meet (`drlplan.rl.route`), on 50 "
                 "held-out scenarios of each kind, medium difficulty."),
    ("sim.md", "**Simulator** — `drlplan bench sim`: env-steps/s of the array simulator against Gymnasium's "
               "`SyncVectorEnv` over N copies of `drlplan/Nav-v0` (which itself runs on the same compiled "
               "kernel), and lidar ranges against a brute-force ray/square reference."),
]


def table(name: str) -> str:
    text = (RESULTS / name).read_text().strip()
    text = re.sub(r"^Command: `[^`]*`\n\n", "", text)
    if "Per case:" in text:
        summary, cases = text.split("Per case:")
        text = f"{summary.strip()}\n\n<details><summary>per case</summary>\n\n{cases.strip()}\n\n</details>"
    return text


def main() -> None:
    readme = (ROOT / "README.md").read_text()
    body = "\n\n".join(f"{intro}\n\n{table(name)}" for name, intro in SECTIONS if (RESULTS / name).exists())
    head, rest = readme.split(START)
    _, tail = rest.split(END)
    (ROOT / "README.md").write_text(f"{head}{START}\n{body}\n{END}{tail}")


if __name__ == "__main__":
    main()
