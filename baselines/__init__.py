"""TQC + HER baselines for panda_precision_bench, in layers that are folders:

* :mod:`baselines.agent`: HER goal-selection strategies (``future``, ``next_future`` and user-registered ones),
  their plug-in points, presets, backends and their settings, the agent itself (:mod:`.agent.learner`),
  evaluation and metrics;
* :mod:`baselines.experiments`, on the agent: ``RunSpec`` and grids, run directories and training into them,
  provenance, evidence, statistics, the sweep executors, the leaderboard's library, precision studies' results;
* :mod:`baselines.commands`, on both: ``ppb train``, ``eval``, ``plot``, ``sweep``, ``study`` and the
  leaderboard's CLI.

The agent imports nothing of the experiments, and neither imports the commands (``tests/test_import_graph.py``).
Beside the folders: this package and :mod:`.errors`, shared by all layers, and aliases of moved modules at their
old paths (``strategies``, ``prioritisation``, ``curriculum``, ``sweep``, ``study``, ``leaderboard``,
``hyperparams/tqc.py``), which nothing inside the layers imports.
"""

import importlib.util

#: The moved modules whose old path is an alias of the very module, by old path: checkpoints pickle their
#: classes there, runs recorded them there (``strategy_class``), plugins and ``python -m`` name them there.
#: ``tests/test_aliases.py`` checks it against the alias files.
MOVED_MODULES = {
    "baselines.strategies": "baselines.agent.strategies",
    "baselines.prioritisation": "baselines.agent.prioritisation",
    "baselines.curriculum": "baselines.agent.curriculum",
    "baselines.sweep": "baselines.commands.sweep",
    "baselines.study": "baselines.commands.study",
}


def current_name(name: str) -> str:
    """``name``, a module or a ``module.QualName`` as runs record it, under the path its module has today."""
    for old, new in MOVED_MODULES.items():
        if name == old or name.startswith(f"{old}."):
            return new + name[len(old) :]
    return name


#: What every part of the baselines stands on; the rest of the ``baselines`` extra is imported where used.
_NEEDS = ("torch", "stable_baselines3", "sb3_contrib")

if _missing := [name for name in _NEEDS if importlib.util.find_spec(name) is None]:
    raise ModuleNotFoundError(
        f"the baselines need {', '.join(_missing)}, which this install lacks: "
        "pip install torch==2.13.0 && pip install 'panda-precision-bench[baselines]'",
        name=_missing[0],
    )
