"""Render the start state of every registered environment, goal ghost included, into docs/images/ENV.png.

Each task is framed by its own free camera and its goal marker is drawn opaque enough to see; both come from
docs/views.py, which the clips (docs/make_clips.py) use too.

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
from views import TaskRenderer, missing_views  # noqa: E402  (docs/views.py, beside this script)

import panda_precision_bench  # noqa: E402, F401  (registers the environments)
from panda_precision_bench.registry import TASKS  # noqa: E402

WIDTH, HEIGHT = 480, 360


def render_start(env_id: str, seed: int, out: Path) -> Path:
    """Write the start state of ``env_id`` at ``seed`` to ``out/ENV.png``; returns the path."""
    env = gym.make(env_id)  # no render_mode: TaskRenderer renders the model itself
    env.reset(seed=seed)
    renderer = TaskRenderer(env, env_id, WIDTH, HEIGHT)
    path = out / f"{env_id}.png"
    imageio.imwrite(path, renderer.render())
    renderer.close()
    env.close()
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", action="append", choices=list(TASKS), help="env id (repeatable); default all")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "images", help="output folder")
    parser.add_argument("--seed", type=int, default=0, help="reset seed of the pictured start state")
    args = parser.parse_args()
    if missing_views():
        parser.error(f"no view in docs/views.py for {', '.join(missing_views())}")
    args.out.mkdir(parents=True, exist_ok=True)
    for env_id in tqdm(args.env or list(TASKS), desc="rendering", unit="env"):
        render_start(env_id, args.seed, args.out)


if __name__ == "__main__":
    main()
