"""Flight recording: MCAP writer (Foxglove schemas), reader, recovery.

``McapRecorder`` implements the loop's ``cgsim.run.recorder.Recorder`` contract (which also holds
``NullRecorder`` and ``TeeRecorder``). Apart from that contract, this package depends on nothing
of cgsim but plain data types (``OccupancyMap``), the world's extrusion (the obstacle cubes a log
carries for Foxglove) and the errors.
"""

from cgsim.record.flight_log import (
    FlightLog,
    GridFrame,
    PlanFrame,
    ScanFrame,
    StateSeries,
    TextEntry,
)
from cgsim.record.reader import log_info, read_log
from cgsim.record.recovery import recover
from cgsim.record.writer import McapRecorder, RecorderConfig

__all__ = [
    "FlightLog",
    "GridFrame",
    "McapRecorder",
    "PlanFrame",
    "RecorderConfig",
    "ScanFrame",
    "StateSeries",
    "TextEntry",
    "log_info",
    "read_log",
    "recover",
]
