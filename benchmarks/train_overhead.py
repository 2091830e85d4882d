"""Training throughput with the sbx speed-ups (:mod:`baselines.agent.sbx_speedups`) on and off, side by side, and
the start-up of a ``ppb train`` run with a cold and a warm compilation cache.

Throughput, in one process: a TQC + HER agent (sbx, one XLA and one torch thread) is trained through
``learning_starts`` random steps and ``--warmup`` training steps (untimed: XLA compiles there), then for
``--rounds`` rounds of two blocks of ``--block`` env steps each, one with the acting fast path and one without,
their order alternating from round to round. The speed-ups are bit-identical, so the blocks continue one and
the same training; what differs between them is only the time. Printed: env steps/s of each side (all its
blocks together), the ratio, and the ratio's range over the rounds; then the cost per call of
``predict`` on each side, and what two parts that are left unchanged cost (``TQC.train``'s four ``.item()``
reads once the update is done, and three ``torch.nn.Module.__setattr__`` writes of train states).

Start-up, in subprocesses: ``--startup-rounds`` rounds of three short ``ppb train`` runs (``learning_starts +
50`` steps: every executable of a run is compiled, then 50 training steps), one with an empty compilation
cache (cold), one with the cache that run filled (warm), one with the cache off; the wall time of each
process, and the run's own ``wall_time_s`` (its training, from the first step) as the rest.

    OMP_NUM_THREADS=1 python benchmarks/train_overhead.py --rounds 12 --startup-rounds 1
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from baselines.agent.learner import limit_jax_threads

ROOT = Path(__file__).resolve().parent.parent


def _agent(env_id: str, preset_name: str, strategy: str) -> Any:
    import torch

    from baselines.agent.envs import make_goal_vec_env, task_spec
    from baselines.agent.learner import algorithm_class
    from baselines.agent.presets import get_preset
    from baselines.agent.strategies import get_strategy

    torch.set_num_threads(1)
    preset, spec = get_preset(preset_name), task_spec(env_id)
    env = make_goal_vec_env(env_id, 1, spec.distance_threshold, spec.rotation_threshold)
    return algorithm_class("sbx")(
        "MultiInputPolicy", env, seed=0, verbose=0, **preset.tqc_kwargs(get_strategy(strategy), "sbx")
    )


def throughput(env_id: str, preset_name: str, strategy: str, block: int, rounds: int, warmup: int) -> dict:
    """Env steps/s with the speed-ups on and off, interleaved blocks of one training (module docstring)."""
    import jax
    import numpy as np

    from baselines.agent.sbx_speedups import with_fast_predict

    model = _agent(env_id, preset_name, strategy)
    plain = type(model)
    fast = with_fast_predict(plain)
    model.__class__ = fast
    model.learn(model.learning_starts + warmup)
    model.__class__ = plain
    model.learn(warmup // 2, reset_num_timesteps=False)  # sbx's own acting compiled too
    seconds: dict[str, list[float]] = {"on": [], "off": []}
    for round_ in range(rounds):
        for side in ("on", "off") if round_ % 2 == 0 else ("off", "on"):
            model.__class__ = fast if side == "on" else plain
            start = time.perf_counter()
            model.learn(block, reset_num_timesteps=False)
            seconds[side].append(time.perf_counter() - start)

    observation = model._last_obs
    calls = 1000
    predict_us: dict[str, list[float]] = {"on": [], "off": []}
    for round_ in range(4):
        for side in ("on", "off") if round_ % 2 == 0 else ("off", "on"):
            model.__class__ = fast if side == "on" else plain
            start = time.perf_counter()
            for _ in range(calls):
                model.predict(observation, deterministic=False)
            predict_us[side].append(1e6 * (time.perf_counter() - start) / calls)

    # Two parts of TQC.train left as they are: what they cost once the update has finished.
    model.__class__ = plain
    losses = tuple(jax.numpy.float32(i) + 1 for i in range(4))
    jax.block_until_ready(losses)
    start = time.perf_counter()
    for _ in range(calls):
        [loss.item() for loss in losses]
    items_us = 1e6 * (time.perf_counter() - start) / calls
    policy = model.policy
    states = policy.qf1_state, policy.qf2_state, policy.actor_state
    start = time.perf_counter()
    for _ in range(calls):
        policy.qf1_state, policy.qf2_state, policy.actor_state = states
    setattr_us = 1e6 * (time.perf_counter() - start) / calls
    model.env.close()
    ratios = [off / on for on, off in zip(seconds["on"], seconds["off"], strict=True)]
    return {
        "steps_per_s": {side: block * len(times) / sum(times) for side, times in seconds.items()},
        "ratio": sum(seconds["off"]) / sum(seconds["on"]),
        "ratio_median": statistics.median(ratios),
        "ratio_range": (min(ratios), max(ratios)),
        "predict_us": {side: float(np.median(values)) for side, values in predict_us.items()},
        "items_us": items_us,
        "setattr_us": setattr_us,
    }


def _run(cache: str, steps: int, out: Path, env_id: str, preset: str, strategy: str) -> dict[str, float]:
    """Wall time of one ``ppb train`` process with ``PPB_XLA_CACHE=cache``, and its training's own time."""
    command = [
        sys.executable, "-m", "baselines.commands.train", "--env", env_id, "--strategy", strategy,
        "--preset", preset, "--timesteps", str(steps), "--eval-freq", "1000", "--eval-episodes", "5",
        "--seed", "0", "--no-progress", "--out", str(out),
    ]  # fmt: skip
    environment = {**os.environ, "PPB_XLA_CACHE": cache, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    start = time.perf_counter()
    subprocess.run(command, env=environment, cwd=ROOT, check=True, capture_output=True)
    wall = time.perf_counter() - start
    rows = json.loads((out / "metrics.json").read_text())["evaluations"]
    return {"wall_s": wall, "training_s": rows[-1]["wall_time_s"]}


def startup(env_id: str, preset_name: str, strategy: str, rounds: int) -> dict[str, list[dict[str, float]]]:
    """Cold-cache, warm-cache and no-cache ``ppb train`` runs of ``learning_starts + 50`` steps, in rounds."""
    from baselines.agent.presets import get_preset

    steps = get_preset(preset_name).learning_starts + 50
    results: dict[str, list[dict[str, float]]] = {"cold": [], "warm": [], "off": []}
    with tempfile.TemporaryDirectory() as tmp:
        for round_ in range(rounds):
            cache = Path(tmp) / f"cache{round_}"
            for side in ("cold", "warm", "off"):
                out = Path(tmp) / f"run{round_}_{side}"
                results[side].append(
                    _run("off" if side == "off" else str(cache), steps, out, env_id, preset_name, strategy)
                )
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default="PandaReach-v0", help="task id (default PandaReach-v0)")
    parser.add_argument("--preset", default="small", help="hyperparameter preset (default small)")
    parser.add_argument("--strategy", default="next_future", help="HER strategy (default next_future)")
    parser.add_argument("--block", type=int, default=100, help="env steps per timed block (default 100)")
    parser.add_argument("--rounds", type=int, default=12, help="rounds of an on and an off block (default 12)")
    parser.add_argument("--warmup", type=int, default=200, help="untimed training steps first (default 200)")
    parser.add_argument("--startup-rounds", type=int, default=1, help="rounds of start-up runs (default 1)")
    parser.add_argument("--skip-throughput", action="store_true", help="measure the start-up only")
    args = parser.parse_args()
    label = f"{args.env} [{args.preset}, sbx, {args.strategy}], one thread"
    if not args.skip_throughput:
        limit_jax_threads(1)
        result = throughput(args.env, args.preset, args.strategy, args.block, args.rounds, args.warmup)
        steps = result["steps_per_s"]
        low, high = result["ratio_range"]
        print(f"{label}: {args.rounds} rounds of {args.block} training steps a side")
        print(
            f"env steps/s  speed-ups on {steps['on']:.2f}  off {steps['off']:.2f}  "
            f"ratio {result['ratio']:.3f} (median of rounds {result['ratio_median']:.3f}, "
            f"range {low:.3f}-{high:.3f})"
        )
        predict = result["predict_us"]
        print(
            f"predict (stochastic) us/call  on {predict['on']:.0f}  off {predict['off']:.0f}  "
            f"saved {(predict['off'] - predict['on']) / 1000:.2f} ms/step"
        )
        print(
            f"left unchanged, us/step: 4 .item() reads {result['items_us']:.1f}, "
            f"3 Module.__setattr__ writes {result['setattr_us']:.1f}"
        )
    if args.startup_rounds:
        runs = startup(args.env, args.preset, args.strategy, args.startup_rounds)
        print(f"start-up: ppb train of learning_starts + 50 steps, {args.startup_rounds} round(s)")
        for side, name in (("cold", "cache cold"), ("warm", "cache warm"), ("off", "cache off")):
            wall = statistics.median(run["wall_s"] for run in runs[side])
            training = statistics.median(run["training_s"] for run in runs[side])
            print(
                f"{name:11s} process {wall:6.1f} s  (training loop {training:5.1f} s, "
                f"before it {wall - training:5.1f} s)"
            )
        cold = statistics.median(run["wall_s"] for run in runs["cold"])
        warm = statistics.median(run["wall_s"] for run in runs["warm"])
        print(f"warm cache saves {cold - warm:.1f} s a run ({cold / warm:.2f}x)")


if __name__ == "__main__":
    main()
