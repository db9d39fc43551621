"""Helpers shared by the benchmark scripts: timing, versions, result files and their provenance."""

from __future__ import annotations

import datetime
import os
import platform
import subprocess
import sys
import time
from importlib import metadata
from pathlib import Path

from drlplan.io.atomic import write_json_atomic, write_text_atomic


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


def _git_commit() -> str:
    """The source tree's commit (short hash, ``+dirty`` when tracked files differ from it), or ``unknown``."""
    src = Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=src, capture_output=True, text=True,
                              timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=src,
                               capture_output=True, text=True, timeout=10, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return head + ("+dirty" if dirty else "")


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _command() -> str:
    """The command line that is running, as ``drlplan ...``, with absolute paths made relative to the working
    folder (so results files name no machine's folders)."""
    def shown(arg: str) -> str:
        return os.path.relpath(arg) if os.path.isabs(arg) else arg

    return " ".join(["drlplan", *(shown(a) for a in sys.argv[1:])])


def provenance() -> dict[str, str]:
    """Which code made a results file, on what host, with which command, and when (UTC)."""
    return {"commit": _git_commit(), "host": f"{_cpu_model()}, {os.cpu_count()} cores, {platform.machine()}",
            "command": _command(), "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M")}


def write_results(out_dir: str | Path, stem: str, payload: dict, table: str) -> None:
    """Write ``stem.json`` (machine-readable, with its :func:`provenance`) and ``stem.md`` (the Markdown
    table) into ``out_dir``."""
    out = Path(out_dir)
    write_json_atomic({"provenance": provenance(), **payload}, out / f"{stem}.json")
    write_text_atomic(table + "\n", out / f"{stem}.md")
