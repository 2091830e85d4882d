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
from panda_precision_bench.robot import FINGER_BODIES, FINGER_PAD_FRICTION, ROBOT_PREFIX
from panda_precision_bench.tasks.objects import CUBE_HALF_SIZE, add_face_tiles, goal_marker_name
from panda_precision_bench.tasks.push import PushTask, table_point

#: Friction (sliding, torsional, rolling) of the fingertip pads on the cube in the tasks that turn it by
#: pushing (PushAndRotate; Flip inherits the scene): the pads' FINGER_PAD_FRICTION with a quarter of its
#: torsional friction. Oracle success at 5 cm / 2 cm (any step), Flip at 300 steps / PushAndRotate at 250,
#: 30 seeds: the pads' own (1.5, 0.02) 77, 77 / 93, 90 (100 seeds: 80, 78 / 91, 86); sliding 0.3, 0.5, 0.8,
#: 1.0, 2.0, 3.0 (torsional 0.02) 60, 47 / 63, 57; 60, 60 / 83, 83; 73, 70 / 83, 83; 80, 80 / 90, 90;
#: 80, 80 / 97, 93; 77, 73 / 93, 93; torsional 0.1 50, 47 / 90, 73; 1.0 and 2.0 at torsional 0 83, 83 /
#: 90, 87 and 90, 87 / 100, 97. 100 seeds at sliding 1.5, torsional 0, 0.002, 0.005, 0.01: Flip 93, 91; 91,
#: 88; 90, 87; 90, 89 / PushAndRotate 91, 88; 88, 84; 92, 91; 89, 88.
PUSH_PAD_FRICTION = (FINGER_PAD_FRICTION[0], 0.005, FINGER_PAD_FRICTION[2])


def add_push_contacts(spec: mujoco.MjSpec, geom: str) -> None:
    """Contact pairs between every fingertip pad and the object geom ``geom`` with
    :data:`PUSH_PAD_FRICTION`; they replace the automatic contacts of those geom pairs (whose contact
    parameters otherwise stay MuJoCo's defaults). Call after the robot is attached to ``spec``."""
    slide, spin, roll = PUSH_PAD_FRICTION
    for finger in FINGER_BODIES:
        for pad in spec.body(ROBOT_PREFIX + finger).geoms:
            spec.add_pair(geomname1=pad.name, geomname2=geom, condim=4, friction=[slide, slide, spin, roll, roll])


class PushAndRotateTask(PushTask):
    """:class:`PushTask` with yaws: cube and goal flat on Push's square at yaws uniform in [-pi, pi];
    goal: cube position and orientation quaternion."""

    goal_layout = GoalLayout(n_positions=1, has_orientation=True)
    #: Faces of cube and ghost marked with coloured tiles (see :func:`add_face_tiles`).
    tiled_faces: ClassVar[tuple[int, ...]] = (0,)

    def build_scene(self, spec: mujoco.MjSpec) -> None:
        super().build_scene(spec)
        add_push_contacts(spec, "cube")
        add_face_tiles(spec.body("cube"), faces=self.tiled_faces)
        add_face_tiles(spec.body(goal_marker_name(0)), faces=self.tiled_faces, alpha=0.3)

    def reset_objects(self, rng: np.random.Generator) -> None:
        self.cube.set_pose(table_point(rng, CUBE_HALF_SIZE), yaw_quaternion(rng.uniform(-math.pi, math.pi)))

    def sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        return np.concatenate([table_point(rng, CUBE_HALF_SIZE), yaw_quaternion(rng.uniform(-math.pi, math.pi))])
