"""Vectorised panda_precision_bench environments at chosen success thresholds."""

from __future__ import annotations

from typing import Any

from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from baselines.errors import UserError
from panda_precision_bench.precision import validate_positive

__all__ = ["make_goal_vec_env", "task_spec", "threshold_kwargs"]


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


def make_goal_vec_env(
    env_id: str, n_envs: int, distance_threshold: float, rotation_threshold: float | None
) -> VecEnv:
    """``n_envs`` Monitor-wrapped copies of ``env_id`` in a DummyVecEnv, logging ``is_success`` per episode."""
    return make_vec_env(
        env_id,
        n_envs=n_envs,
        env_kwargs=threshold_kwargs(env_id, distance_threshold, rotation_threshold),
        vec_env_cls=DummyVecEnv,
        monitor_kwargs={"info_keywords": ("is_success",)},
    )
