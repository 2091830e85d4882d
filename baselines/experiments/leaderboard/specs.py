"""Leaderboard specs: grids of one env, strategy and threshold (:mod:`baselines.experiments.grid`), and how a seed
file differs from the spec it was added under."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from baselines.agent.run_settings import SETTINGS, new_run_settings, recorded_settings
from baselines.errors import UserError
from baselines.experiments.evidence import Entry
from baselines.experiments.grid import Grid, load_grid, load_grid_file
from baselines.experiments.run_spec import RunSpec

__all__ = ["load_spec", "seed_spec", "spec_mismatches", "spec_problems"]


def load_spec(board: Path, name_or_path: str) -> tuple[str, Grid]:
    """``(name, spec)`` from a spec file path or the name of a file in ``board/specs``: a grid of one env,
    strategy and threshold (:mod:`baselines.experiments.grid`) whose unnamed run settings are a new run's defaults,
    validated (a plugin's strategy is not imported: training checks it)."""
    path = Path(name_or_path)
    if not path.is_file():
        path = board / "specs" / f"{name_or_path.removesuffix('.json')}.json"
    if not path.is_file():
        known = sorted(p.stem for p in (board / "specs").glob("*.json"))
        raise UserError(f"no spec {name_or_path!r}; known specs: {', '.join(known) or 'none'}")
    try:
        values = load_grid_file(path)
        spec = load_grid({**values, **new_run_settings(values)}, import_plugins=False)
    except UserError as error:
        raise UserError(f"spec {path}: {error}") from None
    if len(spec.runs) != len(spec.seeds):
        raise UserError(
            f"spec {path}: names {len(spec.runs) // len(spec.seeds)} configurations; a spec is one "
            "entry: one env, strategy and threshold"
        )
    return path.stem, spec


def spec_mismatches(doc: dict[str, Any], name: str, spec: Grid) -> list[str]:
    """How the seed file ``doc`` differs from spec ``name``: its seed, each configuration field and each run
    setting, each named by where it lives in the record."""
    seed = doc["config"]["seed"]
    found = [f"config.seed: {seed} is not a seed of spec {name}"] if seed not in spec.seeds else []
    recorded = RunSpec.from_json({**doc["config"], **recorded_settings(doc["provenance"])})
    return found + [
        f"{'provenance' if field in SETTINGS else 'config'}.{field} {have!r} (spec: {wanted!r})"
        for field, have, wanted in recorded.differences(seed_spec(spec, seed))
    ]


def seed_spec(spec: Grid, seed: int) -> RunSpec:
    """The run of the one-entry grid ``spec`` with ``seed`` (one of its seeds or not)."""
    return replace(spec.runs[0], seed=seed)


def spec_problems(board: Path, entries: Sequence[Entry]) -> list[str]:
    """Where an entry no longer matches the spec it was added under (a spec edited after its runs were added,
    or removed): its configuration, run settings or seeds."""
    problems = []
    for entry in entries:
        if not entry.spec:
            continue
        try:
            _, spec = load_spec(board, entry.spec)
        except UserError as error:
            problems.append(f"{entry.name}: spec {entry.spec}: {error}")
            continue
        for doc in entry.seeds:
            where = f"{entry.name}: seed {doc['config']['seed']}"
            problems += [
                f"{where}: {m}, spec {entry.spec} changed?" for m in spec_mismatches(doc, entry.spec, spec)
            ]
    return problems
