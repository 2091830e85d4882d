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

import importlib
import importlib.util
import sys
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, TypeVar

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.her.goal_selection_strategy import GoalSelectionStrategy
from stable_baselines3.her.her_replay_buffer import HerReplayBuffer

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
