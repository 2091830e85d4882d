"""``ppb plot``: learning curves of training runs, seed mean with a one-std band.

Example (``python -m baselines.commands.plot`` is the same command)::

    ppb plot runs/reach_5mm_*_s* --out reach_5mm.png

Runs are grouped by env and thresholds (one panel each) and by strategy and preset (one line each).
"""

from __future__ import annotations

import argparse
import functools
import sys
from collections.abc import Sequence
from pathlib import Path

from baselines.commands import add_command, run_standalone
from baselines.errors import UserError, run_command

__all__ = ["HELP", "add_arguments", "add_figure_arguments", "main", "register", "run"]

HELP = "draw the learning curves of training runs (seed mean and one-std band)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``plot`` arguments to ``parser``."""
    parser.add_argument("run_dirs", nargs="+", metavar="RUN_DIR", help="run directories written by train")
    add_figure_arguments(parser)


def add_figure_arguments(parser: argparse.ArgumentParser) -> None:
    """Add a learning-curve figure's ``--out`` and ``--metric`` to ``parser`` (also the leaderboard's ``plot``)."""
    parser.add_argument("--out", required=True, help="output image (.png, .pdf, .svg)")
    parser.add_argument(
        "--metric",
        choices=("success_rate", "final_success_rate"),
        default="success_rate",
        help="success rate (goal reached at least once, the paper's) or final-step success rate",
    )


def _plot(args: argparse.Namespace) -> int:
    from baselines.experiments.plotting import plot_learning_curves
    from baselines.experiments.rundir import RunDir

    runs = [RunDir(path) for path in args.run_dirs]
    for run_dir in runs:
        if not run_dir.metrics_json.exists():
            raise UserError(f"{run_dir.path} has no metrics.json (not a run directory, or no evaluation yet)")
    try:
        plot_learning_curves(runs, Path(args.out), args.metric)
    except ValueError as error:
        raise UserError(str(error)) from None
    print(f"wrote {args.out}")
    return 0


#: The ``plot`` command: ``args -> exit code``.
run = functools.partial(run_command, _plot)


def register(subparsers: argparse._SubParsersAction, name: str = "plot") -> None:
    """Add this command to ``ppb`` (the ``panda_precision_bench.commands`` entry point ``plot``)."""
    add_command(subparsers, name, sys.modules[__name__])


def main(argv: Sequence[str] | None = None) -> int:
    return run_standalone(sys.modules[__name__], "python -m baselines.commands.plot", argv)


if __name__ == "__main__":
    sys.exit(main())
