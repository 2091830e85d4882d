"""EBP and CHER on the strategy plug-in interface: energies, the prioritised draw, greedy selection, and the
provenance guarantees every strategy keeps."""

from __future__ import annotations

import itertools
import math
import pickle
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch as th
from scipy import stats
from stable_baselines3 import SAC
from stable_baselines3.common.vec_env import DummyVecEnv

from baselines.agent.curriculum import (
    CurriculumSelection,
    facility_location_objective,
    greedy_selection,
    nearest_neighbour_graph,
)
from baselines.agent.prioritisation import CLIP_ENERGY, CONTROL_PERIOD, GRAVITY, trajectory_energy
from baselines.agent.strategies import get_strategy
from panda_precision_bench.goals import GoalLayout, yaw_quaternion
from tests.her_buffers import BUFFER_SIZE, N_ENVS, STEPS_PER_ENV, K, TaggedGoalEnv, relabelled

VARIANTS = ["ebp_future", "ebp_next_future", "cher_future", "cher_next_future"]
POINT = GoalLayout(1, False)


# --- EBP: trajectory energy --------------------------------------------------------------------------------


def straight_line(step: np.ndarray, steps: int = 10) -> np.ndarray:
    """Achieved goals of ``steps + 1`` states moving by ``step`` (m) per control period from (0, 0, 0.02)."""
    return np.array([0.0, 0.0, 0.02]) + np.arange(steps + 1)[:, None] * np.asarray(step)


def test_a_lifted_or_thrown_object_outranks_a_still_one() -> None:
    still = trajectory_energy(straight_line([0.0, 0.0, 0.0]), POINT)
    lifted = trajectory_energy(straight_line([0.0, 0.0, 0.002]), POINT)
    pushed = trajectory_energy(straight_line([0.004, 0.0, 0.0]), POINT)
    assert still == 0.0
    assert lifted > pushed > still
    # lifting at 5 cm/s for 10 steps: potential m g dz per step plus the kinetic energy gained in step one
    assert lifted == pytest.approx(GRAVITY * 0.02 + 0.5 * (0.002 / CONTROL_PERIOD) ** 2)
    assert pushed == pytest.approx(0.5 * (0.004 / CONTROL_PERIOD) ** 2)  # kinetic energy gained once


def test_energy_increases_are_clipped_and_losses_are_not_counted() -> None:
    thrown = straight_line([0.0, 0.0, 0.5])  # 12.5 m/s, 4.9 J of potential per step
    assert trajectory_energy(thrown, POINT) == pytest.approx(10 * CLIP_ENERGY)
    falling = straight_line([0.0, 0.0, -0.001])  # an object lowered from rest: energy only lost
    falling[1] = falling[0]
    falling[2:] += 0.001
    assert trajectory_energy(falling, POINT) == 0.0


def test_rotation_adds_energy_for_oriented_goals_only() -> None:
    positions = straight_line([0.0, 0.0, 0.0])
    quaternions = np.array([yaw_quaternion(0.05 * t) for t in range(len(positions))])
    turning = np.hstack([positions, quaternions])
    energy = trajectory_energy(turning, GoalLayout(1, True))
    inertia = 1.0 * 0.04**2 / 6
    assert energy == pytest.approx(0.5 * inertia * (0.05 / CONTROL_PERIOD) ** 2)
    still = np.hstack([positions, np.tile(yaw_quaternion(0.3), (len(positions), 1))])
    assert trajectory_energy(still, GoalLayout(1, True)) == 0.0


def test_energy_of_short_or_misshapen_trajectories() -> None:
    assert trajectory_energy(np.zeros((1, 3)), POINT) == 0.0
    with pytest.raises(ValueError, match=r"shape \(T \+ 1, 3\)"):
        trajectory_energy(np.zeros((5, 7)), POINT)
    with pytest.raises(ValueError, match="clip_energy must be positive"):
        get_strategy("ebp_future").buffer_class(10, *_spaces(), clip_energy=0.0)


def _spaces():
    env = TaggedGoalEnv(0)
    return env.observation_space, env.action_space


# --- EBP: bookkeeping and draw in a ring buffer ------------------------------------------------------------


