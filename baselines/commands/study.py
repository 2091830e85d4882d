"""``ppb study precision``: how HER strategies compare as the success threshold tightens.

A precision study is a grid (:mod:`baselines.experiments.grid`, e.g. ``leaderboard/grids/reach_precision.json``) of
one env, its strategies, thresholds and seeds, with a budget that may depend on the threshold and is the same for
every strategy. Each (strategy, threshold) point is an ordinary leaderboard spec: a spec of ``leaderboard/specs``
that trains the same runs (the same :class:`~baselines.experiments.run_spec.RunSpec` but for the seed) is reused,
with the study's seeds added to its list; otherwise the study writes one. It then trains, through the leaderboard's
``reproduce`` and so through the sweep executors (local or Ray), only the seeds that the board lacks on today's
dynamics, adds them as entries, and writes from the evidence, into ``leaderboard/studies/<grid name>/``, the
figure and the table of :mod:`baselines.experiments.study_results`.

A user's plugin strategy is compared with the committed baselines without retraining them wherever its protocol
matches: only the plugin's own strategies name the plugin in their specs. ``ppb study transfer`` evaluates the
study's finished runs at every threshold of the study, or at those of ``--at``
(:mod:`baselines.experiments.transfer`).
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from baselines.agent.run_settings import SETTINGS
from baselines.agent.strategies import get_strategy
from baselines.commands import add_command, run_standalone, sweep
from baselines.errors import UserError, run_command
from baselines.experiments import leaderboard
from baselines.experiments.evidence import Entry, read_entries
from baselines.experiments.grid import load_grid, load_grid_file, parse_seeds
from baselines.experiments.run_spec import RunSpec
from baselines.experiments.rundir import RunDir, atomic_write_json, atomic_write_text
from baselines.experiments.study_results import budget_label, cell_of, threshold_label, write_results
from panda_precision_bench.arguments import positive_int, threshold_list

__all__ = ["Study", "load_study", "main", "missing_seeds", "register", "study_specs", "write_outputs"]

HELP = "strategies across success thresholds: train what the leaderboard lacks, add it, plot and tabulate"
#: The strategy every other one is compared with.
REFERENCE = leaderboard.REFERENCE_STRATEGY


@dataclass(frozen=True)
class Study:
    """A validated precision study: ``runs`` holds the RunSpec of each (strategy, threshold) point with seed 0,
    plugins only on the strategies that plugins provide; ``thresholds`` loosest first."""

    name: str
    env_id: str
    strategies: tuple[str, ...]
    thresholds: tuple[float, ...]
    seeds: tuple[int, ...]
    runs: dict[tuple[str, float], RunSpec]

    def budget(self, threshold: float) -> int:
        return self.runs[(REFERENCE, threshold)].timesteps


def _from_plugin(strategy: str) -> bool:
    return not get_strategy(strategy).buffer_class.__module__.startswith("baselines.")


def load_study(values: dict[str, Any], name: str) -> Study:
    """Validate a study's grid keys (a file's, overridden by flags) into a :class:`Study` named ``name``;
    :class:`UserError` naming an unknown key or a bad value."""
    if values.get("thresholds") is None:
        raise UserError(f"study {name}: a precision study needs thresholds")
    grid = load_grid(values)
    if len(grid.envs) != 1:
        raise UserError(f"study {name}: one env per study, got {', '.join(grid.envs)}")
    if REFERENCE not in grid.strategies:
        raise UserError(f"study {name}: the strategies must include the reference {REFERENCE!r}")
    runs = {
        (run.strategy, run.distance_threshold): dataclasses.replace(
            run, seed=0, plugins=run.plugins if _from_plugin(run.strategy) else ()
        )
        for run in grid.runs
    }
    thresholds = tuple(sorted(grid.thresholds or (), reverse=True))
    return Study(name, grid.envs[0], grid.strategies, thresholds, grid.seeds, runs)


# -- specs -------------------------------------------------------------------------------------------------------
def spec_values(run: RunSpec, seeds: Sequence[int]) -> dict[str, Any]:
    """The spec file (a grid of one point) that trains ``run`` over ``seeds``."""
    values: dict[str, Any] = {
        "envs": run.env_id,
        "strategies": run.strategy,
        "thresholds": run.distance_threshold,
        "seeds": sorted(seeds),
        "timesteps": run.timesteps,
        "preset": run.preset,
        "eval_freq": run.eval_freq,
        "eval_episodes": run.eval_episodes,
        "n_envs": run.n_envs,
        **{name: getattr(run, name) for name in SETTINGS},
    }
    if run.plugins:
        values["plugins"] = list(run.plugins)
    return values


def new_spec_name(run: RunSpec) -> str:
    """A spec name in the leaderboard's style, e.g. ``reach_2cm_future_20k_sbx``."""
    task = run.env_id.removeprefix("Panda").split("-")[0]
    snake = "".join(f"_{c.lower()}" if c.isupper() else c for c in task).lstrip("_")
    parts = [
        snake,
        threshold_label(run.distance_threshold),
        run.strategy,
        budget_label(run.timesteps),
        run.backend,
    ]
    default = RunSpec.build(env_id=run.env_id, timesteps=1)
    parts += [getattr(run, n) for n in ("matmul_dtype", "network_init") if getattr(run, n) != getattr(default, n)]
    return "_".join(parts)


