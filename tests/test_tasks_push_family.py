"""The push-family tasks (Slide, PushAndRotate, PushAndBalance, Flip): their physics, goal sampling, goal tests
at the goal pose, resets, gripper and yaw defaults, and their oracles."""

import math

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from panda_precision_bench.goals import quaternion_yaw
from panda_precision_bench.scripted import run_episode, scripted_policy
from panda_precision_bench.scripted.flip import up_face
from panda_precision_bench.scripted.slide import PUCK_REACH_X
from panda_precision_bench.tasks.objects import CUBE_HALF_SIZE, FACE_TILE_RGB
from panda_precision_bench.tasks.push_and_balance import RAMP_ANGLE, SLOPE_QUATERNION, slope_point
from panda_precision_bench.tasks.slide import GOAL_LOW, PUCK_HALF_HEIGHT, PUCK_RADIUS, SLIDE_FRICTION

PUSH_FAMILY = ["PandaSlide-v0", "PandaPushAndRotate-v0", "PandaPushAndBalance-v0", "PandaFlip-v0"]


def _zero_action(env) -> np.ndarray:
    return np.zeros(env.action_space.shape, dtype=np.float32)


def _set_object_to_goal(base) -> None:
    """Put the object at rest at its goal pose (on the slope, lying on it)."""
    task, goal = base.task, base.task.goal
    if hasattr(task, "puck"):
        task.puck.set_pose(goal)
    elif task.goal_layout.has_orientation:
        task.cube.set_pose(goal[:3], goal[3:])
    elif goal[2] > CUBE_HALF_SIZE + 1e-6:
        task.cube.set_pose(goal, SLOPE_QUATERNION)
    else:
        task.cube.set_pose(goal)
    mujoco.mj_forward(base.model, base.data)


def test_a_pushed_puck_slides_and_stops_by_friction():
    env = gym.make("PandaSlide-v0")
    base = env.unwrapped
    env.reset(seed=0)
    start, speed = np.array([-0.1, 0.05, PUCK_HALF_HEIGHT]), 0.5
    base.task.puck.set_pose(start)
    base.data.qvel[base.model.joint("puck_joint").dofadr[0]] = speed  # along +x
    for _ in range(100):
        observation, *_ = env.step(_zero_action(env))
        if np.linalg.norm(base.task.puck.state()[7:10]) < 1e-4:
            break
    else:
        raise AssertionError("the puck did not stop")
    travelled = observation["achieved_goal"] - start
    glide = speed**2 / (2 * SLIDE_FRICTION * 9.81)  # 0.42 m: Coulomb friction alone
    assert travelled[0] == pytest.approx(glide, rel=0.02)
    assert abs(travelled[1]) < 0.002 and abs(travelled[2]) < 0.001  # straight, and flat on the table


def test_slide_goals_lie_on_the_table_beyond_the_reach_of_a_push():
    base = gym.make("PandaSlide-v0").unwrapped
    rng = np.random.default_rng(0)
    goals = np.array([base.task.sample_goal(rng) for _ in range(2000)])
    x_low, y_low, x_high, y_high = base.task.table_extent
    assert goals[:, 0].min() >= x_low + PUCK_RADIUS and goals[:, 0].max() <= x_high - PUCK_RADIUS
    assert goals[:, 1].min() >= y_low + PUCK_RADIUS and goals[:, 1].max() <= y_high - PUCK_RADIUS
    np.testing.assert_allclose(goals[:, 2], PUCK_HALF_HEIGHT)  # at rest on the table top
    # A pushed puck goes no further than PUCK_REACH_X: every goal needs a slide, even at the 5 cm preset.
    assert goals[:, 0].min() >= GOAL_LOW[0] >= PUCK_REACH_X + 0.05
    assert x_high - goals[:, 0].max() > 0.4  # room to slide past the goal and stay on the table


def test_only_slide_makes_the_table_slippery():
    slide, push = gym.make("PandaSlide-v0").unwrapped.model, gym.make("PandaPush-v0").unwrapped.model
    assert slide.geom("table_top").friction[0] == SLIDE_FRICTION == slide.geom("puck").friction[0]
    assert push.geom("table_top").friction[0] == pytest.approx(0.6)


