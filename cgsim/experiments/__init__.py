"""cgsim.experiments: the paper's studies as sweeps (process pool or Ray), reports, tables and
plots; :mod:`cgsim.experiments.check` compares a sweep's outcomes with a baseline.

Names are imported lazily so a spawned sweep worker can pin its compute threads before numpy or
torch load (see :mod:`cgsim.experiments.worker`). No export shares its name with a submodule
(importing the submodule would rebind it): the per-group statistics are
``cgsim.experiments.aggregate.aggregate``.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "SweepConfig": "config",
    "load_sweep_config": "config",
    "list_studies": "config",
    "EpisodeSpec": "episodes",
    "plan_episodes": "episodes",
    "SweepOptions": "runner",
    "SweepSummary": "runner",
    "run_sweep": "runner",
    "read_rows": "results",
    "latest_rows": "results",
    "write_report": "report",
    "ReportConfig": "report",
    "write_results_page": "results_page",
    "wilson_interval": "stats",
    "mean_interval": "stats",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
