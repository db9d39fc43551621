"""Scenario JSON files: a map reference, start and goal poses and the vehicle.

Format::

    {
      "name": "pocket",
      "map": "pocket_0.yaml",          # a map file (relative to the JSON's folder) or "builtin:NAME[:SEED]"
      "resolution": null,              # optional, for maps that carry none (.map, .csv, images)
      "start": [x, y, theta],          # rear-axle poses, metres and radians
      "goal": [x, y, theta],
      "vehicle": "default",            # a preset name, or a mapping of Vehicle fields (with optional "preset")
      "seed": 0                        # optional
    }
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

from drlplan.errors import InputError
from drlplan.io.atomic import write_text_atomic
from drlplan.io.files import read_json
from drlplan.vehicle import PRESETS, Vehicle, get_vehicle
from drlplan.world.scenario import BUILTIN_PREFIX, Pose, Scenario

REQUIRED_KEYS = ("map", "start", "goal")
KNOWN_KEYS = ("name", "map", "resolution", "start", "goal", "vehicle", "seed")


def parse_pose(value, where: str) -> Pose:
    """Validate ``[x, y, theta]``: three finite numbers."""
    if (not isinstance(value, (list, tuple)) or len(value) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
        raise InputError(f"{where} must be three numbers [x, y, theta], got {value!r}")
    if not all(math.isfinite(v) for v in value):
        raise InputError(f"{where} must be finite, got {list(value)}")
    return (float(value[0]), float(value[1]), float(value[2]))


def parse_vehicle(value, where: str) -> Vehicle:
    """A preset name or a mapping of :class:`Vehicle` fields (``preset`` picks the base, default 'default')."""
    if isinstance(value, str):
        return get_vehicle(value)
    if not isinstance(value, dict):
        raise InputError(f"{where} must be a preset name ({', '.join(PRESETS)}) or a mapping of fields")
    fields = dict(value)
    preset = fields.pop("preset", None)
    if preset is None and fields.get("name") in PRESETS:
        preset = fields["name"]
    base = get_vehicle(preset or "default")
    fields.pop("min_turning_radius", None)  # derived, written for readers
    return base.with_overrides(**fields)


@dataclass(frozen=True)
class ScenarioFile:
    """What a scenario JSON says, before its map is opened: ``map_ref`` as written, ``map_spec`` the map to
    open (a path relative to the JSON's folder resolved, a ``builtin:`` reference kept)."""

    name: str
    map_ref: str
    map_spec: str
    resolution: float | None
    start: Pose
    goal: Pose
    vehicle: Vehicle
    seed: int | None


def read_scenario_file(path: str | Path) -> ScenarioFile:
    """Read and validate a scenario JSON (see the module docstring); its map is opened by
    :func:`drlplan.world.loader.load_scenario`."""
    path = Path(path)
    doc = read_json(path, "scenario file")
    if not isinstance(doc, dict):
        raise InputError(f"{path}: a scenario must be a JSON object")
    for key in REQUIRED_KEYS:
        if key not in doc:
            raise InputError(f"{path}: missing required key '{key}'")
    unknown = set(doc) - set(KNOWN_KEYS)
    if unknown:
        raise InputError(f"{path}: unknown key(s) {', '.join(sorted(unknown))}; known: {', '.join(KNOWN_KEYS)}")
    map_ref = doc["map"]
    if not isinstance(map_ref, str) or not map_ref:
        raise InputError(f"{path}: 'map' must be a file name or builtin:NAME[:SEED]")
    if Path(map_ref).suffix.lower() == ".json":
        raise InputError(f"{path}: 'map' names another scenario file ({map_ref}); name a map file or builtin:NAME")
    resolution = doc.get("resolution")
    if resolution is not None and (isinstance(resolution, bool) or not isinstance(resolution, (int, float))):
        raise InputError(f"{path}: 'resolution' must be a number, got {resolution!r}")
    seed = doc.get("seed")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int)):
        raise InputError(f"{path}: 'seed' must be an integer, got {seed!r}")
    try:
        vehicle = parse_vehicle(doc.get("vehicle", "default"), f"{path}: 'vehicle'")
    except InputError as exc:
        raise InputError(f"{path}: {exc}" if not str(exc).startswith(str(path)) else str(exc)) from None
    relative = not (map_ref.startswith(BUILTIN_PREFIX) or Path(map_ref).is_absolute())
    return ScenarioFile(name=str(doc.get("name", path.stem)), map_ref=map_ref,
                        map_spec=str(path.parent / map_ref) if relative else map_ref,
                        resolution=None if resolution is None else float(resolution),
                        start=parse_pose(doc["start"], f"{path}: 'start'"),
                        goal=parse_pose(doc["goal"], f"{path}: 'goal'"), vehicle=vehicle, seed=seed)


def save_scenario(scenario: Scenario, path: str | Path, map_ref: str | None = None) -> Path:
    """Write a scenario JSON. ``map_ref`` overrides the map reference (e.g. a map file saved beside it)."""
    path = Path(path)
    ref = map_ref or scenario.map_ref
    if ref is None:
        raise InputError(f"{path}: the scenario has no map reference; save its map first and pass map_ref")
    vehicle = scenario.vehicle
    vehicle_doc = vehicle.name if PRESETS.get(vehicle.name) == vehicle else asdict(vehicle)
    doc = {"name": scenario.name, "map": ref, "start": list(scenario.start), "goal": list(scenario.goal),
           "vehicle": vehicle_doc, "seed": scenario.seed}
    return write_text_atomic(json.dumps(doc, indent=2) + "\n", path)
