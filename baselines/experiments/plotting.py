"""Figures: learning curves (seed mean with a one-standard-deviation band) and precision curves."""

from __future__ import annotations

import hashlib
import json
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import NullFormatter  # noqa: E402

from baselines.agent.evaluation import EvalResult  # noqa: E402
from baselines.agent.metrics import LearningCurve, mean_std_curve  # noqa: E402
from baselines.experiments.rundir import RunDir  # noqa: E402

__all__ = [
    "data_digest",
    "plot_curve_panel",
    "plot_learning_curves",
    "plot_precision_curve",
    "save_figure",
    "seeds_label",
]


def seeds_label(count: int) -> str:
    """ "1 seed", "3 seeds": the legend's count of the curves a line averages."""
    return f"{count} seed" if count == 1 else f"{count} seeds"


def _thresholds(distance: float, rotation: float | None) -> str:
    return f"{distance:g} m" + ("" if rotation is None else f", {rotation:g} rad")


def _draw_curves(axis, lines: dict[str, Sequence[LearningCurve]], title: str, ylabel: str) -> None:
    """On ``axis``, per label the seed mean of its learning curves with a one-(population)-std band."""
    for label, curves in lines.items():
        mean, std = mean_std_curve(list(curves))
        line = axis.plot(mean.timesteps, mean.success, label=label)[0]
        axis.fill_between(
            mean.timesteps, mean.success - std, mean.success + std, color=line.get_color(), alpha=0.2
        )
    axis.set_title(title, fontsize="medium")
    axis.set_xlabel("env steps")
    axis.set_ylabel(f"{ylabel} (mean ± 1 std over seeds)")
    axis.set_ylim(-0.02, 1.02)
    axis.grid(alpha=0.3)
    axis.legend(loc="lower right", fontsize="small")


def save_figure(figure, out: Path, description: str | None = None) -> None:
    """Write ``figure`` as a PNG; ``description`` goes into its ``Description`` text chunk (the leaderboard
    writes there a digest of the data a figure shows, which ``verify`` checks)."""
    figure.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out, dpi=120, metadata={"Description": description} if description else None)
    plt.close(figure)


def data_digest(title: str, shown: Any) -> str:
    """What a generated figure carries in its ``Description``: the SHA-256 of its title and of the JSON data it
    shows, which ``verify`` recomputes from the evidence."""
    text = json.dumps({"title": title, "shown": shown}, sort_keys=True)
    return "data sha256 " + hashlib.sha256(text.encode()).hexdigest()


def png_description(path: Path) -> str | None:
    """The ``Description`` text chunk of the PNG at ``path`` (``None`` where it has none)."""
    import struct

    data = path.read_bytes()
    offset = 8  # the signature
    while offset + 8 <= len(data):
        (length,), kind = struct.unpack(">I", data[offset : offset + 4]), data[offset + 4 : offset + 8]
        body = data[offset + 8 : offset + 8 + length]
        if kind == b"tEXt" and body.startswith(b"Description\0"):
            return body.split(b"\0", 1)[1].decode("latin-1")
        offset += 12 + length
    return None


def plot_learning_curves(runs: Sequence[RunDir], out: Path, metric: str = "success_rate") -> None:
    """One panel per (env, thresholds); in each, one line per (strategy, preset, backend with its run
    settings that are not a new run's defaults): the mean ``metric`` over the runs' seeds against env steps,
    with a band of one (population) standard deviation."""
    from baselines.agent.run_settings import recorded_settings, settings_label

    panels: dict[tuple, dict[tuple, list[RunDir]]] = defaultdict(lambda: defaultdict(list))
    for run in runs:
        config = run.read_config()
        panel = (config.env_id, config.distance_threshold, config.rotation_threshold)
        backend = settings_label(recorded_settings(run.read_config_json()))
        panels[panel][(config.strategy, config.preset, backend)].append(run)
    figure, axes = plt.subplots(1, len(panels), figsize=(6 * len(panels), 4.2), squeeze=False)
    for axis, ((env_id, distance, rotation), groups) in zip(axes[0], sorted(panels.items()), strict=True):
        lines = {
            f"{strategy} [{preset}, {backend}] ({seeds_label(len(members))})": [
                run.learning_curve(metric) for run in members
            ]
            for (strategy, preset, backend), members in sorted(groups.items())
        }
        presets = ", ".join(sorted({preset for _, preset, _ in groups}))
        title = f"{env_id} at {_thresholds(distance, rotation)} [preset {presets}]"
        _draw_curves(axis, lines, title, metric.replace("_", " "))
    save_figure(figure, out)


def plot_curve_panel(
    lines: dict[str, Sequence[LearningCurve]],
    title: str,
    out: Path,
    ylabel: str = "success rate",
    description: str | None = None,
) -> None:
    """One panel: per label, the seed mean of its learning curves with a band of one (population) standard
    deviation; ``description`` as :func:`save_figure` takes it."""
    figure, axis = plt.subplots(figsize=(6, 4.2))
    _draw_curves(axis, lines, title, ylabel)
    save_figure(figure, out, description)


def plot_precision_curve(curve: Sequence[tuple[float, EvalResult]], title: str, out: Path) -> None:
    """Success rate and final-step success rate against distance threshold (log axis, tighter to the right)."""
    thresholds = [threshold for threshold, _ in curve]
    figure, axis = plt.subplots(figsize=(6, 4.2))
    axis.plot(thresholds, [r.success_rate for _, r in curve], "o-", label="success rate (goal reached once)")
    axis.plot(thresholds, [r.final_success_rate for _, r in curve], "s--", label="final-step success rate")
    axis.set_xscale("log")
    axis.set_xticks(thresholds, [f"{threshold:g}" for threshold in thresholds])
    axis.xaxis.set_minor_formatter(NullFormatter())
    axis.invert_xaxis()
    axis.set_xlabel("distance threshold (m)")
    axis.set_ylabel("success rate")
    axis.set_ylim(-0.02, 1.02)
    axis.set_title(title, fontsize="medium")
    axis.grid(alpha=0.3, which="both")
    axis.legend(loc="lower left", fontsize="small")
    save_figure(figure, out)