class RisingGoalEnv(TaggedGoalEnv):
    """:class:`TaggedGoalEnv` whose achieved goal is ``(env, episode, height)``: the height rises by
    ``episode % 3`` mm per step, so a third of the episodes have zero energy and the rest two levels."""

    def _obs(self) -> dict[str, np.ndarray]:
        obs = super()._obs()
        obs["achieved_goal"][2] = 0.001 * (self.episode % 3) * self.step_count
        return obs


def filled(strategy: str, env_class: type = RisingGoalEnv, **kwargs: Any):
    """A buffer of ``strategy`` filled by SB3's rollout collection (random actions, wrapping around)."""
    env = DummyVecEnv([lambda i=i: env_class(i) for i in range(N_ENVS)])
    spec = get_strategy(strategy)
    model = SAC(
        "MultiInputPolicy",
        env,
        buffer_size=BUFFER_SIZE,
        learning_starts=10**9,
        replay_buffer_class=spec.buffer_class,
        replay_buffer_kwargs={**spec.replay_buffer_kwargs(K), **kwargs},
        policy_kwargs={"net_arch": [4]},
        seed=0,
        device="cpu",
    )
    model.learn(total_timesteps=STEPS_PER_ENV * N_ENVS)
    assert model.replay_buffer.full
    return model.replay_buffer


def stored_episodes(buffer) -> dict[tuple[int, int], np.ndarray]:
    """Valid stored episodes by (env, episode): their buffer indices in order."""
    episodes = {}
    for env_index in range(buffer.n_envs):
        for index in np.flatnonzero(buffer.ep_length[:, env_index] > 0):
            if buffer.ep_start[index, env_index] == index:
                length = buffer.ep_length[index, env_index]
                indices = (index + np.arange(length)) % buffer.buffer_size
                episode = int(buffer.observations["achieved_goal"][index, env_index, 1])
                episodes[(env_index, episode)] = indices
    return episodes


def test_episode_energies_are_those_of_their_stored_trajectories_across_wrap_around() -> None:
    buffer = filled("ebp_future")
    episodes = stored_episodes(buffer)
    wrapped = [key for key, indices in episodes.items() if indices[-1] < indices[0]]
    assert wrapped and len(episodes) > 10
    for (env_index, _), indices in episodes.items():
        goals = np.concatenate(
            [
                buffer.observations["achieved_goal"][indices, env_index],
                buffer.next_observations["achieved_goal"][indices[-1:], env_index],
            ]
        )
        expected = trajectory_energy(goals, POINT)
        assert np.all(buffer.episode_energy[indices, env_index] == expected)
    assert sorted({round(float(e), 9) > 0 for e in buffer.episode_energy[buffer.ep_length > 0]}) == [False, True]


@pytest.mark.parametrize("rank", [False, True])
def test_draw_frequencies_follow_the_priorities(rank: bool) -> None:
    buffer = filled("ebp_future", rank=rank)
    episodes = stored_episodes(buffer)
    keys = list(episodes)
    energy = np.array([buffer.episode_energy[episodes[key][0], key[0]] for key in keys])
    if rank:
        priority = np.array([np.sum(energy < e) + 1.0 for e in energy])  # ties share the lowest rank
    else:
        priority = energy
    np.random.seed(5)
    counts = dict.fromkeys(keys, 0)
    draws = 0
    for _ in range(40):
        batch_indices, env_indices = buffer._sample_transitions(1000)
        episode = buffer.observations["achieved_goal"][batch_indices, env_indices, 1].astype(int)
        for key in zip(env_indices.tolist(), episode.tolist(), strict=True):
            counts[key] += 1
        draws += len(batch_indices)
    observed = np.array([counts[key] for key in keys])
    expected = draws * priority / priority.sum()
    if not rank:
        assert observed[priority == 0].sum() == 0  # zero energy: never drawn
    drawn = expected > 0
    chi2 = np.sum((observed[drawn] - expected[drawn]) ** 2 / expected[drawn])
    assert chi2 < stats.chi2.ppf(0.9999, drawn.sum() - 1)


def test_all_zero_energy_draws_uniformly() -> None:
    buffer = filled("ebp_future", env_class=FlatGoalEnv)
    assert not buffer.episode_energy.any()
    np.random.seed(6)
    batch_indices, env_indices = buffer._sample_transitions(60_000)
    valid = buffer.ep_length > 0
    assert valid[batch_indices, env_indices].all()
    counts = np.bincount(np.ravel_multi_index((batch_indices, env_indices), valid.shape), minlength=valid.size)
    observed = counts[np.flatnonzero(valid)]
    assert stats.chisquare(observed).pvalue > 1e-4


