"""``ppb eval``: success of a trained policy at several distance thresholds.

Example (``python -m baselines.commands.evaluate`` is the same command)::

    ppb eval runs/reach_1cm_nf_s0 --episodes 100                  # at the precision presets' thresholds
    ppb eval runs/reach_1cm_nf_s0 --thresholds 0.03,0.01,0.003    # at these

Every threshold is evaluated on the very same episodes (played once; success at each threshold is computed from
their per-step distances and angles), so a looser threshold never does worse. By default the episodes are
held-out ones, which neither training nor its evaluations saw. Writes
``precision_curve.json``, ``precision_curve.csv`` and ``precision_curve.png`` into the run directory.
"""

from __future__ import annotations

import argparse
import csv
import functools
import io
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from baselines.commands import add_command, run_standalone
from baselines.errors import UserError, run_command
from panda_precision_bench.arguments import positive_float, positive_int, threshold_list
from panda_precision_bench.precision import PRESET_DISTANCES

if TYPE_CHECKING:  # imported lazily at run time, so that building the parser stays fast
    from baselines.experiments.rundir import RunDir

__all__ = ["HELP", "add_arguments", "main", "register", "run"]

HELP = "evaluate a trained policy at several distance thresholds (precision curve)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``eval`` flags to ``parser``."""
    parser.add_argument("run_dir", metavar="DIR", help="run directory written by train")
    parser.add_argument(
        "--thresholds",
        type=threshold_list,
        default=list(PRESET_DISTANCES),
        help="comma-separated distance thresholds in m (default: the precision presets', "
        f"{','.join(f'{threshold:g}' for threshold in PRESET_DISTANCES)})",
    )
    parser.add_argument("--episodes", type=positive_int, default=50, help="episodes per threshold (default 50)")
    parser.add_argument(
        "--rotation-threshold", type=positive_float, help="rotation threshold in rad (default: the run's)"
    )
    parser.add_argument(
        "--seed",
        type=int,
        help="seed of the evaluation episodes (default: held-out episodes, run seed + 2000000, which neither "
        "training nor its evaluations saw; run seed + 1000000 gives the training evaluations' episodes)",
    )
    parser.add_argument("--device", default="auto", help="torch device (default auto)")
    parser.add_argument(
        "--overwrite", action="store_true", help="replace the run's earlier precision_curve.* (default: refuse)"
    )
    parser.add_argument(
        "--trust-model-file",
        action="store_true",
        help="for a run of an older ppb train, which kept no policies: unpickle its SB3 model file (this can run "
        "code: only for runs you made yourself)",
    )


def _model(run_dir: RunDir, device: str, trusted: bool) -> tuple[Any, Path]:
    """The run's latest policy for prediction, and the file it came from. The policy the run kept at its last
    evaluation is plain arrays, loaded into an agent built from the run's configuration: nothing in the run is
    unpickled or executed. A run from before policies were kept has only SB3 model files, which are pickles
    and are loaded (with the run's plugins) only where ``trusted`` (``--trust-model-file``) says the run is
    the user's own."""
    from baselines.agent.learner import load_policy
    from baselines.agent.run_settings import recorded_settings
    from baselines.agent.strategies import load_plugins
    from baselines.experiments.transfer import kept_model

    config = run_dir.read_config()
    settings = recorded_settings(run_dir.read_config_json())
    kept = kept_model(run_dir, device)
    if kept is not None:
        if not run_dir.final_model.exists():
            print(f"note: the run is not finished; evaluating its policy of {kept[1].stem}", file=sys.stderr)
        return kept
    if not trusted:
        raise UserError(
            f"{run_dir.path} kept no policies (a run of an older ppb train): evaluating it means unpickling its "
            "SB3 model file, which can run code; pass --trust-model-file for a run you made yourself"
        )
    try:
        load_plugins(config.plugins)
    except ValueError as error:
        raise UserError(str(error)) from None
    if run_dir.final_model.exists():
        return load_policy(run_dir.final_model, device, settings["backend"]), run_dir.final_model
    checkpoint = run_dir.latest_checkpoint()
    if checkpoint is None:
        raise UserError(f"{run_dir.path} has neither a final model nor a checkpoint")
    print(f"note: the run is not finished; evaluating its checkpoint {checkpoint.name}", file=sys.stderr)
    return load_policy(checkpoint / "model.zip", device, settings["backend"]), checkpoint / "model.zip"


def _evaluate(args: argparse.Namespace) -> int:
    from baselines.agent.evaluation import EVAL_SEED_OFFSET, HELD_OUT_SEED_OFFSET, precision_curve
    from baselines.experiments.plotting import plot_precision_curve
    from baselines.experiments.rundir import RunDir, atomic_write_json, atomic_write_text

    run_dir = RunDir(args.run_dir)
    config = run_dir.read_config()
    earlier = sorted(path.name for path in run_dir.path.glob("precision_curve.*"))
    if earlier and not args.overwrite:
        raise UserError(
            f"{run_dir.path} already holds {', '.join(earlier)} of an earlier evaluation: pass --overwrite to "
            "replace them, or move them away"
        )
    model, policy = _model(run_dir, args.device, args.trust_model_file)
    rotation = config.rotation_threshold if args.rotation_threshold is None else args.rotation_threshold
    seed = config.seed + HELD_OUT_SEED_OFFSET if args.seed is None else args.seed
    training_seed = config.seed + EVAL_SEED_OFFSET
    if args.seed is None:
        print(
            f"evaluating on held-out episodes (seed {seed}); the run's own evaluations used seed {training_seed}"
        )
    elif seed == training_seed:
        print(f"evaluating on the run's own evaluation episodes (seed {seed}), not held-out ones")
    else:
        print(f"evaluating on episodes of seed {seed}")
    curve = precision_curve(model, config.env_id, args.thresholds, rotation, args.episodes, seed)

    title = (
        f"{config.env_id} {config.strategy} [{config.preset}] trained at {config.distance_threshold:g} m, "
        f"seed {config.seed}, {model.num_timesteps} steps"
    )
    rows = [
        {"distance_threshold": threshold, "rotation_threshold": rotation, **result.as_dict()}
        for threshold, result in curve
    ]
    atomic_write_json(
        run_dir.path / "precision_curve.json",
        {"config": config.to_json(), "policy": str(policy), "eval_seed": seed, "title": title, "results": rows},
    )
    text = io.StringIO()
    identity = {
        **{key: value for key, value in config.identity().items() if key not in rows[0]},
        "trained_distance_threshold": config.distance_threshold,
    }
    summary = [key for key in rows[0] if key != "outcomes"]  # per-episode outcomes stay in the JSON
    writer = csv.DictWriter(text, fieldnames=[*identity, *summary], lineterminator="\n", extrasaction="ignore")
    writer.writeheader()
    writer.writerows({**identity, **row} for row in rows)
    atomic_write_text(run_dir.path / "precision_curve.csv", text.getvalue())
    plot_precision_curve(curve, title, run_dir.path / "precision_curve.png")

    print(title)
    print(f"{'threshold (m)':>14} {'success rate':>13} {'final-step success':>19} {'episodes':>9}")
    for threshold, result in curve:
        print(
            f"{threshold:>14g} {result.success_rate:>13.3f} {result.final_success_rate:>19.3f} "
            f"{result.episodes:>9}"
        )
    print(f"wrote {run_dir.path / 'precision_curve.csv'}, .json and .png")
    return 0


#: The ``eval`` command: ``args -> exit code``.
run = functools.partial(run_command, _evaluate)


def register(subparsers: argparse._SubParsersAction, name: str = "eval") -> None:
    """Add this command to ``ppb`` (the ``panda_precision_bench.commands`` entry point ``eval``)."""
    add_command(subparsers, name, sys.modules[__name__])


def main(argv: Sequence[str] | None = None) -> int:
    return run_standalone(sys.modules[__name__], "python -m baselines.commands.evaluate", argv)


if __name__ == "__main__":
    sys.exit(main())
