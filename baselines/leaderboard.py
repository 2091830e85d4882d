"""``python -m baselines.leaderboard``: results anyone can check, computed from committed per-seed evidence.

Commands::

    python -m baselines.leaderboard add RUN_DIR [RUN_DIR ...] [--spec NAME] [--level 0.9] [--allow-dirty]
    python -m baselines.leaderboard verify       # recompute every row from the evidence; exit 0 iff all agree
    python -m baselines.leaderboard render       # regenerate results.csv, README.md and the figures
    python -m baselines.leaderboard summary      # the headline results, a compact Markdown table
    python -m baselines.leaderboard reproduce SPEC [SPEC ...] [--jobs 2]   # train every seed, then add
    python -m baselines.leaderboard reproduce SPEC --check [--seeds 0] [--until STEPS]  # does it reproduce here?
    python -m baselines.leaderboard plot ENTRY [ENTRY ...] --out FIG.png  # chosen entries on one panel
    python -m baselines.leaderboard seeds ENTRY [ENTRY ...] [--every 10000]  # their seeds, a Markdown table
    python -m baselines.leaderboard regroup      # move seed files to the entries their configuration names
    python -m baselines.leaderboard retire ENTRY [ENTRY ...] --why TEXT  # mark entries on other dynamics stale

``leaderboard/evidence/`` holds one directory per entry with a seed file per run (:mod:`baselines.evidence`);
``results.csv``, ``README.md`` and ``figures/`` are generated from the evidence alone. An entry is one
configuration: env, thresholds, strategy, preset, budget, evaluation protocol (frequency, episodes), training
envs, plugins, backend and env dynamics (fingerprint and episode length); anything else different is another
entry, never a replacement. ``add`` accepts a run only if it is complete, valid, consistent with the other
seeds and the named spec, from a clean commit (or ``--allow-dirty``, and then marked), and if every policy it
kept (:mod:`baselines.kept_policy`), evaluated again on its evaluation's recorded episodes, gives the outcomes
the record claims. Nothing of a submitted run is unpickled or executed.

A SPEC is a grid file (:mod:`baselines.grid`, or the name of one in ``leaderboard/specs/``) of one env, one
strategy and one threshold, over its ``seeds``; the run settings it does not name are a new run's defaults.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import io
import json
import sys
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, replace
from importlib import resources
from itertools import zip_longest
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from baselines.board_lock import board_lock
from baselines.errors import UserError, run_command
from baselines.evidence import (
    Entry,
    check_evidence,
    commit_fields,
    entry_key,
    evidence_from_run,
    read_entries,
    regroup_entries,
    run_commits,
    write_entry,
)
from baselines.grid import DEFAULT_LEVEL, Grid, load_grid, load_grid_file
from baselines.metrics import LearningCurve, mean_std_curve, steps_to_success
from baselines.run_settings import SETTINGS, new_run_settings, recorded_settings, settings_label
from baselines.run_spec import RunSpec
from baselines.rundir import RunDir, atomic_write_json, atomic_write_text, run_state

if TYPE_CHECKING:
    from baselines.sweep import Run  # imported where used: it pulls in the trainer

__all__ = ["COLUMNS", "main", "render_outputs", "rows_from_entries", "verify"]

COLUMNS = (
    "env_id",
    "distance_threshold",
    "rotation_threshold",
    "strategy",
    "preset",
    "timesteps",
    "eval_freq",
    "eval_episodes",
    "n_envs",
    "plugins",
    *SETTINGS,
    "dynamics_fingerprint",
    "max_episode_steps",
    "seeds",
    "max_success_mean",
    "max_success_std",
    "max_success_iqm",
    "max_success_iqm_low",
    "max_success_iqm_high",
    "last_success_mean",
    "last_success_std",
    "last_success_iqm",
    "last_success_iqm_low",
    "last_success_iqm_high",
    "last_final_step_success_mean",
    "last_final_step_success_std",
    "mean_success_mean",
    "mean_success_std",
    "mean_success_iqm",
    "mean_success_iqm_low",
    "mean_success_iqm_high",
    "success_level",
    "steps_to_level_mean_curve",
    "steps_to_level_per_seed",
    "wall_hours_per_seed",
    "commit",
    "dirty",
    "date",
    "spec",
    "entry",
    "stale",
)
#: Fields of an entry that name the comparison it belongs to (all but the strategy).
GROUP_FIELDS = tuple(name for name in COLUMNS[: COLUMNS.index("seeds")] if name not in ("strategy", "plugins"))
#: The strategy every other one is compared with (the paper's baseline).
REFERENCE_STRATEGY = "future"


# -- rows from evidence ---------------------------------------------------------------------------------------
def _curve(doc: dict[str, Any], metric: str) -> LearningCurve:
    evaluations = doc["evaluations"]
    return LearningCurve(
        np.array([e["timesteps"] for e in evaluations], dtype=np.int64),
        np.array([e[metric] for e in evaluations], dtype=float),
    )


def _steps(value: int | None) -> str:
    return "never" if value is None else str(value)


def _round(value: float) -> float:
    return round(float(value), 4)


def _is_dirty(commit: str) -> bool:
    return commit == "unknown" or commit.endswith("-dirty")


def entry_row(entry: Entry) -> dict[str, Any]:
    """The ``results.csv`` row of ``entry``: the paper's mean ± std (population) over seeds, rliable's IQM
    with its 95% interval, the final-step success, sample efficiency and provenance."""
    from baselines.statistics import iqm_interval

    docs, key = entry.seeds, entry.key
    curves = [_curve(doc, "success_rate") for doc in docs]
    maxima = np.array([curve.success.max() for curve in curves])
    lasts = np.array([curve.success[-1] for curve in curves])
    final_steps = np.array([doc["evaluations"][-1]["final_success_rate"] for doc in docs])
    means = _means(entry)
    mean_curve, _ = mean_std_curve(curves)
    max_iqm, lasts_iqm, means_iqm = iqm_interval(maxima), iqm_interval(lasts), iqm_interval(means)
    commits = sorted({commit for doc in docs for commit in run_commits(doc["provenance"])})
    return {
        **{name: key[name] for name in COLUMNS[: COLUMNS.index("seeds")] if name != "plugins"},
        "plugins": " ".join(key["plugins"]),
        "seeds": " ".join(str(doc["config"]["seed"]) for doc in docs),
        "max_success_mean": _round(maxima.mean()),
        "max_success_std": _round(maxima.std()),
        "max_success_iqm": _round(max_iqm[0]),
        "max_success_iqm_low": _round(max_iqm[1]),
        "max_success_iqm_high": _round(max_iqm[2]),
        "last_success_mean": _round(lasts.mean()),
        "last_success_std": _round(lasts.std()),
        "last_success_iqm": _round(lasts_iqm[0]),
        "last_success_iqm_low": _round(lasts_iqm[1]),
        "last_success_iqm_high": _round(lasts_iqm[2]),
        "last_final_step_success_mean": _round(final_steps.mean()),
        "last_final_step_success_std": _round(final_steps.std()),
        "mean_success_mean": _round(means.mean()),
        "mean_success_std": _round(means.std()),
        "mean_success_iqm": _round(means_iqm[0]),
        "mean_success_iqm_low": _round(means_iqm[1]),
        "mean_success_iqm_high": _round(means_iqm[2]),
        "success_level": entry.success_level,
        "steps_to_level_mean_curve": _steps(steps_to_success(mean_curve, entry.success_level)),
        "steps_to_level_per_seed": " ".join(_steps(steps_to_success(c, entry.success_level)) for c in curves),
        "wall_hours_per_seed": _round(np.mean([doc["provenance"]["wall_time_s"] for doc in docs]) / 3600),
        "commit": " ".join(commits),
        "dirty": "yes" if any(_is_dirty(commit) for commit in commits) else "no",
        "date": max(doc["provenance"]["created"] for doc in docs)[:10],
        "spec": entry.spec,
        "entry": entry.name,
        "stale": entry.stale,
    }


def rows_from_entries(entries: Sequence[Entry]) -> list[dict[str, Any]]:
    rows = [entry_row(entry) for entry in entries]
    rows.sort(key=lambda r: (r["env_id"], -float(r["distance_threshold"]), r["preset"], r["entry"]))
    return rows


def _csv_text(rows: Sequence[dict[str, Any]]) -> str:
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows({name: "" if row[name] is None else row[name] for name in COLUMNS} for row in rows)
    return text.getvalue()


# -- comparisons ------------------------------------------------------------------------------------------------
def _groups(entries: Sequence[Entry]) -> dict[tuple, dict[str, Entry]]:
    """Entries by comparison group (everything but the strategy equal), then by strategy."""
    groups: dict[tuple, dict[str, Entry]] = defaultdict(dict)
    for entry in entries:
        key = entry.key
        groups[tuple(str(key[name]) for name in GROUP_FIELDS)][entry.key["strategy"]] = entry
    return dict(sorted(groups.items()))


def _group_slug(group: dict[str, Entry]) -> str:
    """A readable file name stem for a comparison group; the hash tells apart groups that differ only in
    fields the name leaves out (protocol, training envs, episode length)."""
    key = next(iter(group.values())).key
    rotation = "" if key["rotation_threshold"] is None else f"_r{key['rotation_threshold']:g}"
    digest = hashlib.sha256(json.dumps([str(key[name]) for name in GROUP_FIELDS]).encode()).hexdigest()[:6]
    return (
        f"{key['env_id']}_d{key['distance_threshold']:g}{rotation}_{key['preset']}_{key['timesteps']}steps"
        f"_{settings_label(key)}_{digest}"
    )


def _maxima(entry: Entry) -> np.ndarray:
    """Each seed's max success rate over its evaluations (the paper's metric)."""
    return np.array([_curve(doc, "success_rate").success.max() for doc in entry.seeds])


def _means(entry: Entry) -> np.ndarray:
    """Each seed's mean success rate over all its evaluations: the area under its learning curve, which
    neither saturates nor takes the luck of one evaluation as max success does."""
    return np.array([_curve(doc, "success_rate").success.mean() for doc in entry.seeds])


#: A claim that one strategy beats another needs at least this many seeds a side; comparisons with fewer
#: are shown, and said to be too few.
MIN_SEEDS_FOR_A_CLAIM = 5


def comparisons(entries: Sequence[Entry]) -> list[dict[str, Any]]:
    """P(strategy > future) on max success and on mean success over evaluations, per comparison group that
    has both, each with its 95% interval, and the seed counts of both sides."""
    from baselines.statistics import probability_of_improvement

    found = []
    for group in _groups(entries).values():
        if REFERENCE_STRATEGY not in group:
            continue
        reference = group[REFERENCE_STRATEGY]
        for strategy, entry in sorted(group.items()):
            if strategy == REFERENCE_STRATEGY:
                continue
            found.append(
                {
                    "group": _group_slug(group),
                    "strategy": strategy,
                    "seeds": (len(entry.seeds), len(reference.seeds)),
                    **{
                        metric: probability_of_improvement(
                            scores(entry).reshape(-1, 1), scores(reference).reshape(-1, 1)
                        )
                        for metric, scores in (("max", _maxima), ("mean", _means))
                    },
                }
            )
    return found


@dataclass(frozen=True)
class _Pool:
    """The comparisons of one preset and backend that an aggregate pools: ``scores`` per strategy, the
    ``(runs, tasks)`` max-success matrix; ``groups`` the comparisons in it, ``left_out`` those of other seed
    counts."""

    scores: dict[str, np.ndarray]
    groups: list[str]
    left_out: list[str]


def _aggregate_scores(entries: Sequence[Entry]) -> dict[str, _Pool]:
    """Per ``"<preset>, <backend>"`` (never pooled) the comparison groups that have every strategy of that
    preset and backend, each with one seed count: rliable's matrices need equal runs per task, so a pool keeps
    the seed count that most of its groups have (on a tie the larger one) and names the groups it leaves out."""
    pools: dict[str, list[dict[str, Entry]]] = defaultdict(list)
    for group in _groups(entries).values():
        if len(group) > 1:
            key = next(iter(group.values())).key
            pools[f"{key['preset']}, {settings_label(key)}"].append(group)
    aggregated = {}
    for pool, groups in sorted(pools.items()):
        strategies = sorted(set.intersection(*(set(g) for g in groups)))
        if len(strategies) < 2:
            continue
        by_runs: dict[int, list[dict[str, Entry]]] = defaultdict(list)
        for group in groups:
            runs = {len(group[strategy].seeds) for strategy in strategies}
            if len(runs) == 1:
                by_runs[runs.pop()].append(group)
        if not by_runs:
            continue
        kept = max(by_runs.items(), key=lambda item: (len(item[1]), item[0]))[1]
        scores = {s: np.stack([_maxima(group[s]) for group in kept], axis=1) for s in strategies}
        left_out = [_group_slug(group) for group in groups if not any(group is k for k in kept)]
        aggregated[pool] = _Pool(scores, [_group_slug(group) for group in kept], left_out)
    return aggregated


def _profile_name(pool: str) -> str:
    return "performance_profiles_" + pool.replace(", ", "_") + ".png"


# -- README and figures -------------------------------------------------------------------------------------
def _thresholds(row: dict[str, Any]) -> str:
    rotation = row["rotation_threshold"]
    return f"{row['distance_threshold']:g} m" + ("" if rotation in (None, "") else f", {rotation:g} rad")


def _interval_text(value: float, low: float, high: float) -> str:
    return f"{value:.2f} [{low:.2f}, {high:.2f}]"


def _row_interval(row: dict[str, Any], name: str) -> str:
    return _interval_text(row[name], row[f"{name}_low"], row[f"{name}_high"])


def _rows_table(rows: Sequence[dict[str, Any]], with_why: bool = False) -> list[str]:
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
            f"| {row['env_id']} | {_thresholds(row)} | {row['strategy']} | {row['preset']} | {row['timesteps']} "
            f"| {row['eval_freq']} x {row['eval_episodes']} | {settings_label(row)} "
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
    aggregate: dict[str, tuple[dict[str, tuple[float, float, float]], _Pool]],
    figures: Sequence[str],
) -> str:
    """``leaderboard/README.md``: the rows (current, then stale), the comparisons, the aggregate (per pool,
    each strategy's IQM with its interval, and the pool) and the figure links."""
    lines = (resources.files("baselines") / "templates" / "leaderboard_head.md").read_text("utf-8").splitlines()
    lines += _rows_table([row for row in rows if not row["stale"]])
    stale = [row for row in rows if row["stale"]]
    if stale:
        lines += ["", "Stale entries, trained on other dynamics than today's envs (each with why):", ""]
        lines += _rows_table(stale, with_why=True)
    if compared:
        lines += [
            "",
            f"Probability of improvement over `{REFERENCE_STRATEGY}` (rliable; the probability that a run of the",
            "strategy beats a run of the reference on the same task, ties counting half), on max success and on",
            f"the mean success over evaluations. A claim needs at least {MIN_SEEDS_FOR_A_CLAIM} seeds a side:",
            "comparisons with fewer say so.",
            "",
            f"| comparison | strategy | seeds (strategy / {REFERENCE_STRATEGY}) "
            "| P(strategy > future), max success [95% CI] | P(strategy > future), mean success [95% CI] |",
            "|---|---|---|---|---|",
        ]
        for c in compared:
            few = " (too few for a claim)" if min(c["seeds"]) < MIN_SEEDS_FOR_A_CLAIM else ""
            lines.append(
                f"| {c['group']} | {c['strategy']} | {c['seeds'][0]} / {c['seeds'][1]}{few} "
                f"| {_interval_text(*c['max'])} | {_interval_text(*c['mean'])} |"
            )
    if aggregate:
        lines += [
            "",
            "Aggregate over tasks, per preset and backend (never pooled): IQM of max success over all runs of the",
            "comparisons that have every strategy, with one seed count per preset and backend (rliable's matrices",
            "need equal runs per task):",
            "",
            "| preset, backend | strategy | IQM of max success [95% CI] |",
            "|---|---|---|",
        ]
        lines += [
            f"| {pool} | {name} | {_interval_text(*values)} |"
            for pool, (by_strategy, _) in aggregate.items()
            for name, values in sorted(by_strategy.items())
        ]
        lines.append("")
        for name, (_, pool) in aggregate.items():
            runs = next(iter(pool.scores.values())).shape[0]
            left_out = f"; left out, other seed counts: {', '.join(pool.left_out)}" if pool.left_out else ""
            lines.append(f"- {name}: {runs} seeds each of {', '.join(pool.groups)}{left_out}")
    if figures:
        lines += ["", "Figures (learning curves: seed mean ± 1 std, from the evidence):", ""]
        lines += [f"![{Path(name).stem}](figures/{name})" for name in figures]
    return "\n".join(lines) + "\n"


def summary_table(board: Path) -> str:
    """The headline results: a compact Markdown table of the current entries trained with the default backend
    and run settings (the root README's results table; the leaderboard's README has every entry)."""
    entries, problems = read_entries(board / "evidence")
    _refuse_problems(problems)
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
            f"| {row['env_id']} | {_thresholds(row)} | {row['strategy']} | {row['preset']} | {row['timesteps']} "
            f"| {len(row['seeds'].split())} | {row['max_success_mean']:.2f} ± {row['max_success_std']:.2f} "
            f"| {row['mean_success_mean']:.2f} ± {row['mean_success_std']:.2f} | {level} |"
        )
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class _Outputs:
    """Everything the evidence generates, and the evidence's problems."""

    entries: list[Entry]  # stale ones included
    current: list[Entry]  # the entries comparisons, aggregates and figures are made of
    problems: list[str]
    csv_text: str
    readme: str
    pools: dict[str, _Pool]
    figures: list[str]


