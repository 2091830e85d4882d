"""Statistics people trust, through rliable (Agarwal et al., 2021, "Deep RL at the edge of the statistical
precipice"): interquartile means with stratified-bootstrap confidence intervals, the probability of
improvement, and performance profiles.

Scores are per-run numbers in [0, 1] (a run's max success, or its mean success over evaluations): one entry's
or one comparison's as rliable's ``(runs, tasks)`` matrices, a pool of comparisons with different seed counts
as one array per task (the ``pooled_*`` functions). Every interval is a 95% stratified-bootstrap interval over
runs with :data:`BOOTSTRAP_REPS` resamples from a fixed seed, so the leaderboard's numbers are the same on every
machine with the same packages (rliable draws from NumPy's global generator too, which is seeded here).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

__all__ = [
    "BOOTSTRAP_REPS",
    "iqm_interval",
    "plot_performance_profiles",
    "pooled_improvement",
    "pooled_iqm",
    "pooled_profiles",
    "probability_of_improvement",
]

#: Bootstrap resamples per interval: rliable's examples use 2000 for probabilities of improvement; with
#: the 3-10 runs per task here, more resamples change the interval ends by less than 0.01.
BOOTSTRAP_REPS = 2000
_SEED = 0
_CONFIDENCE = 0.95


def _interval(scores: Mapping[str, object], function) -> tuple[dict[str, float], dict[str, tuple[float, float]]]:
    from rliable import library

    np.random.seed(_SEED)
    with warnings.catch_warnings():  # arch warns that RandomState is deprecated; it is what rliable passes
        warnings.simplefilter("ignore", FutureWarning)
        points, intervals = library.get_interval_estimates(
            dict(scores),
            function,
            reps=BOOTSTRAP_REPS,
            confidence_interval_size=_CONFIDENCE,
            random_state=np.random.RandomState(_SEED),
        )
    return (
        {name: float(np.ravel(value)[0]) for name, value in points.items()},
        {name: (float(value[0][0]), float(value[1][0])) for name, value in intervals.items()},
    )


def _iqm(scores: np.ndarray) -> np.ndarray:
    """rliable's ``aggregate_iqm`` (``scipy.stats.trim_mean(scores, 0.25, axis=None)``) in the same operations,
    to the bit, without scipy's per-call argument handling: the bootstrap calls it 2000 times per interval, and
    that handling made ``verify`` take about a minute."""
    values = np.ravel(scores)
    low = int(0.25 * values.size)
    high = values.size - low
    return np.array([np.mean(np.partition(values, (low, high - 1))[low:high].astype(float))])


def _improvement(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """rliable's ``probability_of_improvement`` to the bit: per task the Mann-Whitney U of ``x`` over ``y`` (the
    pairs it wins, ties counting half; an exact half-integer either way) over the pair count, 0.5 where the two
    columns are equal, averaged over tasks. Computed directly for the same reason as :func:`_iqm`."""
    probabilities = []
    for a, b in zip(x.T, y.T, strict=True):
        if np.array_equal(a, b):
            probabilities.append(0.5)
        else:
            wins = np.sum(a[:, None] > b[None, :]) + 0.5 * np.sum(a[:, None] == b[None, :])
            probabilities.append(wins / (len(a) * len(b)))
    return np.array([np.mean(probabilities)])


def iqm_interval(scores: np.ndarray) -> tuple[float, float, float]:
    """Interquartile mean of the runs' ``scores`` (shape ``(runs,)``) and its 95% bootstrap interval."""
    points, intervals = _interval({"runs": np.asarray(scores, dtype=float).reshape(-1, 1)}, _iqm)
    return points["runs"], *intervals["runs"]


