"""What a guidance component is told at each replan: the context so far and the latest scan."""

from __future__ import annotations

from dataclasses import dataclass

from cgsim.mapping.context import ContextMap
from cgsim.types import Beams2D


@dataclass
class Observation:
    """Everything observed up to now."""

    context: ContextMap
    """Accumulated context map (all scans so far, plus any initial context)."""
    last_scan: Beams2D
    """The most recent scan only (the context-ignorant policy plans on this alone)."""
    t_s: float = 0.0
    """Flight time of the observation (providers that re-predict on a timer read it)."""
