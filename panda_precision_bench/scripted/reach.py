"""Oracle for PandaReach."""

from __future__ import annotations

import numpy as np

from panda_precision_bench.env import PandaGoalEnv
from panda_precision_bench.scripted.common import move_action


class ReachOracle:
    """Straight to the goal."""

    def __init__(self, env: PandaGoalEnv) -> None:
        self.env = env

    def __call__(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        return move_action(self.env, observation["desired_goal"].astype(float))
