"""The leaderboard: entries from finished runs, README rendering, and reproducing a spec with a user strategy."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from baselines import evaluate, leaderboard
from baselines.rundir import RunConfig, RunDir


def fake_run(path: Path, seed: int, success: list[float], complete: bool = True, **changes) -> RunDir:
    """A run directory with hand-made evaluations every 1000 steps."""
    config = RunConfig(
        **{
            "env_id": "PandaPush-v0",
            "strategy": "next_future",
            "preset": "small",
            "distance_threshold": 0.02,
            "rotation_threshold": None,
            "seed": seed,
            "timesteps": 1000 * (len(success) - 1),
            "eval_freq": 1000,
            "eval_episodes": 10,
            "n_envs": 1,
            **changes,
        }
    )
    run = RunDir(path)
    run.write_config(config, {"commit": "abc123"})
    rows = [
        {"timesteps": 1000 * i, "success_rate": s, "final_success_rate": s, "mean_return": -1.0, "episodes": 10,
         "wall_time_s": 1.0}
        for i, s in enumerate(success)
    ]  # fmt: skip
    run.write_metrics(config, rows, complete=complete)
    return run


def read_results(board: Path) -> list[dict[str, str]]:
    with open(board / "results.csv", newline="") as file:
        return list(csv.DictReader(file))


def test_add_computes_the_entry_and_renders_the_readme(tmp_path: Path) -> None:
    a = fake_run(tmp_path / "a", 0, [0.0, 0.4, 1.0, 0.8])
    b = fake_run(tmp_path / "b", 1, [0.0, 0.2, 0.6, 0.6])
    board = tmp_path / "board"
    (board / "figures").mkdir(parents=True)
    (board / "figures" / "push_2cm.png").write_bytes(b"")
    assert leaderboard.main(["--dir", str(board), "add", str(a.path), str(b.path), "--level", "0.5"]) == 0
    (row,) = read_results(board)
    assert (row["env_id"], row["strategy"], row["preset"], row["distance_threshold"]) == (
        "PandaPush-v0", "next_future", "small", "0.02"
    )  # fmt: skip
    assert row["seeds"] == "0 1" and row["timesteps"] == "3000" and row["commit"] == "abc123"
    assert float(row["max_success_mean"]) == pytest.approx(0.8)
    assert float(row["max_success_std"]) == pytest.approx(0.2)
    assert float(row["last_success_mean"]) == pytest.approx(0.7)
    assert row["steps_to_level_mean_curve"] == "2000"  # mean curve 0, 0.3, 0.8, 0.7
    assert row["steps_to_level_per_seed"] == "2000 2000"
    readme = (board / "README.md").read_text()
    assert "| PandaPush-v0 | 0.02 | - | next_future | small | 3000 | 0 1 | 0.80 ± 0.20 |" in readme
    assert "![push_2cm](figures/push_2cm.png)" in readme

    c = fake_run(tmp_path / "c", 2, [0.0, 0.1, 0.2, 0.3])
    assert leaderboard.main(["--dir", str(board), "add", str(c.path), "--level", "0.5"]) == 0
    (row,) = read_results(board)  # same configuration: the entry is replaced
    assert row["seeds"] == "2" and row["steps_to_level_mean_curve"] == "never"


def test_add_rejects_unfinished_or_mixed_runs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    done = fake_run(tmp_path / "done", 0, [0.0, 1.0])
    board = ["--dir", str(tmp_path / "board"), "add"]
    unfinished = fake_run(tmp_path / "unfinished", 1, [0.0, 1.0], complete=False)
    other = fake_run(tmp_path / "other", 2, [0.0, 1.0], strategy="future")
    same_seed = fake_run(tmp_path / "same_seed", 0, [0.0, 1.0])
    for runs, message in (([unfinished], "is not finished"), ([done, other], "differs from"),
                          ([done, same_seed], "repeat seeds")):  # fmt: skip
        assert leaderboard.main([*board, *(str(run.path) for run in runs)]) == 2
        assert message in capsys.readouterr().err
    assert leaderboard.main(["--dir", str(tmp_path), "reproduce", "nope"]) == 2
    assert "no spec 'nope'" in capsys.readouterr().err


PLUGIN = '''
import numpy as np

from baselines.strategies import FutureHerReplayBuffer, register_strategy


@register_strategy("final_test")
class FinalHerReplayBuffer(FutureHerReplayBuffer):
    """HER's "final" strategy: relabel with the episode's last achieved goal."""

    def _goal_positions(self, current: np.ndarray, ep_length: np.ndarray) -> np.ndarray:
        return ep_length - 1
'''


def test_reproduce_trains_a_user_strategy_and_adds_it(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("panda_precision_bench")
    plugin = tmp_path / "final_plugin.py"
    plugin.write_text(PLUGIN)
    board = tmp_path / "board"
    (board / "specs").mkdir(parents=True)
    spec = {
        "env_id": "PandaReach-v0",
        "strategy": "final_test",
        "preset": "small",
        "distance_threshold": 0.05,
        "seeds": [0, 1],
        "timesteps": 1100,
        "eval_freq": 550,
        "eval_episodes": 2,
        "plugins": [str(plugin)],
    }
    (board / "specs" / "reach_final.json").write_text(json.dumps(spec))  # fmt: skip
    argv = ["--dir", str(board), "reproduce", "reach_final", "--runs-root", str(tmp_path / "runs"), "--jobs", "2",
            "--device", "cpu"]  # fmt: skip
    assert leaderboard.main(argv) == 0
    assert "training" in capsys.readouterr().out
    (row,) = read_results(board)
    assert (row["strategy"], row["seeds"], row["timesteps"], row["spec"]) == (
        "final_test",
        "0 1",
        "1100",
        "reach_final",
    )
    run = RunDir(tmp_path / "runs" / "reach_final" / "seed1")
    assert run.read_config_json()["strategy_class"] == "final_plugin.FinalHerReplayBuffer"
    assert "final_test" in (board / "README.md").read_text()

    assert leaderboard.main(argv) == 0  # finished runs are reused, not retrained
    assert "training" not in capsys.readouterr().out
    assert evaluate.main([str(run.path), "--thresholds", "0.05", "--episodes", "2"]) == 0  # loads the plugin