def _outputs(board: Path) -> _Outputs:
    """What the evidence generates. Stale entries have rows of their own and take part in nothing else."""
    from baselines.statistics import aggregate_iqm

    entries, problems = read_entries(board / "evidence")
    rows = rows_from_entries(entries)
    current = [entry for entry in entries if not entry.stale]
    pools = _aggregate_scores(current)
    aggregate = {name: (aggregate_iqm(pool.scores), pool) for name, pool in pools.items()}
    figures = [f"{_group_slug(group)}.png" for group in _groups(current).values()]
    figures += [_profile_name(name) for name in pools]
    readme = render_readme(rows, comparisons(current), aggregate, figures)
    return _Outputs(entries, current, problems, _csv_text(rows), readme, pools, figures)


@dataclass(frozen=True)
class _Figure:
    """One generated figure: what it shows, and the digest of that data, which its PNG carries."""

    name: str
    title: str
    lines: dict[str, list[LearningCurve]] | None  # a group's learning curves, or
    scores: dict[str, np.ndarray] | None  # a pool's scores (performance profiles)

    @property
    def digest(self) -> str:
        if self.lines is not None:
            shown: Any = {
                label: [[curve.timesteps.tolist(), curve.success.tolist()] for curve in curves]
                for label, curves in self.lines.items()
            }
        else:
            shown = {name: np.asarray(values).tolist() for name, values in (self.scores or {}).items()}
        text = json.dumps({"title": self.title, "shown": shown}, sort_keys=True)
        return "data sha256 " + hashlib.sha256(text.encode()).hexdigest()


