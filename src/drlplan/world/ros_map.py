"""ROS / Nav2 map files: a YAML description plus a PGM/PNG/BMP image.

Decoding follows Nav2's ``nav2_map_server`` (``map_io.cpp``) exactly:

* a pixel's *shade* is the mean of its R, G, B channels (and, in trinary mode for images with an alpha
  channel, its alpha) scaled to [0, 1]; ``occ = shade`` if ``negate`` else ``1 - shade``;
* ``trinary``: ``occ > occupied_thresh`` -> 100, ``occ < free_thresh`` -> 0, otherwise -1 (unknown);
* ``scale``: as trinary, but values in between become ``rint(100 * (occ - free) / (occupied - free))``,
  and any pixel that is not fully opaque is unknown;
* ``raw``: the gray value itself (``round(255 * shade)``) when in 0..100, otherwise unknown; ``negate``
  is ignored;
* image row 0 is the top of the map; ``origin`` is the pose of the lower-left pixel.

Saving writes what Nav2's map saver writes in trinary mode: 0 (occupied) / 205 (unknown) / 254 (free)
with thresholds 0.65 / 0.196.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError
from PIL.Image import DecompressionBombError, DecompressionBombWarning

from drlplan.errors import InputError
from drlplan.io.atomic import write_atomic, write_text_atomic
from drlplan.io.files import read_yaml
from drlplan.world.grid import OccupancyGrid, cell_limit, check_map_size

MODES = ("trinary", "scale", "raw")
SAVE_OCCUPIED_THRESH = 0.65
SAVE_FREE_THRESH = 0.196
#: Pixels decoded at a time (see :func:`decode_occupancy`).
DECODE_BLOCK_CELLS = 1 << 20


def read_image(path: Path, max_cells: int | None = None) -> tuple[np.ndarray, np.ndarray | None, float]:
    """Read an image file as ``(colour, alpha, max_value)``.

    ``colour`` is the image's own integer array ``(rows, cols, channels)`` with 1 (gray) or 3 (RGB) channels,
    ``alpha`` the alpha channel or None, ``max_value`` the channel maximum (255, or 65535 for 16-bit images).
    The size is read
    from the header and checked against the map cell limit (:func:`~drlplan.world.grid.cell_limit`) before any
    pixel is decoded.
    """
    if not path.is_file():
        raise InputError(f"{path}: image file does not exist")
    try:
        with warnings.catch_warnings():
            # PIL warns from 2^28/3 pixels on; the map cell limit decides instead, just below.
            warnings.simplefilter("ignore", DecompressionBombWarning)
            img = Image.open(path)
        with img:
            check_map_size(img.width, img.height, path, max_cells)
            img.load()
            if img.mode in ("I;16", "I;16B", "I;16L", "I"):
                return np.asarray(img)[..., None], None, 65535.0
            if img.mode == "P":
                img = img.convert("RGBA" if "transparency" in img.info else "RGB")
            elif img.mode not in ("L", "LA", "RGB", "RGBA"):
                img = img.convert("RGBA" if "A" in img.mode else "RGB")
            arr = np.asarray(img)
    except InputError:
        raise
    except DecompressionBombError:
        raise InputError(f"{path}: the image has more than {2 * Image.MAX_IMAGE_PIXELS:,} pixels, more than PIL "
                         f"opens (the map limit is {cell_limit(max_cells):,} cells)") from None
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as exc:
        raise InputError(f"{path}: cannot read image ({exc})") from None
    if arr.ndim == 2:
        return arr[..., None], None, 255.0
    if img.mode in ("LA", "RGBA"):
        return arr[..., :-1], arr[..., -1], 255.0
    return arr, None, 255.0


def decode_occupancy(colour: np.ndarray, alpha: np.ndarray | None, max_value: float, *, mode: str,
                     negate: bool, occupied_thresh: float, free_thresh: float) -> np.ndarray:
    """Turn image pixels (row 0 at the top) into ROS occupancy values (row 0 at the bottom), as Nav2 does.

    Rows are decoded a block of about :data:`DECODE_BLOCK_CELLS` pixels at a time, so the float arithmetic
    needs a few MB whatever the map's size, rather than some 40 bytes a pixel at once.
    """
    rows, cols = colour.shape[:2]
    step = max(1, DECODE_BLOCK_CELLS // cols)
    out = np.empty((rows, cols), dtype=np.int8)
    for r0 in range(0, rows, step):
        r1 = min(r0 + step, rows)
        block = _decode_block(colour[r0:r1].astype(np.float64),
                              None if alpha is None else alpha[r0:r1].astype(np.float64), max_value, mode=mode,
                              negate=negate, occupied_thresh=occupied_thresh, free_thresh=free_thresh)
        out[rows - r1:rows - r0] = block[::-1]
    return out


def _decode_block(colour: np.ndarray, alpha: np.ndarray | None, max_value: float, *, mode: str, negate: bool,
                  occupied_thresh: float, free_thresh: float) -> np.ndarray:
    """:func:`decode_occupancy` of float pixels, rows kept in image order."""
    channels = colour.shape[-1]
    if channels == 1:  # a gray image is three equal channels in Nav2's colour arithmetic
        colour_sum, n = colour[..., 0] * 3.0, 3
    else:
        colour_sum, n = colour.sum(axis=-1), channels
    if mode == "trinary" and alpha is not None:
        shade = (colour_sum + alpha) / (n + 1) / max_value
    else:
        shade = colour_sum / n / max_value
    occ = shade if negate else 1.0 - shade
    out = np.full(shade.shape, -1, dtype=np.int8)
    if mode == "raw":
        value = np.round(shade * 255.0)
        keep = (value >= 0) & (value <= 100)
        out[keep] = value[keep].astype(np.int8)
    else:
        occupied = occupied_thresh < occ
        free = occ < free_thresh
        if mode == "scale":
            between = ~occupied & ~free
            scaled = np.rint((occ - free_thresh) / (occupied_thresh - free_thresh) * 100.0)
            out[between] = scaled[between].astype(np.int8)
        out[occupied] = 100
        out[free] = 0
        if mode == "scale" and alpha is not None:
            out[alpha != max_value] = -1
    return out


def _require(doc: dict, key: str, kind, path: Path):
    if key not in doc:
        raise InputError(f"{path}: missing required key '{key}'")
    value = doc[key]
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise InputError(f"{path}: '{key}' must be a finite number, got {value!r}")
        return float(value)
    if kind is str:
        if not isinstance(value, str) or not value:
            raise InputError(f"{path}: '{key}' must be a non-empty string, got {value!r}")
        return value
    raise TypeError(kind)


def load_ros_map(path: str | Path, max_cells: int | None = None) -> OccupancyGrid:
    """Load a ROS/Nav2 map YAML (and the image it names, relative to the YAML's folder); an image of more than
    ``max_cells`` pixels (default: :func:`~drlplan.world.grid.cell_limit`) is refused before it is decoded."""
    path = Path(path)
    doc = read_yaml(path, "map file")
    if not isinstance(doc, dict):
        raise InputError(f"{path}: a map YAML must be a mapping of keys, got {type(doc).__name__}")

    image = _require(doc, "image", str, path)
    resolution = _require(doc, "resolution", float, path)
    if resolution <= 0:
        raise InputError(f"{path}: 'resolution' must be positive, got {resolution}")
    origin = doc.get("origin")
    if origin is None:
        raise InputError(f"{path}: missing required key 'origin'")
    if (not isinstance(origin, list) or len(origin) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                       for v in origin)):
        raise InputError(f"{path}: 'origin' must be a list of three finite numbers [x, y, yaw], got {origin!r}")
    occupied_thresh = _require(doc, "occupied_thresh", float, path)
    free_thresh = _require(doc, "free_thresh", float, path)
    for key, value in (("occupied_thresh", occupied_thresh), ("free_thresh", free_thresh)):
        if not 0.0 <= value <= 1.0:
            raise InputError(f"{path}: '{key}' must lie in [0, 1], got {value}")
    if free_thresh > occupied_thresh:
        raise InputError(f"{path}: 'free_thresh' ({free_thresh}) is above 'occupied_thresh' ({occupied_thresh})")
    negate = doc.get("negate", 0)
    if isinstance(negate, bool):
        negate = int(negate)
    if negate not in (0, 1):
        raise InputError(f"{path}: 'negate' must be 0 or 1, got {negate!r}")
    mode = doc.get("mode", "trinary")
    mode = mode.lower() if isinstance(mode, str) else mode  # Nav2 lower-cases it ("Trinary" is trinary)
    if mode not in MODES:
        raise InputError(f"{path}: 'mode' must be one of {', '.join(MODES)}, got {mode!r}")

    image_path = Path(image) if Path(image).is_absolute() else path.parent / image
    if not image_path.is_file():
        raise InputError(f"{path}: 'image' names {image_path}, which does not exist")
    colour, alpha, max_value = read_image(image_path, max_cells)
    data = decode_occupancy(colour, alpha, max_value, mode=mode, negate=bool(negate),
                            occupied_thresh=occupied_thresh, free_thresh=free_thresh)
    return OccupancyGrid(data, resolution, tuple(float(v) for v in origin), source=str(path))


def save_ros_map(grid: OccupancyGrid, yaml_path: str | Path) -> tuple[Path, Path]:
    """Write ``grid`` as a trinary ROS map (``NAME.yaml`` + ``NAME.pgm``), as Nav2's map saver does.

    Cells of at least 65 % are written as occupied, at most 20 % (``rint(0.196 * 100)``, as the saver
    rounds) as free, the rest and unknown cells as unknown. Returns the paths of the YAML and the image.
    """
    yaml_path = Path(yaml_path)
    if yaml_path.suffix not in (".yaml", ".yml"):
        raise InputError(f"{yaml_path}: output map must end in .yaml")
    pgm_path = yaml_path.with_suffix(".pgm")
    data = grid.data.astype(np.int16)
    pixels = np.full(data.shape, 205, dtype=np.uint8)
    pixels[(data >= 0) & (data <= round(SAVE_FREE_THRESH * 100))] = 254
    pixels[data >= round(SAVE_OCCUPIED_THRESH * 100)] = 0
    write_atomic(pgm_path, lambda fh: Image.fromarray(pixels[::-1]).save(fh, format="PPM"))  # mode L: a P5 PGM
    x, y, yaw = grid.origin
    text = (f"image: {pgm_path.name}\nmode: trinary\nresolution: {grid.resolution!r}\n"
            f"origin: [{x!r}, {y!r}, {yaw!r}]\nnegate: 0\n"
            f"occupied_thresh: {SAVE_OCCUPIED_THRESH}\nfree_thresh: {SAVE_FREE_THRESH}\n")
    write_text_atomic(text, yaml_path)
    return yaml_path, pgm_path
