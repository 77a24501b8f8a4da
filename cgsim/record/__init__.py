"""Flight recording: MCAP writer (Foxglove schemas), topic encoders, reader, recovery.

``McapRecorder`` (and ``progress.ProgressRecorder``) meet the loop's ``cgsim.run.recorder.Recorder``
protocol by their methods alone: nothing here imports run/ or any stage above world. The package
depends on nothing of cgsim but plain data types (``OccupancyMap``), the world's extrusion (the
obstacle cubes a log carries for Foxglove), the table reader, the writer lock and the errors.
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
