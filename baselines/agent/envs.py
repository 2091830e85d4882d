"""Vectorised panda_precision_bench environments at chosen success thresholds."""

from __future__ import annotations

import copy
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from baselines.errors import UserError
from panda_precision_bench.precision import validate_positive

__all__ = [
    "ReplayableResets",
    "make_goal_vec_env",
    "replay_resets",
    "reset_records",
    "task_spec",
    "threshold_kwargs",
]


def task_spec(env_id: str) -> Any:
    """The ``panda_precision_bench.registry`` TaskSpec of ``env_id`` (importing the package registers the
    gymnasium ids); :class:`UserError` listing the known ids for an unknown one."""
    from panda_precision_bench import registry

    try:
        return registry.get_spec(env_id)
    except ValueError as error:
        raise UserError(str(error)) from None


def threshold_kwargs(env_id: str, distance_threshold: float, rotation_threshold: float | None) -> dict[str, float]:
    """Threshold keyword arguments for ``env_id``; :class:`UserError` for a rotation threshold on a task without
    orientation goal or a non-positive threshold."""
    spec = task_spec(env_id)
    kwargs = {"distance_threshold": _threshold("distance_threshold", distance_threshold)}
    if rotation_threshold is not None:
        if spec.rotation_threshold is None:
            raise UserError(f"{env_id} has no orientation goal, so it takes no rotation threshold")
        kwargs["rotation_threshold"] = _threshold("rotation_threshold", rotation_threshold)
    return kwargs


def _threshold(name: str, value: object) -> float:
    """:func:`panda_precision_bench.precision.validate_positive`, failing with a :class:`UserError`."""
    try:
        return validate_positive(name, value)
    except ValueError as error:
        raise UserError(str(error)) from None


class ReplayableResets(gym.Wrapper):
    """Records what each reset drew from: its seed, or the state of the env's generator before it. A checkpoint
    taken where every episode has just begun stores the records; replaying them on resume gives the episodes an
    uninterrupted run plays, so a resumed run is the same run to the bit. Recording draws nothing."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.record: dict[str, Any] = {}
        self.steps_since_reset = 0
        self._replay: dict[str, Any] | None = None

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[Any, dict]:
        if self._replay is not None:  # the reset an uninterrupted run made here, instead of the one asked for
            self.record, self._replay = self._replay, None
            seed = self.record.get("seed")
            if seed is None:
                self.env.unwrapped.np_random = np.random.Generator(np.random.PCG64())
                self.env.unwrapped.np_random.bit_generator.state = self.record["generator"]
        elif seed is not None:
            self.record = {"seed": seed}
        else:
            self.record = {"generator": copy.deepcopy(self.env.unwrapped.np_random.bit_generator.state)}
        self.steps_since_reset = 0
        return self.env.reset(seed=seed, options=options)

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict]:
        self.steps_since_reset += 1
        return self.env.step(action)

    def replay(self, record: dict[str, Any]) -> None:
        """Make the next reset the one ``record`` describes."""
        self._replay = record


def reset_records(vec_env: VecEnv) -> list[dict[str, Any]] | None:
    """Per env of ``vec_env``, what its episode in progress was reset from; ``None`` where an episode is under
    way (a checkpoint there cannot be replayed: the resumed run plays fresh episodes)."""
    envs = [env for env in getattr(vec_env, "envs", []) if isinstance(env, ReplayableResets)]
    if not envs or len(envs) != vec_env.num_envs or any(env.steps_since_reset for env in envs):
        return None
    return [copy.deepcopy(env.record) for env in envs]


def replay_resets(vec_env: VecEnv, records: list[dict[str, Any]]) -> None:
    """Make ``vec_env``'s next reset replay ``records`` (:func:`reset_records`)."""
    for env, record in zip(vec_env.envs, records, strict=True):
        env.replay(record)


def make_goal_vec_env(
    env_id: str, n_envs: int, distance_threshold: float, rotation_threshold: float | None
) -> VecEnv:
    """``n_envs`` Monitor-wrapped copies of ``env_id`` in a DummyVecEnv, logging ``is_success`` per episode, each
    recording its resets (:class:`ReplayableResets`)."""
    return make_vec_env(
        env_id,
        n_envs=n_envs,
        env_kwargs=threshold_kwargs(env_id, distance_threshold, rotation_threshold),
        vec_env_cls=DummyVecEnv,
        monitor_kwargs={"info_keywords": ("is_success",)},
        wrapper_class=ReplayableResets,
    )
