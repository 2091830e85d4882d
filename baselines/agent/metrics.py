"""The evaluation metrics of the Next-Future paper, defined once for training, plots and the leaderboard.

Success rate (paper)
    The fraction of evaluation episodes in which the goal is achieved at least once (``info["is_success"]``
    true at some step). :func:`success_rate`.
Final-step success rate
    The fraction of evaluation episodes whose last step is a success (what SB3's ``EvalCallback`` reports).
    :func:`final_step_success_rate`.
Maximum success rate
    Per run, the maximum of the success rate over the evaluations made during training; reported as mean and
    standard deviation (population, ``ddof=0``) over seeds. :func:`max_success_rate`.
Sample efficiency
    The number of environment steps after which a run's success rate first reaches a stated level (``None``
    if it never does). :func:`steps_to_success`; for several seeds it is reported both per seed and for the
    seed-mean learning curve (:func:`mean_std_curve`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = [
    "LearningCurve",
    "final_step_success_rate",
    "max_success_rate",
    "mean_std_curve",
    "steps_to_success",
    "success_rate",
]


def success_rate(episodes: Sequence[Sequence[bool]]) -> float:
    """Fraction of episodes (each a sequence of per-step success flags) that succeed at least once."""
    _check_episodes(episodes)
    return float(np.mean([any(steps) for steps in episodes]))


def final_step_success_rate(episodes: Sequence[Sequence[bool]]) -> float:
    """Fraction of episodes (each a sequence of per-step success flags) whose last step is a success."""
    _check_episodes(episodes)
    return float(np.mean([bool(steps[-1]) for steps in episodes]))


def _check_episodes(episodes: Sequence[Sequence[bool]]) -> None:
    if len(episodes) == 0 or any(len(steps) == 0 for steps in episodes):
        raise ValueError("success rates need at least one episode, and every episode at least one step")


@dataclass(frozen=True)
class LearningCurve:
    """Success rate of one run at the env-step counts where it was evaluated (increasing)."""

    timesteps: np.ndarray
    success: np.ndarray

    def __post_init__(self) -> None:
        if self.timesteps.shape != self.success.shape or self.timesteps.ndim != 1 or len(self.timesteps) == 0:
            raise ValueError("a learning curve needs equally long, non-empty 1-D timesteps and success arrays")
        if np.any(np.diff(self.timesteps) <= 0):
            raise ValueError("learning-curve timesteps must be strictly increasing")


def max_success_rate(curves: Sequence[LearningCurve]) -> tuple[float, float]:
    """Mean and population standard deviation over runs of each run's maximum success rate."""
    if not curves:
        raise ValueError("max_success_rate needs at least one learning curve")
    maxima = np.array([curve.success.max() for curve in curves], dtype=float)
    return float(maxima.mean()), float(maxima.std())


def steps_to_success(curve: LearningCurve, level: float) -> int | None:
    """First evaluated env-step count at which the success rate is at least ``level``; ``None`` if never."""
    reached = np.flatnonzero(curve.success >= level)
    return int(curve.timesteps[reached[0]]) if len(reached) else None


def mean_std_curve(curves: Sequence[LearningCurve]) -> tuple[LearningCurve, np.ndarray]:
    """Seed-mean learning curve and the per-point population standard deviation, on the timesteps that every
    curve was evaluated at (``ValueError`` if there are none)."""
    if not curves:
        raise ValueError("mean_std_curve needs at least one learning curve")
    common = curves[0].timesteps
    for curve in curves[1:]:
        common = np.intersect1d(common, curve.timesteps)
    if len(common) == 0:
        raise ValueError("the learning curves share no evaluation timesteps")
    stacked = np.stack([curve.success[np.searchsorted(curve.timesteps, common)] for curve in curves])
    return LearningCurve(common, stacked.mean(axis=0)), stacked.std(axis=0)
