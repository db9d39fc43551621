"""Reading user files with errors a user can act on: one line naming the file and what is wrong."""

from __future__ import annotations

import json
from pathlib import Path

import yaml

from drlplan.errors import InputError


def read_text(path: str | Path, what: str) -> str:
    """The text of ``path``; ``what`` names the kind of file in the error (e.g. "map file")."""
    path = Path(path)
    try:
        return path.read_text()
    except FileNotFoundError:
        raise InputError(f"{path}: {what} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read {what} ({exc})") from None


def read_yaml(path: str | Path, what: str):
    """The parsed YAML document of ``path``."""
    try:
        return yaml.safe_load(read_text(path, what))
    except yaml.YAMLError as exc:
        raise InputError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None


def read_json(path: str | Path, what: str):
    """The parsed JSON document of ``path``."""
    try:
        return json.loads(read_text(path, what))
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
