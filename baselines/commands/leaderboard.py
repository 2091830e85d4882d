"""The command line of the leaderboard (its library: :mod:`baselines.experiments.leaderboard`).

Commands::

    python -m baselines.leaderboard add RUN_DIR [RUN_DIR ...] [--spec NAME] [--level 0.9] [--allow-dirty]
    python -m baselines.leaderboard verify       # recompute every row from the evidence; exit 0 iff all agree
    python -m baselines.leaderboard render       # regenerate results.csv, README.md and the figures
    python -m baselines.leaderboard summary      # the headline results, a compact Markdown table
    python -m baselines.leaderboard reproduce SPEC [SPEC ...] [--jobs 2]   # train every seed, then add
    python -m baselines.leaderboard reproduce SPEC --check [--seeds 0] [--until STEPS]  # does it reproduce here?
    python -m baselines.leaderboard plot ENTRY [ENTRY ...] --out FIG.png  # chosen entries on one panel
    python -m baselines.leaderboard seeds ENTRY [ENTRY ...] [--every 10000]  # their seeds, a Markdown table
    python -m baselines.leaderboard regroup      # move seed files to the entries their configuration names
    python -m baselines.leaderboard retire ENTRY [ENTRY ...] --why TEXT  # mark entries on other dynamics stale
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from baselines.commands.plot import add_figure_arguments
from baselines.errors import UserError, run_command
from baselines.experiments.board_lock import board_lock
from baselines.experiments.evidence import read_entries, regroup_entries
from baselines.experiments.executors import add_executor_arguments
from baselines.experiments.grid import DEFAULT_LEVEL, parse_seeds
from baselines.experiments.leaderboard.add import add_runs
from baselines.experiments.leaderboard.chosen import chosen_entries, plot_entries, what_differs
from baselines.experiments.leaderboard.render import render_outputs, summary_table
from baselines.experiments.leaderboard.reproduce import check_reproduction, reproduce
from baselines.experiments.leaderboard.verify import retire, verify
from baselines.experiments.rundir import RunDir
from baselines.experiments.seed_table import seed_table

__all__ = ["main"]


def _reproduce(board: Path, args: argparse.Namespace) -> int:
    seeds = parse_seeds(args.seeds) if args.seeds else None
    if args.check:
        report = Path(args.report) if args.report else None
        reproduced = check_reproduction(board, args.specs, Path(args.runs_root), args, seeds, args.until, report)
        print("every seed reproduces" if reproduced else "some seeds are outside the tolerance", flush=True)
        return 0 if reproduced else 1
    if args.until is not None or args.report:
        raise UserError("--until and --report go with --check")
    reproduce(board, args.specs, Path(args.runs_root), args, args.allow_dirty, seeds)
    return _updated(board)


def _add(board: Path, args: argparse.Namespace) -> int:
    runs = [RunDir(path) for path in args.run_dirs]
    entry = add_runs(board, runs, args.spec, args.level, args.allow_dirty, args.reruns)
    print(f"added to {entry.name}: seeds {' '.join(str(doc['config']['seed']) for doc in entry.seeds)}")
    return _updated(board)


def _verify(board: Path, args: argparse.Namespace) -> int:
    problems, stale = verify(board)
    n_entries = len(read_entries(board / "evidence")[0])
    if stale:
        print(f"{len(stale)} of {n_entries} entries are on other dynamics than today's envs:")
        print("\n".join(f"  stale: {line}" for line in stale))
    if problems:
        print("verify failed:\n  " + "\n  ".join(problems), file=sys.stderr)
        return 1
    print(f"verified {n_entries} entries: every row agrees with its evidence ({len(stale)} stale)")
    return 0


def _summary(board: Path, args: argparse.Namespace) -> int:
    print(summary_table(board), end="")
    return 0


def _retire(board: Path, args: argparse.Namespace) -> int:
    marked = retire(board, args.entries, args.why)
    print(f"marked stale: {', '.join(entry.name for entry in marked)}")
    return _updated(board)


def _plot(board: Path, args: argparse.Namespace) -> int:
    plot_entries(board, args.entries, Path(args.out), args.metric)
    print(f"wrote {args.out}")
    return 0


def _seeds(board: Path, args: argparse.Namespace) -> int:
    chosen = chosen_entries(board, args.entries)
    print(seed_table(chosen, args.every, labels=what_differs(chosen)[2]), end="")
    return 0


def _regroup(board: Path, args: argparse.Namespace) -> int:
    with board_lock(board):
        moves = regroup_entries(board / "evidence")
        if moves:
            render_outputs(board)
    for source, destination in moves:
        print(f"{source} -> {destination.parent.name}/")
    print(f"moved {len(moves)} seed files")
    return _updated(board) if moves else 0


def _render(board: Path, args: argparse.Namespace) -> int:
    render_outputs(board)
    return _updated(board)


def _updated(board: Path) -> int:
    """Say which files a command rewrote; exit code 0."""
    print(f"updated {board / 'results.csv'}, {board / 'README.md'} and {board / 'figures'}")
    return 0


#: Each command's function: ``(board, args) -> exit code``.
COMMANDS: dict[str, Callable[[Path, argparse.Namespace], int]] = {
    "reproduce": _reproduce,
    "add": _add,
    "verify": _verify,
    "render": _render,
    "summary": _summary,
    "retire": _retire,
    "plot": _plot,
    "seeds": _seeds,
    "regroup": _regroup,
}


def _command(args: argparse.Namespace) -> int:
    return COMMANDS[args.command](Path(args.dir), args)


DESCRIPTION = (
    "``python -m baselines.leaderboard``: results anyone can check, computed from committed per-seed evidence."
)
ENTRY_HELP = "entry directory name (or path) in DIR/evidence, or the name of the spec it was added under"


def main(argv: Sequence[str] | None = None) -> int:
    return run_command(_command, _parser().parse_args(argv))


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m baselines.leaderboard", description=DESCRIPTION)
    parser.add_argument("--dir", default="leaderboard", help="leaderboard directory (default ./leaderboard)")
    commands = parser.add_subparsers(dest="command", required=True)
    _add_reproduce_parser(commands)
    _add_add_parser(commands)
    _add_board_parsers(commands)
    return parser


def _add_reproduce_parser(commands: argparse._SubParsersAction) -> None:
    rep = commands.add_parser("reproduce", help="train the seeds of specs, then add their entries")
    rep.add_argument("specs", nargs="+", metavar="SPEC", help="spec file, or name of one in DIR/specs")
    rep.add_argument("--runs-root", default="runs/leaderboard", help="where run directories go")
    rep.add_argument(
        "--seeds", help="train only these of each spec's seeds, a range 0-2 or a list 1,2 (default: all of them)"
    )
    rep.add_argument("--allow-dirty", action="store_true", help="accept runs from a dirty or unknown commit")
    rep.add_argument(
        "--check",
        action="store_true",
        help="retrain seeds of the committed entry under RUNS_ROOT/check and report seed by seed how they agree "
        "with its evidence (exit 1 outside the tolerance); adds nothing",
    )
    rep.add_argument(
        "--until",
        type=int,
        metavar="STEPS",
        help="with --check: retrain and compare only the first STEPS env steps",
    )
    rep.add_argument("--report", metavar="FILE.md", help="with --check: also write the comparison to FILE.md")
    add_executor_arguments(rep)


def _add_add_parser(commands: argparse._SubParsersAction) -> None:
    add = commands.add_parser(
        "add",
        help="add finished runs (one configuration, one or more seeds)",
        description="Add finished runs of one configuration (one or more seeds) as a leaderboard entry. Each "
        "RUN_DIR is a directory `ppb train` wrote, holding config.json (the configuration and provenance), "
        "metrics.json with complete: true and an evaluation at every eval_freq steps up to the budget, each "
        "with its episodes' outcomes, final_model.zip, and policies/ (the actor each evaluation evaluated, as "
        "plain arrays). A run is refused, naming the run and the field, when it is incomplete, out of range, "
        "labelled inconsistently, trained on other dynamics than today's envs, from a dirty or unknown commit "
        "(unless --allow-dirty), of another configuration than the other seeds or the --spec, or when any kept "
        "policy, evaluated again on its evaluation's recorded episodes, does not give the recorded outcomes. "
        "Nothing of a run is unpickled or executed.",
    )
    add.add_argument("run_dirs", nargs="+", metavar="RUN_DIR")
    add.add_argument("--spec", default="", help="name of the spec the runs follow, checked field by field")
    add.add_argument(
        "--level",
        type=float,
        help=f"success level for sample efficiency (default: the spec's, or {DEFAULT_LEVEL})",
    )
    add.add_argument(
        "--allow-dirty", action="store_true", help="accept runs from a dirty or unknown commit (marked as such)"
    )
    add.add_argument(
        "--reruns",
        action="store_true",
        help="the runs retrain seeds the entry holds (`reproduce --check` trains such runs): each replaces its "
        "seed's evidence where every evaluation's episodes and outcomes are the held seed's to the bit, so the "
        "numbers stay and the seed gains the policies it evaluated (an older ppb train kept none); its first "
        "training is kept in provenance.rerun_of",
    )


def _add_board_parsers(commands: argparse._SubParsersAction) -> None:
    """The commands that read or rewrite the board: verify, render, summary, retire, regroup, plot, seeds."""
    commands.add_parser("verify", help="recompute every row from the evidence; exit 0 only if all agree")
    commands.add_parser("render", help="regenerate results.csv, README.md and figures/ from the evidence")
    commands.add_parser(
        "summary", help="the headline results (default backend, current entries) as a compact Markdown table"
    )
    retire_parser = commands.add_parser(
        "retire",
        help="mark entries trained on other dynamics than today's envs as stale (their own table, no comparisons)",
    )
    retire_parser.add_argument("entries", nargs="+", metavar="ENTRY", help=ENTRY_HELP)
    retire_parser.add_argument("--why", required=True, help="what their dynamics were (shown beside them)")
    commands.add_parser(
        "regroup",
        help="move seed files into the entry directories their configuration names (merging entries), then "
        "render; for evidence named by an earlier fingerprint recipe",
    )
    plot = commands.add_parser(
        "plot", help="one figure of chosen entries' learning curves (across backends, dynamics, presets)"
    )
    plot.add_argument("entries", nargs="+", metavar="ENTRY", help=ENTRY_HELP)
    add_figure_arguments(plot)
    seeds = commands.add_parser(
        "seeds", help="chosen entries seed by seed, as a Markdown table (the README's result tables)"
    )
    seeds.add_argument("entries", nargs="+", metavar="ENTRY", help=ENTRY_HELP)
    seeds.add_argument(
        "--every", type=int, help="success rate every this many env steps (default: every evaluation)"
    )


if __name__ == "__main__":
    sys.exit(main())
