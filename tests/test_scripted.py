"""The scripted oracles: one for every registered task, reset per episode, and the foundation tasks' solve
them at tight precision."""

import dataclasses
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

from panda_precision_bench.registry import get_spec
from panda_precision_bench.scripted import oracle_class, run_episode, scripted_policy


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


def test_the_registry_names_the_oracles_and_imports_none_of_them():
    # the oracles read the env, which reads the registry: the registry names each oracle and its module is
    # imported when the oracle is first asked for
    script = (
        "import sys, gymnasium, panda_precision_bench\n"
        "gymnasium.make('PandaPush-v0').reset(seed=0)\n"
        "print(*sorted(m for m in sys.modules if m.startswith('panda_precision_bench.scripted')))\n"
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == ""
    spec = get_spec("PandaPush-v0")
    for oracle, error in (
        (None, ValueError),
        ("panda_precision_bench.scripted.push:NoSuchOracle", TypeError),
        ("panda_precision_bench.scripted.push:closed_pads_action", TypeError),  # a function, no Oracle
    ):
        with pytest.raises(error, match="PandaPush-v0"):
            oracle_class(dataclasses.replace(spec, oracle=oracle))


def test_every_registered_task_has_an_oracle_whose_actions_fit(env_id):
    spec = get_spec(env_id)
    env = gym.make(env_id)
    policy = scripted_policy(env)
    assert type(policy) is oracle_class(spec)
    observation, _ = env.reset(seed=0)
    policy.reset()
    for _ in range(5):
        action = policy(observation)
        assert env.action_space.contains(np.asarray(action, dtype=np.float32))
        observation, *_ = env.step(action)


def test_reset_starts_an_oracle_afresh(env_id):
    # An oracle that ran part of an episode, once reset, acts as a new one does: its memory (a planned
    # strike, a tip, a stroke) is the episode's alone.
    used, fresh = gym.make(env_id), gym.make(env_id)
    used_policy, fresh_policy = scripted_policy(used), scripted_policy(fresh)
    observation, _ = used.reset(seed=0)
    used_policy.reset()
    for _ in range(30):
        observation, *_ = used.step(used_policy(observation))
    observations = [used.reset(seed=1)[0], fresh.reset(seed=1)[0]]
    used_policy.reset()
    fresh_policy.reset()
    for _ in range(30):
        actions = [used_policy(observations[0]), fresh_policy(observations[1])]
        np.testing.assert_array_equal(actions[0], actions[1])
        observations = [used.step(actions[0])[0], fresh.step(actions[1])[0]]


def test_run_episode_resets_the_policy_before_its_first_action():
    env = gym.make("PandaReach-v0")
    calls = []

    class Recorder:
        def reset(self):
            calls.append("reset")

        def __call__(self, observation):
            calls.append("act")
            return np.zeros(3)

    outcome = run_episode(env, Recorder(), seed=0)
    assert calls == ["reset"] + ["act"] * outcome["steps"]
    # A plain function (no reset) is a policy too.
    assert run_episode(env, lambda observation: np.zeros(3), seed=0)["steps"] == 50
