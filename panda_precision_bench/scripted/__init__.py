"""Scripted oracle policies: hand-written closed-loop controllers that show each task is solvable, and how
precisely.

An oracle reads the unwrapped env's robot and task directly (it may see everything) and returns an action.
``scripted_policy(env)`` builds the oracle registered for the env's task in :data:`ORACLES`.
"""

from __future__ import annotations

from collections.abc import Callable

from panda_precision_bench.env import PandaGoalEnv
from panda_precision_bench.scripted.common import Policy
from panda_precision_bench.scripted.flip import FlipOracle
from panda_precision_bench.scripted.pick import PickAndPlaceOracle, PickAndPlaceRotateOracle
from panda_precision_bench.scripted.push import PushOracle
from panda_precision_bench.scripted.push_and_balance import PushAndBalanceOracle
from panda_precision_bench.scripted.push_and_rotate import PushAndRotateOracle
from panda_precision_bench.scripted.reach import ReachOracle
from panda_precision_bench.scripted.slide import SlideOracle
from panda_precision_bench.scripted.stack import StackOracle
from panda_precision_bench.tasks import (
    FlipTask,
    PickAndPlaceRotateTask,
    PickAndPlaceTask,
    PushAndBalanceTask,
    PushAndRotateTask,
    PushTask,
    ReachTask,
    SlideTask,
    StackTask,
    Task,
)

ORACLES: dict[type[Task], Callable[[PandaGoalEnv], Policy]] = {
    ReachTask: ReachOracle,
    PushTask: PushOracle,
    PickAndPlaceTask: PickAndPlaceOracle,
    StackTask: StackOracle,
    PickAndPlaceRotateTask: PickAndPlaceRotateOracle,
    SlideTask: SlideOracle,
    PushAndRotateTask: PushAndRotateOracle,
    PushAndBalanceTask: PushAndBalanceOracle,
    FlipTask: FlipOracle,
}


def scripted_policy(env) -> Policy:
    """The oracle for ``env``'s task (``env`` may be wrapped)."""
    base = env.unwrapped
    try:
        oracle = ORACLES[type(base.task)]
    except KeyError:
        raise ValueError(f"no scripted policy for {type(base.task).__name__}") from None
    return oracle(base)


def run_episode(env, policy: Policy, seed: int | None = None) -> dict[str, float | bool | int | None]:
    """One episode; returns whether the goal was achieved at any step and at the final step, the step of the
    first success (``None`` if never), the episode's length and the final distance."""
    observation, info = env.reset(seed=seed)
    first, steps = (0 if info["is_success"] else None), 0
    while True:
        observation, _, terminated, truncated, info = env.step(policy(observation))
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
