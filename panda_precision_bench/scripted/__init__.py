"""Scripted oracle policies: hand-written closed-loop controllers that show each task is solvable, and how
precisely.

An oracle reads the unwrapped env's arm, robot and task through their public attributes (it may see
everything) and returns an action; :meth:`~panda_precision_bench.scripted.common.Policy.reset` starts an
episode. Each task's oracle is named by its registry entry
(:attr:`panda_precision_bench.registry.TaskSpec.oracle`); :func:`oracle_class` imports it, ``scripted_policy(env)``
builds it.

Modules: one per oracle (``reach``, ``push``, ``pick`` (PickAndPlace and PickAndPlaceRotate, and the grasping
skills), ``stack``, ``slide``, ``push_and_rotate``, ``push_and_balance``, ``flip``), ``pusher_skills`` (what the
pushing oracles share) and ``common`` (the policy interface).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable

from panda_precision_bench.registry import TaskSpec, spec_of_task
from panda_precision_bench.scripted.common import Oracle, Policy

__all__ = ["Oracle", "Policy", "oracle_class", "run_episode", "scripted_policy"]


def oracle_class(spec: TaskSpec) -> type[Oracle]:
    """The oracle class that ``spec.oracle`` names (``"module:attribute"``), its module imported on first use;
    an error where the task has none or the name leads to no oracle."""
    if spec.oracle is None:
        raise ValueError(f"no scripted policy for {spec.env_id}")
    module, _, attribute = spec.oracle.partition(":")
    found = getattr(importlib.import_module(module), attribute, None)
    if not (isinstance(found, type) and issubclass(found, Oracle)):
        raise TypeError(f"{spec.env_id}: the oracle {spec.oracle!r} names no Oracle subclass")
    return found


def scripted_policy(env) -> Policy:
    """The oracle of ``env``'s task (``env`` may be wrapped), built on the unwrapped env."""
    base = env.unwrapped
    spec = spec_of_task(type(base.task))
    if spec is None or spec.oracle is None:
        raise ValueError(f"no scripted policy for {type(base.task).__name__}")
    return oracle_class(spec)(base)


def run_episode(
    env, policy, seed: int | None = None, after_step: Callable[[], None] | None = None
) -> dict[str, float | bool | int | None]:
    """One episode of ``policy`` (a :class:`Policy`, or any callable from observation to action: its
    ``reset`` is called after ``env.reset`` where it has one), calling ``after_step`` after the reset and after
    every step (to record frames, for example); returns whether the goal was achieved at any step and at the
    final step, the step of the first success (``None`` if never), the episode's length and the final
    distance."""
    observation, info = env.reset(seed=seed)
    reset = getattr(policy, "reset", None)
    if reset is not None:
        reset()
    if after_step is not None:
        after_step()
    first, steps = (0 if info["is_success"] else None), 0
    while True:
        observation, _, terminated, truncated, info = env.step(policy(observation))
        if after_step is not None:
            after_step()
        steps += 1
        if first is None and info["is_success"]:
            first = steps
        if terminated or truncated:
            return {
                "success_any": first is not None,
                "success_final": bool(info["is_success"]),
                "first_success_step": first,
                "steps": steps,
                "final_distance": info["distance"],
            }
