"""Oracle for PandaStack."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from panda_precision_bench.scripted.common import Oracle
from panda_precision_bench.scripted.pick import GraspSkills
from panda_precision_bench.tasks.objects import CUBE_HALF_SIZE

if TYPE_CHECKING:
    from panda_precision_bench.env import PandaGoalEnv

#: Height of a carried cube's bottom above the table in transit: 2 cm over the top of the other cube, which
#: the fingertips (level with the carried cube's lower half) would otherwise knock over.
TRANSIT_CLEARANCE = 2 * CUBE_HALF_SIZE + 0.02
#: The red cube is let go of this close to its goal, and picked up again if it ends farther than
#: :data:`REDO_DISTANCE` from it.
RELEASE_DISTANCE = 0.0015
REDO_DISTANCE = 0.004


class StackOracle(Oracle):
    """Put the red cube on its spot and let it go, then bring the green cube onto it and hold it there."""

    def __init__(self, env: PandaGoalEnv) -> None:
        super().__init__(env)
        self.skills = GraspSkills(env)

    def __call__(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        achieved = np.asarray(observation["achieved_goal"], dtype=float)
        desired = np.asarray(observation["desired_goal"], dtype=float)
        red, green = achieved[:3], achieved[3:]
        red_goal, green_goal = desired[:3], desired[3:]
        skills = self.skills
        if skills.holds(green):
            return skills.carry(green, green_goal, TRANSIT_CLEARANCE)
        red_error = float(np.linalg.norm(red - red_goal))
        if skills.holds(red):
            still = np.linalg.norm(self.env.robot.tcp_linear_velocity) < 0.02
            if red_error < RELEASE_DISTANCE and still:
                return skills.release()
            return skills.carry(red, red_goal, TRANSIT_CLEARANCE)
        if red_error > REDO_DISTANCE:
            return skills.grasp(red)
        return skills.grasp(green)
