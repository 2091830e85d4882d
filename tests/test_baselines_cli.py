"""The train / eval / plot commands (``baselines.commands``): outputs, and clear errors for bad input."""

from __future__ import annotations

import importlib
import json
import subprocess
import sys
from pathlib import Path

import pytest

from baselines.commands import evaluate, plot, train
from baselines.experiments.rundir import RunDir

# 100 steps, all before learning starts: fast, and enough for checkpoints, metrics and a policy to evaluate.
SHORT = ["--env", "PandaReach-v0", "--preset", "small", "--timesteps", "100", "--eval-freq", "50",
         "--eval-episodes", "2", "--no-progress"]  # fmt: skip


@pytest.fixture(scope="module")
def short_run(tmp_path_factory: pytest.TempPathFactory) -> RunDir:
    out = tmp_path_factory.mktemp("short") / "run"
    assert train.main([*SHORT, "--strategy", "future", "--out", str(out)]) == 0
    return RunDir(out)


def test_a_run_directory_names_its_configuration_everywhere(short_run: RunDir) -> None:
    config = short_run.read_config_json()
    assert (config["env_id"], config["strategy"], config["preset"]) == ("PandaReach-v0", "future", "small")
    assert config["distance_threshold"] == 0.05 and config["rotation_threshold"] is None  # the task's defaults
    assert config["preset_values"]["net_arch"] == [256, 256]
    assert config["strategy_class"] == "baselines.agent.strategies.FutureHerReplayBuffer"
    recorded = {"stable-baselines3", "sb3-contrib", "torch", "gymnasium", "mujoco", "mink", "daqp"}
    assert recorded <= config["versions"].keys()
    header, *lines = short_run.metrics_csv.read_text().splitlines()
    assert header.startswith("env_id,strategy,preset,distance_threshold,rotation_threshold,seed,timesteps")
    assert [line.split(",")[:3] for line in lines] == [["PandaReach-v0", "future", "small"]] * 3
    assert [row["timesteps"] for row in short_run.read_metrics()["evaluations"]] == [0, 50, 100]
    assert short_run.final_model.exists() and any(short_run.tensorboard.rglob("events.out.tfevents.*"))


