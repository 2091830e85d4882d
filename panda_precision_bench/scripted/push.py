"""Oracle for PandaPush."""

from __future__ import annotations

import numpy as np

from panda_precision_bench.scripted.common import Oracle, move_action
from panda_precision_bench.scripted.pusher_skills import TRAVEL_HEIGHT, closed_pads_action
from panda_precision_bench.tasks.objects import CUBE_HALF_SIZE


class PushOracle(Oracle):
    """Closed-loop pushing with the closed fingers.

    The pusher works from behind the cube on the line from the goal through the cube. Off that line it lifts
    over the cube, moves above the point behind it and comes down; on the line it moves forward by a
    fraction of the cube's remaining distance (all of it far from the goal, ``approach_gain`` of it near the
    goal, so that the cube does not slide past), steering back onto the line as it goes.
    """

    #: TCP height while pushing (the cube's centre) and while passing over the cube.
    push_height = CUBE_HALF_SIZE
    travel_height = TRAVEL_HEIGHT
    #: Distance from the cube centre to the TCP where the pads touch the cube's face (19-35 mm by direction).
    contact_offset = CUBE_HALF_SIZE + 0.012
    #: Sideways error, in metres, up to which the pusher keeps pushing and corrects on the way.
    lateral_tolerance = 0.02
    #: Horizontal error, in metres, at which the pusher may come down behind the cube.
    arrival_tolerance = 0.004
    #: Share of the remaining distance covered per step within 2 cm of the goal.
    approach_gain = 0.6
    #: Share of the distance threshold within which the pusher stands still.
    hold_fraction = 0.5
    #: Largest pusher advance per step (a full action).
    max_push_step = 0.05

    def __call__(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        return closed_pads_action(self.env, self._translation(observation))

    def _translation(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        env = self.env
        cube = np.asarray(observation["achieved_goal"], dtype=float)
        goal = np.asarray(observation["desired_goal"], dtype=float)
        hand = env.robot.tcp_position
        to_goal = goal[:2] - cube[:2]
        distance = float(np.linalg.norm(to_goal))
        if distance < self.hold_fraction * env.distance_threshold:
            return np.zeros(3)  # close enough at this precision: stop before nudging the cube past the goal
        direction = to_goal / distance
        relative = hand[:2] - cube[:2]
        along = float(relative @ direction)  # negative behind the cube
        lateral = relative - along * direction
        low = hand[2] < self.push_height + 0.015
        behind = along < -(self.contact_offset - 0.012)
        if low and behind and np.linalg.norm(lateral) < self.lateral_tolerance:
            step = min(self.max_push_step, distance if distance > 0.02 else self.approach_gain * distance)
            target = hand[:2] + direction * step - lateral
            return move_action(env, np.array([*target, self.push_height]))
        start = cube[:2] - direction * (self.contact_offset + 0.006)
        clear_of_cube = np.linalg.norm(relative) > self.contact_offset + 0.025
        if low and not clear_of_cube:
            return move_action(env, np.array([*hand[:2], self.travel_height]))  # lift off the cube first
        if np.linalg.norm(hand[:2] - start) > self.arrival_tolerance:
            height = self.push_height if clear_of_cube and low else max(self.travel_height, self.push_height)
            if clear_of_cube and not low:
                height = hand[2]  # keep the height, descend once above the start point
            return move_action(env, np.array([*start, height]))
        return move_action(env, np.array([*start, self.push_height]))
