"""Recording: bus messages to Rerun (``run.rrd``) and MCAP (``run.mcap``), and replay of an MCAP onto the bus.

``RerunWriter`` and ``McapWriter`` are plain objects (one method per message type, ``record`` to dispatch);
``RecordingSink`` queues payloads and writes both from one thread (the core of ``services.recorder``).
Reading back lives in :mod:`services.recording.replay` (``replay``, ``list_channels``, ``iter_messages``);
it is not imported here so that ``python -m services.recording.replay`` runs cleanly.
"""

from ..grid_mirror import GridMirror, occupancy_to_grey
from .mcap_writer import RAW_ENCODING, McapWriter, raw_schema_name
from .rerun_writer import RerunWriter, RobotModel, make_blueprint
from .sink import RecordingSink, SinkCounts

__all__ = [
    "RAW_ENCODING",
    "GridMirror",
    "McapWriter",
    "RecordingSink",
    "RerunWriter",
    "RobotModel",
    "SinkCounts",
    "make_blueprint",
    "occupancy_to_grey",
    "raw_schema_name",
]
