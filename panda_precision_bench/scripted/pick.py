"""Oracles for PandaPickAndPlace and PandaPickAndPlaceRotate, and the grasping skills that PandaStack's
oracle reuses.

Every action is decided afresh from the current state, with no memory between steps, so an oracle recovers
by itself from a missed grasp or a dropped cube: it opens the fingers, rises and grasps again.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from panda_precision_bench.arm import MAX_HAND_YAW
from panda_precision_bench.goals import quaternion_yaw
from panda_precision_bench.robot import MAX_FINGER_OPENING
from panda_precision_bench.scripted.common import Oracle, move_action, wrap_angle
from panda_precision_bench.tasks.objects import CUBE_HALF_SIZE

if TYPE_CHECKING:
    from panda_precision_bench.env import PandaGoalEnv

CUBE_SIZE = 2 * CUBE_HALF_SIZE
#: Height of the TCP above the cube centre while lining up over it (the fingertips clear the top by 3 cm).
HOVER_HEIGHT = 0.06
#: Largest hand yaw error with which the fingers come down around a cube.
YAW_TOLERANCE = 0.03
#: Height of a carried cube's bottom above the table while it travels to a PickAndPlace goal (no dragging).
PICK_CLEARANCE = 0.02
_OPEN, _CLOSE = 1.0, -1.0


class GraspSkills:
    """Grasp, carry and release a cube with the Panda of ``env``, closed-loop on the measured cube position.

    Each skill returns a full action for the env (translation, then the finger and yaw dimensions). A hand
    yaw of ``None`` leaves the yaw to the env (held at zero without yaw control, unchanged with it).
    """

    def __init__(self, env: PandaGoalEnv) -> None:
        if env.block_gripper:
            raise ValueError("a grasping oracle needs moving fingers: make the env with block_gripper=False")
        self.env = env

    def _action(self, target: np.ndarray, finger: float, hand_yaw: float | None) -> np.ndarray:
        arm = self.env.arm
        turn = 0.0 if hand_yaw is None else arm.turn_towards(hand_yaw)
        return arm.action(move_action(self.env, target), finger=finger, yaw=turn)

    def holds(self, cube: np.ndarray) -> bool:
        """Whether the fingers squeeze the cube centred at ``cube``: they have stopped on it (across its faces
        or, for a cube knocked askew, across its corners) with the cube between the fingertips."""
        robot = self.env.robot
        stopped = bool(np.all(np.abs(robot.finger_velocities) < 0.02))
        on_cube = CUBE_SIZE - 0.006 < robot.finger_opening < CUBE_SIZE * math.sqrt(2) + 0.002
        return stopped and on_cube and bool(np.linalg.norm(cube - robot.tcp_position) < 0.015)

    def grasp(self, cube: np.ndarray, hand_yaw: float | None = None) -> np.ndarray:
        """One step towards grasping the cube centred at ``cube``: line up above it with open fingers (and
        the hand at ``hand_yaw``), come down until the fingertips surround its centre, then close."""
        robot = self.env.robot
        tcp, opening = robot.tcp_position, robot.finger_opening
        lateral = float(np.linalg.norm(cube[:2] - tcp[:2]))
        height = float(tcp[2] - cube[2])
        fingers_open = opening > MAX_FINGER_OPENING - 0.01
        # Closing fingers push the cube towards the middle, so it may move while they close.
        around = lateral < (0.008 if fingers_open else 0.02) and abs(height) < 0.006
        if around and opening > CUBE_SIZE - 0.006:
            return self._action(cube, _CLOSE, hand_yaw)
        above = np.array([tcp[0], tcp[1], cube[2] + HOVER_HEIGHT])
        if not fingers_open:  # closed on nothing, or just released: open while rising clear
            return self._action(np.array([tcp[0], tcp[1], max(tcp[2], above[2])]), _OPEN, hand_yaw)
        yaw_ok = hand_yaw is None or abs(wrap_angle(hand_yaw - robot.tcp_yaw)) < YAW_TOLERANCE
        if yaw_ok and lateral < (0.004 if height > HOVER_HEIGHT - 0.01 else 0.008):
            return self._action(cube, _OPEN, hand_yaw)
        if height < HOVER_HEIGHT - 0.01 and lateral > 0.01:  # beside the cube, low: straight up first
            return self._action(above, _OPEN, hand_yaw)
        return self._action(cube + [0.0, 0.0, HOVER_HEIGHT], _OPEN, hand_yaw)

    def carry(
        self, cube: np.ndarray, target: np.ndarray, clearance: float, hand_yaw: float | None = None
    ) -> np.ndarray:
        """One step carrying the held cube towards ``target`` (its centre): up until its bottom is
        ``clearance`` above the table, over at that height (or the target's, if higher), then down onto the
        target. The TCP keeps its measured offset to the cube, so the cube itself is steered."""
        transit = CUBE_HALF_SIZE + clearance
        waypoint = np.asarray(target, dtype=float)
        if np.linalg.norm(target[:2] - cube[:2]) > 0.01:
            if cube[2] < transit - 0.005:
                waypoint = np.array([cube[0], cube[1], transit + 0.005])
            else:
                waypoint = np.array([target[0], target[1], max(target[2], transit)])
        tcp = self.env.robot.tcp_position
        return self._action(waypoint + (tcp - cube), _CLOSE, hand_yaw)

    def release(self) -> np.ndarray:
        """Open the fingers with the hand still."""
        return self._action(self.env.robot.tcp_position, _OPEN, None)


class PickAndPlaceOracle(Oracle):
    """Grasp the cube, carry it to the goal and hold it there (a goal in the air cannot be let go of)."""

    def __init__(self, env: PandaGoalEnv) -> None:
        super().__init__(env)
        self.skills = GraspSkills(env)

    def __call__(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        cube = np.asarray(observation["achieved_goal"], dtype=float)
        goal = np.asarray(observation["desired_goal"], dtype=float)
        if self.skills.holds(cube):
            return self.skills.carry(cube, goal, PICK_CLEARANCE)
        return self.skills.grasp(cube)


def grasp_yaw(cube_yaw: float, goal_yaw: float, margin: float = 0.1) -> float:
    """Hand yaw at which to grasp a flat cube at ``cube_yaw`` so that turning it to ``goal_yaw`` keeps the
    hand within its yaw range (``margin`` inside the limits where possible), turning the hand least.

    The fingers fit the cube at any quarter turn from its yaw; holding it, the hand turns with it, so the
    hand ends at the grasp yaw plus ``goal_yaw - cube_yaw``.
    """
    turn = wrap_angle(goal_yaw - cube_yaw)
    limit = MAX_HAND_YAW - margin

    def cost(grasp: float) -> tuple[float, float]:
        beyond = max(abs(grasp), abs(grasp + turn)) - limit
        return max(beyond, 0.0), abs(grasp)

    return min((cube_yaw + quarter * math.pi / 2 for quarter in range(-2, 3)), key=cost)


class PickAndPlaceRotateOracle(Oracle):
    """:class:`PickAndPlaceOracle` with yaw: grasp at :func:`grasp_yaw`, then turn the hand by the cube's
    remaining yaw error while carrying it."""

    def __init__(self, env: PandaGoalEnv) -> None:
        if not env.ee_yaw_control:
            raise ValueError("the rotating oracle needs the yaw action: make the env with ee_yaw_control=True")
        super().__init__(env)
        self.skills = GraspSkills(env)

    def __call__(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        achieved = np.asarray(observation["achieved_goal"], dtype=float)
        desired = np.asarray(observation["desired_goal"], dtype=float)
        cube, cube_yaw = achieved[:3], quaternion_yaw(achieved[3:])
        goal, goal_yaw = desired[:3], quaternion_yaw(desired[3:])
        if self.skills.holds(cube):
            hand_yaw = self.env.robot.tcp_yaw + wrap_angle(goal_yaw - cube_yaw)
            return self.skills.carry(cube, goal, PICK_CLEARANCE, hand_yaw)
        return self.skills.grasp(cube, grasp_yaw(cube_yaw, goal_yaw))
