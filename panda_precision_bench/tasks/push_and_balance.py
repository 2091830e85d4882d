"""PandaPushAndBalance: push a 4 cm cube up a 45 degree plane at the far end of the table and hold it at a
goal on the plane (the paper's Push-and-Balance).

The plane's friction is below ``tan 45 = 1``, so a cube left on it slides down: the hand must keep pressing
it against the slope.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from panda_precision_bench.tasks.objects import CUBE_HALF_SIZE, goal_marker_name
from panda_precision_bench.tasks.push import SAMPLE_HALF_RANGE, PushTask, table_point

RAMP_ANGLE = math.pi / 4
#: Where the slope leaves the table top (x), its length up the slope, half width (y) and thickness.
RAMP_START_X = 0.12
RAMP_LENGTH = 0.3
RAMP_HALF_WIDTH = 0.25
RAMP_THICKNESS = 0.02
#: Cube on the slope: 0.5 < tan 45 = 1, so an unsupported cube slides down at g (sin - 0.5 cos) = 3.5 m/s^2,
#: while a light press holds it (static friction with the pads does the rest). The ramp's priority gives the
#: cube-ramp contact this value whatever the cube's own friction.
RAMP_FRICTION = (0.5, 0.005, 0.0001)
#: Goals: the cube's centre above the point of the slope this far up from the toe (m). The lowest goal is
#: 7 cm from any cube resting on the table (more than the 5 cm standard success radius); at the highest the
#: TCP, pressing the cube from below, stands at x = 0.18 m, short of the arm's reach (0.20 m at y = 0.15).
GOAL_SLOPE_RANGE = (0.07, 0.14)
#: Cube start: the near part of Push's square, at least 7 cm short of the slope.
START_HIGH_X = 0.03


def slope_point(distance: float, y: float, height: float = 0.0) -> np.ndarray:
    """The point ``distance`` up the slope from its toe, at ``y``, raised ``height`` along the slope's
    normal."""
    up = np.array([math.cos(RAMP_ANGLE), 0.0, math.sin(RAMP_ANGLE)])
    normal = np.array([-math.sin(RAMP_ANGLE), 0.0, math.cos(RAMP_ANGLE)])
    return np.array([RAMP_START_X, y, 0.0]) + distance * up + height * normal


#: Orientation of a cube lying flat on the slope (a rotation about -y by the ramp angle).
SLOPE_QUATERNION = np.array([math.cos(RAMP_ANGLE / 2), 0.0, -math.sin(RAMP_ANGLE / 2), 0.0])


class PushAndBalanceTask(PushTask):
    """Cube uniform on the table short of the slope; goal: the centre of a cube lying on the slope,
    uniform over :data:`GOAL_SLOPE_RANGE` up it and Push's y range."""

    def build_scene(self, spec: mujoco.MjSpec) -> None:
        super().build_scene(spec)
        centre = slope_point(RAMP_LENGTH / 2, 0.0, -RAMP_THICKNESS / 2)
        spec.worldbody.add_geom(
            name="ramp",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[RAMP_LENGTH / 2, RAMP_HALF_WIDTH, RAMP_THICKNESS / 2],
            pos=list(centre),
            quat=list(SLOPE_QUATERNION),
            rgba=[0.75, 0.62, 0.45, 1.0],
            friction=list(RAMP_FRICTION),
            condim=4,
            priority=1,
        )
        spec.body(goal_marker_name(0)).quat = list(SLOPE_QUATERNION)  # the ghost lies on the slope

    def reset_objects(self, rng: np.random.Generator) -> None:
        low = (-SAMPLE_HALF_RANGE, -SAMPLE_HALF_RANGE)
        self.cube.set_pose(table_point(rng, CUBE_HALF_SIZE, low, (START_HIGH_X, SAMPLE_HALF_RANGE)))

    def sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        distance = rng.uniform(*GOAL_SLOPE_RANGE)
        return slope_point(distance, rng.uniform(-SAMPLE_HALF_RANGE, SAMPLE_HALF_RANGE), CUBE_HALF_SIZE)
