"""What the leaderboard generates from its evidence: ``results.csv``, ``README.md`` (its prose in
``baselines/experiments/leaderboard/templates/leaderboard_*.md``), the headline summary table and the figures."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from baselines.agent.metrics import LearningCurve
from baselines.agent.run_settings import new_run_settings, settings_label
from baselines.errors import UserError
from baselines.experiments.board_lock import board_lock
from baselines.experiments.evidence import Entry, read_entries
from baselines.experiments.grid import DEFAULT_LEVEL
from baselines.experiments.leaderboard.table import (
    MIN_SEEDS_FOR_A_CLAIM,
    REFERENCE_STRATEGY,
    Pool,
    aggregate_scores,
    comparison_groups,
    comparisons,
    csv_text,
    group_slug,
    learning_curve,
    profile_name,
    rows_from_entries,
)
from baselines.experiments.plotting import data_digest, plot_curve_panel, seeds_label
from baselines.experiments.rundir import atomic_write_text
from baselines.experiments.statistics import plot_performance_profiles, pooled_improvement, pooled_iqm

__all__ = ["refuse_problems", "render_outputs", "render_readme", "summary_table"]


def thresholds_text(row: dict[str, Any]) -> str:
    rotation = row["rotation_threshold"]
    return f"{row['distance_threshold']:g} m" + ("" if rotation in (None, "") else f", {rotation:g} rad")


def interval_text(value: float, low: float, high: float) -> str:
    return f"{value:.2f} [{low:.2f}, {high:.2f}]"


def _row_interval(row: dict[str, Any], name: str) -> str:
    return interval_text(row[name], row[f"{name}_low"], row[f"{name}_high"])


def rows_table(rows: Sequence[dict[str, Any]], with_why: bool = False) -> list[str]:
    """The Markdown table of ``rows``; ``with_why`` adds the column that says why an entry is stale."""
    header = (
        "| env | thresholds | strategy | preset | steps | protocol | backend | dynamics | seeds "
        "| max success (mean ± std) | max success IQM [95% CI] | last success IQM [95% CI] "
        "| mean success over evaluations IQM [95% CI] | final-step success (last eval) | steps to level "
        "| commit | spec |"
    )
    lines = [header + (" stale because |" if with_why else ""), "|---" * (18 if with_why else 17) + "|"]
    for row in rows:
        dirty = " (dirty)" if row["dirty"] == "yes" else ""
        lines.append(
            f"| {row['env_id']} | {thresholds_text(row)} | {row['strategy']} | {row['preset']} "
            f"| {row['timesteps']} | {row['eval_freq']} x {row['eval_episodes']} | {settings_label(row)} "
            f"| `{row['dynamics_fingerprint']}` T={row['max_episode_steps']} | {row['seeds']} "
            f"| {row['max_success_mean']:.2f} ± {row['max_success_std']:.2f} "
            f"| {_row_interval(row, 'max_success_iqm')} "
            f"| {_row_interval(row, 'last_success_iqm')} "
            f"| {_row_interval(row, 'mean_success_iqm')} "
            f"| {row['last_final_step_success_mean']:.2f} ± {row['last_final_step_success_std']:.2f} "
            f"| {row['steps_to_level_mean_curve']} (level {row['success_level']}; per seed "
            f"{row['steps_to_level_per_seed']}) | {row['commit']}{dirty} | {row['spec'] or '-'} |"
            + (f" {row['stale']} |" if with_why else "")
        )
    return lines


def render_readme(
    rows: Sequence[dict[str, Any]],
    compared: Sequence[dict[str, Any]],
    aggregate: dict[str, tuple[dict[str, dict[str, Any]], Pool]],
    figures: Sequence[str],
) -> str:
    """``leaderboard/README.md``: the rows (current, then stale), the comparisons, the aggregate (per pool,
    each strategy's IQM with its interval, and the pool) and the figure links."""
    lines = _template("leaderboard_head.md")
    lines += rows_table([row for row in rows if not row["stale"]])
    stale = [row for row in rows if row["stale"]]
    if stale:
        lines += ["", *_template("leaderboard_stale.md"), *rows_table(stale, with_why=True)]
    if compared:
        lines += [
            "",
            *_template(
                "leaderboard_comparisons.md", reference=REFERENCE_STRATEGY, min_seeds=MIN_SEEDS_FOR_A_CLAIM
            ),
        ]
        lines += [_comparison_line(c) for c in compared]
    if aggregate:
        lines += ["", *_template("leaderboard_aggregate.md"), *_aggregate_lines(aggregate)]
    if figures:
        lines += ["", *_template("leaderboard_figures.md")]
        lines += [f"![{Path(name).stem}](figures/{name})" for name in figures]
    return "\n".join(lines) + "\n"


def _template(name: str, **values: Any) -> list[str]:
    """The lines of ``baselines/experiments/leaderboard/templates/<name>``, with ``values`` filled into its
    ``{fields}``."""
    text = (resources.files(__package__) / "templates" / name).read_text("utf-8")
    return (text.format(**values) if values else text).splitlines()


def _comparison_line(compared: dict[str, Any]) -> str:
    """The README's row of one comparison (:func:`~baselines.experiments.leaderboard.table.comparisons`)."""
    seeds = compared["seeds"]
    few = " (too few for a claim)" if min(seeds) < MIN_SEEDS_FOR_A_CLAIM else ""
    return (
        f"| {compared['group']} | {compared['strategy']} | {seeds[0]} / {seeds[1]}{few} "
        f"| {interval_text(*compared['max'])} | {interval_text(*compared['mean'])} |"
    )


def aggregate_statistics(pool: Pool) -> dict[str, dict[str, Any]]:
    """Per strategy of ``pool``: the IQM of max success and of mean success with their intervals, and for the
    others P(strategy > future) on the mean success (the first two over all comparisons, each weighing the
    same; the probability the mean over comparisons)."""
    found: dict[str, dict[str, Any]] = {name: {} for name in pool.maxima}
    for metric, scores in (("max", pool.maxima), ("mean", pool.means)):
        for name, values in pooled_iqm(scores).items():
            found[name][metric] = values
    if REFERENCE_STRATEGY in pool.means:
        for name in found:
            if name != REFERENCE_STRATEGY:
                found[name]["p_mean"] = pooled_improvement(pool.means[name], pool.means[REFERENCE_STRATEGY])
    return found


def _aggregate_lines(aggregate: dict[str, tuple[dict[str, dict[str, Any]], Pool]]) -> list[str]:
    """The aggregate table's rows, then one line per pool naming its comparisons with their seed counts."""
    lines = [
        f"| {pool} | {name} | {interval_text(*values['max'])} | {interval_text(*values['mean'])} "
        f"| {interval_text(*values['p_mean']) if 'p_mean' in values else '-'} |"
        for pool, (by_strategy, _) in aggregate.items()
        for name, values in sorted(by_strategy.items())
    ]
    lines.append("")
    for name, (_, pool) in aggregate.items():
        parts = [f"{group} ({pool.seed_counts(i)})" for i, group in enumerate(pool.groups)]
        lines.append(f"- {name}: {'; '.join(parts)}")
    return lines


def summary_table(board: Path) -> str:
    """The headline results: a compact Markdown table of the current entries trained with the default backend
    and run settings (the root README's results table; the leaderboard's README has every entry)."""
    entries, problems = read_entries(board / "evidence")
    refuse_problems(problems)
    default = settings_label(new_run_settings({}))
    rows = [row for row in rows_from_entries(entries) if not row["stale"] and settings_label(row) == default]
    lines = [
        "| env | threshold | strategy | preset | steps | seeds | max success | mean success over evaluations "
        "| steps to 0.9 (seed mean) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        level = row["steps_to_level_mean_curve"] if row["success_level"] == DEFAULT_LEVEL else "-"
        lines.append(
            f"| {row['env_id']} | {thresholds_text(row)} | {row['strategy']} | {row['preset']} "
            f"| {row['timesteps']} | {len(row['seeds'].split())} "
            f"| {row['max_success_mean']:.2f} ± {row['max_success_std']:.2f} "
            f"| {row['mean_success_mean']:.2f} ± {row['mean_success_std']:.2f} | {level} |"
        )
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class Outputs:
    """Everything the evidence generates, and the evidence's problems."""

    entries: list[Entry]  # stale ones included
    current: list[Entry]  # the entries comparisons, aggregates and figures are made of
    problems: list[str]
    csv_text: str
    readme: str
    pools: dict[str, Pool]
    figures: list[str]


def generated(board: Path) -> Outputs:
    """What the evidence generates. Stale entries have rows of their own and take part in nothing else."""
    entries, problems = read_entries(board / "evidence")
    rows = rows_from_entries(entries)
    current = [entry for entry in entries if not entry.stale]
    pools = aggregate_scores(current)
    aggregate = {name: (aggregate_statistics(pool), pool) for name, pool in pools.items()}
    figures = [f"{group_slug(group)}.png" for group in comparison_groups(current).values()]
    figures += [profile_name(name) for name in pools]
    readme = render_readme(rows, comparisons(current), aggregate, figures)
    return Outputs(entries, current, problems, csv_text(rows), readme, pools, figures)


@dataclass(frozen=True)
class Figure:
    """One generated figure: what it shows, and the digest of that data, which its PNG carries."""

    name: str
    title: str
    lines: dict[str, list[LearningCurve]] | None  # a group's learning curves, or
    scores: dict[str, list[np.ndarray]] | None  # a pool's max success per comparison (performance profiles)

    @property
    def digest(self) -> str:
        if self.lines is not None:
            shown: Any = {
                label: [[curve.timesteps.tolist(), curve.success.tolist()] for curve in curves]
                for label, curves in self.lines.items()
            }
        else:
            shown = {name: [np.asarray(v).tolist() for v in tasks] for name, tasks in (self.scores or {}).items()}
        return data_digest(self.title, shown)


def generated_figures(entries: Sequence[Entry], pools: dict[str, Pool]) -> list[Figure]:
    """Every figure ``render`` writes: one per comparison group, one performance profile per pool."""
    found = []
    for group in comparison_groups(entries).values():
        lines = {
            f"{strategy} ({seeds_label(len(entry.seeds))})": [
                learning_curve(doc, "success_rate") for doc in entry.seeds
            ]
            for strategy, entry in sorted(group.items())
        }
        key = next(iter(group.values())).key
        title = f"{key['env_id']} at {thresholds_text(key)} [{key['preset']}, {settings_label(key)}]"
        found.append(Figure(f"{group_slug(group)}.png", title, lines, None))
    for name, pool in pools.items():
        found.append(Figure(profile_name(name), f"max success rate tau ({name})", None, pool.maxima))
    return found


def plot_figures(board: Path, entries: Sequence[Entry], pools: dict[str, Pool]) -> None:
    figures = board / "figures"
    for stale in figures.glob("*.png"):
        stale.unlink()
    for figure in generated_figures(entries, pools):
        if figure.lines is not None:
            plot_curve_panel(figure.lines, figure.title, figures / figure.name, description=figure.digest)
        else:
            plot_performance_profiles(figure.scores, figures / figure.name, figure.title, figure.digest)


def refuse_problems(problems: Sequence[str]) -> None:
    """:class:`UserError` listing ``problems``, if any: files and figures come only from sound evidence."""
    if problems:
        raise UserError("the evidence has problems:\n  " + "\n  ".join(problems))


def render_outputs(board: Path) -> None:
    """Regenerate ``results.csv``, ``README.md`` and ``figures/`` from ``board/evidence``, under the board's
    lock (:func:`~baselines.experiments.board_lock.board_lock`)."""
    with board_lock(board):
        outputs = generated(board)
        refuse_problems(outputs.problems)
        atomic_write_text(board / "results.csv", outputs.csv_text)
        atomic_write_text(board / "README.md", outputs.readme)
        plot_figures(board, outputs.current, outputs.pools)
