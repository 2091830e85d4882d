"""Building blocks shared by the scripted oracles: the policy interface and the proportional approach."""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np

from panda_precision_bench.goals import wrap_angle

if TYPE_CHECKING:
    from panda_precision_bench.env import PandaGoalEnv

__all__ = ["APPROACH_GAIN", "Oracle", "Policy", "move_action", "wrap_angle"]


class Policy(Protocol):
    """A closed-loop policy: :meth:`reset` at the start of each episode (after ``env.reset``), then one call
    per step from the observation to the action."""

    def reset(self) -> None: ...

    def __call__(self, observation: dict[str, np.ndarray]) -> np.ndarray: ...


class Oracle:
    """Base of the scripted oracles: built on the unwrapped env, which it reads through public attributes
    (``env.arm``, ``env.robot``, ``env.task``, the thresholds). Oracles that keep state between steps
    override :meth:`reset`."""

    def __init__(self, env: PandaGoalEnv) -> None:
        self.env = env

    def reset(self) -> None:
        """Start a new episode (this oracle keeps no state between steps)."""

    def __call__(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        raise NotImplementedError


#: Share of the remaining distance to a target that one step asks for, below full speed. The hand covers a
#: commanded step within the control period and has momentum at its end, so asking for the whole distance
#: overshoots; half of it closes in smoothly (a gain of 0.5 gave 100% grasps over 20 seeds where 0.7 and 1.0
#: gave 100% and 65% on PickAndPlace, and Push at 2 cm 90%, 95% and 60%, final-step success 85%, 60%, 10%).
APPROACH_GAIN = 0.5


def move_action(
    env: PandaGoalEnv, target: np.ndarray, speed: float = 1.0, gain: float = APPROACH_GAIN
) -> np.ndarray:
    """Translation part of an action that moves the TCP ``gain`` of the way towards ``target`` (at most
    ``speed`` of a full step). ``gain=1`` asks for the whole way: for a target that is itself one step of a
    prescribed motion (a push of so many mm per step), not a place to come to rest at."""
    return env.arm.move_towards(target, speed, gain)