def _spec_point(values: dict[str, Any]) -> RunSpec | None:
    """The seed-0 RunSpec of a one-point spec file, ``None`` for a spec of several points."""
    grid = load_grid(values, import_plugins=False)
    if len(grid.runs) != len(grid.seeds):
        return None
    return dataclasses.replace(grid.runs[0], seed=0)


def study_specs(board: Path, study: Study, write: bool) -> list[tuple[str, RunSpec]]:
    """Per (strategy, threshold), loosest threshold first: the name of the spec that trains it, reusing the spec
    of the same runs with the most seeds, or a new one. With ``write`` the spec files that change are written
    (an existing spec with the study's seeds added to its list)."""
    existing = []
    for path in sorted((board / "specs").glob("*.json")):
        values = load_grid_file(path)
        point = _spec_point(values)
        if point is not None:
            existing.append((path, values, point))
    chosen = []
    for threshold in study.thresholds:
        for strategy in study.strategies:
            run = study.runs[(strategy, threshold)]
            same = [(path, values) for path, values, point in existing if point == run]
            if same:
                path, values = max(same, key=lambda item: (len(parse_seeds(item[1]["seeds"])), item[0].stem))
                seeds = set(parse_seeds(values["seeds"])) | set(study.seeds)
                if seeds != set(parse_seeds(values["seeds"])) and write:
                    atomic_write_json(path, {**values, "seeds": sorted(seeds)})
            else:
                path = board / "specs" / f"{new_spec_name(run)}.json"
                if path.exists():
                    raise UserError(f"{path} exists with another protocol: rename it, or give the study's spec")
                if write:
                    atomic_write_json(path, spec_values(run, study.seeds))
            chosen.append((path.stem, run))
    return chosen


def current_entries(board: Path, study: Study) -> dict[str, Entry]:
    """By spec name, the entries on the board on today's dynamics of the study's env (read once per call)."""
    from baselines.experiments.provenance import dynamics

    today = dynamics(study.env_id)["dynamics_fingerprint"]
    entries, _ = read_entries(board / "evidence")
    current = [e for e in entries if not e.stale and e.key["dynamics_fingerprint"] == today]
    return {entry.spec: entry for entry in reversed(current)}  # the first of a spec's, as sorted on disk


def missing_seeds(board: Path, study: Study, specs: Sequence[tuple[str, RunSpec]]) -> dict[str, list[int]]:
    """Per spec, the study's seeds that its current entry lacks (all of them where it has none)."""
    entries = current_entries(board, study)
    found = {}
    for name, _ in specs:
        entry = entries.get(name)
        held = set() if entry is None else {doc["config"]["seed"] for doc in entry.seeds}
        found[name] = [seed for seed in study.seeds if seed not in held]
    return found


def run_study(board: Path, study: Study, runs_root: Path, executor: argparse.Namespace, allow_dirty: bool) -> Path:
    """Write the study's specs, train the seeds the board lacks (``reproduce``), add them, write the outputs;
    the outputs' folder."""
    specs = study_specs(board, study, write=True)
    by_seeds: dict[tuple[int, ...], list[str]] = {}
    for name, seeds in missing_seeds(board, study, specs).items():
        if seeds:
            by_seeds.setdefault(tuple(seeds), []).append(name)
    for seeds, names in by_seeds.items():  # one reproduction per seed set keeps its seed-by-seed order
        leaderboard.reproduce(board, names, runs_root, executor, allow_dirty, seeds=list(seeds))
    return write_outputs(board, study, specs)


