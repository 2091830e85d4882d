"""The grasping tasks (PickAndPlace, Stack, PickAndPlaceRotate): grip under load, goal sampling, goal tests
at the goal pose, resets and their oracles."""

import math

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from panda_precision_bench.arm import MAX_HAND_YAW
from panda_precision_bench.goals import quaternion_yaw, wrap_angle
from panda_precision_bench.robot import FINGER_GRASP_SOLREF, FINGER_GRASP_SOLREFFRICTION
from panda_precision_bench.scripted import run_episode, scripted_policy
from panda_precision_bench.scripted.pick import grasp_yaw
from panda_precision_bench.tasks.objects import CUBE_HALF_SIZE
from panda_precision_bench.tasks.pick_and_place import GOAL_IN_AIR_PROBABILITY, GOAL_MAX_LIFT
from panda_precision_bench.tasks.pick_and_place_rotate import YAW_RANGE
from panda_precision_bench.tasks.push import SAMPLE_HALF_RANGE
from panda_precision_bench.tasks.stack import MIN_SEPARATION

GRASP_ENV_IDS = ["PandaPickAndPlace-v0", "PandaStack-v0", "PandaPickAndPlaceRotate-v0"]
#: Full-speed tours of the goal region: corner to opposite corner through its height, and straight up and down.
#: The low waypoints are at 8 cm: the hand turns about 2 cm past a waypoint at full speed, which from 5 cm
#: drove the cube into the table (a collision, not slip in the grasp).
CARRY_TOURS = {
    "corners": [(0.15, 0.15, 0.22), (0.15, -0.15, 0.08), (-0.15, -0.15, 0.22), (-0.15, 0.15, 0.08)],
    "up_down": [(0.0, 0.0, 0.25), (0.0, 0.0, 0.08)],
}


def _grasped_by_oracle(env, seed: int):
    """Reset ``env`` (PickAndPlace) and let its oracle run until it holds the cube."""
    policy = scripted_policy(env)
    observation, _ = env.reset(seed=seed)
    for _ in range(env.spec.max_episode_steps):
        if policy.skills.holds(observation["achieved_goal"]):
            return policy
        observation, *_ = env.step(policy(observation))
    raise AssertionError(f"seed {seed}: the oracle did not grasp the cube")


@pytest.mark.parametrize("tour", list(CARRY_TOURS))
@pytest.mark.parametrize("seed", [0, 1])
def test_grasped_cube_slips_less_than_2_5mm_in_2s_of_full_speed_carrying(tour, seed):
    # Half the 5 mm limit. Worst of seeds 0-9 and both tours (this test's body run for each): 1.91 mm (mean
    # 1.57) at 0.8-1.1 m/s with reversals of up to 34 m/s^2. Before poses were read after the last substep
    # (``env.STATE_READOUT_VERSION`` 2) the TCP was read 2 ms late, and the same loop read 5.25 mm.
    env = gym.make("PandaPickAndPlace-v0")
    base = env.unwrapped
    policy = _grasped_by_oracle(env, seed)
    robot, cube = base.robot, base.task.cube

    def cube_in_hand() -> np.ndarray:
        return robot.tcp_rotation.T @ (cube.position - robot.tcp_position)

    while robot.tcp_position[2] < 0.12:  # lift at full speed
        base.step(np.array([0.0, 0.0, 1.0, -1.0]))
    start, slip, speeds, waypoint = cube_in_hand(), 0.0, [], 0
    for _ in range(50):  # 2 s at 25 Hz
        target = np.asarray(CARRY_TOURS[tour][waypoint])
        if np.linalg.norm(target - robot.tcp_position) < 0.03:
            waypoint = (waypoint + 1) % len(CARRY_TOURS[tour])
            target = np.asarray(CARRY_TOURS[tour][waypoint])
        direction = target - robot.tcp_position
        base.step(np.array([*(direction / np.abs(direction).max()), -1.0]))  # a full action, 5 cm
        slip = max(slip, float(np.linalg.norm(cube_in_hand() - start)))
        speeds.append(np.linalg.norm(robot.tcp_linear_velocity))
    assert np.mean(speeds) > 0.75  # m/s: the arm really moves at full speed
    assert slip < 0.0025
    assert policy.skills.holds(cube.position)


def test_pad_contacts_with_cubes_are_stiff_only_in_grasping_tasks():
    for env_id in GRASP_ENV_IDS:
        model = gym.make(env_id).unwrapped.model
        assert model.npair > 0
        np.testing.assert_array_equal(model.pair_solref, np.tile(FINGER_GRASP_SOLREF, (model.npair, 1)))
        np.testing.assert_array_equal(
            model.pair_solreffriction, np.tile(FINGER_GRASP_SOLREFFRICTION, (model.npair, 1))
        )
    assert gym.make("PandaPush-v0").unwrapped.model.npair == 0


def _set_objects_to_goal(base) -> None:
    """Put every object at rest exactly at its goal pose."""
    task, goal = base.task, base.task.goal
    if hasattr(task, "red"):
        task.red.set_pose(goal[:3])
        task.green.set_pose(goal[3:6])
    elif task.goal_layout.has_orientation:
        task.cube.set_pose(goal[:3], goal[3:])
    else:
        task.cube.set_pose(goal[:3])
    mujoco.mj_forward(base.model, base.data)


def _zero_action(env) -> np.ndarray:
    return np.zeros(env.action_space.shape, dtype=np.float32)


