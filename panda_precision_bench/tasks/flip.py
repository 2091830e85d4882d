"""PandaFlip: turn a cube over and bring it to a goal position and orientation on the table.

The cube's faces carry different coloured tiles, so every orientation looks different. Start and goal are
both a face up, chosen uniformly among the six, at a yaw uniform over a full turn: getting the right face up
usually means tipping the cube over an edge. The fingers move by default (a grasp may help to roll the
cube); the hand yaw is not controlled by default.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from panda_precision_bench.goals import yaw_quaternion
from panda_precision_bench.tasks.objects import CUBE_HALF_SIZE
from panda_precision_bench.tasks.push import table_point
from panda_precision_bench.tasks.push_and_rotate import PushAndRotateTask

_S = math.sqrt(0.5)
#: Rotations ``(w, x, y, z)`` that turn the cube's face +x, -x, +y, -y, +z, -z (in that order) up.
FACE_UP_QUATERNIONS = np.array(
    [
        [_S, 0.0, -_S, 0.0],
        [_S, 0.0, _S, 0.0],
        [_S, _S, 0.0, 0.0],
        [_S, -_S, 0.0, 0.0],
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
    ]
)


def random_flat_orientation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly chosen face up, turned by a yaw uniform in [-pi, pi]; ``w >= 0``."""
    quaternion = np.empty(4)
    face_up = FACE_UP_QUATERNIONS[rng.integers(len(FACE_UP_QUATERNIONS))]
    mujoco.mju_mulQuat(quaternion, yaw_quaternion(rng.uniform(-math.pi, math.pi)), face_up)
    return quaternion if quaternion[0] >= 0 else -quaternion


class FlipTask(PushAndRotateTask):
    """Cube and goal on Push's square, each a random face up at a random yaw; goal: position and
    orientation quaternion. The fingers move by default."""

    block_gripper_default = False
    tiled_faces = (0, 1, 2, 3, 4, 5)

    def reset_objects(self, rng: np.random.Generator) -> None:
        self.cube.set_pose(table_point(rng, CUBE_HALF_SIZE), random_flat_orientation(rng))

    def sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        return np.concatenate([table_point(rng, CUBE_HALF_SIZE), random_flat_orientation(rng)])
