"""Recording: bus messages to MCAP segments (``run-NNN.mcap``) and Rerun (``run.rrd``), recovery after a crash,
and replay of a recording onto the bus.

``McapSegments`` and ``RerunWriter`` are plain objects; ``RecordingSink`` queues samples, checks them and
writes both from one thread (the core of ``services.recorder``); :mod:`.recover` closes what a crash or a full
disk left; :mod:`.live` says where a recording also streams; :mod:`.fleet` where each robot of a fleet is
drawn. Reading back lives in :mod:`.replay`. The names below are imported on first use, so that importing a
light module of this package (``.live``, ``.recover``, ``.fleet``) does not import Rerun.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = [
    "FleetLayout",
    "GridMirror",
    "LiveStream",
    "McapSegments",
    "RecordingSink",
    "RerunWriter",
    "RobotModel",
    "SinkCounts",
    "make_blueprint",
    "occupancy_to_grey",
    "segment_paths",
]

_WHERE = {"FleetLayout": ".fleet", "GridMirror": "..grid_mirror", "occupancy_to_grey": "..grid_mirror",
          "LiveStream": ".live",
          "McapSegments": ".mcap_writer", "segment_paths": ".mcap_writer", "RerunWriter": ".rerun_writer",
          "RobotModel": ".rerun_writer", "make_blueprint": ".rerun_writer", "RecordingSink": ".sink",
          "SinkCounts": ".sink"}


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(_WHERE[name], __name__), name)
