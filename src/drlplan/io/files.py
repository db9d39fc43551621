"""Reading user files with errors a user can act on: one line naming the file and what is wrong."""

from __future__ import annotations

import json
import re
from pathlib import Path

import yaml

from drlplan.errors import InputError


class YamlLoader(yaml.SafeLoader):
    """PyYAML's safe loader, reading exponent floats without a decimal point (``1e-3``) as numbers, as YAML
    1.2 (and Nav2's yaml-cpp) does, rather than as text."""


YamlLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?(?:[eE][-+]?[0-9]+)?|\.[0-9_]+(?:[eE][-+]?[0-9]+)?"
               r"|\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"),
    list("-+0123456789."))


def parse_yaml(text: str):
    """A YAML document read with :class:`YamlLoader`."""
    return yaml.load(text, Loader=YamlLoader)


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
        return parse_yaml(read_text(path, what))
    except yaml.YAMLError as exc:
        raise InputError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None


def read_json(path: str | Path, what: str):
    """The parsed JSON document of ``path``."""
    try:
        return json.loads(read_text(path, what))
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
