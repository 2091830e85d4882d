"""A digest of each env's seeded random rollout, to show that a change keeps trajectories bit-identical.

For every registered environment (or those given with --env) this steps ``gymnasium.make(ID)`` with seeded
random actions, every seventh of them a full action on every axis (so that the workspace and joint limits
are reached), resets included, and hashes every step's observation, reward, distance, angle, success, the
joint positions and the servo setpoints. Run it before and after a change, on the same machine and package
versions: equal digests mean the change left every trajectory unchanged to the bit, which the dynamics
fingerprint (a hash of the model and parameters) cannot tell.

Where digests differ (another MuJoCo, another machine), ``--save`` and ``--against`` say by how much: save the
rollouts under one install, then compare another install's with them, step by step:

    python benchmarks/trajectory_digest.py --steps 400
    python benchmarks/trajectory_digest.py --save before.npz      # e.g. before upgrading MuJoCo
    python benchmarks/trajectory_digest.py --against before.npz   # after: first differing step, largest gaps
"""

from __future__ import annotations

import argparse
import hashlib
from pathlib import Path

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import panda_precision_bench  # noqa: F401  (registers the environments)
from panda_precision_bench.registry import TASKS


def rollout(env_id: str, steps: int, seed: int) -> tuple[str, np.ndarray]:
    """SHA-1 (12 hex digits) of ``steps`` steps of ``env_id`` under seeded random actions, and the hashed
    values themselves, one float64 row per step (shape (steps, n))."""
    env = gym.make(env_id)
    env.action_space.seed(seed)
    data = env.unwrapped.data
    digest = hashlib.sha1()
    rows = []
    env.reset(seed=seed)
    for index in range(steps):
        action = env.action_space.sample()
        if index % 7 == 0:
            action = np.sign(action).astype(np.float32)
        observation, reward, terminated, truncated, info = env.step(action)
        outcome = [reward, info["distance"], info.get("angle", 0.0), info["is_success"]]
        parts = (*observation.values(), np.array(outcome), data.qpos, data.act)
        for part in parts:
            digest.update(np.ascontiguousarray(part).tobytes())
        rows.append(np.concatenate([np.asarray(part, dtype=np.float64).ravel() for part in parts]))
        if terminated or truncated:
            env.reset()
    env.close()
    return digest.hexdigest()[:12], np.array(rows)


def difference(rows: np.ndarray, reference: np.ndarray) -> str:
    """Where ``rows`` departs from ``reference`` (the same rollout under another install)."""
    if rows.shape != reference.shape:
        return f"other shape: {rows.shape} against {reference.shape}"
    gap = np.abs(rows - reference).max(axis=1)
    if not gap.any():
        return "identical"
    first = int(np.argmax(gap > 0))
    return f"first differs at step {first} by {gap[first]:.1e}; largest {gap.max():.1e}, last step {gap[-1]:.1e}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", action="append", choices=list(TASKS), help="env id (repeatable); default all")
    parser.add_argument("--steps", type=int, default=400, help="env steps per env")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--save", type=Path, metavar="FILE.npz", help="also save the rollouts' values")
    parser.add_argument("--against", type=Path, metavar="FILE.npz", help="compare with rollouts saved by --save")
    args = parser.parse_args()
    if args.steps < 1:
        parser.error(f"--steps must be at least 1, got {args.steps}")
    reference = None
    if args.against is not None:
        try:
            reference = dict(np.load(args.against))
        except (OSError, ValueError) as error:
            parser.error(f"--against {args.against}: {error}")

    env_ids = args.env or list(TASKS)
    rollouts = {env_id: rollout(env_id, args.steps, args.seed) for env_id in tqdm(env_ids, unit="env")}
    print(f"\n{args.steps} steps, seed {args.seed}\n")
    for env_id, (digest, rows) in rollouts.items():
        against = ""
        if reference is not None:
            against = difference(rows, reference[env_id]) if env_id in reference else f"not in {args.against}"
        print(f"{env_id:28s} {digest}  {against}".rstrip())
    if args.save is not None:
        np.savez_compressed(args.save, **{env_id: rows for env_id, (_, rows) in rollouts.items()})


if __name__ == "__main__":
    main()
