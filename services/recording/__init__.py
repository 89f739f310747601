"""Recording: bus messages to MCAP segments (``run-NNN.mcap``) and Rerun (``run.rrd``), recovery after a crash,
and replay of a recording onto the bus.

``McapSegments`` and ``RerunWriter`` are plain objects; ``RecordingSink`` queues samples, checks them and
writes both from one thread (the core of ``services.recorder``); :mod:`.recover` closes what a crash or a full
disk left. Reading back lives in :mod:`services.recording.replay` (``replay``, ``list_channels``,
``iter_messages``); it is not imported here so that ``python -m services.recording.replay`` runs cleanly.
"""

from ..grid_mirror import GridMirror, occupancy_to_grey
from .mcap_writer import McapSegments, segment_paths
from .rerun_writer import RerunWriter, RobotModel, make_blueprint
from .sink import RecordingSink, SinkCounts

__all__ = [
    "GridMirror",
    "McapSegments",
    "RecordingSink",
    "RerunWriter",
    "RobotModel",
    "SinkCounts",
    "make_blueprint",
    "occupancy_to_grey",
    "segment_paths",
]
