"""A test module's flight, made once and logged to MCAP, for the ``flight`` fixture.

A module says which flight it reads with ``FLIGHT``:

- a ``SyntheticFlightConfig``: recorder calls at the loop's rates replayed into the log, no
  physics (``Flight.events`` holds them);
- a ``FlightRequest``: flown as ``cgsim fly`` flies it (``Flight.result`` is its
  ``EpisodeResult``; the request's ``log_path`` is replaced);
- a dict of ``cgsim.fly`` keywords: flown through the Python API (``Flight.result`` is its
  ``cgsim.FlightResult``; ``log`` is set here).
"""

from __future__ import annotations

import dataclasses
import time
from functools import cached_property
from pathlib import Path
from typing import Any


@dataclasses.dataclass(frozen=True)
class Flight:
    path: Path
    """The MCAP log."""
    result: Any = None
    """The flight's result (None for a synthetic flight)."""
    events: list | None = None
    """A synthetic flight's recorder calls, in loop order (None for a flown one)."""
    wall_ns: tuple[int, int] = (0, 0)
    """Wall clock (``time.time_ns``) just before and just after the flight."""

    @cached_property
    def log(self):
        """The log read back (``cgsim.record.read_log``), read on first use."""
        from cgsim.record import read_log

        return read_log(self.path)


def make_flight(spec: Any, path: Path) -> Flight:
    """Make the flight ``spec`` describes (see the module docstring), logged to ``path``."""
    import cgsim
    from cgsim.record import McapRecorder
    from cgsim.record.synthetic import SyntheticFlightConfig, replay_events, synthetic_events
    from cgsim.run.flight import FlightRequest, fly

    before_ns = time.time_ns()
    if isinstance(spec, SyntheticFlightConfig):
        events = list(synthetic_events(spec))
        replay_events(McapRecorder(path), events)
        return Flight(path, events=events, wall_ns=(before_ns, time.time_ns()))
    if isinstance(spec, FlightRequest):
        result, log_path = fly(dataclasses.replace(spec, log_path=path))
        after_ns = time.time_ns()
        assert log_path == path
        return Flight(path, result=result, wall_ns=(before_ns, after_ns))
    if isinstance(spec, dict):
        result = cgsim.fly(**spec, log=path)
        after_ns = time.time_ns()
        assert result.success and result.log_path == path
        return Flight(path, result=result, wall_ns=(before_ns, after_ns))
    raise TypeError(f"FLIGHT must be a SyntheticFlightConfig, FlightRequest or dict, got {spec!r}")
