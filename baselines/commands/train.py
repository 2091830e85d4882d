"""``ppb train``: train a TQC + HER agent into a run directory.

Example (``python -m baselines.commands.train`` is the same command)::

    ppb train --env PandaReach-v0 --strategy next_future --distance-threshold 0.01 \\
        --preset small --seed 0 --timesteps 10000 --out runs/reach_1cm_nf_s0
    ppb train --out runs/reach_1cm_nf_s0 --resume            # continue a killed run
    ppb train --out runs/reach_1cm_nf_s0 --resume --timesteps 20000   # extend it
    ppb train --backend sbx --env PandaReach-v0 --timesteps 10000 --out runs/reach_sbx   # Stable Baselines Jax
"""

from __future__ import annotations

import argparse
import functools
import shlex
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING

from baselines.agent.allocator import MALLOC_CHOICES, apply_malloc
from baselines.agent.run_settings import recorded_settings
from baselines.commands import add_command, run_standalone
from baselines.errors import UserError, run_command
from baselines.experiments.run_spec import FIELDS, RunSpec, absolute_plugin, add_run_arguments
from panda_precision_bench.arguments import positive_int

if TYPE_CHECKING:  # imported lazily at run time, so that building the parser stays fast
    from baselines.experiments.rundir import RunDir

__all__ = ["HELP", "add_arguments", "main", "register", "run"]

HELP = "train a TQC + HER agent (checkpoints, evaluation, --resume)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``train`` flags to ``parser``: one per RunSpec field (with --resume each defaults to the run's
    value), then where and how to train."""
    add_run_arguments(parser, FIELDS)
    parser.add_argument("--out", required=True, help="run directory")
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue the run in --out from its last checkpoint (run flags default to the run's; "
        "--timesteps may extend it)",
    )
    parser.add_argument(
        "--device",
        default="auto",
        help="torch device: auto, cpu, cuda (default auto); the sbx backend uses jax's default device",
    )
    parser.add_argument(
        "--torch-threads",
        type=positive_int,
        default=1,
        help="CPU threads of torch, or of XLA with --backend sbx (default 1: trainings sharing a few cores slow "
        "down badly with more)",
    )
    parser.add_argument(
        "--malloc",
        choices=MALLOC_CHOICES,
        default="reuse",
        help="reuse (default): keep freed heap memory mapped between gradient steps (glibc; sbx's steps ran "
        "1.4x faster, same results: baselines/agent/allocator.py); default: glibc's own behaviour",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _new_spec(args: argparse.Namespace) -> RunSpec:
    """The RunSpec of a new run from the flags, validated; :class:`UserError` for a bad combination."""
    if args.env_id is None or args.timesteps is None:
        raise UserError("a new run needs --env and --timesteps (or pass --resume to continue the run in --out)")
    return RunSpec.build(**{name: getattr(args, name) for name in FIELDS})


def _check_resume_flags(args: argparse.Namespace, run_dir: RunDir) -> None:
    """With --resume, run-defining flags may only repeat the run's values (``--timesteps`` may change)."""
    have = run_dir.read_config()
    given = {name: getattr(args, name) for name in FIELDS - {"timesteps"}}
    if args.plugins:
        given["plugins"] = tuple(absolute_plugin(plugin) for plugin in args.plugins)
    for name, value in given.items():
        if value is not None and value != getattr(have, name):
            raise UserError(
                f"--resume: the run in {run_dir.path} has {name}={getattr(have, name)!r}, not {value!r}"
            )


def _train(args: argparse.Namespace) -> int:
    from baselines.experiments.rundir import RunDir

    run_dir = RunDir(args.out)
    if args.resume:
        if not run_dir.exists():
            raise UserError(f"--resume: {run_dir.path} holds no run (no config.json)")
        _check_resume_flags(args, run_dir)
        backend = recorded_settings(run_dir.read_config_json())["backend"]
    else:
        spec = _new_spec(args)
        backend = spec.backend

    import torch

    from baselines.agent import learner
    from baselines.experiments import training

    apply_malloc(args.malloc)  # before the model's buffers are allocated
    torch.set_num_threads(args.torch_threads)
    if backend == "sbx":  # before jax's backend starts (at its first computation)
        learner.limit_jax_threads(args.torch_threads)

    try:
        if args.resume:
            config = training.resume(run_dir, args.timesteps, args.device, progress=not args.no_progress)
        else:
            config = spec
            training.start(spec, run_dir, args.device, progress=not args.no_progress, settings=spec.settings)
    except KeyboardInterrupt as interrupt:  # Ctrl-C: report on a line of its own, then exit as SIGINT would
        step = interrupt.step if isinstance(interrupt, training.Interrupted) else None
        print(_interrupted_report(args.out, run_dir, step), file=sys.stderr)
        return 130
    rows = run_dir.read_metrics()["evaluations"]
    best = max(rows, key=lambda row: row["success_rate"])
    print(
        f"{config.env_id} {config.strategy} [{config.preset}] seed {config.seed}: {rows[-1]['timesteps']} steps, "
        f"final success {rows[-1]['success_rate']:.2f}, max success {best['success_rate']:.2f} "
        f"(step {best['timesteps']}); metrics in {run_dir.metrics_csv}"
    )
    return 0


def _interrupted_report(out: str, run_dir: RunDir, step: int | None) -> str:
    """What a Ctrl-C kept and lost, and the command that continues the run (``step``: the step it reached,
    ``None`` if it came outside training)."""
    from baselines.experiments.training import checkpoint_step

    if not run_dir.exists():
        return "interrupted before the run was created: nothing was kept"
    kept = checkpoint_step(run_dir)
    lines = [f"interrupted at step {step}" if step is not None else "interrupted"]
    if kept is None:
        lines.append("kept: nothing (no checkpoint yet); --resume starts the run again")
    else:
        lines.append(f"kept: the checkpoint at step {kept} in {run_dir.checkpoints}")
        if step is not None:
            lost = step - kept
            lines.append(f"lost: the {lost} step(s) since that checkpoint" if lost else "lost: nothing")
    lines.append(f"to continue: ppb train --out {shlex.quote(out)} --resume")
    return "\n".join(lines)


#: The ``train`` command: ``args -> exit code``.
run = functools.partial(run_command, _train)


def register(subparsers: argparse._SubParsersAction, name: str = "train") -> None:
    """Add this command to ``ppb`` (the ``panda_precision_bench.commands`` entry point ``train``)."""
    add_command(subparsers, name, sys.modules[__name__])


def main(argv: Sequence[str] | None = None) -> int:
    return run_standalone(sys.modules[__name__], "python -m baselines.commands.train", argv)


if __name__ == "__main__":
    sys.exit(main())