def outputs_dir(board: Path, study: Study) -> Path:
    return board / "studies" / study.name


def write_outputs(board: Path, study: Study, specs: Sequence[tuple[str, RunSpec]]) -> Path:
    """The figure and the table (markdown and CSV) of the study from the board's evidence; their folder."""
    entries = current_entries(board, study)
    cells, absent = [], []
    for name, run in specs:
        entry = entries.get(name)
        held = entry is not None and any(doc["config"]["seed"] in study.seeds for doc in entry.seeds)
        if held:
            cells.append(cell_of(entry, run.timesteps, study.seeds))
        else:
            absent.append(f"{run.strategy} at {threshold_label(run.distance_threshold)}")
    if not cells:
        raise UserError(f"study {study.name}: the leaderboard holds none of its runs yet")
    title = f"{study.env_id}: {', '.join(study.strategies)} (IQM over seeds and 95% interval)"
    note = f"\nNot on the board yet: {', '.join(absent)}.\n" if absent else ""
    out = outputs_dir(board, study)
    write_results(out, cells, REFERENCE, study.thresholds, title, note)
    return out


def readme_markers(study: Study, kind: str = "precision") -> tuple[str, str]:
    """The README markers a study's table goes between: ``study:NAME`` for the precision table,
    ``study:NAME:transfer`` for the transfer table."""
    tag = f"study:{study.name}" + ("" if kind == "precision" else f":{kind}")
    return f"<!-- BEGIN {tag} -->", f"<!-- END {tag} -->"


def paste_table(readme: Path, study: Study, board: Path, kind: str = "precision") -> None:
    """Replace the text between :func:`readme_markers` in ``readme`` (nothing, at first) by the study's
    ``KIND.md`` table, each marker on its own line."""
    begin, end = readme_markers(study, kind)
    text = readme.read_text(encoding="utf-8")
    head, _, rest = text.partition(begin)
    if not rest or end not in rest:
        raise UserError(f"{readme} has no {begin} ... {end} markers, in that order, to paste the table between")
    tail = rest.split(end, 1)[1]
    table = (outputs_dir(board, study) / f"{kind}.md").read_text(encoding="utf-8").strip()
    atomic_write_text(readme, f"{head}{begin}\n{table}\n{end}{tail}")


def write_transfer_table(
    board: Path, study: Study, runs_root: Path, episodes: int, at: Sequence[float] | None = None
) -> Path:
    """Evaluate the study's finished runs under ``runs_root`` (``reproduce``'s layout) at each threshold of ``at``
    (m; default: the study's own) into ``transfer.csv`` and ``transfer.md`` in the study's folder; the table's
    file."""
    from baselines.experiments.transfer import transfer_rows, write_transfer

    runs, absent = [], []
    for name, _ in study_specs(board, study, write=False):
        for seed in study.seeds:
            run = RunDir(runs_root / name / f"seed{seed}")
            finished = run.metrics_json.exists() and run.read_metrics()["complete"]
            (runs if finished else absent).append(run)
    if absent:
        print(f"note: {len(absent)} runs are not finished and left out, e.g. {absent[0].path}", file=sys.stderr)
    out = outputs_dir(board, study)
    thresholds = tuple(sorted(at, reverse=True)) if at else study.thresholds
    write_transfer(out, transfer_rows(runs, thresholds, episodes), thresholds)
    return out / "transfer.md"


