"""RL Baselines3 Zoo hyperparameters: TQC + HER for every panda_precision_bench task.

Usage (from the repository root, or with ``baselines`` installed)::

    PPB_STRATEGY=next_future python -m rl_zoo3.train --algo tqc --env PandaPush-v0 \
        --gym-packages panda_precision_bench -conf baselines/hyperparams/tqc.py

Environment variables choose what the entries contain (rl-zoo3 keys hyperparameters by env id only):

``PPB_STRATEGY``  registered HER strategy (default ``next_future``), e.g. ``future``;
``PPB_PRESET``    preset of ``baselines.presets`` (default ``paper``);
``PPB_PLUGINS``   comma-separated modules or ``.py`` files registering extra strategies.

Thresholds are env kwargs: ``--env-kwargs distance_threshold:0.01``. ``is_success`` is logged through the
Monitor (``monitor_kwargs``), since rl-zoo3 only does that itself for the gym/panda-gym robotics entry points.
"""

import os

from baselines.presets import get_preset
from baselines.strategies import get_strategy, load_plugins
from panda_precision_bench.registry import TASKS

load_plugins(plugin for plugin in os.environ.get("PPB_PLUGINS", "").split(",") if plugin)
_strategy = get_strategy(os.environ.get("PPB_STRATEGY", "next_future"))
_preset = get_preset(os.environ.get("PPB_PRESET", "paper"))

hyperparams = {
    env_id: {
        "n_timesteps": 1_000_000,
        "policy": "MultiInputPolicy",
        "monitor_kwargs": {"info_keywords": ("is_success",)},
        **_preset.tqc_kwargs(_strategy),
    }
    for env_id in TASKS
}
