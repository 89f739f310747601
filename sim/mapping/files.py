"""ROS ``map_server`` map files: an int8 occupancy grid to and from a YAML + image pair.

:func:`save_map_server` writes a P5 PGM (254 free, 0 occupied, 205 unknown; image row 0 is the top, i.e.
the largest y) and a YAML; :func:`load_map_server` reads PGM (P5, P2), PNG and
the other formats Pillow reads (:mod:`sim.mapping.images`), honouring ``negate``, ``occupied_thresh``,
``free_thresh``, ``mode`` and ``origin``, like ``map_server`` does. :func:`parse_flat_yaml` reads the
``key: value`` YAML of these files with PyYAML (it also carries the ``sapling_*`` keys of
:mod:`sim.worlds.files`).
Grids follow :mod:`sim.mapping.grid` (row 0 is the lowest y; -1 unknown, 0 free, 100 occupied).
"""

from __future__ import annotations

import math
import re
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import ArrayLike, NDArray

from rrtcore.validate import LARGEST_LENGTH_M
from rrtcore.validate import check_number as _check_number

from ..errors import MapFileError, MappingError, check_number
from .grid import FREE, OCCUPIED, UNKNOWN
from .images import read_map_image

__all__ = [
    "MAP_SERVER_FREE_THRESH",
    "MAP_SERVER_OCCUPIED_THRESH",
    "PGM_FREE",
    "PGM_OCCUPIED",
    "PGM_UNKNOWN",
    "MapFileError",
    "load_map_server",
    "parse_flat_yaml",
    "save_map_server",
]

#: PGM pixel values written by :func:`save_map_server` (those of ROS ``map_saver``).
PGM_FREE, PGM_OCCUPIED, PGM_UNKNOWN = 254, 0, 205
#: Thresholds written into the YAML by :func:`save_map_server` (those of ROS ``map_saver``).
MAP_SERVER_OCCUPIED_THRESH = 0.65
MAP_SERVER_FREE_THRESH = 0.196
_MAP_SERVER_MODES = ("trinary", "scale", "raw")


def save_map_server(path_stem: str | Path, grid: ArrayLike, resolution: float,
                    origin: ArrayLike) -> tuple[Path, Path]:
    """Write a ROS ``map_server`` map: ``<path_stem>.pgm`` and ``<path_stem>.yaml``.

    Args:
        path_stem: path without extension; its directory must exist.
        grid: (rows, cols) int8 occupancy (-1 unknown, 0..100); row 0 is the lowest y.
        resolution: [m/cell].
        origin: (x, y) [m] of the lower-left corner of cell (0, 0).

    The PGM is P5, 8-bit: 254 where ``0 <= value <= 19`` (free), 0 where ``value >= 65`` (occupied), 205
    elsewhere (unknown), flipped so that image row 0 is the top (largest y), like ROS ``map_saver``; the
    YAML names the image relative to itself, with ``negate: 0``, ``occupied_thresh: 0.65``,
    ``free_thresh: 0.196`` and ``mode: trinary``, so :func:`load_map_server` (and ROS) read back the
    same -1 / 0 / 100 grid.

    Returns:
        (yaml_path, pgm_path).
    """
    g = np.asarray(grid)
    if g.ndim != 2 or g.size == 0:
        raise MappingError(f"save_map_server: grid must be a non-empty 2D array, got shape {g.shape}")
    res = check_number("save_map_server", "resolution", resolution, positive=True)
    o = np.asarray(origin, dtype=float).reshape(-1)
    if o.shape != (2,) or not np.isfinite(o).all():
        raise MappingError(f"save_map_server: origin must be finite (x, y) [m], got {origin!r}")
    stem = Path(path_stem)
    yaml_path, pgm_path = stem.with_name(stem.name + ".yaml"), stem.with_name(stem.name + ".pgm")
    pixels = np.full(g.shape, PGM_UNKNOWN, dtype=np.uint8)
    pixels[(g >= 0) & (g <= 19)] = PGM_FREE
    pixels[g >= 65] = PGM_OCCUPIED
    h, w = g.shape
    header = f"P5\n# CREATOR: sapling sim.mapping {res:.6f} m/pix\n{w} {h}\n255\n".encode("ascii")
    pgm_path.write_bytes(header + np.ascontiguousarray(pixels[::-1]).tobytes())
    yaml_path.write_text(
        f"image: {pgm_path.name}\n"
        f"mode: trinary\n"
        f"resolution: {res!r}\n"
        f"origin: [{float(o[0])!r}, {float(o[1])!r}, 0.0]\n"
        f"negate: 0\n"
        f"occupied_thresh: {MAP_SERVER_OCCUPIED_THRESH}\n"
        f"free_thresh: {MAP_SERVER_FREE_THRESH}\n",
        encoding="utf-8",
    )
    return yaml_path, pgm_path


class _MapYamlLoader(yaml.SafeLoader):
    """PyYAML's safe loader, with YAML 1.2 floats (``5e-2`` without a dot, as map_server's yaml-cpp reads
    them) and duplicate keys refused."""


_MapYamlLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float", re.compile(r"^[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."))


def _mapping(loader: _MapYamlLoader, node: yaml.MappingNode) -> dict[Any, Any]:
    seen: set[Any] = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node)
        if key in seen:
            raise MapFileError(f"line {key_node.start_mark.line + 1}: duplicate key", source=loader.name,
                               field=str(key))
        seen.add(key)
    return loader.construct_mapping(node)


_MapYamlLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping)


