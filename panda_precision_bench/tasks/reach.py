"""PandaReach: bring the TCP to a point above the table. A fast sanity task."""

from __future__ import annotations

import mujoco
import numpy as np

from panda_precision_bench.robot import ROBOT_PREFIX, TCP_SITE
from panda_precision_bench.tasks.base import Task
from panda_precision_bench.tasks.objects import add_goal_marker

GOAL_LOW = np.array([-0.15, -0.15, 0.05])
GOAL_HIGH = np.array([0.15, 0.15, 0.3])


class ReachTask(Task):
    """Goal: a point sampled uniformly in a 30 x 30 x 25 cm box above the table centre; achieved: the TCP."""

    def build_scene(self, spec: mujoco.MjSpec) -> None:
        add_goal_marker(spec, 0, mujoco.mjtGeom.mjGEOM_SPHERE, [0.01], (0.1, 0.9, 0.1, 0.4))

    def bind_objects(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self._tcp = model.site(ROBOT_PREFIX + TCP_SITE).id

    def reset_objects(self, rng: np.random.Generator) -> None:
        pass

    def sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(GOAL_LOW, GOAL_HIGH)

    def achieved_goal(self) -> np.ndarray:
        return self.data.site_xpos[self._tcp].copy()

    def observation(self) -> np.ndarray:
        return np.empty(0)
