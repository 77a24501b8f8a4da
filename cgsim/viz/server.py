"""A thin owner of a viser server: start it quietly, draw primitives, report its URL.

viser prints a banner even with ``verbose=False`` and silently moves to the next port when the
requested one is busy, so the banner is swallowed and the real port is read back (port 0 asks
for any free port). A host it cannot bind makes viser try 1000 ports and then wait forever for
a server that never started (and a busy port near 65535 crashes its server thread the same
way), so the host and a free port are found here first, and the start is given a deadline.
"""

from __future__ import annotations

import contextlib
import errno
import io
import socket
import threading
import time
from dataclasses import dataclass

import numpy as np
import viser

from cgsim.errors import ConfigError
from cgsim.viz.primitives import Box, Frame, Image, Lines, Mesh, Points, Primitive, Rgb, Sphere


@dataclass
class ViewerConfig:
    """Where a viewer listens."""

    host: str = "127.0.0.1"
    """Interface to bind; 127.0.0.1 keeps the viewer on this machine (0.0.0.0: all interfaces)."""
    port: int = 8080
    """TCP port; 0 picks any free one (the URL printed says which)."""

    def __post_init__(self) -> None:
        if not 0 <= self.port <= 65535:
            raise ConfigError(f"viewer: port must be in 0..65535, got {self.port}")


RESOLVE_TIMEOUT_S = 5.0
"""Longest wait for the host name to resolve (a name server that does not answer)."""
START_TIMEOUT_S = 20.0
"""Longest wait for viser to report its server listening (seconds on a loaded machine)."""
PORT_TRIES = 1000
"""Ports tried upwards from a busy one (viser's own count)."""
_HOST_HINT = "give an address of this machine (127.0.0.1: this machine only; 0.0.0.0: all)"


def _resolve(host: str) -> list[tuple]:
    """getaddrinfo for a passive TCP socket on ``host``, in a thread so it cannot block forever."""
    found: list = []

    def lookup() -> None:
        try:
            found.append(
                socket.getaddrinfo(
                    host or None, 0, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE
                )
            )
        except (OSError, UnicodeError) as exc:  # gaierror is an OSError
            found.append(exc)

    worker = threading.Thread(target=lookup, name="viewer-resolve", daemon=True)
    worker.start()
    worker.join(RESOLVE_TIMEOUT_S)
    if not found:
        raise ConfigError(
            f"viewer: host {host!r} did not resolve within {RESOLVE_TIMEOUT_S:g} s; {_HOST_HINT}"
        )
    if isinstance(found[0], Exception):
        raise ConfigError(f"viewer: host {host!r} does not resolve ({found[0]}); {_HOST_HINT}")
    return found[0]


def bindable_port(host: str, port: int) -> int:
    """The port a viewer on ``host`` will get: ``port`` or, if busy, the next free one (as viser
    does), 0 staying 0 (any). Raises ConfigError at once if ``host`` is not an address of this
    machine or no port from ``port`` up is free. Only local binds are tried; nothing is sent.

    Like asyncio's ``create_server``, an address this machine does not have is skipped, and at
    least one must bind."""
    missing = []
    for family, kind, proto, _, address in _resolve(host):
        for candidate in [0] if port == 0 else range(port, min(port + PORT_TRIES, 65536)):
            with socket.socket(family, kind, proto) as sock:
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as asyncio does
                try:
                    sock.bind((address[0], candidate, *address[2:]))
                    return candidate
                except OSError as exc:
                    if exc.errno == errno.EADDRINUSE:
                        continue
                    if exc.errno == errno.EADDRNOTAVAIL:
                        missing.append(address[0])
                        break
                    raise ConfigError(
                        f"viewer: cannot listen on host {host!r} ({address[0]}) port "
                        f"{candidate}: {exc.strerror or exc}; {_HOST_HINT}"
                    ) from None
        else:
            raise ConfigError(
                f"viewer: no free port on {host} from {port} to {candidate}; "
                "try --port 0 for any free port"
            )
    named = "" if missing == [host] else f" ({', '.join(missing) or 'no address'})"
    raise ConfigError(
        f"viewer: host {host!r}{named} is not an address of this machine; {_HOST_HINT}"
    )


def _start_viser(host: str, port: int) -> viser.ViserServer:
    """A started ViserServer, or ConfigError if it does not come up within START_TIMEOUT_S."""
    started: list = []

    def start() -> None:
        try:
            started.append(viser.ViserServer(host=host, port=port, verbose=False))
        except Exception as exc:  # handed to the caller below
            started.append(exc)

    worker = threading.Thread(target=start, name="viewer-start", daemon=True)
    with contextlib.redirect_stdout(io.StringIO()):  # viser's banner
        worker.start()
        worker.join(START_TIMEOUT_S)
    if not started:
        raise ConfigError(
            f"viewer: no server listening on {host}:{port} after {START_TIMEOUT_S:g} s "
            "(ports busy from there on?); try --port 0 for any free port"
        )
    if isinstance(started[0], Exception):
        raise ConfigError(f"viewer: cannot start on {host}:{port}: {started[0]}") from started[0]
    return started[0]


