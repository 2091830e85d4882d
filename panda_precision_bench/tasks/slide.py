"""PandaSlide: slide a puck over a long slippery table so that it comes to rest, by friction alone, at a goal
beyond the arm's reach."""

from __future__ import annotations

import mujoco
import numpy as np

from panda_precision_bench.tasks.base import Task
from panda_precision_bench.tasks.objects import CUBE_RGBA, FreeBody, add_goal_marker, ghost_rgba
from panda_precision_bench.tasks.push import SAMPLE_HALF_RANGE, table_point

PUCK_RADIUS = 0.03
PUCK_HALF_HEIGHT = 0.015
PUCK_MASS = 0.1
#: Sliding friction of puck on table (ice-like). The oracle's fastest shove launches the puck at about
#: 0.7 m/s, which at this friction carries it 1 m; the farthest goal is 0.76 m from the farthest start.
SLIDE_FRICTION = 0.025
#: The table reaches this far in +x (1.75 m long instead of 1.5 m), so that a puck sliding past the farthest
#: goal by up to 0.4 m stays on the table.
TABLE_FAR_END = 1.0
#: Goals: x 0.30-0.55 m, y as in Push. The arm pushes the puck's centre to x = 0.25 m at most (TCP reach
#: 0.21 m, plus fingertip and radius): every goal is at least a 5 cm success radius beyond.
GOAL_LOW = (0.30, -SAMPLE_HALF_RANGE)
GOAL_HIGH = (0.55, SAMPLE_HALF_RANGE)
#: Puck start: the near part of Push's square (x up to 0.05), where the arm still shoves at full speed; nearer
#: its reach the hand slows down (0.4 m/s at TCP x = 0.1 against 0.6 m/s at x = 0).
PUCK_LOW = (-SAMPLE_HALF_RANGE, -SAMPLE_HALF_RANGE)
PUCK_HIGH = (0.05, SAMPLE_HALF_RANGE)


class SlideTask(Task):
    """Puck (3 cm radius and height) uniform over :data:`PUCK_LOW`-:data:`PUCK_HIGH`; goal: a point of rest
    on the table, uniform over :data:`GOAL_LOW`-:data:`GOAL_HIGH`.

    The table top is lengthened in +x to :data:`TABLE_FAR_END` and made slippery
    (:data:`SLIDE_FRICTION` for puck and table, so that the contact has it whatever the priority). The puck
    has ``condim=3``: its four face contacts already resist spinning, and it needs no torsional friction.
    """

    def build_scene(self, spec: mujoco.MjSpec) -> None:
        table = spec.geom("table_top")
        near_end = table.pos[0] - table.size[0]
        table.size[0] = (TABLE_FAR_END - near_end) / 2
        table.pos[0] = (TABLE_FAR_END + near_end) / 2
        table.friction = [SLIDE_FRICTION, 0.0, 0.0]
        puck = spec.worldbody.add_body(name="puck", pos=[0.0, 0.0, PUCK_HALF_HEIGHT])
        puck.add_freejoint(name="puck_joint")
        puck.add_geom(
            name="puck",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[PUCK_RADIUS, PUCK_HALF_HEIGHT, 0.0],
            rgba=list(CUBE_RGBA),
            mass=PUCK_MASS,
            friction=[SLIDE_FRICTION, 0.0, 0.0],
            condim=3,
        )
        add_goal_marker(
            spec, 0, mujoco.mjtGeom.mjGEOM_CYLINDER, [PUCK_RADIUS, PUCK_HALF_HEIGHT, 0.0], ghost_rgba(CUBE_RGBA)
        )

    def bind_objects(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.puck = FreeBody(model, data, "puck")
        table = model.geom("table_top")
        centre, half = model.body(table.bodyid[0]).pos + table.pos, table.size
        #: Horizontal extent (x low, y low, x high, y high) of the table top.
        self.table_extent = np.concatenate([centre[:2] - half[:2], centre[:2] + half[:2]])

    def reset_objects(self, rng: np.random.Generator) -> None:
        self.puck.set_pose(table_point(rng, PUCK_HALF_HEIGHT, PUCK_LOW, PUCK_HIGH))

    def sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        return table_point(rng, PUCK_HALF_HEIGHT, GOAL_LOW, GOAL_HIGH)

    def achieved_goal(self) -> np.ndarray:
        return self.puck.position.copy()

    def observation(self) -> np.ndarray:
        return self.puck.state()
