"""Alias of the leaderboard's library and CLI, for ``python -m baselines.leaderboard`` and older imports."""

from baselines.commands.leaderboard import main
from baselines.experiments.leaderboard import *  # noqa: F403
from baselines.experiments.leaderboard import __all__ as _library

__all__ = [*_library, "main"]
