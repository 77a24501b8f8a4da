"""``WorldViewer``: a world in 3D (the MJCF's boxes, walls, floor, start, goal) with its 2D map."""

from __future__ import annotations

from cgsim.viz.scene import world_primitives, world_primitives_for
from cgsim.viz.server import SceneServer, ViewerConfig
from cgsim.world.grid import OccupancyMap
from cgsim.world.spec import World

MAP_ONLY_HEIGHT_M = 2.0
"""Obstacle height of a bare map (the world schema's default)."""


class WorldViewer:
    """Serves one world, or a bare map (no start, goal or markers); ``scene.url`` says where."""

    def __init__(self, world: World | OccupancyMap, config: ViewerConfig | None = None):
        self.scene = SceneServer(config)
        if isinstance(world, World):
            self.world: World | None = world
            m, height_m = world.map, world.obstacle_height_m
            self.scene.frame_area(m.bounds_m, height_m)
            self.scene.apply(world_primitives_for(world))
            title = f"**{world.name}** ({world.family or 'world'})"
            where = (
                f"start ({world.start_xy[0]:g}, {world.start_xy[1]:g}) m, "
                f"goal ({world.goal_xy[0]:g}, {world.goal_xy[1]:g}) m, "
                f"altitude {world.altitude_m:g} m"
            )
        else:
            self.world = None
            m, height_m = world, MAP_ONLY_HEIGHT_M
            self.scene.frame_area(m.bounds_m, height_m)
            self.scene.apply(world_primitives(m, height_m))
            x0, y0, x1, y1 = m.bounds_m
            title = f"**{m.name or 'map'}** (map only)"
            where = f"x {x0:g} .. {x1:g} m, y {y0:g} .. {y1:g} m: choose --start and --goal"
        h, w = m.shape
        self.scene.server.gui.add_markdown(
            f"{title}  \n"
            f"{w} x {h} cells at {m.resolution_m:g} m = {m.width_m:g} x {m.height_m:g} m, "
            f"{100 * m.occupied_fraction:.1f} % occupied  \n{where}"
        )

    @property
    def url(self) -> str:
        return self.scene.url

    def stop(self) -> None:
        self.scene.stop()
