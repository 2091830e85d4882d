"""Render the start state of every registered environment, goal ghost included, into docs/images/ENV.png.

python docs/make_pictures.py [--env PandaPush-v0] [--out docs/images] [--seed 0]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # headless by default

import gymnasium as gym  # noqa: E402
import imageio.v2 as imageio  # noqa: E402
from tqdm import tqdm  # noqa: E402

import panda_precision_bench  # noqa: E402, F401  (registers the environments)
from panda_precision_bench.registry import TASKS  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", action="append", choices=list(TASKS), help="env id (repeatable); default all")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "images")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--camera", default="front", help="camera name in the scene (front or side)")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for env_id in tqdm(args.env or list(TASKS), desc="rendering", unit="env"):
        env = gym.make(env_id, render_mode="rgb_array", width=480, height=360, camera=args.camera)
        env.reset(seed=args.seed)
        imageio.imwrite(args.out / f"{env_id}.png", env.render())
        env.close()


if __name__ == "__main__":
    main()
