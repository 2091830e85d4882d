"""Oracle for PandaReach."""

from __future__ import annotations

import numpy as np

from panda_precision_bench.scripted.common import Oracle, move_action


class ReachOracle(Oracle):
    """Straight to the goal (fingers and hand yaw, where they are controlled, held where they are)."""

    def __call__(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        return self.env.arm.action(move_action(self.env, observation["desired_goal"].astype(float)))