def test_the_slope_is_45_degrees_and_its_goals_lie_on_it():
    base = gym.make("PandaPushAndBalance-v0").unwrapped
    ramp = base.model.geom("ramp")
    normal = base.data.geom_xmat[ramp.id].reshape(3, 3)[:, 2]
    assert math.degrees(math.acos(normal[2])) == pytest.approx(45.0)
    rng = np.random.default_rng(0)
    for _ in range(200):
        goal = base.task.sample_goal(rng)
        height_over_slope = (goal - slope_point(0.0, goal[1])) @ np.array(
            [-math.sin(RAMP_ANGLE), 0, math.cos(RAMP_ANGLE)]
        )
        assert height_over_slope == pytest.approx(CUBE_HALF_SIZE)  # a cube lying on the slope
        assert abs(goal[1]) < base.model.geom("ramp").size[1] - CUBE_HALF_SIZE


def test_a_cube_left_on_the_slope_slides_down():
    env = gym.make("PandaPushAndBalance-v0")
    base = env.unwrapped
    env.reset(seed=0)
    _set_object_to_goal(base)
    goal = base.task.goal.copy()
    for _ in range(15):
        observation, reward, *_ = env.step(_zero_action(env))
    cube = observation["achieved_goal"]
    assert cube[2] < CUBE_HALF_SIZE + 0.005 and cube[0] < goal[0] - 0.03  # back on the table, below the slope
    assert reward == -1.0


def test_a_cube_pressed_by_the_hand_stays_on_the_slope():
    # The oracle pushes the cube up to its goal and presses it there: the cube then stays put. Checked on the
    # first two of seeds 0-9 where the oracle arrives within 100 steps (it reaches 5 mm in about 60% of
    # episodes, benchmarks/oracle_success.py; which ones changes with MuJoCo's rounding, 4.0.1 to 4.1.0), each
    # held for 1 s after the arrival (the episode is lengthened so that a late arrival can be watched).
    env = gym.make("PandaPushAndBalance-v0", precision="ultra", max_episode_steps=150)
    policy = scripted_policy(env)
    held = []
    for seed in range(10):
        observation, _ = env.reset(seed=seed)
        policy.reset()
        for _ in range(100):
            observation, _, _, _, info = env.step(policy(observation))
            if info["is_success"]:
                break
        if not info["is_success"]:
            continue
        for _ in range(25):  # 1 s, within 5 mm of the goal at every step
            observation, reward, _, _, info = env.step(policy(observation))
            assert info["is_success"] and reward == 0.0, f"seed {seed}: the cube left the goal"
        assert np.linalg.norm(env.unwrapped.task.cube.state()[7:10]) < 0.005, f"seed {seed}: the cube slides"
        held.append(seed)
        if len(held) == 2:
            break
    assert len(held) == 2, f"the oracle reached the goal within 100 steps on seeds {held} of 0-9 only"


@pytest.mark.parametrize("env_id", PUSH_FAMILY)
def test_objects_at_the_goal_pose_succeed_with_reward_0(env_id):
    # The instant the object is put at the goal checks the goal geometry for every goal; goals the table
    # supports are then stepped through the env, so that reward and info come from step itself. A cube on
    # the slope would slide down: holding it there is the oracle test above.
    env = gym.make(env_id, precision="ultra")
    base = env.unwrapped
    for seed in range(10):
        env.reset(seed=seed)
        _set_object_to_goal(base)
        achieved, goal = base.task.achieved_goal(), base.task.goal
        assert base.compute_reward(achieved, goal, None) == 0.0
        assert base.goal_layout.is_success(achieved, goal, base.distance_threshold, base.rotation_threshold)
        if env_id != "PandaPushAndBalance-v0":
            _, reward, _, _, info = env.step(_zero_action(env))
            assert info["is_success"] and reward == 0.0


def test_push_and_rotate_yaws_cover_a_full_turn_with_the_cube_flat():
    env = gym.make("PandaPushAndRotate-v0")
    cube_yaws, goal_yaws = [], []
    for seed in range(200):
        observation, _ = env.reset(seed=seed)
        for quaternion, yaws in (
            (observation["achieved_goal"][3:], cube_yaws),
            (observation["desired_goal"][3:], goal_yaws),
        ):
            assert abs(quaternion[1]) < 1e-6 and abs(quaternion[2]) < 1e-6 and quaternion[0] >= 0
            yaws.append(quaternion_yaw(quaternion))
        np.testing.assert_allclose(observation["desired_goal"][2], CUBE_HALF_SIZE, atol=1e-6)
    for yaws in (cube_yaws, goal_yaws):
        assert min(yaws) < -3.0 and max(yaws) > 3.0


