"""What ``cgsim check`` compares and how strictly: the metrics, their tolerances, a study's
``[check]`` table.

A tolerance is how much a metric may get worse before it counts as a regression: a number in the
metric's unit (``spl = 0.02``, ``success_rate = 0.1`` = 10 points) or a percentage of the
baseline's value (``path_length_m = "5%"``). Improvements beyond the tolerance are reported as
"better"; they never fail a check.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path

from cgsim.errors import ConfigError
from cgsim.experiments.config import SweepConfig, parse_sweep_config, study_path
from cgsim.tables import from_table, read_toml, setting


@dataclass(frozen=True)
class Metric:
    """A flight metric the check compares."""

    name: str
    higher_is_better: bool
    successes_only: bool
    """Compared only where both flights reached the goal (a failed flight's path length or
    flight time says nothing about how well it flew)."""
    digits: int
    """Decimals shown in tables."""


METRICS: dict[str, Metric] = {
    m.name: m
    for m in (
        Metric("success_rate", higher_is_better=True, successes_only=False, digits=3),
        Metric("path_length_m", higher_is_better=False, successes_only=True, digits=2),
        Metric("spl", higher_is_better=True, successes_only=False, digits=3),
        Metric("flight_time_s", higher_is_better=False, successes_only=True, digits=2),
    )
}
EPISODE_METRICS = ("path_length_m", "spl", "flight_time_s")
"""Compared per episode (success is compared per episode as a flip, not a rate)."""


@dataclass(frozen=True)
class Tolerance:
    """How much worse a metric may get: ``value`` in its unit, or a fraction of the baseline."""

    value: float
    relative: bool = False

    def allowed(self, baseline: float) -> float:
        """The allowed worsening, in the metric's unit, from a baseline value."""
        return self.value * abs(baseline) if self.relative else self.value

    def __str__(self) -> str:
        return f"{100 * self.value:g}%" if self.relative else f"{self.value:g}"


DEFAULT_TOLERANCES: dict[str, Tolerance] = {
    "success_rate": Tolerance(0.0),
    "path_length_m": Tolerance(0.05, relative=True),
    "spl": Tolerance(0.02),
    "flight_time_s": Tolerance(0.05, relative=True),
}
TOLERANCE_HINT = "a number >= 0 in the metric's unit or a percentage of the baseline like '5%'"


def parse_tolerance(value: object, where: str, name: str) -> Tolerance:
    """One tolerance from a TOML value or the text after ``=`` in ``--tolerance``."""
    number: float | None = None
    relative = False
    if isinstance(value, int | float) and not isinstance(value, bool):
        number = float(value)
    elif isinstance(value, str):
        text = value.strip()
        relative = text.endswith("%")
        try:
            number = float(text.removesuffix("%").strip())
        except ValueError:
            number = None
        if number is not None and relative:
            number /= 100.0
    if number is None or not math.isfinite(number) or number < 0:
        raise ConfigError(f"{where}: field {name!r} = {value!r}: must be {TOLERANCE_HINT}")
    return Tolerance(number, relative)


def parse_tolerance_option(text: str, flag: str = "--tolerance") -> dict[str, Tolerance]:
    """``"path_length_m=5%,spl=0.02"`` -> tolerances by metric; a bad item names itself."""
    out: dict[str, Tolerance] = {}
    for item in (part.strip() for part in text.split(",")):
        if not item:
            continue
        name, sep, value = (s.strip() for s in item.partition("="))
        if not sep or not name or not value:
            raise ConfigError(f"{flag}: {item!r} must be METRIC=VALUE, e.g. 'path_length_m=5%'")
        if name not in METRICS:
            raise ConfigError(
                f"{flag}: {item!r}: unknown metric {name!r} (known: {', '.join(METRICS)})"
            )
        out[name] = parse_tolerance(value, flag, name)
    if not out:
        raise ConfigError(f"{flag}: {text!r} names no tolerance, e.g. 'path_length_m=5%,spl=0.02'")
    return out


class EpisodeMetrics(StrEnum):
    """What an episode's worsened metric does to a check (``[check] episode_metrics``)."""

    FAIL = "fail"
    """An episode whose metric got worse beyond its tolerance fails the check."""
    REPORT = "report"
    """It is shown; only lost successes and the group metrics fail."""


@dataclass(frozen=True)
class ToleranceTable:
    """``[check.tolerance]``: one entry per metric; a left-out metric keeps its default."""

    success_rate: float | str | None = None
    path_length_m: float | str | None = None
    spl: float | str | None = None
    flight_time_s: float | str | None = None


@dataclass(frozen=True)
class CheckTable:
    """The ``[check]`` table of a study TOML (every field optional)."""

    tolerance: ToleranceTable = field(default_factory=ToleranceTable)
    episode_metrics: EpisodeMetrics = setting(
        EpisodeMetrics.FAIL, choices=tuple(m.value for m in EpisodeMetrics)
    )
    require_significance: bool = False
    """An aggregate fails only when its paired test is also significant at ``confidence``."""
    confidence: float = setting(0.95, gt=0.5, lt=1.0)
    """Level of the intervals and of the significance flag."""


@dataclass(frozen=True)
class CheckSettings:
    """The rules one check applies (the study's ``[check]`` table, then the command line)."""

    tolerances: dict[str, Tolerance] = field(default_factory=lambda: dict(DEFAULT_TOLERANCES))
    episode_metrics_fail: bool = True
    require_significance: bool = False
    confidence: float = 0.95


def check_settings(
    table: CheckTable, where: str, overrides: dict[str, Tolerance] | None = None
) -> CheckSettings:
    """Tolerances: defaults, then the table's, then ``overrides`` (``--tolerance``)."""
    tolerances = dict(DEFAULT_TOLERANCES)
    for name in METRICS:
        value = getattr(table.tolerance, name)
        if value is not None:
            tolerances[name] = parse_tolerance(value, where, f"check.tolerance.{name}")
    tolerances.update(overrides or {})
    return CheckSettings(
        tolerances=tolerances,
        episode_metrics_fail=table.episode_metrics == EpisodeMetrics.FAIL,
        require_significance=table.require_significance,
        confidence=table.confidence,
    )


def load_check_study(name_or_path: str | Path) -> tuple[SweepConfig, CheckTable]:
    """A study (shipped name or TOML path) and its ``[check]`` table (defaults when absent)."""
    path = study_path(name_or_path)
    data = read_toml(path, "study")
    # the sweep's study schema does not know the check's table: take it out first
    table = from_table(CheckTable, data.pop("check", {}), str(path), "check")
    return parse_sweep_config(data, str(path)), table
