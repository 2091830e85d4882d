"""Alias of :mod:`baselines.agent.prioritisation`: documented plugins import EBP's draw mixins from here."""

import sys

from baselines.agent import prioritisation

sys.modules[__name__] = prioritisation
