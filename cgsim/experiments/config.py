"""Sweep configs: a TOML study file parsed into typed dataclasses, checked field by field.

A study is the grid worlds x planners x seeds x initial-context fractions. Its ``[[worlds]]``
entries are world specs (:class:`~cgsim.world.schema.WorldSpec`, the schema of ``worlds/*.toml``),
or references to presets by name, glob or TOML path that may override ``name``, ``family``,
``description`` and ``time_limit_s``. Every world is resolved to its spec here; whether a planner
exists, and whether each world builds, is checked at plan time (:mod:`cgsim.experiments.episodes`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from cgsim.errors import ConfigError
from cgsim.tables import from_table, read_toml, setting
from cgsim.world.presets import match_presets, preset_names, world_spec
from cgsim.world.schema import WorldSpec, spec_from_table

STUDIES_PACKAGE = "cgsim.experiments.studies"

STUDY_KEYS = {
    "name",
    "description",
    "planners",
    "seeds",
    "initial_context",
    "sensor",
    "logs",
    "worlds",
    "time_limit_s",
    "check",  # the tolerances of `cgsim check` (read by cgsim.experiments.check_config)
}
GLOB_CHARS = "*?["
MAX_SEEDS = 10_000
"""The most seeds a study may ask for (a bigger grid is a typo, not a study)."""


@dataclass(frozen=True)
class PresetEntry:
    """A ``[[worlds]]`` entry naming a preset (name, glob or world TOML) and what it overrides."""

    preset: str
    name: str | None = None
    """Not with a glob (each match keeps its preset name)."""
    family: str | None = None
    description: str | None = None
    time_limit_s: float | None = setting(None, gt=0)


@dataclass
class SweepConfig:
    """A parsed study: the episode grid and the per-episode options."""

    name: str
    source: str
    """The TOML file it came from."""
    worlds: list[WorldSpec]
    """Every world of the grid, globs expanded, the study's time limit applied."""
    planners: list[str]
    seeds: list[int]
    initial_context: list[float] = field(default_factory=lambda: [0.0])
    sensor: str = "planar_360"
    logs: bool = False
    """Write one MCAP log per episode (the CLI's --logs/--no-logs overrides)."""
    time_limit_s: float | None = None
    """The time limit of every world that sets none of its own."""
    description: str = ""

    @property
    def n_episodes(self) -> int:
        return len(self.worlds) * len(self.planners) * len(self.seeds) * len(self.initial_context)


def list_studies() -> list[str]:
    """Names of the studies shipped as package data."""
    root = resources.files(STUDIES_PACKAGE)
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".toml"))