def test_flip_starts_and_goals_have_every_face_up_and_the_faces_look_different():
    env = gym.make("PandaFlip-v0")
    base = env.unwrapped
    starts, goals = set(), set()
    for seed in range(120):
        observation, _ = env.reset(seed=seed)
        for quaternion, faces in (
            (observation["achieved_goal"][3:], starts),
            (observation["desired_goal"][3:], goals),
        ):
            assert np.linalg.norm(quaternion) == pytest.approx(1.0) and quaternion[0] >= 0
            faces.add(up_face(quaternion))
    assert starts == goals == set(range(6))
    model, cube = base.model, base.model.body("cube")
    tiles = [g for g in range(model.ngeom) if model.geom_bodyid[g] == cube.id and model.geom_contype[g] == 0]
    assert len(tiles) == 6 and all(model.geom_conaffinity[g] == 0 for g in tiles)
    colours = {tuple(np.round(model.geom_rgba[g][:3].astype(float), 3)) for g in tiles}
    assert colours == set(FACE_TILE_RGB)
    assert cube.mass[0] == pytest.approx(0.1)  # the tiles weigh nothing


@pytest.mark.parametrize(
    "env_id, fingers, yaw",
    [
        ("PandaSlide-v0", False, False),
        ("PandaPushAndRotate-v0", False, False),
        ("PandaPushAndBalance-v0", False, False),
        ("PandaFlip-v0", True, False),
    ],
)
def test_push_oracles_push_with_closed_pads_at_zero_yaw_whatever_the_settings(env_id, fingers, yaw):
    # With the task's default settings and with both flipped: the oracle's actions fit the action space, its
    # fingers close (or stay closed) and the hand does not turn, where fingers and yaw are controlled.
    for block_gripper, ee_yaw_control in ((not fingers, yaw), (fingers, not yaw)):
        env = gym.make(env_id, block_gripper=block_gripper, ee_yaw_control=ee_yaw_control)
        robot = env.unwrapped.robot
        policy = scripted_policy(env)
        observation, _ = env.reset(seed=0)
        policy.reset()
        for _ in range(10):
            action = policy(observation)
            assert env.action_space.contains(action.astype(np.float32))
            observation, *_ = env.step(action)
        assert robot.finger_opening < 0.005, (block_gripper, ee_yaw_control)
        assert abs(robot.tcp_yaw) < 0.05, (block_gripper, ee_yaw_control)  # a turn would be 0.25 rad a step


@pytest.mark.parametrize(
    "env_id, precision, needed, seeds",
    [
        ("PandaSlide-v0", "precise", 3, range(3)),
        ("PandaPushAndBalance-v0", "precise", 2, range(10)),
        ("PandaPushAndRotate-v0", "standard", 3, range(3)),
        ("PandaFlip-v0", "standard", 3, range(3)),
    ],
)
def test_oracle_solves_seeded_episodes(env_id, precision, needed, seeds):
    # The oracle solves `needed` of the first seeded episodes (every one, for the tasks it solves above 95%);
    # its rates over 100 seeds are benchmarks/oracle_success.py's table in the README (PushAndBalance at 1 cm
    # about 60%). A count, not chosen seeds: which episodes succeed changes with MuJoCo's rounding (4.0.1 to
    # 4.1.0 moved PushAndBalance's).
    env = gym.make(env_id, precision=precision)
    policy = scripted_policy(env)
    outcomes = {}
    for seed in seeds:
        outcomes[seed] = run_episode(env, policy, seed=seed)
        if sum(outcome["success_final"] for outcome in outcomes.values()) == needed:
            return
    pytest.fail(f"solved fewer than {needed} of seeds {list(seeds)}: {outcomes}")


def test_flip_oracle_tips_the_cube_over_an_edge():
    env = gym.make("PandaFlip-v0")
    policy = scripted_policy(env)
    observation, _ = env.reset(seed=3)
    start = up_face(observation["achieved_goal"][3:])
    wanted = up_face(observation["desired_goal"][3:])
    assert start != wanted
    for _ in range(40):
        observation, *_ = env.step(policy(observation))
    assert up_face(observation["achieved_goal"][3:]) == wanted
