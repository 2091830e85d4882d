"""``verify``: every disagreement between the evidence and what was generated from it, and ``retire``, which
marks entries of other dynamics stale."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from baselines.errors import UserError
from baselines.experiments.board_lock import board_lock
from baselines.experiments.evidence import Entry, run_commits
from baselines.experiments.leaderboard.chosen import chosen_entries
from baselines.experiments.leaderboard.render import generated, generated_figures, render_outputs
from baselines.experiments.leaderboard.specs import spec_problems
from baselines.experiments.leaderboard.table import is_dirty
from baselines.experiments.plotting import png_description
from baselines.experiments.provenance import dynamics
from baselines.experiments.rundir import atomic_write_json

__all__ = ["retire", "verify"]


def today_fingerprints(entries: Sequence[Entry]) -> dict[str, str]:
    return {
        env_id: dynamics(env_id)["dynamics_fingerprint"] for env_id in sorted({e.key["env_id"] for e in entries})
    }


def other_dynamics(entry: Entry, today: dict[str, str]) -> str:
    """How ``entry``'s dynamics differ from today's env ("" where they do not)."""
    recorded, now = entry.key["dynamics_fingerprint"], today[entry.key["env_id"]]
    return "" if recorded == now else f"dynamics {recorded}, today's {entry.key['env_id']} has {now}"


def verify(board: Path) -> tuple[list[str], list[str]]:
    """``(problems, stale)``: every disagreement between the evidence and the generated files, every entry
    whose dynamics differ from today's envs without being marked stale (or is marked stale and does not),
    and the entries on other dynamics, each with how they differ."""
    outputs = generated(board)
    entries, problems = outputs.entries, outputs.problems
    for name, text in (("results.csv", outputs.csv_text), ("README.md", outputs.readme)):
        path = board / name
        if not path.exists() or path.read_text(encoding="utf-8") != text:
            problems.append(f"{path}: differs from what the evidence gives (run `render`)")
    for figure in generated_figures(outputs.current, outputs.pools):
        path = board / "figures" / figure.name
        if not path.exists():
            problems.append(f"{path}: missing (run `render`)")
        elif png_description(path) != figure.digest:
            problems.append(f"{path}: shows other data than the evidence gives (run `render`)")
    problems += spec_problems(board, entries)
    for entry in entries:
        commits = {commit for doc in entry.seeds for commit in run_commits(doc["provenance"])}
        if any(is_dirty(commit) for commit in commits) and not entry.allow_dirty:
            problems.append(f"{entry.name}: dirty or unknown commit {sorted(commits)} without allow_dirty")
    today = today_fingerprints(entries)
    stale = []
    for entry in entries:
        differs = other_dynamics(entry, today)
        if differs:
            stale.append(f"{entry.name}: {differs}")
        if differs and not entry.stale:
            problems.append(
                f"{entry.name}: trained on {differs}: rerun it (`reproduce`), or mark it stale (`retire`)"
            )
        elif entry.stale and not differs:
            problems.append(f"{entry.name}: marked stale ({entry.stale}) but its dynamics are today's")
    return problems, stale


def retire(board: Path, names: Sequence[str], why: str) -> list[Entry]:
    """Mark the entries ``names`` name as stale, with ``why``: each must be trained on other dynamics than
    today's envs. Re-renders; returns the entries marked."""
    if not why.strip():
        raise UserError("--why: say why the entries are stale (what their dynamics were)")
    chosen = chosen_entries(board, names)
    today = today_fingerprints(chosen)
    current = [entry.name for entry in chosen if not other_dynamics(entry, today)]
    if current:
        raise UserError(f"on today's dynamics, so not stale: {', '.join(current)}")
    with board_lock(board):
        for entry in chosen:
            meta_file = board / "evidence" / entry.name / "entry.json"
            meta = json.loads(meta_file.read_text(encoding="utf-8"))
            atomic_write_json(meta_file, {**meta, "stale": why.strip()})
        render_outputs(board)
    return chosen
