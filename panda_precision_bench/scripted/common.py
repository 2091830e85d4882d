"""Building blocks shared by the scripted oracles."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from panda_precision_bench.env import PandaGoalEnv

Policy = Callable[[dict[str, np.ndarray]], np.ndarray]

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
    return np.clip(gain * (target - env.robot.tcp_position) / env.max_step_size, -speed, speed)


def wrap_angle(angle: float) -> float:
    """``angle`` wrapped into [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi
