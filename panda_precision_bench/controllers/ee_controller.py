"""End-effector position/yaw control of the Panda through mink differential inverse kinematics.

Each control step solves one quadratic program, the one :func:`mink.solve_ik` builds: mink's frame task pulls
the TCP towards the target position with the gripper pointing down at the target yaw, mink's posture task
keeps the elbow near the home configuration in the arm's null space, and the joint position and velocity
limits of the URDF (mink's ``ConfigurationLimit`` and ``VelocityLimit``) bound the step. Both limits are boxes
on the joint displacement, so they are passed to daqp as one pair of bounds instead of 28 general inequality
rows; that, calling daqp directly and assembling the objective with fewer NumPy calls cut a control step from
98 to 30 us (warm caches; 47 inside a step, where its code is cold after the physics) with the same solution
(``tests/test_controller.py`` checks it against ``mink.solve_ik``). The frame task's error and Jacobian are
mink's compiled SE3 operations, called here directly on one reading of the TCP pose. The solution is a joint
velocity for the control period, which the arm servos follow as a ramp from the measured configuration
(:meth:`panda_precision_bench.robot.PandaRobot.track`).

Each step starts from the measured configuration and keeps no command of its own: when contact blocks the
arm, the setpoint's lead over the arm is what one step asks for, never an accumulation over steps, so nothing
winds up and the pressing force stays bounded.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import daqp
import mujoco
import numpy as np

from panda_precision_bench.controllers.mink_adapter import mink
from panda_precision_bench.controllers.mink_adapter import se3 as _lie  # the SE3 operations mink's FrameTask calls
from panda_precision_bench.robot import TCP_SITE, build_ik_model, joint_velocity_limits

# IK weights: the TCP pose dominates, the posture only settles the null space (elbow); Levenberg-Marquardt and
# solver damping keep the step bounded near singularities.
_POSITION_COST, _ORIENTATION_COST, _LM_DAMPING = 1.0, 0.5, 1e-3
_POSTURE_COST = 1e-3
_DAMPING = 1e-3
_LIMIT_GAIN = 0.95  # mink.ConfigurationLimit's default

# Gripper pointing down: TCP z axis along world -z, TCP x axis along world x at zero yaw.
_DOWN = np.diag([1.0, -1.0, -1.0])


def downward_rotation(yaw: float) -> np.ndarray:
    """Rotation matrix of a TCP pointing straight down, turned by ``yaw`` about the world vertical."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ _DOWN


def downward_pose(position: Sequence[float], yaw: float) -> tuple[float, ...]:
    """TCP pose at ``position`` (x, y, z) pointing down at ``yaw``, in mink's SE3 layout ``wxyz_xyz``
    (quaternion, then translation): the quaternion of Rz(yaw) @ Rx(pi) is (0, cos(yaw/2), sin(yaw/2), 0),
    written out because building it from the matrix costs a tenth of a solve."""
    half = 0.5 * yaw
    x, y, z = position
    return 0.0, math.cos(half), math.sin(half), 0.0, x, y, z


@dataclass(frozen=True)
class Workspace:
    """Axis-aligned box (world frame, metres) that TCP targets are clipped to.

    The default keeps the fingertips (9.5 mm below the TCP) above the table top at z = 0 and the hand within
    the Panda's comfortable reach from its base at x = -0.6.
    """

    low: tuple[float, float, float] = (-0.40, -0.40, 0.012)
    high: tuple[float, float, float] = (0.30, 0.40, 0.45)

    def __post_init__(self) -> None:
        low, high = np.asarray(self.low, dtype=float), np.asarray(self.high, dtype=float)
        if low.shape != (3,) or high.shape != (3,) or not np.all(low < high):
            raise ValueError(f"workspace needs three lower bounds below three upper bounds, got {self}")
        object.__setattr__(self, "low", tuple(low.tolist()))
        object.__setattr__(self, "high", tuple(high.tolist()))

    def clip(self, x: float, y: float, z: float) -> tuple[float, float, float]:
        """The point of the box nearest to (x, y, z). In Python floats: on a step's hot path each NumPy call
        costs 2-4 us, its code cold after the physics."""
        (low_x, low_y, low_z), (high_x, high_y, high_z) = self.low, self.high
        return min(max(x, low_x), high_x), min(max(y, low_y), high_y), min(max(z, low_z), high_z)


