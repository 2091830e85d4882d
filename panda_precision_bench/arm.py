"""The Panda as an agent sees it: the layout of its actions and of its share of the observation, and the
mapping from an action to servo commands through the end-effector controller (panda-gym's ``Robot``).

An action is, in this order (every entry in [-1, 1]):

* ``dx, dy, dz``: TCP target displacement from the measured TCP, in units of ``max_step_size`` metres;
* the finger dimension, unless the gripper is blocked: change of the fingertip distance, in units of
  :data:`~panda_precision_bench.robot.MAX_FINGER_OPENING`;
* the yaw dimension, where the hand yaw is controlled: change of the hand yaw, in units of ``max_yaw_step``
  radians.

The robot's share of the observation is, in this order: TCP position (m, 3), TCP linear velocity (m/s, 3),
the fingertip distance (m, 1) unless the gripper is blocked, the hand yaw (rad, 1) where it is controlled.

:class:`ArmLayout` is the layout alone (no model: the registry computes dimensions with it);
:class:`PandaArm` applies actions to a :class:`~panda_precision_bench.robot.PandaRobot`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from panda_precision_bench.controllers import EndEffectorController
from panda_precision_bench.goals import wrap_angle
from panda_precision_bench.robot import HOME_ARM_QPOS, MAX_FINGER_OPENING, PandaRobot

#: A parallel gripper is symmetric under a half turn, so hand yaw targets stay within a quarter turn (rad).
MAX_HAND_YAW = math.pi / 2
#: Size of the translation part of an action, and of the TCP position and velocity in the observation.
TRANSLATION_SIZE = 3
_TCP_STATE_SIZE = 6


@dataclass(frozen=True)
class ArmLayout:
    """Where each part of an action and of the robot's observation lies, for one gripper and yaw setting.

    Args:
        block_gripper: the fingers are held closed and have no action dimension nor observation entry.
        ee_yaw_control: the hand yaw has an action dimension and an observation entry.
    """

    block_gripper: bool
    ee_yaw_control: bool

    def _parts(self, base: int) -> tuple[int | None, int | None, int]:
        """(finger index, yaw index, size) of a vector of ``base`` entries followed by the finger and the yaw
        parts where they exist: the layout of actions and of the robot's observation alike."""
        finger = None if self.block_gripper else base
        yaw = base + (not self.block_gripper) if self.ee_yaw_control else None
        return finger, yaw, base + (not self.block_gripper) + self.ee_yaw_control

    @property
    def finger_index(self) -> int | None:
        """Index of the finger dimension of an action, ``None`` with the gripper blocked."""
        return self._parts(TRANSLATION_SIZE)[0]

    @property
    def yaw_index(self) -> int | None:
        """Index of the yaw dimension of an action, ``None`` without yaw control."""
        return self._parts(TRANSLATION_SIZE)[1]

    @property
    def action_size(self) -> int:
        """Number of action dimensions: 3, plus one for the fingers and one for the yaw where controlled."""
        return self._parts(TRANSLATION_SIZE)[2]

    @property
    def finger_observation_index(self) -> int | None:
        """Index of the finger opening in the observation, ``None`` with the gripper blocked."""
        return self._parts(_TCP_STATE_SIZE)[0]

    @property
    def yaw_observation_index(self) -> int | None:
        """Index of the hand yaw in the observation, ``None`` without yaw control."""
        return self._parts(_TCP_STATE_SIZE)[1]

    @property
    def observation_size(self) -> int:
        """Number of robot entries at the start of the observation: 6, plus the finger opening and the hand
        yaw where they are controlled."""
        return self._parts(_TCP_STATE_SIZE)[2]

    def action(self, translation: np.ndarray, finger: float = 0.0, yaw: float = 0.0) -> np.ndarray:
        """A full action (float64, shape ``(action_size,)``) from its parts: ``translation`` (dx, dy, dz),
        and ``finger`` and ``yaw``, each kept only where this layout has that dimension (0 holds the fingers
        and the yaw where they are). The parts are not clipped."""
        action = np.empty(self.action_size)
        action[:TRANSLATION_SIZE] = translation
        if self.finger_index is not None:
            action[self.finger_index] = finger
        if self.yaw_index is not None:
            action[self.yaw_index] = yaw
        return action


