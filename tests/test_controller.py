"""The mink end-effector controller and the robot model: tracking, gravity compensation, no wind-up."""

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from panda_precision_bench.controllers import Workspace
from panda_precision_bench.controllers.ee_controller import downward_rotation
from panda_precision_bench.robot import HOME_ARM_QPOS, joint_velocity_limits


def _lead_bound(controller):
    """The clamp before the IK step plus the one step of joint velocity that the IK adds."""
    return controller.max_lead + max(joint_velocity_limits().values()) * controller.control_dt


@pytest.fixture
def env():
    env = gym.make("PandaReach-v0").unwrapped
    env.reset(seed=0)
    return env


def _run_controller(env, target, yaw, steps):
    for _ in range(steps):
        joints = env.controller.compute(np.asarray(target, dtype=float), yaw, env.robot.arm_qpos)
        env.robot.command(joints, 0.0)
        mujoco.mj_step(env.model, env.data, nstep=env.n_substeps)


def _rotation_error_degrees(rotation, target):
    cosine = (np.trace(target.T @ rotation) - 1.0) / 2.0
    return np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0)))


@pytest.mark.parametrize(
    "target, yaw",
    [((0.1, 0.1, 0.1), 0.5), ((-0.2, -0.15, 0.3), -1.0), ((0.15, -0.2, 0.03), 1.4), ((0.0, 0.0, 0.2), -1.5)],
)
def test_tcp_settles_within_1mm_and_1degree(env, target, yaw):
    _run_controller(env, target, yaw, steps=60)
    assert np.linalg.norm(env.robot.tcp_position - np.asarray(target)) < 1e-3
    assert _rotation_error_degrees(env.robot.tcp_rotation, downward_rotation(yaw)) < 1.0
    assert env.robot.tcp_yaw == pytest.approx(yaw, abs=np.radians(1.0))


def test_still_arm_sags_less_than_1mm(env):
    start = env.robot.tcp_position.copy()
    env.robot.command(HOME_ARM_QPOS, 0.0)
    mujoco.mj_step(env.model, env.data, nstep=1000)  # 2 s
    assert np.linalg.norm(env.robot.tcp_position - start) < 1e-3


def test_without_gravity_compensation_the_arm_sags(env):
    # The sag test above can fail: switch the compensation off and the servo alone lets the arm drop.
    env.model.body_gravcomp[:] = 0.0
    start = env.robot.tcp_position.copy()
    env.robot.command(HOME_ARM_QPOS, 0.0)
    mujoco.mj_step(env.model, env.data, nstep=1000)
    assert np.linalg.norm(env.robot.tcp_position - start) > 1e-3


def test_pressing_on_the_table_does_not_wind_up():
    # A workspace that reaches below the table top lets the controller press the hand into the table.
    env = gym.make("PandaReach-v0", workspace=Workspace(low=(-0.4, -0.4, -0.1))).unwrapped
    env.reset(seed=0)
    controller = env.controller
    _run_controller(env, (0.0, 0.0, -0.1), 0.0, steps=50)  # 2 s of pressing down
    pressed = env.robot.tcp_position.copy()
    assert pressed[2] > 0.0  # the table holds the hand up, so command and measurement drift apart
    assert np.abs(controller.commanded_arm_qpos - env.robot.arm_qpos).max() <= _lead_bound(controller)
    # Release: the next steps lift the hand, there is no stored command to unwind first.
    _run_controller(env, pressed + [0.0, 0.0, 0.1], 0.0, steps=3)
    assert env.robot.tcp_position[2] > pressed[2] + 0.03


def test_targets_are_clipped_to_the_workspace(env):
    workspace = env.controller.workspace
    _run_controller(env, (0.0, 0.0, 2.0), 0.0, steps=60)
    assert env.robot.tcp_position[2] == pytest.approx(workspace.high[2], abs=1e-3)
    _run_controller(env, (0.0, 0.0, -2.0), 0.0, steps=60)
    assert env.robot.tcp_position[2] == pytest.approx(workspace.low[2], abs=1e-3)
    np.testing.assert_array_equal(
        workspace.clip(np.array([9.0, -9.0, -9.0])), [workspace.high[0], *workspace.low[1:]]
    )


def test_workspace_validation():
    with pytest.raises(ValueError, match="workspace"):
        Workspace(low=(0.0, 0.0, 0.5), high=(1.0, 1.0, 0.1))


@pytest.mark.parametrize("yaw", [-1.5, -0.3, 0.0, 0.7, 1.5])
def test_downward_pose_matches_the_rotation_matrix(yaw):
    from panda_precision_bench.controllers.ee_controller import downward_pose

    pose = downward_pose(np.array([0.1, 0.2, 0.3]), yaw)
    np.testing.assert_allclose(pose.rotation().as_matrix(), downward_rotation(yaw), atol=1e-12)
    np.testing.assert_allclose(pose.translation(), [0.1, 0.2, 0.3])
