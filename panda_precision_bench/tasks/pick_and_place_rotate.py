"""PandaPickAndPlaceRotate: pick and place a cube so that it also ends at a goal yaw.

The goal is the cube's exact orientation quaternion, as in the paper, although a cube looks the same after a
quarter turn: a goal yaw a quarter turn from the cube's is a real rotation to perform. Cube and goal yaws
are uniform over the hand's yaw range, a half turn, so every goal can be reached with a single grasp: grasp
with the hand aligned with the cube, then turn the hand to the goal yaw.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from panda_precision_bench.goals import GoalLayout, yaw_quaternion
from panda_precision_bench.tasks.objects import CUBE_HALF_SIZE, add_face_tiles, goal_marker_name
from panda_precision_bench.tasks.pick_and_place import PickAndPlaceTask, lifted_goal
from panda_precision_bench.tasks.push import table_point

#: Cube and goal yaws are uniform in +-this: the hand's yaw range (``env.MAX_HAND_YAW``).
YAW_RANGE = math.pi / 2


class PickAndPlaceRotateTask(PickAndPlaceTask):
    """:class:`PickAndPlaceTask` with yaws: the cube starts flat at a yaw uniform in +-:data:`YAW_RANGE`;
    goal: a :func:`lifted_goal` position and the quaternion of a flat cube at a yaw uniform in the same
    range. The hand yaw is controlled (and observed) by default."""

    goal_layout = GoalLayout(n_positions=1, has_orientation=True)
    ee_yaw_control_default = True

    def build_scene(self, spec: mujoco.MjSpec) -> None:
        super().build_scene(spec)
        # Coloured faces show the yaw in renders: a plain cube looks the same after a quarter turn.
        add_face_tiles(spec.body("cube"))
        add_face_tiles(spec.body(goal_marker_name(0)), alpha=0.3)

    def reset_objects(self, rng: np.random.Generator) -> None:
        self.cube.set_pose(table_point(rng, CUBE_HALF_SIZE), yaw_quaternion(rng.uniform(-YAW_RANGE, YAW_RANGE)))

    def sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        return np.concatenate([lifted_goal(rng), yaw_quaternion(rng.uniform(-YAW_RANGE, YAW_RANGE))])
