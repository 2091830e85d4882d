"""Success rates of the scripted oracles at each precision preset, as a markdown table.

For every registered environment that has an oracle (or those given with --env), and for each precision
preset (5 cm, 2 cm, 1 cm, 5 mm; with 0.3, 0.2, 0.1, 0.05 rad where the goal has an orientation), the oracle
plays --episodes episodes seeded --seed, --seed + 1, ... in an env made at that preset (the preset also
decides which goals reset resamples as already achieved). A cell reads "any / final": the percentage of
episodes whose goal was achieved at some step, and at the last step.

    python benchmarks/oracle_success.py --env PandaStack-v0 --env PandaPickAndPlace-v0
    python benchmarks/oracle_success.py --episodes 100 --page docs/oracles.md

With ``--page`` it also measures Reach below the presets (``FINE_THRESHOLDS``) and writes the page and its
record (``benchmarks/pages.py``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import panda_precision_bench  # noqa: F401  (registers the environments)
from panda_precision_bench import PRECISION_PRESETS
from panda_precision_bench.arguments import threshold_list
from panda_precision_bench.registry import TASKS
from panda_precision_bench.scripted import run_episode, scripted_policy

sys.path.insert(0, str(Path(__file__).resolve().parent))
from pages import add_page_arguments, load_record, new_record, page_head, publish  # noqa: E402
from pages import markdown_table as markdown_table_of  # noqa: E402


def oracle_env_ids() -> list[str]:
    """Registered environments whose task has an oracle, in registry order."""
    return [env_id for env_id, spec in TASKS.items() if spec.oracle is not None]


#: Where the page's second table looks below the presets: Reach, whose oracle drives the agents' own
#: controller, at distances tighter than the tightest preset.
FINE_ENV = "PandaReach-v0"
FINE_THRESHOLDS = (0.002, 0.001, 0.0005)

#: One cell of the table: fractions solved at any step and at the final step, and the median, 90th percentile
#: and maximum of the step of first success over the solved episodes (``None`` if none was solved).
Cell = dict[str, Any]


def success_rates(
    env_id: str, preset: str, episodes: int, seed: int, progress: tqdm, max_episode_steps: int | None = None
) -> Cell:
    """The cell of ``env_id`` at ``preset`` (and horizon ``max_episode_steps``, the registry's if ``None``):
    fractions of episodes solved at any step and at the final step, and when the solved ones first were."""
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
    return {"any": any_step / episodes, "final": final_step / episodes, "first_success": _percentiles(first_steps)}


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


def _percentiles(steps: list[int]) -> list[int] | None:
    if not steps:
        return None
    median, p90 = np.percentile(steps, [50, 90])
    return [round(float(median)), round(float(p90)), int(max(steps))]


def markdown_table(results: dict[str, dict[str, Cell]], max_episode_steps: int | None) -> str:
    """The success table, with the steps of first success at the loosest column (what horizons are set from)."""
    presets = list(next(iter(results.values())))
    loosest = _threshold_label(presets[0]).split(" /")[0]
    header = ["env", "steps", *(_threshold_label(preset) for preset in presets)]
    header.append(f"first success at {loosest}: median / p90 / max")
    rows = []
    for env_id, by_preset in results.items():
        cells = [f"{100 * by_preset[p]['any']:.0f} / {100 * by_preset[p]['final']:.0f}" for p in presets]
        steps = max_episode_steps or TASKS[env_id].max_episode_steps
        first = by_preset[presets[0]]["first_success"]
        cells.append(" / ".join(str(step) for step in first) if first else "-")
        rows.append([env_id, steps, *cells])
    return markdown_table_of(header, rows, "lr" + "r" * (len(presets) + 1))


def measure(
    env_ids: list[str], columns: list[str], episodes: int, seed: int, max_episode_steps: int | None
) -> dict[str, dict[str, Cell]]:
    """Every cell of ``env_ids`` x ``columns`` (preset names or distances in metres)."""
    results: dict[str, dict[str, Cell]] = {}
    with tqdm(total=len(env_ids) * len(columns) * episodes, unit="episode") as progress:
        for env_id in env_ids:
            results[env_id] = {}
            for preset in columns:
                progress.set_description(f"{env_id} {preset}")
                results[env_id][preset] = success_rates(
                    env_id, preset, episodes, seed, progress, max_episode_steps
                )
    return results


PAGE_TITLE = "Scripted oracles: how much precision each task permits"

PAGE_PROSE = """
`panda_precision_bench/scripted/` has a hand-written closed-loop policy for every task (`ppb demo ENV
--policy scripted`). Each plays seeded episodes in an env made at each precision preset (the rotation
threshold tightens with the distance, and applies to orientation goals only). A cell reads "goal achieved at
any step / at the final step", in % of the episodes; the last column gives the step of first success at the
loosest threshold over the solved episodes, from which the episode lengths of the registry are set (with
room for the slowest solved episode). `--env ID` measures one task, `--max-episode-steps N` another horizon
(to see whether a horizon limits precision).

What the oracles do, and so what their rates say about a task:

- Reach, PickAndPlace, Stack and PickAndPlaceRotate drive the agents' own end-effector controller to the
  goal and hold it; a cell below 100 there would be a task or controller fault.
- The pushing oracles (Push, PushAndRotate, Flip, PushAndBalance) push the object in strokes along a face's
  normal, following the hand's real travel per stroke and re-planning when the object moves; they reach tight
  poses in passing without holding them, hence the low final-step rates at 1 cm and 5 mm. Flip's oracle waits
  until a tipped cube rests on its new face before pushing, and tips a knocked-over cube back up.
- Slide's oracle plans each strike on a copy of the env, then plays it.
- PushAndBalance pushes the cube up the slope and holds it; the cube can roll over its front edge as the
  hand climbs (`scripted/push_and_balance.py`).
- The oracles approach targets at half the remaining distance per step (`APPROACH_GAIN`), since the hand
  overshoots when stopped from full speed (the robot page).

Earlier tables and how the oracles and horizons got here: [oracles_history.md](oracles_history.md).
"""

FINE_PROSE = """
The precision study trains Reach below the tightest preset, so the arm must hold tighter goals than the
presets': the same oracle, which drives the controller an agent drives, at {thresholds}.
"""


def render_page(record: dict[str, Any], page: Path) -> str:
    """The whole oracles page of ``record`` (head, the presets table, and the fine table where measured)."""
    results, settings = record["results"], record["settings"]
    horizon = settings.get("max_episode_steps")
    text = page_head(record, PAGE_TITLE, PAGE_PROSE, page)
    text += "\n## At the precision presets\n\n"
    text += f"{settings['episodes']} episodes per cell, seeds {settings['seed']} on.\n\n"
    text += markdown_table(results["presets"], horizon) + "\n"
    if results.get("fine"):
        labels = ", ".join(_threshold_label(column) for column in next(iter(results["fine"].values())))
        text += "\n## Below the presets\n" + FINE_PROSE.format(thresholds=labels) + "\n"
        text += markdown_table(results["fine"], horizon) + "\n"
    return text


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
        "the task's default), e.g. 0.002,0.001,0.0005 to see how precise a task can be made; with --page, the "
        f"thresholds of the page's second table ({FINE_ENV} only; default "
        f"{','.join(f'{t:g}' for t in FINE_THRESHOLDS)})",
    )
    parser.add_argument(
        "--max-episode-steps",
        type=int,
        help="horizon instead of the registry's (to see whether it limits precision)",
    )
    add_page_arguments(parser, "docs/oracles.md")
    args = parser.parse_args()
    if args.from_record:
        if args.page is None:
            parser.error("--from-record needs --page")
        publish(args.page, load_record(args.page), render_page)
        return
    if args.episodes < 1:
        parser.error("--episodes must be at least 1")
    env_ids = args.env or oracle_env_ids()
    fine = [f"{t:g}" for t in (args.distance_thresholds or FINE_THRESHOLDS)]
    if args.page is not None:
        results = {
            "presets": measure(env_ids, list(PRECISION_PRESETS), args.episodes, args.seed, args.max_episode_steps)
        }
        if FINE_ENV in env_ids:
            results["fine"] = measure([FINE_ENV], fine, args.episodes, args.seed, args.max_episode_steps)
    else:
        columns = fine if args.distance_thresholds else list(PRECISION_PRESETS)
        results = {"presets": measure(env_ids, columns, args.episodes, args.seed, args.max_episode_steps)}
    print(f"Oracle success, % of {args.episodes} seeded episodes: goal reached at any step / at the final step.")
    print()
    for table in results.values():
        print(markdown_table(table, args.max_episode_steps), end="\n\n")
    if args.page is not None:
        settings = {"episodes": args.episodes, "seed": args.seed, "max_episode_steps": args.max_episode_steps}
        publish(
            args.page, new_record("benchmarks/oracle_success.py", sys.argv[1:], settings, results), render_page
        )


if __name__ == "__main__":
    main()
