"""Policy evaluation with the paper's success metrics, at the training threshold or at several thresholds."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import VecEnv

from baselines.agent.envs import make_goal_vec_env
from baselines.agent.metrics import final_step_success_rate, success_rate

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


@dataclass
class _Episode:
    """What an evaluation keeps of one episode: which one (env index, index among that env's episodes) and
    per step its success, distance and (for orientation goals) angle, and its return."""

    env_index: int
    index: int
    successes: list[bool] = field(default_factory=list)
    distances: list[float] = field(default_factory=list)
    angles: list[float] = field(default_factory=list)
    episode_return: float = 0.0


class _EpisodeRecorder:
    """``evaluate_policy`` callback recording every finished episode."""

    def __init__(self, n_envs: int) -> None:
        self.current = [_Episode(i, 0) for i in range(n_envs)]
        self.episodes: list[_Episode] = []

    def __call__(self, local_vars: dict[str, Any], _globals: dict[str, Any]) -> None:
        i, info = local_vars["i"], local_vars["info"]
        episode = self.current[i]
        episode.successes.append(bool(info.get("is_success", False)))
        episode.distances.append(float(info["distance"]))
        if "angle" in info:
            episode.angles.append(float(info["angle"]))
        episode.episode_return += float(local_vars["reward"])
        if local_vars["done"]:
            self.episodes.append(episode)
            self.current[i] = _Episode(i, episode.index + 1)


def make_eval_env(
    env_id: str, n_episodes: int, distance_threshold: float, rotation_threshold: float | None
) -> VecEnv:
    """An evaluation VecEnv running up to :data:`MAX_EVAL_ENVS` of the ``n_episodes`` episodes at once."""
    return make_goal_vec_env(env_id, min(n_episodes, MAX_EVAL_ENVS), distance_threshold, rotation_threshold)


def _play(model: BaseAlgorithm, env: VecEnv, n_episodes: int, seed: int) -> list[_Episode]:
    """``n_episodes`` deterministic-policy episodes on ``env`` seeded with ``seed``, ordered by env and index
    (SB3 plays a fixed number of episodes per env; only which env finishes first depends on timing)."""
    env.seed(seed)
    recorder = _EpisodeRecorder(env.num_envs)
    evaluate_policy(
        model,
        env,
        n_eval_episodes=n_episodes,
        deterministic=True,
        return_episode_rewards=True,
        callback=recorder,
        warn=False,
    )
    return sorted(recorder.episodes, key=lambda episode: (episode.env_index, episode.index))


def _result(episodes: Sequence[_Episode], successes: Sequence[Sequence[bool]], returns, seed: int) -> EvalResult:
    outcomes = tuple(
        EpisodeOutcome(seed + episode.env_index, episode.index, any(steps), bool(steps[-1]), float(episode_return))
        for episode, steps, episode_return in zip(episodes, successes, returns, strict=True)
    )
    return EvalResult(
        success_rate=success_rate(successes),
        final_success_rate=final_step_success_rate(successes),
        mean_return=float(np.mean(returns)),
        episodes=len(outcomes),
        eval_seed=seed,
        outcomes=outcomes,
    )


def evaluate(model: BaseAlgorithm, env: VecEnv, n_episodes: int, seed: int) -> EvalResult:
    """Run ``n_episodes`` deterministic-policy episodes on ``env`` after seeding it with ``seed``.

    Seeding before every evaluation makes all evaluations of a run use the same episodes (initial states and
    goals), so successive points of a learning curve differ only by the policy.
    """
    episodes = _play(model, env, n_episodes, seed)
    return _result(episodes, [e.successes for e in episodes], [e.episode_return for e in episodes], seed)


def precision_curve(
    model: BaseAlgorithm,
    env_id: str,
    thresholds: Sequence[float],
    rotation_threshold: float | None,
    n_episodes: int,
    seed: int,
) -> list[tuple[float, EvalResult]]:
    """Evaluate ``model`` at each distance threshold on the very same episodes, returning ``(threshold,
    result)`` pairs in the given order.

    The policy does not see the threshold, so the episodes are played once, in an env at the loosest
    threshold (its reset redraws goals already achieved at it, so no episode starts solved at any of the
    thresholds), and each threshold's success is computed from the recorded per-step distances and angles:
    a looser threshold never does worse. Returns are those of the sparse reward at each threshold.
    """
    env = make_eval_env(env_id, n_episodes, max(thresholds), rotation_threshold)
    try:
        episodes = _play(model, env, n_episodes, seed)
    finally:
        env.close()
    results = []
    for threshold in thresholds:
        successes = [
            [
                distance <= threshold and (not episode.angles or episode.angles[step] <= rotation_threshold)
                for step, distance in enumerate(episode.distances)
            ]
            for episode in episodes
        ]
        returns = [float(sum(steps)) - len(steps) for steps in successes]  # sparse: 0 on success, -1 otherwise
        results.append((threshold, _result(episodes, successes, returns, seed)))
    return results
