"""Drawing a frame of primitives on a running scene: create what is new, move what exists.

A node that only moved (a ``Frame`` or a ``Sphere``) gets its pose updated instead of being
re-created: viser keeps a node's old pose when one of the same name is created again from the
replay's play thread, so re-created frames stood still during Play (while seeking moved them),
and re-creating also costs more. Parts hung under a ``Frame`` of the same batch are in that
frame's coordinates, so they never change once drawn (the drone model under ``/drone``).
"""

from __future__ import annotations

from cgsim.viz.primitives import Frame, Primitive, Sphere
from cgsim.viz.server import SceneServer


def place(scene: SceneServer, prims: list[Primitive]) -> None:
    """Draw ``prims`` on ``scene``: moved nodes are moved, new ones created, fixed parts kept."""
    frames = {p.name for p in prims if isinstance(p, Frame)}
    new: list[Primitive] = []
    with scene.lock, scene.server.atomic():
        for p in prims:
            handle = scene.handles.get(p.name)
            if handle is None:
                new.append(p)
            elif isinstance(p, Frame):
                handle.position = tuple(p.position)
                handle.wxyz = tuple(p.wxyz)
            elif isinstance(p, Sphere):
                handle.position = tuple(p.center)
            elif p.name.rsplit("/", 1)[0] not in frames:
                new.append(p)  # content that changes (paths, scans): drawn again
    scene.apply(new)
