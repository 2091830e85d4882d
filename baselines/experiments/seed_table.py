"""Leaderboard entries seed by seed, as one Markdown table: each run's learning curve at regular steps, its
max success and where it was reached, when it first reached the entry's success level, its final-step
success at the last evaluation, its wall time and its commits. The rows of the README's result tables come
from here (``python -m baselines.leaderboard seeds``), so that anyone can regenerate them from the evidence.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from baselines.agent.metrics import LearningCurve, steps_to_success
from baselines.errors import UserError
from baselines.experiments.evidence import Entry, run_commits

__all__ = ["seed_table"]


def _steps_text(steps: int) -> str:
    """150000 -> "150k"; a count that is no whole thousand stays as it is."""
    return f"{steps // 1000}k" if steps % 1000 == 0 else str(steps)


def _points(entry: Entry, every: int) -> list[int]:
    """The env-step counts, multiples of ``every`` after step 0, at which every seed of ``entry`` was
    evaluated."""
    if every % entry.key["eval_freq"]:
        raise UserError(
            f"--every {every} is no multiple of {entry.name}'s evaluation frequency ({entry.key['eval_freq']})"
        )
    shared = set.intersection(*({e["timesteps"] for e in doc["evaluations"]} for doc in entry.seeds))
    points = sorted(steps for steps in shared if steps > 0 and steps % every == 0)
    if not points:
        raise UserError(f"{entry.name}: no evaluation after step 0 at a multiple of {every} steps")
    return points


def _row(entry: Entry, doc: dict[str, Any], points: list[int], label: str) -> str:
    evaluations = doc["evaluations"]
    success = {e["timesteps"]: e["success_rate"] for e in evaluations}
    curve = LearningCurve(
        np.array([e["timesteps"] for e in evaluations], dtype=np.int64),
        np.array([e["success_rate"] for e in evaluations], dtype=float),
    )
    best = int(np.argmax(curve.success))  # the first evaluation at the maximum
    first = steps_to_success(curve, entry.success_level)
    cells = [
        f"`{entry.key['strategy']}`" + (f" ({label})" if label else ""),
        str(doc["config"]["seed"]),
        ", ".join(f"{success[steps]:.2f}" for steps in points),
        f"{curve.success[best]:.2f} at {_steps_text(int(curve.timesteps[best]))}",
        "never" if first is None else _steps_text(first),
        f"{evaluations[-1]['final_success_rate']:.2f}",
        f"{doc['provenance']['wall_time_s'] / 3600:.2f}",
        " ".join(commit[:7] for commit in run_commits(doc["provenance"])),
    ]
    return "| " + " | ".join(cells) + " |"


def seed_table(entries: Sequence[Entry], every: int | None = None, labels: Sequence[str] | None = None) -> str:
    """A Markdown table with one row per seed of ``entries`` (in their order, seeds ascending), showing the
    success rate at every ``every`` env steps (default: each entry's evaluation frequency); the entries must
    share those evaluation steps and their success level. ``labels`` (one per entry: what tells it apart from
    the others besides the strategy, say its backend) follow the strategy in brackets."""
    if not entries:
        raise UserError("seed_table needs at least one entry")
    labels = labels or [""] * len(entries)
    if len(labels) != len(entries):
        raise ValueError(f"{len(labels)} labels for {len(entries)} entries")
    if every is not None and every <= 0:
        raise UserError(f"--every must be a positive number of env steps, got {every}")
    points = [_points(entry, every or entry.key["eval_freq"]) for entry in entries]
    for entry, entry_points in zip(entries[1:], points[1:], strict=True):
        if entry_points != points[0]:
            raise UserError(
                f"{entries[0].name} and {entry.name} were evaluated at different steps: tabulate them separately"
            )
    levels = {entry.success_level for entry in entries}
    if len(levels) > 1:
        raise UserError(f"the entries have different success levels ({sorted(levels)}): tabulate them separately")
    first, last = points[0][0], points[0][-1]
    step = every or entries[0].key["eval_freq"]
    header = (
        f"| strategy | seed | success, every {_steps_text(step)} steps ({_steps_text(first)} to "
        f"{_steps_text(last)}) | max success | first at {levels.pop():g} | final-step success (last eval) | "
        "wall time (h) | commits |"
    )
    lines = [header, "|---|---|---|---|---|---|---|---|"]
    for entry, label in zip(entries, labels, strict=True):
        lines += [_row(entry, doc, points[0], label) for doc in entry.seeds]
    return "\n".join(lines) + "\n"
