"""The mink end-effector controller and the robot model: tracking, gravity compensation, no wind-up."""

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from panda_precision_bench.controllers import Workspace
from panda_precision_bench.controllers.ee_controller import downward_pose, downward_rotation
from panda_precision_bench.robot import HOME_ARM_QPOS, joint_velocity_limits


@pytest.fixture
def env():
    env = gym.make("PandaReach-v0").unwrapped
    env.reset(seed=0)
    return env


def _run_controller(env, target, yaw, steps):
    for _ in range(steps):
        velocity = env.controller.compute(np.asarray(target, dtype=float), yaw, env.robot.arm_qpos)
        env.robot.track(env.robot.arm_qpos, velocity, 0.0)
        mujoco.mj_step(env.model, env.data, nstep=env.n_substeps)


def _rotation_error_degrees(rotation, target):
    cosine = (np.trace(target.T @ rotation) - 1.0) / 2.0
    return np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0)))


@pytest.mark.parametrize(
    "target, yaw",
    [((0.1, 0.1, 0.1), 0.5), ((-0.2, -0.15, 0.3), -1.0), ((0.15, -0.2, 0.03), 1.4), ((0.0, 0.0, 0.2), -1.5)],
)
def test_tcp_settles_within_1mm_and_1degree(target, yaw):
    # Through the env's actions (full speed towards the target, then proportional), as a policy drives it.
    env = gym.make("PandaReach-v0", ee_yaw_control=True).unwrapped
    env.reset(seed=0)
    target = np.asarray(target)
    for _ in range(60):
        move = np.clip((target - env.robot.tcp_position) / env.max_step_size, -1.0, 1.0)
        turn = np.clip((yaw - env.robot.tcp_yaw) / env.max_yaw_step, -1.0, 1.0)
        env.step(np.array([*move, turn]))
    assert np.linalg.norm(env.robot.tcp_position - target) < 1e-3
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
    leads = []
    for _ in range(75):  # 3 s of pressing down
        _run_controller(env, (0.0, 0.0, -0.1), 0.0, steps=1)
        leads.append(np.abs(env.robot.arm_setpoint - env.robot.arm_qpos).max())
    pressed = env.robot.tcp_position.copy()
    # The table holds the hand up (the fingertips sink a few mm into the soft contact under the arm's full
    # torque), far above the target, so setpoint and measurement drift apart.
    assert pressed[2] > -0.005
    # Each step restarts the setpoint ramp at the measured arm, so the lead stays bounded (measured 0.13-0.49
    # rad while the arm settles into its pressing posture, then 0.19-0.24) instead of growing with the time
    # spent pressing, as a wound-up command would.
    assert max(leads) < 0.6 and np.mean(leads[-25:]) <= np.mean(leads[:25]) + 0.02
    # Release: the next steps lift the hand, there is no stored command to unwind first.
    _run_controller(env, pressed + [0.0, 0.0, 0.1], 0.0, steps=3)
    assert env.robot.tcp_position[2] > pressed[2] + 0.03


def test_targets_are_clipped_to_the_workspace(env):
    workspace = env.controller.workspace
    _run_controller(env, (0.0, 0.0, 2.0), 0.0, steps=60)
    assert env.robot.tcp_position[2] == pytest.approx(workspace.high[2], abs=1e-3)
    _run_controller(env, (0.0, 0.0, -2.0), 0.0, steps=60)
    assert env.robot.tcp_position[2] == pytest.approx(workspace.low[2], abs=1e-3)
    assert workspace.clip(9.0, -9.0, -9.0) == (workspace.high[0], *workspace.low[1:])
    assert workspace.clip(0.1, 0.2, 0.3) == (0.1, 0.2, 0.3)
    assert Workspace(low=(0, 0, 0), high=(1, 1, 1)).clip(-1.0, 0.5, 2.0) == (0.0, 0.5, 1.0)


def test_workspace_validation():
    with pytest.raises(ValueError, match="workspace"):
        Workspace(low=(0.0, 0.0, 0.5), high=(1.0, 1.0, 0.1))


@pytest.mark.parametrize("yaw", [-1.5, -0.3, 0.0, 0.7, 1.5])
def test_downward_pose_matches_the_rotation_matrix(yaw):
    import mink

    pose = mink.SE3(np.array(downward_pose(np.array([0.1, 0.2, 0.3]), yaw)))
    np.testing.assert_allclose(pose.rotation().as_matrix(), downward_rotation(yaw), atol=1e-12)
    np.testing.assert_allclose(pose.translation(), [0.1, 0.2, 0.3])


def _held_action_displacements(env, action, steps):
    env.reset(seed=0)
    positions = [env.robot.tcp_position.copy()]
    for _ in range(steps):
        env.step(np.asarray(action, dtype=np.float32))
        positions.append(env.robot.tcp_position.copy())
    return np.linalg.norm(np.diff(positions, axis=0), axis=1)


def test_a_held_full_action_moves_the_hand_about_5cm_per_step(env):
    # panda-gym's hand, measured side by side (same +y action from reset), moves 4.24 cm per steady step. Ours
    # measured 5.05-5.12 cm: each target is 5 cm from where the hand is at the step's start, and the servos'
    # lag carries it about 1 mm further.
    steps = _held_action_displacements(env, [0.0, 1.0, 0.0], 6)
    assert np.all(steps[1:] > 0.045) and np.all(steps < 0.0525)


def test_stopping_from_full_speed_overshoots_less_than_3cm_and_then_holds(env):
    _held_action_displacements(env, [0.0, 1.0, 0.0], 6)
    stop = env.robot.tcp_position.copy()
    travel = []
    for _ in range(15):
        env.step(np.zeros(3, dtype=np.float32))
        travel.append(np.linalg.norm(env.robot.tcp_position - stop))
    # The URDF's 87 N m on joints 1-4 stops 1.2 m/s in about 2.3 cm (measured 23.3 mm); half speed in 7 mm.
    assert max(travel) < 0.03
    assert abs(travel[-1] - travel[-5]) < 1e-4  # at rest: no creep


def test_the_ik_step_is_the_one_mink_solve_ik_computes(env):
    import mink

    controller, rng = env.controller, np.random.default_rng(0)
    limits = [
        mink.ConfigurationLimit(controller.configuration.model),
        mink.VelocityLimit(controller.configuration.model, joint_velocity_limits()),
    ]
    for _ in range(20):
        qpos = HOME_ARM_QPOS + rng.uniform(-0.3, 0.3, 7)
        target, yaw = rng.uniform([-0.2, -0.2, 0.02], [0.2, 0.2, 0.3]), rng.uniform(-1.5, 1.5)
        ours = controller.compute(target, yaw, qpos).copy()
        controller.configuration.update(qpos)
        pose = downward_pose(controller.workspace.clip(*target), yaw)
        controller._frame_task.set_target(mink.SE3(np.array(pose)))
        reference = mink.solve_ik(
            controller.configuration,
            [controller._frame_task, controller._posture_task],
            controller.control_dt,
            "daqp",
            damping=1e-3,
            safety_break=False,
            limits=limits,
        )
        np.testing.assert_allclose(ours, reference, atol=1e-8)
