"""Leaderboard evidence: the committed per-seed record of a finished run, which every leaderboard number is
computed from and which anyone can check.

Layout, one directory per entry (one configuration; the directory name is :func:`entry_name`)::

    leaderboard/evidence/<entry>/entry.json     {"spec": spec name or "", "success_level": 0.9}
                                                and, for an entry trained on other dynamics than today's
                                                envs, "stale": why (``leaderboard retire``)
    leaderboard/evidence/<entry>/seed<N>.json   one run, the schema below

A seed file (``"schema": 1``) holds:

``config``
    the run's :class:`~baselines.rundir.RunConfig` (env, strategy, preset, thresholds, seed, budget, evaluation
    protocol, training envs, plugins);
``provenance``
    ``dynamics_fingerprint`` and ``max_episode_steps`` of the env, the run settings ``backend``,
    ``matmul_dtype`` and ``network_init`` (:mod:`baselines.run_settings`; evidence written before one was
    recorded lacks it and reads the value of its time), ``commit``, ``versions``, ``hardware``, ``device``,
    ``preset_values``, ``strategy_class``, ``created`` and ``wall_time_s``; and ``resumes``, one object per
    resume of the run: ``at_timesteps``, ``time`` and (for runs resumed since it was recorded) the ``commit``,
    ``versions``, ``hardware`` and ``device`` it continued on (evidence written before lacks ``resumes``);
``evaluations``
    every evaluation of training: ``timesteps``, ``success_rate``, ``final_success_rate``, ``mean_return``,
    ``episodes``, ``eval_seed``, ``wall_time_s`` and ``outcomes``, one ``[env_seed, index, success,
    final_success, return]`` per episode (the episode is the ``index``-th of the eval env seeded ``env_seed``).

Small text files only: never a model or a checkpoint. :func:`check_evidence` says everything that is wrong
with a seed file; rates are recomputed from the outcomes, so a summary cannot disagree with its episodes.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from baselines.errors import UserError
from baselines.evaluation import EVAL_SEED_OFFSET, MAX_EVAL_ENVS
from baselines.kept_policy import chain_problems
from baselines.provenance import recorded_dynamics
from baselines.run_settings import SETTINGS, recorded_settings, settings_label, settings_problems
from baselines.run_spec import CONFIG_FIELDS
from baselines.rundir import RunConfig, RunDir, atomic_write_json
from panda_precision_bench.precision import positive_number_problem

__all__ = [
    "SCHEMA",
    "Entry",
    "check_evidence",
    "commit_fields",
    "entry_key",
    "entry_name",
    "evidence_from_run",
    "read_entries",
    "regroup_entries",
    "run_commits",
    "write_entry",
]

SCHEMA = 1
#: Fields of the configuration that every seed of an entry shares, and that name the entry with
#: :data:`PROVENANCE_KEY`: a different evaluation protocol, budget, run setting or dynamics is another entry.
CONFIG_KEY = tuple(name for name in CONFIG_FIELDS if name != "seed")
PROVENANCE_KEY = (*SETTINGS, "dynamics_fingerprint", "max_episode_steps")
_PROVENANCE_FIELDS = {
    "dynamics_fingerprint": str,
    "max_episode_steps": int,
    "backend": str,
    "commit": str,
    "versions": dict,
    "hardware": dict,
    "device": str,
    "preset_values": dict,
    "strategy_class": str,
    "created": str,
    "wall_time_s": (int, float),
}
#: Fields of one resume: the first two always, the others in runs resumed since they were recorded.
_RESUME_FIELDS = {
    "at_timesteps": int,
    "time": str,
    "commit": str,
    "versions": dict,
    "hardware": dict,
    "device": str,
}
_EVALUATION_FIELDS = {
    "timesteps": int,
    "success_rate": (int, float),
    "final_success_rate": (int, float),
    "mean_return": (int, float),
    "episodes": int,
    "eval_seed": int,
    "wall_time_s": (int, float),
    "outcomes": list,
}
#: Fields of an evaluation of runs that keep their policies (:mod:`baselines.kept_policy`); evidence written
#: before lacks them.
_KEPT_POLICY_FIELDS = {"policy_sha256": str, "chain": str}


def evidence_from_run(run: RunDir) -> dict[str, Any]:
    """The seed file of the finished run in ``run`` (:class:`UserError` naming the run if it is not finished
    or lacks what evidence needs)."""
    config_json = run.read_config_json()
    config = run.read_config()
    metrics = run.read_metrics()
    rows = metrics["evaluations"]
    missing = [name for name in _PROVENANCE_FIELDS if name not in config_json and name != "wall_time_s"]
    if missing:
        raise UserError(f"{run.path}: config.json lacks {', '.join(missing)} (made by an older ppb train?)")
    provenance = {name: config_json[name] for name in _PROVENANCE_FIELDS if name != "wall_time_s"}
    provenance.update(recorded_settings(config_json))
    provenance["wall_time_s"] = rows[-1]["wall_time_s"] if rows else 0.0
    resumes = config_json.get("resumes", [])
    provenance["resumes"] = [{name: r[name] for name in _RESUME_FIELDS if name in r} for r in resumes]
    return {
        "schema": SCHEMA,
        "config": config.to_json(),
        "provenance": provenance,
        "evaluations": [
            {name: row.get(name) for name in (*_EVALUATION_FIELDS, *_KEPT_POLICY_FIELDS) if name in row}
            for row in rows
        ],
    }


def _type_name(kind: type | tuple[type, ...]) -> str:
    return kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)


def _is(value: Any, kind: type | tuple[type, ...]) -> bool:
    return isinstance(value, kind) and not isinstance(value, bool) or (kind is bool and isinstance(value, bool))


def _check_config(config: Any, problems: list[str]) -> RunConfig | None:
    from baselines.envs import task_spec
    from baselines.presets import PRESETS
    from baselines.strategies import available_strategies

    if not isinstance(config, dict):
        problems.append("config: not an object")
        return None
    kinds = {
        "env_id": str,
        "strategy": str,
        "preset": str,
        "distance_threshold": (int, float),
        "seed": int,
        "timesteps": int,
        "eval_freq": int,
        "eval_episodes": int,
        "n_envs": int,
        "plugins": list,
    }
    for name, kind in kinds.items():
        if not _is(config.get(name), kind):
            problems.append(f"config.{name}: expected {_type_name(kind)}, got {config.get(name)!r}")
    rotation = config.get("rotation_threshold")
    if rotation is not None and not _is(rotation, (int, float)):
        problems.append(f"config.rotation_threshold: expected a number or null, got {rotation!r}")
    if problems:
        return None
    for name in ("timesteps", "eval_freq", "eval_episodes", "n_envs"):
        if config[name] <= 0:
            problems.append(f"config.{name}: must be positive, got {config[name]}")
    for name in ("distance_threshold", "rotation_threshold"):
        value = config.get(name)
        problem = None if value is None else positive_number_problem(value)
        if problem is not None:
            problems.append(f"config.{name}: {problem}")
    try:
        spec = task_spec(config["env_id"])
    except UserError as error:
        problems.append(f"config.env_id: {error}")
    else:
        if (rotation is None) == spec.has_orientation:
            problems.append(
                f"config.rotation_threshold: {config['env_id']} "
                + ("needs one" if spec.has_orientation else "has no orientation goal")
            )
    if config["preset"] not in PRESETS:
        problems.append(f"config.preset: unknown preset {config['preset']!r}; known: {', '.join(PRESETS)}")
    # A plugin's strategy is never imported to check a record (a record runs no code): it is checked against
    # the class that trained it (_label_problems), a built-in one against the registry.
    if not config["plugins"] and config["strategy"] not in available_strategies():
        known = ", ".join(available_strategies())
        problems.append(f"config.strategy: unknown strategy {config['strategy']!r}; known: {known}")
    return None if problems else RunConfig.from_json(config)


def _expected_episodes(eval_seed: int, episodes: int) -> list[tuple[int, int]]:
    """(env_seed, index) of every episode of an evaluation: SB3's ``evaluate_policy`` plays
    ``(episodes + i) // n`` episodes on env ``i`` of ``n = min(episodes, MAX_EVAL_ENVS)``, seeded ``seed + i``."""
    n_envs = min(episodes, MAX_EVAL_ENVS)
    return [(eval_seed + i, k) for i in range(n_envs) for k in range((episodes + i) // n_envs)]


def _check_evaluation(
    evaluation: Any, where: str, config: RunConfig, max_steps: int | None, problems: list[str]
) -> None:
    if not isinstance(evaluation, dict):
        problems.append(f"{where}: not an object")
        return
    for name, kind in _EVALUATION_FIELDS.items():
        if not _is(evaluation.get(name), kind):
            problems.append(f"{where}.{name}: expected {_type_name(kind)}, got {evaluation.get(name)!r}")
            return
    outcomes = evaluation["outcomes"]
    if evaluation["episodes"] != config.eval_episodes or len(outcomes) != config.eval_episodes:
        problems.append(
            f"{where}.episodes: {evaluation['episodes']} episodes and {len(outcomes)} outcomes, the run's "
            f"protocol has {config.eval_episodes}"
        )
        return
    if evaluation["eval_seed"] != config.seed + EVAL_SEED_OFFSET:
        problems.append(f"{where}.eval_seed: {evaluation['eval_seed']}, expected seed + {EVAL_SEED_OFFSET}")
    shapes_ok = all(
        isinstance(o, list)
        and len(o) == 5
        and _is(o[0], int)
        and _is(o[1], int)
        and isinstance(o[2], bool)
        and isinstance(o[3], bool)
        and _is(o[4], (int, float))
        for o in outcomes
    )
    if not shapes_ok:
        problems.append(f"{where}.outcomes: each must be [env_seed, index, success, final_success, return]")
        return
    if [tuple(o[:2]) for o in outcomes] != _expected_episodes(evaluation["eval_seed"], evaluation["episodes"]):
        problems.append(f"{where}.outcomes: not the episodes that eval seed {evaluation['eval_seed']} plays")
    if any(o[3] and not o[2] for o in outcomes):
        problems.append(f"{where}.outcomes: an episode succeeds at its last step but at no step")
    if max_steps is not None and any(not -max_steps <= o[4] <= 0 for o in outcomes):
        problems.append(f"{where}.outcomes: a return outside [-{max_steps}, 0] (sparse reward)")
    n = len(outcomes)
    recomputed = {
        "success_rate": sum(o[2] for o in outcomes) / n,
        "final_success_rate": sum(o[3] for o in outcomes) / n,
        "mean_return": sum(o[4] for o in outcomes) / n,
    }
    for name, value in recomputed.items():
        if not math.isclose(evaluation[name], value, abs_tol=1e-5):
            problems.append(f"{where}.{name}: {evaluation[name]} but its outcomes give {value:.6g}")
    for name in ("success_rate", "final_success_rate"):
        if not 0.0 <= evaluation[name] <= 1.0:
            problems.append(f"{where}.{name}: {evaluation[name]} is not in [0, 1]")


def _check_resumes(resumes: Any, where: str, config: RunConfig | None, problems: list[str]) -> None:
    if not isinstance(resumes, list):
        problems.append(f"{where}: expected a list, got {resumes!r}")
        return
    steps: list[int] = []
    for index, resume in enumerate(resumes):
        if not isinstance(resume, dict):
            problems.append(f"{where}[{index}]: not an object")
            continue
        for name, kind in _RESUME_FIELDS.items():
            required = name in ("at_timesteps", "time")
            if (required or name in resume) and not _is(resume.get(name), kind):
                problems.append(f"{where}[{index}].{name}: expected {_type_name(kind)}, got {resume.get(name)!r}")
        if _is(resume.get("at_timesteps"), int):
            steps.append(resume["at_timesteps"])
    # A run killed twice before its next checkpoint resumes twice from the same step: never earlier, never past
    # the budget.
    if any(b < a for a, b in zip(steps, steps[1:], strict=False)) or any(step < 0 for step in steps):
        problems.append(f"{where}: at_timesteps must not decrease or be negative, got {steps}")
    if config is not None and any(step > config.timesteps for step in steps):
        problems.append(f"{where}: at_timesteps {steps} past the budget {config.timesteps}")


def _label_problems(config: RunConfig, provenance: dict[str, Any]) -> list[str]:
    """Where the record contradicts itself: the strategy named against the buffer class that trained, the
    preset named against the hyperparameters recorded. A plugin's strategy is not imported (a record never
    runs code): its class must come from one of the run's plugin files."""
    from baselines.presets import PRESETS
    from baselines.strategies import get_strategy

    problems = []
    trained = provenance.get("strategy_class")
    if not config.plugins:
        try:
            builtin = get_strategy(config.strategy)
        except ValueError as error:
            return [f"config.strategy: {error}"]
        if trained != builtin.class_path:
            problems.append(
                f"provenance.strategy_class: {trained!r}, but strategy {config.strategy!r} is {builtin.class_path}"
            )
    elif isinstance(trained, str):
        modules = {Path(plugin).stem for plugin in config.plugins}
        if trained.split(".")[0] not in modules:
            problems.append(
                f"provenance.strategy_class: {trained!r} is neither built in as {config.strategy!r} nor from the "
                f"run's plugins {sorted(modules)}"
            )
    preset = PRESETS.get(config.preset)
    if preset is not None and provenance.get("preset_values") != preset.as_dict():
        problems.append(
            f"provenance.preset_values: {provenance.get('preset_values')!r} are not preset {config.preset!r}'s "
            f"{preset.as_dict()!r}"
        )
    return problems


def check_evidence(doc: Any, where: str) -> list[str]:
    """Everything wrong with the seed file ``doc`` (empty if it is valid), each problem naming ``where`` and
    the field."""
    problems: list[str] = []
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        return [f"{where}: not a schema {SCHEMA} evidence file"]
    config_problems: list[str] = []
    config = _check_config(doc.get("config"), config_problems)
    problems += [f"{where}: {problem}" for problem in config_problems]
    provenance = doc.get("provenance")
    if not isinstance(provenance, dict):
        return [*problems, f"{where}: provenance: not an object"]
    for name, kind in _PROVENANCE_FIELDS.items():
        if not _is(provenance.get(name), kind):
            problems.append(
                f"{where}: provenance.{name}: expected {_type_name(kind)}, got {provenance.get(name)!r}"
            )
    problems += [f"{where}: provenance.{problem}" for problem in settings_problems(recorded_settings(provenance))]
    if not re.fullmatch(r"[0-9a-f]{16}", str(provenance.get("dynamics_fingerprint"))):
        problems.append(f"{where}: provenance.dynamics_fingerprint: not 16 hex digits")
    max_steps = provenance.get("max_episode_steps") if _is(provenance.get("max_episode_steps"), int) else None
    if max_steps is not None and max_steps <= 0:
        problems.append(f"{where}: provenance.max_episode_steps: must be positive")
    _check_resumes(provenance.get("resumes", []), f"{where}: provenance.resumes", config, problems)
    evaluations = doc.get("evaluations")
    if config is None:
        return problems
    problems += [f"{where}: {problem}" for problem in _label_problems(config, provenance)]
    if not isinstance(evaluations, list) or not evaluations:
        return [*problems, f"{where}: evaluations: none"]
    for index, evaluation in enumerate(evaluations):
        _check_evaluation(evaluation, f"{where}: evaluations[{index}]", config, max_steps, problems)
    if not problems:
        problems += [f"{where}: {problem}" for problem in chain_problems(config.to_json(), evaluations)]
    steps = [e.get("timesteps") for e in evaluations if isinstance(e, dict)]
    if all(isinstance(step, int) for step in steps):
        if steps[0] != 0 or any(b <= a for a, b in zip(steps, steps[1:], strict=False)):
            problems.append(f"{where}: evaluations.timesteps: must start at 0 and increase, got {steps}")
        if steps[-1] != config.timesteps:
            problems.append(
                f"{where}: evaluations.timesteps: the last evaluation is at step {steps[-1]}, the budget is "
                f"{config.timesteps}: the run is not complete"
            )
    return problems


def commit_fields(provenance: dict[str, Any]) -> list[tuple[str, str]]:
    """(field, commit) for each commit a seed trained on, in order: ``provenance.commit`` (the start; "unknown"
    where missing), then each ``provenance.resumes[i].commit`` recorded. Reads malformed provenance without
    failing: :func:`check_evidence` reports that itself."""
    recorded = [("provenance.commit", provenance.get("commit", "unknown"))]
    resumes = provenance.get("resumes", [])
    if isinstance(resumes, list):
        recorded += [
            (f"provenance.resumes[{index}].commit", resume["commit"])
            for index, resume in enumerate(resumes)
            if isinstance(resume, dict) and "commit" in resume
        ]
    return [(field, str(commit)) for field, commit in recorded]


def run_commits(provenance: dict[str, Any]) -> list[str]:
    """The commits a seed trained on: the one it started on, then each resume's (where recorded), in order,
    without repeats."""
    return list(dict.fromkeys(commit for _, commit in commit_fields(provenance)))


def entry_key(doc: dict[str, Any]) -> dict[str, Any]:
    """The fields that every seed of an entry shares and that name it; the recorded dynamics fingerprint is
    read in today's recipe (:func:`~baselines.provenance.recorded_dynamics`), so that seeds of
    the same dynamics recorded on different CPUs under recipe 1 share an entry."""
    key = {name: doc["config"][name] for name in CONFIG_KEY}
    key["plugins"] = list(key["plugins"])
    provenance = {
        **doc["provenance"],
        **recorded_settings(doc["provenance"]),
        **recorded_dynamics(key["env_id"], doc["provenance"]),
    }
    return {**key, **{name: provenance[name] for name in PROVENANCE_KEY}}


def entry_name(key: dict[str, Any]) -> str:
    """A directory name for the entry of ``key``: readable, and distinct for distinct keys."""
    rotation = "" if key["rotation_threshold"] is None else f"_r{key['rotation_threshold']:g}"
    plugins = ""
    if key["plugins"]:
        plugins = "_plugins" + hashlib.sha256("\n".join(key["plugins"]).encode()).hexdigest()[:8]
    return (
        f"{key['env_id']}_d{key['distance_threshold']:g}{rotation}_{key['strategy']}_{key['preset']}"
        f"_{key['timesteps']}steps_eval{key['eval_freq']}x{key['eval_episodes']}_envs{key['n_envs']}{plugins}"
        f"_{settings_label(key)}_{key['dynamics_fingerprint']}_T{key['max_episode_steps']}"
    )


@dataclass(frozen=True)
class Entry:
    """One leaderboard entry: its seed files (ordered by seed), spec name and success level."""

    name: str
    seeds: tuple[dict[str, Any], ...]
    spec: str
    success_level: float
    allow_dirty: bool = False  # added with --allow-dirty: its seeds may come from a dirty or unknown commit
    stale: str = ""  # why its dynamics are not today's envs' (``leaderboard retire``); empty for a current entry

    @property
    def key(self) -> dict[str, Any]:
        return entry_key(self.seeds[0])


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as error:
        raise UserError(f"{path}: unreadable ({error})") from None


def read_entries(evidence_dir: Path) -> tuple[list[Entry], list[str]]:
    """Every entry under ``evidence_dir`` and every problem with them (schema, shared configuration, distinct
    seeds, directory name)."""
    entries, problems = [], []
    for directory in sorted(path for path in evidence_dir.glob("*") if path.is_dir()):
        meta_file = directory / "entry.json"
        meta = _read_json(meta_file) if meta_file.exists() else None
        if not isinstance(meta, dict) or not isinstance(meta.get("spec"), str):
            problems.append(f"{meta_file}: missing, or without a spec name")
            continue
        level = meta.get("success_level")
        if not _is(level, (int, float)) or not 0 < level <= 1:
            problems.append(f"{meta_file}: success_level must be in (0, 1], got {level!r}")
            continue
        docs = []
        for path in sorted(directory.glob("seed*.json")):
            doc = _read_json(path)
            found = check_evidence(doc, str(path))
            problems += found
            if not found:
                if path.name != f"seed{doc['config']['seed']}.json":
                    problems.append(f"{path}: holds seed {doc['config']['seed']}")
                docs.append(doc)
        if not docs:
            problems.append(f"{directory}: no valid seed files")
            continue
        keys = [entry_key(doc) for doc in docs]
        for doc, key in zip(docs, keys, strict=True):
            different = [name for name in key if key[name] != keys[0][name]]
            if different:
                problems.append(f"{directory}: seed {doc['config']['seed']} differs in {', '.join(different)}")
        if entry_name(keys[0]) != directory.name:
            problems.append(
                f"{directory}: its seeds' configuration names the entry {entry_name(keys[0])} (run `regroup`)"
            )
        stale = meta.get("stale", "")
        if not isinstance(stale, str):
            problems.append(f"{meta_file}: stale must be a text saying why, got {stale!r}")
            continue
        docs.sort(key=lambda doc: doc["config"]["seed"])
        allow_dirty = bool(meta.get("allow_dirty", False))
        entries.append(Entry(directory.name, tuple(docs), meta["spec"], float(level), allow_dirty, stale))
    return entries, problems


def write_entry(
    evidence_dir: Path, docs: Sequence[dict[str, Any]], spec: str, success_level: float, allow_dirty: bool
) -> Path:
    """Write the seed files ``docs`` of one entry (adding to its existing seeds) and its ``entry.json``
    (``allow_dirty`` is recorded only where set)."""
    directory = evidence_dir / entry_name(entry_key(docs[0]))
    for doc in docs:
        atomic_write_json(directory / f"seed{doc['config']['seed']}.json", doc)
    meta = {"spec": spec, "success_level": success_level, **({"allow_dirty": True} if allow_dirty else {})}
    atomic_write_json(directory / "entry.json", meta)
    return directory


def regroup_entries(evidence_dir: Path) -> list[tuple[Path, Path]]:
    """Move every seed file whose configuration names another entry than its directory into that entry's
    directory (after a change of how entries are named: a fingerprint recipe read through its bridge, say),
    merging entries that now name the same one; emptied directories are removed. Returns the moves, as
    ``(from, to)``. Refuses (:class:`UserError`, nothing moved) where a seed file would replace a different
    one, or where merged entries disagree in their ``entry.json`` (spec, success level, allow_dirty)."""
    moves: list[tuple[Path, Path]] = []
    metas: dict[Path, tuple[Path, Any]] = {}
    problems = []
    for directory in sorted(path for path in evidence_dir.glob("*") if path.is_dir()):
        meta_file = directory / "entry.json"
        if not meta_file.exists():
            problems.append(f"{meta_file}: missing")
            continue
        meta = _read_json(meta_file)
        for path in sorted(directory.glob("seed*.json")):
            doc = _read_json(path)
            found = check_evidence(doc, str(path))
            if found:
                problems += found
                continue
            target = evidence_dir / entry_name(entry_key(doc))
            if target.name != directory.name:
                moves.append((path, target / path.name))
            known = metas.setdefault(target, (meta_file, meta))
            if known[1] != meta:
                problems.append(f"{meta_file} and {known[0]} disagree ({meta}, {known[1]}), both {target.name}")
    sources = {source for source, _ in moves}
    for source, destination in moves:
        if destination.exists() and destination not in sources and destination.read_bytes() != source.read_bytes():
            problems.append(f"{source}: would replace {destination}, which holds another run")
    destinations = [destination for _, destination in moves]
    for destination in sorted({d for d in destinations if destinations.count(d) > 1}):
        problems.append(f"two seed files would move to {destination}")
    if problems:
        raise UserError("nothing regrouped:\n  " + "\n  ".join(problems))
    for source, destination in moves:
        destination.parent.mkdir(exist_ok=True)
        meta_file = destination.parent / "entry.json"
        if not meta_file.exists():
            atomic_write_json(meta_file, _read_json(source.parent / "entry.json"))
        source.replace(destination)
    for directory in {source.parent for source, _ in moves}:
        if not any(directory.glob("seed*.json")):
            (directory / "entry.json").unlink(missing_ok=True)
            directory.rmdir()
    return moves
