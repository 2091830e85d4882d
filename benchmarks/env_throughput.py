"""Environment steps per second with random actions, side by side with the raw physics limit and panda-gym.

For every registered environment (or those given with --env) this measures, interleaved over several rounds
so that machine noise hits all alike:

* ``env``: ``gymnasium.make(ID)`` stepped with seeded random actions, resets included;
* ``physics``: the same model replaying the very controls that the env run produced (recorded in a second,
  untimed run with the same seed), 20 ``mj_step`` per env step and the same episode starts, with nothing
  else: the most any env on this model can reach;
* ``panda-gym``: the panda-gym v3 env of the same task where there is one and panda-gym is installed;
* ``make``: the time ``gymnasium.make(ID)`` takes (model built from the URDF, compiled, controller set up).

It prints the median steps/s of each and the ratios env/physics and env/panda-gym. Rates are steps per second
of this process's CPU time (``time.process_time``), so that other jobs on the machine change them much less
than wall-clock rates (all three run in this one process; panda-gym's PyBullet too, in DIRECT mode).

    OMP_NUM_THREADS=1 taskset -c 1 python benchmarks/env_throughput.py --steps 2000 --rounds 5 --page docs/speed.md

Pin it to one core (``taskset``): moves between cores change a rate by several percent from run to run.
``--page`` also writes the table into the page and its record (``benchmarks/pages.py``).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from tqdm import tqdm

import panda_precision_bench  # noqa: F401  (registers the environments)
from panda_precision_bench.registry import TASKS

sys.path.insert(0, str(Path(__file__).resolve().parent))
from pages import add_page_arguments, load_record, new_record, page_head, publish  # noqa: E402
from pages import markdown_table as table_of  # noqa: E402

#: Our id -> the panda-gym id of the same task.
PANDA_GYM_IDS = {
    "PandaReach-v0": "PandaReach-v3",
    "PandaPush-v0": "PandaPush-v3",
    "PandaPickAndPlace-v0": "PandaPickAndPlace-v3",
    "PandaSlide-v0": "PandaSlide-v3",
    "PandaStack-v0": "PandaStack-v3",
    "PandaFlip-v0": "PandaFlip-v3",
}


@dataclass
class Recording:
    """What the physics replay needs from an env run: controls and actuator states (the arm servos' setpoints)
    as each step set them, and the state at each reset."""

    controls: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    starts: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=dict)


def time_env(env_id: str, steps: int, seed: int) -> float:
    """Steps per second of ``gymnasium.make(env_id)`` under seeded random actions."""
    return _run_env(env_id, steps, seed, None)


def record_env(env_id: str, steps: int, seed: int) -> Recording:
    """The controls and episode starts of the very run :func:`time_env` times (same seed, deterministic),
    recorded in a run of their own, so that the recording costs the timed run nothing."""
    recording = Recording()
    _run_env(env_id, steps, seed, recording)
    return recording


def _run_env(env_id: str, steps: int, seed: int, record: Recording | None) -> float:
    env = gym.make(env_id)
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(steps)]
    data = env.unwrapped.data if record is not None else None  # panda-gym's envs have no MjData

    def snapshot(index: int) -> None:
        record.starts[index] = (data.qpos.copy(), data.qvel.copy(), data.mocap_pos.copy())

    if record is not None:
        robot = env.unwrapped.robot
        track = robot.track

        def recorded_track(*args) -> None:
            track(*args)
            record.controls.append((data.ctrl.copy(), data.act.copy()))

        robot.track = recorded_track

    env.reset(seed=seed)
    if record is not None:
        snapshot(0)
    start = time.process_time()
    for index, action in enumerate(actions):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
            if record is not None:
                snapshot(index + 1)
    elapsed = time.process_time() - start
    env.close()
    return steps / elapsed


def time_make(env_id: str) -> float:
    """Seconds to build the env."""
    start = time.perf_counter()
    gym.make(env_id).close()
    return time.perf_counter() - start


def time_physics(env_id: str, recording: Recording) -> float:
    """Steps per second of the bare physics replaying ``recording`` on the env's own model."""
    base = gym.make(env_id).unwrapped
    model, data, substeps = base.model, base.data, base.n_substeps
    start = time.process_time()
    for index, (control, act) in enumerate(recording.controls):
        if index in recording.starts:
            qpos, qvel, mocap = recording.starts[index]
            data.qpos[:], data.qvel[:], data.mocap_pos[:] = qpos, qvel, mocap
        data.ctrl[:], data.act[:] = control, act
        mujoco.mj_step(model, data, nstep=substeps)
    return len(recording.controls) / (time.process_time() - start)


def time_panda_gym(env_id: str, steps: int, seed: int) -> float | str:
    """Steps per second of panda-gym's env, or why it could not be measured."""
    try:
        import panda_gym  # noqa: F401
    except ImportError:
        return "not installed"
    try:
        return time_env(env_id, steps, seed)
    except Exception as error:  # panda-gym 3.0.7's Flip fails to build, for example
        return f"fails: {type(error).__name__}"


#: The speed goals the page checks: PandaPush-v0 against panda-gym and its physics limit, and every task with
#: a panda-gym counterpart against it.
PUSH_OVER_PANDA_GYM_GOAL = 3.0
PUSH_PHYSICS_SHARE_GOAL = 0.75
EVERY_OVER_PANDA_GYM_GOAL = 2.5


def summarise(samples: dict[str, dict[str, list[float]]], failures: dict[str, str]) -> dict[str, dict[str, Any]]:
    """Per env the medians of the rounds: env and physics steps/s, panda-gym's steps/s (or why there is none:
    ``"-"`` without a counterpart, ``"skipped"``, ``"not installed"``, ``"fails: ..."``) and make's ms."""
    rows = {}
    for env_id, sample in samples.items():
        panda_gym: float | str
        if sample["panda-gym"]:
            panda_gym = statistics.median(sample["panda-gym"])
        else:
            panda_gym = failures.get(env_id, "-" if env_id not in PANDA_GYM_IDS else "skipped")
        rows[env_id] = {
            "env_steps_per_s": statistics.median(sample["env"]),
            "physics_steps_per_s": statistics.median(sample["physics"]),
            "panda_gym_steps_per_s": panda_gym,
            "make_ms": 1000 * statistics.median(sample["make"]),
        }
    return rows


def markdown_table(rows: dict[str, dict[str, Any]]) -> str:
    """The throughput table of :func:`summarise`'s rows."""
    header = [
        "env",
        "env steps/s",
        "physics limit steps/s",
        "env / physics",
        "panda-gym v3 steps/s",
        "env / panda-gym",
        "make (ms)",
    ]
    lines = []
    for env_id, row in rows.items():
        env_rate, physics_rate, other = (
            row["env_steps_per_s"],
            row["physics_steps_per_s"],
            row["panda_gym_steps_per_s"],
        )
        reference, ratio = (
            (f"{other:.0f}", f"{env_rate / other:.2f}x") if isinstance(other, float | int) else (other, "-")
        )
        share = f"{env_rate / physics_rate:.0%}"
        lines.append(
            [env_id, f"{env_rate:.0f}", f"{physics_rate:.0f}", share, reference, ratio, f"{row['make_ms']:.0f}"]
        )
    return table_of(header, lines)


def _verdict(value: float, goal: float) -> str:
    return "met" if value >= goal else "not met"


def goals(rows: dict[str, dict[str, Any]]) -> list[str]:
    """Sentences on the speed goals that ``rows`` can answer."""
    sentences = []
    push = rows.get("PandaPush-v0")
    if push is not None:
        share = push["env_steps_per_s"] / push["physics_steps_per_s"]
        sentence = f"PandaPush-v0 runs at {share:.0%} of its physics limit (goal {PUSH_PHYSICS_SHARE_GOAL:.0%}: "
        sentence += f"{_verdict(share, PUSH_PHYSICS_SHARE_GOAL)})"
        if isinstance(push["panda_gym_steps_per_s"], float | int):
            ratio = push["env_steps_per_s"] / push["panda_gym_steps_per_s"]
            sentence += f" and at {ratio:.2f}x panda-gym (goal {PUSH_OVER_PANDA_GYM_GOAL:g}x: "
            sentence += f"{_verdict(ratio, PUSH_OVER_PANDA_GYM_GOAL)})"
        sentences.append(sentence + ".")
    ratios = [
        row["env_steps_per_s"] / row["panda_gym_steps_per_s"]
        for row in rows.values()
        if isinstance(row["panda_gym_steps_per_s"], float | int)
    ]
    if ratios:
        sentences.append(
            f"Every task with a panda-gym counterpart runs at {min(ratios):.2f}-{max(ratios):.2f}x it (goal "
            f"{EVERY_OVER_PANDA_GYM_GOAL:g}x: {_verdict(min(ratios), EVERY_OVER_PANDA_GYM_GOAL)})."
        )
    return sentences


PAGE_TITLE = "Speed"

PAGE_PROSE = """
Env throughput against the physics limit and panda-gym. `benchmarks/env_throughput.py` steps every env with
seeded random actions (resets included), replays the very same controls and servo setpoints on the bare
MuJoCo model (20 `mj_step` per env step, same episode starts: the most any env on this model could reach;
recorded in a second, untimed run), and steps panda-gym 3.0.7's env of the same task (`pip install -e
".[compare]"`), interleaved over rounds; the table gives the median of the rounds. Rates are per second of
the process's CPU time, so other jobs change them less than wall-clock rates; pin the process to one quiet
core (`taskset`), since moves between cores change a rate by several percent from run to run. panda-gym
3.0.7's PandaFlip-v3 fails to build, and it has no PickAndPlaceRotate, PushAndRotate or PushAndBalance.

Where a step's time goes: [step_profile.md](step_profile.md); memory and speed over a million steps:
[soak.md](soak.md); earlier measurements and the changes that got here: [speed_history.md](speed_history.md).
Every speed change is checked to keep every trajectory to the bit (`python benchmarks/trajectory_digest.py`).
"""


def render_page(record: dict[str, Any], page: Path) -> str:
    """The whole speed page of ``record``: head, machine line, the table and the goals it answers."""
    settings, rows = record["settings"], record["results"]
    text = page_head(record, PAGE_TITLE, PAGE_PROSE, page)
    text += f"\nMedian of {settings['rounds']} interleaved rounds of {settings['steps']} steps:\n\n"
    text += markdown_table(rows) + "\n"
    if sentences := goals(rows):
        text += "\n" + " ".join(sentences) + "\n"
    return text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", action="append", choices=list(TASKS), help="env id (repeatable); default all")
    parser.add_argument("--steps", type=int, default=2000, help="env steps per measurement")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds; the median is reported")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-panda-gym", action="store_true", help="skip the panda-gym comparison")
    add_page_arguments(parser, "docs/speed.md")
    args = parser.parse_args()
    if args.from_record:
        if args.page is None:
            parser.error("--from-record needs --page")
        publish(args.page, load_record(args.page), render_page)
        return

    env_ids = args.env or list(TASKS)
    samples: dict[str, dict[str, list[float]]] = {
        env_id: {"env": [], "physics": [], "panda-gym": [], "make": []} for env_id in env_ids
    }
    failures: dict[str, str] = {}
    with tqdm(total=len(env_ids) * args.rounds, desc="measuring", unit="env") as progress:
        for round_index in range(args.rounds):
            for env_id in env_ids:
                samples[env_id]["make"].append(time_make(env_id))
                seed = args.seed + round_index
                samples[env_id]["env"].append(time_env(env_id, args.steps, seed))
                samples[env_id]["physics"].append(time_physics(env_id, record_env(env_id, args.steps, seed)))
                if not args.no_panda_gym and env_id in PANDA_GYM_IDS and env_id not in failures:
                    result = time_panda_gym(PANDA_GYM_IDS[env_id], args.steps, args.seed + round_index)
                    if isinstance(result, str):
                        failures[env_id] = result
                    else:
                        samples[env_id]["panda-gym"].append(result)
                progress.update()

    rows = summarise(samples, failures)
    print(
        f"\nmedian of {args.rounds} interleaved rounds of {args.steps} steps (random actions, resets included)\n"
    )
    print(markdown_table(rows))
    for sentence in goals(rows):
        print(sentence)
    if args.page is not None:
        settings = {"steps": args.steps, "rounds": args.rounds, "seed": args.seed}
        publish(args.page, new_record("benchmarks/env_throughput.py", sys.argv[1:], settings, rows), render_page)


if __name__ == "__main__":
    main()
