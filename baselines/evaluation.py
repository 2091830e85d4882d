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

__all__ = [
    "EVAL_SEED_OFFSET",
    "HELD_OUT_SEED_OFFSET",
    "EpisodeOutcome",
    "EvalResult",
    "evaluate",
    "make_eval_env",
    "precision_curve",
]

#: Evaluation envs during training are seeded with ``run seed + EVAL_SEED_OFFSET``, away from the training
#: envs' seeds.
EVAL_SEED_OFFSET = 1_000_000
#: ``ppb eval`` seeds its episodes with ``run seed + HELD_OUT_SEED_OFFSET`` by default: episodes that neither
#: training nor its evaluations (on which a best checkpoint could have been picked) have seen.
HELD_OUT_SEED_OFFSET = 2_000_000
#: Most evaluation episodes run side by side (batched policy forward passes).
MAX_EVAL_ENVS = 10


@dataclass(frozen=True)
class EpisodeOutcome:
    """One evaluation episode: which one it was (the seed its env was reset with first, and its index among
    that env's episodes: together they fix its start state and goal) and how it went."""

    env_seed: int
    index: int
    success: bool  # goal achieved at some step
    final_success: bool  # goal achieved at the last step
    episode_return: float

    def as_list(self) -> list[Any]:
        return [self.env_seed, self.index, self.success, self.final_success, round(self.episode_return, 6)]


@dataclass(frozen=True)
class EvalResult:
    """Success rate (goal achieved at least once), final-step success rate and mean return over episodes, the
    seed the eval env was seeded with, and every episode's outcome (ordered by env seed and index)."""

    success_rate: float
    final_success_rate: float
    mean_return: float
    episodes: int
    eval_seed: int
    outcomes: tuple[EpisodeOutcome, ...]

    def as_dict(self) -> dict[str, Any]:
        """The metrics row of this evaluation, outcomes as ``[env_seed, index, success, final_success, return]``
        lists."""
        values = {key: value for key, value in asdict(self).items() if key != "outcomes"}
        return {**values, "outcomes": [outcome.as_list() for outcome in self.outcomes]}


class _StepSuccesses:
    """``evaluate_policy`` callback collecting the per-step ``is_success`` flags and the return of every
    finished episode, by env and episode index."""

    def __init__(self, n_envs: int) -> None:
        self.current: list[list[bool]] = [[] for _ in range(n_envs)]
        self.returns = np.zeros(n_envs)
        self.finished = [0] * n_envs
        self.episodes: list[tuple[int, int, list[bool], float]] = []  # env, index, per-step successes, return

    def __call__(self, local_vars: dict[str, Any], _globals: dict[str, Any]) -> None:
        i = local_vars["i"]
        self.current[i].append(bool(local_vars["info"].get("is_success", False)))
        self.returns[i] += float(local_vars["reward"])
        if local_vars["done"]:
            self.episodes.append((i, self.finished[i], self.current[i], float(self.returns[i])))
            self.finished[i] += 1
            self.current[i], self.returns[i] = [], 0.0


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
    evaluate_policy(
        model,
        env,
        n_eval_episodes=n_episodes,
        deterministic=True,
        return_episode_rewards=True,
        callback=steps,
        warn=False,
    )
    # SB3 plays a fixed number of episodes per env; only which env finishes first depends on timing.
    episodes = sorted(steps.episodes, key=lambda episode: episode[:2])
    flags = [episode[2] for episode in episodes]
    outcomes = tuple(
        EpisodeOutcome(seed + env_index, index, any(successes), bool(successes[-1]), episode_return)
        for env_index, index, successes, episode_return in episodes
    )
    return EvalResult(
        success_rate=success_rate(flags),
        final_success_rate=final_step_success_rate(flags),
        mean_return=float(np.mean([outcome.episode_return for outcome in outcomes])),
        episodes=len(outcomes),
        eval_seed=seed,
        outcomes=outcomes,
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
