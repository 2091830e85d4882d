"""Oracle for PandaPushAndBalance."""

from __future__ import annotations

import numpy as np

from panda_precision_bench.scripted.common import Oracle, move_action
from panda_precision_bench.scripted.pusher_skills import (
    CUBE_KEEP_OUT,
    TRAVEL_HEIGHT,
    approach,
    closed_pads_action,
    pad_reach,
)
from panda_precision_bench.tasks.objects import CUBE_HALF_SIZE
from panda_precision_bench.tasks.push_and_balance import RAMP_ANGLE, RAMP_START_X

_UP = np.array([np.cos(RAMP_ANGLE), 0.0, np.sin(RAMP_ANGLE)])


class PushAndBalanceOracle(Oracle):
    """Push the cube along the table to the foot of the slope, in line with the goal, then up the slope to
    the goal, and hold it there.

    On the table the pads push the cube's middle (as in Push, steering back onto the line of the push) to a
    point in line with the goal short of the slope, then along that line into the slope. Once the cube
    touches the slope the hand moves up the slope at 45 degrees: the pads, pressing the cube's lower face,
    tip it onto the slope and slide it up. Near the goal each step moves the hand by a share of the cube's
    remaining distance up the slope, so that at the goal the hand stands still, pressing the cube: the pads'
    grip and the slope's friction hold it.

    Its main failure since the hand follows each step within the control period: while the cube tips onto
    the slope the hand climbs further than the cube, the vertical pads end up on the cube's top face, and
    pushing from there rolls the cube over its front-bottom edge (traced on seed 0: tilt 41 then 135
    degrees). A climb that follows the cube's tilt (public through ``env.task.cube.quaternion``), keeping
    the pads below the cube's top-rear edge, is the likely fix; not done.
    """

    push_height = CUBE_HALF_SIZE
    travel_height = TRAVEL_HEIGHT
    #: Gap between pads and cube from which a push starts.
    standoff = 0.006
    #: Push per step on the table and up the slope (m), and the share of the remaining distance per step.
    #: push_step: with the hand covering each commanded step, 0.008 gives 83/69 | 75/65 | 68/64 | 62/62
    #: over 100 episodes (5 cm | 2 cm | 1 cm | 5 mm, any/final %) where 0.015 gives 79/69 | 74/66 | 69/63 | 61/57
    #: and 0.009 78/59 | 69/58 | 62/57 | 56/53; 0.006 is too slow (58/40 at 5 cm over 50).
    push_step = 0.008
    climb_step = 0.012
    gain = 0.7
    #: Within this distance (m) of the goal up the slope the hand holds, sinking this much (m) per step.
    #: 5 mm, not 3: at a 5 mm threshold every episode that reaches the goal (62 of 100) still holds it at the
    #: last step, where holding from 3 mm keeps 59 of them (push_step 0.008).
    hold_distance = 0.005
    hold_sink = 0.0005
    #: Where the cube lines up with the goal before going up: this far (m) short of touching the slope, to
    #: this precision (m).
    stage_distance = 0.04
    stage_tolerance = 0.01
    #: Sideways shift of the hand per metre of the cube's sideways error, on the slope.
    steer = 0.7
    #: Sideways error (m) up to which a push goes on, steering back.
    lateral_tolerance = 0.01
    #: The cube counts as at the slope once its centre is this close (m) to resting against the toe.
    toe_margin = 0.002

    def __call__(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        return closed_pads_action(self.env, self._translation(observation))

    def _translation(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        env = self.env
        cube = np.asarray(observation["achieved_goal"], dtype=float)
        goal = np.asarray(observation["desired_goal"], dtype=float)
        hand = env.robot.tcp_position
        at_slope = cube[0] > RAMP_START_X - CUBE_HALF_SIZE - self.toe_margin or cube[2] > CUBE_HALF_SIZE + 0.003
        if at_slope and float(np.linalg.norm(hand - cube)) < 0.06 and hand[0] < cube[0]:
            remaining = float((goal - cube) @ _UP)
            step = float(np.clip(self.gain * remaining, -self.climb_step, self.climb_step))
            target = hand + step * _UP
            target[1] += self.steer * (goal[1] - cube[1])  # steer the cube sideways onto the goal
            if abs(remaining) < self.hold_distance:
                # Holding: the loaded pads creep up the cube's face; keep them from riding over its edge.
                target[2] = min(target[2], hand[2] - self.hold_sink)
            return move_action(env, target, gain=1.0)
        # On the table: to a point in line with the goal short of the slope, then along that line.
        stage = np.array([RAMP_START_X - CUBE_HALF_SIZE - self.stage_distance, goal[1]])
        if cube[0] < stage[0] and float(np.linalg.norm(stage - cube[:2])) > self.stage_tolerance:
            to_aim = stage - cube[:2]
        else:
            to_aim = np.array([1.0, self.gain * (goal[1] - cube[1])])
        direction = to_aim / float(np.linalg.norm(to_aim))
        sideways = np.array([-direction[1], direction[0]])
        contact = CUBE_HALF_SIZE + pad_reach(direction)
        relative = hand[:2] - cube[:2]
        along, lateral = float(relative @ direction), float(relative @ sideways)
        behind = -contact - self.standoff - 0.01 < along < -contact + 0.01
        if behind and abs(lateral) < self.lateral_tolerance and hand[2] < self.push_height + 0.01:
            target = hand[:2] + self.push_step * direction - lateral * sideways
            return move_action(env, np.array([*target, self.push_height]), gain=1.0)
        stand = cube[:2] - (contact + self.standoff) * direction
        action = approach(env, stand, cube[:2], CUBE_KEEP_OUT, self.push_height, self.travel_height)
        return action if action is not None else move_action(env, np.array([*stand, self.push_height]))
