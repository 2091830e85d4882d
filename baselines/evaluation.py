"""Policy evaluation with the paper's success metrics, at the training threshold or at several thresholds."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import VecEnv

from baselines.envs import make_goal_vec_env, set_thresholds
from baselines.metrics import final_step_success_rate, success_rate

__all__ = ["EVAL_SEED_OFFSET", "EvalResult", "evaluate", "make_eval_env", "precision_curve"]

#: Evaluation envs are seeded with ``run seed + EVAL_SEED_OFFSET``, away from the training envs' seeds.
EVAL_SEED_OFFSET = 1_000_000
#: Most evaluation episodes run side by side (batched policy forward passes).
MAX_EVAL_ENVS = 10


@dataclass(frozen=True)
class EvalResult:
    """Success rate (goal achieved at least once), final-step success rate and mean return over episodes."""

    success_rate: float
    final_success_rate: float
    mean_return: float
    episodes: int

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


class _StepSuccesses:
    """``evaluate_policy`` callback collecting the per-step ``is_success`` flags of every finished episode."""

    def __init__(self, n_envs: int) -> None:
        self.current: list[list[bool]] = [[] for _ in range(n_envs)]
        self.episodes: list[list[bool]] = []

    def __call__(self, local_vars: dict[str, Any], _globals: dict[str, Any]) -> None:
        i = local_vars["i"]
        self.current[i].append(bool(local_vars["info"].get("is_success", False)))
        if local_vars["done"]:
            self.episodes.append(self.current[i])
            self.current[i] = []


def make_eval_env(
    env_id: str, n_episodes: int, distance_threshold: float, rotation_threshold: float | None
) -> VecEnv:
    """An evaluation VecEnv running up to :data:`MAX_EVAL_ENVS` of the ``n_episodes`` episodes at once."""
    return make_goal_vec_env(env_id, min(n_episodes, MAX_EVAL_ENVS), distance_threshold, rotation_threshold)


def evaluate(model: BaseAlgorithm, env: VecEnv, n_episodes: int, seed: int) -> EvalResult:
    """Run ``n_episodes`` deterministic-policy episodes on ``env`` after seeding it with ``seed``.

    Seeding before every evaluation makes all evaluations of a run use the same episodes (initial states and
    goals), so successive points of a learning curve, and the thresholds of a precision curve, differ only by
    the policy or the threshold.
    """
    env.seed(seed)
    steps = _StepSuccesses(env.num_envs)
    returns, _ = evaluate_policy(
        model,
        env,
        n_eval_episodes=n_episodes,
        deterministic=True,
        return_episode_rewards=True,
        callback=steps,
        warn=False,
    )
    return EvalResult(
        success_rate=success_rate(steps.episodes),
        final_success_rate=final_step_success_rate(steps.episodes),
        mean_return=float(np.mean(returns)),
        episodes=len(steps.episodes),
    )


def precision_curve(
    model: BaseAlgorithm,
    env_id: str,
    thresholds: Sequence[float],
    rotation_threshold: float | None,
    n_episodes: int,
    seed: int,
) -> list[tuple[float, EvalResult]]:
    """Evaluate ``model`` on the same seeded episodes at each distance threshold (set with the task's
    ``set_thresholds``), returning ``(threshold, result)`` pairs in the given order."""
    env = make_eval_env(env_id, n_episodes, thresholds[0], rotation_threshold)
    try:
        results = []
        for threshold in thresholds:
            set_thresholds(env, env_id, threshold, rotation_threshold)
            results.append((threshold, evaluate(model, env, n_episodes, seed)))
        return results
    finally:
        env.close()
