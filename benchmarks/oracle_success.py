"""Success rates of the scripted oracles at each precision preset, as a markdown table.

For every registered environment that has an oracle (or those given with --env), and for each precision
preset (5 cm, 2 cm, 1 cm, 5 mm; with 0.3, 0.2, 0.1, 0.05 rad where the goal has an orientation), the oracle
plays --episodes episodes seeded --seed, --seed + 1, ... in an env made at that preset (the preset also
decides which goals reset resamples as already achieved). A cell reads "any / final": the percentage of
episodes whose goal was achieved at some step, and at the last step.

    python benchmarks/oracle_success.py --episodes 100
    python benchmarks/oracle_success.py --env PandaStack-v0 --env PandaPickAndPlace-v0
"""

from __future__ import annotations

import argparse
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import panda_precision_bench  # noqa: F401  (registers the environments)
from panda_precision_bench import PRECISION_PRESETS
from panda_precision_bench.arguments import threshold_list
from panda_precision_bench.registry import TASKS
from panda_precision_bench.scripted import run_episode, scripted_policy


def oracle_env_ids() -> list[str]:
    """Registered environments whose task has an oracle, in registry order."""
    return [env_id for env_id, spec in TASKS.items() if spec.oracle is not None]


def success_rates(
    env_id: str, preset: str, episodes: int, seed: int, progress: tqdm, max_episode_steps: int | None = None
) -> tuple[float, float, list[int]]:
    """Fractions of episodes solved at any step and at the final step, at ``preset`` (and horizon
    ``max_episode_steps``, the registry's if ``None``), and the step of first success of each solved one."""
    env = gym.make(env_id, **_thresholds(preset), max_episode_steps=max_episode_steps)
    policy = scripted_policy(env)
    any_step = final_step = 0
    first_steps = []
    for index in range(episodes):
        outcome = run_episode(env, policy, seed=seed + index)
        any_step += outcome["success_any"]
        final_step += outcome["success_final"]
        if outcome["first_success_step"] is not None:
            first_steps.append(outcome["first_success_step"])
        progress.update()
    env.close()
    return any_step / episodes, final_step / episodes, first_steps


def _thresholds(preset: str) -> dict[str, Any]:
    """``make``'s threshold arguments for ``preset``: a preset's name, or a distance in metres (``"0.002"``)."""
    if preset in PRECISION_PRESETS:
        return {"precision": preset}
    return {"distance_threshold": float(preset)}


def _threshold_label(preset: str) -> str:
    if preset not in PRECISION_PRESETS:
        return f"{float(preset) * 1000:g} mm"
    precision = PRECISION_PRESETS[preset]
    if precision.distance >= 0.01:
        return f"{precision.distance * 100:g} cm / {precision.rotation:g} rad"
    return f"{precision.distance * 1000:g} mm / {precision.rotation:g} rad"


def _percentiles(steps: list[int]) -> str:
    if not steps:
        return "-"
    median, p90 = np.percentile(steps, [50, 90])
    return f"{median:.0f} / {p90:.0f} / {max(steps)}"


def markdown_table(
    results: dict[str, dict[str, tuple[float, float, list[int]]]], max_episode_steps: int | None
) -> str:
    """The success table, with the steps of first success at the loosest column (what horizons are set from)."""
    presets = list(next(iter(results.values())))
    loosest = _threshold_label(presets[0]).split(" /")[0]
    lines = [
        "| env | steps | "
        + " | ".join(_threshold_label(preset) for preset in presets)
        + f" | first success at {loosest}: median / p90 / max |",
        "|---|---:|" + "---:|" * (len(presets) + 1),
    ]
    for env_id, by_preset in results.items():
        cells = [f"{100 * by_preset[p][0]:.0f} / {100 * by_preset[p][1]:.0f}" for p in presets]
        steps = max_episode_steps or TASKS[env_id].max_episode_steps
        first = _percentiles(by_preset[presets[0]][2])
        lines.append(f"| {env_id} | {steps} | " + " | ".join(cells) + f" | {first} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument(
        "--env",
        action="append",
        choices=oracle_env_ids(),
        help="environment to measure (repeatable); default: every registered env with an oracle",
    )
    parser.add_argument("--episodes", type=int, default=100, help="episodes per env and preset (default 100)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode (default 0)")
    parser.add_argument(
        "--distance-thresholds",
        type=threshold_list,
        help="comma-separated distance thresholds in m instead of the presets (the rotation threshold stays "
        "the task's default), e.g. 0.002,0.001,0.0005 to see how precise a task can be made",
    )
    parser.add_argument(
        "--max-episode-steps",
        type=int,
        help="horizon instead of the registry's (to see whether it limits precision)",
    )
    args = parser.parse_args()
    if args.episodes < 1:
        parser.error("--episodes must be at least 1")
    env_ids = args.env or oracle_env_ids()
    columns = [f"{t:g}" for t in args.distance_thresholds] if args.distance_thresholds else list(PRECISION_PRESETS)
    results: dict[str, dict[str, tuple[float, float, list[int]]]] = {}
    with tqdm(total=len(env_ids) * len(columns) * args.episodes, unit="episode") as progress:
        for env_id in env_ids:
            results[env_id] = {}
            for preset in columns:
                progress.set_description(f"{env_id} {preset}")
                results[env_id][preset] = success_rates(
                    env_id, preset, args.episodes, args.seed, progress, args.max_episode_steps
                )
    print(f"Oracle success, % of {args.episodes} seeded episodes: goal reached at any step / at the final step.")
    if args.distance_thresholds:
        print("Columns are distance thresholds; orientation goals keep their task's rotation threshold.")
    else:
        print("Columns are the precision presets; the rotation threshold applies to orientation goals only.")
    print()
    print(markdown_table(results, args.max_episode_steps))


if __name__ == "__main__":
    main()
