"""Leaderboard evidence: the committed per-seed record of a finished run, which every leaderboard number is
computed from and which anyone can check.

Layout, one directory per entry (one configuration; the directory name is :func:`entry_name`)::

    leaderboard/evidence/<entry>/entry.json     {"spec": spec name or "", "success_level": 0.9}
                                                and, for an entry trained on other dynamics than today's
                                                envs, "stale": why (``leaderboard retire``)
    leaderboard/evidence/<entry>/seed<N>.json   one run, the schema below

A seed file (``"schema": 1``) holds:

``config``
    the run's :class:`~baselines.experiments.rundir.RunConfig` (env, strategy, preset, thresholds, seed, budget,
    evaluation protocol, training envs, plugins);
``provenance``
    ``dynamics_fingerprint`` and ``max_episode_steps`` of the env, the run settings ``backend``,
    ``matmul_dtype`` and ``network_init`` (:mod:`baselines.agent.run_settings`; evidence written before one was
    recorded lacks it and reads the value of its time), ``commit``, ``versions``, ``hardware``, ``device``,
    ``preset_values``, ``strategy_class``, ``created`` and ``wall_time_s``; and ``resumes``, one object per
    resume of the run: ``at_timesteps``, ``time`` and (for runs resumed since it was recorded) the ``commit``,
    ``versions``, ``hardware`` and ``device`` it continued on (evidence written before lacks ``resumes``);
``evaluations``
    every evaluation of training: ``timesteps``, ``success_rate``, ``final_success_rate``, ``mean_return``,
    ``episodes``, ``eval_seed``, ``wall_time_s`` and ``outcomes``, one ``[env_seed, index, success,
    final_success, return]`` per episode (the episode is the ``index``-th of the eval env seeded ``env_seed``).

Small text files only: never a model or a checkpoint. :func:`~baselines.experiments.evidence_checks.check_evidence`
says everything that is wrong with a seed file; rates are recomputed from the outcomes, so a summary cannot
disagree with its episodes.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from baselines.agent.run_settings import SETTINGS, recorded_settings, settings_label
from baselines.errors import UserError
from baselines.experiments.evidence_checks import (
    EVALUATION_FIELDS,
    KEPT_POLICY_FIELDS,
    PROVENANCE_FIELDS,
    RESUME_FIELDS,
    SCHEMA,
    check_evidence,
    is_kind,
)
from baselines.experiments.provenance import recorded_dynamics
from baselines.experiments.run_spec import CONFIG_FIELDS
from baselines.experiments.rundir import RunDir, atomic_write_json

__all__ = [
    "Entry",
    "commit_fields",
    "entry_key",
    "entry_name",
    "evidence_from_run",
    "read_entries",
    "regroup_entries",
    "run_commits",
    "write_entry",
]

#: Fields of the configuration that every seed of an entry shares, and that name the entry with
#: :data:`PROVENANCE_KEY`: a different evaluation protocol, budget, run setting or dynamics is another entry.
CONFIG_KEY = tuple(name for name in CONFIG_FIELDS if name != "seed")
PROVENANCE_KEY = (*SETTINGS, "dynamics_fingerprint", "max_episode_steps")


def evidence_from_run(run: RunDir) -> dict[str, Any]:
    """The seed file of the finished run in ``run`` (:class:`UserError` naming the run if it is not finished
    or lacks what evidence needs)."""
    config_json = run.read_config_json()
    config = run.read_config()
    metrics = run.read_metrics()
    rows = metrics["evaluations"]
    missing = [name for name in PROVENANCE_FIELDS if name not in config_json and name != "wall_time_s"]
    if missing:
        raise UserError(f"{run.path}: config.json lacks {', '.join(missing)} (made by an older ppb train?)")
    provenance = {name: config_json[name] for name in PROVENANCE_FIELDS if name != "wall_time_s"}
    provenance.update(recorded_settings(config_json))
    provenance["wall_time_s"] = rows[-1]["wall_time_s"] if rows else 0.0
    resumes = config_json.get("resumes", [])
    provenance["resumes"] = [{name: r[name] for name in RESUME_FIELDS if name in r} for r in resumes]
    return {
        "schema": SCHEMA,
        "config": config.to_json(),
        "provenance": provenance,
        "evaluations": [
            {name: row.get(name) for name in (*EVALUATION_FIELDS, *KEPT_POLICY_FIELDS) if name in row}
            for row in rows
        ],
    }


def commit_fields(provenance: dict[str, Any]) -> list[tuple[str, str]]:
    """(field, commit) for each commit a seed trained on, in order: ``provenance.commit`` (the start; "unknown"
    where missing), then each ``provenance.resumes[i].commit`` recorded. Reads malformed provenance without
    failing: :func:`~baselines.experiments.evidence_checks.check_evidence` reports that itself."""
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
    read in today's recipe (:func:`~baselines.experiments.provenance.recorded_dynamics`), so that seeds of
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


def _valid_seeds(directory: Path, problems: list[str]) -> list[dict[str, Any]]:
    """The valid seed files of an entry's ``directory``, each in the file its seed names; ``problems`` gets
    what is wrong with the others."""
    docs = []
    for path in sorted(directory.glob("seed*.json")):
        doc = _read_json(path)
        found = check_evidence(doc, str(path))
        problems += found
        if not found:
            if path.name != f"seed{doc['config']['seed']}.json":
                problems.append(f"{path}: holds seed {doc['config']['seed']}")
            docs.append(doc)
    return docs


def _read_entry(directory: Path, problems: list[str]) -> Entry | None:
    """The entry in ``directory``, or ``None`` where it has no valid metadata or seeds; ``problems`` gets
    everything wrong with it."""
    meta_file = directory / "entry.json"
    meta = _read_json(meta_file) if meta_file.exists() else None
    if not isinstance(meta, dict) or not isinstance(meta.get("spec"), str):
        problems.append(f"{meta_file}: missing, or without a spec name")
        return None
    level = meta.get("success_level")
    if not is_kind(level, (int, float)) or not 0 < level <= 1:
        problems.append(f"{meta_file}: success_level must be in (0, 1], got {level!r}")
        return None
    docs = _valid_seeds(directory, problems)
    if not docs:
        problems.append(f"{directory}: no valid seed files")
        return None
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
        return None
    docs.sort(key=lambda doc: doc["config"]["seed"])
    allow_dirty = bool(meta.get("allow_dirty", False))
    return Entry(directory.name, tuple(docs), meta["spec"], float(level), allow_dirty, stale)


def read_entries(evidence_dir: Path) -> tuple[list[Entry], list[str]]:
    """Every entry under ``evidence_dir`` and every problem with them (schema, shared configuration, distinct
    seeds, directory name)."""
    entries: list[Entry] = []
    problems: list[str] = []
    for directory in sorted(path for path in evidence_dir.glob("*") if path.is_dir()):
        entry = _read_entry(directory, problems)
        if entry is not None:
            entries.append(entry)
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


Move = tuple[Path, Path]


def _planned_moves(evidence_dir: Path) -> tuple[list[Move], list[str]]:
    """The moves :func:`regroup_entries` makes, as ``(from, to)``, and what stops them: invalid seed files,
    merged entries whose ``entry.json`` disagree."""
    moves: list[Move] = []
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
    return moves, problems


def _collisions(moves: list[Move]) -> list[str]:
    """Where ``moves`` would replace a seed file that stays with a different one, or move two to one place."""
    problems = []
    sources = {source for source, _ in moves}
    for source, destination in moves:
        if destination.exists() and destination not in sources and destination.read_bytes() != source.read_bytes():
            problems.append(f"{source}: would replace {destination}, which holds another run")
    destinations = [destination for _, destination in moves]
    for destination in sorted({d for d in destinations if destinations.count(d) > 1}):
        problems.append(f"two seed files would move to {destination}")
    return problems


def regroup_entries(evidence_dir: Path) -> list[Move]:
    """Move every seed file whose configuration names another entry than its directory into that entry's
    directory (after a change of how entries are named: a fingerprint recipe read through its bridge, say),
    merging entries that now name the same one; emptied directories are removed. Returns the moves, as
    ``(from, to)``. Refuses (:class:`UserError`, nothing moved) where a seed file would replace a different
    one, or where merged entries disagree in their ``entry.json`` (spec, success level, allow_dirty)."""
    moves, problems = _planned_moves(evidence_dir)
    problems += _collisions(moves)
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
