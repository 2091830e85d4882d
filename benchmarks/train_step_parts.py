"""Where a training step's time goes: the gradient update against everything around it.

Trains a TQC + HER agent (sbx, one XLA and one torch thread) through ``learning_starts`` random steps and
``--warmup`` training steps (untimed: XLA compiles there), then times ``--steps`` env steps of ``model.learn``
with each part wrapped in a timer:

* ``update``: sbx's jitted gradient step (``TQC._train``), split into its ``dispatch`` (the call returning) and
  ``wait`` (until its results are ready, where the computation finishes);
* ``sample``: the HER buffer's ``sample`` (goal relabelling and the batch gathered as torch tensors);
* ``train, rest``: the rest of ``TQC.train`` (the batch converted to NumPy, learning-rate updates, logging);
* ``predict``: the agent's action for the next env step; ``env``: the env step itself;
* ``collect, rest``: the rest of SB3's rollout collection (buffer insertion, callbacks).

What is left of the loop is SB3's bookkeeping. The update's share bounds what removing everything around it can
give without changing the update's numerics: ``1 / update share``.

    OMP_NUM_THREADS=1 python benchmarks/train_step_parts.py --env PandaReach-v0 --steps 2000
"""

from __future__ import annotations

import argparse
import collections
import time
from collections.abc import Callable
from typing import Any

from baselines.agent.learner import limit_jax_threads


def _timed(totals: collections.Counter, name: str, function: Callable[..., Any]) -> Callable[..., Any]:
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        start = time.perf_counter()
        try:
            return function(*args, **kwargs)
        finally:
            totals[name] += time.perf_counter() - start

    return wrapper


def step_parts(env_id: str, preset_name: str, strategy: str, steps: int, warmup: int) -> dict[str, float]:
    """Milliseconds per env step of each part of ``steps`` training steps, and of the whole loop."""
    import jax
    import torch

    from baselines.agent.envs import make_goal_vec_env, task_spec
    from baselines.agent.learner import build_agent
    from baselines.agent.presets import get_preset

    torch.set_num_threads(1)
    preset, spec = get_preset(preset_name), task_spec(env_id)
    env = make_goal_vec_env(env_id, 1, spec.distance_threshold, spec.rotation_threshold)
    model = build_agent(env, strategy, preset_name, 0, "sbx", "cpu")  # as ppb train builds it
    model.learn(preset.learning_starts + warmup)
    totals: collections.Counter = collections.Counter()
    update = type(model)._train

    def timed_update(*args: Any, **kwargs: Any) -> Any:
        start = time.perf_counter()
        result = update(*args, **kwargs)
        returned = time.perf_counter()
        jax.block_until_ready(result)
        totals["update: dispatch"] += returned - start
        totals["update: wait"] += time.perf_counter() - returned
        return result

    model._train = timed_update
    model.replay_buffer.sample = _timed(totals, "sample", model.replay_buffer.sample)
    model.train = _timed(totals, "train", model.train)
    model.predict = _timed(totals, "predict", model.predict)
    model.collect_rollouts = _timed(totals, "collect", model.collect_rollouts)
    env.step = _timed(totals, "env", env.step)
    start = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    loop = time.perf_counter() - start
    env.close()
    per_step = {name: 1000 * seconds / steps for name, seconds in totals.items()}
    update_ms = per_step["update: dispatch"] + per_step["update: wait"]
    return {
        "update: dispatch": per_step["update: dispatch"],
        "update: wait": per_step["update: wait"],
        "sample": per_step["sample"],
        "train, rest": per_step["train"] - update_ms - per_step["sample"],
        "predict": per_step["predict"],
        "env": per_step["env"],
        "collect, rest": per_step["collect"] - per_step["predict"] - per_step["env"],
        "loop, rest": 1000 * loop / steps - per_step["train"] - per_step["collect"],
        "loop": 1000 * loop / steps,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default="PandaReach-v0", help="task id (default PandaReach-v0)")
    parser.add_argument("--preset", default="small", help="hyperparameter preset (default small)")
    parser.add_argument("--strategy", default="next_future", help="HER strategy (default next_future)")
    parser.add_argument("--steps", type=int, default=2000, help="timed env steps (default 2000)")
    parser.add_argument("--warmup", type=int, default=300, help="untimed training steps first (default 300)")
    args = parser.parse_args()
    limit_jax_threads(1)
    parts = step_parts(args.env, args.preset, args.strategy, args.steps, args.warmup)
    loop = parts["loop"]
    print(f"{args.env} [{args.preset}, sbx, {args.strategy}], {args.steps} training steps, one thread")
    print(f"{'part':18s} {'ms/step':>8s} {'share':>6s}")
    for name, value in parts.items():
        print(f"{name:18s} {value:8.2f} {value / loop:6.1%}")
    update = parts["update: dispatch"] + parts["update: wait"]
    print(
        f"env steps/s {1000 / loop:.1f}; the update is {update / loop:.0%} of a step: removing all else gives at "
        f"most {loop / update:.2f}x"
    )


if __name__ == "__main__":
    main()
