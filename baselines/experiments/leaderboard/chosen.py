"""Entries chosen by name (``plot``, ``seeds``, ``retire``): finding them, and what tells them apart."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path

from baselines.agent.run_settings import settings_label
from baselines.errors import UserError
from baselines.experiments.evidence import Entry, read_entries
from baselines.experiments.leaderboard.render import refuse_problems, thresholds_text
from baselines.experiments.leaderboard.table import learning_curve
from baselines.experiments.plotting import plot_curve_panel, seeds_label

__all__ = ["chosen_entries", "plot_entries", "what_differs"]


#: What tells plotted entries apart, besides the strategy: each part's text for an entry's key. The parts that
#: all plotted entries share make the title, the others each line's label.
_PLOT_PARTS = {
    "env": lambda key: key["env_id"],
    "thresholds": thresholds_text,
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
    refuse_problems(problems)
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
    chosen = chosen_entries(board, names)
    texts, shared, differences = what_differs(chosen)
    lines = {}
    for entry, differing in zip(chosen, differences, strict=True):
        settings = f" [{differing}]" if differing else ""
        label = f"{entry.key['strategy']}{settings} ({seeds_label(len(entry.seeds))})"
        if label in lines:  # keys whose texts agree (fingerprints equal in 6 digits): the names tell them apart
            label = f"{label} {entry.name}"
        lines[label] = [learning_curve(doc, metric) for doc in entry.seeds]
    # Two title lines: the task and budget, then the rest that all entries share.
    first = [part for part in shared if part in ("env", "thresholds", "preset", "steps")]
    title = "\n".join(
        ", ".join(text for part in parts if (text := texts[0][part]))
        for parts in (first, [part for part in shared if part not in first])
    ).strip()
    plot_curve_panel(lines, title, out, ylabel=metric.replace("_", " "))
