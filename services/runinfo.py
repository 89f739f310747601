"""The run directory's shared files: per-service metrics pieces that the supervisor merges into metrics.json.

Every writer here writes atomically (a temporary file, then a rename), so a reader never sees half a file.
A write error (a full or read-only disk) never ends a service: :func:`write_service_metrics` reports it on
stderr (the service's log) and returns None.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
from pathlib import Path
from typing import Any

__all__ = ["merge_metrics", "write_json", "write_service_metrics"]

_log = logging.getLogger("sapling.runinfo")
if not _log.handlers:
    _log.addHandler(logging.StreamHandler())  # stderr: the service's log file


def write_json(path: Path, data: Any) -> Path:
    """Write ``data`` as indented JSON to ``path`` atomically; raises OSError (the old file stays)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(json.dumps(data, indent=1, default=float))
        tmp.replace(path)
    except OSError:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        raise
    return path


def write_service_metrics(run_dir: Path | str | None, service: str, data: dict[str, Any]) -> Path | None:
    """Write ``<run_dir>/metrics/<service>.json`` (nothing when there is no run dir; None, with a line on
    stderr, when the disk refuses it)."""
    if run_dir is None:
        return None
    path = Path(run_dir) / "metrics" / f"{service}.json"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        return write_json(path, data)
    except OSError as exc:
        _log.error(f"{service}: cannot write {path}: {exc.strerror or exc}; its figures are lost")
        return None


def merge_metrics(run_dir: Path, extra: dict[str, Any]) -> Path:
    """Merge every ``metrics/<service>.json`` with ``extra`` into ``<run_dir>/metrics.json`` (raises OSError)."""
    out: dict[str, Any] = dict(extra)
    folder = run_dir / "metrics"
    pieces = {}
    if folder.is_dir():
        for p in sorted(folder.glob("*.json")):
            try:
                pieces[p.stem] = json.loads(p.read_text())
            except (ValueError, OSError) as exc:
                pieces[p.stem] = {"error": f"unreadable metrics file {p}: {exc}"}
    out["by_service"] = pieces
    # the headline figures, lifted from the pieces that own them
    sim = pieces.get("sim", {})
    for key in ("sim_time_s", "real_time_factor", "collisions", "mover_collisions", "door_collisions"):
        if key in sim:
            out[key] = sim[key]
    if "map_accuracy" in pieces.get("mapper", {}):
        out["map_accuracy"] = pieces["mapper"]["map_accuracy"]
    return write_json(run_dir / "metrics.json", out)
