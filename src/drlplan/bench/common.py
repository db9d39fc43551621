"""Helpers shared by the benchmark scripts: timing, versions, result files."""

from __future__ import annotations

import json
import os
import platform
import time
from importlib import metadata
from pathlib import Path


def quiet_sb3(model):
    """``model`` (a Stable-Baselines3 algorithm) with a logger that writes nothing: its default one makes an
    empty folder in the temporary directory on every ``learn``."""
    from stable_baselines3.common.logger import Logger

    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def best_time(fn, repeats: int = 5) -> float:
    """Best wall-clock time of ``fn()`` over ``repeats`` calls (seconds)."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def versions(*packages: str) -> dict[str, str]:
    """Python, machine, core count and package versions for the results file."""
    out = {"python": platform.python_version(), "machine": platform.machine(), "processor": platform.processor(),
           "cpu_count": str(os.cpu_count())}
    for name in packages:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def write_results(out_dir: str | Path, stem: str, payload: dict, table: str) -> None:
    """Write ``stem.json`` (machine-readable) and ``stem.md`` (the Markdown table) into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{stem}.json").write_text(json.dumps(payload, indent=2) + "\n")
    (out / f"{stem}.md").write_text(table + "\n")
