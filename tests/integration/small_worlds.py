"""Small worlds for the integration tests that fly whole studies (a few seconds per flight).

Each returns world-spec TOML: a world file with ``prefix=""``, or the body of a study's
``[[worlds]]`` entry with ``prefix="worlds."`` (the caller writes ``[[worlds]]`` and ``name``).
"""

from __future__ import annotations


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
