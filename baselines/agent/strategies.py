"""HER goal-selection strategies as SB3 ``HerReplayBuffer`` subclasses, and a registry of them by name.

Indexing conventions (those of SB3's :class:`~stable_baselines3.her.HerReplayBuffer`): a transition stored at
position ``t`` of its episode holds ``observations[...]["achieved_goal"]`` (achieved goal of ``s_t``) and
``next_observations[...]["achieved_goal"]`` (achieved goal of ``s_{t+1}``). Relabelled goals are always taken
from ``next_observations["achieved_goal"]`` at an in-episode position ``j``; position ``j = t`` therefore
relabels the transition with its *own next achieved goal* ``g_next = ag(s_{t+1})``, for which the binary reward
``r(ag(s_{t+1}), g_next)`` is 0 (success) at every threshold, and ``j > t`` picks a strictly later goal.

Online sampling: with ``n_sampled_goal = k`` SB3 relabels a fraction ``k / (k + 1)`` of every minibatch
(``her_ratio``), i.e. on average ``k`` relabelled samples per real one, as in the original HER paper.

Registered strategies:

``future``
    SB3's own ``future`` strategy, unmodified: ``j`` uniform in ``[t, T)``, so ``s_{t+1}`` is included.
``future_exclude_next``
    ``future`` with ``exclude_next=True``: ``j`` uniform in ``(t, T)``.
``next_future``
    Next-Future (the paper's strategy): each relabelled sample independently uses ``g_next`` (``j = t``)
    with probability ``1 / k`` -- one of the ``k`` relabels of a transition, in expectation -- and a
    ``future`` goal otherwise (``exclude_next=False``).
``next_future_exclude_next``
    Next-Future whose ``k - 1`` future relabels exclude ``s_{t+1}`` (``exclude_next=True``), so that away
    from an episode's last transition ``g_next`` comes only from the next relabel: exactly ``1 / k`` of the
    relabels in expectation.
``ebp_future``, ``ebp_next_future``
    ``future`` / ``next_future`` goals with episodes drawn by trajectory energy
    (:mod:`baselines.agent.prioritisation`).
``cher_future``, ``cher_next_future``
    ``future`` / ``next_future`` candidates, the relabelled part selected for diversity and proximity to the
    desired goals (:mod:`baselines.agent.curriculum`).

Plug-in points of :meth:`FutureHerReplayBuffer.sample`, each overridable alone: (a) the draw of stored
transitions (``_sample_transitions``, with ``_episode_stored`` called once per finished episode), (b) the
goal positions (``_goal_positions``), (c) the selection of the relabelled part from a larger pool of
candidates (``_candidate_count``, ``_select_relabelled``). ``baselines/README.md`` has an example of each.

``exclude_next`` defaults to ``False`` in both classes: ``future`` must be SB3's (inclusive) strategy, which is
the baseline the paper compares against (its implementation is built on SB3 / RL Baselines3 Zoo), and with the
same inclusive future part ``next_future`` differs from ``future`` only by the added next relabels.

Edge case of ``exclude_next=True``: the last transition of an episode (``t = T - 1``) has no goal after
``s_{t+1}`` (the episode ends there), so its future relabel falls back to ``s_{t+1}``; that is the only case in
which an excluding strategy picks the next goal through its future part.

A new strategy is a subclass registered under a name; it is then usable everywhere a strategy name is accepted
(training, evaluation, rl-zoo3 configs, leaderboard)::

    @register_strategy("final")
    class FinalHerReplayBuffer(FutureHerReplayBuffer):
        def _goal_positions(self, current, ep_length):
            return ep_length - 1
"""

from __future__ import annotations

import copy
import importlib
import importlib.util
import sys
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.type_aliases import DictReplayBufferSamples
from stable_baselines3.common.vec_env import VecEnv, VecNormalize
from stable_baselines3.her.goal_selection_strategy import GoalSelectionStrategy
from stable_baselines3.her.her_replay_buffer import HerReplayBuffer

from baselines.agent.curriculum import CurriculumSelection
from baselines.agent.prioritisation import EnergyPrioritisation

__all__ = [
    "FutureHerReplayBuffer",
    "NextFutureHerReplayBuffer",
    "Strategy",
    "available_strategies",
    "get_strategy",
    "load_plugins",
    "register_strategy",
]


