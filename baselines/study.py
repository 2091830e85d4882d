"""Alias of :mod:`baselines.commands.study`, for ``python -m baselines.study`` and older imports."""

import sys

from baselines.commands import study

if __name__ == "__main__":
    sys.exit(study.main())
sys.modules[__name__] = study
