"""cgsim: a MuJoCo drone testbed for bounded-rational navigation in unknown worlds.

The Python API (:mod:`cgsim.api`) is imported on first use, so ``import cgsim`` stays cheap (no
MuJoCo, torch or OMPL until a flight needs them)::

    import cgsim
    result = cgsim.fly("dead_end", planner="cg", seed=3)
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

if TYPE_CHECKING:
    from cgsim.api import FlightResult, FlightSeries, fly, load_world, read_log, sweep

__all__ = ["FlightResult", "FlightSeries", "__version__", "fly", "load_world", "read_log", "sweep"]
_API = frozenset(__all__) - {"__version__"}


def __getattr__(name: str) -> Any:
    if name in _API:
        return getattr(importlib.import_module("cgsim.api"), name)
    raise AttributeError(f"module 'cgsim' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_API])