class FlatGoalEnv(TaggedGoalEnv):
    """Achieved goal ``(env, episode, 0)``: nothing ever moves within an episode."""

    def _obs(self) -> dict[str, np.ndarray]:
        obs = super()._obs()
        obs["achieved_goal"][2] = 0.0
        return obs


# --- CHER: greedy selection --------------------------------------------------------------------------------


def sequential_greedy(neighbour, similarity, proximity, weight, n) -> list[int]:
    chosen: list[int] = []
    for _ in range(n):
        gains = [
            -math.inf
            if c in chosen
            else facility_location_objective(chosen + [c], neighbour, similarity, proximity, weight)
            for c in range(len(neighbour))
        ]
        chosen.append(int(np.argmax(gains)))
    return chosen


@pytest.mark.parametrize("weight", [0.0, 0.3, 5.0, 100.0])
def test_greedy_selection_is_sequential_greedy_and_within_its_guarantee(weight: float) -> None:
    rng = np.random.default_rng(7)
    for trial in range(40):
        points = rng.normal(size=(11 if trial < 8 else 60, 3))
        neighbour, similarity = nearest_neighbour_graph(points)
        proximity = rng.uniform(0.0, 1.0, size=len(points))
        n = 4 if trial < 8 else 30
        picks = greedy_selection(neighbour, similarity, proximity, weight, n)
        assert picks.tolist() == sequential_greedy(neighbour, similarity, proximity, weight, n)
        if trial < 8:  # small enough for the optimum by brute force
            best = max(
                facility_location_objective(list(subset), neighbour, similarity, proximity, weight)
                for subset in itertools.combinations(range(len(points)), n)
            )
            value = facility_location_objective(picks, neighbour, similarity, proximity, weight)
            assert (1 - 1 / math.e) * best <= value <= best + 1e-12


def test_greedy_selection_does_not_take_a_candidate_before_a_better_skipped_one() -> None:
    # 0 and 1 are each other's nearest neighbours, so are 2 and 3. Rounds that take every candidate ranked
    # before its own neighbours took 0, then 2 ahead of 1, whose gain stays larger: {0, 2}, F = 13.7 where
    # sequential greedy (and the optimum) gives {0, 1}, F = 21
    points = np.array([[0.0, 0.0, 0.0], [0.001, 0.0, 0.0], [0.5, 0.0, 0.0], [0.501, 0.0, 0.0]])
    neighbour, similarity = nearest_neighbour_graph(points)
    proximity = np.array([10.0, 9.0, 1.0, 0.0])
    picks = greedy_selection(neighbour, similarity, proximity, 1.0, 2)
    assert picks.tolist() == [0, 1]
    assert facility_location_objective(picks, neighbour, similarity, proximity, 1.0) == pytest.approx(21.0)


def test_nearest_neighbour_graph_within_chunks() -> None:
    rng = np.random.default_rng(8)
    points = rng.normal(size=(70, 2))
    neighbour, similarity = nearest_neighbour_graph(points, chunk=32)
    for index in range(70):
        start = index // 32 * 32
        block = points[start : min(start + 32, 70)]
        distances = np.linalg.norm(block - points[index], axis=1)
        distances[index - start] = np.inf
        assert neighbour[index] == start + np.argmin(distances)
    distance = np.linalg.norm(points - points[neighbour], axis=1)
    assert np.allclose(similarity, np.exp(-(distance**2) / np.mean(distance) ** 2))
    lone, lone_similarity = nearest_neighbour_graph(np.zeros((1, 3)))
    assert lone.tolist() == [0] and lone_similarity.tolist() == [1.0]


def test_selection_prefers_diverse_goals_and_then_close_ones() -> None:
    cluster = np.array([[0.0, 0.0, 0.0], [1e-3, 0.0, 0.0], [0.0, 1e-3, 0.0], [1.0, 1.0, 0.0]])
    neighbour, similarity = nearest_neighbour_graph(cluster)
    no_proximity = np.zeros(4)
    assert 3 in greedy_selection(neighbour, similarity, no_proximity, 0.0, 2)  # the outlier adds diversity
    near = np.array([1.0, 1.0, 1.0, 0.0])
    assert 3 not in greedy_selection(neighbour, similarity, near, 100.0, 2)  # ... until proximity dominates