def _figures(entries: Sequence[Entry], pools: dict[str, _Pool]) -> list[_Figure]:
    """Every figure ``render`` writes: one per comparison group, one performance profile per pool."""
    from baselines.plotting import seeds_label

    found = []
    for group in _groups(entries).values():
        lines = {
            f"{strategy} ({seeds_label(len(entry.seeds))})": [_curve(doc, "success_rate") for doc in entry.seeds]
            for strategy, entry in sorted(group.items())
        }
        key = next(iter(group.values())).key
        title = f"{key['env_id']} at {_thresholds(key)} [{key['preset']}, {settings_label(key)}]"
        found.append(_Figure(f"{_group_slug(group)}.png", title, lines, None))
    for name, pool in pools.items():
        found.append(_Figure(_profile_name(name), f"max success rate tau ({name})", None, pool.scores))
    return found


def _plot_figures(board: Path, entries: Sequence[Entry], pools: dict[str, _Pool]) -> None:
    from baselines.plotting import plot_curve_panel
    from baselines.statistics import plot_performance_profiles

    figures = board / "figures"
    for stale in figures.glob("*.png"):
        stale.unlink()
    for figure in _figures(entries, pools):
        if figure.lines is not None:
            plot_curve_panel(figure.lines, figure.title, figures / figure.name, description=figure.digest)
        else:
            plot_performance_profiles(figure.scores, figures / figure.name, figure.title, figure.digest)


