"""The compute-load profile: what one decision of the policy costs against one plan of the search, on one thread.

Rows (wall time per call, p50 / p99 / max in microseconds):

* ``policy-numpy``, ``policy-onnxruntime``, ``policy-torch``: one deterministic action at batch 1, in the
  numpy runtime (:mod:`drlplan.runtime`), in onnxruntime (the ONNX export of :mod:`drlplan.deploy.export`)
  and in the torch actor with the file's weights.
* ``local-replan``: the navigation stack's window plan (crop the costmap around the car, pick the target on
  the route, the two-way search) from poses along the route of a few built-in cases.
* ``global-plan``: the two-way search on the whole costmap, start to goal; ``global-policy-route``: the
  policy's route (:func:`drlplan.rl.route.policy_route`) on the same cases.
* ``control-cycle``: scan -> costmap update -> tracker -> safety gate, driving the search's path.

The parts are the navigation runner's own, built by it for each case (:class:`drlplan.nav.runner.NavLoop`),
so the profile times what a run executes. Beside the rows: the peak RSS and start-up time of a fresh process
that holds only the runtime file (copied alone into a temporary folder) and makes one decision.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from drlplan import runtime
from drlplan.nav.route import PolicyRoute, SearchRoute
from drlplan.nav.runner import NavConfig, NavLoop
from drlplan.rl.policy_file import load_policy
from drlplan.sim.simulator import throttle_for
from drlplan.world.scenarios import Scenario, make_scenario

POLICY_ROWS = ("policy-numpy", "policy-onnxruntime", "policy-torch")
PLANNER_ROWS = ("local-replan", "global-plan", "global-policy-route", "control-cycle")
#: Built-in navigation cases of the profile: (kind, difficulty, seed), held out from training; from a few
#: milliseconds of search (open, clutter, parking) to over a hundred (the hard corridor).
CASES = (("open", "medium", 1000), ("clutter", "hard", 1000), ("parking", "medium", 1000),
         ("corridor", "hard", 1000))
#: Assumed single-thread slowdown of a Cortex-A57 at 1.43 GHz (Jetson Nano) against this machine's core.
A57_SLOWDOWN = 6.0
A57_BASIS = ("an assumed single-thread factor of 6: Geekbench 5 single-core scores of roughly 200 for the "
             "Jetson Nano's Cortex-A57 at 1.43 GHz against roughly 1,200 for a recent x86 server or desktop "
             "core; an estimate, not a measurement")


def timing_row(name: str, seconds) -> dict:
    """The row ``name`` of per-call times ``seconds``: p50, p99 and max in microseconds, and the count."""
    us = np.asarray(seconds, dtype=float) * 1e6
    return {"name": name, "p50_us": float(np.percentile(us, 50)), "p99_us": float(np.percentile(us, 99)),
            "max_us": float(us.max()), "count": int(us.size)}


def time_calls(fn, inputs, warmup: int = 50) -> np.ndarray:
    """Wall time (s) of ``fn(x)`` for each ``x`` of ``inputs``, after ``warmup`` untimed calls."""
    for x in inputs[:warmup]:
        fn(x)
    clock = time.perf_counter
    out = np.empty(len(inputs))
    for i, x in enumerate(inputs):
        t0 = clock()
        fn(x)
        out[i] = clock() - t0
    return out


def policy_rows(policy: runtime.Policy, policy_path: str | Path, count: int,
                threads: int = 1) -> tuple[list[dict], list[str]]:
    """The three policy rows of ``policy`` (read from ``policy_path``) over ``count`` decisions each, and notes
    on rows left out (onnxruntime or the ONNX exporter missing). onnxruntime runs with ``threads`` intra-op
    threads; torch with the process's."""
    import torch

    from drlplan.deploy.export import random_observations, torch_policy

    obs = random_observations(policy, count, seed=1)
    rows, notes = [timing_row("policy-numpy", time_calls(policy, obs))], []
    session = _onnx_session(policy_path, threads, notes)
    if session is not None:
        batch = obs[:, None, :]  # (count, 1, obs_dim): one batch-1 input per call
        rows.append(timing_row("policy-onnxruntime", time_calls(lambda x: session.run(["action"], {"obs": x}),
                                                                batch)))
    module = torch_policy(policy)

    def decide(x):
        with torch.no_grad():
            return module(torch.from_numpy(x)[None]).numpy()[0]

    rows.append(timing_row("policy-torch", time_calls(decide, obs)))
    return rows, notes