class PandaArm:
    """Drives a :class:`PandaRobot` with actions laid out by an :class:`ArmLayout`, through an
    :class:`EndEffectorController`, and reads the robot's share of the observation. It does not step the
    physics: the env does, after :meth:`apply`.

    Args:
        robot: the Panda in the env's scene.
        controller: maps TCP targets to arm joint velocities.
        layout: the gripper and yaw settings.
        max_step_size: TCP target displacement of a full translation action, in metres.
        max_yaw_step: hand rotation of a full yaw action, in radians.
    """

    def __init__(
        self,
        robot: PandaRobot,
        controller: EndEffectorController,
        layout: ArmLayout,
        max_step_size: float,
        max_yaw_step: float,
    ) -> None:
        self.robot, self.controller, self.layout = robot, controller, layout
        self.max_step_size, self.max_yaw_step = max_step_size, max_yaw_step
        self._finger_index, self._yaw_index = layout.finger_index, layout.yaw_index

    @property
    def action_size(self) -> int:
        return self.layout.action_size

    @property
    def observation_size(self) -> int:
        return self.layout.observation_size

    def reset(self) -> None:
        """Put the arm at rest at :data:`HOME_ARM_QPOS`, the fingers open (closed with a blocked gripper), and
        make that configuration the controller's posture."""
        opening = 0.0 if self.layout.block_gripper else MAX_FINGER_OPENING
        self.robot.reset(HOME_ARM_QPOS, opening)
        self.controller.reset(HOME_ARM_QPOS)

    def apply(self, action: Sequence[float]) -> None:
        """Command the servos for one control step from ``action`` (``action_size`` floats in [-1, 1]): the TCP
        target is the measured TCP plus the translation times :attr:`max_step_size`, the yaw target the
        measured yaw plus the yaw dimension times :attr:`max_yaw_step` (within +-:data:`MAX_HAND_YAW`; zero
        without yaw control), the finger opening the measured one plus the finger dimension times
        :data:`MAX_FINGER_OPENING` (within its range; closed with a blocked gripper)."""
        robot, step = self.robot, self.max_step_size
        # In Python floats, to the same values as NumPy's (a step's hot path: each NumPy call there costs
        # 2-4 us, its code cold after the physics; np.clip's dispatch alone 3).
        x, y, z = robot.tcp_position.tolist()
        target_position = (x + action[0] * step, y + action[1] * step, z + action[2] * step)
        target_yaw = 0.0
        if self._yaw_index is not None:
            yaw = robot.tcp_yaw + float(action[self._yaw_index]) * self.max_yaw_step
            target_yaw = min(max(yaw, -MAX_HAND_YAW), MAX_HAND_YAW)
        opening = 0.0
        if self._finger_index is not None:
            opening = robot.finger_opening + float(action[self._finger_index]) * MAX_FINGER_OPENING
            opening = min(max(opening, 0.0), MAX_FINGER_OPENING)
        arm_qpos = robot.arm_qpos
        robot.track(arm_qpos, self.controller.compute(target_position, target_yaw, arm_qpos), opening)

    def observation_parts(self) -> list[np.ndarray | list[float]]:
        """The robot's share of the observation, in parts to concatenate (float64): TCP position (m), TCP
        linear velocity (m/s), then the finger opening (m) and the hand yaw (rad) where they are controlled.
        Views of the simulation state, valid until the next physics step."""
        robot = self.robot
        parts: list[np.ndarray | list[float]] = [robot.tcp_position, robot.tcp_linear_velocity]
        scalars = []  # the layout observes the fingers and the yaw where it acts on them, fingers first
        if self._finger_index is not None:
            scalars.append(robot.finger_opening)
        if self._yaw_index is not None:
            scalars.append(robot.tcp_yaw)
        if scalars:
            parts.append(scalars)
        return parts

    # -- building actions, for scripted policies --------------------------------------------------------
    def action(self, translation: np.ndarray, finger: float = 0.0, yaw: float = 0.0) -> np.ndarray:
        """:meth:`ArmLayout.action`: a full action from its translation, finger and yaw parts."""
        return self.layout.action(translation, finger, yaw)

    def move_towards(self, target: np.ndarray, speed: float = 1.0, gain: float = 1.0) -> np.ndarray:
        """Translation part (dx, dy, dz) of an action asking for ``gain`` of the way from the measured TCP to
        ``target`` (m), each entry within +-``speed``."""
        return np.clip(gain * (target - self.robot.tcp_position) / self.max_step_size, -speed, speed)

    def turn_towards(self, yaw: float) -> float:
        """Yaw part of an action turning the hand towards ``yaw`` (rad) the short way round, within [-1, 1]."""
        turn = wrap_angle(yaw - self.robot.tcp_yaw) / self.max_yaw_step
        return float(np.clip(turn, -1.0, 1.0))