def _refuse_problems(problems: Sequence[str]) -> None:
    """:class:`UserError` listing ``problems``, if any: files and figures come only from sound evidence."""
    if problems:
        raise UserError("the evidence has problems:\n  " + "\n  ".join(problems))


#: What tells plotted entries apart, besides the strategy: each part's text for an entry's key. The parts that
#: all plotted entries share make the title, the others each line's label.
_PLOT_PARTS = {
    "env": lambda key: key["env_id"],
    "thresholds": _thresholds,
    "preset": lambda key: key["preset"],
    "steps": lambda key: f"{key['timesteps']} steps",
    "protocol": lambda key: f"eval {key['eval_freq']} x {key['eval_episodes']}, {key['n_envs']} envs",
    "settings": settings_label,
    "plugins": lambda key: " + ".join(key["plugins"]),  # empty, and so left out, without plugins
    "dynamics": lambda key: f"dynamics {key['dynamics_fingerprint'][:6]} T={key['max_episode_steps']}",
}


def chosen_entries(board: Path, names: Sequence[str]) -> list[Entry]:
    """The entries ``names`` name, in their order: entry directory names (or paths to them) in
    ``board/evidence``, or names of the spec an entry was added under (a spec with several entries, of other
    dynamics say, is an error listing them, to be named one by one)."""
    entries, problems = read_entries(board / "evidence")
    _refuse_problems(problems)
    by_name = {entry.name: entry for entry in entries}
    by_spec = defaultdict(list)
    for entry in entries:
        by_spec[entry.spec].append(entry.name)
    wanted, unknown = [], []
    for name in names:
        name = Path(name).name
        if name in by_name:
            wanted.append(name)
        elif len(by_spec.get(name, ())) == 1:
            wanted.append(by_spec[name][0])
        elif name in by_spec:
            raise UserError(f"spec {name} has {len(by_spec[name])} entries, name one: {', '.join(by_spec[name])}")
        else:
            unknown.append(name)
    if unknown:
        raise UserError(f"no such entries or specs in {board / 'evidence'}: {', '.join(unknown)}")
    if len(set(wanted)) != len(wanted):
        raise UserError(f"entries named twice: {', '.join(sorted({n for n in wanted if wanted.count(n) > 1}))}")
    return [by_name[name] for name in wanted]


def what_differs(entries: Sequence[Entry]) -> tuple[list[dict[str, str]], list[str], list[str]]:
    """``(texts, shared, differences)`` of ``entries``: each entry's text of every part of :data:`_PLOT_PARTS`,
    the parts all entries share, and per entry the texts of the parts that differ (empty where none do)."""
    texts = [{part: text(entry.key) for part, text in _PLOT_PARTS.items()} for entry in entries]
    shared = [part for part in _PLOT_PARTS if len({t[part] for t in texts}) == 1]
    differences = [
        ", ".join(text[part] or "no plugins" for part in _PLOT_PARTS if part not in shared) for text in texts
    ]
    return texts, shared, differences


