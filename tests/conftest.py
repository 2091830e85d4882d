"""Shared test configuration: headless rendering, the parametrisation over the task registry and the helpers
several test modules use."""

import contextlib
import importlib.util
import os
from collections.abc import Iterator
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import panda_precision_bench  # noqa: E402, F401  (registers the environments)
from panda_precision_bench.registry import TASKS  # noqa: E402

ENV_IDS = list(TASKS)

#: Skips a test of the sbx backend where Stable Baselines Jax is not installed.
needs_sbx = pytest.mark.skipif(importlib.util.find_spec("sbx") is None, reason="sbx-rl is not installed")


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


@contextlib.contextmanager
def robot_description(path: Path) -> Iterator[None]:
    """Envs made inside build the robot from the ``panda_description`` folder at ``path``."""
    from panda_precision_bench.assets import DESCRIPTION_VARIABLE
    from panda_precision_bench.robot import _urdf_cached, build_ik_model

    def forget() -> None:  # the robot's model files are read once per process
        _urdf_cached.cache_clear()
        build_ik_model.cache_clear()

    before = os.environ.get(DESCRIPTION_VARIABLE)
    os.environ[DESCRIPTION_VARIABLE] = str(path)
    forget()
    try:
        yield
    finally:
        if before is None:
            del os.environ[DESCRIPTION_VARIABLE]
        else:
            os.environ[DESCRIPTION_VARIABLE] = before
        forget()
