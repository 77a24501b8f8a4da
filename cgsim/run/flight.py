"""Resolve what a user asked for (world, guidance, log) into one episode and fly it."""

from __future__ import annotations

import dataclasses
import datetime as _dt
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cgsim.errors import ConfigError
from cgsim.paths import logs_dir, portable_source
from cgsim.run.endpoints import DRONE_RADIUS_M, check_endpoints
from cgsim.run.episode import EpisodeConfig, run_episode
from cgsim.run.recorder import TeeRecorder
from cgsim.run.results import EpisodeResult
from cgsim.world.build import build_world
from cgsim.world.formats import MAP_EXTENSIONS
from cgsim.world.presets import load_world
from cgsim.world.scales import movingai_cell_m
from cgsim.world.schema import MapSpec, WorldSpec
from cgsim.world.spec import World


@dataclass
class FlightRequest:
    """Everything `cgsim fly` (or a sweep) needs to fly one episode."""

    world: str | Path | World
    """Preset name, world TOML path, map file (then ``start_xy`` and ``goal_xy`` are required), or
    a World built in code (e.g. from a sweep's world spec)."""
    planner: str | None = "cn"
    """Planner preset name or TOML path; ignored when waypoints are given."""
    waypoints: np.ndarray | None = None  # (M, 3) world, m
    """Scripted flight through these points after the start; a NaN z means flight altitude."""
    seed: int = 0
    """The flight's seed: the one place it is set (it becomes ``episode.seed``)."""
    resolution_m: float | None = None
    """Map file only: metres per cell (left out: the map family's scale, or the file's own)."""
    start_xy: tuple[float, float] | None = None  # world, m; map file only
    goal_xy: tuple[float, float] | None = None  # world, m; map file only
    log_path: str | Path | None = None
    """None: logs/<time>_<world>_<planner>_<seed>.mcap; "" disables logging."""
    episode: EpisodeConfig = field(default_factory=EpisodeConfig)
    """Rates and options; its seed is left at the default (``seed`` above sets it)."""
    extra_recorders: tuple = ()
    meta: dict[str, Any] = field(default_factory=dict)
    """Extra metadata for the log (e.g. a sweep's episode key)."""

    def __post_init__(self) -> None:
        if isinstance(self.seed, bool) or not isinstance(self.seed, int | np.integer):
            raise ConfigError(f"flight: seed must be an integer >= 0, got {self.seed!r}")
        if self.seed < 0:  # numpy's generators take no negative seeds
            raise ConfigError(f"flight: seed (--seed) must be >= 0, got {self.seed}")
        if self.episode.seed not in (EpisodeConfig.seed, self.seed):
            raise ConfigError(
                f"flight: seed set twice (seed={self.seed}, episode.seed={self.episode.seed}); "
                "set FlightRequest.seed only"
            )
        self.episode = dataclasses.replace(self.episode, seed=self.seed)
        if self.waypoints is not None:
            points = np.asarray(self.waypoints, dtype=float)
            if points.ndim != 2 or points.shape[0] == 0 or points.shape[1] not in (2, 3):
                raise ConfigError(
                    f"flight: waypoints must be (M, 2) or (M, 3) metres, got {points.shape}"
                )
            if points.shape[1] == 2:
                points = np.hstack([points, np.full((len(points), 1), np.nan)])
            if not np.isfinite(points[:, :2]).all():
                raise ConfigError("flight: waypoint x, y must be finite numbers")
            self.waypoints = points


def map_file_spec(
    path: str | Path,
    start_xy: tuple[float, float] | None,
    goal_xy: tuple[float, float] | None,
    resolution_m: float | None = None,
) -> WorldSpec:
    """The world spec of a map file flown (or viewed) from start to goal (family "file")."""
    path = Path(path)
    missing = [label for label, v in (("start", start_xy), ("goal", goal_xy)) if v is None]
    own_scale = path.suffix.lower() in (".yaml", ".yml") or movingai_cell_m(path) is not None
    if resolution_m is None and not own_scale:
        missing.insert(0, "resolution")
    if missing:
        raise ConfigError(f"{path}: a map file needs " + ", ".join(f"--{m}" for m in missing))
    assert start_xy is not None and goal_xy is not None
    return WorldSpec(
        start=start_xy,
        goal=goal_xy,
        map=MapSpec(file=str(path), resolution_m=resolution_m),
        name=path.stem,
        family="file",
    )


