"""Where an env step's time goes, measured inside the stepping loop, two ways.

Profilers and loops that call one function many times measure it with warm caches; inside an env step each
part runs right after 20 physics substeps, with its code and data cold, and costs up to several times more.
So both measurements step ``gymnasium.make(ID)`` with seeded random actions, resets included:

* **Timed parts**: the parts of the step (the action check, the arm's action-to-servo mapping with the IK
  solve inside it, the instability check, the observation, reward and info) and ``reset`` are wrapped with
  timers, and each part's time per step is printed; what they leave of the step is the physics (20
  ``mj_step``), the state readout after it and gymnasium's wrappers. The timers read ``perf_counter_ns``
  (wall time, no system call: pin the process to a quiet core); a CPU-time clock is a system call, whose
  calls around every part would slow the step by tens of microseconds, most of it charged to the parts.
* **Marginal cost by replay** (``--rounds``): the step's time with one part replaced by a replay of what it
  returned in a recorded run of the same seed, against the whole step. Actions are drawn before the run, so
  a replayed part leaves the trajectory unchanged (checked: the final state is the same to the bit); what a
  part costs is what its absence saves, caches and all, with no timer inside the step. Rounds interleave the
  variants so that machine noise hits all alike; rates are per second of the process's CPU time. The
  savings of single parts need not add up to that of all of them together: a part that runs first after the
  physics pays for bringing code back into the caches, which its absence passes on to the next.

    OMP_NUM_THREADS=1 taskset -c 1 python benchmarks/step_profile.py --env PandaPush-v0 --steps 5000 \
        --page docs/step_profile.md

``--page`` also writes the tables into the page and its record (``benchmarks/pages.py``).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import panda_precision_bench  # noqa: F401  (registers the environments)
from panda_precision_bench.registry import TASKS

sys.path.insert(0, str(Path(__file__).resolve().parent))
from pages import add_page_arguments, load_record, new_record, page_head, publish  # noqa: E402
from pages import markdown_table as table_of  # noqa: E402

#: The parts of a step that are timed and replayed: (the name printed, the object's name on the env's
#: ``unwrapped``, ``""`` for the env itself, the method).
PARTS = (
    ("action check", "", "_check_action"),
    ("action to servo commands", "arm", "apply"),
    ("  of which the IK solve", "controller", "compute"),
    ("instability check", "", "_physics_failed"),
    ("observation", "", "_get_obs"),
    ("reward and info", "", "_outcome"),
)
#: The parts a replay can stand in for: each returns a value and changes no simulation state (the arm's
#: ``apply`` writes servo commands, so its IK solve is replayed instead).
REPLAYED = ("action check", "  of which the IK solve", "instability check", "observation", "reward and info")
#: The row of the replay of every part of :data:`REPLAYED` at once.
ALL_REPLAYED = "all replayable parts together"
#: The rows of the page's table, in order: the parts, then what the timers leave of the step, then the step.
ROWS = (*(name for name, _, _ in PARTS), ALL_REPLAYED, "reset (per step)", "physics, readout, wrappers", "step")


def _owner(base: Any, attribute: str) -> Any:
    return getattr(base, attribute) if attribute else base


def _seeded_actions(env: gym.Env, steps: int, seed: int) -> list[np.ndarray]:
    env.action_space.seed(seed)
    return [env.action_space.sample() for _ in range(steps)]


def _timed(function: Callable, totals: dict[str, int], name: str) -> Callable:
    clock = time.perf_counter_ns

    def timed(*args: Any, **kwargs: Any) -> Any:
        start = clock()
        try:
            return function(*args, **kwargs)
        finally:
            totals[name] += clock() - start

    return timed


def profile_step(env_id: str, steps: int, seed: int) -> dict[str, float]:
    """Microseconds per step of each part of ``env_id``'s step, of the rest, and of the whole step."""
    env = gym.make(env_id)
    base = env.unwrapped
    names = [name for name, _, _ in PARTS]
    totals = dict.fromkeys([*names, "reset"], 0)
    for name, owner, method in PARTS:
        setattr(_owner(base, owner), method, _timed(getattr(_owner(base, owner), method), totals, name))
    actions = _seeded_actions(env, steps, seed)
    env.reset(seed=seed)
    totals.update(dict.fromkeys(totals, 0))  # the first reset is not part of the loop
    clock = time.perf_counter_ns
    start = clock()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            before, reset_start = dict(totals), clock()
            env.reset()
            totals.update(before)  # reset's own observation and outcome count under reset only
            totals["reset"] += clock() - reset_start
    whole = clock() - start
    env.close()
    result = {name: totals[name] / steps / 1000 for name in names}
    result["reset (per step)"] = totals["reset"] / steps / 1000
    outer_parts = sum(totals[name] for name in names if not name.startswith(" "))  # the IK is inside apply
    result["physics, readout, wrappers"] = (whole - totals["reset"] - outer_parts) / steps / 1000
    result["step"] = whole / steps / 1000
    return result