def _onnx_session(policy_path, threads: int, notes: list[str]):
    """An onnxruntime session on the policy's export (written to a temporary file), or None with a note."""
    from drlplan.deploy.export import export_onnx
    from drlplan.errors import InputError

    try:
        import onnxruntime
    except ImportError:
        notes.append("policy-onnxruntime: skipped, onnxruntime is not installed (pip install 'drlplan[onnx]')")
        return None
    with tempfile.TemporaryDirectory() as folder:
        try:
            path = export_onnx(policy_path, Path(folder) / "policy.onnx")
        except InputError as exc:
            notes.append(f"policy-onnxruntime: skipped, {exc}")
            return None
        options = onnxruntime.SessionOptions()
        options.intra_op_num_threads, options.inter_op_num_threads = threads, 1
        return onnxruntime.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])


def navigation_cases(count: int = len(CASES)) -> list[Scenario]:
    """The first ``count`` of the profile's built-in cases."""
    return [make_scenario(kind, seed, None, level) for kind, level, seed in CASES[:count]]


def planner_rows(scenarios: list[Scenario], policy, plans: int = 3, replans: int = 10,
                 cycles: int = 200) -> list[dict]:
    """The planner and stack rows over ``scenarios``: per case ``plans`` global plans of each kind (after
    one untimed), ``replans`` local replans from poses spread along the search's path and up to ``cycles``
    control cycles driving that path."""
    times: dict[str, list[float]] = {name: [] for name in PLANNER_ROWS}
    for scn in scenarios:
        loop = NavLoop(scn, NavConfig(global_planner="policy"), policy)
        start, goal = tuple(scn.start), tuple(scn.goal)
        loop.costmap.update(np.asarray(start), loop.sim.ranges[0])
        grid = loop.costmap.grid()
        search = next(s for s in loop.routes.sources if isinstance(s, SearchRoute))
        learned = next(s for s in loop.routes.sources if isinstance(s, PolicyRoute))
        for name, source in (("global-plan", search), ("global-policy-route", learned)):
            source.plan(grid, start, goal)  # compiles or loads the kernels
            times[name] += [_timed(source.plan, grid, start, goal) for _ in range(plans)]
        path = search.last_path
        if path is None:
            continue  # no search path to replan along or drive in this case
        route = path[:, :3]
        for pose in route[np.linspace(0, len(route) - 2, replans + 1).astype(int)]:
            times["local-replan"].append(_timed(_local_replan, loop, route, pose))
        times["control-cycle"] += _drive(loop, path, cycles)
    return [timing_row(name, values) for name, values in times.items() if values]


def _timed(fn, *args) -> float:
    t0 = time.perf_counter()
    fn(*args)
    return time.perf_counter() - t0


def _local_replan(loop: NavLoop, route: np.ndarray, pose: np.ndarray):
    """One window plan from ``pose`` as the runner makes it (crop, target on the route, search)."""
    window = loop.local.crop(loop.costmap, pose)
    target = loop.local.target(window, route, pose, loop.goal)
    return None if target is None else loop.local.plan(window, pose, target)


def _drive(loop: NavLoop, path: np.ndarray, cycles: int) -> list[float]:
    """Drive ``path`` for up to ``cycles`` control cycles (until the tracker finishes); the time of each
    cycle's scan -> costmap -> tracker -> gate (the simulator's step not counted)."""
    sim, car, tracker = loop.sim, loop.car, loop.tracker
    tracker.set_path(path)
    speed, out = 0.0, []
    for _ in range(cycles):
        pose = sim.pose[0].copy()
        t0 = time.perf_counter()
        loop.costmap.update(pose, sim.ranges[0])
        command = loop.gate.filter(pose, tracker.compute(pose, speed))
        out.append(time.perf_counter() - t0)
        speed = command.speed
        if tracker.done or sim.collided[0]:
            break
        sim.step(np.array([[float(throttle_for(loop.sim_config, speed)), command.steer / car.max_steer]]))
    return out


_RUNTIME_PROBE = """
import json, resource, sys
sys.path.insert(0, sys.argv[1])
import numpy as np
import runtime
policy = runtime.load_policy(sys.argv[2])
policy(np.zeros(policy.obs_dim, dtype=np.float32))
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * (1 if sys.platform == "darwin" else 1024)
try:  # Linux keeps ru_maxrss across exec, so it still holds the parent's peak: the new image's own is VmHWM
    with open("/proc/self/status") as status:
        peak = next(int(line.split()[1]) * 1024 for line in status if line.startswith("VmHWM:"))
except (OSError, StopIteration):
    pass
names = getattr(sys, "stdlib_module_names", ())
print(json.dumps({"peak_rss_bytes": peak,
                  "modules": sorted({m.split(".")[0] for m in sys.modules} - set(names) - {"__main__"})}))
"""


