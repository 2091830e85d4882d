"""The precision study: its grid and budgets, the specs it reuses or writes, its statistics from the evidence,
and (slow tier) a study trained end to end, then extended by a user's plugin strategy on a local Ray instance."""

from __future__ import annotations

import csv
import importlib.util
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from baselines.commands import study
from baselines.errors import UserError
from baselines.experiments.evidence import read_entries
from baselines.experiments.plotting import png_description
from baselines.experiments.statistics import probability_of_improvement
from baselines.experiments.study_results import table_markdown

BOARD = Path(__file__).resolve().parents[1] / "leaderboard"
REACH = {"envs": "PandaReach-v0", "strategies": ["future", "next_future"], "seeds": "0-4", "preset": "small",
         "eval_freq": 1000, "eval_episodes": 20, "backend": "sbx"}  # fmt: skip
PLUGIN = '''
from baselines.agent.strategies import FutureHerReplayBuffer, register_strategy


@register_strategy("final_study")
class FinalHerReplayBuffer(FutureHerReplayBuffer):
    """HER's "final" strategy: relabel with the episode's last achieved goal."""

    def _goal_positions(self, current, ep_length):
        return ep_length - 1
'''


def _board_with(tmp_path: Path, entries: str = "") -> Path:
    """A copy of the committed specs, with the evidence entries whose names contain ``entries`` (none if empty)."""
    board = tmp_path / "board"
    shutil.copytree(BOARD / "specs", board / "specs")
    (board / "evidence").mkdir()
    if entries:
        for entry in (BOARD / "evidence").glob(f"*{entries}*"):
            shutil.copytree(entry, board / "evidence" / entry.name)
    return board


def test_a_study_refuses_unknown_keys_and_a_missing_reference() -> None:
    with pytest.raises(UserError, match=r"unknown keys \['seed'\]"):
        study.load_study({**REACH, "thresholds": [0.005], "timesteps": 20000, "seed": 0}, "s")
    with pytest.raises(UserError, match="must include the reference 'future'"):
        study.load_study({**REACH, "strategies": "next_future", "thresholds": [0.005], "timesteps": 20000}, "s")
    with pytest.raises(UserError, match="needs thresholds"):
        study.load_study({**REACH, "timesteps": 20000}, "s")


def test_the_committed_grid_loads_with_a_budget_per_threshold() -> None:
    values = json.loads((BOARD / "grids" / "reach_precision.json").read_text())
    loaded = study.load_study(values, "reach_precision")
    assert loaded.thresholds == (0.02, 0.01, 0.005, 0.002, 0.001)
    assert loaded.budget(0.002) == 40000 and loaded.budget(0.005) == 20000


def test_specs_of_the_same_protocol_are_reused_and_others_written(tmp_path: Path) -> None:
    board = _board_with(tmp_path)
    values = {**REACH, "thresholds": [0.005, 0.02], "timesteps": {"0.005": 20000, "0.02": 20000}, "seeds": "0-6"}
    specs = study.study_specs(board, study.load_study(values, "s"), write=True)
    assert [name for name, _ in specs] == [
        "reach_2cm_future_20k_sbx",
        "reach_2cm_next_future_20k_sbx",
        "reach_5mm_future_20k_sbx",
        "reach_5mm_next_future_20k_sbx",
    ]
    written = json.loads((board / "specs" / "reach_2cm_future_20k_sbx.json").read_text())
    assert (written["thresholds"], written["timesteps"], written["seeds"]) == (0.02, 20000, list(range(7)))
    reused = json.loads((board / "specs" / "reach_5mm_future_20k_sbx.json").read_text())
    assert reused["seeds"] == list(range(7))  # the committed 0-5, and the study's 6
    other = {**values, "eval_episodes": 10, "thresholds": [0.005], "timesteps": 20000}
    with pytest.raises(UserError, match="reach_5mm_future_20k_sbx.json exists with another protocol"):
        study.study_specs(board, study.load_study(other, "s"), write=False)


def test_a_plugin_strategy_is_trained_against_the_committed_baselines(tmp_path: Path) -> None:
    plugin = tmp_path / "final_plugin.py"
    plugin.write_text(PLUGIN)
    board = _board_with(tmp_path, "PandaReach-v0_d0.005_future_small_20000steps_eval1000x20_envs1_sbx_f94")
    values = {**REACH, "strategies": "future,final_study", "thresholds": [0.005], "timesteps": 20000,
              "plugins": [str(plugin)]}  # fmt: skip
    loaded = study.load_study(values, "s")
    specs = study.study_specs(board, loaded, write=False)
    missing = study.missing_seeds(board, loaded, specs)
    assert missing == {"reach_5mm_future_20k_sbx": [], "reach_5mm_final_study_20k_sbx": [0, 1, 2, 3, 4]}


