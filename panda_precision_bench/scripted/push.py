"""Oracle for PandaPush."""

from __future__ import annotations

import numpy as np

from panda_precision_bench.env import PandaGoalEnv
from panda_precision_bench.scripted.common import move_action
from panda_precision_bench.tasks.objects import CUBE_HALF_SIZE


class PushOracle:
    """Closed-loop pushing with the closed fingers.

    The pusher stands behind the cube on the line from the goal through the cube. When it is off that line
    it lifts over the cube and comes down behind it; on the line it pushes the cube forward by the remaining
    distance, slowing down near the goal so that the cube does not slide past.
    """

    #: Height of the TCP while pushing (cube centre) and while passing over the cube.
    push_height = CUBE_HALF_SIZE
    travel_height = 0.075
    #: Distance from the cube centre to the TCP when the pads touch the cube face.
    contact_offset = CUBE_HALF_SIZE + 0.012
    #: Largest sideways error, in metres, tolerated while pushing.
    lateral_tolerance = 0.008

    def __init__(self, env: PandaGoalEnv) -> None:
        self.env = env

    def __call__(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        env = self.env
        cube = np.asarray(observation["achieved_goal"], dtype=float)
        goal = np.asarray(observation["desired_goal"], dtype=float)
        hand = env.robot.tcp_position
        to_goal = goal[:2] - cube[:2]
        distance = np.linalg.norm(to_goal)
        if distance < 1e-3:
            return move_action(env, np.array([*hand[:2], self.push_height]))
        direction = to_goal / distance
        behind = cube[:2] - direction * (self.contact_offset + 0.01)
        relative = hand[:2] - cube[:2]
        along = relative @ direction  # negative when the hand is behind the cube
        lateral = relative - along * direction
        on_line = np.linalg.norm(lateral) < self.lateral_tolerance and along < -self.contact_offset + 0.01
        if on_line:
            if hand[2] > self.push_height + 0.01:
                return move_action(env, np.array([*hand[:2], self.push_height]))
            # Push the cube on by the remaining distance, correcting drift off the line.
            push_to = cube[:2] - direction * self.contact_offset + direction * distance - lateral
            speed = float(np.clip(distance / 0.05, 0.15, 1.0))
            return move_action(env, np.array([*push_to, self.push_height]), speed)
        near_cube = np.linalg.norm(relative) < self.contact_offset + 0.03
        if near_cube and hand[2] < self.travel_height - 0.01 and along > -self.contact_offset:
            return move_action(env, np.array([*hand[:2], self.travel_height]))
        if np.linalg.norm(hand[:2] - behind) > 0.01:
            height = self.travel_height if np.linalg.norm(relative) < 0.08 else self.push_height
            return move_action(env, np.array([*behind, max(height, hand[2] if near_cube else height)]))
        return move_action(env, np.array([*behind, self.push_height]))
