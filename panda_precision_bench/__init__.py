"""panda-precision-bench: goal-conditioned MuJoCo manipulation with a Franka Panda, at configurable precision.

Importing the package registers its environments with gymnasium::

    import gymnasium, panda_precision_bench
    env = gymnasium.make("PandaPush-v0", distance_threshold=0.01)
"""

from panda_precision_bench.env import PandaGoalEnv
from panda_precision_bench.precision import PRECISION_PRESETS
from panda_precision_bench.registry import TASKS, get_spec, register_envs

__version__ = "0.1.0"
__all__ = ["PRECISION_PRESETS", "TASKS", "PandaGoalEnv", "get_spec", "register_envs"]

register_envs()