def test_the_outputs_are_the_statistics_of_the_evidence(tmp_path: Path) -> None:
    board = _board_with(tmp_path, "PandaReach-v0_d0.005_")
    values = {**REACH, "thresholds": [0.02, 0.005], "timesteps": 20000}
    loaded = study.load_study(values, "reach")
    out = study.write_outputs(board, loaded, study.study_specs(board, loaded, write=False))

    entries = {e.key["strategy"]: e for e in read_entries(board / "evidence")[0] if e.spec.endswith("_20k_sbx")}
    means = {
        strategy: np.array(
            [
                np.mean([e["success_rate"] for e in doc["evaluations"]])
                for doc in entries[strategy].seeds
                if doc["config"]["seed"] in range(5)
            ]  # fmt: skip
        )
        for strategy in ("future", "next_future")
    }
    expected = probability_of_improvement(means["next_future"].reshape(-1, 1), means["future"].reshape(-1, 1))
    (row,) = list(csv.DictReader((out / "precision.csv").open()))
    assert (row["threshold_m"], row["strategy"], row["seeds"]) == ("0.005", "next_future", "5")
    assert float(row["p_mean_point"]) == pytest.approx(expected[0], abs=1e-4)
    assert float(row["mean_success"]) == pytest.approx(means["next_future"].mean(), abs=1e-4)
    table = (out / "precision.md").read_text()
    assert "| 5mm | 20k | next_future | 5 vs 5 |" in table
    assert "Not on the board yet: future at 2cm, next_future at 2cm." in table
    assert png_description(out / "precision.png").startswith("data sha256 ")


def test_too_few_seeds_are_said_in_the_table() -> None:
    row = {"threshold_m": 0.002, "budget": 40000, "strategy": "next_future", "seeds": 3, "reference_seeds": 5,
           "mean_success": 0.2, "reference_mean_success": 0.1, "p_mean": [0.8, 0.5, 1.0],
           "p_steps": [0.5, 0.5, 0.5], "reached": 0, "reference_reached": 0}  # fmt: skip
    assert "| 2mm | 40k | next_future | 3 vs 5 (too few for a claim) |" in table_markdown([row], "future")


def test_steps_to_the_level_are_no_comparison_where_no_seed_reached_it() -> None:
    row = {"threshold_m": 0.002, "budget": 40000, "strategy": "next_future", "seeds": 5, "reference_seeds": 5,
           "mean_success": 0.2, "reference_mean_success": 0.1, "p_mean": [0.8, 0.5, 1.0],
           "p_steps": [0.5, 0.5, 0.5], "reached": 0, "reference_reached": 0}  # fmt: skip
    assert "| 0.80 [0.50, 1.00] | - (none reached it) | 0/5 vs 0/5 |" in table_markdown([row], "future")
    reached = table_markdown([{**row, "reached": 1, "p_steps": [0.6, 0.5, 0.7]}], "future")
    assert "| 0.80 [0.50, 1.00] | 0.60 [0.50, 0.70] | 1/5 vs 0/5 |" in reached


def test_a_table_is_pasted_between_its_markers_and_again_over_itself(tmp_path: Path) -> None:
    loaded = study.load_study({**REACH, "thresholds": [0.02], "timesteps": 20000}, "tiny")
    out = study.outputs_dir(tmp_path, loaded)
    out.mkdir(parents=True)
    (out / "precision.md").write_text("| a |\n|---|\n")
    readme = tmp_path / "README.md"
    readme.write_text("top\n<!-- BEGIN study:tiny -->\n<!-- END study:tiny -->\nbottom\n")
    study.paste_table(readme, loaded, tmp_path)
    pasted = "top\n<!-- BEGIN study:tiny -->\n| a |\n|---|\n<!-- END study:tiny -->\nbottom\n"
    assert readme.read_text() == pasted
    study.paste_table(readme, loaded, tmp_path)
    assert readme.read_text() == pasted
    readme.write_text("<!-- END study:tiny -->\n<!-- BEGIN study:tiny -->\n")
    with pytest.raises(UserError, match="no <!-- BEGIN study:tiny --> ... <!-- END study:tiny --> markers"):
        study.paste_table(readme, loaded, tmp_path)