def study_path(name_or_path: str | Path) -> Path:
    """A study file path from a shipped study name or a path to a TOML file."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise ConfigError(f"{path}: study file not found")
        return path
    candidate = Path(str(resources.files(STUDIES_PACKAGE).joinpath(f"{name_or_path}.toml")))
    if not candidate.is_file():
        raise ConfigError(
            f"unknown study {str(name_or_path)!r}: not a file and not a shipped study "
            f"(shipped: {', '.join(list_studies())})"
        )
    return candidate


def load_sweep_config(name_or_path: str | Path) -> SweepConfig:
    """Parse a study (shipped name or TOML path); any bad field raises ConfigError naming it."""
    path = study_path(name_or_path)
    return parse_sweep_config(read_toml(path, "study"), str(path))


def parse_sweep_config(data: dict[str, Any], source: str) -> SweepConfig:
    """Build a SweepConfig from TOML data; ``source`` names the file in error messages."""
    _no_unknown(data, STUDY_KEYS, source, "")
    name = _typed(data, "name", str, source, "", default=Path(source).stem)
    worlds_raw = data.get("worlds")
    if not isinstance(worlds_raw, list) or not all(isinstance(w, dict) for w in worlds_raw):
        raise ConfigError(
            f"{source}: field 'worlds' must be an array of tables ([[worlds]]), "
            f"got {type(worlds_raw).__name__}"
        )
    time_limit_s = _positive(data, "time_limit_s", source, "")
    worlds = _parse_worlds(worlds_raw, source, time_limit_s)
    planners = _str_list(data, "planners", source)
    seeds = _seeds(data.get("seeds", 1), source)
    fractions = _fractions(data.get("initial_context", [0.0]), source)
    config = SweepConfig(
        name=name,
        source=source,
        worlds=worlds,
        planners=planners,
        seeds=seeds,
        initial_context=fractions,
        sensor=_typed(data, "sensor", str, source, "", default="planar_360"),
        logs=_typed(data, "logs", bool, source, "", default=False),
        time_limit_s=time_limit_s,
        description=_typed(data, "description", str, source, "", default=""),
    )
    for label, grid in (
        ("worlds", worlds),
        ("planners", planners),
        ("seeds", seeds),
        ("initial_context", fractions),
    ):
        if not grid:
            raise ConfigError(f"{source}: field {label!r} is empty: the sweep would run no episode")
    return config


# --- worlds ---------------------------------------------------------------------------------------
def _parse_worlds(
    entries: list[dict[str, Any]], source: str, time_limit_s: float | None
) -> list[WorldSpec]:
    """Each entry's specs; explicit names must be unique, a glob's repeats of them are dropped."""
    explicit: list[WorldSpec] = []
    from_globs: list[WorldSpec] = []
    order: list[tuple[bool, WorldSpec]] = []
    for i, raw in enumerate(entries):
        where = f"worlds[{i}]"
        if "preset" in raw:
            specs, globbed = _preset_entry(raw, source, where)
        else:
            specs, globbed = [spec_from_table(raw, source, where, source=source)], False
        (from_globs if globbed else explicit).extend(specs)
        order.extend((globbed, s) for s in specs)
    names = [w.name for w in explicit]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise ConfigError(f"{source}: field 'worlds': duplicate world name(s) {dupes}; set 'name'")
    seen: set[str] = set()
    out = []
    for globbed, spec in order:
        if globbed and (spec.name in seen or spec.name in names):
            continue
        seen.add(spec.name)
        if spec.time_limit_s is None and time_limit_s is not None:
            spec = dataclasses.replace(spec, time_limit_s=time_limit_s)
        out.append(spec)
    return out


def _preset_entry(raw: dict[str, Any], source: str, where: str) -> tuple[list[WorldSpec], bool]:
    known = {f.name for f in dataclasses.fields(PresetEntry)}
    extra = sorted(set(raw) - known)
    if extra:
        raise ConfigError(
            f"{source}: {where}: field(s) {extra} cannot be set beside 'preset' "
            f"(a preset entry may override {sorted(known - {'preset'})})"
        )
    entry = from_table(PresetEntry, raw, source, where)
    globbed = any(c in entry.preset for c in GLOB_CHARS)
    if globbed:
        if entry.name is not None:
            raise ConfigError(f"{source}: {where}: a glob preset entry cannot set 'name'")
        names = match_presets(entry.preset)
        if not names:
            raise ConfigError(
                f"{source}: {where}.preset: pattern {entry.preset!r} matches no world preset "
                f"(known: {', '.join(preset_names())})"
            )
        refs: list[str | Path] = list(names)
    else:
        ref: str | Path = entry.preset
        if entry.preset.endswith(".toml") and not Path(entry.preset).is_absolute():
            beside = Path(source).parent / entry.preset
            ref = beside if beside.exists() else Path(entry.preset)
        refs = [ref]
    specs = []
    for ref in refs:
        try:
            spec = world_spec(ref)
        except ConfigError as exc:
            raise ConfigError(f"{source}: {where}.preset: {exc}") from None
        changes = {
            k: getattr(entry, k)
            for k in ("name", "family", "description", "time_limit_s")
            if getattr(entry, k) is not None
        }
        specs.append(dataclasses.replace(spec, **changes))
    return specs, globbed


# --- field helpers --------------------------------------------------------------------------------
def _label(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


def _no_unknown(raw: dict[str, Any], known: set[str], source: str, where: str) -> None:
    unknown = sorted(set(raw) - known)
    if unknown:
        place = f" in {where}" if where else ""
        raise ConfigError(f"{source}: unknown field(s){place} {unknown}; known: {sorted(known)}")


def _typed(raw: dict[str, Any], key: str, kind: type, source: str, where: str, default: Any = None):
    if key not in raw:
        return default
    value = raw[key]
    ok = isinstance(value, kind) and (kind is bool or not isinstance(value, bool))
    if not ok:
        raise ConfigError(
            f"{source}: field {_label(where, key)!r} must be {kind.__name__}, got {value!r}"
        )
    return value


def _positive(raw: dict[str, Any], key: str, source: str, where: str) -> float | None:
    if key not in raw:
        return None
    value = raw[key]
    if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
        raise ConfigError(
            f"{source}: field {_label(where, key)!r} must be a number > 0, got {value!r}"
        )
    return float(value)


def _str_list(data: dict[str, Any], key: str, source: str) -> list[str]:
    value = data.get(key)
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
        raise ConfigError(f"{source}: field {key!r} must be a list of names, got {value!r}")
    return list(dict.fromkeys(value))


def _seeds(value: Any, source: str) -> list[int]:
    """``seeds = 5`` means seeds 0..4; a list gives them explicitly."""
    if isinstance(value, int) and not isinstance(value, bool):
        if not 0 <= value <= MAX_SEEDS:
            raise ConfigError(
                f"{source}: field 'seeds' = {value}: must be a count in [0, {MAX_SEEDS}] or a list"
            )
        return list(range(value))
    if not isinstance(value, list) or not all(
        isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in value
    ):
        raise ConfigError(
            f"{source}: field 'seeds' must be a count or a list of integers >= 0, got {value!r}"
        )
    if len(value) > MAX_SEEDS:
        raise ConfigError(f"{source}: field 'seeds' lists {len(value)} seeds: at most {MAX_SEEDS}")
    return list(dict.fromkeys(value))


def _fractions(value: Any, source: str) -> list[float]:
    if isinstance(value, int | float) and not isinstance(value, bool):
        value = [value]
    if not isinstance(value, list) or not all(
        isinstance(v, int | float) and not isinstance(v, bool) and 0 <= v <= 1 for v in value
    ):
        raise ConfigError(
            f"{source}: field 'initial_context' must be fractions in [0, 1] "
            f"(0.2 = 20 % revealed), got {value!r}"
        )
    return list(dict.fromkeys(float(v) for v in value))
