"""``reproduce``: train the seeds of specs as ``ppb sweep`` trains its runs, then add them; with ``--check``,
retrain committed seeds and report how closely they agree (:mod:`baselines.experiments.agreement`)."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from itertools import zip_longest
from pathlib import Path
from typing import Any

from baselines.errors import UserError
from baselines.experiments import executors
from baselines.experiments.agreement import agreement, agreement_table, machine_text
from baselines.experiments.evidence import Entry, entry_key, evidence_from_run, read_entries
from baselines.experiments.executors import Progress, Run
from baselines.experiments.grid import Grid
from baselines.experiments.leaderboard.add import add_runs
from baselines.experiments.leaderboard.render import refuse_problems
from baselines.experiments.leaderboard.specs import load_spec, seed_spec
from baselines.experiments.provenance import dynamics, utc_now
from baselines.experiments.run_spec import RunSpec
from baselines.experiments.rundir import RunDir, atomic_write_text, run_state

__all__ = ["check_reproduction", "reproduce"]


def _seed_dir(runs_root: Path, name: str, seed: int) -> Path:
    """Where ``reproduce`` trains seed ``seed`` of spec ``name``."""
    return runs_root / name / f"seed{seed}"


def spec_run(spec: RunSpec, path: Path) -> Run:
    """The :class:`~baselines.experiments.executors.Run` that trains ``spec`` in ``path``, with the directory's
    state; :class:`UserError` if it holds another run (:func:`~baselines.experiments.rundir.run_state`)."""
    state, problem = run_state(path, spec)
    if state == "conflict":
        raise UserError(problem)
    return Run(path.absolute(), spec, state)


def _held(entries: Sequence[Entry], run: RunDir) -> bool:
    """Whether the leaderboard already holds ``run``'s seed in the entry ``run`` belongs to. A seed of the same
    spec in another entry (one made on other dynamics, say) does not count: the new run starts its own entry."""
    try:
        doc = evidence_from_run(run)
    except UserError:
        return False  # add_runs reports what is wrong with it
    key, seed = entry_key(doc), doc["config"]["seed"]
    return any(entry.key == key and seed in {d["config"]["seed"] for d in entry.seeds} for entry in entries)


def reproduce(
    board: Path,
    specs: Sequence[str],
    runs_root: Path,
    executor: argparse.Namespace,
    allow_dirty: bool,
    seeds: Sequence[int] | None = None,
) -> None:
    """Train (or resume, or reuse) every seed of every spec, or only ``seeds`` of each (every one must be among
    each spec's seeds), then add each spec's runs as an entry (a seed already in that entry is not added
    again; reproducing a stale entry's spec on today's dynamics starts a new entry beside it). ``seeds`` is how
    an entry is completed over several sittings: the seeds it lacks, a few at a time.

    Trainings are ordered seed by seed across specs (first seed of every spec, then the second, ...), so that
    an interrupted reproduction leaves comparable partial results for every spec. They run as ``ppb sweep``'s
    do, with its executor flags in ``executor`` (:func:`baselines.experiments.executors.add_executor_arguments`:
    here one thread each, output in ``<run dir>.log``, stopped with this process; or Ray Tune trials on a cluster),
    and the same command again resumes them."""
    executors.check_executor(executor)
    chosen = [(name, _seed_specs(name, spec, seeds)) for name, spec in (load_spec(board, n) for n in specs)]
    runs = [
        spec_run(spec, _seed_dir(runs_root, name, spec.seed))
        for nth in zip_longest(*(specs for _, specs in chosen))  # the n-th seed of every spec
        for (name, _), spec in zip(chosen, nth, strict=True)
        if spec is not None
    ]
    todo = [run for run in runs if run.state != "done"]
    if todo:
        jobs = "Ray Tune trials" if executor.executor == "ray" else f"{executors.jobs_at_once(executor)} at a time"
        _train(todo, f", {jobs}", executor, runs_root, Progress(todo, len(runs) - len(todo), 0, "reproduce"))
    entries, _ = read_entries(board / "evidence")
    for name, specs in chosen:
        paths = (RunDir(_seed_dir(runs_root, name, spec.seed)) for spec in specs)
        if held := [run for run in paths if not _held(entries, run)]:
            entry = add_runs(board, held, name, None, allow_dirty)
            print(f"added {name}: seeds {' '.join(str(d['config']['seed']) for d in entry.seeds)}")


def _seed_specs(name: str, spec: Grid, seeds: Sequence[int] | None) -> list[RunSpec]:
    """The runs of spec ``name`` with ``seeds`` (default: all), each of which it must have."""
    if seeds is None:
        return list(spec.runs)
    if missing := [seed for seed in seeds if seed not in spec.seeds]:
        raise UserError(
            f"spec {name} has no seed {', '.join(map(str, missing))} "
            f"(its seeds: {', '.join(map(str, spec.seeds))})"
        )
    return [run for run in spec.runs if run.seed in seeds]


def _train(
    todo: Sequence[Run], how: str, executor: argparse.Namespace, runs_root: Path, progress: Progress
) -> None:
    """Say what is trained (and ``how``: ", 2 at a time"), and train it as ``ppb sweep`` does;
    :class:`UserError` naming the runs that failed."""
    print(f"{len(todo)} runs to train{how} (each logs to <run dir>.log):", flush=True)
    print("\n".join(f"  {run.path}" for run in todo), flush=True)
    failed = executors.train_runs(todo, executor, runs_root, progress)
    if failed:
        raise UserError("training failed for " + ", ".join(f"{path} ({why})" for path, why in failed.items()))


def _committed_entry(board: Path, name: str, spec: Grid) -> Entry:
    """The current entry that spec ``name`` added, on today's dynamics (:class:`UserError` if there is none)."""
    entries, problems = read_entries(board / "evidence")
    refuse_problems(problems)
    today = dynamics(spec.envs[0])["dynamics_fingerprint"]
    found = [e for e in entries if e.spec == name and not e.stale and e.key["dynamics_fingerprint"] == today]
    if not found:
        raise UserError(f"spec {name}: the leaderboard has no entry of it on today's dynamics to check against")
    return found[0]


def check_reproduction(
    board: Path,
    specs: Sequence[str],
    runs_root: Path,
    executor: argparse.Namespace,
    seeds: Sequence[int] | None = None,
    until: int | None = None,
    report: Path | None = None,
) -> bool:
    """Retrain seeds of each spec's committed entry (``seeds``, else all of its seeds; the first ``until``
    env steps of each, else the whole budget) under ``runs_root/check`` and print, seed by seed, how closely
    they agree with the committed evidence (:mod:`baselines.experiments.agreement`), and, with ``report``, write
    that with the machines of both sides to a Markdown file. Nothing is added to the leaderboard. True where every
    seed is within :data:`~baselines.experiments.agreement.TOLERANCE`."""
    executors.check_executor(executor)
    planned = [row for name in specs for row in _check_plan(board, name, runs_root, seeds, until)]
    todo = [run for *_, run in planned if run.state != "done"]
    if todo:
        _train(todo, "", executor, runs_root, Progress(todo, 0, 0, label="check"))
    ok, sections = True, []
    for name in dict.fromkeys(name for name, *_ in planned):
        agrees, section = _agreement_section(name, [row[1:] for row in planned if row[0] == name])
        ok, sections = ok and agrees, [*sections, section]
        print("\n" + section, end="")
    if report is not None:
        atomic_write_text(report, f"Checked {utc_now()[:10]} with `reproduce --check`.\n\n" + "\n".join(sections))
        print(f"wrote {report}")
    return ok


def _check_plan(
    board: Path, name: str, runs_root: Path, seeds: Sequence[int] | None, until: int | None
) -> list[tuple[str, Entry, dict[str, Any], Run]]:
    """``(spec name, entry, seed file, run)`` of each seed that ``check_reproduction`` retrains for spec
    ``name``, its run under ``runs_root/check``."""
    name, spec = load_spec(board, name)
    entry = _committed_entry(board, name, spec)
    held = {doc["config"]["seed"]: doc for doc in entry.seeds}
    chosen = sorted(held) if seeds is None else list(seeds)
    if missing := [seed for seed in chosen if seed not in held]:
        raise UserError(f"entry {entry.name} has no seed {', '.join(map(str, missing))} (it has {sorted(held)})")
    full = spec.runs[0]
    budget = full.timesteps if until is None else until
    if not 0 < budget <= full.timesteps or budget % full.eval_freq:
        raise UserError(
            f"--until {until}: must be a multiple of spec {name}'s evaluation period {full.eval_freq}, at most "
            f"its budget {full.timesteps}"
        )
    folder = runs_root / "check" / (name if until is None else f"{name}_until{until}")
    return [
        (name, entry, held[seed], spec_run(seed_spec(spec, seed).with_timesteps(budget), folder / f"seed{seed}"))
        for seed in chosen
    ]


def _agreement_section(name: str, rows: Sequence[tuple[Entry, dict[str, Any], Run]]) -> tuple[bool, str]:
    """``(every seed within the tolerance, the Markdown section)`` of spec ``name``'s retrained seeds: each
    ``(entry, committed seed file, rerun)``."""
    entry = rows[0][0]
    found = [
        agreement(
            doc["config"]["seed"],
            doc["evaluations"],
            RunDir(run.path).read_metrics()["evaluations"],
            doc["config"]["eval_freq"],
            entry.success_level,
        )
        for _, doc, run in rows
    ]
    machines = [
        f"- seed {doc['config']['seed']}: committed on {machine_text(doc['provenance']['hardware'])}; "
        f"rerun on {machine_text(RunDir(run.path).read_config_json()['hardware'])}"
        for _, doc, run in rows
    ]
    table = agreement_table(found, entry.success_level)
    section = (
        f"### `{name}` (committed / rerun)\n\nEntry `{entry.name}`.\n\n{table}\n" + "\n".join(machines) + "\n"
    )
    upgradable = [
        str(run.path)
        for (_, doc, run), found_seed in zip(rows, found, strict=True)
        if found_seed.bit_identical
        and found_seed.horizon == doc["config"]["timesteps"]
        and "policy_sha256" not in doc["evaluations"][-1]
    ]
    if upgradable:  # seeds of an older ppb train: their reruns carry the policies they evaluated
        command = f"python -m baselines.leaderboard add {' '.join(upgradable)} --spec {name} --reruns"
        section += f"\nIdentical to the bit; the evidence kept no policies: `{command}` adds the reruns'.\n"
    return not any(a.outside() for a in found), section
