"""Soak test: one process steps one env for a long time, resets included; does memory grow, does it slow down?

Random actions (seeded), episodes reset at their time limit. Every ``--window`` steps it records the process's
resident memory and the window's steps/s, and at the end prints them with the two verdicts (rates per second of
this process's CPU time, so that other jobs on the machine change them little):

* memory growth from the end of the first window to the end (goal: under 50 MB);
* steps/s of the last window against the first (goal: no slowdown beyond machine noise, 0.95 or more).

    python benchmarks/soak.py --env PandaPush-v0 --steps 1000000 --page docs/soak.md

``--page`` also writes the windows into the page and its record (``benchmarks/pages.py``).
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import panda_precision_bench  # noqa: F401  (registers the environments)
from panda_precision_bench.arguments import positive_int
from panda_precision_bench.registry import TASKS

sys.path.insert(0, str(Path(__file__).resolve().parent))
from pages import add_page_arguments, load_record, new_record, page_head, publish  # noqa: E402
from pages import markdown_table as table_of  # noqa: E402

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


def verdicts(rows: list[tuple[int, float, float]]) -> tuple[float, float]:
    """Memory growth from the end of the first window to the end (MB), and the last window's rate over the
    first's."""
    return rows[-1][1] - rows[0][1], rows[-1][2] / rows[0][2]


def _met(met: bool) -> str:
    return "met" if met else "NOT met"


def report(rows: list[tuple[int, float, float]]) -> str:
    """The windows as a Markdown table, then the two verdicts."""
    table = table_of(
        ["steps", "resident MB", "steps per CPU-second in the window"],
        [[done, f"{memory:.1f}", f"{rate:.0f}"] for done, memory, rate in rows],
        "rrr",
    )
    growth, speed = verdicts(rows)
    return (
        f"{table}\n\nMemory growth after the first window: {growth:+.1f} MB (goal: under "
        f"{MEMORY_GROWTH_LIMIT_MB:.0f} MB, {_met(growth < MEMORY_GROWTH_LIMIT_MB)}). Last window / first window "
        f"steps/s: {speed:.2f} (goal: {SLOWDOWN_LIMIT} or more, {_met(speed >= SLOWDOWN_LIMIT)}).\n"
    )


PAGE_TITLE = "Soak: memory and speed over a long run"

PAGE_PROSE = f"""
`benchmarks/soak.py` steps one env a million times in one process, with seeded random actions and resets at
the time limit, and records the process's resident memory and the steps per CPU-second of every window. The
goals: memory growth from the end of the first window to the end under {MEMORY_GROWTH_LIMIT_MB:.0f} MB, and
the last window at least {SLOWDOWN_LIMIT} of the first's rate (no slowdown beyond machine noise; a busy
other core moves single windows by more than that). Env speed: [speed.md](speed.md); earlier soaks:
[speed_history.md](speed_history.md#soak).
"""


def render_page(record: dict[str, Any], page: Path) -> str:
    """The whole soak page of ``record``: head, machine line, the windows and the verdicts."""
    settings = record["settings"]
    rows = [tuple(row) for row in record["results"]]
    text = page_head(record, PAGE_TITLE, PAGE_PROSE, page)
    text += (
        f"\n{settings['env']}, {settings['steps']} steps in windows of {settings['window']} (seed "
        f"{settings['seed']}):\n\n"
    )
    return text + report(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="PandaPush-v0", choices=list(TASKS), help="env id")
    parser.add_argument("--steps", type=positive_int, default=1_000_000, help="env steps in all")
    parser.add_argument("--window", type=positive_int, default=100_000, help="steps per measurement")
    parser.add_argument("--seed", type=int, default=0)
    add_page_arguments(parser, "docs/soak.md")
    args = parser.parse_args(argv)
    if args.from_record:
        if args.page is None:
            parser.error("--from-record needs --page")
        publish(args.page, load_record(args.page), render_page)
        return 0
    if args.steps < 2 * args.window:
        parser.error("--steps must cover at least two --window")

    rows = soak(args.env, args.steps, args.window, args.seed)
    print(f"\n{args.env}: {args.steps} steps, resets included, random actions (seed {args.seed})\n")
    print(report(rows))
    if args.page is not None:
        settings = {"env": args.env, "steps": args.steps, "window": args.window, "seed": args.seed}
        argv = sys.argv[1:] if argv is None else argv
        publish(
            args.page, new_record("benchmarks/soak.py", argv, settings, [list(row) for row in rows]), render_page
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
