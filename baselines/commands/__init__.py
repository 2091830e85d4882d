"""The command-line programs of the baselines: ``ppb train`` (:mod:`.train`), ``ppb eval`` (:mod:`.evaluate`)
and ``ppb plot`` (:mod:`.plot`); ``ppb sweep`` is :mod:`baselines.commands.sweep`. The library code they run is in
:mod:`baselines.experiments.training`, :mod:`baselines.agent.evaluation` and :mod:`baselines.experiments.plotting`.

Each command module has ``add_arguments(parser)``, ``run(args) -> exit code``, ``main(argv)`` (for
``python -m baselines.commands.<module>``) and ``register(subparsers, name)``, which ``ppb`` calls through the
``panda_precision_bench.commands`` entry points in pyproject.toml.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from types import ModuleType

__all__ = ["add_command", "run_standalone"]


def add_command(subparsers: argparse._SubParsersAction, name: str, module: ModuleType) -> argparse.ArgumentParser:
    """Add ``module`` (with ``HELP``, ``add_arguments`` and ``run``) to ``subparsers`` as the command ``name``; a
    parsed namespace's ``func(args)`` returns the exit code."""
    parser = subparsers.add_parser(name, help=module.HELP, description=module.__doc__.split("\n\n")[0])
    module.add_arguments(parser)
    parser.set_defaults(func=module.run)
    return parser


def run_standalone(module: ModuleType, prog: str, argv: Sequence[str] | None) -> int:
    """Run ``module``'s command as the program ``prog`` (``python -m ...``) on ``argv``; the exit code."""
    parser = argparse.ArgumentParser(prog=prog, description=module.__doc__.splitlines()[0])
    module.add_arguments(parser)
    return module.run(parser.parse_args(argv))
