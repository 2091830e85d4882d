"""PandaPickAndPlace: grasp a 4 cm cube and bring it to a goal on the table or in the air.

The goal rule is panda-gym's (and Fetch's): the goal is lifted uniformly up to :data:`GOAL_MAX_LIFT` above
the table with probability :data:`GOAL_IN_AIR_PROBABILITY` and lies on the table otherwise, so that both
carrying and placing are part of the task.

Shared with the other grasping tasks: :func:`lifted_goal`, and :func:`add_grasp_contacts`, which every
grasping task applies to its cubes.
"""

from __future__ import annotations

import mujoco
import numpy as np

from panda_precision_bench.robot import (
    FINGER_BODIES,
    FINGER_GRASP_SOLREF,
    FINGER_GRASP_SOLREFFRICTION,
    FINGER_PAD_FRICTION,
    ROBOT_PREFIX,
)
from panda_precision_bench.tasks.objects import (
    CUBE_HALF_SIZE,
    CUBE_RGBA,
    add_free_box,
    add_goal_marker,
    ghost_rgba,
)
from panda_precision_bench.tasks.push import PushTask, table_point

#: Largest height of the cube's bottom face above the table at the goal (panda-gym's ``goal_z_range``).
GOAL_MAX_LIFT = 0.2
#: Share of goals above the table; the others lie on it.
GOAL_IN_AIR_PROBABILITY = 0.7


def lifted_goal(rng: np.random.Generator) -> np.ndarray:
    """A cube-centre goal over Push's square: on the table, or lifted by up to :data:`GOAL_MAX_LIFT`."""
    lift = rng.uniform(0.0, GOAL_MAX_LIFT) if rng.random() < GOAL_IN_AIR_PROBABILITY else 0.0
    return table_point(rng, CUBE_HALF_SIZE + lift)


def add_grasp_contacts(spec: mujoco.MjSpec, geom: str) -> None:
    """Contact pairs between every fingertip pad and the object geom ``geom``, with the pads' friction and
    the stiff :data:`~panda_precision_bench.robot.FINGER_GRASP_SOLREF` and
    :data:`~panda_precision_bench.robot.FINGER_GRASP_SOLREFFRICTION`; they replace the automatic contacts of
    those geom pairs. Call after the robot is attached to ``spec``."""
    slide, spin, roll = FINGER_PAD_FRICTION
    for finger in FINGER_BODIES:
        for pad in spec.body(ROBOT_PREFIX + finger).geoms:
            spec.add_pair(
                geomname1=pad.name,
                geomname2=geom,
                condim=4,
                friction=[slide, slide, spin, roll, roll],
                solref=list(FINGER_GRASP_SOLREF),
                solreffriction=list(FINGER_GRASP_SOLREFFRICTION),
            )


class PickAndPlaceTask(PushTask):
    """:class:`PushTask`'s cube and start (uniform on the +-15 cm square, axis-aligned), with graspable
    contacts; goal: a cube-centre position from :func:`lifted_goal`. The fingers move by default."""

    block_gripper_default = False

    def build_scene(self, spec: mujoco.MjSpec) -> None:
        add_free_box(spec, "cube", rgba=CUBE_RGBA)
        add_grasp_contacts(spec, "cube")
        add_goal_marker(spec, 0, mujoco.mjtGeom.mjGEOM_BOX, [CUBE_HALF_SIZE] * 3, ghost_rgba(CUBE_RGBA))

    def sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        return lifted_goal(rng)
