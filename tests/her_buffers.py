"""A synthetic goal env whose achieved goals encode where they come from, and HER buffers filled from it: the
shared ground of the strategy tests (``test_her_strategies.py``, ``test_her_variants.py``).

The achieved goal of state ``s_t`` is ``(env index, episode index, t)``; transition ``t`` of an episode
therefore has next achieved goal ``(env, episode, t + 1)`` and episode length ``T`` (also observed). The
buffers are filled through SB3's own rollout collection (an off-policy algorithm that never trains), with
several envs, episodes of different lengths and a ring buffer that wraps around many times.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3 import SAC
from stable_baselines3.common.vec_env import DummyVecEnv
from stable_baselines3.her import HerReplayBuffer

N_ENVS = 3
K = 4
BUFFER_SIZE = 3 * 40  # 40 transitions per env: a few episodes, overwritten many times by 1500 steps per env
STEPS_PER_ENV = 1500


class TaggedGoalEnv(gym.Env):
    """Goal env: ``achieved_goal = (env_index, episode_index, step)``, random episode lengths in [2, 9],
    time-limit truncation only, reward ``-(distance > threshold)``."""

    def __init__(self, env_index: int, threshold: float = 0.5) -> None:
        self.env_index = env_index
        self.threshold = threshold
        goal_space = gym.spaces.Box(-1.0, 1e6, shape=(3,), dtype=np.float32)
        self.observation_space = gym.spaces.Dict(
            {
                "observation": gym.spaces.Box(0.0, 100.0, shape=(1,), dtype=np.float32),
                "achieved_goal": goal_space,
                "desired_goal": goal_space,
            }
        )
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.episode = -1

    def _obs(self) -> dict[str, np.ndarray]:
        return {
            "observation": np.array([self.length], dtype=np.float32),
            "achieved_goal": np.array([self.env_index, self.episode, self.step_count], dtype=np.float32),
            "desired_goal": np.full(3, -1.0, dtype=np.float32),
        }

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.episode += 1
        self.step_count = 0
        self.length = int(self.np_random.integers(2, 10))
        return self._obs(), {}

    def step(self, action: np.ndarray):
        self.step_count += 1
        obs = self._obs()
        reward = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], None))
        return obs, reward, False, self.step_count >= self.length, {"is_success": reward == 0.0}

    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> np.ndarray:
        distance = np.linalg.norm(np.asarray(achieved_goal) - np.asarray(desired_goal), axis=-1)
        return -(distance > self.threshold).astype(np.float32)


def filled_buffer(buffer_class: type[HerReplayBuffer], seed: int = 0, **buffer_kwargs: Any) -> HerReplayBuffer:
    """A buffer of ``buffer_class`` filled by SB3's rollout collection with random actions."""
    env = DummyVecEnv([lambda i=i: TaggedGoalEnv(i) for i in range(N_ENVS)])
    model = SAC(
        "MultiInputPolicy",
        env,
        buffer_size=BUFFER_SIZE,
        learning_starts=10**9,
        replay_buffer_class=buffer_class,
        replay_buffer_kwargs={"n_sampled_goal": K, **buffer_kwargs},
        policy_kwargs={"net_arch": [4]},
        seed=seed,
        device="cpu",
    )
    model.learn(total_timesteps=STEPS_PER_ENV * N_ENVS)
    assert model.replay_buffer.full  # wrapped around
    return model.replay_buffer


def relabelled(buffer: HerReplayBuffer, batch_size: int, rounds: int, threshold: float = 0.5):
    """Transition positions ``t``, episode lengths ``T``, relabelled goals and rewards of the virtual part of
    ``rounds`` minibatches (SB3 puts the real samples first)."""
    buffer.env.set_attr("threshold", threshold)
    n_virtual = int(buffer.her_ratio * batch_size)
    parts: dict[str, list[np.ndarray]] = {"ag": [], "next_ag": [], "goal": [], "T": [], "reward": []}
    for _ in range(rounds):
        batch = buffer.sample(batch_size)
        obs, next_obs = batch.observations, batch.next_observations
        virtual = slice(batch_size - n_virtual, batch_size)
        parts["ag"].append(obs["achieved_goal"][virtual].numpy())
        parts["next_ag"].append(next_obs["achieved_goal"][virtual].numpy())
        parts["goal"].append(obs["desired_goal"][virtual].numpy())
        parts["T"].append(obs["observation"][virtual, 0].numpy())
        parts["reward"].append(batch.rewards[virtual, 0].numpy())
        assert th.equal(obs["desired_goal"], next_obs["desired_goal"])
        assert (obs["desired_goal"][: batch_size - n_virtual] == -1).all()  # real samples keep their goal
    return {key: np.concatenate(value) for key, value in parts.items()}
