"""`cgsim fly WORLD`: one headless flight (planner or scripted waypoints), JSON summary."""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from cgsim import strict_json
from cgsim.errors import ConfigError
from cgsim.run.episode import EpisodeConfig
from cgsim.run.flight import FlightRequest, fly


def parse_xy(text: str | None, label: str) -> tuple[float, float] | None:
    """'x,y' in metres (None stays None); a bad value names the flag."""
    if text is None:
        return None
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise ConfigError(f"--{label} must be 'x,y' in metres, got {text!r}") from None
    return x, y


def parse_waypoints(text: str, altitude_m: float = math.nan) -> np.ndarray:
    """'x,y,z;x,y,z' -> (M, 3) metres; a left-out z is ``altitude_m`` (NaN: flight altitude)."""
    points = []
    for i, chunk in enumerate(p for p in text.replace(" ", "").split(";") if p):
        try:
            values = [float(v) for v in chunk.split(",")]
        except ValueError:
            raise ConfigError(
                f"--waypoints: waypoint {i + 1} {chunk!r} is not numbers 'x,y,z'"
            ) from None
        if len(values) == 2:
            values.append(altitude_m)
        if len(values) != 3:
            raise ConfigError(f"--waypoints: waypoint {i + 1} {chunk!r} needs 2 or 3 numbers")
        points.append(values)
    if not points:
        raise ConfigError("--waypoints: no waypoints given")
    return np.asarray(points)


def add_map_file_args(p: argparse.ArgumentParser) -> None:
    """--resolution/--start/--goal for a world given as a map file (shared by `fly` and `view`)."""
    p.add_argument(
        "--resolution",
        type=float,
        help="map file only: metres per cell (default: the map family's scale, e.g. Berlin 0.1)",
    )
    p.add_argument("--start", help="map file only: start 'x,y' in metres")
    p.add_argument("--goal", help="map file only: goal 'x,y' in metres")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("fly", help="fly one episode headless and print its summary")
    p.add_argument(
        "world", help="world preset name, world TOML, or map file (.map/.yaml/.png/.npy)"
    )
    p.add_argument("--planner", default="cn", help="planner preset name or TOML path (default: cn)")
    p.add_argument("--waypoints", help='scripted flight instead: "x,y,z;x,y,z;..." in metres')
    p.add_argument("--seed", type=int, default=0)
    add_map_file_args(p)
    p.add_argument("--sensor", default="planar_360", help="range sensor preset")
    p.add_argument(
        "--initial-context", type=float, default=0.0, help="fraction revealed at take-off"
    )
    p.add_argument(
        "--log", help="MCAP log path (default logs/<time>_<world>_<planner>_<seed>.mcap)"
    )
    p.add_argument("--no-log", action="store_true", help="do not write a log")
    p.add_argument("--viser", action="store_true", help="watch the flight live in the browser")
    p.add_argument("--host", default="127.0.0.1", help="viewer interface (with --viser)")
    p.add_argument("--port", type=int, default=8080, help="viewer port; 0 = any free (--viser)")
    p.add_argument(
        "--hold",
        type=float,
        default=0.0,
        help="with --viser: keep serving this many seconds after the flight (default 0)",
    )
    p.add_argument(
        "--progress",
        action="store_true",
        help="print 't SECONDS' to stderr every simulated second",
    )
    p.add_argument("--json", action="store_true", help="print one JSON summary line only")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    viewer = None
    extra: list = []
    if args.progress:
        from cgsim.record.progress import ProgressRecorder

        extra.append(ProgressRecorder())
    if args.viser:
        from cgsim.viz.live import LiveViewer
        from cgsim.viz.server import ViewerConfig

        viewer = LiveViewer(ViewerConfig(host=args.host, port=args.port))
        # with --json, stdout carries the JSON line only
        print(f"viewer: {viewer.url}", file=sys.stderr if args.json else sys.stdout, flush=True)
        extra.append(viewer)
    request = FlightRequest(
        world=args.world,
        planner=args.planner,
        waypoints=None if args.waypoints is None else parse_waypoints(args.waypoints),
        seed=args.seed,
        resolution_m=args.resolution,
        start_xy=parse_xy(args.start, "start"),
        goal_xy=parse_xy(args.goal, "goal"),
        log_path="" if args.no_log else args.log,
        episode=EpisodeConfig(sensor=args.sensor, initial_context_fraction=args.initial_context),
        extra_recorders=tuple(extra),
    )
    try:
        result, log_path = fly(request)
        if viewer is not None and args.hold > 0:
            viewer.scene.wait(args.hold)
    finally:
        if viewer is not None:
            viewer.stop()
    summary = result.summary()
    if log_path is not None:
        summary["log"] = str(log_path)
    if args.json:
        print(strict_json.dumps(summary))
    else:
        for key, value in summary.items():
            print(f"{key:>22}: {value}")
    return 0  # a completed flight is data, whatever its outcome
