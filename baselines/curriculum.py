"""Alias of :mod:`baselines.agent.curriculum`: documented plugins import CHER's selection mixin from here."""

import sys

from baselines.agent import curriculum

sys.modules[__name__] = curriculum