def plot_entries(board: Path, names: Sequence[str], out: Path, metric: str = "success_rate") -> None:
    """One panel of the named entries' learning curves (seed mean ± 1 std, from the evidence), for comparisons
    that the rendered figures keep apart (backends, dynamics, presets). ``names`` are entry directory names
    (or paths to them); the title holds what the entries share, each label the strategy and what differs."""
    from baselines.plotting import plot_curve_panel, seeds_label

    chosen = chosen_entries(board, names)
    texts, shared, differences = what_differs(chosen)
    lines = {}
    for entry, differing in zip(chosen, differences, strict=True):
        settings = f" [{differing}]" if differing else ""
        label = f"{entry.key['strategy']}{settings} ({seeds_label(len(entry.seeds))})"
        if label in lines:  # keys whose texts agree (fingerprints equal in 6 digits): the names tell them apart
            label = f"{label} {entry.name}"
        lines[label] = [_curve(doc, metric) for doc in entry.seeds]
    # Two title lines: the task and budget, then the rest that all entries share.
    first = [part for part in shared if part in ("env", "thresholds", "preset", "steps")]
    title = "\n".join(
        ", ".join(text for part in parts if (text := texts[0][part]))
        for parts in (first, [part for part in shared if part not in first])
    ).strip()
    plot_curve_panel(lines, title, out, ylabel=metric.replace("_", " "))


def render_outputs(board: Path) -> None:
    """Regenerate ``results.csv``, ``README.md`` and ``figures/`` from ``board/evidence``, under the board's
    lock (:func:`~baselines.board_lock.board_lock`)."""
    with board_lock(board):
        outputs = _outputs(board)
        _refuse_problems(outputs.problems)
        atomic_write_text(board / "results.csv", outputs.csv_text)
        atomic_write_text(board / "README.md", outputs.readme)
        _plot_figures(board, outputs.current, outputs.pools)


def _today_fingerprints(entries: Sequence[Entry]) -> dict[str, str]:
    from baselines.provenance import dynamics

    return {
        env_id: dynamics(env_id)["dynamics_fingerprint"] for env_id in sorted({e.key["env_id"] for e in entries})
    }


def _other_dynamics(entry: Entry, today: dict[str, str]) -> str:
    """How ``entry``'s dynamics differ from today's env ("" where they do not)."""
    recorded, now = entry.key["dynamics_fingerprint"], today[entry.key["env_id"]]
    return "" if recorded == now else f"dynamics {recorded}, today's {entry.key['env_id']} has {now}"


def verify(board: Path) -> tuple[list[str], list[str]]:
    """``(problems, stale)``: every disagreement between the evidence and the generated files, every entry
    whose dynamics differ from today's envs without being marked stale (or is marked stale and does not),
    and the entries on other dynamics, each with how they differ."""
    outputs = _outputs(board)
    entries, problems = outputs.entries, outputs.problems
    for name, text in (("results.csv", outputs.csv_text), ("README.md", outputs.readme)):
        path = board / name
        if not path.exists() or path.read_text(encoding="utf-8") != text:
            problems.append(f"{path}: differs from what the evidence gives (run `render`)")
    from baselines.plotting import png_description

    for figure in _figures(outputs.current, outputs.pools):
        path = board / "figures" / figure.name
        if not path.exists():
            problems.append(f"{path}: missing (run `render`)")
        elif png_description(path) != figure.digest:
            problems.append(f"{path}: shows other data than the evidence gives (run `render`)")
    problems += _spec_problems(board, entries)
    for entry in entries:
        commits = {commit for doc in entry.seeds for commit in run_commits(doc["provenance"])}
        if any(_is_dirty(commit) for commit in commits) and not entry.allow_dirty:
            problems.append(f"{entry.name}: dirty or unknown commit {sorted(commits)} without allow_dirty")
    today = _today_fingerprints(entries)
    stale = []
    for entry in entries:
        differs = _other_dynamics(entry, today)
        if differs:
            stale.append(f"{entry.name}: {differs}")
        if differs and not entry.stale:
            problems.append(
                f"{entry.name}: trained on {differs}: rerun it (`reproduce`), or mark it stale (`retire`)"
            )
        elif entry.stale and not differs:
            problems.append(f"{entry.name}: marked stale ({entry.stale}) but its dynamics are today's")
    return problems, stale


def _spec_problems(board: Path, entries: Sequence[Entry]) -> list[str]:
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
                f"{where}: {m}, spec {entry.spec} changed?" for m in _spec_mismatches(doc, entry.spec, spec)
            ]
    return problems


def _spec_mismatches(doc: dict[str, Any], name: str, spec: Grid) -> list[str]:
    """How the seed file ``doc`` differs from spec ``name``: its seed, each configuration field and each run
    setting, each named by where it lives in the record."""
    seed = doc["config"]["seed"]
    found = [f"config.seed: {seed} is not a seed of spec {name}"] if seed not in spec.seeds else []
    recorded = RunSpec.from_json({**doc["config"], **recorded_settings(doc["provenance"])})
    return found + [
        f"{'provenance' if field in SETTINGS else 'config'}.{field} {have!r} (spec: {wanted!r})"
        for field, have, wanted in recorded.differences(_seed_spec(spec, seed))
    ]


def _seed_spec(spec: Grid, seed: int) -> RunSpec:
    """The run of the one-entry grid ``spec`` with ``seed`` (one of its seeds or not)."""
    return replace(spec.runs[0], seed=seed)


