"""A planning problem (map, vehicle, start, goal) from what a user has: a scenario JSON, a TPCAP case, a
built-in scenario or any map file plus poses."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from drlplan.errors import InputError
from drlplan.vehicle import Vehicle, get_vehicle
from drlplan.world.grid import OccupancyGrid
from drlplan.world.loader import BUILTIN_PREFIX, load_map, parse_builtin


@dataclass(frozen=True)
class Problem:
    """Everything a planner needs. ``offset`` is what to add to x and y to get the source file's own
    coordinates (a far-away TPCAP case is recentred; otherwise zero)."""

    name: str
    grid: OccupancyGrid
    vehicle: Vehicle
    start: tuple[float, float, float] | None
    goal: tuple[float, float, float] | None
    offset: tuple[int, int] = (0, 0)


def load_problem(map_spec: str, *, start=None, goal=None, vehicle: str | None = None,
                 resolution: float | None = None) -> Problem:
    """Build a :class:`Problem`; explicit ``start``, ``goal`` and ``vehicle`` override the source's own."""
    spec = str(map_spec)
    suffix = Path(spec).suffix.lower()
    if spec.startswith(BUILTIN_PREFIX):
        from drlplan.world.scenarios import make_scenario

        name, seed = parse_builtin(spec)
        scn = make_scenario(name, seed, vehicle=vehicle)
        base = Problem(f"{name}:{seed}", scn.grid, scn.vehicle, scn.start, scn.goal)
    elif suffix == ".json":
        from drlplan.world.scenario_file import load_scenario

        scn = load_scenario(spec)
        base = Problem(scn.name, scn.grid, scn.vehicle, scn.start, scn.goal)
    elif suffix == ".csv":
        from drlplan.world.tpcap import DEFAULT_RESOLUTION, load_tpcap

        case = load_tpcap(spec)
        grid = case.grid(resolution or DEFAULT_RESOLUTION)
        base = Problem(case.name, grid, get_vehicle("tpcap"), case.start, case.goal, case.offset)
    else:
        base = Problem(Path(spec).stem, load_map(spec, resolution), get_vehicle("default"), None, None)
    car = get_vehicle(vehicle) if vehicle else base.vehicle
    s = tuple(float(v) for v in start) if start is not None else base.start
    g = tuple(float(v) for v in goal) if goal is not None else base.goal
    if s is None or g is None:
        missing = "--start" if s is None else "--goal"
        raise InputError(f"{spec}: this map carries no {missing[2:]} pose; give {missing} X Y THETA")
    return Problem(base.name, base.grid, car, s, g, base.offset)
