"""End-effector position/yaw control of the Panda through mink differential inverse kinematics.

Each control step solves one quadratic program (:func:`mink.solve_ik`): a frame task pulls the TCP towards the
target position with the gripper pointing down at the target yaw, a weak posture task keeps the elbow near the
home configuration in the arm's null space, and the joint position and velocity limits of the URDF bound the
step. The velocity is integrated over the control period into joint position targets for the arm's servos.

The commanded configuration is kept between steps (so that the servo setpoint leads the arm crisply in free
motion). When contact blocks the arm, command and measurement drift apart; the lead is clamped to
``max_lead`` radians per joint so that the command never winds up and the pressing force stays bounded.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mink
import numpy as np

from panda_precision_bench.robot import TCP_SITE, build_ik_model, joint_velocity_limits

# Gripper pointing down: TCP z axis along world -z, TCP x axis along world x at zero yaw.
_DOWN = np.diag([1.0, -1.0, -1.0])


def downward_rotation(yaw: float) -> np.ndarray:
    """Rotation matrix of a TCP pointing straight down, turned by ``yaw`` about the world vertical."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ _DOWN


def downward_pose(position: np.ndarray, yaw: float) -> mink.SE3:
    """TCP pose at ``position`` pointing down at ``yaw``: the quaternion of Rz(yaw) @ Rx(pi) is
    (0, cos(yaw/2), sin(yaw/2), 0), written out because building it from the matrix costs a tenth of a solve."""
    half = 0.5 * yaw
    return mink.SE3(np.array([0.0, np.cos(half), np.sin(half), 0.0, *position]))


@dataclass(frozen=True)
class Workspace:
    """Axis-aligned box (world frame, metres) that TCP targets are clipped to.

    The default keeps the fingertips (9.5 mm below the TCP) above the table top at z = 0 and the hand within
    the Panda's comfortable reach from its base at x = -0.6.
    """

    low: tuple[float, float, float] = (-0.40, -0.40, 0.012)
    high: tuple[float, float, float] = (0.30, 0.40, 0.45)
    _low: np.ndarray = field(init=False, repr=False, compare=False)
    _high: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        low, high = np.asarray(self.low, dtype=float), np.asarray(self.high, dtype=float)
        if low.shape != (3,) or high.shape != (3,) or not np.all(low < high):
            raise ValueError(f"workspace needs three lower bounds below three upper bounds, got {self}")
        object.__setattr__(self, "_low", low)
        object.__setattr__(self, "_high", high)

    def clip(self, position: np.ndarray) -> np.ndarray:
        return np.clip(position, self._low, self._high)


DEFAULT_WORKSPACE = Workspace()


class EndEffectorController:
    """Maps a TCP target (position, yaw) to arm joint position targets, one ``solve_ik`` per call.

    Args:
        control_dt: control period in seconds; the IK velocity is integrated over it.
        workspace: box the TCP target is clipped to.
        max_lead: largest difference, per joint in radians, kept between the commanded and the measured arm
            configuration before each IK step (after it, the command leads by at most one more step of
            joint velocity). Free motion at full speed (5 cm per 40 ms step) lags by less than 0.07 rad,
            so 0.2 rad never slows it, while a blocked arm's command cannot run away.
        solver: QP solver name for qpsolvers; daqp is the fastest measured here.
    """

    def __init__(
        self,
        control_dt: float,
        workspace: Workspace = DEFAULT_WORKSPACE,
        max_lead: float = 0.2,
        solver: str = "daqp",
    ) -> None:
        if not control_dt > 0:
            raise ValueError(f"control_dt must be positive, got {control_dt}")
        self.control_dt, self.workspace, self.max_lead, self.solver = control_dt, workspace, max_lead, solver
        model = build_ik_model()
        self.configuration = mink.Configuration(model)
        self._frame_task = mink.FrameTask(
            TCP_SITE, "site", position_cost=1.0, orientation_cost=0.5, lm_damping=1e-3
        )
        self._posture_task = mink.PostureTask(model, cost=1e-3)
        self._tasks = [self._frame_task, self._posture_task]
        self._limits = [
            mink.ConfigurationLimit(model),
            mink.VelocityLimit(model, joint_velocity_limits()),
        ]
        self._command = self.configuration.q.copy()

    def reset(self, arm_qpos: np.ndarray) -> None:
        """Start commanding from ``arm_qpos``, which also becomes the posture the null space is drawn to."""
        self._command[:] = arm_qpos
        self._posture_task.set_target(self._command)

    @property
    def commanded_arm_qpos(self) -> np.ndarray:
        return self._command

    def compute(self, target_position: np.ndarray, target_yaw: float, measured_arm_qpos: np.ndarray) -> np.ndarray:
        """Arm joint position targets that move the TCP towards ``target_position`` at ``target_yaw``.

        The target is clipped to the workspace first; the returned array is the controller's own (copy it to
        keep it).
        """
        lead = self._command - measured_arm_qpos
        np.clip(lead, -self.max_lead, self.max_lead, out=lead)
        self._command[:] = measured_arm_qpos + lead
        self.configuration.update(self._command)
        self._frame_task.set_target(downward_pose(self.workspace.clip(target_position), target_yaw))
        velocity = mink.solve_ik(
            self.configuration,
            self._tasks,
            self.control_dt,
            self.solver,
            damping=1e-3,
            safety_break=False,
            limits=self._limits,
        )
        self._command[:] = self.configuration.integrate(velocity, self.control_dt)
        return self._command
