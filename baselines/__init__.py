"""TQC + HER baselines for panda_precision_bench, in three layers:

* the agent: HER goal-selection strategies (``future``, ``next_future`` and user-registered ones), presets,
  backends and their settings, the agent itself (:mod:`baselines.learner`), evaluation and metrics;
* the experiments, on the agent: ``RunSpec`` and grids, run directories and training into them, provenance,
  evidence, statistics, the sweep executors, the leaderboard, precision studies;
* the commands, on both: ``ppb train``, ``eval``, ``plot``, ``sweep``, ``study`` and the leaderboard's CLI.

The agent imports nothing of the experiments, and neither imports the commands (``tests/test_import_graph.py``).
"""

import importlib.util

#: What every part of the baselines stands on; the rest of the ``baselines`` extra is imported where used.
_NEEDS = ("torch", "stable_baselines3", "sb3_contrib")

if _missing := [name for name in _NEEDS if importlib.util.find_spec(name) is None]:
    raise ModuleNotFoundError(
        f"the baselines need {', '.join(_missing)}, which this install lacks: "
        "pip install torch==2.13.0 && pip install 'panda-precision-bench[baselines]'",
        name=_missing[0],
    )
