"""One entry point for every map source: ``load_map("file.yaml" | "file.map" | "Case1.csv" | "img.png" |
"scenario.json" | "builtin:NAME[:SEED]")``."""

from __future__ import annotations

from pathlib import Path

from drlplan.errors import InputError
from drlplan.world.grid import OccupancyGrid
from drlplan.world.image_map import DEFAULT_IMAGE_RESOLUTION, load_image_map
from drlplan.world.movingai import load_movingai_map
from drlplan.world.ros_map import load_ros_map
from drlplan.world.tpcap import DEFAULT_RESOLUTION as TPCAP_RESOLUTION
from drlplan.world.tpcap import load_tpcap

IMAGE_SUFFIXES = (".png", ".pgm", ".bmp", ".jpg", ".jpeg", ".tif", ".tiff")
BUILTIN_PREFIX = "builtin:"


def parse_builtin(spec: str) -> tuple[str, int]:
    """Split ``builtin:NAME[:SEED]`` into the scenario name and its seed (default 0)."""
    parts = spec[len(BUILTIN_PREFIX):].split(":")
    if len(parts) > 2 or not parts[0]:
        raise InputError(f"{spec}: expected builtin:NAME or builtin:NAME:SEED")
    seed = 0
    if len(parts) == 2:
        try:
            seed = int(parts[1])
        except ValueError:
            raise InputError(f"{spec}: the seed must be an integer, got {parts[1]!r}") from None
    return parts[0], seed


def load_map(spec: str | Path, resolution: float | None = None) -> OccupancyGrid:
    """Load a map from a file path or a ``builtin:NAME[:SEED]`` scenario name.

    ``resolution`` applies to sources that carry none: MovingAI maps (default 1 m), TPCAP cases
    (default 0.1 m) and plain images (default 0.05 m).
    """
    text = str(spec)
    if text.startswith(BUILTIN_PREFIX):
        from drlplan.world.scenarios import make_scenario

        name, seed = parse_builtin(text)
        return make_scenario(name, seed).grid
    path = Path(text)
    suffix = path.suffix.lower()
    if suffix in (".yaml", ".yml"):
        return load_ros_map(path)
    if suffix == ".map":
        return load_movingai_map(path, 1.0 if resolution is None else resolution)
    if suffix == ".csv":
        return load_tpcap(path).grid(TPCAP_RESOLUTION if resolution is None else resolution)
    if suffix in IMAGE_SUFFIXES:
        return load_image_map(path, DEFAULT_IMAGE_RESOLUTION if resolution is None else resolution)
    if suffix == ".json":
        from drlplan.world.scenario_file import load_scenario  # it reads its map through this module

        return load_scenario(path).grid
    raise InputError(f"{path}: unknown map type '{suffix or path.name}'; use .yaml, .map, a TPCAP .csv, "
                     f"an image ({', '.join(IMAGE_SUFFIXES)}), a scenario .json or builtin:NAME[:SEED]")
