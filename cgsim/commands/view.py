"""`cgsim view WORLD`: serve a world in 3D (its MJCF boxes, floor, start, goal, 2D map)."""

from __future__ import annotations

import argparse

from cgsim.commands.fly import add_map_file_args, parse_xy


def add_server_args(p: argparse.ArgumentParser) -> None:
    """--host/--port/--no-block/--timeout, shared by `view` and `replay`."""
    p.add_argument("--host", default="127.0.0.1", help="interface to bind (default 127.0.0.1)")
    p.add_argument(
        "--port", type=int, default=8080, help="TCP port; 0 = any free port (default 8080)"
    )
    p.add_argument("--no-block", action="store_true", help="start, print the URL and exit")
    p.add_argument("--timeout", type=float, default=None, help="serve this many seconds, then exit")


def serve(viewer, args: argparse.Namespace) -> int:
    """Print the URL, then keep serving as the args say."""
    print(f"viewer: {viewer.url}", flush=True)
    try:
        if not args.no_block:
            viewer.scene.wait(args.timeout)
    finally:
        viewer.stop()
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("view", help="view a world in the browser (viser)")
    p.add_argument(
        "world", help="world preset name, world TOML, or map file (.map/.yaml/.png/.npy)"
    )
    add_map_file_args(p)
    add_server_args(p)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from cgsim.run.flight import FlightRequest, resolve_world
    from cgsim.viz.server import ViewerConfig
    from cgsim.viz.world_view import WorldViewer

    request = FlightRequest(
        world=args.world,
        resolution_m=args.resolution,
        start_xy=parse_xy(args.start, "start"),
        goal_xy=parse_xy(args.goal, "goal"),
    )
    world = resolve_world(request)
    return serve(WorldViewer(world, ViewerConfig(host=args.host, port=args.port)), args)
