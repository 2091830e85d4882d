"""RL Baselines3 Zoo hyperparameters: TQC + HER for every panda_precision_bench task.

Usage (from the repository root, or with ``baselines`` installed)::

    PPB_STRATEGY=next_future python -m rl_zoo3.train --algo tqc --env PandaPush-v0 \
        --gym-packages panda_precision_bench -conf baselines/agent/hyperparams/tqc.py

Environment variables choose what the entries contain (rl-zoo3 keys hyperparameters by env id only):

``PPB_STRATEGY``  registered HER strategy (default ``next_future``), e.g. ``future``;
``PPB_PRESET``    preset of ``baselines.agent.presets`` (default ``paper``: the paper's networks, days on a CPU;
                  ``small`` trains in minutes);
``PPB_PLUGINS``   comma-separated modules or ``.py`` files registering extra strategies;
``PPB_BACKEND``   ``sb3`` (the default, and the only one): rl-zoo3 builds its own ``ALGOS["tqc"]``, which is
                  ``sb3_contrib.TQC``, and a hyperparameter file cannot change the class, so ``sbx`` is an error
                  rather than an SB3 run under an SBX name; train SBX with ``ppb train --backend sbx``.

Every entry trains for ``N_TIMESTEPS`` env steps unless rl-zoo3's ``-n`` says otherwise. Loading the file
prints the preset, strategy and budget in use to stderr, since the defaults are the paper's full budget.

Thresholds are env kwargs: ``--env-kwargs distance_threshold:0.01``. ``is_success`` is logged through the
Monitor (``monitor_kwargs``), since rl-zoo3 only does that itself for the gym/panda-gym robotics entry points.
"""

import os
import sys
from pathlib import Path

from baselines.agent.presets import get_preset
from baselines.agent.strategies import get_strategy, load_plugins
from panda_precision_bench.registry import TASKS

BACKEND = os.environ.get("PPB_BACKEND", "sb3")
if BACKEND != "sb3":
    raise ValueError(
        f"PPB_BACKEND={BACKEND!r}: rl-zoo3 cannot drive that backend with this file (it trains its own "
        "ALGOS['tqc'], sb3_contrib.TQC, whatever the hyperparameters say); only PPB_BACKEND=sb3 works here. "
        "Train Stable Baselines Jax with: ppb train --backend sbx ..."
    )
load_plugins(plugin for plugin in os.environ.get("PPB_PLUGINS", "").split(",") if plugin)
_strategy = get_strategy(os.environ.get("PPB_STRATEGY", "next_future"))
_preset = get_preset(os.environ.get("PPB_PRESET", "paper"))
N_TIMESTEPS = 1_000_000


def _budget(argv: list[str]) -> tuple[int, str]:
    """The steps a run trains and where that comes from: rl-zoo3's ``-n``/``--n-timesteps`` overrides the
    file's ``n_timesteps`` (rl-zoo3 parses its flags before it reads this file, so they are read here too,
    where the process is rl-zoo3's ``train``)."""
    if Path(argv[0]).parts[-2:] != ("rl_zoo3", "train.py"):
        return N_TIMESTEPS, "rl-zoo3 -n N"
    for index, flag in enumerate(argv):
        name, _, value = flag.partition("=")
        if name in ("-n", "--n-timesteps"):
            value = value or (argv[index + 1] if index + 1 < len(argv) else "")
            if value.lstrip("-").isdigit() and int(value) > 0:
                return int(value), "-n"
    return N_TIMESTEPS, "the default; rl-zoo3 -n N to change it"


def _notice() -> str:
    """What the entries train, in one line: the defaults are the paper's full budget, days on a CPU."""
    default = "" if "PPB_PRESET" in os.environ else ", the default"
    steps, source = _budget(sys.argv)
    line = (
        f"tqc.py: preset {_preset.name} (PPB_PRESET{default}), strategy {_strategy.name} (PPB_STRATEGY), "
        f"{steps:,} steps per run ({source})"
    )
    if _preset.name == "paper" and steps > 100_000:
        line += "; this takes days on a CPU: PPB_PRESET=small with -n 10000 trains PandaReach-v0 in minutes"
    return line


print(_notice(), file=sys.stderr)

hyperparams = {
    env_id: {
        "n_timesteps": N_TIMESTEPS,
        "policy": "MultiInputPolicy",
        "monitor_kwargs": {"info_keywords": ("is_success",)},
        **_preset.tqc_kwargs(_strategy, BACKEND),
    }
    for env_id in TASKS
}
