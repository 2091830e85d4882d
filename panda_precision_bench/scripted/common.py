"""Building blocks shared by the scripted oracles."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from panda_precision_bench.env import PandaGoalEnv

Policy = Callable[[dict[str, np.ndarray]], np.ndarray]


def move_action(env: PandaGoalEnv, target: np.ndarray, speed: float = 1.0) -> np.ndarray:
    """Translation part of an action that moves the TCP towards ``target`` (at most ``speed`` of a full step)."""
    return np.clip((target - env.robot.tcp_position) / env.max_step_size, -speed, speed)


def wrap_angle(angle: float) -> float:
    """``angle`` wrapped into [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi
