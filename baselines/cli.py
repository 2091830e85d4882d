"""The ``train``, ``eval`` and ``sweep`` subcommands of ``ppb`` (added to its parser by
``panda_precision_bench.cli``)."""

from __future__ import annotations

import argparse

from baselines import evaluate, sweep, train

__all__ = ["add_commands"]


def add_commands(subparsers: argparse._SubParsersAction) -> None:
    """Add ``train``, ``eval`` and ``sweep`` to ``subparsers``; a parsed namespace's ``func(args)`` returns the
    exit code."""
    for name, module, help_text in (
        ("train", train, "train a TQC + HER agent (checkpoints, evaluation, --resume)"),
        ("eval", evaluate, "evaluate a trained policy at several distance thresholds (precision curve)"),
        ("sweep", sweep, "train a grid of runs (envs x strategies x thresholds x seeds), resumable, local or Ray"),
    ):
        parser = subparsers.add_parser(name, help=help_text, description=module.__doc__.split("\n\n")[0])
        module.add_arguments(parser)
        parser.set_defaults(func=module.run)
