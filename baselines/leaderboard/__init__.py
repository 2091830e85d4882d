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

from baselines.leaderboard.add import add_runs, validate_runs
from baselines.leaderboard.chosen import chosen_entries, plot_entries, what_differs
from baselines.leaderboard.cli import main
from baselines.leaderboard.render import render_outputs, summary_table
from baselines.leaderboard.reproduce import check_reproduction, reproduce
from baselines.leaderboard.specs import load_spec
from baselines.leaderboard.table import COLUMNS, MIN_SEEDS_FOR_A_CLAIM, REFERENCE_STRATEGY, rows_from_entries
from baselines.leaderboard.verify import retire, verify

__all__ = [
    "COLUMNS",
    "MIN_SEEDS_FOR_A_CLAIM",
    "REFERENCE_STRATEGY",
    "add_runs",
    "check_reproduction",
    "chosen_entries",
    "load_spec",
    "main",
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
