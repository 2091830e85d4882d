"""The paper's metrics on hand-made episodes and learning curves."""

from __future__ import annotations

import numpy as np
import pytest

from baselines.agent.metrics import (
    LearningCurve,
    final_step_success_rate,
    max_success_rate,
    mean_std_curve,
    steps_to_success,
    success_rate,
)


def curve(timesteps: list[int], success: list[float]) -> LearningCurve:
    return LearningCurve(np.array(timesteps), np.array(success, dtype=float))


def test_success_rate_counts_episodes_that_succeed_at_least_once() -> None:
    episodes = [
        [False, True, False],  # reached, then left: a success for the paper, not at the final step
        [False, False, True],
        [False, False, False],
        [True, True, True],
    ]
    assert success_rate(episodes) == pytest.approx(3 / 4)
    assert final_step_success_rate(episodes) == pytest.approx(2 / 4)


def test_success_rates_reject_empty_input() -> None:
    with pytest.raises(ValueError, match="at least one episode"):
        success_rate([])
    with pytest.raises(ValueError, match="every episode at least one step"):
        final_step_success_rate([[True], []])
    with pytest.raises(ValueError, match="at least one learning curve"):
        max_success_rate([])
    with pytest.raises(ValueError, match="at least one learning curve"):
        mean_std_curve([])


def test_max_success_rate_is_mean_and_population_std_of_per_seed_maxima() -> None:
    curves = [curve([0, 1, 2], [0.0, 0.9, 0.5]), curve([0, 1, 2], [0.1, 0.3, 0.7])]
    mean, std = max_success_rate(curves)
    assert mean == pytest.approx(0.8)
    assert std == pytest.approx(0.1)
    assert max_success_rate([curve([0], [0.4])]) == (pytest.approx(0.4), 0.0)


def test_steps_to_success_is_the_first_evaluation_at_or_above_the_level() -> None:
    c = curve([0, 1000, 2000, 3000], [0.0, 0.5, 0.9, 0.8])
    assert steps_to_success(c, 0.9) == 2000
    assert steps_to_success(c, 0.5) == 1000
    assert steps_to_success(c, 0.0) == 0
    assert steps_to_success(c, 0.95) is None


def test_mean_std_curve_uses_the_common_timesteps() -> None:
    a = curve([0, 100, 200, 300], [0.0, 0.2, 0.4, 1.0])
    b = curve([0, 100, 200], [0.2, 0.4, 0.8])
    mean, std = mean_std_curve([a, b])
    np.testing.assert_array_equal(mean.timesteps, [0, 100, 200])
    np.testing.assert_allclose(mean.success, [0.1, 0.3, 0.6])
    np.testing.assert_allclose(std, [0.1, 0.1, 0.2])
    assert steps_to_success(mean, 0.6) == 200
    with pytest.raises(ValueError, match="share no evaluation timesteps"):
        mean_std_curve([curve([0], [0.0]), curve([1], [0.0])])


def test_learning_curve_validates_its_arrays() -> None:
    with pytest.raises(ValueError, match="strictly increasing"):
        curve([0, 0], [0.1, 0.2])
    with pytest.raises(ValueError, match="equally long"):
        LearningCurve(np.array([0, 1]), np.array([0.1]))
    with pytest.raises(ValueError, match="equally long, non-empty"):
        curve([], [])
