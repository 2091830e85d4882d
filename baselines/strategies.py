"""Alias of :mod:`baselines.agent.strategies`: checkpoints pickle, and runs record, its classes under this path."""

import sys

from baselines.agent import strategies

sys.modules[__name__] = strategies
