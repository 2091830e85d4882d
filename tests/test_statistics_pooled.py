"""Pools of tasks with different seed counts: task-weighted IQM, probability of improvement and profiles."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import scipy.stats

from baselines.experiments import statistics


def test_with_equal_counts_the_task_weighted_iqm_is_rliables() -> None:
    generator = np.random.default_rng(0)
    tasks = [generator.random(4) for _ in range(3)]  # 12 runs: the quartiles fall between runs
    pooled = scipy.stats.trim_mean(np.concatenate(tasks), 0.25)
    assert statistics.task_weighted_iqm(tasks) == pytest.approx(pooled, abs=1e-12)


def test_a_task_with_more_seeds_weighs_no_more() -> None:
    tasks = [np.zeros(3), np.ones(9)]
    assert statistics.task_weighted_iqm(tasks) == pytest.approx(0.5)  # pooling the 12 runs would give 1.0


def test_the_pooled_improvement_is_the_task_mean_of_pairwise_wins() -> None:
    generator = np.random.default_rng(1)
    x = [generator.integers(0, 4, 3) / 4, generator.integers(0, 4, 6) / 4]
    y = [generator.integers(0, 4, 6) / 4, generator.integers(0, 4, 5) / 4]
    brute = np.mean(
        [
            np.mean([1.0 if a > b else 0.5 if a == b else 0.0 for a, b in itertools.product(xa, ya)])
            for xa, ya in zip(x, y, strict=True)
        ]
    )
    point, low, high = statistics.pooled_improvement(x, y)
    assert point == pytest.approx(brute)
    assert low <= point <= high
    assert statistics.pooled_improvement(x, y) == (point, low, high)  # a fixed seed: the same on every call


def test_intervals_contain_the_point_and_narrow_with_more_runs() -> None:
    generator = np.random.default_rng(2)
    few = {"s": [generator.random(3), generator.random(5)]}
    many = {"s": [generator.random(30), generator.random(50)]}
    ((point, low, high),) = statistics.pooled_iqm(few).values()
    assert low <= point <= high
    ((_, low_many, high_many),) = statistics.pooled_iqm(many).values()
    assert high_many - low_many < high - low


def test_profiles_weigh_tasks_equally() -> None:
    taus = np.array([-0.1, 0.5, 1.0])
    profiles, bands = statistics.pooled_profiles({"s": [np.zeros(2), np.ones(6)]}, taus)
    assert profiles["s"].tolist() == [1.0, 0.5, 0.0]
    assert bands["s"].shape == (2, 3)