def test_proximity_weight_schedule() -> None:
    buffer = filled("cher_future", proximity_weight=2.0, proximity_growth=0.01)
    assert isinstance(buffer, CurriculumSelection)
    assert buffer.current_proximity_weight() == 2.0
    for _ in range(3):
        buffer.sample(64)
    assert buffer.selections == 3
    assert buffer.current_proximity_weight() == pytest.approx(2.0 * 1.01**3)
    with pytest.raises(ValueError, match="candidate_multiple"):
        get_strategy("cher_future").buffer_class(10, *_spaces(), candidate_multiple=0)


# --- every variant: provenance ----------------------------------------------------------------------------


@pytest.mark.parametrize("strategy", VARIANTS)
def test_variants_relabel_from_the_same_episode_never_its_past(strategy: str) -> None:
    buffer = filled(strategy, env_class=TaggedGoalEnv)
    np.random.seed(9)
    s = relabelled(buffer, batch_size=256, rounds=8)  # also checks that real samples keep their goal
    assert len(s["goal"]) == 8 * int(buffer.her_ratio * 256)
    assert np.array_equal(s["goal"][:, :2], s["ag"][:, :2])  # same env and episode
    assert (s["goal"][:, 2] >= s["ag"][:, 2] + 1).all()  # g = ag(s_j+1) with j >= t
    assert (s["goal"][:, 2] <= s["T"]).all()
    assert np.array_equal(
        s["reward"], -(np.linalg.norm(s["goal"] - s["next_ag"], axis=1) > 0.5).astype(np.float32)
    )


# --- the interface's worked examples in baselines/README.md ------------------------------------------------

README = Path(__file__).resolve().parents[1] / "baselines" / "README.md"


def readme_examples() -> dict[str, type]:
    """The strategies that the README's Python examples register, by name (each example runs as it is)."""
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert len(blocks) >= 3
    registered: dict[str, type] = {}
    for block in blocks:
        namespace: dict[str, Any] = {}
        exec(compile(block, str(README), "exec"), namespace)  # noqa: S102 -- our own documentation
        for name in re.findall(r'@register_strategy\("(\w+)"\)', block):
            registered[name] = get_strategy(name).buffer_class
    return registered


def test_readme_examples_keep_the_strategy_guarantees() -> None:
    examples = readme_examples()
    assert {"final", "long_episodes_next_future", "far_future"} <= set(examples)
    for name in ("long_episodes_next_future", "far_future"):
        buffer = filled(name, env_class=TaggedGoalEnv)
        np.random.seed(10)
        s = relabelled(buffer, batch_size=128, rounds=4)
        assert np.array_equal(s["goal"][:, :2], s["ag"][:, :2])
        assert (s["goal"][:, 2] >= s["ag"][:, 2] + 1).all()
    far = filled("far_future", env_class=TaggedGoalEnv)
    np.random.seed(11)
    s = relabelled(far, batch_size=512, rounds=4)
    future = relabelled(filled("future", env_class=TaggedGoalEnv), batch_size=512, rounds=4)
    assert np.mean(s["goal"][:, 2] - s["ag"][:, 2]) > np.mean(future["goal"][:, 2] - future["ag"][:, 2])


@pytest.mark.parametrize("strategy", ["ebp_next_future", "cher_future"])
def test_variant_state_survives_a_checkpoint(strategy: str) -> None:
    """Checkpoints pickle the replay buffer: priorities, the draw and the schedule must come back as they were."""
    buffer = filled(strategy)
    buffer.sample(64)
    restored = pickle.loads(pickle.dumps(buffer))
    restored.set_env(buffer.env)
    samples = []
    for each in (buffer, restored):
        np.random.seed(12)
        samples.append(each.sample(128))
    for key in samples[0].observations:
        assert th.equal(samples[0].observations[key], samples[1].observations[key])
    assert th.equal(samples[0].rewards, samples[1].rewards)
    if strategy.startswith("ebp"):
        assert np.array_equal(restored.episode_energy, buffer.episode_energy)
    else:
        assert restored.selections == buffer.selections == 2