# -- the command -------------------------------------------------------------------------------------------------
def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``ppb study``'s flags to ``parser``."""
    parser.add_argument(
        "kind",
        choices=("precision", "transfer"),
        help="precision: train what is missing, add it, write the figure and the table; transfer: evaluate the "
        "study's finished runs (in --runs-root) at every threshold of the study, or of --at",
    )
    keys = parser.add_argument_group("study (flags override the --grid file's keys)")
    keys.add_argument("--grid", metavar="FILE", help="study grid, e.g. leaderboard/grids/reach_precision.json")
    keys.add_argument("--env", dest="envs", help="the task id, e.g. PandaReach-v0")
    keys.add_argument("--strategies", help="comma-separated HER strategies, future among them")
    keys.add_argument("--thresholds", help="comma-separated success distance thresholds in m")
    keys.add_argument("--seeds", help="seeds: a range 0-4 or a list 0,3,5")
    keys.add_argument("--timesteps", help="budget of every run, or per threshold: 0.02:20000,0.002:60000")
    keys.add_argument("--preset", help="hyperparameter preset (default small)")
    keys.add_argument(
        "--plugin", action="append", dest="plugins", metavar="MODULE_OR_FILE", help="strategy plugin (repeatable)"
    )
    parser.add_argument("--board", default="leaderboard", help="leaderboard directory (default leaderboard)")
    parser.add_argument("--runs-root", default="runs/study", help="where the trainings run (default runs/study)")
    parser.add_argument("--name", help="the study's name and its outputs' folder (default: the grid file's stem)")
    parser.add_argument(
        "--dry-run", action="store_true", help="print each spec and the seeds to train; train none"
    )
    parser.add_argument(
        "--outputs-only", action="store_true", help="train nothing: write the figure and the table from the board"
    )
    parser.add_argument("--allow-dirty", action="store_true", help="add runs trained from an uncommitted tree")
    parser.add_argument(
        "--readme",
        metavar="FILE",
        help="paste the table between the file's <!-- BEGIN/END study:NAME[:transfer] --> markers",
    )
    parser.add_argument(
        "--episodes", type=positive_int, default=50, help="transfer: held-out episodes per run (default 50)"
    )
    parser.add_argument(
        "--at",
        type=threshold_list,
        metavar="THRESHOLDS",
        help="transfer: comma-separated distance thresholds in m to evaluate at (default: the study's)",
    )
    sweep.add_executor_arguments(parser)


def _timesteps(text: str) -> int | dict[str, int]:
    """``--timesteps``: ``20000`` or ``0.02:20000,0.002:60000``."""
    try:
        if ":" not in text:
            return int(text)
        return {key: int(value) for key, value in (item.split(":") for item in text.split(","))}
    except ValueError:
        raise UserError(
            f"bad --timesteps {text!r}: give steps, or THRESHOLD:STEPS pairs comma-separated"
        ) from None


def study_values(args: argparse.Namespace) -> tuple[dict[str, Any], str]:
    """The study's grid keys (the file's, overridden by the flags given) and its name."""
    values = load_grid_file(args.grid) if args.grid else {}
    for key in ("envs", "strategies", "thresholds", "seeds", "preset", "plugins"):
        if getattr(args, key) is not None:
            values[key] = getattr(args, key)
    if args.timesteps is not None:
        values["timesteps"] = _timesteps(args.timesteps)
    name = args.name or (Path(args.grid).stem if args.grid else None)
    if name is None:
        raise UserError("give the study a --name (or a --grid file, whose stem names it)")
    return values, name


def _study(args: argparse.Namespace) -> int:
    values, name = study_values(args)
    study = load_study(values, name)
    board = Path(args.board)
    if args.kind == "transfer":
        print(f"wrote {write_transfer_table(board, study, Path(args.runs_root), args.episodes, args.at)}")
        if args.readme:
            paste_table(Path(args.readme), study, board, "transfer")
    elif args.outputs_only:
        print(f"wrote {write_outputs(board, study, study_specs(board, study, write=False))}")
        if args.readme:
            paste_table(Path(args.readme), study, board)
    elif args.dry_run:
        specs = study_specs(board, study, write=False)
        for spec_name, seeds in missing_seeds(board, study, specs).items():
            print(f"{spec_name}: " + (f"train seeds {' '.join(map(str, seeds))}" if seeds else "on the board"))
    else:
        sweep.check_executor(args)
        print(f"wrote {run_study(board, study, Path(args.runs_root), args, args.allow_dirty)}")
        if args.readme:
            paste_table(Path(args.readme), study, board)
    return 0


#: The ``study`` command: ``args -> exit code``.
run = functools.partial(run_command, _study)


def register(subparsers: argparse._SubParsersAction, name: str = "study") -> None:
    """Add this command to ``ppb`` (the ``panda_precision_bench.commands`` entry point ``study``)."""
    add_command(subparsers, name, sys.modules[__name__])


def main(argv: Sequence[str] | None = None) -> int:
    return run_standalone(sys.modules[__name__], "python -m baselines.study", argv)


if __name__ == "__main__":
    sys.exit(main())
