"""Oracle for PandaFlip."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from panda_precision_bench.scripted.common import Oracle, move_action, wrap_angle
from panda_precision_bench.scripted.pusher_skills import (
    CUBE_KEEP_OUT,
    TRAVEL_HEIGHT,
    PosePusher,
    approach,
    closed_pads_action,
    leading_span,
)
from panda_precision_bench.tasks.objects import CUBE_HALF_SIZE

if TYPE_CHECKING:
    from panda_precision_bench.env import PandaGoalEnv

#: Outward normals, in the cube's frame, of its faces +x, -x, +y, -y, +z, -z.
_FACE_NORMALS = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float)


def _rotation(quaternion: np.ndarray) -> np.ndarray:
    matrix = np.empty(9)
    mujoco.mju_quat2Mat(matrix, quaternion)
    return matrix.reshape(3, 3)


def up_face(quaternion: np.ndarray) -> int:
    """Index (+x, -x, +y, -y, +z, -z) of the cube face that points most nearly up."""
    return int(np.argmax(_FACE_NORMALS @ _rotation(quaternion)[2]))


class FlipOracle(Oracle):
    """Tip the cube until the goal's top face is up, then push it to the goal's position and yaw.

    A tip rolls the cube over its far bottom edge, the side face that is to come up first: the closed pads
    press that face 3 cm up and move along the circle the pressed point takes about the edge. (A level push,
    even near the top, only slides the cube: the gripping pads hold the face down as it would rise.) If the
    goal's top face is at the bottom, a first tip, towards the goal among those the hand can reach, takes it
    to a side. Once the right face is up the :class:`PosePusher` of PushAndRotate does position and yaw.
    """

    #: TCP height where a tip starts (the pads then press the face between 2 and 4 cm up), how far (m) they
    #: press into it, and the turn (rad) of the pads' circle per step and in all.
    tip_height = 0.03
    press = 0.002
    tip_rate = 0.1
    max_tip_angle = 1.1
    travel_height = TRAVEL_HEIGHT
    standoff = 0.006
    #: The tip is over once the rising face points this far up (the cube then falls onto it by itself), and
    #: the cube rests on its new face once the face points this far up: until then it may still fall back, so
    #: the pusher, whose approach would take the pads off the face, waits.
    tipped = 0.8
    settled = 0.95
    #: The hand, this far (m) beyond the cube's centre to tip it, should stay short of this x.
    reach_margin = 0.035
    reach_x = 0.19
    #: A tip rolls the cube about one side (4 cm) along the push: the two tips that bring the bottom face up
    #: roll it this far (m) one way, and should leave it within the pusher's reach (``max_cube_x``).
    double_roll = 4 * CUBE_HALF_SIZE

    def __init__(self, env: PandaGoalEnv) -> None:
        super().__init__(env)
        self.pusher = PosePusher(env)
        self._reach = 0.0
        self.reset()

    def reset(self) -> None:
        """Forget the current tip and stroke (for a new episode)."""
        self.pusher.reset()
        self._arc: tuple[np.ndarray, np.ndarray, float] | None = None  # pivot (x, y), push direction, turn

    def __call__(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        achieved = np.asarray(observation["achieved_goal"], dtype=float)
        goal = np.asarray(observation["desired_goal"], dtype=float)
        cube, quaternion, goal_quaternion = achieved[:3], achieved[3:], goal[3:]
        rotation = _rotation(quaternion)
        wanted = up_face(goal_quaternion)  # the face, in the cube's frame, the goal has on top
        normal = rotation @ _FACE_NORMALS[wanted]
        if normal[2] < self.settled:
            if normal[2] < -0.5:
                # The wanted face is at the bottom: bring it to a side first, tipping the cube towards the
                # goal among the tips the hand can reach.
                sides = sorted((rotation @ n for n in _FACE_NORMALS), key=lambda n: abs(n[2]))[:4]
                reachable = [
                    n
                    for n in sides
                    if cube[0] + self.reach_margin * n[0] < self.reach_x
                    and cube[0] - self.double_roll * n[0] <= self.pusher.max_cube_x
                ] or sides
                normal = max(reachable, key=lambda n: float(-n[:2] @ (goal[:2] - cube[:2])))
            translation = self._tip(cube, normal)
        else:
            self._arc = None  # a later tip (the cube knocked over) starts afresh from the cube's new pose
            error = np.empty(4)
            inverse = quaternion * np.array([1.0, -1.0, -1.0, -1.0])
            mujoco.mju_mulQuat(error, goal_quaternion, inverse)
            yaw_error = wrap_angle(2.0 * math.atan2(error[3], error[0]))
            side = min(range(6), key=lambda face: abs((rotation @ _FACE_NORMALS[face])[2]))
            side_normal = rotation @ _FACE_NORMALS[side]
            face_angle = math.atan2(side_normal[1], side_normal[0])
            translation = self.pusher.act(cube[:2], face_angle, yaw_error, goal[:2])
        return closed_pads_action(self.env, translation)

    def _tip(self, cube: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """Tip up the side face with outward ``normal``: the pads press it low and move along the circle it
        takes about the cube's far bottom edge, lifting it over that edge."""
        self.pusher.reset()
        hand = self.env.robot.tcp_position
        if normal[2] > self.tipped:
            self._arc = None
            return move_action(self.env, np.array([*hand[:2], self.travel_height]))  # let it fall over
        if self._arc is not None:
            pivot, push, angle = self._arc
            angle = min(angle + self.tip_rate, self.max_tip_angle)
            self._arc = (pivot, push, angle)
            # The pads' start relative to the pivot (along the push, up), turned by the angle.
            along, up = -(2 * CUBE_HALF_SIZE + self._reach) + self.press, self.tip_height
            c, s = math.cos(angle), math.sin(angle)
            target = np.array([*(pivot + (c * along + s * up) * push), -s * along + c * up])
            if angle >= self.max_tip_angle:
                self._arc = None
            return move_action(self.env, target)
        push = -normal[:2] / float(np.linalg.norm(normal[:2]))
        tangent = np.array([-push[1], push[0]])
        reach, low, high = leading_span(-push, tangent)
        self._reach = reach
        stand = cube[:2] - (CUBE_HALF_SIZE + reach + self.standoff) * push - (low + high) / 2 * tangent
        action = approach(self.env, stand, cube[:2], CUBE_KEEP_OUT, self.tip_height, self.travel_height)
        if action is not None:
            return action
        self._arc = (cube[:2] + CUBE_HALF_SIZE * push - (low + high) / 2 * tangent, push, 0.0)
        return self._tip(cube, normal)
