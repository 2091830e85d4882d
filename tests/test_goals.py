"""Goal geometry: exact angles, so that an achieved goal compared with itself succeeds at any threshold."""

import gymnasium as gym
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from panda_precision_bench.goals import GoalLayout, quaternion_angle
from panda_precision_bench.registry import TASKS
from panda_precision_bench.scripted import scripted_policy

ORIENTATION_ENV_IDS = [env_id for env_id, spec in TASKS.items() if spec.has_orientation]


def _unit_quaternions(n: int, seed: int = 0) -> np.ndarray:
    quaternions = np.random.default_rng(seed).normal(size=(n, 4))
    return quaternions / np.linalg.norm(quaternions, axis=1, keepdims=True)


def test_a_float32_quaternion_against_itself_or_its_negation_is_exactly_0():
    # float32 quaternions are unit only to about 1e-7; 2 acos(|<q, q>|) read up to 7e-4 rad on them.
    quaternions = _unit_quaternions(100_000).astype(np.float32)
    assert quaternion_angle(quaternions, quaternions).max() == 0.0
    assert quaternion_angle(quaternions, -quaternions).max() == 0.0
    assert (quaternion_angle(quaternions, quaternions) <= 1e-4).all()


def test_angles_match_scipy_and_do_not_depend_on_the_norm():
    first, second = _unit_quaternions(1000, seed=1), _unit_quaternions(1000, seed=2)
    to_xyzw = [1, 2, 3, 0]
    expected = (Rotation.from_quat(first[:, to_xyzw]).inv() * Rotation.from_quat(second[:, to_xyzw])).magnitude()
    np.testing.assert_allclose(quaternion_angle(first, second), expected, atol=1e-12)
    np.testing.assert_allclose(quaternion_angle(3.0 * first, 0.5 * second), expected, atol=1e-12)
    small = np.array([np.cos(5e-6), np.sin(5e-6), 0.0, 0.0])  # a 1e-5 rad turn about x
    assert quaternion_angle(np.array([1.0, 0.0, 0.0, 0.0]), small) == pytest.approx(1e-5, rel=1e-9)


@pytest.mark.parametrize("env_id", ORIENTATION_ENV_IDS)
def test_rollout_goals_against_themselves_succeed_at_1e_4_rad(env_id):
    # What next-future's next relabels do: the reward of a transition's own next achieved goal.
    env = gym.make(env_id, distance_threshold=1e-6, rotation_threshold=1e-4)
    policy, (observation, _) = scripted_policy(env.unwrapped), env.reset(seed=0)
    achieved = [observation["achieved_goal"]]
    for _ in range(100):  # the oracle moves the object, so the goals differ from step to step
        observation, *_ = env.step(policy(observation))
        achieved.append(observation["achieved_goal"])
    achieved = np.array(achieved)
    rewards = env.unwrapped.compute_reward(achieved, achieved, {})
    assert (rewards == 0.0).all()
    shifted = env.unwrapped.compute_reward(achieved[1:], achieved[:-1], {})
    assert (shifted < 0).any()  # the threshold is tight enough to fail on moving objects


@pytest.mark.parametrize(
    ("n_positions", "has_orientation"), [(1, False), (1, True), (2, False)], ids=["position", "pose", "two"]
)
@pytest.mark.parametrize("batch", [(), (5,), (2, 3)], ids=["single", "batch", "grid"])
def test_position_distance_is_the_largest_distance_over_the_positions(n_positions, has_orientation, batch):
    layout = GoalLayout(n_positions, has_orientation)
    rng = np.random.default_rng(n_positions + 2 * has_orientation)
    achieved = rng.normal(size=(*batch, layout.size)).astype(np.float32)
    desired = rng.normal(size=(*batch, layout.size)).astype(np.float32)
    positions = 3 * n_positions
    per_position = np.linalg.norm(
        (achieved[..., :positions] - desired[..., :positions]).reshape(*batch, n_positions, 3), axis=-1
    )
    distance = layout.position_distance(achieved, desired)
    assert np.shape(distance) == batch and distance.dtype == np.float32
    np.testing.assert_allclose(distance, per_position.max(axis=-1), rtol=1e-6)
    if has_orientation:  # the quaternion plays no part
        desired[..., -4:] = -desired[..., -4:]
        np.testing.assert_array_equal(layout.position_distance(achieved, desired), distance)


def test_the_angle_of_one_pair_is_the_batched_angle_to_the_bit():
    # A step computes one pair in Python floats; HER's relabelling batches through NumPy: both must agree.
    first = _unit_quaternions(3000, seed=3)
    near = first + 10.0 ** np.random.default_rng(4).uniform(-8, 0, size=(3000, 1)) * _unit_quaternions(3000, 5)
    for dtype in (np.float64, np.float32):
        achieved, desired = first.astype(dtype), (near / np.linalg.norm(near, axis=1, keepdims=True)).astype(dtype)
        batched = quaternion_angle(achieved, desired)
        single = np.array([quaternion_angle(a, d) for a, d in zip(achieved, desired, strict=True)])
        np.testing.assert_array_equal(single, batched)
        assert isinstance(quaternion_angle(achieved[0], desired[0]), np.float64)
