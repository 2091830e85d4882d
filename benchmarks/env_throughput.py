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

    OMP_NUM_THREADS=1 taskset -c 1 python benchmarks/env_throughput.py --steps 2000 --rounds 5

Pin it to one core (``taskset``): moves between cores changed a rate by up to 8% from run to run.
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import dataclass, field

import gymnasium as gym
import mujoco
import numpy as np
from tqdm import tqdm

import panda_precision_bench  # noqa: F401  (registers the environments)
from panda_precision_bench.registry import TASKS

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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", action="append", choices=list(TASKS), help="env id (repeatable); default all")
    parser.add_argument("--steps", type=int, default=2000, help="env steps per measurement")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds; the median is reported")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-panda-gym", action="store_true", help="skip the panda-gym comparison")
    args = parser.parse_args()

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

    print(
        f"\nmedian of {args.rounds} interleaved rounds of {args.steps} steps (random actions, resets included)\n"
    )
    print(
        "| env | env steps/s | physics limit steps/s | env / physics | panda-gym v3 steps/s | env / panda-gym "
        "| make (ms) |"
    )
    print("|---|---|---|---|---|---|---|")
    for env_id in env_ids:
        env_rate = statistics.median(samples[env_id]["env"])
        physics_rate = statistics.median(samples[env_id]["physics"])
        panda_gym = samples[env_id]["panda-gym"]
        if panda_gym:
            reference = statistics.median(panda_gym)
            other, ratio = f"{reference:.0f}", f"{env_rate / reference:.2f}x"
        else:
            other, ratio = failures.get(env_id, "-" if env_id not in PANDA_GYM_IDS else "skipped"), "-"
        share = env_rate / physics_rate
        make_ms = 1000 * statistics.median(samples[env_id]["make"])
        print(
            f"| {env_id} | {env_rate:.0f} | {physics_rate:.0f} | {share:.0%} | {other} | {ratio} | {make_ms:.0f} |"
        )


if __name__ == "__main__":
    main()
