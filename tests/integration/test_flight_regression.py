"""Seeded closed-loop flights of the ITBR planners on the world presets (real MuJoCo).

Every flight goes through ``run_episode`` (physics at 500 Hz, ray-cast sensing, context mapping,
ITBR at 10 Hz, SE(3) control); a flight is reproducible for its seed, so a change in behaviour
shows here as a number. Thresholds carry margins; the value measured at seed 0 is beside each.

Each flight runs once per session (``_flight`` is cached) and is shared between tests. ``ci``
flights are cut at ``CI_TIME_LIMIT_S`` (every ``cn`` flight on a dead end lands well before it).
Budget: ~20 flights, ~60 s of CPU (about 1.5-2.5 min on two loaded cores).
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import tomllib
from functools import cache

import numpy as np
import pytest

from cgsim.paths import shared_maps_dir
from cgsim.planning import ItbrGuidance, load_planner_config
from cgsim.run.episode import EpisodeConfig, run_episode
from cgsim.run.results import EpisodeResult, Outcome
from cgsim.world.presets import list_presets, load_world

pytestmark = pytest.mark.slow

PRESETS = {p.name: p.path for p in list_presets()}
DEAD_ENDS = sorted(n for n in PRESETS if n.startswith("dead_end"))
CI_TIME_LIMIT_S = 60.0
"""cn needs 27-43 s on the dead ends (measured: dead_end 28.4 s, dead_end_wide 42.8 s)."""


def _skip_without_shared_maps(name: str) -> None:
    """Skip a preset whose map lives in the shared maps folder when that file is absent."""
    ref = tomllib.loads(PRESETS[name].read_text()).get("map", {}).get("file", "")
    if ref.startswith("shared:") and not (shared_maps_dir() / ref[len("shared:") :]).is_file():
        pytest.skip(
            f"{name} needs {ref[len('shared:') :]} under the shared maps folder "
            f"{shared_maps_dir()} (absent; set CGSIM_SHARED_MAPS)"
        )


@cache
def _flight(
    world_name: str, planner: str, seed: int = 0, time_limit_s: float | None = None
) -> EpisodeResult:
    _skip_without_shared_maps(world_name)
    world = load_world(world_name)
    if time_limit_s is not None:
        world = dataclasses.replace(world, time_limit_s=time_limit_s)
    guidance = ItbrGuidance(load_planner_config(planner))
    return run_episode(world, guidance, EpisodeConfig(seed=seed), planner_name=planner)


def _ci(world_name: str) -> EpisodeResult:
    return _flight(world_name, "ci", 0, CI_TIME_LIMIT_S)


def _replayable(result: EpisodeResult) -> dict:
    """The summary without the fields that depend on the machine's speed."""
    timing = ("wall_time_s", "real_time_factor")
    return {k: v for k, v in result.summary().items() if k not in timing}


@pytest.mark.parametrize("world_name", sorted(PRESETS))
def test_oracle_reaches_every_goal_without_collision(world_name: str) -> None:
    r = _flight(world_name, "oracle")
    assert r.outcome is Outcome.GOAL, r.summary()
    assert r.final_dist_to_goal_m <= 0.2  # measured 0.199 (the goal tolerance)
    # oracle flies close to the shortest path: SPL measured 0.94 (street_blocks_diagonal) - 1.00
    assert r.spl >= 0.85, r.summary()
    # the drone's centre keeps clear of the walls (radius 0.1 m; measured >= 0.2 m)
    assert r.min_clearance_m >= 0.1, r.summary()


@pytest.mark.parametrize("world_name", DEAD_ENDS)
def test_cn_escapes_every_dead_end_with_a_longer_path_than_oracle(world_name: str) -> None:
    cn, oracle = _flight(world_name, "cn"), _flight(world_name, "oracle")
    assert cn.outcome is Outcome.GOAL, cn.summary()
    assert cn.min_clearance_m >= 0.1, cn.summary()  # measured >= 0.3 m
    # cn only learns of the trap by flying into it: measured 26.6 / 19.6 m (dead_end),
    # 34.2 / 22.5 (deep), 39.7 / 26.2 (wide), 25.6 / 19.4 (cluttered): ratios 1.32-1.52
    assert cn.path_length_m >= 1.15 * oracle.path_length_m, (cn.summary(), oracle.summary())
    assert cn.spl < oracle.spl  # measured 0.64-0.77 against 0.97-1.00
    assert cn.spl >= 0.5, cn.summary()  # measured >= 0.64: it escapes, it does not wander
    assert cn.flight_time_s < CI_TIME_LIMIT_S - 10.0  # measured <= 42.8 s (dead_end_wide)