def probability_of_improvement(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """P(X > Y): the probability that a run of X (``(runs, tasks)``) scores higher than a run of Y on a task
    (ties count half), averaged over tasks, with its 95% stratified-bootstrap interval."""
    points, intervals = _interval({"pair": (np.asarray(x, float), np.asarray(y, float))}, _improvement)
    return points["pair"], *intervals["pair"]


# -- pools of tasks with different seed counts ---------------------------------------------------------------
# rliable's matrices need the same runs per task. A pool of comparisons with different seed counts is given
# here as, per strategy, one array of run scores per task, and every statistic weights the tasks equally: each
# run of a task with n runs weighs 1/n of that task. The intervals come from the same stratified bootstrap
# as rliable's (each task's runs resampled with replacement at its own count, percentile intervals).
Tasks = Sequence[np.ndarray]


def task_weighted_iqm(tasks: Tasks) -> float:
    """The interquartile mean of the runs of all ``tasks`` (arrays of run scores), each task weighing the
    same: the mean of the middle half of the task-weighted score distribution, the runs at its quartiles
    counting with the part of their weight inside it. With equal run counts and a run count divisible by 4
    this is rliable's IQM."""
    values = np.concatenate([np.asarray(task, dtype=float) for task in tasks])
    weights = np.concatenate([np.full(len(task), 1 / (len(task) * len(tasks))) for task in tasks])
    order = np.argsort(values, kind="stable")
    values, weights = values[order], weights[order]
    upper = np.cumsum(weights)
    inside = np.clip(np.minimum(upper, 0.75) - np.maximum(upper - weights, 0.25), 0.0, None)
    return float(np.sum(inside * values) / 0.5)


def _task_improvement(x: Tasks, y: Tasks) -> float:
    """P(a run of X scores higher than a run of Y on the same task), ties counting half, averaged over tasks."""
    pairs = zip(x, y, strict=True)
    return float(np.mean([_improvement(np.reshape(a, (-1, 1)), np.reshape(b, (-1, 1)))[0] for a, b in pairs]))


def _resample(tasks: Tasks, generator: np.random.Generator) -> list[np.ndarray]:
    return [np.asarray(task)[generator.integers(0, len(task), len(task))] for task in tasks]


def _percentiles(samples: Sequence[float]) -> tuple[float, float]:
    low, high = np.percentile(samples, [100 * (1 - _CONFIDENCE) / 2, 100 * (1 + _CONFIDENCE) / 2])
    return float(low), float(high)


def pooled_iqm(scores: Mapping[str, Tasks]) -> dict[str, tuple[float, float, float]]:
    """Per strategy, :func:`task_weighted_iqm` over its tasks' runs and its 95% stratified-bootstrap interval."""
    found = {}
    for name, tasks in scores.items():
        generator = np.random.default_rng(_SEED)
        samples = [task_weighted_iqm(_resample(tasks, generator)) for _ in range(BOOTSTRAP_REPS)]
        found[name] = (task_weighted_iqm(tasks), *_percentiles(samples))
    return found


def pooled_improvement(x: Tasks, y: Tasks) -> tuple[float, float, float]:
    """P(X > Y) over tasks whose run counts may differ (per task, X's and Y's may differ too), with its 95%
    stratified-bootstrap interval (both sides resampled within each task)."""
    generator = np.random.default_rng(_SEED)
    samples = [_task_improvement(_resample(x, generator), _resample(y, generator)) for _ in range(BOOTSTRAP_REPS)]
    return (_task_improvement(x, y), *_percentiles(samples))


def _profile(tasks: Tasks, taus: np.ndarray) -> np.ndarray:
    return np.mean([np.mean(np.asarray(task)[:, None] > taus[None, :], axis=0) for task in tasks], axis=0)


def pooled_profiles(
    scores: Mapping[str, Tasks], taus: np.ndarray
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Per strategy, the task-weighted fraction of runs scoring above each of ``taus`` and its 95% bootstrap
    band (shape ``(2, len(taus))``), in the form rliable's profile plot takes."""
    profiles, bands = {}, {}
    for name, tasks in scores.items():
        generator = np.random.default_rng(_SEED)
        samples = np.stack([_profile(_resample(tasks, generator), taus) for _ in range(BOOTSTRAP_REPS)])
        profiles[name] = _profile(tasks, taus)
        bands[name] = np.percentile(samples, [100 * (1 - _CONFIDENCE) / 2, 100 * (1 + _CONFIDENCE) / 2], axis=0)
    return profiles, bands


def plot_performance_profiles(
    scores: Mapping[str, Tasks], out: Path, xlabel: str, description: str | None = None
) -> None:
    """Performance profiles: per strategy, the task-weighted fraction of runs scoring above each threshold tau
    in [0, 1] (:func:`pooled_profiles`), with 95% bootstrap bands; ``description`` goes into the PNG's
    Description text chunk."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from rliable import plot_utils

    taus = np.linspace(0.0, 1.0, 41)
    profiles, bands = pooled_profiles(scores, taus)
    figure, axis = plt.subplots(figsize=(6, 4.2))
    plot_utils.plot_performance_profiles(
        profiles, taus, performance_profile_cis=bands, xlabel=xlabel, ax=axis, labelsize="medium"
    )
    axis.legend(axis.get_lines(), list(scores), loc="lower left", fontsize="small")  # one line per strategy
    figure.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out, dpi=120, metadata={"Description": description} if description else None)
    plt.close(figure)
