"""PandaPushAndRotate: push a 4 cm cube, gripper closed, to a goal position *and* yaw on the table.

As in the paper the goal holds the cube's exact orientation quaternion, so a goal a quarter turn from the
cube's yaw is a real rotation to perform although the cube looks the same; a tile on the cube's +x face shows
the yaw in renders. Cube and goal yaws are uniform over a full turn.
"""

from __future__ import annotations

import math
from typing import ClassVar

import mujoco
import numpy as np

from panda_precision_bench.goals import GoalLayout, yaw_quaternion
from panda_precision_bench.tasks.objects import CUBE_HALF_SIZE, add_face_tiles, goal_marker_name
from panda_precision_bench.tasks.push import PushTask, table_point


class PushAndRotateTask(PushTask):
    """:class:`PushTask` with yaws: cube and goal flat on Push's square at yaws uniform in [-pi, pi];
    goal: cube position and orientation quaternion."""

    goal_layout = GoalLayout(n_positions=1, has_orientation=True)
    #: Faces of cube and ghost marked with coloured tiles (see :func:`add_face_tiles`).
    tiled_faces: ClassVar[tuple[int, ...]] = (0,)

    def build_scene(self, spec: mujoco.MjSpec) -> None:
        super().build_scene(spec)
        add_face_tiles(spec.body("cube"), faces=self.tiled_faces)
        add_face_tiles(spec.body(goal_marker_name(0)), faces=self.tiled_faces, alpha=0.3)

    def reset_objects(self, rng: np.random.Generator) -> None:
        self.cube.set_pose(table_point(rng, CUBE_HALF_SIZE), yaw_quaternion(rng.uniform(-math.pi, math.pi)))

    def sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        return np.concatenate([table_point(rng, CUBE_HALF_SIZE), yaw_quaternion(rng.uniform(-math.pi, math.pi))])
