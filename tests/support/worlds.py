"""Small worlds and studies for the tests that fly whole studies (a few seconds per flight).

A world function returns world-spec TOML: a world file with ``prefix=""``, or the body of a
study's ``[[worlds]]`` entry with ``prefix="worlds."`` (:func:`inline_worlds` writes those
entries). :func:`study_of_files` writes a study whose worlds are world files beside it.
"""

from __future__ import annotations

import json
from pathlib import Path


def _head(family: str, start: str, goal: str, time_limit_s: float | None) -> str:
    limit = f"time_limit_s = {time_limit_s}\n" if time_limit_s is not None else ""
    return f'family = "{family}"\nstart = {start}\ngoal = {goal}\n{limit}'


def small_dead_end(prefix: str = "", time_limit_s: float | None = None) -> str:
    """A 12 m dead end (3 m wide, 2 m deep U, no clutter) from (2, 6) to (10, 6)."""
    return (
        _head("dead_end", "[2.0, 6.0]", "[10.0, 6.0]", time_limit_s)
        + f"""[{prefix}map]
generator = "dead_end"
seed = 1
resolution_m = 0.2
[{prefix}map.params]
size_m = 12.0
u_width_m = 3.0
u_depth_m = 2.0
n_clutter = 0
endpoint_margin_m = 2.0
jitter_m = 0.0
"""
    )


def small_forest(prefix: str = "", time_limit_s: float | None = None) -> str:
    """A 10 m forest from (1.5, 1.5) to (8.5, 8.5)."""
    return (
        _head("forest", "[1.5, 1.5]", "[8.5, 8.5]", time_limit_s)
        + f"""[{prefix}map]
generator = "forest"
seed = 2
resolution_m = 0.2
params = {{ size_m = 10.0 }}
"""
    )


def inline_worlds(worlds: dict[str, str]) -> str:
    """``[[worlds]]`` entries named by the keys, each with its body (a world built with
    ``prefix="worlds."``)."""
    return "".join(f'\n[[worlds]]\nname = "{name}"\n{body}' for name, body in worlds.items())


def study_of_files(
    root: Path,
    name: str,
    planners: list[str],
    seeds: int,
    worlds: dict[str, str],
    file: str | None = None,
) -> Path:
    """Write each world of ``worlds`` (name: world TOML) to ``root/<name>.toml`` and a study
    ``name`` of them to ``root/<file>`` (default ``<study name>.toml``); the study's path."""
    entries = ""
    for world, text in worlds.items():
        (root / f"{world}.toml").write_text(text)
        entries += f'[[worlds]]\npreset = "{world}.toml"\nname = "{world}"\n'
    path = root / (file or f"{name}.toml")
    path.write_text(
        f'name = "{name}"\nplanners = {json.dumps(planners)}\nseeds = {seeds}\n{entries}'
    )
    return path


def tiny_study(seeds: int = 1, logs: bool = False) -> str:
    """Study TOML "tiny": oracle over 1.5 m in front of a generated dead end (a flight of
    about a second), for tests of what a sweep does around its flights."""
    return f"""
name = "tiny"
planners = ["oracle"]
seeds = {seeds}
logs = {str(logs).lower()}

[[worlds]]
name = "short"
start = [3.0, 12.0]
goal = [4.5, 12.0]
[worlds.map]
generator = "dead_end"
seed = 0
resolution_m = 0.2
params = {{ size_m = 24.0, u_width_m = 6.0, u_depth_m = 4.5 }}
"""
