"""The leaderboard's rows and comparisons, computed from the evidence alone: the ``results.csv`` columns, one
row per entry, the comparison groups (everything but the strategy equal), the probabilities of improvement
over the reference strategy and the pools that aggregate over tasks."""

from __future__ import annotations

import csv
import hashlib
import io
import json
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from baselines.agent.metrics import LearningCurve, mean_std_curve, steps_to_success
from baselines.agent.run_settings import SETTINGS, settings_label
from baselines.experiments.evidence import Entry, run_commits
from baselines.experiments.statistics import iqm_interval, probability_of_improvement

__all__ = ["COLUMNS", "comparisons", "entry_row", "rows_from_entries"]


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


#: A claim that one strategy beats another needs at least this many seeds a side; comparisons with fewer
#: are shown, and said to be too few.
MIN_SEEDS_FOR_A_CLAIM = 5


def learning_curve(doc: dict[str, Any], metric: str) -> LearningCurve:
    evaluations = doc["evaluations"]
    return LearningCurve(
        np.array([e["timesteps"] for e in evaluations], dtype=np.int64),
        np.array([e[metric] for e in evaluations], dtype=float),
    )


def _steps(value: int | None) -> str:
    return "never" if value is None else str(value)


def _round(value: float) -> float:
    return round(float(value), 4)


def is_dirty(commit: str) -> bool:
    return commit == "unknown" or commit.endswith("-dirty")


def entry_row(entry: Entry) -> dict[str, Any]:
    """The ``results.csv`` row of ``entry``: the paper's mean ± std (population) over seeds, rliable's IQM
    with its 95% interval, the final-step success, sample efficiency and provenance."""
    docs, key = entry.seeds, entry.key
    curves = [learning_curve(doc, "success_rate") for doc in docs]
    maxima = np.array([curve.success.max() for curve in curves])
    lasts = np.array([curve.success[-1] for curve in curves])
    final_steps = np.array([doc["evaluations"][-1]["final_success_rate"] for doc in docs])
    means = seed_means(entry)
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
        "dirty": "yes" if any(is_dirty(commit) for commit in commits) else "no",
        "date": max(doc["provenance"]["created"] for doc in docs)[:10],
        "spec": entry.spec,
        "entry": entry.name,
        "stale": entry.stale,
    }


def rows_from_entries(entries: Sequence[Entry]) -> list[dict[str, Any]]:
    rows = [entry_row(entry) for entry in entries]
    rows.sort(key=lambda r: (r["env_id"], -float(r["distance_threshold"]), r["preset"], r["entry"]))
    return rows


def csv_text(rows: Sequence[dict[str, Any]]) -> str:
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows({name: "" if row[name] is None else row[name] for name in COLUMNS} for row in rows)
    return text.getvalue()


def comparison_groups(entries: Sequence[Entry]) -> dict[tuple, dict[str, Entry]]:
    """Entries by comparison group (everything but the strategy equal), then by strategy."""
    groups: dict[tuple, dict[str, Entry]] = defaultdict(dict)
    for entry in entries:
        key = entry.key
        groups[tuple(str(key[name]) for name in GROUP_FIELDS)][entry.key["strategy"]] = entry
    return dict(sorted(groups.items()))


def group_slug(group: dict[str, Entry]) -> str:
    """A readable file name stem for a comparison group; the hash tells apart groups that differ only in
    fields the name leaves out (protocol, training envs, episode length)."""
    key = next(iter(group.values())).key
    rotation = "" if key["rotation_threshold"] is None else f"_r{key['rotation_threshold']:g}"
    digest = hashlib.sha256(json.dumps([str(key[name]) for name in GROUP_FIELDS]).encode()).hexdigest()[:6]
    return (
        f"{key['env_id']}_d{key['distance_threshold']:g}{rotation}_{key['preset']}_{key['timesteps']}steps"
        f"_{settings_label(key)}_{digest}"
    )


def seed_maxima(entry: Entry) -> np.ndarray:
    """Each seed's max success rate over its evaluations (the paper's metric)."""
    return np.array([learning_curve(doc, "success_rate").success.max() for doc in entry.seeds])


def seed_means(entry: Entry) -> np.ndarray:
    """Each seed's mean success rate over all its evaluations: the area under its learning curve, which
    neither saturates nor takes the luck of one evaluation as max success does."""
    return np.array([learning_curve(doc, "success_rate").success.mean() for doc in entry.seeds])


def comparisons(entries: Sequence[Entry]) -> list[dict[str, Any]]:
    """P(strategy > future) on max success and on mean success over evaluations, per comparison group that
    has both, each with its 95% interval, and the seed counts of both sides."""
    found = []
    for group in comparison_groups(entries).values():
        if REFERENCE_STRATEGY not in group:
            continue
        reference = group[REFERENCE_STRATEGY]
        for strategy, entry in sorted(group.items()):
            if strategy == REFERENCE_STRATEGY:
                continue
            found.append(
                {
                    "group": group_slug(group),
                    "strategy": strategy,
                    "seeds": (len(entry.seeds), len(reference.seeds)),
                    **{
                        metric: probability_of_improvement(
                            scores(entry).reshape(-1, 1), scores(reference).reshape(-1, 1)
                        )
                        for metric, scores in (("max", seed_maxima), ("mean", seed_means))
                    },
                }
            )
    return found


@dataclass(frozen=True)
class Pool:
    """The comparisons of one preset and backend that an aggregate pools: per strategy, one array of seed
    scores per comparison (``maxima``: max success, ``means``: mean success over evaluations), seed counts free
    to differ; ``groups`` the comparisons, in the arrays' order."""

    maxima: dict[str, list[np.ndarray]]
    means: dict[str, list[np.ndarray]]
    groups: list[str]

    def seed_counts(self, index: int) -> str:
        """``"future 6, next_future 6"``: the seeds of each strategy in comparison ``index``."""
        return ", ".join(f"{name} {len(tasks[index])}" for name, tasks in sorted(self.maxima.items()))


def aggregate_scores(entries: Sequence[Entry]) -> dict[str, Pool]:
    """Per ``"<preset>, <backend>"`` (never pooled across them) every comparison group with two strategies or
    more, over the strategies that all of them have. Seed counts may differ between groups and strategies:
    the statistics weigh each comparison equally (:mod:`baselines.experiments.statistics`, pooled functions)."""
    pools: dict[str, list[dict[str, Entry]]] = defaultdict(list)
    for group in comparison_groups(entries).values():
        if len(group) > 1:
            key = next(iter(group.values())).key
            pools[f"{key['preset']}, {settings_label(key)}"].append(group)
    aggregated = {}
    for pool, groups in sorted(pools.items()):
        strategies = sorted(set.intersection(*(set(g) for g in groups)))
        if len(strategies) < 2:
            continue
        aggregated[pool] = Pool(
            {s: [seed_maxima(group[s]) for group in groups] for s in strategies},
            {s: [seed_means(group[s]) for group in groups] for s in strategies},
            [group_slug(group) for group in groups],
        )
    return aggregated


def profile_name(pool: str) -> str:
    return "performance_profiles_" + pool.replace(", ", "_") + ".png"
