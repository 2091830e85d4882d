"""A precision study's results from the leaderboard's evidence: per (strategy, threshold) the steps to each
success level and the mean success over training; per threshold P(strategy > future); the figure and the table.

A seed that never reaches a level counts as the threshold's budget there: its steps-to-level is a lower bound,
and the table says how many seeds reached the level. Every interval is a 95% bootstrap interval over seeds
(:mod:`baselines.experiments.statistics`), points are interquartile means (the figure) and plain means (the table).
"""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from baselines.agent.metrics import LearningCurve, steps_to_success
from baselines.experiments.evidence import Entry
from baselines.experiments.leaderboard.table import MIN_SEEDS_FOR_A_CLAIM
from baselines.experiments.rundir import atomic_write_text
from baselines.experiments.statistics import iqm_interval, probability_of_improvement

__all__ = ["LEVELS", "Cell", "cell_of", "comparison_rows", "figure_data", "plot_study", "table_markdown"]

#: The success levels whose steps-to-level the study reports; the last one is the table's.
LEVELS = (0.5, 0.9)


@dataclass(frozen=True)
class Cell:
    """One (strategy, threshold) of a study, per seed: ``steps`` to each of :data:`LEVELS` (the budget where
    never reached), ``reached`` whether it was, ``means`` the mean success over all evaluations."""

    strategy: str
    threshold: float
    budget: int
    seeds: tuple[int, ...]
    steps: dict[float, np.ndarray]
    reached: dict[float, np.ndarray]
    means: np.ndarray


def cell_of(entry: Entry, budget: int, seeds: Sequence[int]) -> Cell:
    """The cell of ``entry``'s seed files among ``seeds``."""
    docs = [doc for doc in entry.seeds if doc["config"]["seed"] in seeds]
    curves = [
        LearningCurve(
            np.array([e["timesteps"] for e in doc["evaluations"]], dtype=np.int64),
            np.array([e["success_rate"] for e in doc["evaluations"]], dtype=float),
        )
        for doc in docs
    ]
    firsts = {level: [steps_to_success(curve, level) for curve in curves] for level in LEVELS}
    return Cell(
        entry.key["strategy"],
        entry.key["distance_threshold"],
        budget,
        tuple(doc["config"]["seed"] for doc in docs),
        {level: np.array([budget if s is None else s for s in f], dtype=float) for level, f in firsts.items()},
        {level: np.array([s is not None for s in f]) for level, f in firsts.items()},
        np.array([curve.success.mean() for curve in curves]),
    )


def comparison_rows(cells: Sequence[Cell], reference: str) -> list[dict[str, Any]]:
    """Per threshold and strategy other than ``reference``: P(strategy > reference) on the mean success over
    training and on the steps to the last level (fewer is better; seeds that never reach it tie at the
    budget), each ``[point, low, high]``, with the seed counts and how many seeds reached the level."""
    by_key = {(cell.strategy, cell.threshold): cell for cell in cells}
    top = LEVELS[-1]
    rows = []
    for (strategy, threshold), cell in by_key.items():
        base = by_key.get((reference, threshold))
        if strategy == reference or base is None:
            continue
        on_mean = probability_of_improvement(cell.means.reshape(-1, 1), base.means.reshape(-1, 1))
        on_steps = probability_of_improvement(-cell.steps[top].reshape(-1, 1), -base.steps[top].reshape(-1, 1))
        rows.append(
            {
                "threshold_m": threshold,
                "budget": cell.budget,
                "strategy": strategy,
                "seeds": len(cell.seeds),
                "reference_seeds": len(base.seeds),
                "mean_success": round(float(cell.means.mean()), 4),
                "reference_mean_success": round(float(base.means.mean()), 4),
                "reached": int(cell.reached[top].sum()),
                "reference_reached": int(base.reached[top].sum()),
                "p_mean": [round(v, 4) for v in on_mean],
                "p_steps": [round(v, 4) for v in on_steps],
            }
        )
    return sorted(rows, key=lambda row: (-row["threshold_m"], row["strategy"]))


def threshold_label(threshold: float) -> str:
    """``0.02`` -> ``2cm``, ``0.005`` -> ``5mm``: the leaderboard's spec names."""
    centimetres = round(threshold * 100, 6)
    if centimetres == int(centimetres) and centimetres >= 1:
        return f"{int(centimetres)}cm"
    return f"{round(threshold * 1000, 6):g}mm"


def budget_label(steps: int) -> str:
    """``20000`` -> ``20k``, ``1100`` -> ``1100``."""
    return f"{steps // 1000}k" if steps % 1000 == 0 else str(steps)


def _p_text(value: Sequence[float]) -> str:
    return f"{value[0]:.2f} [{value[1]:.2f}, {value[2]:.2f}]"


