"""A digest of each env's seeded random rollout, to show that a change keeps trajectories bit-identical.

For every registered environment (or those given with --env) this steps ``gymnasium.make(ID)`` with seeded
random actions, every seventh of them a full action on every axis (so that the workspace and joint limits
are reached), resets included, and hashes every step's observation, reward, distance, angle, success, the
joint positions and the servo setpoints. Run it before and after a change, on the same machine and package
versions: equal digests mean the change left every trajectory unchanged to the bit, which the dynamics
fingerprint (a hash of the model and parameters) cannot tell.

    python benchmarks/trajectory_digest.py --steps 400
"""

from __future__ import annotations

import argparse
import hashlib

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import panda_precision_bench  # noqa: F401  (registers the environments)
from panda_precision_bench.registry import TASKS


def trajectory_digest(env_id: str, steps: int, seed: int) -> str:
    """SHA-1 (12 hex digits) of ``steps`` steps of ``env_id`` under seeded random actions."""
    env = gym.make(env_id)
    env.action_space.seed(seed)
    data = env.unwrapped.data
    digest = hashlib.sha1()
    env.reset(seed=seed)
    for index in range(steps):
        action = env.action_space.sample()
        if index % 7 == 0:
            action = np.sign(action).astype(np.float32)
        observation, reward, terminated, truncated, info = env.step(action)
        outcome = [reward, info["distance"], info.get("angle", 0.0), info["is_success"]]
        for part in (*observation.values(), np.array(outcome), data.qpos, data.act):
            digest.update(np.ascontiguousarray(part).tobytes())
        if terminated or truncated:
            env.reset()
    env.close()
    return digest.hexdigest()[:12]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", action="append", choices=list(TASKS), help="env id (repeatable); default all")
    parser.add_argument("--steps", type=int, default=400, help="env steps per env")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    if args.steps < 1:
        parser.error(f"--steps must be at least 1, got {args.steps}")

    env_ids = args.env or list(TASKS)
    digests = {env_id: trajectory_digest(env_id, args.steps, args.seed) for env_id in tqdm(env_ids, unit="env")}
    print(f"\n{args.steps} steps, seed {args.seed}\n")
    for env_id, digest in digests.items():
        print(f"{env_id:28s} {digest}")


if __name__ == "__main__":
    main()
