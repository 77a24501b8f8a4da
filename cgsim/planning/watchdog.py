"""The progress watchdog: notices a drone that has stopped getting anywhere and escalates.

Progress is movement: the drone makes progress when it leaves a disc of ``stall_radius_m``
around where it last made progress. When it has not for ``stall_s`` (and it is not at the goal)
the watchdog fires, and each firing without real movement since (``reset_distance_m`` from where
the first one fired) asks for a stronger recovery:

1. ``"fresh"``: forget the previous path and search again (RRT* with a larger budget, then the
   grid search);
2. ``"relax"``: plan with relaxed clearance (obstacles inflated by the drone radius only, the
   B-spline and reward clearance targets just above it) for ``recovery_s``;
3. ``"back_out"``: fly back ``back_out_m`` along the flown path, then plan afresh;

and then round again. The guidance logs every firing with what it does.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np


class Recovery(StrEnum):
    """What a firing asks for (logged by value in ``ItbrPlan.recovery``)."""

    FRESH = "fresh"
    RELAX = "relax"
    BACK_OUT = "back_out"


RECOVERIES: tuple[Recovery, ...] = (Recovery.FRESH, Recovery.RELAX, Recovery.BACK_OUT)
"""The order in which successive firings of one stall escalate."""


@dataclass(frozen=True)
class Firing:
    """One firing of the watchdog: when, how long the drone had stalled, what to do."""

    t_s: float
    stalled_s: float
    recovery: Recovery
    level: int
    """1 for the first firing of a stall, 2 for the next, ..."""


class ProgressWatchdog:
    """Fires when the drone stays within ``stall_radius_m`` of one point for ``stall_s``."""

    def __init__(self, stall_s: float, stall_radius_m: float, reset_distance_m: float):
        self.stall_s = stall_s
        self.stall_radius_m = stall_radius_m
        self.reset_distance_m = reset_distance_m
        self._anchor_xy: np.ndarray | None = None
        self._anchor_t = 0.0
        self._first_fire_xy: np.ndarray | None = None
        self._level = 0

    def reset(self) -> None:
        self._anchor_xy = None
        self._first_fire_xy = None
        self._level = 0

    @property
    def stalled(self) -> bool:
        """True from a stall's first firing until the drone gets going again."""
        return self._first_fire_xy is not None

    def update(self, t_s: float, pos_xy: np.ndarray, at_goal: bool) -> Firing | None:
        """Observe the drone at ``t_s``; returns a firing when it has stalled."""
        pos = np.asarray(pos_xy, dtype=float)[:2]
        if self._anchor_xy is None or np.linalg.norm(pos - self._anchor_xy) > self.stall_radius_m:
            self._anchor_xy, self._anchor_t = pos.copy(), t_s
            if (
                self._first_fire_xy is not None
                and np.linalg.norm(pos - self._first_fire_xy) > self.reset_distance_m
            ):
                self._first_fire_xy, self._level = None, 0  # it got going again
            return None
        stalled = t_s - self._anchor_t
        if at_goal or stalled < self.stall_s:
            return None
        if self._first_fire_xy is None:
            self._first_fire_xy = pos.copy()
        self._level += 1
        self._anchor_t = t_s  # the next firing needs another stall_s without progress
        recovery = RECOVERIES[(self._level - 1) % len(RECOVERIES)]
        return Firing(t_s, stalled, recovery, self._level)
