"""The watchdog's recoveries: what each firing of the progress watchdog starts, and when it ends.

A firing (:class:`~cgsim.planning.watchdog.Firing`) asks for a recovery; this module turns it into
an :class:`ActiveRecovery` the replan acts on: ``"fresh"`` (one replan searching afresh with a
larger RRT* budget), ``"relax"`` (relaxed clearance for ``recovery_s``) or ``"back_out"`` (fly back
``back_out_m`` along the flown path, kept in a :class:`Trail`). A back-out with nothing flown to
back out along relaxes instead.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from cgsim.planning.config import ItbrConfig
from cgsim.planning.watchdog import Firing, Recovery

TRAIL_KEEP = 600
"""Positions the watchdog's back-out may walk back along (60 s at 10 Hz: far more than
``watchdog.back_out_m`` of flying); older ones are dropped so a long flight stays flat in memory."""
BACK_OUT_REACHED_M = 0.2
"""A back-out ends when the drone is this near its target."""


@dataclass(frozen=True)
class ActiveRecovery:
    """A watchdog recovery in force."""

    kind: Recovery
    since_s: float
    until_s: float
    what: str
    """What it does, for the warning the guidance logs."""
    target_xy: np.ndarray | None = None
    """The back-out target."""


class Trail:
    """The drone's positions at every replan (the latest ``TRAIL_KEEP``), to back out along."""

    def __init__(self) -> None:
        self.points: list[np.ndarray] = []

    def add(self, pos_xy: np.ndarray) -> None:
        self.points.append(pos_xy)
        if len(self.points) > TRAIL_KEEP:
            del self.points[: len(self.points) - TRAIL_KEEP]

    def back_along(self, distance_m: float) -> np.ndarray:
        """The point ``distance_m`` back along the trail (its first point if it is shorter)."""
        trail = self.points
        travelled = 0.0
        for i in range(len(trail) - 1, 0, -1):
            travelled += float(np.linalg.norm(trail[i] - trail[i - 1]))
            if travelled >= distance_m:
                return trail[i - 1].copy()
        return trail[0].copy()


def start_recovery(
    firing: Firing, pos_xy: np.ndarray, trail: Trail, config: ItbrConfig
) -> ActiveRecovery:
    """The recovery a firing asks for, the drone at ``pos_xy``."""
    wd, radius = config.watchdog, config.safety.drone_radius_m
    if firing.recovery == Recovery.FRESH:
        n = int(round(config.rrt.iterations * wd.fresh_iterations_factor))
        return ActiveRecovery(
            Recovery.FRESH,
            firing.t_s,
            firing.t_s,
            f"planning afresh ({n} RRT* iterations, previous path dropped, grid search behind it)",
        )
    until = firing.t_s + wd.recovery_s
    if firing.recovery == Recovery.RELAX:
        inflation = radius + wd.relaxed_margin_m
        return ActiveRecovery(
            Recovery.RELAX,
            firing.t_s,
            until,
            f"relaxing clearance for "
            f"{wd.recovery_s:g} s (inflation {inflation:.2f} m, "
            f"clearance targets {radius + wd.relaxed_clearance_m:.2f} m)",
        )
    target = trail.back_along(wd.back_out_m)
    if np.linalg.norm(target - pos_xy) <= wd.stall_radius_m:
        relax = start_recovery(
            dataclasses.replace(firing, recovery=Recovery.RELAX), pos_xy, trail, config
        )
        return ActiveRecovery(
            Recovery.RELAX, firing.t_s, until, "nothing flown to back out along; " + relax.what
        )
    return ActiveRecovery(
        Recovery.BACK_OUT,
        firing.t_s,
        until,
        f"backing out {wd.back_out_m:g} m along "
        f"the flown path to ({target[0]:.2f}, {target[1]:.2f})",
        target,
    )


def recovery_over(recovery: ActiveRecovery, t_s: float, pos_xy: np.ndarray) -> bool:
    """Whether ``recovery`` has ended at ``t_s`` (a 'fresh' one lasts one replan; a back-out ends
    when its target is reached)."""
    done = t_s > recovery.until_s
    if recovery.kind == Recovery.BACK_OUT and recovery.target_xy is not None:
        done |= bool(np.linalg.norm(pos_xy - recovery.target_xy) < BACK_OUT_REACHED_M)
    return done


def firing_message(
    firing: Firing, pos_xy: np.ndarray, goal_xy: np.ndarray, recovery: ActiveRecovery
) -> str:
    """The warning the guidance logs for a firing."""
    x, y = pos_xy[0], pos_xy[1]
    return (
        f"watchdog: no progress for {firing.stalled_s:.1f} s at ({x:.2f}, {y:.2f}), "
        f"{np.linalg.norm(pos_xy - goal_xy):.2f} m from the goal (stall {firing.level}); "
        f"{recovery.what}"
    )
