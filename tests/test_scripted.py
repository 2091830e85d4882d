"""The scripted oracles of the foundation tasks solve them at tight precision."""

import gymnasium as gym
import numpy as np
import pytest

from panda_precision_bench.scripted import run_episode, scripted_policy


def _success_rate(env_id: str, seeds: range, **kwargs) -> float:
    env = gym.make(env_id, **kwargs)
    policy = scripted_policy(env)
    return float(np.mean([run_episode(env, policy, seed=seed)["success_any"] for seed in seeds]))


def test_reach_oracle_hits_5mm_goals():
    assert _success_rate("PandaReach-v0", range(5), distance_threshold=0.005) == 1.0


def test_push_oracle_at_2cm():
    # 95 of 100 seeded episodes succeed at 2 cm (README); ten seeds keep the test fast.
    assert _success_rate("PandaPush-v0", range(10), distance_threshold=0.02) >= 0.8


def test_oracle_for_unknown_task_is_a_clear_error():
    from panda_precision_bench.tasks import ReachTask

    class Unscripted(ReachTask):
        pass

    env = gym.make("PandaReach-v0").unwrapped
    env.task = Unscripted()
    with pytest.raises(ValueError, match="no scripted policy for Unscripted"):
        scripted_policy(env)
