"""The replan's safety check: the plans swept against the certain obstacles, and the way out.

The executed plan (and the mean) are swept as chains of spheres of the drone's radius against
python-fcl boxes of the certain obstacles near the drone (:mod:`cgsim.planning.collision`); sweeps
that the distance field proves clear skip fcl altogether. The answer says what is flown, a
:class:`~cgsim.planning.config.SafetyAction`: the executed plan, the mean, or a braking stop
(``HOLD``). A drone already nearer a certain obstacle than its radius collides on every sweep from
where it is, so a hold there would never end: once the watchdog has seen it stalled, a plan that
keeps the clearance it has is flown instead (``ESCAPE``, or ``ESCAPE_MEAN`` for the mean).
"""

from __future__ import annotations

import numpy as np

from cgsim.planning.collision import BoxWorld, surely_clear, sweep_points
from cgsim.planning.config import SafetyAction, SafetyConfig
from cgsim.planning.maps import PlanningMap
from cgsim.planning.reward import EvaluationMap
from cgsim.world.spec import World

ESCAPE_CLEARANCE_FRACTION = 0.9
"""An escaping plan must keep this share of the clearance the drone has (the slack absorbs the
brake's drift) ..."""
ESCAPE_MIN_RADIUS_M = 0.01
"""... and at least this much: nearer than that, the drone holds."""


class SafetyCheck:
    """The fcl check of one flight's plans (``reset`` for each world)."""

    def __init__(self, config: SafetyConfig, occupied_threshold: float):
        """``occupied_threshold``: the planning map's obstacles (``rrt.occupied_threshold``)."""
        self.config = config
        self.occupied_threshold = occupied_threshold
        self._boxes: BoxWorld | None = None

    def reset(self, world: World) -> None:
        self._boxes = BoxWorld(world.map.frame, world.obstacle_height_m, self.config.fcl_window_m)

    def check(
        self,
        pm: PlanningMap,
        evaluation: EvaluationMap,
        start_w: np.ndarray,
        exec_w: np.ndarray,
        mean_w: np.ndarray,
        stalled: bool,
    ) -> tuple[SafetyAction, bool]:
        """(what is flown; whether the mean collides) for the executed plan ``exec_w`` and the
        mean ``mean_w`` from ``start_w``; ``stalled``: the watchdog has seen the drone stalled
        (an escape is allowed)."""
        cfg = self.config
        if not cfg.fcl_check or self._boxes is None:
            return SafetyAction.EXECUTED, False
        radius = cfg.drone_radius_m
        exec_pts = sweep_points(np.vstack([start_w, exec_w]), radius)
        mean_pts = sweep_points(np.vstack([start_w, mean_w]), radius)
        field, frame = evaluation.distance_m, evaluation.frame
        exec_clear = surely_clear(exec_pts[:, :2], radius, field, frame)
        mean_clear = surely_clear(mean_pts[:, :2], radius, field, frame)
        if exec_clear and mean_clear:
            return SafetyAction.EXECUTED, False
        certain = pm.certain(pm.occupied(self.occupied_threshold))
        self._boxes.update(certain, start_w[:2])
        mean_collides = not mean_clear and self._boxes.chain_collides(mean_pts, radius)
        if exec_clear or not self._boxes.chain_collides(exec_pts, radius):
            return SafetyAction.EXECUTED, mean_collides
        if not mean_collides:
            return SafetyAction.MEAN, mean_collides
        if stalled:
            near_m = self._boxes.clearance_m(start_w)
            if near_m < radius:
                return self._escape(start_w, exec_w, mean_w, near_m), mean_collides
        return SafetyAction.HOLD, mean_collides

    def _escape(
        self, start_w: np.ndarray, exec_w: np.ndarray, mean_w: np.ndarray, near_m: float
    ) -> SafetyAction:
        """An escape with the executed plan or the mean if that plan keeps the clearance
        ``near_m`` the drone has now (with a little slack for the brake's drift), else a hold."""
        assert self._boxes is not None
        radius = max(ESCAPE_CLEARANCE_FRACTION * near_m, ESCAPE_MIN_RADIUS_M)
        for action, plan_w in ((SafetyAction.ESCAPE, exec_w), (SafetyAction.ESCAPE_MEAN, mean_w)):
            if not self._boxes.path_collides(np.vstack([start_w, plan_w]), radius):
                return action
        return SafetyAction.HOLD