def parse_flat_yaml(text: str, source: Path) -> dict[str, Any]:
    """The ``key: value`` YAML of map_server files, read by PyYAML's safe loader.

    Args:
        text: the YAML text.
        source: the file the text came from, named in error messages.

    Returns:
        key -> value as YAML reads them (strings, booleans, None, int, float, lists); floats may also be
        written without a dot (``5e-2``), as map_server reads them.

    Raises:
        MapFileError: text that is not YAML (with its line and column), not a mapping of keys to values, or a
            duplicate key.
    """
    loader = _MapYamlLoader(text)
    loader.name = str(source)
    try:
        doc = loader.get_single_data()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1} column {mark.column + 1}: " if mark is not None else ""
        raise MapFileError(f"{where}bad YAML: {exc.problem or exc.context}", source=source) from None
    except yaml.YAMLError as exc:
        raise MapFileError(f"bad YAML: {exc}", source=source) from None
    finally:
        loader.dispose()
    if doc is None:
        return {}
    if not isinstance(doc, dict):
        first = next((ln.strip() for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")), "")
        line = next(i for i, ln in enumerate(text.splitlines(), start=1) if ln.strip() == first) if first else 1
        raise MapFileError(f"line {line}: expected 'key: value', got {first!r}", source=source)
    return {str(k): v for k, v in doc.items()}


def _field_number(doc: dict[str, Any], key: str, source: Path, lo: float, hi: float, *,
                  lo_open: bool = False) -> float:
    if key not in doc:
        raise MapFileError("missing field", source=source, field=key)
    return _check_number(doc[key], low=lo, high=None if math.isinf(hi) else hi, strict=lo_open,
                         error=lambda message: MapFileError(message, source=source, field=key))


def load_map_server(yaml_path: str | Path) -> tuple[NDArray[np.int8], float, tuple[float, float]]:
    """Read a ROS ``map_server`` map (YAML + PGM/PNG/...) into an int8 grid.

    Like ``map_server``: the pixel's colour average ``c`` (0..255, alpha excluded) is inverted unless
    ``negate`` (``occ = (255 - c) / 255``, or ``c / 255`` with ``negate: 1``); ``occ > occupied_thresh`` is
    100, ``occ < free_thresh`` is 0, anything else -1 (``mode: trinary``, the default), or
    ``1 + 98 * (occ - free_thresh) / (occupied_thresh - free_thresh)`` (``mode: scale``; fully transparent
    pixels stay -1), or ``c`` itself after ``negate`` (``mode: raw``). Image row 0 is the top (largest y).
    A non-zero origin yaw is ignored with a warning (as ROS does).

    Returns:
        (grid (rows, cols) int8 with row 0 the lowest y, resolution [m/cell], origin (x, y) [m]).

    Raises:
        MapFileError: the YAML cannot be read or parsed, a field is missing or invalid, or the image
            cannot be read; the message names the file and the field.
    """
    path = Path(yaml_path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise MapFileError(f"cannot read map YAML: {exc}", source=path) from None
    doc = parse_flat_yaml(text, path)

    image = doc.get("image")
    if "image" not in doc:
        raise MapFileError("missing field", source=path, field="image")
    if not isinstance(image, str) or not image.strip():
        raise MapFileError(f"must be an image file name, got {image!r}", source=path, field="image")
    res = _field_number(doc, "resolution", path, 0.0, math.inf, lo_open=True)
    if "origin" not in doc:
        raise MapFileError("missing field", source=path, field="origin")
    origin = doc["origin"]
    if (not isinstance(origin, list) or len(origin) not in (2, 3)
            or any(isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v)
                   or abs(v) > LARGEST_LENGTH_M for v in origin)):
        raise MapFileError(f"must be [x, y, yaw] (finite numbers of magnitude <= {LARGEST_LENGTH_M:g}), got "
                           f"{origin!r}", source=path, field="origin")
    if len(origin) == 3 and origin[2] != 0:
        warnings.warn(f"{path}: origin yaw {origin[2]!r} is ignored (the grid is axis-aligned, as in ROS)",
                      stacklevel=2)
    if "negate" not in doc:
        raise MapFileError("missing field", source=path, field="negate")
    negate = doc["negate"]
    if negate not in (0, 1) or isinstance(negate, float):  # True/False are 1/0
        raise MapFileError(f"must be 0 or 1, got {negate!r}", source=path, field="negate")
    occ_th = _field_number(doc, "occupied_thresh", path, 0.0, 1.0)
    free_th = _field_number(doc, "free_thresh", path, 0.0, 1.0)
    if not free_th < occ_th:
        raise MapFileError(f"must be below occupied_thresh {occ_th!r}, got {free_th!r}", source=path,
                           field="free_thresh")
    mode = doc.get("mode", "trinary")
    if mode not in _MAP_SERVER_MODES:
        raise MapFileError(f"unknown mode {mode!r}; choose one of: {', '.join(_MAP_SERVER_MODES)}", source=path,
                           field="mode")

    img_path = Path(image) if Path(image).is_absolute() else path.parent / image
    colour, alpha = read_map_image(img_path)
    if negate:
        colour = 255.0 - colour
    if mode == "raw":
        grid = np.clip(np.rint(colour), -128, 127).astype(np.int8)
    else:
        occ = (255.0 - colour) / 255.0
        grid = np.full(colour.shape, UNKNOWN, dtype=np.int8)
        if mode == "scale":
            mid = np.clip(np.rint(1.0 + 98.0 * (occ - free_th) / (occ_th - free_th)), 1.0, 99.0)
            grid[:] = mid if alpha is None else np.where(alpha >= 255.0, mid, UNKNOWN)
        grid[occ > occ_th] = OCCUPIED
        grid[occ < free_th] = FREE
    return grid[::-1].copy(), res, (float(origin[0]), float(origin[1]))