def runtime_process(policy_path: str | Path, threads: int = 1) -> dict:
    """Peak RSS (MB) and wall time (ms, interpreter start to exit) of a fresh Python that imports only a copy
    of the runtime file, loads the policy and makes one decision; and the modules outside the standard
    library that it held (``runtime_modules``)."""
    env = {**os.environ, **{k: str(threads) for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                                                      "MKL_NUM_THREADS")}}
    with tempfile.TemporaryDirectory() as folder:
        shutil.copy(runtime.__file__, Path(folder) / "runtime.py")
        t0 = time.perf_counter()
        done = subprocess.run([sys.executable, "-I", "-c", _RUNTIME_PROBE, folder, str(Path(policy_path).resolve())],
                              capture_output=True, text=True, env=env, cwd=folder, timeout=120)
        wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise RuntimeError(f"the runtime-only process failed: {done.stderr.strip().splitlines()[-1:]}")
    probe = json.loads(done.stdout)
    return {"runtime_rss_mb": probe["peak_rss_bytes"] / 2 ** 20, "runtime_startup_ms": 1e3 * wall,
            "runtime_modules": [m for m in probe["modules"] if not m.startswith("_")]}


def ratios(rows: list[dict]) -> dict[str, float]:
    """Each planner row's p50 over the numpy policy's p50."""
    base = next(r["p50_us"] for r in rows if r["name"] == "policy-numpy")
    return {r["name"]: r["p50_us"] / base for r in rows if r["name"] in PLANNER_ROWS}


def profile(policy_path: str | Path, decisions: int = 10_000, cases: int = len(CASES), plans: int = 3,
            replans: int = 10, cycles: int = 200, threads: int = 1) -> dict:
    """The whole profile as a JSON-ready dict: ``decisions`` (the rows), ``ratios``, ``notes``, the runtime
    process's ``runtime_rss_mb`` and ``runtime_startup_ms``, and the Cortex-A57 ``estimate``."""
    policy = load_policy(policy_path)  # a bad file fails here, before any work
    rows, notes = policy_rows(policy, policy_path, decisions, threads)
    rows += planner_rows(navigation_cases(cases), policy, plans, replans, cycles)
    missing = [name for name in PLANNER_ROWS if name not in {r["name"] for r in rows}]
    notes += [f"{name}: no sample (no search path in the cases)" for name in missing]
    process = runtime_process(policy_path, threads)
    return {"threads": threads, "decisions": rows, "ratios": ratios(rows), "notes": notes, **process,
            "estimate": {"cpu": "Cortex-A57 at 1.43 GHz", "slowdown": A57_SLOWDOWN, "basis": A57_BASIS,
                         "p50_us": {r["name"]: A57_SLOWDOWN * r["p50_us"] for r in rows}}}


def _number(value) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value)


def _us(value: float) -> str:
    if value >= 1e5:
        return f"{value / 1e3:,.0f} ms"
    return f"{value / 1e3:.1f} ms" if value >= 1e3 else f"{value:.1f} us"


def table(result: dict, per_metre: list[dict] | None = None) -> str:
    """The Markdown table of a :func:`profile` result: per decision, policy against search, side by side,
    with the Cortex-A57 estimate; and CPU-seconds per metre of each arm of ``per_metre`` (``bench nav``
    summary rows) when given."""
    base = next(r["p50_us"] for r in result["decisions"] if r["name"] == "policy-numpy")
    lines = ["| per decision (1 thread) | p50 | p99 | max | count | p50 / policy-numpy | Cortex-A57 p50 (estimate) |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    for r in result["decisions"]:
        lines.append(f"| {r['name']} | {_us(r['p50_us'])} | {_us(r['p99_us'])} | {_us(r['max_us'])} | "
                     f"{r['count']:,} | {r['p50_us'] / base:,.1f}x | {_us(result['estimate']['p50_us'][r['name']])} |")
    if per_metre:
        lines += ["", "| bench nav arm (suite) | cases | CPU-s per metre | over the policy alone |",
                  "|---|---:|---:|---:|"]
        alone = {s["suite"]: s["cpu_s_per_m"] for s in per_metre if s["arm"] == "policy" and _number(s["cpu_s_per_m"])}
        for s in per_metre:
            value, base = s.get("cpu_s_per_m"), alone.get(s["suite"])
            ratio = f"{value / base:.1f}x" if _number(value) and base else "-"
            lines.append(f"| {s['arm']} ({s['suite']}) | {s['cases']} | {f'{value:.3f}' if _number(value) else '-'} | "
                         f"{ratio} |")
    lines += ["", f"Runtime-only process (Python with numpy and the copied runtime file, one decision): peak RSS "
              f"{result['runtime_rss_mb']:.1f} MB, start to exit {result['runtime_startup_ms']:.0f} ms.",
              f"Cortex-A57 column: {result['estimate']['basis']}."]
    lines += [f"Note: {note}." for note in result["notes"]]
    return "\n".join(lines)