def test_eval_writes_a_precision_curve(short_run: RunDir, capsys: pytest.CaptureFixture[str]) -> None:
    code = evaluate.main([str(short_run.path), "--thresholds", "0.2,0.05,0.01", "--episodes", "3"])
    assert code == 0
    out = capsys.readouterr().out
    assert "PandaReach-v0 future [small]" in out and "0.01" in out
    assert "seed 0, 100 steps" in out  # the policy kept at the run's last evaluation
    results = json.loads((short_run.path / "precision_curve.json").read_text())["results"]
    assert [row["distance_threshold"] for row in results] == [0.2, 0.05, 0.01]
    success = [row["success_rate"] for row in results]
    assert success == sorted(success, reverse=True)  # same episodes: a looser threshold never does worse
    assert (short_run.path / "precision_curve.csv").read_text().count("\n") == 4
    assert (short_run.path / "precision_curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    again = [str(short_run.path), "--thresholds", "0.05", "--episodes", "2"]
    assert evaluate.main(again) == 2  # an earlier evaluation is never replaced silently
    refused = capsys.readouterr().err
    assert "already holds precision_curve.csv, precision_curve.json, precision_curve.png" in refused
    assert json.loads((short_run.path / "precision_curve.json").read_text())["results"] == results
    assert evaluate.main([*again, "--overwrite"]) == 0
    assert len(json.loads((short_run.path / "precision_curve.json").read_text())["results"]) == 1


def test_plot_draws_learning_curves(short_run: RunDir, tmp_path: Path) -> None:
    assert plot.main([str(short_run.path), "--out", str(tmp_path / "curves.png")]) == 0
    assert (tmp_path / "curves.png").stat().st_size > 1000


def _error(argv: list[str], capsys: pytest.CaptureFixture[str], module=train) -> str:
    assert module.main(argv) == 2
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    return captured.err


def test_user_errors_are_one_clear_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = str(tmp_path / "x")
    assert "unknown environment 'Nope-v0'" in _error([*SHORT, "--env", "Nope-v0", "--out", out], capsys)
    err = _error([*SHORT, "--strategy", "nope", "--out", out], capsys)
    assert "unknown HER strategy 'nope'" in err and "next_future" in err
    assert "unknown preset 'huge'" in _error([*SHORT, "--preset", "huge", "--out", out], capsys)
    assert "no orientation goal" in _error([*SHORT, "--rotation-threshold", "0.1", "--out", out], capsys)
    assert "needs --env and --timesteps" in _error(["--out", out], capsys)
    assert "holds no run" in _error(["--out", out, "--resume"], capsys)
    assert "cannot import strategy plugin" in _error([*SHORT, "--plugin", "no_such_module", "--out", out], capsys)
    assert "no run configuration" in _error([out], capsys, module=evaluate)
    with pytest.raises(SystemExit) as exit_info:
        train.main([*SHORT, "--out", out, "--bogus"])
    assert exit_info.value.code == 2 and "unrecognized arguments: --bogus" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        train.main([*SHORT, "--out", out, "--timesteps", "-5"])
    assert "must be a positive integer" in capsys.readouterr().err


def test_existing_runs_are_protected(short_run: RunDir, capsys: pytest.CaptureFixture[str]) -> None:
    assert "is not empty" in _error([*SHORT, "--out", str(short_run.path)], capsys)
    err = _error(["--out", str(short_run.path), "--resume", "--strategy", "next_future"], capsys)
    assert "has strategy='future'" in err


@pytest.mark.slow
@pytest.mark.parametrize("damaged", ["model.zip", "replay_buffer.pkl"])
def test_a_truncated_checkpoint_is_reported(
    damaged: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    assert train.main([*SHORT, "--out", str(out)]) == 0
    file = RunDir(out).latest_checkpoint() / damaged
    file.write_bytes(file.read_bytes()[: file.stat().st_size // 2])
    err = _error(["--out", str(out), "--resume", "--timesteps", "150"], capsys)
    assert "is corrupt or unreadable" in err and damaged in err


def test_ppb_has_the_baselines_commands_with_their_flags() -> None:
    from panda_precision_bench.cli import build_parser

    args = build_parser().parse_args(["train", "--env", "PandaReach-v0", "--timesteps", "10", "--out", "x"])
    assert args.func is train.run and args.timesteps == 10
    assert build_parser().parse_args(["eval", "somewhere", "--thresholds", "0.1,0.01"]).thresholds == [0.1, 0.01]
    assert build_parser().parse_args(["plot", "a", "b", "--out", "c.png"]).run_dirs == ["a", "b"]
    assert build_parser().parse_args(["sweep", "--thresholds", "0.05", "--out", "x"]).thresholds == "0.05"


@pytest.mark.slow
def test_eval_defaults_to_the_precision_presets_thresholds() -> None:
    from panda_precision_bench.cli import build_parser

    args = build_parser().parse_args(["eval", "somewhere"])
    assert args.thresholds == [0.05, 0.02, 0.01, 0.005]  # standard, tight, precise, ultra
    help_text = subprocess.run(["ppb", "eval", "--help"], capture_output=True, text=True, check=True).stdout
    assert "0.05,0.02,0.01,0.005" in " ".join(help_text.split())


@pytest.mark.parametrize(
    "module, prog",
    [
        ("baselines.commands.train", "python -m baselines.commands.train"),
        ("baselines.commands.evaluate", "python -m baselines.commands.evaluate"),
        ("baselines.commands.plot", "python -m baselines.commands.plot"),
        ("baselines.commands.sweep", "python -m baselines.sweep"),
        ("baselines.leaderboard", "python -m baselines.leaderboard"),
    ],
)
@pytest.mark.slow
def test_every_command_module_runs_with_python_m(module: str, prog: str) -> None:
    result = subprocess.run([sys.executable, "-m", module, "--help"], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith(f"usage: {prog} ")


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--distance-threshold", "0"], "must be positive and finite, got 0.0"),
        (["--distance-threshold", "nan"], "must be positive and finite, got nan"),
        (["--rotation-threshold", "inf"], "must be positive and finite, got inf"),
        (["--distance-threshold", "1cm"], "must be a positive number, got '1cm'"),
    ],
)
def test_train_rejects_bad_thresholds_as_flag_errors(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exit_info:
        train.main([*SHORT, "--out", "unused", *argv])
    assert exit_info.value.code == 2
    assert f"argument {argv[0]}: {message}" in capsys.readouterr().err


@pytest.mark.slow
def test_resuming_a_run_killed_before_its_first_checkpoint_starts_it_again(
    short_run: RunDir, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "early"
    out.mkdir()
    (out / "config.json").write_text(short_run.config_file.read_text())
    assert train.main(["--out", str(out), "--resume", "--no-progress"]) == 0
    assert (
        "has no checkpoint yet (stopped before its first one): starting the run again" in capsys.readouterr().err
    )
    assert [row["timesteps"] for row in RunDir(out).read_metrics()["evaluations"]] == [0, 50, 100]


@pytest.mark.parametrize(
    "command",
    [
        "ppb demo PandaNope-v0",
        "ppb train --out {tmp}/run",
        "ppb eval {tmp}/run",
        "ppb sweep --out {tmp}/sweep",
        "ppb plot {tmp}/run --out {tmp}/curves.png",
        "baselines.commands.plot {tmp}/run --out {tmp}/curves.png",
        "baselines.leaderboard --dir {tmp}/board add {tmp}/run",
    ],
)
def test_every_command_reports_bad_input_as_error_and_exit_code_2(
    command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from panda_precision_bench.cli import main as ppb_main

    program, *argv = command.format(tmp=tmp_path).split()
    main = ppb_main if program == "ppb" else importlib.import_module(program).main
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "Traceback" not in err
