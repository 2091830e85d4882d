"""Where an env step's time goes, timed inside the stepping loop.

Profilers and loops that call one function many times measure it with warm caches; inside an env step each
part runs right after 20 physics substeps, with its code and data cold, and costs up to several times more.
This wraps the parts of one env's step (the action check, the arm's action-to-servo mapping with the IK
solve inside it, the instability check, the observation, reward and info) and ``reset`` with timers, steps
``gymnasium.make(ID)`` with seeded random actions, and prints each part's CPU time per step. What the parts
leave of the step is the physics (20 ``mj_step``), the state readout after it and gymnasium's wrappers.
The timers add about 0.5 us to each part.

    OMP_NUM_THREADS=1 taskset -c 1 python benchmarks/step_profile.py --env PandaPush-v0 --steps 5000
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
from tqdm import tqdm

import panda_precision_bench  # noqa: F401  (registers the environments)
from panda_precision_bench.registry import TASKS


def _timed(function: Callable, totals: dict[str, int], name: str) -> Callable:
    clock = time.thread_time_ns

    def timed(*args: Any, **kwargs: Any) -> Any:
        start = clock()
        try:
            return function(*args, **kwargs)
        finally:
            totals[name] += clock() - start

    return timed


def profile_step(env_id: str, steps: int, seed: int) -> dict[str, float]:
    """CPU microseconds per step of each part of ``env_id``'s step, of the rest, and of the whole step."""
    env = gym.make(env_id)
    base = env.unwrapped
    parts = {
        "action check": (base, "_check_action"),
        "action to servo commands": (base.arm, "apply"),
        "  of which the IK solve": (base.controller, "compute"),
        "instability check": (base, "_physics_failed"),
        "observation": (base, "_get_obs"),
        "reward and info": (base, "_outcome"),
    }
    totals = dict.fromkeys([*parts, "reset"], 0)
    for name, (owner, attribute) in parts.items():
        setattr(owner, attribute, _timed(getattr(owner, attribute), totals, name))
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(steps)]
    env.reset(seed=seed)
    totals.update(dict.fromkeys(totals, 0))  # the first reset is not part of the loop
    clock = time.thread_time_ns
    start = clock()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            before, reset_start = dict(totals), clock()
            env.reset()
            totals.update(before)  # reset's own observation and outcome count under reset only
            totals["reset"] += clock() - reset_start
    whole = clock() - start
    env.close()
    result = {name: totals[name] / steps / 1000 for name in parts}
    result["reset (per step)"] = totals["reset"] / steps / 1000
    outer_parts = sum(totals[name] for name in parts if not name.startswith(" "))  # the IK is inside apply
    result["physics, readout, wrappers"] = (whole - totals["reset"] - outer_parts) / steps / 1000
    result["step"] = whole / steps / 1000
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", action="append", choices=list(TASKS), help="env id (repeatable); default Push")
    parser.add_argument("--steps", type=int, default=5000, help="env steps per env")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    if args.steps < 1:
        parser.error(f"--steps must be at least 1, got {args.steps}")
    env_ids = args.env or ["PandaPush-v0"]
    profiles = {env_id: profile_step(env_id, args.steps, args.seed) for env_id in tqdm(env_ids, unit="env")}
    print(f"\nCPU us per step, {args.steps} steps of seeded random actions\n")
    print("| part | " + " | ".join(env_ids) + " |")
    print("|---|" + "---|" * len(env_ids))
    for part in next(iter(profiles.values())):
        print(f"| {part} | " + " | ".join(f"{profiles[env_id][part]:.1f}" for env_id in env_ids) + " |")


if __name__ == "__main__":
    main()
