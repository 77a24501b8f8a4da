"""The ITBR planner: planning maps per default policy, RRT* + B-spline mean path, sampling, weights.

Grids and arrays only (no MuJoCo). Entry points: :func:`load_planner_config` and
:class:`ItbrGuidance`; new default policies plug in through :func:`register_provider`.
"""

from cgsim.planning.config import ItbrConfig, list_planner_presets, load_planner_config
from cgsim.planning.itbr import ItbrGuidance
from cgsim.planning.maps import PlanningMap, PlanningMapProvider
from cgsim.planning.plan import ItbrPlan, ItbrStats
from cgsim.planning.providers import make_provider, provider_names, register_provider

__all__ = [
    "ItbrConfig",
    "ItbrGuidance",
    "ItbrPlan",
    "ItbrStats",
    "PlanningMap",
    "PlanningMapProvider",
    "list_planner_presets",
    "load_planner_config",
    "make_provider",
    "provider_names",
    "register_provider",
]
