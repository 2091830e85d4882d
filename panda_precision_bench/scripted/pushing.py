"""Pushing primitives shared by the oracles of the push family (Slide, PushAndRotate, PushAndBalance, Flip)."""

from __future__ import annotations

import numpy as np

from panda_precision_bench.env import PandaGoalEnv
from panda_precision_bench.scripted.common import move_action

#: Half extent (x, y), around the TCP, of the closed fingertip pads (the robot model's fingertip boxes).
PAD_HALF_EXTENT = np.array([0.00875, 0.0152])
#: Horizontal distance from a stand point within which :func:`approach` comes down and corrects on the way.
SETTLE_RADIUS = 0.01


def with_hand(env: PandaGoalEnv, translation: np.ndarray) -> np.ndarray:
    """The full action for ``env``: ``translation`` (dx, dy, dz), then the fingers closing where they move
    (the closed pads are the pusher) and no turn where the hand yaw is controlled (it stays at zero)."""
    extra = ([] if env.block_gripper else [-1.0]) + ([0.0] if env.ee_yaw_control else [])
    return np.concatenate([translation, extra])


def pad_reach(direction: np.ndarray) -> float:
    """Distance from the TCP to the edge of the closed pads along the horizontal unit ``direction``."""
    return float(np.abs(direction) @ PAD_HALF_EXTENT)


def approach(
    env: PandaGoalEnv,
    stand: np.ndarray,
    obstacle: np.ndarray,
    keep_out: float,
    low: float,
    high: float,
    tolerance: float = 0.004,
) -> np.ndarray | None:
    """Action that brings the TCP to ``stand`` (x, y) at height ``low`` without hitting the object at
    ``obstacle`` (x, y), or ``None`` once it is there.

    The hand travels at ``high`` where its path passes within ``keep_out`` of the obstacle and nearer to it
    than the path's ends (lifting in place first if it is low there), and at ``low`` elsewhere, and comes
    down, at half speed, only above ``stand``.
    """
    hand = env.robot.tcp_position
    to_stand = float(np.linalg.norm(hand[:2] - stand))
    if to_stand <= SETTLE_RADIUS:
        if to_stand <= tolerance and abs(hand[2] - low) <= 0.003:
            return None
        return move_action(env, np.array([*stand, low]), speed=0.5)
    # Sliding along the object (the path no nearer to it than its ends) needs no lift.
    ends = min(float(np.linalg.norm(hand[:2] - obstacle)), float(np.linalg.norm(stand - obstacle)))
    near = _segment_distance(obstacle, hand[:2], stand) < min(keep_out, ends - 0.002)
    if near and hand[2] < high - 0.01:
        return move_action(env, np.array([*hand[:2], high]))
    return move_action(env, np.array([*stand, high if near else low]))


def _segment_distance(point: np.ndarray, start: np.ndarray, end: np.ndarray) -> float:
    segment = end - start
    length2 = float(segment @ segment)
    t = 0.0 if length2 == 0 else float(np.clip((point - start) @ segment / length2, 0.0, 1.0))
    return float(np.linalg.norm(start + t * segment - point))
