"""PandaPush: push a 4 cm cube to a goal on the table with the gripper closed."""

from __future__ import annotations

import mujoco
import numpy as np

from panda_precision_bench.tasks.base import Task
from panda_precision_bench.tasks.objects import (
    CUBE_HALF_SIZE,
    CUBE_RGBA,
    FreeBody,
    add_free_box,
    add_goal_marker,
    ghost_rgba,
)

#: Half side of the square, centred on the table, where cube and goal are sampled.
SAMPLE_HALF_RANGE = 0.15


def table_point(
    rng: np.random.Generator,
    height: float,
    low: tuple[float, float] = (-SAMPLE_HALF_RANGE, -SAMPLE_HALF_RANGE),
    high: tuple[float, float] = (SAMPLE_HALF_RANGE, SAMPLE_HALF_RANGE),
) -> np.ndarray:
    """A point ``height`` above the table top, uniform over the rectangle ``low``-``high`` (x, y)."""
    return np.array([*rng.uniform(low, high), height])


class PushTask(Task):
    """Cube and goal uniform in +-15 cm around the table centre, on the table; goal = cube position.

    The base of the other one-cube tasks, which change the scene, the start pose and the goal sampling.
    """

    def build_scene(self, spec: mujoco.MjSpec) -> None:
        add_free_box(spec, "cube")
        add_goal_marker(spec, 0, mujoco.mjtGeom.mjGEOM_BOX, [CUBE_HALF_SIZE] * 3, ghost_rgba(CUBE_RGBA))

    def bind_objects(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.cube = FreeBody(model, data, "cube")

    def _table_point(self, rng: np.random.Generator) -> np.ndarray:
        return table_point(rng, CUBE_HALF_SIZE)

    def reset_objects(self, rng: np.random.Generator) -> None:
        self.cube.set_pose(self._table_point(rng))

    def sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        return self._table_point(rng)

    def achieved_goal(self) -> np.ndarray:
        """The cube's position, followed by its quaternion where the goal has an orientation."""
        if self.goal_layout.has_orientation:
            return np.concatenate([self.cube.position, self.cube.quaternion])
        return self.cube.position.copy()

    def observation(self) -> np.ndarray:
        return self.cube.state()
