"""Map images of ROS ``map_server`` files, decoded to pixel values by Pillow: PGM (P5 8/16-bit, P2), PNG and
the other formats Pillow reads."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from PIL import Image

from ..errors import MapFileError

__all__ = [
    "read_map_image",
    "read_pgm",
]

_PGM_MAGIC = (b"P5", b"P2")
_FULL_16_BIT = 65535.0


def read_pgm(path: Path) -> NDArray[np.float64]:
    """(h, w) pixel values scaled to 0..255 (``value * 255 / maxval``) from a P5 (8- or 16-bit) or P2 PGM."""
    try:
        with Image.open(path, formats=["PPM"]) as im:
            im.load()
            pix = np.asarray(im, dtype=float)  # Pillow scales by maxval: to 0..255 ("L") or 0..65535 ("I")
    except OSError as exc:
        what = "PGM pixel data is truncated" if "truncated" in str(exc) else "cannot read the PGM"
        raise MapFileError(f"{what}: {exc}", source=path, field="image") from None
    if pix.ndim != 2:
        raise MapFileError(f"not a grey PGM (P5 or P2) image: Pillow reads it as {im.mode}", source=path,
                           field="image")
    return pix * (255.0 / _FULL_16_BIT) if im.mode.startswith("I") else pix


def read_map_image(path: Path) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """(colour average 0..255 (h, w), alpha 0..255 (h, w) or None) of a map image."""
    if not path.is_file():
        raise MapFileError(f"image file {str(path)!r} does not exist", source=path, field="image")
    with path.open("rb") as f:
        magic = f.read(2)
    if magic in _PGM_MAGIC:
        return read_pgm(path), None
    if path.suffix.lower() == ".pgm":
        raise MapFileError(f"not a PGM (P5 or P2) image: magic {magic!r}", source=path, field="image")
    try:
        with Image.open(path) as im:
            im.load()
            if im.mode.startswith(("I", "F")):  # 16/32-bit grey: scale 16-bit ranges down to 0..255
                arr = np.asarray(im, dtype=float)
                return (arr * (255.0 / _FULL_16_BIT) if arr.max(initial=0.0) > 255.0 else arr), None
            if im.mode in ("1", "L"):
                return np.asarray(im.convert("L"), dtype=float), None
            if im.mode == "LA":
                arr = np.asarray(im, dtype=float)
                return arr[..., 0], arr[..., 1]
            has_alpha = "A" in im.mode or "transparency" in im.info
            arr = np.asarray(im.convert("RGBA" if has_alpha else "RGB"), dtype=float)
    except Exception as exc:  # Pillow raises many types for unreadable files
        raise MapFileError(f"cannot read image: {exc}", source=path, field="image") from None
    if has_alpha:
        return arr[..., :3].mean(axis=2), arr[..., 3]
    return arr.mean(axis=2), None
