"""Map images of ROS ``map_server`` files, decoded to pixel values: PGM (P5 8/16-bit, P2) without extra
dependencies, PNG and other formats through Pillow (an optional dependency)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import MapFileError

__all__ = [
    "read_map_image",
    "read_pgm",
]


def read_pgm(path: Path) -> NDArray[np.float64]:
    """(h, w) pixel values scaled to 0..255 from a P5 (8- or 16-bit) or P2 PGM."""
    data = path.read_bytes()
    tokens: list[bytes] = []
    pos = 0
    while len(tokens) < 4:  # magic, width, height, maxval; '#' comments run to the end of the line
        while pos < len(data) and data[pos:pos + 1].isspace():
            pos += 1
        if pos >= len(data):
            raise MapFileError("PGM header is truncated", source=path, field="image")
        if data[pos:pos + 1] == b"#":
            end = data.find(b"\n", pos)
            pos = len(data) if end < 0 else end + 1
            continue
        start = pos
        while pos < len(data) and not data[pos:pos + 1].isspace() and data[pos:pos + 1] != b"#":
            pos += 1
        tokens.append(data[start:pos])
    magic = tokens[0]
    if magic not in (b"P5", b"P2"):
        raise MapFileError(f"not a PGM (P5 or P2) image: magic {magic[:8]!r}", source=path, field="image")
    try:
        w, h, maxval = (int(t) for t in tokens[1:])
    except ValueError:
        raise MapFileError(f"bad PGM header {b' '.join(tokens)!r}", source=path, field="image") from None
    if w <= 0 or h <= 0 or not 0 < maxval < 65536:
        raise MapFileError(f"bad PGM size {w} x {h} or maxval {maxval}", source=path, field="image")
    if magic == b"P5":
        pos += 1  # exactly one whitespace byte ends the header
        dtype = np.dtype(np.uint8) if maxval < 256 else np.dtype(">u2")
        need = w * h * dtype.itemsize
        if len(data) - pos < need:
            raise MapFileError(f"PGM pixel data is truncated: {len(data) - pos} bytes for {w} x {h} pixels",
                               source=path, field="image")
        pix = np.frombuffer(data, dtype=dtype, count=w * h, offset=pos).astype(float)
    else:
        body = re.sub(rb"#[^\n]*", b"", data[pos:])  # comments may appear anywhere in a plain PGM
        try:
            pix = np.array([int(t) for t in body.split()], dtype=float)
        except ValueError:
            raise MapFileError("P2 PGM pixel data holds a non-integer", source=path, field="image") from None
        if pix.size < w * h:
            raise MapFileError(f"P2 PGM pixel data is truncated: {pix.size} values for {w} x {h} pixels",
                               source=path, field="image")
        pix = pix[:w * h]
    if pix.max(initial=0.0) > maxval:
        raise MapFileError(f"PGM pixel value above maxval {maxval}", source=path, field="image")
    return (pix * (255.0 / maxval)).reshape(h, w)


def read_map_image(path: Path) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """(colour average 0..255 (h, w), alpha 0..255 (h, w) or None) of a map image."""
    if not path.is_file():
        raise MapFileError(f"image file {str(path)!r} does not exist", source=path, field="image")
    with path.open("rb") as f:
        magic = f.read(2)
    if magic in (b"P5", b"P2"):
        return read_pgm(path), None
    if path.suffix.lower() == ".pgm":
        raise MapFileError(f"not a PGM (P5 or P2) image: magic {magic!r}", source=path, field="image")
    try:
        from PIL import Image
    except ImportError:
        raise MapFileError(f"reading {path.suffix or 'this'} images needs Pillow (pip install pillow); PGM "
                           f"(P5/P2) needs nothing", source=path, field="image") from None
    try:
        with Image.open(path) as im:
            im.load()
            if im.mode.startswith(("I", "F")):  # 16/32-bit grey: scale 16-bit ranges down to 0..255
                arr = np.asarray(im, dtype=float)
                return (arr * (255.0 / 65535.0) if arr.max(initial=0.0) > 255.0 else arr), None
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