class FutureHerReplayBuffer(HerReplayBuffer):
    """SB3's ``future`` HER buffer with an option to exclude the next achieved goal.

    With ``exclude_next=False`` (default) goals are sampled exactly like SB3's ``HerReplayBuffer`` with
    ``goal_selection_strategy="future"`` (same formula, same random-number consumption, bit-identical samples
    for the same NumPy seed). With ``exclude_next=True`` the in-episode position of the goal is uniform over
    the positions strictly after the transition, except for an episode's last transition, which has only its
    own next goal available and keeps it.

    Subclasses change how goals are chosen by overriding :meth:`_goal_positions`; episode bookkeeping
    (``ep_start``, ``ep_length``, ring-buffer wrap-around, overwritten episodes) stays SB3's.

    :param exclude_next: exclude ``s_{t+1}`` from the future goals of transition ``t`` where the episode allows.
    :param kwargs: see :class:`~stable_baselines3.her.HerReplayBuffer`; ``goal_selection_strategy`` is fixed
        by the class and must not be passed.
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Dict,
        action_space: spaces.Space,
        env: VecEnv,
        device: Any = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
        n_sampled_goal: int = 4,
        copy_info_dict: bool = False,
        exclude_next: bool = False,
    ) -> None:
        super().__init__(
            buffer_size,
            observation_space,
            action_space,
            env,
            device=device,
            n_envs=n_envs,
            optimize_memory_usage=optimize_memory_usage,
            handle_timeout_termination=handle_timeout_termination,
            n_sampled_goal=n_sampled_goal,
            goal_selection_strategy=GoalSelectionStrategy.FUTURE,
            copy_info_dict=copy_info_dict,
        )
        self.exclude_next = exclude_next

    # --- plug-in point (a): which stored transitions a minibatch draws -------------------------------------

    def _sample_transitions(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Buffer and env indices of ``n`` stored transitions of finished episodes, drawn uniformly (SB3's
        draw, with its random-number consumption); the first ones are relabelled, the rest stay real."""
        is_valid = self.ep_length > 0
        if not np.any(is_valid):
            raise RuntimeError(
                "Unable to sample before the end of the first episode: choose learning_starts greater than "
                "the maximum number of timesteps in an episode."
            )
        chosen = np.random.choice(np.flatnonzero(is_valid), size=n, replace=True)
        return np.unravel_index(chosen, is_valid.shape)

    def _episode_stored(self, episode_indices: np.ndarray, env_index: int) -> None:
        """Called once when an episode of env ``env_index`` ends, with the buffer indices of its transitions
        in order (they wrap around the ring buffer); for per-episode bookkeeping such as priorities."""

    def _compute_episode_length(self, env_idx: int) -> None:
        start = self._current_ep_start[env_idx]
        super()._compute_episode_length(env_idx)
        length = self.ep_length[start, env_idx]
        if length:
            self._episode_stored((start + np.arange(length)) % self.buffer_size, env_idx)

    # --- plug-in point (c): the relabelled part chosen from a larger pool of candidates -------------------

    def _candidate_count(self, n_relabelled: int) -> int:
        """How many relabelled candidates to build for a relabelled part of ``n_relabelled`` samples."""
        return n_relabelled

    def _select_relabelled(
        self, goals: np.ndarray, batch_indices: np.ndarray, env_indices: np.ndarray, n: int
    ) -> np.ndarray:
        """Indices of the ``n`` candidates that make the relabelled part: candidate ``i`` is the transition at
        ``batch_indices[i]``, ``env_indices[i]`` relabelled with ``goals[i]`` (from point (b)); called only
        when there are more candidates than ``n``. Only the kept candidates get observations and rewards."""
        raise NotImplementedError(f"{type(self).__name__} builds extra candidates but selects none")

    def sample(self, batch_size: int, env: VecNormalize | None = None) -> DictReplayBufferSamples:  # type: ignore[override]
        """A minibatch of ``batch_size``: real samples first, then ``int(her_ratio * batch_size)`` relabelled
        ones, composed from the plug-in points (a) ``_sample_transitions``, (b) ``_goal_positions`` (through
        ``_sample_goals``) and (c) ``_candidate_count`` / ``_select_relabelled``. With the defaults it is SB3's
        ``sample`` draw for draw."""
        n_relabelled = int(self.her_ratio * batch_size)
        n_candidates = self._candidate_count(n_relabelled)
        if n_candidates < n_relabelled:
            raise ValueError(f"_candidate_count({n_relabelled}) = {n_candidates} is fewer than needed")
        batch_indices, env_indices = self._sample_transitions(n_candidates + batch_size - n_relabelled)
        real = self._get_real_samples(batch_indices[n_candidates:], env_indices[n_candidates:], env)
        pool_batch, pool_env = batch_indices[:n_candidates], env_indices[:n_candidates]
        goals = self._sample_goals(pool_batch, pool_env)
        if n_candidates > n_relabelled:
            keep = np.asarray(self._select_relabelled(goals, pool_batch, pool_env, n_relabelled))
            pool_batch, pool_env, goals = pool_batch[keep], pool_env[keep], goals[keep]
        relabelled = self._relabelled_samples(pool_batch, pool_env, goals, env)
        return DictReplayBufferSamples(
            observations={
                key: th.cat((real.observations[key], relabelled.observations[key])) for key in real.observations
            },
            actions=th.cat((real.actions, relabelled.actions)),
            next_observations={
                key: th.cat((real.next_observations[key], relabelled.next_observations[key]))
                for key in real.next_observations
            },
            dones=th.cat((real.dones, relabelled.dones)),
            rewards=th.cat((real.rewards, relabelled.rewards)),
        )

    def _relabelled_samples(
        self, batch_indices: np.ndarray, env_indices: np.ndarray, goals: np.ndarray, env: VecNormalize | None
    ) -> DictReplayBufferSamples:
        """The transitions at ``batch_indices``, ``env_indices`` with desired goal ``goals`` and the rewards the
        env computes for them: SB3's ``_get_virtual_samples`` with the goals given instead of drawn inside it
        (its draw comes first there too, so the random numbers consumed are the same)."""
        obs = {key: obs[batch_indices, env_indices, :] for key, obs in self.observations.items()}
        next_obs = {key: obs[batch_indices, env_indices, :] for key, obs in self.next_observations.items()}
        if self.copy_info_dict:
            infos = copy.deepcopy(self.infos[batch_indices, env_indices])
        else:
            infos = [{} for _ in range(len(batch_indices))]
        obs["desired_goal"] = next_obs["desired_goal"] = goals
        if self.env is None:
            raise RuntimeError("a HER buffer needs its VecEnv to compute the rewards of relabelled transitions")
        # r_t depends on s_{t+1}: the reward of the next achieved goal against the new desired goal
        (rewards,) = self.env.env_method("compute_reward", next_obs["achieved_goal"], goals, infos, indices=[0])
        obs, next_obs = self._normalize_obs(obs, env), self._normalize_obs(next_obs, env)
        dones = self.dones[batch_indices, env_indices] * (1 - self.timeouts[batch_indices, env_indices])
        return DictReplayBufferSamples(
            observations={key: self.to_torch(value) for key, value in obs.items()},
            actions=self.to_torch(self.actions[batch_indices, env_indices]),
            next_observations={key: self.to_torch(value) for key, value in next_obs.items()},
            dones=self.to_torch(dones).reshape(-1, 1),
            rewards=self.to_torch(self._normalize_reward(rewards.astype(np.float32).reshape(-1, 1), env)),
        )

    # --- plug-in point (b): the goal positions -----------------------------------------------------------

    def _sample_goals(self, batch_indices: np.ndarray, env_indices: np.ndarray) -> np.ndarray:
        """Return one relabelled goal per sampled transition (``next_achieved_goal`` at the chosen position)."""
        ep_start = self.ep_start[batch_indices, env_indices]
        ep_length = self.ep_length[batch_indices, env_indices]
        current = (batch_indices - ep_start) % self.buffer_size
        positions = self._goal_positions(current, ep_length)
        goal_indices = (positions + ep_start) % self.buffer_size
        return self.next_observations["achieved_goal"][goal_indices, env_indices]

    def _goal_positions(self, current: np.ndarray, ep_length: np.ndarray) -> np.ndarray:
        """In-episode positions ``j`` of the goals for transitions at positions ``current`` of episodes of
        length ``ep_length``; the goal is ``next_achieved_goal`` of position ``j`` (``j = current`` is the
        transition's own next achieved goal)."""
        if not self.exclude_next:
            return np.random.randint(current, ep_length)
        return np.random.randint(np.minimum(current + 1, ep_length - 1), ep_length)