DEFAULT_WORKSPACE = Workspace()


class EndEffectorController:
    """Maps a TCP target (position, yaw) to an arm joint velocity, one ``solve_ik`` per call.

    Args:
        control_dt: control period in seconds; the IK velocity reaches the target over it.
        workspace: box the TCP target is clipped to.
    """

    def __init__(self, control_dt: float, workspace: Workspace = DEFAULT_WORKSPACE) -> None:
        if not control_dt > 0:
            raise ValueError(f"control_dt must be positive, got {control_dt}")
        self.control_dt, self.workspace = control_dt, workspace
        model = build_ik_model()
        self.configuration = mink.Configuration(model)
        self._frame_task = mink.FrameTask(
            TCP_SITE,
            "site",
            position_cost=_POSITION_COST,
            orientation_cost=_ORIENTATION_COST,
            lm_damping=_LM_DAMPING,
        )
        self._posture_task = mink.PostureTask(model, cost=_POSTURE_COST)
        # The QP's objective is mink.solve_ik's, assembled here in the same floating-point operations (so the
        # same bits; tests/test_controller.py checks the solution against mink.solve_ik) with fewer NumPy calls:
        # the frame task's cost weights are fixed, and so is the posture task's Hessian (its Jacobian is the
        # identity on hinge joints), a diagonal whose product with the posture error is the diagonal times it;
        # that error, mj_differentiatePos on hinge joints, is q minus the posture target, to the bit.
        if not np.all(model.jnt_type == mujoco.mjtJoint.mjJNT_HINGE):
            raise ValueError("the posture error below assumes the IK model has hinge joints only")
        if self._frame_task.gain != 1.0:
            raise ValueError("the objective below assumes the frame task's gain is 1")
        if model.neq:
            raise ValueError("the kinematics below assume the IK model has no equality constraints")
        self._model, self._data = model, self.configuration.data
        self._site = model.site(TCP_SITE).id
        self._target = np.empty(7)  # the target pose, mink's wxyz_xyz layout
        self._site_jacobian = np.empty((6, model.nv))
        self._lm_damping = self._frame_task.lm_damping
        self._negative_cost = -self._frame_task.cost
        self._negative_cost_column = self._negative_cost[:, None]
        self._posture_task.set_target(self.configuration.q)
        posture_hessian = self._posture_task.compute_qp_objective(self.configuration).H
        self._posture_diagonal = np.diag(posture_hessian).copy()
        if not np.array_equal(np.diag(self._posture_diagonal), posture_hessian):
            raise RuntimeError("the posture task's Hessian is not diagonal: does the IK model have a free joint?")
        # mink.ConfigurationLimit's bounds (its default gain: approach a joint limit by at most 95% of the
        # remaining range per step) and mink.VelocityLimit's, as boxes on the displacement over control_dt:
        # three lists over the joints, of lower limits, upper limits and largest steps.
        max_step = control_dt * np.array([joint_velocity_limits()[model.joint(j).name] for j in range(model.njnt)])
        self._limits = (*model.jnt_range.T.tolist(), max_step.tolist())
        self._no_rows = np.zeros((0, model.nv))
        self._sense = np.zeros(model.nv, dtype=np.intc)

    def parameters(self) -> dict[str, object]:
        """Everything besides the model and the workspace that shapes the controller's output, for the
        dynamics fingerprint."""
        return {
            "position_cost": _POSITION_COST,
            "orientation_cost": _ORIENTATION_COST,
            "lm_damping": _LM_DAMPING,
            "posture_cost": _POSTURE_COST,
            "damping": _DAMPING,
            "limit_gain": _LIMIT_GAIN,
            "solver": "daqp",
            "velocity_limits": joint_velocity_limits(),
        }

    def reset(self, arm_qpos: np.ndarray) -> None:
        """Make ``arm_qpos`` the posture the null space is drawn to."""
        self._posture_task.set_target(arm_qpos)

    def compute(
        self, target_position: Sequence[float], target_yaw: float, measured_arm_qpos: np.ndarray
    ) -> np.ndarray:
        """Arm joint velocity (rad/s, shape (7,)) that brings the TCP from ``measured_arm_qpos`` to
        ``target_position`` (x, y, z) at ``target_yaw`` in one control period, within the joint limits.

        The target is clipped to the workspace first.
        """
        model, data, site = self._model, self._data, self._site
        # mink's Configuration.update (the IK model has no equality constraints), then what its FrameTask's
        # compute_error and compute_jacobian do, in the same calls of mink's compiled Lie-group operations,
        # reading the TCP pose once rather than twice and writing the target pose into one array in place
        # rather than building and copying an SE3; with the bounds below, 96 -> 78 us inside a step (AMD EPYC),
        # the same bits (benchmarks/trajectory_digest.py).
        data.qpos = measured_arm_qpos
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        target = self._target
        target[:] = downward_pose(self.workspace.clip(*target_position), target_yaw)
        xmat = data.site_xmat[site]
        tcp = _lie.xmat_xpos_to_wxyz_xyz(xmat, data.site_xpos[site])
        error = _lie.se3_rminus(target, tcp)
        jacobian = self._site_jacobian
        mujoco.mj_jacSite(model, data, jacobian[:3], jacobian[3:], site)
        body_jacobian = _lie.se3_rotation_adjoint_from_xmat(xmat) @ jacobian
        # The frame task's Jacobian is -jlog(T_tb) @ body_jacobian; negating is exact in floating point, so the
        # weighted Jacobian (cost times it) is the negated cost times jlog(T_tb) @ body_jacobian, to the bit.
        log_jacobian = _lie.se3_jlog(_lie.se3_inverse_multiply(target, tcp)) @ body_jacobian
        # mink's Task._assemble_qp: weighted residual, Gauss-Newton Hessian with Levenberg-Marquardt damping.
        weighted_error = self._negative_cost * error
        weighted_jacobian = self._negative_cost_column * log_jacobian
        mu = self._lm_damping * float(weighted_error @ weighted_error)
        hessian = weighted_jacobian.T @ weighted_jacobian
        diagonal = hessian.reshape(-1)[:: hessian.shape[0] + 1]  # a view: matmul's result is C-contiguous
        if mu > 0.0:
            diagonal += mu
        diagonal += self._posture_diagonal
        diagonal += _DAMPING
        posture_error = measured_arm_qpos - self._posture_task.target_q
        gradient = self._posture_diagonal * posture_error - weighted_error @ weighted_jacobian
        # mink.ConfigurationLimit's and mink.VelocityLimit's boxes, intersected, in Python floats: the values of
        # NumPy's elementwise operations, without five NumPy calls.
        lower, upper = [], []
        for q, low, high, max_step in zip(measured_arm_qpos.tolist(), *self._limits, strict=True):
            bound = max(_LIMIT_GAIN * (low - q), -max_step)
            lower.append(bound)
            # a joint already past its limit may stay there, not go further
            upper.append(max(min(_LIMIT_GAIN * (high - q), max_step), bound))
        step, _, exitflag, _ = daqp.solve(
            hessian, gradient, self._no_rows, np.array(upper), np.array(lower), self._sense
        )
        if exitflag <= 0:
            raise RuntimeError(f"the IK problem has no solution (daqp exit flag {exitflag})")
        return step / self.control_dt
