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
import math
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from baselines.allocator import MALLOC_CHOICES, apply_malloc
from baselines.commands import add_command, run_standalone
from baselines.errors import UserError, run_command
from baselines.run_settings import (
    BACKENDS,
    DEFAULT_BACKEND,
    DEFAULT_NETWORK_INIT,
    MATMUL_DTYPES,
    NETWORK_INITS,
    SETTINGS,
    new_run_settings,
    recorded_settings,
)
from panda_precision_bench.arguments import positive_float, positive_int

if TYPE_CHECKING:  # imported lazily at run time, so that building the parser stays fast
    from baselines.rundir import RunConfig, RunDir

__all__ = ["HELP", "add_arguments", "main", "register", "run"]

HELP = "train a TQC + HER agent (checkpoints, evaluation, --resume)"

#: Defaults of the run-defining flags, used for new runs; with --resume these flags default to the run's values.
DEFAULTS = {
    "strategy": "next_future",
    "preset": "small",
    "seed": 0,
    "eval_freq": 1000,
    "eval_episodes": 20,
    "n_envs": 1,
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``train`` flags to ``parser``."""
    parser.add_argument("--env", dest="env_id", help="task id, e.g. PandaReach-v0 (required for a new run)")
    parser.add_argument("--strategy", help=f"registered HER strategy (default {DEFAULTS['strategy']})")
    parser.add_argument(
        "--preset",
        help=f"preset of baselines/presets.py: paper, small, push_cpu (default: {DEFAULTS['preset']})",
    )
    parser.add_argument(
        "--distance-threshold", type=positive_float, help="success distance threshold in m (default: the task's)"
    )
    parser.add_argument(
        "--rotation-threshold", type=positive_float, help="success rotation threshold in rad (default: the task's)"
    )
    parser.add_argument("--seed", type=int, help=f"random seed (default {DEFAULTS['seed']})")
    parser.add_argument("--timesteps", type=positive_int, help="total env steps (required for a new run)")
    parser.add_argument("--out", required=True, help="run directory")
    parser.add_argument(
        "--eval-freq",
        type=positive_int,
        help=f"env steps between evaluations and checkpoints, rounded up to whole episodes of all envs "
        f"(default {DEFAULTS['eval_freq']})",
    )
    parser.add_argument(
        "--eval-episodes", type=positive_int, help=f"episodes per evaluation (default {DEFAULTS['eval_episodes']})"
    )
    parser.add_argument(
        "--n-envs", type=positive_int, help=f"parallel training envs (default {DEFAULTS['n_envs']})"
    )
    parser.add_argument(
        "--plugin",
        action="append",
        dest="plugins",
        metavar="MODULE_OR_FILE",
        help="module name or .py file registering extra HER strategies (repeatable)",
    )
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue the run in --out from its last checkpoint (run flags default to the run's; "
        "--timesteps may extend it)",
    )
    parser.add_argument(
        "--backend",
        choices=BACKENDS,
        help=f"training backend of a new run: sbx (Jax, sbx.TQC) or sb3 (PyTorch, sb3_contrib.TQC, the paper's "
        f"reference); default {DEFAULT_BACKEND}; with --resume the run's own",
    )
    parser.add_argument(
        "--matmul-dtype",
        choices=MATMUL_DTYPES,
        help="matrix-product precision of a new run's gradient steps: float32 (default) or bfloat16 (mixed "
        "precision, float32 weights and losses; either backend); with --resume the run's own",
    )
    parser.add_argument(
        "--network-init",
        choices=NETWORK_INITS,
        help=f"initialisation of a new run's networks: torch (PyTorch's nn.Linear, what sb3 uses) or flax (sbx "
        f"only: flax's nn.Dense, LeCun-normal kernels and zero biases); default {DEFAULT_NETWORK_INIT}; with "
        "--resume the run's own",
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
        "1.4x faster, same results: baselines/allocator.py); default: glibc's own behaviour",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _new_config(args: argparse.Namespace) -> RunConfig:
    """The RunConfig of a new run from the flags, validated; :class:`UserError` for a bad combination."""
    from baselines.envs import task_spec, threshold_kwargs
    from baselines.presets import get_preset
    from baselines.rundir import RunConfig
    from baselines.strategies import get_strategy, load_plugins

    if args.env_id is None or args.timesteps is None:
        raise UserError("a new run needs --env and --timesteps (or pass --resume to continue the run in --out)")
    values = {
        key: default if getattr(args, key) is None else getattr(args, key) for key, default in DEFAULTS.items()
    }
    plugins = tuple(args.plugins or ())
    try:
        load_plugins(plugins)
        get_strategy(values["strategy"])
        get_preset(values["preset"])
    except ValueError as error:
        raise UserError(str(error)) from None
    spec = task_spec(args.env_id)
    distance = spec.distance_threshold if args.distance_threshold is None else args.distance_threshold
    rotation = spec.rotation_threshold if args.rotation_threshold is None else args.rotation_threshold
    threshold_kwargs(args.env_id, distance, rotation)
    if args.timesteps % values["n_envs"]:
        raise UserError(f"--timesteps ({args.timesteps}) must be a multiple of --n-envs ({values['n_envs']})")
    episode_steps = values["n_envs"] * spec.max_episode_steps
    eval_freq = math.ceil(values["eval_freq"] / episode_steps) * episode_steps
    if eval_freq != values["eval_freq"]:
        print(f"note: --eval-freq rounded up to {eval_freq} (whole episodes of all envs)", file=sys.stderr)
    return RunConfig(
        env_id=args.env_id,
        strategy=values["strategy"],
        preset=values["preset"],
        distance_threshold=distance,
        rotation_threshold=rotation,
        seed=values["seed"],
        timesteps=args.timesteps,
        eval_freq=eval_freq,
        eval_episodes=values["eval_episodes"],
        n_envs=values["n_envs"],
        plugins=tuple(_absolute(plugin) for plugin in plugins),
    )


def _absolute(plugin: str) -> str:
    """Plugin files are recorded with absolute paths, so the run can be resumed or evaluated from anywhere."""
    return str(Path(plugin).resolve()) if plugin.endswith(".py") else plugin


def _check_resume_flags(args: argparse.Namespace, run_dir: RunDir) -> None:
    """With --resume, run-defining flags may only repeat the run's values."""
    config = {**run_dir.read_config().to_json(), **recorded_settings(run_dir.read_config_json())}
    keys = (*DEFAULTS, "env_id", "distance_threshold", "rotation_threshold", *SETTINGS)
    given = {key: getattr(args, key) for key in keys}
    if args.plugins:
        given["plugins"] = [_absolute(plugin) for plugin in args.plugins]
    for key, value in given.items():
        if value is not None and value != config[key]:
            raise UserError(f"--resume: the run in {run_dir.path} has {key}={config[key]!r}, not {value!r}")


def _train(args: argparse.Namespace) -> int:
    from baselines.rundir import RunDir

    run_dir = RunDir(args.out)
    if args.resume:
        if not run_dir.exists():
            raise UserError(f"--resume: {run_dir.path} holds no run (no config.json)")
        _check_resume_flags(args, run_dir)
        settings = recorded_settings(run_dir.read_config_json())
    else:
        settings = new_run_settings(vars(args))
    backend = settings["backend"]

    import torch

    from baselines import training

    apply_malloc(args.malloc)  # before the model's buffers are allocated
    torch.set_num_threads(args.torch_threads)
    if backend == "sbx":  # before jax's backend starts (at its first computation)
        training.limit_jax_threads(args.torch_threads)

    try:
        if args.resume:
            config = training.resume(run_dir, args.timesteps, args.device, progress=not args.no_progress)
        else:
            config = _new_config(args)
            training.start(
                config,
                run_dir,
                args.device,
                progress=not args.no_progress,
                settings=settings,
            )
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
    from baselines.training import checkpoint_step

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