class NextFutureHerReplayBuffer(FutureHerReplayBuffer):
    """Next-Future HER buffer: of the ``k = n_sampled_goal`` relabels of a transition, one uses the
    transition's own next achieved goal and ``k - 1`` use future goals of the same episode.

    With SB3's online sampling each relabelled sample independently takes the next goal with probability
    ``1 / k`` (so ``1 / (k + 1)`` of a minibatch is real, ``1 / (k + 1)`` next-relabelled and
    ``(k - 1) / (k + 1)`` future-relabelled, in expectation) and otherwise a future goal chosen as in
    :class:`FutureHerReplayBuffer` (``exclude_next`` applies to these future relabels only). Every
    next-relabelled transition has reward 0 whatever the success threshold.
    """

    def _goal_positions(self, current: np.ndarray, ep_length: np.ndarray) -> np.ndarray:
        positions = super()._goal_positions(current, ep_length)
        use_next = np.random.random_sample(positions.shape) < 1.0 / self.n_sampled_goal
        return np.where(use_next, current, positions)


class EbpFutureHerReplayBuffer(EnergyPrioritisation, FutureHerReplayBuffer):
    """``future`` goals, episodes drawn by trajectory energy (EBP)."""


class EbpNextFutureHerReplayBuffer(EnergyPrioritisation, NextFutureHerReplayBuffer):
    """``next_future`` goals, episodes drawn by trajectory energy (EBP)."""