def retire(board: Path, names: Sequence[str], why: str) -> list[Entry]:
    """Mark the entries ``names`` name as stale, with ``why``: each must be trained on other dynamics than
    today's envs. Re-renders; returns the entries marked."""
    if not why.strip():
        raise UserError("--why: say why the entries are stale (what their dynamics were)")
    chosen = chosen_entries(board, names)
    today = _today_fingerprints(chosen)
    current = [entry.name for entry in chosen if not _other_dynamics(entry, today)]
    if current:
        raise UserError(f"on today's dynamics, so not stale: {', '.join(current)}")
    with board_lock(board):
        for entry in chosen:
            meta_file = board / "evidence" / entry.name / "entry.json"
            meta = json.loads(meta_file.read_text(encoding="utf-8"))
            atomic_write_json(meta_file, {**meta, "stale": why.strip()})
        render_outputs(board)
    return chosen


# -- adding runs ---------------------------------------------------------------------------------------------
def load_spec(board: Path, name_or_path: str) -> tuple[str, Grid]:
    """``(name, spec)`` from a spec file path or the name of a file in ``board/specs``: a grid of one env,
    strategy and threshold (:mod:`baselines.grid`) whose unnamed run settings are a new run's defaults,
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


def _reevaluate(run: RunDir, doc: dict[str, Any], device: str) -> list[str]:
    """Every evaluation of the run again, each with the policy it kept (:mod:`baselines.kept_policy`, plain
    arrays loaded into an agent built from the validated configuration: nothing of the run is unpickled), on
    its recorded episodes; the problems where a kept policy is missing, is not the one recorded, or gives
    other outcomes than the record."""
    from baselines.evaluation import evaluate, make_eval_env
    from baselines.kept_policy import load_policy_arrays, policy_digest, read_policy
    from baselines.training import build_policy

    evaluations = doc["evaluations"]
    if "policy_sha256" not in evaluations[0]:
        return [f"{run.path}: evaluations: no kept policies (a run of an older ppb train): retrain it to add it"]
    config = RunSpec.from_json({**doc["config"], **recorded_settings(doc["provenance"])})  # checked by now
    model = build_policy(config, config.settings, device)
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
    from baselines.provenance import dynamics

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
        if not run.exists():
            problems.append(f"{run.path}: config.json: not a run directory")
            continue
        if not run.read_metrics(missing_ok=True)["complete"]:
            problems.append(f"{run.path}: metrics.json complete: false (resume the run first)")
            continue
        if not run.final_model.exists():
            problems.append(f"{run.path}: final_model.zip: missing")
            continue
        try:
            doc = evidence_from_run(run)
        except UserError as error:
            problems.append(str(error))
            continue
        found = check_evidence(doc, str(run.path))
        if not found:
            found += _dynamics_problems(run, doc)
        if not allow_dirty:
            found += [
                f"{run.path}: {field}: {commit} is dirty or unknown (--allow-dirty to add it)"
                for field, commit in commit_fields(doc["provenance"])
                if _is_dirty(commit)
            ]
        if spec is not None and not found:
            found += [f"{run.path}: {mismatch}" for mismatch in _spec_mismatches(doc, *spec)]
        problems += found
        if not found:
            docs.append((run, doc))
    if docs:
        first_key = entry_key(docs[0][1])
        for run, doc in docs[1:]:
            key = entry_key(doc)
            different = [name for name in key if key[name] != first_key[name]]
            if different:
                problems.append(f"{run.path}: {', '.join(different)}: differ from {docs[0][0].path}")
        seeds = [doc["config"]["seed"] for _, doc in docs]
        if len(set(seeds)) != len(seeds):
            problems.append(f"config.seed: the runs repeat seeds {sorted(seeds)}")
    if not problems:
        for run, doc in docs:
            problems += _reevaluate(run, doc, device)
    if problems:
        raise UserError("rejected:\n  " + "\n  ".join(problems))
    return [doc for _, doc in docs]


def add_runs(board: Path, runs: Sequence[RunDir], spec_name: str, level: float | None, allow_dirty: bool) -> Entry:
    """Validate ``runs``, write their evidence (adding to the entry of their configuration), and re-render."""
    spec = load_spec(board, spec_name) if spec_name else None
    if level is None:
        level = spec[1].success_level if spec else DEFAULT_LEVEL
    if not 0 < level <= 1:
        raise UserError(f"--level must be in (0, 1], got {level}")
    docs = validate_runs(runs, spec, allow_dirty)
    with board_lock(board):
        return _add_docs(board, docs, spec, level, allow_dirty)


def _add_docs(
    board: Path,
    docs: list[dict[str, Any]],
    spec: tuple[str, Grid] | None,
    level: float,
    allow_dirty: bool,
) -> Entry:
    entries, problems = read_entries(board / "evidence")
    if problems:
        raise UserError("the existing evidence has problems (fix them first):\n  " + "\n  ".join(problems))
    key = entry_key(docs[0])
    existing = next((entry for entry in entries if entry.key == key), None)
    if existing is not None:
        held = {doc["config"]["seed"] for doc in existing.seeds}
        repeated = sorted(held & {doc["config"]["seed"] for doc in docs})
        if repeated:
            raise UserError(f"entry {existing.name} already has seeds {repeated}")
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


# -- reproducing specs ---------------------------------------------------------------------------------------
def _seed_dir(runs_root: Path, name: str, seed: int) -> Path:
    """Where ``reproduce`` trains seed ``seed`` of spec ``name``."""
    return runs_root / name / f"seed{seed}"


def _spec_run(spec: RunSpec, path: Path) -> Run:
    """The :class:`baselines.sweep.Run` that trains ``spec`` in ``path``, with the directory's state;
    :class:`UserError` if it holds another run (:func:`~baselines.rundir.run_state`)."""
    from baselines.sweep import Run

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
    do, with its executor flags in ``executor`` (:func:`baselines.sweep.add_executor_arguments`: here one
    thread each, output in ``<run dir>.log``, stopped with this process; or Ray Tune trials on a cluster), and
    the same command again resumes them."""
    from baselines import sweep

    sweep.check_executor(executor)
    loaded = [load_spec(board, name) for name in specs]
    if seeds is not None:
        for name, spec in loaded:
            if missing := [seed for seed in seeds if seed not in spec.seeds]:
                raise UserError(
                    f"spec {name} has no seed {', '.join(map(str, missing))} (its seeds: "
                    f"{', '.join(map(str, spec.seeds))})"
                )
    chosen = [(name, [run for run in spec.runs if seeds is None or run.seed in seeds]) for name, spec in loaded]
    runs = [
        _spec_run(spec, _seed_dir(runs_root, name, spec.seed))
        for nth in zip_longest(*(specs for _, specs in chosen))  # the n-th seed of every spec
        for (name, _), spec in zip(chosen, nth, strict=True)
        if spec is not None
    ]
    todo = [run for run in runs if run.state != "done"]
    if todo:
        jobs = "Ray Tune trials" if executor.executor == "ray" else f"{sweep.jobs_at_once(executor)} at a time"
        print(f"{len(todo)} runs to train, {jobs} (each logs to <run dir>.log):", flush=True)
        print("\n".join(f"  {run.path}" for run in todo), flush=True)
    progress = sweep.Progress(todo, len(runs) - len(todo), 0, label="reproduce")
    failed = sweep.train_runs(todo, executor, runs_root, progress) if todo else {}
    if failed:
        raise UserError("training failed for " + ", ".join(f"{path} ({why})" for path, why in failed.items()))
    entries, _ = read_entries(board / "evidence")
    for name, specs in chosen:
        runs = [
            run
            for run in (RunDir(_seed_dir(runs_root, name, spec.seed)) for spec in specs)
            if not _held(entries, run)
        ]
        if runs:
            entry = add_runs(board, runs, name, None, allow_dirty)
            print(f"added {name}: seeds {' '.join(str(d['config']['seed']) for d in entry.seeds)}")


