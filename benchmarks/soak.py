"""Soak test: one process steps one env for a long time, resets included; does memory grow, does it slow down?

Random actions (seeded), episodes reset at their time limit. Every ``--window`` steps it records the process's
resident memory and the window's steps/s, and at the end prints them with the two verdicts (rates per second of
this process's CPU time, so that other jobs on the machine change them little):

* memory growth from the end of the first window to the end (goal: under 50 MB);
* steps/s of the last window against the first (goal: no slowdown beyond machine noise, 0.95 or more).

    python benchmarks/soak.py --env PandaPush-v0 --steps 1000000
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import panda_precision_bench  # noqa: F401  (registers the environments)
from panda_precision_bench.arguments import positive_int
from panda_precision_bench.registry import TASKS

MEMORY_GROWTH_LIMIT_MB = 50.0
SLOWDOWN_LIMIT = 0.95


def resident_mb() -> float:
    """Resident memory of this process now (Linux ``/proc``), else its peak (``getrusage``), in MB."""
    status = Path("/proc/self/status")
    if status.exists():
        for line in status.read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / (1024 * 1024 if sys.platform == "darwin" else 1024)


def soak(env_id: str, steps: int, window: int, seed: int) -> list[tuple[int, float, float]]:
    """(steps done, resident MB, steps/s of the window) at the end of each window."""
    env = gym.make(env_id)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    rows, started = [], time.process_time()
    with tqdm(total=steps, unit="step", desc=env_id, mininterval=1.0) as progress:
        for done in range(1, steps + 1):
            actions = rng.uniform(-1.0, 1.0, env.action_space.shape).astype(np.float32)
            _, _, terminated, truncated, _ = env.step(actions)
            if terminated or truncated:
                env.reset()
            if done % window == 0:
                now = time.process_time()
                rows.append((done, resident_mb(), window / (now - started)))
                started = now
                progress.update(window)
    env.close()
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="PandaPush-v0", choices=list(TASKS), help="env id")
    parser.add_argument("--steps", type=positive_int, default=1_000_000, help="env steps in all")
    parser.add_argument("--window", type=positive_int, default=100_000, help="steps per measurement")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.steps < 2 * args.window:
        parser.error("--steps must cover at least two --window")

    rows = soak(args.env, args.steps, args.window, args.seed)
    print(f"\n{args.env}: {args.steps} steps, resets included, random actions (seed {args.seed})\n")
    print("| steps | resident MB | steps per CPU-second in the window |")
    print("|---:|---:|---:|")
    for done, memory, rate in rows:
        print(f"| {done} | {memory:.1f} | {rate:.0f} |")
    growth = rows[-1][1] - rows[0][1]
    speed = rows[-1][2] / rows[0][2]
    print(
        f"\nmemory growth after the first window: {growth:+.1f} MB (goal: under {MEMORY_GROWTH_LIMIT_MB:.0f} MB, "
        f"{'met' if growth < MEMORY_GROWTH_LIMIT_MB else 'NOT met'})"
    )
    print(
        f"last window / first window steps/s: {speed:.2f} (goal: {SLOWDOWN_LIMIT} or more, "
        f"{'met' if speed >= SLOWDOWN_LIMIT else 'NOT met'})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
