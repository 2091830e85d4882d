"""``python -m baselines.leaderboard``: the results table of finished runs, and reproducing its entries.

Commands::

    python -m baselines.leaderboard reproduce SPEC [SPEC ...] [--jobs 2]   # train every seed, then add
    python -m baselines.leaderboard add RUN_DIR [RUN_DIR ...] [--level 0.9]  # entry from finished runs
    python -m baselines.leaderboard render                                # regenerate README.md

A SPEC is a JSON file (or the name of one in ``leaderboard/specs/``) stating ``env_id``, ``strategy``,
``preset``, ``distance_threshold`` (and ``rotation_threshold`` for orientation tasks), ``seeds``,
``timesteps`` and optionally ``eval_freq``, ``eval_episodes``, ``n_envs``, ``success_level`` and
``plugins`` (modules or files registering a user strategy). Entries live in ``leaderboard/results.csv``, one
row per (env, thresholds, strategy, preset, timesteps); adding an entry with the same key replaces it.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import subprocess
import sys
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from baselines.errors import UserError, run_command
from baselines.metrics import max_success_rate, mean_std_curve, steps_to_success
from baselines.provenance import utc_now
from baselines.rundir import RunDir, atomic_write_text

__all__ = ["COLUMNS", "entry_from_runs", "main", "render_readme"]

COLUMNS = (
    "env_id",
    "distance_threshold",
    "rotation_threshold",
    "strategy",
    "preset",
    "timesteps",
    "seeds",
    "eval_episodes",
    "max_success_mean",
    "max_success_std",
    "last_success_mean",
    "last_success_std",
    "success_level",
    "steps_to_level_mean_curve",
    "steps_to_level_per_seed",
    "commit",
    "date",
    "spec",
)
KEY = ("env_id", "distance_threshold", "rotation_threshold", "strategy", "preset", "timesteps")
SPEC_KEYS = {
    "env_id",
    "strategy",
    "preset",
    "distance_threshold",
    "rotation_threshold",
    "seeds",
    "timesteps",
    "eval_freq",
    "eval_episodes",
    "n_envs",
    "success_level",
    "plugins",
}
DEFAULT_LEVEL = 0.9


def _steps(value: int | None) -> str:
    return "never" if value is None else str(value)


def entry_from_runs(runs: Sequence[RunDir], level: float, spec: str = "") -> dict[str, Any]:
    """The leaderboard row of finished runs of one configuration with different seeds."""
    if not runs:
        raise UserError("an entry needs at least one run")
    configs = [run.read_config() for run in runs]
    for run, config in zip(runs, configs, strict=True):
        metrics = run.read_metrics()
        if not metrics["complete"]:
            done = metrics["evaluations"][-1]["timesteps"] if metrics["evaluations"] else 0
            raise UserError(f"{run.path} is not finished (step {done} of {config.timesteps}); resume it first")
    first = configs[0]
    fields = (
        "env_id",
        "distance_threshold",
        "rotation_threshold",
        "strategy",
        "preset",
        "timesteps",
        "eval_freq",
        "eval_episodes",
    )
    for run, config in zip(runs, configs, strict=True):
        different = [name for name in fields if getattr(config, name) != getattr(first, name)]
        if different:
            raise UserError(f"{run.path} differs from {runs[0].path} in {', '.join(different)}")
    seeds = [config.seed for config in configs]
    if len(set(seeds)) != len(seeds):
        raise UserError(f"the runs repeat seeds: {seeds}")
    curves = [run.learning_curve() for run in runs]
    max_mean, max_std = max_success_rate(curves)
    mean_curve, std_curve = mean_std_curve(curves)
    commits = sorted({run.read_config_json().get("commit", "unknown") for run in runs})
    return {
        **{name: getattr(first, name) for name in KEY},
        "seeds": " ".join(str(seed) for seed in sorted(seeds)),
        "eval_episodes": first.eval_episodes,
        "max_success_mean": round(max_mean, 4),
        "max_success_std": round(max_std, 4),
        "last_success_mean": round(float(mean_curve.success[-1]), 4),
        "last_success_std": round(float(std_curve[-1]), 4),
        "success_level": level,
        "steps_to_level_mean_curve": _steps(steps_to_success(mean_curve, level)),
        "steps_to_level_per_seed": " ".join(_steps(steps_to_success(curve, level)) for curve in curves),
        "commit": " ".join(commits),
        "date": utc_now()[:10],
        "spec": spec,
    }


def _read_rows(results: Path) -> list[dict[str, str]]:
    if not results.exists():
        return []
    with open(results, newline="", encoding="utf-8") as file:
        return list(csv.DictReader(file))


def _row_key(row: dict[str, Any]) -> tuple[str, ...]:
    return tuple("" if row[name] is None else str(row[name]) for name in KEY)


def add_entry(board: Path, entry: dict[str, Any]) -> None:
    """Insert ``entry`` into ``board/results.csv`` (replacing a row with the same key) and re-render."""
    results = board / "results.csv"
    rows = [row for row in _read_rows(results) if _row_key(row) != _row_key(entry)]
    rows.append({name: "" if entry[name] is None else entry[name] for name in COLUMNS})
    rows.sort(key=lambda row: (row["env_id"], -float(row["distance_threshold"]), row["preset"], row["strategy"]))
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(results, text.getvalue())
    _write_readme(board, rows)


def render_readme(rows: Sequence[dict[str, Any]], figures: Sequence[str] = ()) -> str:
    """``leaderboard/README.md`` for ``rows`` of ``results.csv``, linking the learning-curve ``figures``
    (file names in ``figures/``)."""
    lines = [
        "# Leaderboard",
        "",
        "TQC + HER on panda_precision_bench tasks. Generated by `python -m baselines.leaderboard` from",
        "`results.csv`; do not edit by hand.",
        "",
        "Metrics (defined in `baselines/metrics.py`): *max success* is, per seed, the maximum over the",
        "periodic evaluations of the success rate (fraction of evaluation episodes in which the goal is reached",
        "at least once), then mean ± std (population) over seeds; *last success* is the same for the last",
        "evaluation; *steps to level* is the first evaluated env-step count at which the success rate reaches",
        "the level, on the seed-mean curve and per seed (`never` if not reached within the budget). The preset",
        "names the hyperparameters (`baselines/presets.py`): results of different presets are not comparable.",
        "",
        "Reproduce an entry: `python -m baselines.leaderboard reproduce SPEC` (the spec column names a file in",
        "`leaderboard/specs/`). Add your own: train the seeds with `ppb train`, then",
        "`python -m baselines.leaderboard add RUN_DIR...`.",
        "",
        "| env | distance (m) | rotation (rad) | strategy | preset | steps | seeds | max success | last success "
        "| level | steps to level (mean curve) | per seed | commit | date | spec |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        lines.append(
            f"| {row['env_id']} | {row['distance_threshold']} | {row['rotation_threshold'] or '-'} "
            f"| {row['strategy']} | {row['preset']} | {row['timesteps']} | {row['seeds']} "
            f"| {float(row['max_success_mean']):.2f} ± {float(row['max_success_std']):.2f} "
            f"| {float(row['last_success_mean']):.2f} ± {float(row['last_success_std']):.2f} "
            f"| {row['success_level']} | {row['steps_to_level_mean_curve']} | {row['steps_to_level_per_seed']} "
            f"| {row['commit']} | {row['date']} | {row['spec'] or '-'} |"
        )
    if figures:
        lines += ["", "Learning curves (`python -m baselines.plot RUN_DIR... --out figures/NAME.png`):", ""]
        lines += [f"![{Path(name).stem}](figures/{name})" for name in figures]
    return "\n".join(lines) + "\n"


def _write_readme(board: Path, rows: Sequence[dict[str, Any]]) -> None:
    figures = sorted(path.name for path in (board / "figures").glob("*.png"))
    atomic_write_text(board / "README.md", render_readme(rows, figures))


def load_spec(board: Path, name_or_path: str) -> tuple[str, dict[str, Any]]:
    """``(name, spec)`` from a spec file path or the name of a file in ``board/specs``."""
    path = Path(name_or_path)
    if not path.is_file():
        path = board / "specs" / f"{name_or_path.removesuffix('.json')}.json"
    try:
        spec = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        known = sorted(p.stem for p in (board / "specs").glob("*.json"))
        raise UserError(f"no spec {name_or_path!r}; known specs: {', '.join(known) or 'none'}") from None
    except ValueError as error:
        raise UserError(f"spec {path} is not valid JSON ({error})") from None
    missing = {"env_id", "strategy", "preset", "distance_threshold", "seeds", "timesteps"} - spec.keys()
    unknown = spec.keys() - SPEC_KEYS
    if missing or unknown:
        raise UserError(f"spec {path}: missing keys {sorted(missing)}, unknown keys {sorted(unknown)}")
    if not spec["seeds"] or len(set(spec["seeds"])) != len(spec["seeds"]):
        raise UserError(f"spec {path}: seeds must be a non-empty list of distinct integers")
    return path.stem, spec


def _train_command(spec: dict[str, Any], seed: int, run_dir: Path, resume: bool, device: str) -> list[str]:
    command = [sys.executable, "-m", "baselines.train", "--out", str(run_dir), "--no-progress", "--device", device]
    if resume:
        return [*command, "--resume"]
    flags = {
        "--env": spec["env_id"],
        "--strategy": spec["strategy"],
        "--preset": spec["preset"],
        "--distance-threshold": spec["distance_threshold"],
        "--rotation-threshold": spec.get("rotation_threshold"),
        "--seed": seed,
        "--timesteps": spec["timesteps"],
        "--eval-freq": spec.get("eval_freq"),
        "--eval-episodes": spec.get("eval_episodes"),
        "--n-envs": spec.get("n_envs"),
    }
    for flag, value in flags.items():
        if value is not None:
            command += [flag, str(value)]
    for plugin in spec.get("plugins", []):
        command += ["--plugin", plugin]
    return command


def _run_state(run: RunDir, spec: dict[str, Any], seed: int) -> str:
    """``"new"``, ``"resume"`` or ``"done"`` for an existing or missing run directory of ``spec`` and ``seed``."""
    if not run.exists():
        return "new"
    config = run.read_config()
    wanted = {
        "env_id": spec["env_id"],
        "strategy": spec["strategy"],
        "preset": spec["preset"],
        "distance_threshold": spec["distance_threshold"],
        "seed": seed,
        "timesteps": spec["timesteps"],
    }
    different = [key for key, value in wanted.items() if getattr(config, key) != value]
    if different:
        raise UserError(f"{run.path} holds a different run ({', '.join(different)} differ); move it away")
    return "done" if run.metrics_json.exists() and run.read_metrics()["complete"] else "resume"


def reproduce(board: Path, specs: Sequence[str], runs_root: Path, jobs: int, device: str) -> None:
    """Train (or resume, or reuse) every seed of every spec, ``jobs`` trainings at a time, then add entries.

    Trainings are ordered seed by seed across specs (first seed of every spec, then the second, ...), so that
    an interrupted reproduction leaves comparable partial results for every spec."""
    loaded = [load_spec(board, name) for name in specs]
    tasks = []
    for position in range(max(len(spec["seeds"]) for _, spec in loaded)):
        for name, spec in loaded:
            if position >= len(spec["seeds"]):
                continue
            seed = spec["seeds"][position]
            run = RunDir(runs_root / name / f"seed{seed}")
            state = _run_state(run, spec, seed)
            if state != "done":
                tasks.append((run, _train_command(spec, seed, run.path, state == "resume", device)))

    def train(task: tuple[RunDir, list[str]]) -> tuple[RunDir, int]:
        run, command = task
        log = run.path.with_suffix(".log")
        log.parent.mkdir(parents=True, exist_ok=True)
        print(f"training {run.path} (log {log})", flush=True)
        with open(log, "a", encoding="utf-8") as file:
            return run, subprocess.run(command, stdout=file, stderr=subprocess.STDOUT, check=False).returncode

    with ThreadPoolExecutor(max_workers=jobs) as pool:
        failed = [run.path for run, code in pool.map(train, tasks) if code != 0]
    if failed:
        raise UserError(
            "training failed for " + ", ".join(f"{path} (see {path.with_suffix('.log')})" for path in failed)
        )
    for name, spec in loaded:
        runs = [RunDir(runs_root / name / f"seed{seed}") for seed in spec["seeds"]]
        entry = entry_from_runs(runs, spec.get("success_level", DEFAULT_LEVEL), spec=name)
        add_entry(board, entry)
        print(f"added {name}: max success {entry['max_success_mean']:.2f} ± {entry['max_success_std']:.2f}")


def _command(args: argparse.Namespace) -> int:
    board = Path(args.dir)
    if args.command == "reproduce":
        reproduce(board, args.specs, Path(args.runs_root), args.jobs, args.device)
    elif args.command == "add":
        entry = entry_from_runs([RunDir(path) for path in args.run_dirs], args.level, spec=args.spec)
        add_entry(board, entry)
        print(
            f"added {entry['env_id']} {entry['strategy']} [{entry['preset']}]: max success "
            f"{entry['max_success_mean']:.2f} ± {entry['max_success_std']:.2f}"
        )
    else:
        _write_readme(board, _read_rows(board / "results.csv"))
    print(f"updated {board / 'README.md'}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    from panda_precision_bench.cli import positive_int

    parser = argparse.ArgumentParser(prog="python -m baselines.leaderboard", description=__doc__.splitlines()[0])
    parser.add_argument("--dir", default="leaderboard", help="leaderboard directory (default ./leaderboard)")
    commands = parser.add_subparsers(dest="command", required=True)
    rep = commands.add_parser("reproduce", help="train the seeds of specs, then add their entries")
    rep.add_argument("specs", nargs="+", metavar="SPEC", help="spec file, or name of one in DIR/specs")
    rep.add_argument("--runs-root", default="runs/leaderboard", help="where run directories go")
    rep.add_argument("--jobs", type=positive_int, default=1, help="trainings run at the same time (default 1)")
    rep.add_argument("--device", default="auto", help="torch device for training (default auto)")
    add = commands.add_parser("add", help="add the entry of finished runs (one config, several seeds)")
    add.add_argument("run_dirs", nargs="+", metavar="RUN_DIR")
    add.add_argument("--level", type=float, default=DEFAULT_LEVEL, help="success level for sample efficiency")
    add.add_argument("--spec", default="", help="name of the spec the runs follow, if any")
    commands.add_parser("render", help="regenerate README.md from results.csv")
    return run_command(_command, parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
