"""``add``: the checks a finished run passes before its evidence joins an entry, including evaluating every
policy it kept again on its recorded episodes, and writing the evidence."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from baselines.agent.evaluation import evaluate, make_eval_env
from baselines.agent.learner import build_policy
from baselines.agent.run_settings import recorded_settings
from baselines.errors import UserError
from baselines.experiments.agreement import differing_field
from baselines.experiments.board_lock import board_lock
from baselines.experiments.evidence import (
    Entry,
    commit_fields,
    entry_key,
    entry_name,
    evidence_from_run,
    read_entries,
    write_entry,
)
from baselines.experiments.evidence_checks import check_evidence
from baselines.experiments.grid import DEFAULT_LEVEL, Grid
from baselines.experiments.kept_policy import load_policy_arrays, policy_digest, read_policy
from baselines.experiments.leaderboard.render import render_outputs
from baselines.experiments.leaderboard.specs import load_spec, spec_mismatches
from baselines.experiments.leaderboard.table import is_dirty
from baselines.experiments.provenance import dynamics
from baselines.experiments.run_spec import RunSpec
from baselines.experiments.rundir import RunDir

__all__ = ["add_runs", "rerun_problems", "validate_runs"]


def _reevaluate(run: RunDir, doc: dict[str, Any], device: str) -> list[str]:
    """Every evaluation of the run again, each with the policy it kept (:mod:`baselines.experiments.kept_policy`,
    plain arrays loaded into an agent built from the validated configuration: nothing of the run is unpickled), on
    its recorded episodes; the problems where a kept policy is missing, is not the one recorded, or gives
    other outcomes than the record."""
    evaluations = doc["evaluations"]
    if "policy_sha256" not in evaluations[0]:
        return [f"{run.path}: evaluations: no kept policies (a run of an older ppb train): retrain it to add it"]
    config = RunSpec.from_json({**doc["config"], **recorded_settings(doc["provenance"])})  # checked by now
    thresholds = (config.distance_threshold, config.rotation_threshold)
    model = build_policy(config.env_id, thresholds, config.preset, config.seed, config.settings, device)
    env = make_eval_env(config.env_id, config.eval_episodes, config.distance_threshold, config.rotation_threshold)
    try:
        for index, evaluation in enumerate(evaluations):
            where = f"{run.path}: evaluations[{index}]"
            path = run.policy_file(evaluation["timesteps"])
            if not path.exists():
                return [f"{where}: its kept policy {path.name} is missing"]
            arrays = read_policy(path)
            if policy_digest(arrays) != evaluation["policy_sha256"]:
                return [f"{where}.policy_sha256: {path.name} is another policy than the one recorded"]
            load_policy_arrays(model, config.backend, arrays)
            again = [
                o.as_list() for o in evaluate(model, env, config.eval_episodes, evaluation["eval_seed"]).outcomes
            ]
            for recorded, measured in zip(evaluation["outcomes"], again, strict=True):
                if recorded[:4] != measured[:4] or abs(recorded[4] - measured[4]) > 1e-4:
                    return [
                        f"{where}.outcomes: the kept policy gives {measured} for episode {recorded[:2]}, the "
                        f"record claims {recorded}"
                    ]
    finally:
        env.close()
        model.env.close()
    return []


def _dynamics_problems(run: RunDir, doc: dict[str, Any]) -> list[str]:
    """How the dynamics ``run`` recorded differ from today's env of its id (empty where they do not)."""
    key = entry_key(doc)
    return [
        f"{run.path}: provenance.{name}: {key[name]!r}, today's {key['env_id']} has {value!r} (trained on other "
        "dynamics: add it where those are installed)"
        for name, value in dynamics(key["env_id"]).items()
        if key[name] != value
    ]


def validate_runs(
    runs: Sequence[RunDir], spec: tuple[str, Grid] | None, allow_dirty: bool, device: str = "cpu"
) -> list[dict[str, Any]]:
    """The seed files of ``runs`` if every check passes; otherwise :class:`UserError` listing every rejected
    run with the field at fault."""
    problems: list[str] = []
    docs: list[tuple[RunDir, dict[str, Any]]] = []
    for run in runs:
        doc, found = _run_problems(run, spec, allow_dirty)
        problems += found
        if doc is not None and not found:
            docs.append((run, doc))
    problems += _mixed_problems(docs)
    if not problems:
        for run, doc in docs:
            problems += _reevaluate(run, doc, device)
    if problems:
        raise UserError("rejected:\n  " + "\n  ".join(problems))
    return [doc for _, doc in docs]


def _run_problems(
    run: RunDir, spec: tuple[str, Grid] | None, allow_dirty: bool
) -> tuple[dict[str, Any] | None, list[str]]:
    """``(seed file, problems)`` of one run: finished, a valid record, today's dynamics, a clean commit (unless
    ``allow_dirty``) and the named ``spec``'s; the seed file is ``None`` where it cannot be made."""
    if not run.exists():
        return None, [f"{run.path}: config.json: not a run directory"]
    if not run.read_metrics(missing_ok=True)["complete"]:
        return None, [f"{run.path}: metrics.json complete: false (resume the run first)"]
    if not run.final_model.exists():
        return None, [f"{run.path}: final_model.zip: missing"]
    try:
        doc = evidence_from_run(run)
    except UserError as error:
        return None, [str(error)]
    found = check_evidence(doc, str(run.path))
    if not found:
        found += _dynamics_problems(run, doc)
    if not allow_dirty:
        found += [
            f"{run.path}: {field}: {commit} is dirty or unknown (--allow-dirty to add it)"
            for field, commit in commit_fields(doc["provenance"])
            if is_dirty(commit)
        ]
    if spec is not None and not found:
        found += [f"{run.path}: {mismatch}" for mismatch in spec_mismatches(doc, *spec)]
    return doc, found