class CherFutureHerReplayBuffer(CurriculumSelection, FutureHerReplayBuffer):
    """``future`` candidates, the relabelled part selected for diversity and proximity (CHER)."""


class CherNextFutureHerReplayBuffer(CurriculumSelection, NextFutureHerReplayBuffer):
    """``next_future`` candidates, the relabelled part selected for diversity and proximity (CHER)."""


Buffer = TypeVar("Buffer", bound=type[HerReplayBuffer])


@dataclass(frozen=True)
class Strategy:
    """A named HER goal-selection strategy: the buffer class and the extra keyword arguments it gets."""

    name: str
    buffer_class: type[HerReplayBuffer]
    buffer_kwargs: Mapping[str, Any] = field(default_factory=dict)

    def replay_buffer_kwargs(self, n_sampled_goal: int) -> dict[str, Any]:
        """Keyword arguments for SB3's ``replay_buffer_kwargs`` (SB3 adds ``env`` itself)."""
        return {"n_sampled_goal": n_sampled_goal, **self.buffer_kwargs}

    @property
    def class_path(self) -> str:
        """``module.QualName`` of the buffer class, as recorded in run configurations."""
        return f"{self.buffer_class.__module__}.{self.buffer_class.__qualname__}"


_REGISTRY: dict[str, Strategy] = {}


def register_strategy(name: str, **buffer_kwargs: Any) -> Callable[[Buffer], Buffer]:
    """Class decorator registering a ``HerReplayBuffer`` subclass as strategy ``name``.

    ``buffer_kwargs`` are passed to the buffer's constructor (e.g. ``exclude_next=True``), so one class can be
    registered under several names. Registering a name again with the same class and arguments is a no-op
    (re-imported plugin); with anything else it is a ``ValueError``.
    """
    if not name or not name.replace("_", "").replace("-", "").isalnum():
        raise ValueError(f"strategy name must be non-empty and use only letters, digits, '_' or '-': {name!r}")

    def decorator(cls: Buffer) -> Buffer:
        if not (isinstance(cls, type) and issubclass(cls, HerReplayBuffer)):
            raise TypeError(f"a strategy must be a subclass of HerReplayBuffer, got {cls!r}")
        strategy = Strategy(name, cls, MappingProxyType(dict(buffer_kwargs)))
        known = _REGISTRY.get(name)
        if known is not None and (known.class_path, dict(known.buffer_kwargs)) != (
            strategy.class_path,
            dict(strategy.buffer_kwargs),
        ):
            raise ValueError(
                f"strategy {name!r} is already registered as {known.class_path}{dict(known.buffer_kwargs)}"
            )
        _REGISTRY[name] = strategy
        return cls

    return decorator


def get_strategy(name: str) -> Strategy:
    """The strategy registered as ``name``; ``ValueError`` naming the known strategies otherwise."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ValueError(
            f"unknown HER strategy {name!r}; known strategies: {', '.join(available_strategies())}"
        ) from None


def available_strategies() -> list[str]:
    """Names of all registered strategies, sorted."""
    return sorted(_REGISTRY)


def load_plugins(plugins: Iterable[str]) -> None:
    """Import modules that register strategies: each item is a module name (``my_pkg.my_her``) or the path of
    a ``.py`` file, imported as a module named after the file's stem (so checkpoints can be unpickled).
    ``ValueError`` if one cannot be found."""
    for plugin in plugins:
        if plugin.endswith(".py"):
            path = Path(plugin)
            if not path.is_file():
                raise ValueError(f"strategy plugin file not found: {plugin}")
            if path.stem in sys.modules:
                continue
            spec = importlib.util.spec_from_file_location(path.stem, path)
            assert spec is not None and spec.loader is not None
            module = importlib.util.module_from_spec(spec)
            sys.modules[path.stem] = module
            try:
                spec.loader.exec_module(module)
            except BaseException:
                del sys.modules[path.stem]
                raise
        else:
            try:
                importlib.import_module(plugin)
            except ModuleNotFoundError as error:
                raise ValueError(f"cannot import strategy plugin {plugin!r}: {error}") from None


register_strategy("future")(FutureHerReplayBuffer)
register_strategy("future_exclude_next", exclude_next=True)(FutureHerReplayBuffer)
register_strategy("next_future")(NextFutureHerReplayBuffer)
register_strategy("next_future_exclude_next", exclude_next=True)(NextFutureHerReplayBuffer)
register_strategy("ebp_future")(EbpFutureHerReplayBuffer)
register_strategy("ebp_next_future")(EbpNextFutureHerReplayBuffer)
register_strategy("cher_future")(CherFutureHerReplayBuffer)
register_strategy("cher_next_future")(CherNextFutureHerReplayBuffer)