def table_markdown(rows: Sequence[dict[str, Any]], reference: str) -> str:
    """The comparison table: one line per threshold and strategy, saying where the seeds are too few."""
    top = LEVELS[-1]
    lines = [
        f"| threshold | budget | strategy | seeds | mean success (vs {reference}) | P(> {reference}), mean "
        f"success | P(faster to {top:g}) | reached {top:g} (vs {reference}) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        few = min(row["seeds"], row["reference_seeds"]) < MIN_SEEDS_FOR_A_CLAIM
        seeds = f"{row['seeds']} vs {row['reference_seeds']}" + (" (too few for a claim)" if few else "")
        # where no seed of either side reached the level, every pair ties at the budget: no comparison
        steps = _p_text(row["p_steps"]) if row["reached"] or row["reference_reached"] else "- (none reached it)"
        lines.append(
            f"| {threshold_label(row['threshold_m'])} | {budget_label(row['budget'])} | {row['strategy']} "
            f"| {seeds} | {row['mean_success']:.2f} vs {row['reference_mean_success']:.2f} "
            f"| {_p_text(row['p_mean'])} | {steps} "
            f"| {row['reached']}/{row['seeds']} vs {row['reference_reached']}/{row['reference_seeds']} |"
        )
    return "\n".join(lines) + "\n"


def csv_text(rows: Sequence[dict[str, Any]]) -> str:
    """The rows as CSV, each probability as its point, low and high columns."""
    text = io.StringIO()
    plain = [key for key in (rows[0] if rows else {}) if key not in ("p_mean", "p_steps")]
    parts = [f"{metric}_{part}" for metric in ("p_mean", "p_steps") for part in ("point", "low", "high")]
    writer = csv.DictWriter(text, fieldnames=plain + parts, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        flat = {key: row[key] for key in plain}
        for metric in ("p_mean", "p_steps"):
            flat.update(zip((f"{metric}_{p}" for p in ("point", "low", "high")), row[metric], strict=True))
        writer.writerow(flat)
    return text.getvalue()


def figure_data(cells: Sequence[Cell]) -> dict[str, dict[str, list[list[float]]]]:
    """Per panel and strategy, rows ``[threshold, IQM, low, high]``: what the figure shows, and what its PNG's
    digest covers."""
    panels = {f"steps to {level:g}": (lambda cell, level=level: cell.steps[level]) for level in LEVELS}
    panels["mean success over training"] = lambda cell: cell.means
    return {
        panel: {
            strategy: [
                [cell.threshold, *(round(v, 6) for v in iqm_interval(values(cell)))]
                for cell in cells
                if cell.strategy == strategy
            ]
            for strategy in sorted({cell.strategy for cell in cells})
        }
        for panel, values in panels.items()
    }


def plot_study(
    data: dict[str, dict[str, list[list[float]]]],
    thresholds: Sequence[float],
    budgets: dict[float, int],
    title: str,
    out: Path,
) -> None:
    """One panel per metric, the study's ``thresholds`` (m) on a log axis with the tightest on the right, IQM
    with its 95% interval per strategy. The steps panels mark each threshold's budget (env steps), where a seed
    that never reached the level is counted: a point there means "not reached"."""
    import matplotlib.pyplot as plt

    from baselines.experiments.plotting import data_digest, save_figure

    figure, axes = plt.subplots(1, len(data), figsize=(4.2 * len(data), 3.6))
    ticks = [t * 1000 for t in thresholds]
    for axis, (panel, lines) in zip(np.atleast_1d(axes), data.items(), strict=True):
        for strategy, points in lines.items():
            x, y, low, high = (np.array(column, dtype=float) for column in zip(*points, strict=True))
            axis.errorbar(x * 1000, y, yerr=[y - low, high - y], marker="o", capsize=3, label=strategy)
        if panel.startswith("steps"):
            shown = sorted(budgets)
            axis.scatter(
                [t * 1000 for t in shown],
                [budgets[t] for t in shown],
                marker="_",
                s=400,
                color="grey",
                zorder=0,
                label="budget: not reached",
            )
        axis.set_xscale("log")
        axis.set_xticks(ticks, [f"{t:g}" for t in ticks])
        axis.minorticks_off()
        axis.set_xlim(max(ticks) * 1.3, min(ticks) / 1.3)
        axis.set_xlabel("success threshold (mm)")
        axis.set_title(panel + (" (env steps)" if panel.startswith("steps") else ""), fontsize="medium")
        axis.grid(alpha=0.3)
    np.atleast_1d(axes)[0].legend(fontsize="small")
    figure.suptitle(title, fontsize="medium")
    save_figure(figure, out, data_digest(title, {**data, "budgets": sorted(budgets.items())}))


def write_results(
    out: Path, cells: Sequence[Cell], reference: str, thresholds: Sequence[float], title: str, absent: str
) -> None:
    """``precision.png``, ``precision.csv`` and ``precision.md`` (the table, then ``absent``) in ``out``."""
    rows = comparison_rows(cells, reference)
    budgets = {cell.threshold: cell.budget for cell in cells}
    plot_study(figure_data(cells), thresholds, budgets, title, out / "precision.png")
    atomic_write_text(out / "precision.csv", csv_text(rows))
    atomic_write_text(out / "precision.md", table_markdown(rows, reference) + absent)
