"""Oracle for PandaPushAndRotate."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from panda_precision_bench.scripted.common import Oracle
from panda_precision_bench.scripted.flip import FlipOracle

if TYPE_CHECKING:
    from panda_precision_bench.env import PandaGoalEnv


class PushAndRotateOracle(Oracle):
    """:class:`~panda_precision_bench.scripted.pusher_skills.PosePusher` on the cube's position and yaw,
    through the Flip oracle: a cube that a push or a lift has knocked onto another face (half the failures
    over 30 seeds before) is tipped back up first."""

    def __init__(self, env: PandaGoalEnv) -> None:
        super().__init__(env)
        self._oracle = FlipOracle(env)
        self.pusher = self._oracle.pusher

    def reset(self) -> None:
        self._oracle.reset()

    def __call__(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        return self._oracle(observation)