def _mixed_problems(docs: Sequence[tuple[RunDir, dict[str, Any]]]) -> list[str]:
    """Where runs given together are not seeds of one configuration: another key, or a repeated seed."""
    if not docs:
        return []
    problems = []
    first_key = entry_key(docs[0][1])
    for run, doc in docs[1:]:
        key = entry_key(doc)
        if different := [name for name in key if key[name] != first_key[name]]:
            problems.append(f"{run.path}: {', '.join(different)}: differ from {docs[0][0].path}")
    seeds = [doc["config"]["seed"] for _, doc in docs]
    if len(set(seeds)) != len(seeds):
        problems.append(f"config.seed: the runs repeat seeds {sorted(seeds)}")
    return problems


def add_runs(
    board: Path,
    runs: Sequence[RunDir],
    spec_name: str,
    level: float | None,
    allow_dirty: bool,
    reruns: bool = False,
) -> Entry:
    """Validate ``runs``, write their evidence (adding to the entry of their configuration), and re-render.
    With ``reruns``, each run retrains a seed the entry has and replaces its evidence (:func:`rerun_problems`)."""
    spec = load_spec(board, spec_name) if spec_name else None
    if level is None:
        level = spec[1].success_level if spec else DEFAULT_LEVEL
    if not 0 < level <= 1:
        raise UserError(f"--level must be in (0, 1], got {level}")
    docs = validate_runs(runs, spec, allow_dirty)
    with board_lock(board):
        return _add_docs(board, docs, spec, level, allow_dirty, reruns)


def rerun_problems(held: dict[str, Any], rerun: dict[str, Any]) -> list[str]:
    """Where the seed file ``rerun`` is not the very training of ``held``: its evaluations must be the held ones
    to the bit (:func:`~baselines.experiments.agreement.differing_field`; the outcomes name each episode, so the
    eval seeds agree too), so that its kept policies are the policies the held seed evaluated, which an older
    ``ppb train`` did not keep."""
    where = f"seed {held['config']['seed']}"
    if len(rerun["evaluations"]) != len(held["evaluations"]):
        return [
            f"{where}: {len(rerun['evaluations'])} evaluations, the entry's seed has {len(held['evaluations'])}"
        ]
    for index, (old, new) in enumerate(zip(held["evaluations"], rerun["evaluations"], strict=True)):
        if (name := differing_field(old, new)) is not None:
            return [f"{where}: evaluations[{index}].{name} differs from the entry's seed: not the same training"]
    return []


def _replaced(existing: Entry, docs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """``docs``, each a rerun of a seed ``existing`` holds, with that seed's first training recorded in
    ``provenance.rerun_of``; :class:`UserError` where one is not a seed it holds or not the same training."""
    held = {doc["config"]["seed"]: doc for doc in existing.seeds}
    problems = []
    for doc in docs:
        seed = doc["config"]["seed"]
        missing = [f"seed {seed}: not in entry {existing.name}"]
        problems += rerun_problems(held[seed], doc) if seed in held else missing
    if problems:
        raise UserError("not reruns of the entry's seeds:\n  " + "\n  ".join(problems))
    replaced = []
    for doc in docs:
        first = held[doc["config"]["seed"]]["provenance"]
        origin = first.get("rerun_of", {"commit": first["commit"], "created": first["created"]})
        replaced.append({**doc, "provenance": {**doc["provenance"], "rerun_of": origin}})
    return replaced


def _add_docs(
    board: Path,
    docs: list[dict[str, Any]],
    spec: tuple[str, Grid] | None,
    level: float,
    allow_dirty: bool,
    reruns: bool,
) -> Entry:
    entries, problems = read_entries(board / "evidence")
    if problems:
        raise UserError("the existing evidence has problems (fix them first):\n  " + "\n  ".join(problems))
    key = entry_key(docs[0])
    existing = next((entry for entry in entries if entry.key == key), None)
    if reruns:
        if existing is None:
            raise UserError(f"no entry of these runs' configuration to rerun seeds of ({entry_name(key)})")
        docs = _replaced(existing, docs)
    elif existing is not None:
        held = {doc["config"]["seed"] for doc in existing.seeds}
        repeated = sorted(held & {doc["config"]["seed"] for doc in docs})
        if repeated:
            raise UserError(f"entry {existing.name} already has seeds {repeated} (--reruns to replace them)")
    if existing is not None:
        if existing.spec != (spec[0] if spec else "") or existing.success_level != level:
            raise UserError(
                f"entry {existing.name} has spec {existing.spec!r} and level {existing.success_level}; "
                "add its other seeds with the same --spec and --level"
            )
    # An entry that once took a dirty seed keeps the mark when clean seeds join it.
    dirty = allow_dirty or (existing is not None and existing.allow_dirty)
    directory = write_entry(board / "evidence", docs, spec[0] if spec else "", level, dirty)
    render_outputs(board)
    return next(entry for entry in read_entries(board / "evidence")[0] if entry.name == directory.name)
