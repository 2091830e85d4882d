"""The agent layer: HER goal-selection strategies and their plug-in points, presets, backends and their run
settings, the agent itself (:mod:`.learner`), evaluation and metrics. It imports nothing of
:mod:`baselines.experiments` or :mod:`baselines.commands` (``tests/test_import_graph.py``)."""
