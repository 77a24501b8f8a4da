"""``cgsim check``: regression tests of flight outcomes against a baseline results file.

- :mod:`~cgsim.experiments.check.run`: fly a study (or read a sweep's rows) and compare, or write
  a new baseline;
- :mod:`~cgsim.experiments.check.config`: the metrics, their tolerances and a study's ``[check]``
  table;
- :mod:`~cgsim.experiments.check.baseline`: the baseline file (a header recording what flew it);
- :mod:`~cgsim.experiments.check.compare`: episode by episode and per group, with paired tests;
- :mod:`~cgsim.experiments.check.output`: the text table and JUnit XML.

Names are imported lazily (a sweep worker imports this package before it pins its threads).
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "CheckRequest": "run",
    "CheckReport": "run",
    "BaselineWritten": "run",
    "run_check": "run",
    "update_baseline": "run",
    "CheckSettings": "config",
    "Tolerance": "config",
    "parse_tolerance_option": "config",
    "Baseline": "baseline",
    "Provenance": "baseline",
    "read_baseline": "baseline",
    "write_baseline": "baseline",
    "Comparison": "compare",
    "format_text": "output",
    "junit_xml": "output",
    "write_junit": "output",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
