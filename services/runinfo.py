"""The run directory's shared files: per-service metrics pieces that the supervisor merges into metrics.json."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

__all__ = ["merge_metrics", "write_service_metrics"]


def write_service_metrics(run_dir: Path | str | None, service: str, data: dict[str, Any]) -> Path | None:
    """Write ``<run_dir>/metrics/<service>.json`` (nothing when there is no run dir)."""
    if run_dir is None:
        return None
    path = Path(run_dir) / "metrics" / f"{service}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=1, default=float))
    tmp.replace(path)
    return path


def merge_metrics(run_dir: Path, extra: dict[str, Any]) -> Path:
    """Merge every ``metrics/<service>.json`` with ``extra`` into ``<run_dir>/metrics.json``."""
    out: dict[str, Any] = dict(extra)
    folder = run_dir / "metrics"
    pieces = {}
    if folder.is_dir():
        for p in sorted(folder.glob("*.json")):
            try:
                pieces[p.stem] = json.loads(p.read_text())
            except ValueError as exc:
                pieces[p.stem] = {"error": f"unreadable metrics file {p}: {exc}"}
    out["by_service"] = pieces
    # the headline figures, lifted from the pieces that own them
    sim = pieces.get("sim", {})
    for key in ("sim_time_s", "real_time_factor", "collisions"):
        if key in sim:
            out[key] = sim[key]
    if "map_accuracy" in pieces.get("mapper", {}):
        out["map_accuracy"] = pieces["mapper"]["map_accuracy"]
    path = run_dir / "metrics.json"
    path.write_text(json.dumps(out, indent=1, default=float))
    return path
