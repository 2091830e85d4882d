"""How precise a policy trained at one threshold is at others: each run's last kept policy evaluated at a list of
distance thresholds on the same held-out episodes (evaluation only, no training).

A policy does not see the threshold, so one set of episodes per seed serves every threshold
(:func:`baselines.agent.evaluation.precision_curve`); the episodes are ``ppb eval``'s held-out ones (the run's seed
plus :data:`~baselines.agent.evaluation.HELD_OUT_SEED_OFFSET`), so two strategies' runs of one seed are evaluated
on the very same episodes. Each row names the SHA-256 of the policy it evaluated, which is the digest the run's
last evaluation records in its evidence: anyone holding the run can check which policy a number comes from.
"""

from __future__ import annotations

import csv
import io
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from baselines.agent.evaluation import HELD_OUT_SEED_OFFSET, precision_curve
from baselines.agent.learner import build_policy
from baselines.agent.run_settings import recorded_settings
from baselines.errors import UserError
from baselines.experiments.kept_policy import load_policy_arrays, policy_digest, read_policy
from baselines.experiments.rundir import RunDir, atomic_write_text

__all__ = ["kept_model", "transfer_rows", "transfer_markdown", "write_transfer"]


def kept_model(run: RunDir, device: str = "cpu") -> tuple[Any, Path] | None:
    """The run's last kept policy loaded into an agent built from its configuration (nothing in the run is
    unpickled), and the policy's file; ``None`` for a run that kept no policies."""
    kept = sorted(run.policies.glob("step*.npz")) if run.policies.is_dir() else []
    if not kept:
        return None
    settings = recorded_settings(run.read_config_json())
    config = run.read_config()
    thresholds = (config.distance_threshold, config.rotation_threshold)
    model = build_policy(config.env_id, thresholds, config.preset, config.seed, settings, device)
    load_policy_arrays(model, settings["backend"], read_policy(kept[-1]))
    model.num_timesteps = int(kept[-1].stem.removeprefix("step"))
    return model, kept[-1]


def transfer_rows(runs: Sequence[RunDir], thresholds: Sequence[float], episodes: int) -> list[dict[str, Any]]:
    """Per finished run: its strategy, training threshold, seed, steps, policy digest and success rate at each
    of ``thresholds`` (m) on ``episodes`` held-out episodes."""
    rows = []
    for run in runs:
        if not (run.metrics_json.exists() and run.read_metrics()["complete"]):
            raise UserError(f"{run.path}: not a finished run")
        loaded = kept_model(run)
        if loaded is None:
            raise UserError(f"{run.path}: kept no policies (a run of an older ppb train); retrain it")
        model, policy = loaded
        config = run.read_config()
        seed = config.seed + HELD_OUT_SEED_OFFSET
        curve = precision_curve(model, config.env_id, thresholds, config.rotation_threshold, episodes, seed)
        rows.append(
            {
                "strategy": config.strategy,
                "trained_at_m": config.distance_threshold,
                "seed": config.seed,
                "timesteps": model.num_timesteps,
                "policy_sha256": policy_digest(read_policy(policy)),
                "episodes_seed": seed,
                **{f"success_at_{threshold:g}": result.success_rate for threshold, result in curve},
            }
        )
    return rows


def _mm(threshold: float) -> str:
    return f"{threshold * 1000:g} mm"


def transfer_markdown(rows: Sequence[dict[str, Any]], thresholds: Sequence[float]) -> str:
    """Mean success over seeds, one line per (strategy, training threshold), one column per evaluation
    threshold; the seed count in each line."""
    cells: dict[tuple[str, float], list[dict[str, Any]]] = defaultdict(list)
    for row in rows:
        cells[(row["strategy"], row["trained_at_m"])].append(row)
    head = "| strategy | trained at | seeds | " + " | ".join(f"at {_mm(t)}" for t in thresholds) + " |"
    lines = [head, "|---|---|---|" + "---|" * len(thresholds)]
    for (strategy, trained), group in sorted(cells.items(), key=lambda item: (item[0][0], -item[0][1])):
        means = [np.mean([row[f"success_at_{t:g}"] for row in group]) for t in thresholds]
        shown = zip(thresholds, means, strict=True)
        cells_text = (f"**{m:.2f}**" if t == trained else f"{m:.2f}" for t, m in shown)
        values = " | ".join(cells_text)
        lines.append(f"| {strategy} | {_mm(trained)} | {len(group)} | {values} |")
    return "\n".join(lines) + "\n"


def write_transfer(out: Path, rows: Sequence[dict[str, Any]], thresholds: Sequence[float]) -> None:
    """``transfer.csv`` (one row per run) and ``transfer.md`` (the table) in ``out``."""
    if not rows:
        raise UserError("no runs to evaluate")
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(out / "transfer.csv", text.getvalue())
    atomic_write_text(out / "transfer.md", transfer_markdown(rows, thresholds))
