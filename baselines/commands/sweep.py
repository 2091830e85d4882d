"""``ppb sweep`` / ``python -m baselines.sweep``: train a grid of runs (envs x strategies x thresholds x seeds).

Every run is an ordinary run directory ``OUT/<env>/<strategy>/d<threshold>/seed<seed>``, trained by
``python -m baselines.commands.train`` (``ppb train``) with its output in ``<run dir>.log``. Running the same
command again skips the finished runs and resumes the interrupted ones from their last checkpoint.

Example::

    ppb sweep --envs PandaReach-v0,PandaPush-v0 --strategies future,next_future --seeds 0-4 \\
        --thresholds 0.05,0.02 --preset small --timesteps 20000 --eval-freq 1000 --out runs/sweep
    ppb sweep --grid leaderboard/grids/paper.json --out runs/paper --dry-run
    ppb sweep --grid leaderboard/grids/paper.json --out runs/paper --executor ray --address auto \\
        --gpus-per-trial 0.25
"""

from __future__ import annotations

import argparse
import functools
import statistics
import sys
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from baselines.agent.run_settings import new_run_settings, recorded_settings
from baselines.commands import add_command, run_standalone
from baselines.errors import UserError, run_command
from baselines.experiments.executors import (
    Progress,
    Run,
    add_executor_arguments,
    check_executor,
    duration,
    jobs_at_once,
    steps_left,
    train_runs,
)
from baselines.experiments.grid import AXES, GRID_KEYS, Grid, load_grid, load_grid_file, parse_seeds
from baselines.experiments.run_spec import FIELDS, RunSpec, add_run_arguments
from baselines.experiments.rundir import RunDir, run_state

__all__ = [
    "HELP",
    "Grid",
    "Run",
    "add_arguments",
    "add_executor_arguments",
    "check_executor",
    "grid_values",
    "jobs_at_once",
    "load_grid",
    "main",
    "parse_seeds",
    "plan",
    "register",
    "run",
    "train_runs",
]

HELP = "train a grid of runs (envs x strategies x thresholds x seeds), resumable, local or Ray"


#: Rough env steps per second of one training, per preset, backend and matrix-product precision, for a grid of
#: which no run has trained yet: one quiet CPU thread of the 2-core development machine (after
#: ``learning_starts``, PandaPush-v0, ``benchmarks/train_throughput.py --threads 1``). Other machines, tasks and
#: trainings sharing cores differ; :func:`measured_rate` replaces it once runs have trained.
ROUGH_THROUGHPUT = {
    "small": {
        ("sb3", "float32"): 46.6,
        ("sb3", "bfloat16"): 46.8,
        ("sbx", "float32"): 99.9,
        ("sbx", "bfloat16"): 126.7,
    },
    "push_cpu": {
        ("sb3", "float32"): 13.0,
        ("sb3", "bfloat16"): 14.9,
        ("sbx", "float32"): 28.8,
        ("sbx", "bfloat16"): 51.4,
    },
    "paper": {
        ("sb3", "float32"): 2.5,
        ("sb3", "bfloat16"): 4.5,
        ("sbx", "float32"): 3.3,
        ("sbx", "bfloat16"): 6.8,
    },
}


def plan(grid: Grid, out: Path) -> list[Run]:
    """Every run of ``grid`` under ``out`` (``out/<env>/<strategy>/d<threshold>/seed<seed>``, in the grid's seed
    by seed order, so that an interrupted sweep leaves comparable partial results) with its state; a run
    setting the grid does not name is an existing run's own."""
    runs = []
    for spec in grid.runs:
        path = (
            out / spec.env_id / spec.strategy / f"d{spec.distance_threshold:g}" / f"seed{spec.seed}"
        ).absolute()
        spec = _with_recorded_settings(spec, RunDir(path), grid.settings)
        runs.append(Run(path, spec, *run_state(path, spec)))
    return runs


def _with_recorded_settings(spec: RunSpec, run: RunDir, named: dict[str, str]) -> RunSpec:
    """``spec`` with the settings that ``run`` records for those not ``named`` (as ``ppb train --resume``
    takes them), if it holds a readable run."""
    try:
        recorded = recorded_settings(run.read_config_json()) if run.exists() else {}
    except UserError:
        return spec  # run_state reports it
    return replace(spec, **{name: value for name, value in recorded.items() if name not in named})


def print_plan(runs: Sequence[Run], grid: Grid, jobs: int) -> None:
    """The ``--dry-run`` output: one line per run with its state, then counts, env steps and the wall time
    estimated at the grid's measured rate (:func:`measured_rate`), else a rough default, with ``jobs``
    trainings in parallel."""
    for run in runs:
        print(f"{run.state:8} {run.name}" + (f"  ({run.problem})" if run.problem else ""))
    counts = {state: sum(run.state == state for run in runs) for state in ("new", "resume", "done", "conflict")}
    left = sum(steps_left(run) for run in runs)
    print(f"{len(runs)} runs: " + ", ".join(f"{count} {state}" for state, count in counts.items()))
    print(f"env steps: {sum(run.spec.timesteps for run in runs)} in all, {left} left to train")
    rate, source = _rate(runs, grid)
    parallel = max(1, min(jobs, sum(steps_left(run) > 0 for run in runs)))
    if rate is None:
        print(f"no wall-time estimate: {source}")
    else:
        seconds = left / (rate * parallel)
        print(
            f"estimated wall time: {duration(seconds)} at {rate:.3g} env steps/s per run ({source}), "
            f"{parallel} parallel jobs"
        )


