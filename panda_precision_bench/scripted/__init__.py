"""Scripted oracle policies: hand-written closed-loop controllers that show each task is solvable, and how
precisely.

An oracle reads the unwrapped env's arm, robot and task through their public attributes (it may see
everything) and returns an action; :meth:`~panda_precision_bench.scripted.common.Policy.reset` starts an
episode. Each task's oracle is named by its registry entry
(:attr:`panda_precision_bench.registry.TaskSpec.oracle`); ``scripted_policy(env)`` builds it.

Modules: one per oracle (``reach``, ``push``, ``pick`` (PickAndPlace and PickAndPlaceRotate, and the grasping
skills), ``stack``, ``slide``, ``push_and_rotate``, ``push_and_balance``, ``flip``), ``pusher_skills`` (what the
pushing oracles share) and ``common`` (the policy interface).
"""

from __future__ import annotations

from collections.abc import Callable

from panda_precision_bench.scripted.common import Oracle, Policy

__all__ = ["Oracle", "Policy", "run_episode", "scripted_policy"]


def scripted_policy(env) -> Policy:
    """The oracle of ``env``'s task (``env`` may be wrapped), built on the unwrapped env."""
    # The registry imports the oracle modules, so it is imported here, not at the top of this package.
    from panda_precision_bench.registry import spec_of_task

    base = env.unwrapped
    spec = spec_of_task(type(base.task))
    if spec is None or spec.oracle is None:
        raise ValueError(f"no scripted policy for {type(base.task).__name__}")
    return spec.oracle(base)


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
