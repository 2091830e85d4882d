"""The leaderboard's library: results anyone can check, computed from committed per-seed evidence. Its
command line, ``python -m baselines.leaderboard``, is :mod:`baselines.commands.leaderboard`.

``leaderboard/evidence/`` holds one directory per entry with a seed file per run
(:mod:`baselines.experiments.evidence`);
``results.csv``, ``README.md`` and ``figures/`` are generated from the evidence alone. An entry is one
configuration: env, thresholds, strategy, preset, budget, evaluation protocol (frequency, episodes), training
envs, plugins, backend and env dynamics (fingerprint and episode length); anything else different is another
entry, never a replacement. ``add`` accepts a run only if it is complete, valid, consistent with the other
seeds and the named spec, from a clean commit (or ``--allow-dirty``, and then marked), and if every policy it
kept (:mod:`baselines.experiments.kept_policy`), evaluated again on its evaluation's recorded episodes, gives the
outcomes the record claims. Nothing of a submitted run is unpickled or executed.

A SPEC is a grid file (:mod:`baselines.experiments.grid`, or the name of one in ``leaderboard/specs/``) of one env,
one strategy and one threshold, over its ``seeds``; the run settings it does not name are a new run's defaults.
"""

from baselines.experiments.leaderboard.add import add_runs, validate_runs
from baselines.experiments.leaderboard.chosen import chosen_entries, plot_entries, what_differs
from baselines.experiments.leaderboard.render import render_outputs, summary_table
from baselines.experiments.leaderboard.reproduce import check_reproduction, reproduce
from baselines.experiments.leaderboard.specs import load_spec
from baselines.experiments.leaderboard.table import (
    COLUMNS,
    MIN_SEEDS_FOR_A_CLAIM,
    REFERENCE_STRATEGY,
    rows_from_entries,
)
from baselines.experiments.leaderboard.verify import retire, verify

__all__ = [
    "COLUMNS",
    "MIN_SEEDS_FOR_A_CLAIM",
    "REFERENCE_STRATEGY",
    "add_runs",
    "check_reproduction",
    "chosen_entries",
    "load_spec",
    "plot_entries",
    "render_outputs",
    "reproduce",
    "retire",
    "rows_from_entries",
    "summary_table",
    "validate_runs",
    "verify",
    "what_differs",
]