def _rate(runs: Sequence[Run], grid: Grid) -> tuple[float | None, str]:
    """``(env steps/s per run, where the number comes from)``: measured on the grid's trained runs, else the
    rough default of its preset and run settings (``None`` where there is none)."""
    measured = measured_rate(runs)
    if measured is not None:
        rate, count = measured
        return rate, f"measured: the median of {count} trained runs of this grid, evaluations included"
    settings, preset = new_run_settings(grid.settings), grid.runs[0].preset
    backend, dtype = settings["backend"], settings["matmul_dtype"]
    rate = ROUGH_THROUGHPUT.get(preset, {}).get((backend, dtype))
    if rate is None:
        return None, f"no run of this grid has trained yet, and no rough rate for preset {preset!r} on {backend}"
    where = "one quiet CPU thread of a 2-core development machine"
    return rate, f"a rough default for preset {preset}, {backend}, {dtype} products: {where}; no run trained yet"


def measured_rate(runs: Sequence[Run]) -> tuple[float, int] | None:
    """``(median env steps/s, runs)`` over the runs that have trained (done or interrupted): each one's env
    steps at its last evaluation over the wall time it records there; ``None`` where none has."""
    rates = []
    for run in runs:
        if run.state in ("done", "resume"):
            try:
                rows = RunDir(run.path).read_metrics(missing_ok=True)["evaluations"]
            except UserError:
                continue  # its state said why
            if rows and rows[-1]["timesteps"] > 0 and rows[-1].get("wall_time_s", 0) > 0:
                rates.append(rows[-1]["timesteps"] / rows[-1]["wall_time_s"])
    return (statistics.median(rates), len(rates)) if rates else None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``sweep`` flags to ``parser``."""
    grid = parser.add_argument_group("grid (flags override the --grid file's keys)")
    grid.add_argument(
        "--grid", metavar="FILE", help="JSON file with the grid's keys, e.g. leaderboard/grids/*.json"
    )
    grid.add_argument("--envs", help="comma-separated task ids")
    grid.add_argument("--strategies", help="comma-separated HER strategies")
    grid.add_argument("--seeds", help="seeds: a range 0-9 or a list 0,3,5")
    grid.add_argument(
        "--thresholds", help="comma-separated success distance thresholds in m (default: each task's own)"
    )
    add_run_arguments(grid, FIELDS - set(AXES.values()))
    parser.add_argument("--out", required=True, help="root directory of the run directories")
    parser.add_argument(
        "--dry-run", action="store_true", help="print the runs, their states and the cost; train none"
    )
    add_executor_arguments(parser)


def grid_values(args: argparse.Namespace) -> dict[str, Any]:
    """The grid file's keys (if any) overridden by the flags that were given."""
    values = load_grid_file(args.grid) if args.grid else {}
    for key in GRID_KEYS:
        if getattr(args, key, None) is not None:
            values[key] = getattr(args, key)
    return values


def report(runs: Sequence[Run], failed: dict[Path, str]) -> int:
    """Print the summary and the failed runs with their problems; the exit code (1 if any failed)."""
    done = sum(run.state == "done" for run in runs)
    print(
        f"sweep: {len(runs)} runs: {done} already done, {len(runs) - done - len(failed)} trained now, "
        f"{len(failed)} failed"
    )
    for path, problem in failed.items():
        print(f"failed: {path}: {problem}", file=sys.stderr)
    return 1 if failed else 0


def _sweep(args: argparse.Namespace) -> int:
    grid = load_grid(grid_values(args))
    check_executor(args, training=not args.dry_run)
    out = Path(args.out)
    runs = plan(grid, out)
    if args.dry_run:
        print_plan(runs, grid, jobs_at_once(args))
        return 0
    failed = {run.path: run.problem for run in runs if run.state == "conflict"}
    todo = [run for run in runs if run.state in ("new", "resume")]
    progress = Progress(todo, sum(run.state == "done" for run in runs), len(failed))
    progress.update(0, 0, 0)
    if todo:
        failed.update(train_runs(todo, args, out, progress))
    return report(runs, failed)


#: The ``sweep`` command: ``args -> exit code``.
run = functools.partial(run_command, _sweep)


def register(subparsers: argparse._SubParsersAction, name: str = "sweep") -> None:
    """Add this command to ``ppb`` (the ``panda_precision_bench.commands`` entry point ``sweep``)."""
    add_command(subparsers, name, sys.modules[__name__])


def main(argv: Sequence[str] | None = None) -> int:
    return run_standalone(sys.modules[__name__], "python -m baselines.sweep", argv)


if __name__ == "__main__":
    sys.exit(main())
