"""``WorldViewer``: a world in 3D (the MJCF's boxes, floor, start, goal) with its 2D map."""

from __future__ import annotations

from cgsim.viz.scene import world_primitives_for
from cgsim.viz.server import SceneServer, ViewerConfig
from cgsim.world.spec import World


class WorldViewer:
    """Serves one world; ``scene.url`` says where."""

    def __init__(self, world: World, config: ViewerConfig | None = None):
        self.world = world
        self.scene = SceneServer(config)
        self.scene.frame_area(world.map.bounds_m, world.obstacle_height_m)
        self.scene.apply(world_primitives_for(world))
        m = world.map
        h, w = m.shape
        self.scene.server.gui.add_markdown(
            f"**{world.name}** ({world.family or 'world'})  \n"
            f"{w} x {h} cells at {m.resolution_m:g} m = {m.width_m:g} x {m.height_m:g} m, "
            f"{100 * m.occupied_fraction:.1f} % occupied  \n"
            f"start ({world.start_xy[0]:g}, {world.start_xy[1]:g}) m, "
            f"goal ({world.goal_xy[0]:g}, {world.goal_xy[1]:g}) m, altitude {world.altitude_m:g} m"
        )

    @property
    def url(self) -> str:
        return self.scene.url

    def stop(self) -> None:
        self.scene.stop()