def _recorder(function: Callable, outputs: list) -> Callable:
    def recording(*args: Any, **kwargs: Any) -> Any:
        value = function(*args, **kwargs)
        outputs.append(_frozen(value))
        return value

    return recording


def _frozen(value: Any) -> Any:
    """A copy of a part's return value, so that what the caller does with it (the env adds to an info dict,
    a user may write into an observation) reaches neither the recording nor a later replay of it."""
    if isinstance(value, np.ndarray):
        return value.copy()
    if isinstance(value, dict):
        return {key: _frozen(item) for key, item in value.items()}
    if isinstance(value, tuple):
        return tuple(_frozen(item) for item in value)
    if isinstance(value, list):
        return list(value)
    return value


def _replayer(outputs: list) -> Callable:
    replay: Iterator = iter(outputs)

    def replayed(*args: Any, **kwargs: Any) -> Any:
        return _frozen(next(replay))

    return replayed


def _stepped(env_id: str, actions: list[np.ndarray], seed: int, patch: Callable[[Any], None]) -> tuple:
    """CPU seconds of stepping ``env_id`` through ``actions`` (resets included) after ``patch(unwrapped)``,
    and the final ``qpos``."""
    env = gym.make(env_id)
    env.reset(seed=seed)
    patch(env.unwrapped)
    start = time.process_time()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    seconds = time.process_time() - start
    qpos = env.unwrapped.data.qpos.copy()
    env.close()
    return seconds, qpos


def marginal_costs(env_id: str, steps: int, seed: int, rounds: int) -> dict[str, float]:
    """Microseconds per step that replaying each part of :data:`REPLAYED` (and all of them together) saves
    against the whole step, the median over ``rounds`` interleaved rounds; and the whole step's time."""
    probe = gym.make(env_id)
    actions = _seeded_actions(probe, steps, seed)
    probe.close()
    recorded: dict[str, list] = {name: [] for name in REPLAYED}
    parts = {name: (owner, method) for name, owner, method in PARTS if name in REPLAYED}

    def record(base: Any) -> None:
        for name, (owner, method) in parts.items():
            target = _owner(base, owner)
            setattr(target, method, _recorder(getattr(target, method), recorded[name]))

    _, reference = _stepped(env_id, actions, seed, record)

    def replaying(names: tuple[str, ...]) -> Callable[[Any], None]:
        def patch(base: Any) -> None:
            for name in names:
                owner, method = parts[name]
                setattr(_owner(base, owner), method, _replayer(recorded[name]))

        return patch

    variants = {"step": (), **{name: (name,) for name in REPLAYED}, ALL_REPLAYED: REPLAYED}
    times: dict[str, list[float]] = {variant: [] for variant in variants}
    for _ in range(rounds):
        for variant, names in variants.items():
            seconds, qpos = _stepped(env_id, actions, seed, replaying(names))
            if not np.array_equal(qpos, reference):
                raise RuntimeError(
                    f"{env_id}: replaying {variant!r} changed the trajectory; the replay is unfaithful"
                )
            times[variant].append(seconds / steps * 1e6)
    whole = statistics.median(times["step"])
    result = {variant: whole - statistics.median(times[variant]) for variant in variants if variant != "step"}
    result["step"] = whole
    return result