def _rgb(c: Rgb | np.ndarray) -> Rgb | np.ndarray:
    if isinstance(c, tuple):
        r, g, b = c
        return int(r), int(g), int(b)
    return np.asarray(c, dtype=np.uint8)


class SceneServer:
    """A running viser server plus the primitives drawn on it (by scene name)."""

    def __init__(self, config: ViewerConfig | None = None):
        self.config = config or ViewerConfig()
        port = bindable_port(self.config.host, self.config.port)
        self.server = _start_viser(self.config.host, port)
        self.server.scene.set_up_direction("+z")
        self.handles: dict[str, viser.SceneNodeHandle] = {}
        self.lock = threading.Lock()

    @property
    def port(self) -> int:
        return int(self.server.get_port())

    @property
    def url(self) -> str:
        host = "127.0.0.1" if self.config.host in ("0.0.0.0", "") else self.config.host
        if ":" in host:  # an IPv6 literal
            host = f"[{host}]"
        return f"http://{host}:{self.port}"

    def frame_area(
        self, bounds_m: tuple[float, float, float, float], height_m: float = 2.0
    ) -> None:
        """Aim the initial camera at an (x0, y0, x1, y1) area from the south, raised 50 degrees."""
        x0, y0, x1, y1 = bounds_m
        centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2, 0.0])
        dist = 0.95 * max(x1 - x0, y1 - y0, 2.0 * height_m)
        cam = self.server.initial_camera
        cam.look_at = tuple(centre)
        cam.position = tuple(centre + dist * np.array([0.0, -np.cos(0.87), np.sin(0.87)]))

    def apply(self, prims: list[Primitive]) -> None:
        """Create or replace the scene nodes named by ``prims`` (one consistent update)."""
        with self.lock, self.server.atomic():
            for p in prims:
                self.handles[p.name] = self._add(p)

    def remove(self, prefix: str) -> None:
        """Remove every node whose name is ``prefix`` or lies below it."""
        with self.lock:
            for name in [n for n in self.handles if n == prefix or n.startswith(prefix + "/")]:
                handle = self.handles.pop(name)
                with contextlib.suppress(Exception):  # already gone with its parent
                    handle.remove()

    def _add(self, p: Primitive):
        scene = self.server.scene
        if isinstance(p, Mesh):
            return scene.add_mesh_simple(
                p.name,
                p.vertices,
                p.faces,
                color=p.color,
                opacity=p.opacity if p.opacity < 1 else None,
                flat_shading=True,
            )
        if isinstance(p, Box):
            return scene.add_box(
                p.name,
                color=p.color,
                dimensions=tuple(p.dimensions),
                position=tuple(p.center),
                opacity=p.opacity if p.opacity < 1 else None,
            )
        if isinstance(p, Sphere):
            return scene.add_icosphere(
                p.name, radius=p.radius_m, color=p.color, position=tuple(p.center)
            )
        if isinstance(p, Lines):
            return scene.add_line_segments(
                p.name,
                p.segments.astype(np.float32),
                _rgb(p.colors),
                thickness=p.thickness_m,
                thickness_units="world",
            )
        if isinstance(p, Points):
            return scene.add_point_cloud(
                p.name,
                p.points.astype(np.float32),
                _rgb(p.colors),
                point_size=p.point_size_m,
                point_shape="circle",
            )
        if isinstance(p, Image):
            return scene.add_image(
                p.name,
                p.rgba,
                p.width_m,
                p.height_m,
                format="png",
                position=tuple(p.center),
                cast_shadow=False,
                receive_shadow=False,
            )
        if isinstance(p, Frame):
            return scene.add_frame(
                p.name,
                wxyz=tuple(p.wxyz),
                position=tuple(p.position),
                axes_length=p.axes_length_m,
                axes_radius=p.axes_length_m / 15,
            )
        raise TypeError(f"not a scene primitive: {p!r}")

    def node_names(self) -> list[str]:
        return sorted(self.handles)

    def wait(self, timeout_s: float | None = None) -> None:
        """Block until ``timeout_s`` passes (None: until interrupted)."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while deadline is None or time.monotonic() < deadline:
            time.sleep(0.2 if deadline is None else min(0.2, max(deadline - time.monotonic(), 0)))

    def stop(self) -> None:
        with contextlib.redirect_stdout(io.StringIO()):
            self.server.stop()
