"""Energy-based prioritisation (EBP; Zhao and Tresp, "Energy-Based Hindsight Experience Prioritization",
CoRL 2018): episodes are replayed in proportion to the energy their objects gained.

The *trajectory energy* of an episode is computed once, when the episode ends, from the achieved goals
``ag(s_0) ... ag(s_T)`` (positions in m, orientation as a unit quaternion where the goal has one):

- per object and step, potential energy ``m g (z_t - z_0)`` plus translational kinetic energy
  ``m |x_t - x_{t-1}|^2 / (2 dt^2)``, plus for an oriented goal rotational energy ``I w_t^2 / 2`` with
  ``w_t = angle(q_{t-1}, q_t) / dt`` and ``I = m s^2 / 6`` (a solid cube of side ``s``);
- summed over the objects to ``E_t`` for ``t = 1 .. T``;
- transition energies ``E_1`` and ``E_t - E_{t-1}``, each clipped to ``[0, clip_energy]``, summed over the
  episode.

Constants and their sources:

- ``clip_energy = 0.5``: the value the EBP authors use for FetchPickAndPlace (their README; 2.5 for the
  Shadow-hand tasks).
- ``mass = 1``: the reference code's unit mass (``m = 1`` for the Fetch objects), with which the clip value
  was tuned. Our cubes weigh 0.1 kg (``tasks.objects.add_free_box``); energies scale with the mass, so keeping
  the reference's pairing keeps its clip meaningful.
- ``control_period = 0.04`` s: our envs step at 25 Hz (20 x 2 ms physics steps), as Fetch does (the
  reference's ``delta_t = 0.04``).
- ``g = 9.81`` m/s^2, cube side 4 cm (``tasks.objects.CUBE_HALF_SIZE``).

Priorities are the energies themselves (``P(episode) = E / sum E``, the paper's default) or, with
``rank=True``, their ranks among the stored episodes (ties share the lowest rank, scipy's ``"min"``).
Episodes of zero priority are never drawn while some episode has a positive one; if none has, the draw is
uniform. A transition is drawn by drawing its episode and then a position uniformly within it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from panda_precision_bench.goals import GoalLayout, quaternion_angle
from panda_precision_bench.tasks.objects import CUBE_HALF_SIZE

__all__ = [
    "CLIP_ENERGY",
    "CONTROL_PERIOD",
    "GRAVITY",
    "REFERENCE_MASS",
    "EnergyPrioritisation",
    "PrioritisedDraw",
    "trajectory_energy",
]

GRAVITY = 9.81
CLIP_ENERGY = 0.5
REFERENCE_MASS = 1.0
CONTROL_PERIOD = 0.04
CUBE_SIDE = 2 * CUBE_HALF_SIZE


def trajectory_energy(
    achieved_goals: np.ndarray,
    layout: GoalLayout,
    clip_energy: float = CLIP_ENERGY,
    mass: float = REFERENCE_MASS,
    control_period: float = CONTROL_PERIOD,
    side: float = CUBE_SIDE,
) -> float:
    """Trajectory energy (J, see the module docstring) of the achieved goals ``(T + 1, goal_dim)`` of one
    episode; 0 for an episode of fewer than two states."""
    goals = np.asarray(achieved_goals, dtype=np.float64)
    if goals.ndim != 2 or goals.shape[1] != layout.size:
        raise ValueError(f"achieved goals must have shape (T + 1, {layout.size}), got {goals.shape}")
    if len(goals) < 2:
        return 0.0
    positions = goals[:, : 3 * layout.n_positions].reshape(len(goals), layout.n_positions, 3)
    potential = mass * GRAVITY * (positions[1:, :, 2] - positions[0, :, 2])
    velocity = np.diff(positions, axis=0) / control_period
    energy = (potential + 0.5 * mass * np.square(velocity).sum(axis=-1)).sum(axis=1)  # E_1 .. E_T
    if layout.has_orientation:
        angular_speed = quaternion_angle(goals[:-1, -4:], goals[1:, -4:]) / control_period
        energy = energy + 0.5 * (mass * side**2 / 6.0) * np.square(angular_speed)
    transitions = np.diff(energy, prepend=0.0)
    return float(np.clip(transitions, 0.0, clip_energy).sum())


class PrioritisedDraw:
    """Mixin for a :class:`~baselines.agent.strategies.FutureHerReplayBuffer` subclass (put it first in the bases):
    plug-in point (a), minibatch transitions drawn in proportion to :meth:`_transition_weights`.

    The cumulative weights are rebuilt only after the stored episodes changed (an episode finished, or SB3
    invalidated one it began to overwrite), so a draw costs ``O(n log N)``: a binary search per sample.
    Weights of zero are never drawn while any weight is positive; if none is, the draw is uniform.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._draw: tuple[np.ndarray, np.ndarray] | None = None  # valid flat indices, cumulative weights

    def _transition_weights(self, valid: np.ndarray) -> np.ndarray:
        """Non-negative weight of each valid transition, given by its flat index into ``(buffer_size,
        n_envs)``; the override point."""
        raise NotImplementedError

    def add(self, *args: Any, **kwargs: Any) -> None:
        if np.any(self.ep_length[self.pos] > 0):  # SB3 invalidates the episode stored here before writing
            self._draw = None
        super().add(*args, **kwargs)

    def _episode_stored(self, episode_indices: np.ndarray, env_index: int) -> None:
        self._draw = None
        super()._episode_stored(episode_indices, env_index)

    def _sample_transitions(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        if self._draw is None:
            valid = np.flatnonzero(self.ep_length > 0)
            if len(valid) == 0:
                return super()._sample_transitions(n)  # SB3's error: nothing to sample yet
            weights = np.asarray(self._transition_weights(valid), dtype=np.float64)
            if weights.shape != valid.shape or not np.all(weights >= 0):
                raise ValueError("_transition_weights must return one non-negative weight per valid transition")
            self._draw = (valid, np.cumsum(weights))
        valid, cumulative = self._draw
        if cumulative[-1] > 0:
            picks = np.searchsorted(cumulative, np.random.random_sample(n) * cumulative[-1], side="right")
            chosen = valid[np.minimum(picks, len(valid) - 1)]
        else:
            chosen = valid[np.random.randint(len(valid), size=n)]
        return np.unravel_index(chosen, self.ep_length.shape)


class EnergyPrioritisation(PrioritisedDraw):
    """Mixin for a :class:`~baselines.agent.strategies.FutureHerReplayBuffer` subclass (put it first in the bases):
    minibatch transitions are drawn by episode trajectory energy instead of uniformly; goal selection is the
    other base's. Priorities are computed once per finished episode (:meth:`_episode_stored`) and the draw's
    cumulative weights once per change of the stored episodes, never per sample.

    :param clip_energy: clip of each transition's energy increase (J).
    :param mass: object mass used in the energies (kg).
    :param control_period: seconds between two observations.
    :param rank: draw by the rank of the energy instead of the energy.
    """

    def __init__(
        self,
        *args: Any,
        clip_energy: float = CLIP_ENERGY,
        mass: float = REFERENCE_MASS,
        control_period: float = CONTROL_PERIOD,
        rank: bool = False,
        **kwargs: Any,
    ) -> None:
        for name, value in (("clip_energy", clip_energy), ("mass", mass), ("control_period", control_period)):
            if not value > 0:
                raise ValueError(f"{name} must be positive, got {value!r}")
        super().__init__(*args, **kwargs)
        self.clip_energy = float(clip_energy)
        self.mass = float(mass)
        self.control_period = float(control_period)
        self.rank = bool(rank)
        self.goal_layout = GoalLayout.for_size(self.observation_space["achieved_goal"].shape[0])
        #: trajectory energy of the episode each stored transition belongs to (J)
        self.episode_energy = np.zeros((self.buffer_size, self.n_envs))

    def _episode_stored(self, episode_indices: np.ndarray, env_index: int) -> None:
        achieved = self.observations["achieved_goal"][episode_indices, env_index]
        final = self.next_observations["achieved_goal"][episode_indices[-1:], env_index]
        self.episode_energy[episode_indices, env_index] = trajectory_energy(
            np.concatenate([achieved, final]), self.goal_layout, self.clip_energy, self.mass, self.control_period
        )
        super()._episode_stored(episode_indices, env_index)

    def _transition_weights(self, valid: np.ndarray) -> np.ndarray:
        """Weight of each valid transition (flat indices ``valid``): its episode's priority over its length,
        so that episodes are drawn by priority and positions uniformly within them."""
        energy = self.episode_energy.ravel()[valid]
        if self.rank:
            rows = np.unravel_index(valid, self.ep_length.shape)
            is_start = (rows[0] - self.ep_start.ravel()[valid]) % self.buffer_size == 0
            energy = np.searchsorted(np.sort(energy[is_start]), energy, side="left") + 1.0
        return energy / self.ep_length.ravel()[valid]
