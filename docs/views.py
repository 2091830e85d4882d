"""The one place that says how the docs show each task: a free camera framing its work area, and a goal marker a
person can see. ``make_pictures.py`` and ``make_clips.py`` both render through :class:`TaskRenderer`.

Nothing here touches the simulation model: the env's dynamics fingerprint hashes the compiled model, so a
camera or a marker colour added there would mark every recorded result stale. The camera is a free
``mujoco.MjvCamera`` and the marker is restyled in the renderer's scene (the list of geoms drawn for one
frame), after ``update_scene`` and before ``render``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

os.environ.setdefault("MUJOCO_GL", "egl")  # headless by default; must be set before mujoco is imported

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from panda_precision_bench.tasks.objects import goal_marker_name  # noqa: E402


@dataclass(frozen=True)
class View:
    """A free camera: the point it looks at (m), its distance (m), azimuth and elevation (degrees; negative
    elevation looks down), and how the goal marker is drawn."""

    lookat: tuple[float, float, float]
    distance: float
    azimuth: float
    elevation: float
    #: Goal-marker geoms are drawn scaled by this (Reach's 1 cm sphere is too small to see otherwise).
    marker_scale: float = 1.0
    #: Opacity of the goal ghost's body and of its face tiles (the package's 0.3 is barely visible).
    ghost_alpha: float = 0.5
    tile_alpha: float = 1.0
    #: Draw a line from a goal in the air down to the table (not for Balance, whose goals lie on the slope).
    stem: bool = True


# The table top is z = 0, the robot base at x = -0.6; cubes and most goals lie on Push's +-15 cm square at the
# centre. Azimuth 80 degrees looks from the side (-y), the robot's base off to the left: the hand, seen edge on,
# hides little of the cubes as it pushes (from the front, +x, it stood between camera and cube whenever it
# pushed towards the robot), and the cube's top and two side faces show. Each distance keeps the square and a
# margin for the hand in frame; Slide's looks further right (+x), so that the puck's travel and the far goals
# (x up to 0.55 m) fit, and Balance's at the slope.
VIEWS: dict[str, View] = {
    "PandaReach-v0": View((0.0, 0.0, 0.15), 0.72, 80.0, -25.0, marker_scale=2.0, ghost_alpha=0.9),
    "PandaPush-v0": View((0.0, 0.0, 0.02), 0.68, 80.0, -48.0),
    "PandaPickAndPlace-v0": View((0.0, 0.0, 0.08), 0.75, 80.0, -38.0),
    "PandaStack-v0": View((0.0, 0.0, 0.04), 0.68, 80.0, -45.0, stem=False),
    "PandaPickAndPlaceRotate-v0": View((0.0, 0.0, 0.08), 0.75, 80.0, -40.0),
    "PandaSlide-v0": View((0.2, 0.0, 0.0), 0.85, 95.0, -45.0),
    "PandaPushAndRotate-v0": View((0.0, 0.0, 0.02), 0.68, 80.0, -48.0),
    "PandaPushAndBalance-v0": View((0.06, 0.0, 0.06), 0.75, 100.0, -30.0, stem=False),
    "PandaFlip-v0": View((0.0, 0.0, 0.02), 0.65, 80.0, -45.0, ghost_alpha=0.45),
}

#: Colour of the stem drawn from a goal in the air down to the table, so that its height can be read.
STEM_RGBA = np.array([0.2, 0.2, 0.2, 0.6], dtype=np.float32)


def missing_views() -> list[str]:
    """Registered tasks without a view: a new task needs one before it can be pictured or filmed."""
    from panda_precision_bench.registry import TASKS

    return sorted(set(TASKS) - set(VIEWS))


class TaskRenderer:
    """Renders an env's current state through its task's :class:`View`, goal marker restyled."""

    def __init__(self, env, env_id: str, width: int, height: int) -> None:
        self.env = env.unwrapped
        self.view = VIEWS[env_id]
        model = self.env.model
        # The scene's offscreen buffer (640 x 480 in scene.xml) bounds the image size.
        self.renderer = mujoco.Renderer(model, height=height, width=width)
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.lookat[:] = self.view.lookat
        self.camera.distance = self.view.distance
        self.camera.azimuth = self.view.azimuth
        self.camera.elevation = self.view.elevation
        # Geoms of the goal-marker bodies: the first of each body is the ghost itself, the rest its face tiles.
        n_markers = self.env.task.goal_layout.n_positions
        marker_bodies = [model.body(goal_marker_name(index)).id for index in range(n_markers)]
        self.ghosts = {int(model.body_geomadr[body]) for body in marker_bodies}
        self.tiles = {
            geom
            for body in marker_bodies
            for geom in range(model.body_geomadr[body] + 1, model.body_geomadr[body] + model.body_geomnum[body])
        }

    def render(self) -> np.ndarray:
        """An RGB image (height, width, 3) of the env's state now."""
        self.renderer.update_scene(self.env.data, self.camera)
        scene = self.renderer.scene
        for index in range(scene.ngeom):
            geom = scene.geoms[index]
            if geom.objtype != mujoco.mjtObj.mjOBJ_GEOM:
                continue
            if geom.objid in self.ghosts:
                geom.rgba[3] = self.view.ghost_alpha
                geom.size[:] = geom.size * self.view.marker_scale
                if self.view.stem:
                    self._add_stem(scene, np.array(geom.pos))
            elif geom.objid in self.tiles:
                geom.rgba[3] = self.view.tile_alpha
        return self.renderer.render()

    @staticmethod
    def _add_stem(scene: mujoco.MjvScene, goal: np.ndarray) -> None:
        """A thin line from a goal in the air down to the table top, where depth alone misleads the eye."""
        if goal[2] < 0.04 or scene.ngeom >= scene.maxgeom:  # on the table (a cube centre is at 2 cm)
            return
        stem = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(
            stem, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3), np.eye(3).ravel(), STEM_RGBA
        )
        mujoco.mjv_connector(stem, mujoco.mjtGeom.mjGEOM_CAPSULE, 0.002, goal, np.array([goal[0], goal[1], 0.0]))
        scene.ngeom += 1

    def close(self) -> None:
        self.renderer.close()
