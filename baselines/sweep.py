"""Alias of :mod:`baselines.commands.sweep`, for ``python -m baselines.sweep`` and older imports."""

import sys

from baselines.commands import sweep

if __name__ == "__main__":
    sys.exit(sweep.main())
sys.modules[__name__] = sweep