def _committed_entry(board: Path, name: str, spec: Grid) -> Entry:
    """The current entry that spec ``name`` added, on today's dynamics (:class:`UserError` if there is none)."""
    from baselines.provenance import dynamics

    entries, problems = read_entries(board / "evidence")
    _refuse_problems(problems)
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
    they agree with the committed evidence (:mod:`baselines.agreement`), and, with ``report``, write that
    with the machines of both sides to a Markdown file. Nothing is added to the leaderboard. True where every
    seed is within :data:`~baselines.agreement.TOLERANCE`."""
    from baselines import sweep
    from baselines.agreement import agreement, agreement_table, machine_text
    from baselines.provenance import utc_now

    sweep.check_executor(executor)
    planned = []
    for name in specs:
        name, spec = load_spec(board, name)
        entry = _committed_entry(board, name, spec)
        held = {doc["config"]["seed"]: doc for doc in entry.seeds}
        chosen = sorted(held) if seeds is None else list(seeds)
        if missing := [seed for seed in chosen if seed not in held]:
            raise UserError(
                f"entry {entry.name} has no seed {', '.join(map(str, missing))} (it has {sorted(held)})"
            )
        full = spec.runs[0]
        budget = full.timesteps if until is None else until
        if not 0 < budget <= full.timesteps or budget % full.eval_freq:
            raise UserError(
                f"--until {until}: must be a multiple of spec {name}'s evaluation period {full.eval_freq}, at "
                f"most its budget {full.timesteps}"
            )
        folder = runs_root / "check" / (name if until is None else f"{name}_until{until}")
        for seed in chosen:
            run = _spec_run(_seed_spec(spec, seed).with_timesteps(budget), folder / f"seed{seed}")
            planned.append((name, entry, held[seed], run))
    todo = [run for *_, run in planned if run.state != "done"]
    if todo:
        print(f"{len(todo)} runs to train (each logs to <run dir>.log):", flush=True)
        print("\n".join(f"  {run.path}" for run in todo), flush=True)
        failed = sweep.train_runs(todo, executor, runs_root, sweep.Progress(todo, 0, 0, label="check"))
        if failed:
            raise UserError("training failed for " + ", ".join(f"{path} ({why})" for path, why in failed.items()))
    ok, sections = True, []
    for name in dict.fromkeys(name for name, *_ in planned):
        rows = [(entry, doc, run) for spec_name, entry, doc, run in planned if spec_name == name]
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
        ok = ok and not any(a.outside() for a in found)
        machines = [
            f"- seed {doc['config']['seed']}: committed on {machine_text(doc['provenance']['hardware'])}; "
            f"rerun on {machine_text(RunDir(run.path).read_config_json()['hardware'])}"
            for _, doc, run in rows
        ]
        sections.append(
            f"### `{name}` (committed / rerun)\n\nEntry `{entry.name}`.\n\n"
            + agreement_table(found, entry.success_level)
            + "\n"
            + "\n".join(machines)
            + "\n"
        )
        print("\n" + sections[-1], end="")
    if report is not None:
        atomic_write_text(report, f"Checked {utc_now()[:10]} with `reproduce --check`.\n\n" + "\n".join(sections))
        print(f"wrote {report}")
    return ok


# -- command line -------------------------------------------------------------------------------------------
def _command(args: argparse.Namespace) -> int:
    board = Path(args.dir)
    if args.command == "reproduce":
        from baselines.sweep import parse_seeds

        seeds = parse_seeds(args.seeds) if args.seeds else None
        if args.check:
            report = Path(args.report) if args.report else None
            reproduced = check_reproduction(
                board, args.specs, Path(args.runs_root), args, seeds, args.until, report
            )
            print("every seed reproduces" if reproduced else "some seeds are outside the tolerance", flush=True)
            return 0 if reproduced else 1
        if args.until is not None or args.report:
            raise UserError("--until and --report go with --check")
        reproduce(board, args.specs, Path(args.runs_root), args, args.allow_dirty, seeds)
    elif args.command == "add":
        entry = add_runs(board, [RunDir(path) for path in args.run_dirs], args.spec, args.level, args.allow_dirty)
        print(f"added to {entry.name}: seeds {' '.join(str(doc['config']['seed']) for doc in entry.seeds)}")
    elif args.command == "verify":
        problems, stale = verify(board)
        n_entries = len(read_entries(board / "evidence")[0])
        if stale:
            print(f"{len(stale)} of {n_entries} entries are on other dynamics than today's envs:")
            print("\n".join(f"  stale: {line}" for line in stale))
        if problems:
            print("verify failed:\n  " + "\n  ".join(problems), file=sys.stderr)
            return 1
        print(f"verified {n_entries} entries: every row agrees with its evidence ({len(stale)} stale)")
        return 0
    elif args.command == "summary":
        print(summary_table(board), end="")
        return 0
    elif args.command == "retire":
        marked = retire(board, args.entries, args.why)
        print(f"marked stale: {', '.join(entry.name for entry in marked)}")
    elif args.command == "plot":
        plot_entries(board, args.entries, Path(args.out), args.metric)
        print(f"wrote {args.out}")
        return 0
    elif args.command == "seeds":
        from baselines.seed_table import seed_table

        chosen = chosen_entries(board, args.entries)
        print(seed_table(chosen, args.every, labels=what_differs(chosen)[2]), end="")
        return 0
    elif args.command == "regroup":
        with board_lock(board):
            moves = regroup_entries(board / "evidence")
            if moves:
                render_outputs(board)
        for source, destination in moves:
            print(f"{source} -> {destination.parent.name}/")
        print(f"moved {len(moves)} seed files")
        if not moves:
            return 0
    else:
        render_outputs(board)
    print(f"updated {board / 'results.csv'}, {board / 'README.md'} and {board / 'figures'}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    from baselines.commands.plot import add_figure_arguments
    from baselines.sweep import add_executor_arguments

    parser = argparse.ArgumentParser(prog="python -m baselines.leaderboard", description=__doc__.splitlines()[0])
    parser.add_argument("--dir", default="leaderboard", help="leaderboard directory (default ./leaderboard)")
    commands = parser.add_subparsers(dest="command", required=True)
    entry_help = "entry directory name (or path) in DIR/evidence, or the name of the spec it was added under"
    rep = commands.add_parser("reproduce", help="train the seeds of specs, then add their entries")
    rep.add_argument("specs", nargs="+", metavar="SPEC", help="spec file, or name of one in DIR/specs")
    rep.add_argument("--runs-root", default="runs/leaderboard", help="where run directories go")
    rep.add_argument(
        "--seeds", help="train only these of each spec's seeds, a range 0-2 or a list 1,2 (default: all of them)"
    )
    rep.add_argument("--allow-dirty", action="store_true", help="accept runs from a dirty or unknown commit")
    rep.add_argument(
        "--check",
        action="store_true",
        help="retrain seeds of the committed entry under RUNS_ROOT/check and report seed by seed how they agree "
        "with its evidence (exit 1 outside the tolerance); adds nothing",
    )
    rep.add_argument(
        "--until",
        type=int,
        metavar="STEPS",
        help="with --check: retrain and compare only the first STEPS env steps",
    )
    rep.add_argument("--report", metavar="FILE.md", help="with --check: also write the comparison to FILE.md")
    add_executor_arguments(rep)
    add = commands.add_parser(
        "add",
        help="add finished runs (one configuration, one or more seeds)",
        description="Add finished runs of one configuration (one or more seeds) as a leaderboard entry. Each "
        "RUN_DIR is a directory `ppb train` wrote, holding config.json (the configuration and provenance), "
        "metrics.json with complete: true and an evaluation at every eval_freq steps up to the budget, each "
        "with its episodes' outcomes, final_model.zip, and policies/ (the actor each evaluation evaluated, as "
        "plain arrays). A run is refused, naming the run and the field, when it is incomplete, out of range, "
        "labelled inconsistently, trained on other dynamics than today's envs, from a dirty or unknown commit "
        "(unless --allow-dirty), of another configuration than the other seeds or the --spec, or when any kept "
        "policy, evaluated again on its evaluation's recorded episodes, does not give the recorded outcomes. "
        "Nothing of a run is unpickled or executed.",
    )
    add.add_argument("run_dirs", nargs="+", metavar="RUN_DIR")
    add.add_argument("--spec", default="", help="name of the spec the runs follow, checked field by field")
    add.add_argument(
        "--level",
        type=float,
        help=f"success level for sample efficiency (default: the spec's, or {DEFAULT_LEVEL})",
    )
    add.add_argument(
        "--allow-dirty", action="store_true", help="accept runs from a dirty or unknown commit (marked as such)"
    )
    commands.add_parser("verify", help="recompute every row from the evidence; exit 0 only if all agree")
    commands.add_parser("render", help="regenerate results.csv, README.md and figures/ from the evidence")
    commands.add_parser(
        "summary", help="the headline results (default backend, current entries) as a compact Markdown table"
    )
    retire_parser = commands.add_parser(
        "retire",
        help="mark entries trained on other dynamics than today's envs as stale (their own table, no comparisons)",
    )
    retire_parser.add_argument("entries", nargs="+", metavar="ENTRY", help=entry_help)
    retire_parser.add_argument("--why", required=True, help="what their dynamics were (shown beside them)")
    commands.add_parser(
        "regroup",
        help="move seed files into the entry directories their configuration names (merging entries), then "
        "render; for evidence named by an earlier fingerprint recipe",
    )
    plot = commands.add_parser(
        "plot", help="one figure of chosen entries' learning curves (across backends, dynamics, presets)"
    )
    plot.add_argument("entries", nargs="+", metavar="ENTRY", help=entry_help)
    add_figure_arguments(plot)
    seeds = commands.add_parser(
        "seeds", help="chosen entries seed by seed, as a Markdown table (the README's result tables)"
    )
    seeds.add_argument("entries", nargs="+", metavar="ENTRY", help=entry_help)
    seeds.add_argument(
        "--every", type=int, help="success rate every this many env steps (default: every evaluation)"
    )
    return run_command(_command, parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