def resolve_world(request: FlightRequest) -> World:
    """The World a request names (a preset, a world TOML, a map file or a World as is)."""
    if isinstance(request.world, World):
        return request.world
    path = Path(request.world)
    if path.suffix.lower() in MAP_EXTENSIONS:
        spec = map_file_spec(path, request.start_xy, request.goal_xy, request.resolution_m)
        return build_world(spec)
    return load_world(request.world)


def make_guidance(request: FlightRequest, world: World):
    """(guidance, planner name, planner config dict for the log)."""
    if request.waypoints is not None:
        from cgsim.control.reference import ScriptedGuidance, WaypointTrajectory

        points = request.waypoints.copy()
        points[np.isnan(points[:, 2]), 2] = world.altitude_m
        waypoints = np.vstack([world.start_w, points])
        return (
            ScriptedGuidance(WaypointTrajectory(waypoints, max_speed_m_s=1.0)),
            "scripted",
            {"waypoints_w": waypoints.tolist()},
        )
    from cgsim.planning import ItbrGuidance, load_planner_config

    config = load_planner_config(request.planner or "cn")
    return ItbrGuidance(config), config.name, config.to_dict()


def drone_radius_m(request: FlightRequest) -> float:
    """The radius the start and goal are checked for: the planner preset's
    ``safety.drone_radius_m``, or the Crazyflie's bounding radius for a scripted flight."""
    if request.waypoints is not None:
        return DRONE_RADIUS_M
    from cgsim.planning import load_planner_config

    return load_planner_config(request.planner or "cn").safety.drone_radius_m


def default_log_path(world: str, planner: str, seed: int) -> Path:
    """logs/<time>_<world>_<planner>_<seed>.mcap"""
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    safe = re.sub(r"[^A-Za-z0-9_.-]+", "-", Path(world).stem)
    return logs_dir() / f"{stamp}_{safe}_{planner}_{seed}.mcap"


def fly(request: FlightRequest) -> tuple[EpisodeResult, Path | None]:
    """Fly one episode as requested; returns the result and the log path (None if not logged).

    Raises WorldError before any physics if the start or goal has too little room
    (``cgsim.run.endpoints``)."""
    world = resolve_world(request)
    check_endpoints(world, drone_radius_m(request))
    guidance, planner_name, planner_values = make_guidance(request, world)
    recorders: list[Any] = list(request.extra_recorders)
    log_path: Path | None = None
    mcap = None
    if request.log_path != "":
        from cgsim.record import McapRecorder

        log_path = (
            Path(request.log_path)
            if request.log_path
            else default_log_path(world.name, planner_name, request.seed)
        )
        mcap = McapRecorder(log_path)
        mcap.claim()  # one writer per log, before any physics (a second flight fails here)
        recorders.append(mcap)
    # the recorder adds cgsim_version, git_revision, python and created_utc (record/provenance.py)
    meta = {
        "planner_config": planner_values,
        "world_source": portable_source(world.source),
        "family": world.family,
        **request.meta,
    }
    recorder = TeeRecorder(*recorders)
    try:
        result = run_episode(world, guidance, request.episode, recorder, planner_name, meta)
    except KeyboardInterrupt as exc:
        if mcap is not None and mcap.part_path.exists():
            exc.add_note(
                f"the flight so far is in {mcap.part_path} "
                f"(`cgsim log recover {mcap.part_path}` makes it a log)"
            )
        raise
    finally:
        if mcap is not None:
            mcap.release()  # a no-op after a finished log; after an error the .part stays
    return result, log_path