def markdown_table(profile: dict[str, float], savings: dict[str, float] | None) -> str:
    """One env's table: each row of :data:`ROWS` with its timed microseconds and, where measured, its
    marginal cost by replay (``-`` where a measurement does not give the row)."""
    header = ["part", "timed (us)"] + (["marginal cost by replay (us)"] if savings is not None else [])
    rows = []
    for name in ROWS:
        row = [name.strip(), f"{profile[name]:.1f}" if name in profile else "-"]
        if savings is not None:
            row.append(f"{savings[name]:.1f}" if name in savings else "-")
        rows.append(row)
    return table_of(header, rows)


PAGE_TITLE = "Where a step's time goes"

PAGE_PROSE = """
`benchmarks/step_profile.py` steps an env with seeded random actions, resets included, and measures each
part of its step two ways, because a part inside a step, right after 20 physics substeps with its code and
data cold, costs several times what it costs in a loop of its own:

- **timed**: timers around each part (wall time through `perf_counter_ns`); what they leave of the step is
  the physics (20 `mj_step`), the state readout after it and gymnasium's wrappers. The timers themselves add
  to the step, most of it charged to the parts;
- **marginal cost by replay**: the time a step saves when the part is replaced by a replay of what it
  returned in a recorded run of the same seed, median over interleaved rounds, per CPU-second. The
  trajectory stays the same to the bit (the script checks it), and no timer runs inside the step. The
  savings of single parts need not add up to that of all together: the part that runs first after the
  physics pays for bringing code back into the caches.

"Action to servo commands" is the arm's mapping of an action to servo setpoints, the IK solve inside it
(mink's `Configuration.update`, its frame task's error and Jacobian, the QP objective and daqp's solve). The
physics limit of the same trajectories, the bare `mj_step` replay, is on the [speed page](speed.md); the
rest of a step is this glue, which the env computes in Python floats where NumPy's per-call cost would
dominate. Earlier profiles: [speed_history.md](speed_history.md).
"""


def render_page(record: dict[str, Any], page: Path) -> str:
    """The whole step-profile page of ``record``: head, machine line and one table per env."""
    settings, results = record["settings"], record["results"]
    text = page_head(record, PAGE_TITLE, PAGE_PROSE, page)
    replay = f"; replay: median of {settings['rounds']} rounds" if settings.get("rounds") else ""
    for env_id, result in results.items():
        text += f"\n## {env_id}\n\n{settings['steps']} steps of seeded random actions (seed {settings['seed']})"
        text += f"{replay}.\n\n"
        text += markdown_table(result["timed"], result.get("replay")) + "\n"
    return text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", action="append", choices=list(TASKS), help="env id (repeatable); default Push")
    parser.add_argument("--steps", type=int, default=5000, help="env steps per env and measurement")
    parser.add_argument("--rounds", type=int, default=5, help="interleaved rounds of the replay; 0 skips it")
    parser.add_argument("--seed", type=int, default=0)
    add_page_arguments(parser, "docs/step_profile.md")
    args = parser.parse_args()
    if args.from_record:
        if args.page is None:
            parser.error("--from-record needs --page")
        publish(args.page, load_record(args.page), render_page)
        return
    if args.steps < 1:
        parser.error(f"--steps must be at least 1, got {args.steps}")
    if args.rounds < 0:
        parser.error(f"--rounds must be at least 0, got {args.rounds}")
    env_ids = args.env or ["PandaPush-v0"]
    results: dict[str, dict[str, dict[str, float]]] = {}
    for env_id in tqdm(env_ids, unit="env"):
        results[env_id] = {"timed": profile_step(env_id, args.steps, args.seed)}
        if args.rounds:
            results[env_id]["replay"] = marginal_costs(env_id, args.steps, args.seed, args.rounds)
    for env_id, result in results.items():
        print(f"\n{env_id}: us per step, {args.steps} steps of seeded random actions\n")
        print(markdown_table(result["timed"], result.get("replay")))
    if args.page is not None:
        settings = {"steps": args.steps, "rounds": args.rounds, "seed": args.seed}
        publish(args.page, new_record("benchmarks/step_profile.py", sys.argv[1:], settings, results), render_page)


if __name__ == "__main__":
    main()
