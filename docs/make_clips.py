"""Record each task's scripted oracle solving a seeded episode into docs/clips/ENV.gif.

The clip is of the first seed (of --seeds, 0-9 by default) on which the oracle reaches the goal; it runs until
--tail seconds after the first success, or to the episode's end. The camera and the goal marker are those of
the pictures (docs/views.py). GIFs show inline on GitHub; at 320 x 240, every 2nd control step, a clip stays
well under 1.5 MB.

python docs/make_clips.py [--env PandaFlip-v0] [--out docs/clips] [--seeds 0-9]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # headless by default

import gymnasium as gym  # noqa: E402
import imageio.v2 as imageio  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image, ImageDraw  # noqa: E402
from tqdm import tqdm  # noqa: E402
from views import TaskRenderer, missing_views  # noqa: E402  (docs/views.py, beside this script)

import panda_precision_bench  # noqa: E402, F401  (registers the environments)
from panda_precision_bench.env import PandaGoalEnv  # noqa: E402
from panda_precision_bench.registry import TASKS  # noqa: E402
from panda_precision_bench.scripted import scripted_policy  # noqa: E402

WIDTH, HEIGHT = 320, 240
#: A frame every this many control steps: half the frames of real time, and a GIF half the size.
FRAME_EVERY = 2
#: Control steps per second (the env's render_fps): clips play at the speed of the simulation.
CONTROL_HZ = PandaGoalEnv.metadata["render_fps"]


def seed_range(text: str) -> list[int]:
    """``"0-9"`` or ``"3"`` or ``"1,4,7"`` as a list of seeds."""
    seeds: list[int] = []
    for part in text.split(","):
        low, _, high = part.partition("-")
        seeds.extend(range(int(low), int(high or low) + 1))
    return seeds


def caption(frame: np.ndarray, text: str, success: bool) -> np.ndarray:
    """``frame`` with ``text`` in its top-left corner, green once the goal is reached, so a viewer sees when."""
    image = Image.fromarray(frame)
    draw = ImageDraw.Draw(image)
    box = draw.textbbox((4, 4), text)
    draw.rectangle(
        (box[0] - 2, box[1] - 2, box[2] + 2, box[3] + 2), fill=(30, 140, 40) if success else (40, 40, 40)
    )
    draw.text((4, 4), text, fill=(255, 255, 255))
    return np.asarray(image)


def record(env_id: str, seed: int, tail_s: float) -> tuple[list[np.ndarray], int | None]:
    """Frames of the oracle's episode at ``seed`` (cut ``tail_s`` after the first success) and the step of
    that first success (``None`` if it never came)."""
    env = gym.make(env_id)
    policy = scripted_policy(env)
    renderer = TaskRenderer(env, env_id, WIDTH, HEIGHT)
    tail_steps = round(tail_s * CONTROL_HZ)
    observation, info = env.reset(seed=seed)
    frames = [caption(renderer.render(), f"{env_id} seed {seed} step 0", False)]
    first, step, done = None, 0, False
    while not done and (first is None or step < first + tail_steps):
        observation, _, terminated, truncated, info = env.step(policy(observation))
        step += 1
        done = terminated or truncated
        if first is None and info["is_success"]:
            first = step
        if step % FRAME_EVERY == 0 or done:
            label = f"{env_id} seed {seed} step {step}" + (" goal reached" if first is not None else "")
            frames.append(caption(renderer.render(), label, first is not None))
    renderer.close()
    env.close()
    return frames, first


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", action="append", choices=list(TASKS), help="env id (repeatable); default all")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "clips", help="output folder")
    parser.add_argument("--seeds", type=seed_range, default=seed_range("0-9"), help="seeds to try, in order")
    parser.add_argument("--tail", type=float, default=2.0, help="seconds kept after the first success")
    args = parser.parse_args()
    if missing_views():
        parser.error(f"no view in docs/views.py for {', '.join(missing_views())}")
    args.out.mkdir(parents=True, exist_ok=True)
    failed = []
    for env_id in tqdm(args.env or list(TASKS), desc="clips", unit="env"):
        for seed in args.seeds:
            frames, first = record(env_id, seed, args.tail)
            if first is not None:
                break
        else:
            failed.append(env_id)
            continue
        path = args.out / f"{env_id}.gif"
        # Frames are shown at the speed of the simulation: FRAME_EVERY control periods each (ms, looping).
        imageio.mimsave(path, frames, duration=1000 * FRAME_EVERY / CONTROL_HZ, loop=0)
        tqdm.write(
            f"{env_id}: seed {seed}, first success at step {first}, {len(frames)} frames, "
            f"{path.stat().st_size / 1024:.0f} KB"
        )
    if failed:
        raise SystemExit(f"the oracle reached no goal on seeds {args.seeds} of {', '.join(failed)}")


if __name__ == "__main__":
    main()
