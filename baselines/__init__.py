"""TQC + HER baselines for panda_precision_bench: HER goal-selection strategies (``future``, ``next_future``
and user-registered ones), hyperparameter presets, training/evaluation commands, metrics and the leaderboard."""

import importlib.util

#: What every part of the baselines stands on; the rest of the ``baselines`` extra is imported where used.
_NEEDS = ("torch", "stable_baselines3", "sb3_contrib")

if _missing := [name for name in _NEEDS if importlib.util.find_spec(name) is None]:
    raise ModuleNotFoundError(
        f"the baselines need {', '.join(_missing)}, which this install lacks: "
        "pip install torch==2.13.0 && pip install 'panda-precision-bench[baselines]'",
        name=_missing[0],
    )
