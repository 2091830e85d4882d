"""PandaStack: stack a green cube on a red one at a target spot on the table."""

from __future__ import annotations

import mujoco
import numpy as np

from panda_precision_bench.goals import GoalLayout
from panda_precision_bench.tasks.base import Task
from panda_precision_bench.tasks.objects import CUBE_HALF_SIZE, FreeBody, add_free_box, add_goal_marker, ghost_rgba
from panda_precision_bench.tasks.pick_and_place import add_grasp_contacts
from panda_precision_bench.tasks.push import table_point

#: Smallest horizontal distance between the cube centres at reset, and between the green cube and the target
#: spot (as panda-gym's 10 cm): the open fingers (11 cm across) fit around either cube without touching the
#: other one, and the red cube can be put down on the spot without knocking the green one.
MIN_SEPARATION = 0.1
RED_RGBA = (0.85, 0.15, 0.15, 1.0)
GREEN_RGBA = (0.15, 0.7, 0.2, 1.0)


def _point_away_from(rng: np.random.Generator, other: np.ndarray) -> np.ndarray:
    """A :func:`table_point` for a cube centre at least :data:`MIN_SEPARATION` from ``other`` in x, y."""
    while True:
        point = table_point(rng, CUBE_HALF_SIZE)
        if np.linalg.norm(point[:2] - other[:2]) >= MIN_SEPARATION:
            return point


class StackTask(Task):
    """Two axis-aligned cubes uniform on Push's +-15 cm square, never closer than :data:`MIN_SEPARATION`;
    goal: ``(red position, green position)`` with the red cube on the table at a spot of the same square and
    the green cube on top of it. The fingers move by default.

    Success needs *each* cube within ``distance_threshold`` of its own goal (:class:`GoalLayout` with two
    positions). panda-gym's Stack instead thresholds one Euclidean norm over the 6-d goal difference,
    ``sqrt(d_red**2 + d_green**2)``, which is stricter when both cubes are off (two 4 cm errors make 5.7 cm:
    a failure at 5 cm there, a success here), so success rates do not compare one to one.
    """

    goal_layout = GoalLayout(n_positions=2)
    block_gripper_default = False

    def build_scene(self, spec: mujoco.MjSpec) -> None:
        for index, (name, rgba) in enumerate((("red_cube", RED_RGBA), ("green_cube", GREEN_RGBA))):
            add_free_box(spec, name, rgba=rgba)
            add_grasp_contacts(spec, name)
            add_goal_marker(spec, index, mujoco.mjtGeom.mjGEOM_BOX, [CUBE_HALF_SIZE] * 3, ghost_rgba(rgba))

    def bind_objects(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.red = FreeBody(model, data, "red_cube")
        self.green = FreeBody(model, data, "green_cube")

    def reset_objects(self, rng: np.random.Generator) -> None:
        red = table_point(rng, CUBE_HALF_SIZE)
        self.red.set_pose(red)
        self.green.set_pose(_point_away_from(rng, red))

    def sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        spot = _point_away_from(rng, self.green.position)
        return np.concatenate([spot, spot + [0.0, 0.0, 2 * CUBE_HALF_SIZE]])

    def achieved_goal(self) -> np.ndarray:
        return np.concatenate([self.red.position, self.green.position])

    def observation(self) -> np.ndarray:
        return np.concatenate([self.red.state(), self.green.state()])