@pytest.mark.parametrize("world_name", DEAD_ENDS)
def test_ci_is_stuck_in_every_dead_end(world_name: str) -> None:
    """ci forgets what it saw and keeps flying back into the trap: no goal within 60 s."""
    ci, cn = _ci(world_name), _flight(world_name, "cn")
    assert ci.outcome is Outcome.TIMEOUT, ci.summary()
    # measured final distance 8.9 - 10.3 m of 18-22 m start-goal, while cn landed in <= 42.8 s
    assert ci.final_dist_to_goal_m >= 4.0, ci.summary()
    assert ci.path_length_m >= 0.8 * cn.path_length_m  # measured 35.9-48.6 m flown: not idle


def test_same_seed_same_flight_and_another_seed_differs() -> None:
    first = _flight("dead_end", "cn", 0)  # cached: shared with the tests above
    again = _fly_uncached("dead_end", "cn", 0)
    assert _replayable(again) == _replayable(first)
    np.testing.assert_array_equal(again.flown_path_w, first.flown_path_w)
    other = _fly_uncached("dead_end", "cn", 1)
    assert other.outcome is Outcome.GOAL, other.summary()
    assert _replayable(other) != _replayable(first)
    # measured: seed 1 flies a different path (length differs by centimetres to metres)
    n = min(len(other.flown_path_w), len(first.flown_path_w))
    assert np.abs(other.flown_path_w[:n] - first.flown_path_w[:n]).max() > 1e-3


def test_per_scan_series_of_a_cn_flight() -> None:
    """Distance to goal, explored area and N_eff per scan (10 Hz) agree with the summary."""
    r = _flight("dead_end", "cn")
    s = r.series
    n = len(s.t_s)
    assert len(s.dist_to_goal_m) == len(s.explored_area_m2) == len(s.n_eff) == n
    assert n == pytest.approx(10 * r.flight_time_s, abs=2)  # measured 284 scans in 28.4 s
    dist, area, neff = map(np.asarray, (s.dist_to_goal_m, s.explored_area_m2, s.n_eff))
    d0 = dist[0]
    assert d0 == pytest.approx(18.0, abs=0.01)  # start (3, 12) to goal (21, 12)
    np.testing.assert_allclose(neff, (d0 - dist) / area, rtol=1e-12)
    assert np.all(np.diff(area) >= 0)  # the context map only grows
    assert area[-1] <= r.explored_area_m2 + 1e-9  # measured 230.8 m^2 at the end
    assert dist[-1] <= 0.35  # the last scan is within 0.1 s of landing (measured 0.26 m)
    # the trap costs efficiency: N_eff at the end measured 0.077 m of progress per m^2 seen
    assert 0.03 <= neff[-1] <= 0.2


def _fly_uncached(world_name: str, planner: str, seed: int) -> EpisodeResult:
    return _flight.__wrapped__(world_name, planner, seed)


def test_fly_command_prints_the_json_summary() -> None:
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "cgsim.cli",
            "fly",
            "dead_end",
            "--planner",
            "cn",
            "--no-log",
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    lines = [ln for ln in out.stdout.splitlines() if ln.strip()]
    assert len(lines) == 1, out.stdout  # one JSON line, nothing else on stdout
    summary = json.loads(lines[0])
    for key in (
        "planner",
        "success",
        "outcome",
        "path_length_m",
        "flight_time_s",
        "explored_area_m2",
        "spl",
        "final_dist_to_goal_m",
        "n_replans",
        "wall_time_s",
    ):
        assert key in summary, (key, summary)
    assert summary["planner"] == "cn"
    assert summary["success"] is True and summary["outcome"] == "goal"
    assert "reason" not in summary  # the outcome says it once
    # the same seeded flight as in-process (seed 0): measured 26.56 m, 28.38 s, SPL 0.744
    ref = _flight("dead_end", "cn").summary()
    for key in ("path_length_m", "flight_time_s", "spl", "n_replans", "explored_area_m2"):
        assert summary[key] == ref[key], (key, summary[key], ref[key])
    assert summary["n_replans"] == pytest.approx(10 * summary["flight_time_s"], abs=2)
