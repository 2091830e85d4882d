"""``python -m baselines.leaderboard``."""

import sys

from baselines.leaderboard.cli import main

sys.exit(main())
