"""``python -m baselines.leaderboard``, the leaderboard's command line (:mod:`baselines.commands.leaderboard`)."""

import sys

from baselines.commands.leaderboard import main

sys.exit(main())
