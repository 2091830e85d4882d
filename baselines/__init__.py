"""TQC + HER baselines for panda_precision_bench: HER goal-selection strategies (``future``, ``next_future``
and user-registered ones), hyperparameter presets, training/evaluation commands, metrics and the leaderboard."""
