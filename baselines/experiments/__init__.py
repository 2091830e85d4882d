"""The experiments layer, on the agent: ``RunSpec`` and grids, run directories and training into them,
provenance, evidence, statistics, the sweep executors, the leaderboard's library and precision studies' results.
It imports nothing of :mod:`baselines.commands` (``tests/test_import_graph.py``)."""
