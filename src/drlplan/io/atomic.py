"""Writing files atomically: the one writer of every file drlplan produces (plans, summaries, checkpoints,
policy files), so that a reader, or a run killed at any moment, sees the old file or the new one, never half.

The bytes go to a temporary file ``.NAME.XXXXXXXX.tmp`` in the target's folder (a rename is atomic only
within one file system), are flushed to disk (``fsync``), and the temporary file is renamed over the target
(``os.replace``); on any failure it is removed. The temporary file is created with mode ``0666`` less the
process's umask, as ``open()`` would create the target itself (``0644`` under the usual umask ``022``), not
``0600`` as :func:`tempfile.mkstemp` does. A process killed between the create and the rename leaves its
temporary file behind: :func:`remove_stale_temps` clears them, for a folder one process owns (a run folder).
"""

from __future__ import annotations

import json
import math
import os
import re
import secrets
from collections.abc import Callable
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

#: The temporary files of :func:`write_atomic` (and of the ``mkstemp`` writers before it): ``.NAME.XXXXXXXX.tmp``.
TEMP_NAME = re.compile(r"^\..+\.[a-z0-9_]{8}\.tmp$")


def _create_temp(folder: Path, name: str) -> tuple[int, Path]:
    """Create a new, empty temporary file beside ``name``; mode 0666 filtered by the umask, by the kernel."""
    for _ in range(100):
        tmp = folder / f".{name}.{secrets.token_hex(4)}.tmp"
        try:
            return os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0), 0o666), tmp
        except FileExistsError:
            continue
    raise FileExistsError(f"no free temporary file name beside {folder / name}")


def _fsync_folder(folder: Path) -> None:
    """Make the rename itself durable (POSIX); a no-op where folders cannot be opened (Windows)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_atomic(path: str | Path, write: Callable[[BinaryIO], None]) -> Path:
    """Replace ``path`` with the bytes ``write(fh)`` writes to a binary file object, atomically.

    :param path: the target; its folder is created if missing.
    :param write: called once with the open temporary file.
    :returns: ``path`` as a :class:`~pathlib.Path`.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = _create_temp(path.parent, path.name)
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)  # e.g. ``path`` is a folder, the disk is full, or Ctrl-C: leave nothing
        raise
    _fsync_folder(path.parent)
    return path


def json_safe(value: Any) -> Any:
    """A JSON-safe copy: numpy arrays and scalars to Python, non-finite floats to None."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_text_atomic(text: str, path: str | Path) -> Path:
    """Write ``text`` (UTF-8) to ``path`` with :func:`write_atomic`."""
    return write_atomic(path, lambda fh: fh.write(text.encode()))


def write_json_atomic(doc: dict, path: str | Path) -> Path:
    """Write ``doc`` (made :func:`json_safe`) as indented JSON to ``path`` with :func:`write_atomic`."""
    return write_text_atomic(json.dumps(json_safe(doc), indent=1) + "\n", path)


def remove_stale_temps(folder: str | Path) -> list[Path]:
    """Remove the temporary files interrupted writers left in ``folder``; returns those removed.

    Only for a folder no other process is writing to at the time (a locked run folder): a live writer's
    temporary file looks the same as a stale one.
    """
    removed = []
    folder = Path(folder)
    if not folder.is_dir():
        return removed
    for entry in folder.iterdir():
        if TEMP_NAME.match(entry.name) and entry.is_file():
            entry.unlink(missing_ok=True)
            removed.append(entry)
    return removed