@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason='needs Ray Tune: pip install -e ".[sweep]"')
def test_a_study_trains_what_is_missing_then_a_plugin_on_ray(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    plugin = tmp_path / "final_plugin.py"
    plugin.write_text(PLUGIN)
    board = tmp_path / "board"
    (board / "specs").mkdir(parents=True)
    grid = tmp_path / "tiny.json"
    grid.write_text(json.dumps({"envs": "PandaReach-v0", "strategies": ["future", "next_future"],
                                "thresholds": [0.05], "seeds": "0", "timesteps": {"0.05": 1100},
                                "eval_freq": 550, "eval_episodes": 2}))  # fmt: skip
    common = [
        "--grid",
        str(grid),
        "--board",
        str(board),
        "--runs-root",
        str(tmp_path / "runs"),
        "--device",
        "cpu",
        "--allow-dirty",
    ]  # fmt: skip  (the suite may run in a dirty checkout)
    assert study.main(["precision", *common, "--jobs", "2"]) == 0
    assert "2 runs to train, 2 at a time" in capsys.readouterr().out
    table = (board / "studies" / "tiny" / "precision.md").read_text()
    assert "| 5cm | 1100 | next_future | 1 vs 1 (too few for a claim) |" in table

    # The transfer evaluates each run's final policy at thresholds the study did not train at, loosest first.
    assert study.main(["transfer", *common, "--at", "0.01,0.05", "--episodes", "4"]) == 0
    with (board / "studies" / "tiny" / "transfer.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert [key for key in rows[0] if key.startswith("success_at")] == ["success_at_0.05", "success_at_0.01"]
    final = {doc["config"]["strategy"]: doc["evaluations"][-1]["policy_sha256"]
             for entry in read_entries(board / "evidence")[0] for doc in entry.seeds}  # fmt: skip
    assert {row["strategy"]: row["policy_sha256"] for row in rows} == final
    # One set of episodes serves every threshold, so a tighter one can only succeed less often.
    assert all(float(row["success_at_0.01"]) <= float(row["success_at_0.05"]) for row in rows)
    assert "| future | 50 mm | 1 | **" in (board / "studies" / "tiny" / "transfer.md").read_text()

    with_plugin = [*common, "--strategies", "future,final_study", "--plugin", str(plugin)]
    ray = ["--executor", "ray", "--num-cpus", "2"]
    assert study.main(["precision", *with_plugin, *ray]) == 0
    out = capsys.readouterr().out
    assert "1 runs to train, Ray Tune trials" in out and "reach_5cm_final_study_1100_sb" in out
    assert (
        "| 5cm | 1100 | final_study | 1 vs 1 (too few for a claim) |"
        in (board / "studies" / "tiny" / "precision.md").read_text()
    )
    assert study.main(["precision", *with_plugin, "--dry-run"]) == 0
    assert capsys.readouterr().out.splitlines() == [
        "reach_5cm_future_1100_sbx: on the board",
        "reach_5cm_final_study_1100_sbx: on the board",
    ]


@pytest.mark.parametrize("name", sorted(path.name for path in (BOARD / "studies").iterdir()))
def test_the_committed_study_outputs_are_what_the_evidence_gives(tmp_path: Path, name: str) -> None:
    values = json.loads((BOARD / "grids" / f"{name}.json").read_text())
    loaded = study.load_study(values, name)
    board = tmp_path / "board"
    for part in ("specs", "evidence"):
        shutil.copytree(BOARD / part, board / part)
    out = study.write_outputs(board, loaded, study.study_specs(board, loaded, write=False))
    committed = study.outputs_dir(BOARD, loaded)
    grid = f"leaderboard/grids/{name}.json"
    stale = f"stale: run `ppb study precision --grid {grid} --outputs-only --readme README.md`"
    for part in ("precision.md", "precision.csv"):
        assert (out / part).read_text() == (committed / part).read_text(), stale
    assert png_description(out / "precision.png") == png_description(committed / "precision.png"), stale
    readme = (BOARD.parent / "README.md").read_text()
    begin, end = study.readme_markers(loaded)
    if begin not in readme:  # a study the README links to rather than shows
        link = f"](leaderboard/studies/{name}/precision.md)"
        assert link in readme, f"the README neither shows nor links the {name} study"
        return
    block = readme.split(begin)[1].split(end)[0]
    assert block.strip() == (committed / "precision.md").read_text().strip(), "the README's study table is stale"


@pytest.mark.parametrize("name", sorted(path.parent.name for path in (BOARD / "studies").glob("*/transfer.csv")))
def test_the_committed_transfer_table_evaluates_the_boards_final_policies(name: str) -> None:
    # The transfer table is computed from local runs, not from the evidence; what ties it to the board is each
    # row's policy digest, which must be the one the same run's last evaluation records.
    grid = json.loads((BOARD / "grids" / f"{name}.json").read_text())
    loaded = study.load_study(grid, name)
    committed = study.outputs_dir(BOARD, loaded)
    with (committed / "transfer.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert rows
    final_policies = {
        doc["evaluations"][-1].get("policy_sha256"): (
            doc["config"]["strategy"],
            doc["config"]["distance_threshold"],
            doc["config"]["seed"],
        )
        for entry in study.current_entries(BOARD, loaded).values()
        for doc in entry.seeds
    }
    for row in rows:
        labels = (row["strategy"], float(row["trained_at_m"]), int(row["seed"]))
        assert final_policies.get(row["policy_sha256"]) == labels, f"transfer row {labels}: not a final policy"
    readme = (BOARD.parent / "README.md").read_text()
    begin, end = study.readme_markers(loaded, "transfer")
    assert begin in readme, f"the README does not show the {name} study's transfer table"
    assert readme.split(begin)[1].split(end)[0].strip() == (committed / "transfer.md").read_text().strip()
