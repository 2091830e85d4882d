"""HER goal-selection strategies on a synthetic goal env whose achieved goals encode where they come from.

The achieved goal of state ``s_t`` is ``(env index, episode index, t)``; transition ``t`` of an episode
therefore has next achieved goal ``(env, episode, t + 1)`` and episode length ``T`` (also observed). The
buffers are filled through SB3's own rollout collection (an off-policy algorithm that never trains), with
several envs, episodes of different lengths and a ring buffer that wraps around many times.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.vec_env import DummyVecEnv
from stable_baselines3.her import HerReplayBuffer

from baselines.agent.strategies import (
    FutureHerReplayBuffer,
    NextFutureHerReplayBuffer,
    available_strategies,
    get_strategy,
    register_strategy,
)
from tests.her_buffers import N_ENVS, K, filled_buffer, relabelled

STRATEGIES = ["future", "future_exclude_next", "next_future", "next_future_exclude_next"]


@pytest.fixture(scope="module", params=STRATEGIES)
def samples(request: pytest.FixtureRequest) -> tuple[str, dict[str, np.ndarray]]:
    strategy = get_strategy(request.param)
    buffer = filled_buffer(strategy.buffer_class, **strategy.buffer_kwargs)
    np.random.seed(1)
    return request.param, relabelled(buffer, batch_size=512, rounds=40)


def test_relabelled_goals_come_from_the_same_episode_and_never_from_the_past(samples) -> None:
    _, s = samples
    t, goal_step = s["ag"][:, 2], s["goal"][:, 2]
    np.testing.assert_array_equal(s["goal"][:, :2], s["ag"][:, :2])  # same env index, same episode index
    assert (goal_step >= t + 1).all() and (goal_step <= s["T"]).all()
    assert (s["next_ag"][:, 2] == t + 1).all()
    assert len(np.unique(s["ag"][:, 0])) == N_ENVS


def expected_next_probability(strategy: str, t: np.ndarray, length: np.ndarray) -> np.ndarray:
    """P(relabelled goal = own next achieved goal) for transition ``t`` of an episode of length ``length``."""
    remaining = length - t  # number of positions j in [t, T)
    p_future_picks_next = np.where(remaining == 1, 1.0, 0.0) if "exclude_next" in strategy else 1.0 / remaining
    p_next = 1.0 / K if strategy.startswith("next_future") else 0.0
    return p_next + (1.0 - p_next) * p_future_picks_next


def test_next_goal_share_matches_the_strategy(samples) -> None:
    strategy, s = samples
    is_next = s["goal"][:, 2] == s["ag"][:, 2] + 1
    p = expected_next_probability(strategy, s["ag"][:, 2], s["T"])
    tolerance = 5.0 * np.sqrt(np.sum(p * (1.0 - p)))  # 5 std of the (Poisson-)binomial count
    assert abs(is_next.sum() - p.sum()) <= tolerance  # exact (zero variance) for future_exclude_next
    if strategy == "next_future_exclude_next":  # away from episode ends the next share is exactly 1/k
        inner = s["ag"][:, 2] < s["T"] - 1
        n = inner.sum()
        assert abs(is_next[inner].sum() - n / K) < 5.0 * np.sqrt(n * (1 / K) * (1 - 1 / K))


@pytest.mark.parametrize("threshold", [0.0, 1e-9, 1e-3, 0.5])
def test_next_relabelled_rewards_are_zero_at_any_threshold(threshold: float) -> None:
    buffer = filled_buffer(NextFutureHerReplayBuffer, exclude_next=True)
    np.random.seed(2)
    s = relabelled(buffer, batch_size=256, rounds=5, threshold=threshold)
    is_next = s["goal"][:, 2] == s["ag"][:, 2] + 1
    assert is_next.sum() > 200
    assert (s["reward"][is_next] == 0.0).all()
    assert (s["reward"][~is_next] == -1.0).all()  # other relabels are at least one step away


def test_exclude_next_never_picks_next_except_for_an_episode_last_transition() -> None:
    buffer = filled_buffer(FutureHerReplayBuffer, exclude_next=True)
    np.random.seed(3)
    s = relabelled(buffer, batch_size=512, rounds=10)
    t, goal_step, last = s["ag"][:, 2], s["goal"][:, 2], s["ag"][:, 2] == s["T"] - 1
    assert last.any() and (~last).any()
    assert (goal_step[~last] >= t[~last] + 2).all()
    assert (goal_step[last] == t[last] + 1).all()  # forced: the episode ends at s_{t+1}


def test_future_is_sb3_future_bit_for_bit() -> None:
    ours = filled_buffer(FutureHerReplayBuffer)
    sb3 = filled_buffer(HerReplayBuffer, goal_selection_strategy="future")
    for buffer in (ours, sb3):
        np.random.seed(4)
        buffer.samples = [buffer.sample(256) for _ in range(3)]
    for mine, reference in zip(ours.samples, sb3.samples, strict=True):
        for key in mine.observations:
            assert th.equal(mine.observations[key], reference.observations[key])
        assert th.equal(mine.rewards, reference.rewards)


def test_registry_lists_builtins_and_rejects_unknown_names() -> None:
    assert set(STRATEGIES) <= set(available_strategies())
    with pytest.raises(ValueError, match="unknown HER strategy 'nope'.*future.*next_future"):
        get_strategy("nope")
    with pytest.raises(TypeError):
        register_strategy("not_a_buffer")(dict)
    with pytest.raises(ValueError, match="already registered"):
        register_strategy("future")(NextFutureHerReplayBuffer)
    assert get_strategy("next_future_exclude_next").replay_buffer_kwargs(3) == {
        "n_sampled_goal": 3,
        "exclude_next": True,
    }


def test_a_registered_custom_strategy_is_used_by_sb3() -> None:
    @register_strategy("test_final")
    class FinalHerReplayBuffer(FutureHerReplayBuffer):
        def _goal_positions(self, current: np.ndarray, ep_length: np.ndarray) -> np.ndarray:
            return ep_length - 1

    # Re-registering the same class (a re-imported plugin) keeps it; another class under the name is refused.
    assert register_strategy("test_final")(FinalHerReplayBuffer) is FinalHerReplayBuffer
    assert get_strategy("test_final").buffer_class is FinalHerReplayBuffer
    with pytest.raises(ValueError, match="'test_final' is already registered"):
        register_strategy("test_final", exclude_next=True)(FinalHerReplayBuffer)
    buffer = filled_buffer(get_strategy("test_final").buffer_class)
    np.random.seed(5)
    s = relabelled(buffer, batch_size=256, rounds=2)
    np.testing.assert_array_equal(s["goal"][:, 2], s["T"])


@pytest.mark.parametrize("env_id", ["PandaPushAndRotate-v0", "PandaPickAndPlaceRotate-v0"])
def test_next_relabels_of_orientation_goals_succeed_at_a_1e_4_rad_threshold(env_id: str) -> None:
    # On real rollouts of a task whose goal has an orientation (float32 quaternions), at thresholds no pose
    # reaches by chance: the next relabels are exactly the transitions' own next achieved goals.
    from panda_precision_bench.scripted import scripted_policy

    env = DummyVecEnv([lambda: gym.make(env_id, distance_threshold=1e-6, rotation_threshold=1e-4)])
    buffer = NextFutureHerReplayBuffer(
        400, env.observation_space, env.action_space, env, n_sampled_goal=K, device="cpu"
    )
    policy = scripted_policy(env.envs[0])
    observation = env.reset()
    for _ in range(env.envs[0].spec.max_episode_steps + 20):  # one whole episode: the oracle turns the cube
        action = policy({key: value[0] for key, value in observation.items()})[None].astype(np.float32)
        next_observation, reward, done, infos = env.step(action)
        buffer.add(observation, next_observation, action, reward, done, infos)
        observation = next_observation
    np.random.seed(0)
    batch = buffer.sample(2048)
    goal, next_achieved = batch.observations["desired_goal"], batch.next_observations["achieved_goal"]
    is_next = (goal == next_achieved).all(dim=1).numpy()
    assert is_next.sum() > 200
    assert (batch.rewards[is_next, 0].numpy() == 0.0).all()
