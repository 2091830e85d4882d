"""Check an installed wheel of the core package: every asset is in it, all nine envs make, reset and step,
and nothing of the learning stack is imported. Run with the venv's Python from outside the source tree."""

import importlib.util
import sys
from importlib import metadata, resources
from pathlib import Path

import gymnasium as gym

import panda_precision_bench
from panda_precision_bench.registry import TASKS

assert "site-packages" in panda_precision_bench.__file__, (
    f"not the installed package: {panda_precision_bench.__file__}"
)
assert metadata.version("panda-precision-bench") == panda_precision_bench.__version__
package = resources.files("panda_precision_bench")
for asset in ("assets/scene.xml", "fingerprint_bridge.json", "py.typed"):
    assert (package / asset).is_file(), f"the wheel lacks panda_precision_bench/{asset}"
# The baselines are in the wheel too, but need their extra to import: find their files without importing them.
(baselines,) = importlib.util.find_spec("baselines").submodule_search_locations
assets = (
    "experiments/leaderboard/templates/leaderboard_head.md",
    "agent/hyperparams/tqc.py",
    "hyperparams/tqc.py",  # the alias at the path rl-zoo3 users were told
)
for asset in assets:
    assert (Path(baselines) / asset).is_file(), f"the wheel lacks baselines/{asset}"
for env_id in TASKS:
    env = gym.make(env_id)
    observation, _ = env.reset(seed=0)
    for _ in range(5):
        observation, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert env.observation_space.contains(observation) and "is_success" in info, env_id
    fingerprint = env.unwrapped.dynamics_fingerprint
    print(f"{env_id:28} {fingerprint} reward {reward:+.0f}")
    env.close()
learning = [
    name for name in ("torch", "jax", "stable_baselines3", "ray", "pandas", "matplotlib") if name in sys.modules
]
assert not learning, f"the core install imported {learning}"
print("the wheel installs and runs: 9 envs made, reset and stepped, no learning stack imported")
try:
    import baselines  # noqa: F401
except ModuleNotFoundError as error:
    assert "pip install 'panda-precision-bench[baselines]'" in str(error), error
else:
    raise AssertionError("the baselines imported without their extra")
