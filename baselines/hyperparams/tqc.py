"""Alias of ``baselines/agent/hyperparams/tqc.py`` at the path ``rl_zoo3.train -conf`` was documented with."""

import importlib.util
from pathlib import Path

exec(Path(importlib.util.find_spec("baselines.agent.hyperparams.tqc").origin).read_text())  # as rl-zoo3 runs it
