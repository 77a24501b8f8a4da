"""The contract between the episode loop and whatever produces setpoints.

Scripted waypoint flights (``cgsim.control.reference.ScriptedGuidance``) and the ITBR planner
(``cgsim.planning.itbr.ItbrGuidance``) both implement ``Guidance``. The loop calls ``update`` at
``replan_period_s`` and logs and scores what it returns (a ``GuidanceOutput``: the plan, a new map
prediction, the belief map for M_Acc); it calls ``setpoint`` at every physics step, so that must
be cheap.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from cgsim.mapping.observation import Observation
from cgsim.types import DroneState, GuidanceOutput, Setpoint
from cgsim.world.spec import World


class Guidance(Protocol):
    replan_period_s: float
    """Seconds between calls to ``update`` (``math.inf``: only the first, at t = 0)."""

    def reset(self, world: World, rng: np.random.Generator) -> None:
        """Start a new flight in ``world``. Only an oracle may read ``world.map``."""

    def update(self, t_s: float, state: DroneState, observation: Observation) -> GuidanceOutput:
        """Replan from the current state and everything observed so far; say what it made."""
        ...

    def setpoint(self, t_s: float) -> Setpoint:
        """The reference at time ``t_s`` (between updates, follow the last plan)."""
        ...
