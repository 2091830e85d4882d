"""Shared test configuration: headless rendering and the parametrisation over the task registry."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import panda_precision_bench  # noqa: E402, F401  (registers the environments)
from panda_precision_bench.registry import TASKS  # noqa: E402

ENV_IDS = list(TASKS)


@pytest.fixture(params=ENV_IDS)
def env_id(request) -> str:
    return request.param


def rollout(env: gym.Env, actions: np.ndarray, seed: int) -> list[dict[str, np.ndarray]]:
    """Observations of an episode prefix driven by ``actions`` from ``reset(seed=seed)``."""
    observation, _ = env.reset(seed=seed)
    observations = [observation]
    for action in actions:
        observation, *_ = env.step(action)
        observations.append(observation)
    return observations