@pytest.mark.parametrize("env_id", GRASP_ENV_IDS)
def test_objects_at_the_goal_pose_succeed_with_reward_0(env_id):
    # The instant the objects are put at the goal, before physics moves them, checks the goal geometry for
    # every goal, lifted ones included. Goals the table supports (on the table, or the stack) are then
    # stepped through the env, so that reward and info come from step itself; a lifted cube would fall, and
    # holding one at its goal is what the oracle tests below do.
    env = gym.make(env_id, precision="ultra")
    base = env.unwrapped
    supported = 0
    for seed in range(12):
        env.reset(seed=seed)
        _set_objects_to_goal(base)
        achieved, goal = base.task.achieved_goal(), base.task.goal
        assert base.compute_reward(achieved, goal, None) == 0.0
        assert base.goal_layout.is_success(achieved, goal, base.distance_threshold, base.rotation_threshold)
        if hasattr(base.task, "red") or goal[2] == CUBE_HALF_SIZE:  # a stack, or a cube on the table
            supported += 1
            _, reward, _, _, info = env.step(_zero_action(env))
            assert info["is_success"] and reward == 0.0
    assert supported > 0


def test_reset_redraws_goals_that_are_already_achieved():
    # At 20 cm most first draws are already achieved: reset must draw again until one is not.
    env = gym.make("PandaPickAndPlace-v0", distance_threshold=0.2)
    for seed in range(100):
        observation, info = env.reset(seed=seed)
        assert not info["is_success"]
        assert np.linalg.norm(observation["achieved_goal"] - observation["desired_goal"]) > 0.2


def test_stack_cubes_never_overlap_and_the_spot_is_clear_at_reset():
    env = gym.make("PandaStack-v0")
    for seed in range(300):
        observation, _ = env.reset(seed=seed)
        red, green = observation["achieved_goal"][:3], observation["achieved_goal"][3:]
        spot = observation["desired_goal"][:3]
        assert np.linalg.norm(red[:2] - green[:2]) >= MIN_SEPARATION - 1e-6
        assert np.linalg.norm(spot[:2] - green[:2]) >= MIN_SEPARATION - 1e-6
        np.testing.assert_allclose([red[2], green[2], spot[2]], CUBE_HALF_SIZE, atol=1e-6)
        np.testing.assert_allclose(observation["desired_goal"][3:], spot + [0, 0, 2 * CUBE_HALF_SIZE], atol=1e-6)


def test_pick_and_place_goals_follow_the_panda_gym_rule():
    env = gym.make("PandaPickAndPlace-v0").unwrapped
    rng = np.random.default_rng(0)
    goals = np.array([env.task.sample_goal(rng) for _ in range(4000)])
    lift = goals[:, 2] - CUBE_HALF_SIZE
    assert np.abs(goals[:, :2]).max() <= SAMPLE_HALF_RANGE
    assert lift.min() >= 0.0 and lift.max() <= GOAL_MAX_LIFT
    assert np.mean(lift > 0) == pytest.approx(GOAL_IN_AIR_PROBABILITY, abs=0.03)


def test_rotate_yaws_span_the_hand_range_and_the_hand_yaw_is_observed():
    assert YAW_RANGE == MAX_HAND_YAW
    env = gym.make("PandaPickAndPlaceRotate-v0")
    base = env.unwrapped
    cube_yaws, goal_yaws = [], []
    for seed in range(200):
        observation, _ = env.reset(seed=seed)
        quaternion = observation["achieved_goal"][3:]
        assert abs(quaternion[1]) < 1e-6 and abs(quaternion[2]) < 1e-6  # flat: a pure yaw
        cube_yaws.append(quaternion_yaw(quaternion))
        goal_yaws.append(quaternion_yaw(observation["desired_goal"][3:]))
    for yaws in (cube_yaws, goal_yaws):
        assert min(yaws) < -1.3 and max(yaws) > 1.3 and np.abs(yaws).max() <= YAW_RANGE + 1e-6
    for _ in range(3):  # turn the hand at full speed, 0.25 rad per step
        observation, *_ = env.step(np.array([0.0, 0.0, 0.0, 0.0, 1.0], dtype=np.float32))
    assert base.robot.tcp_yaw > 0.25
    yaw_index = base.arm.layout.yaw_observation_index
    assert observation["observation"][yaw_index] == pytest.approx(base.robot.tcp_yaw, abs=1e-6)


def test_grasp_yaw_fits_the_cube_and_keeps_the_hand_in_range():
    rng = np.random.default_rng(0)
    for cube_yaw, goal_yaw in rng.uniform(-YAW_RANGE, YAW_RANGE, size=(500, 2)):
        grasp = grasp_yaw(cube_yaw, goal_yaw)
        quarter_turns = (grasp - cube_yaw) / (math.pi / 2)
        assert quarter_turns == pytest.approx(round(quarter_turns), abs=1e-9)
        place = grasp + wrap_angle(goal_yaw - cube_yaw)
        assert abs(grasp) <= MAX_HAND_YAW + 1e-9 and abs(place) <= MAX_HAND_YAW + 1e-9


@pytest.mark.parametrize("env_id", GRASP_ENV_IDS)
def test_oracle_solves_seeded_episodes_at_5mm(env_id):
    env = gym.make(env_id, precision="ultra")  # 5 mm, and 0.05 rad for the orientation
    policy = scripted_policy(env)
    for seed in range(4):
        outcome = run_episode(env, policy, seed=seed)
        assert outcome["success_final"], f"seed {seed}: {outcome}"


def test_grasping_oracles_need_the_fingers():
    with pytest.raises(ValueError, match="block_gripper=False"):
        scripted_policy(gym.make("PandaPickAndPlace-v0", block_gripper=True))
    with pytest.raises(ValueError, match="ee_yaw_control=True"):
        scripted_policy(gym.make("PandaPickAndPlaceRotate-v0", ee_yaw_control=False))
