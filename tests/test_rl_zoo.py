"""The RL Baselines3 Zoo hyperparameter file ``baselines/agent/hyperparams/tqc.py``."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

import pytest

import baselines
from baselines.agent.strategies import FutureHerReplayBuffer, NextFutureHerReplayBuffer

CONF = Path(baselines.__file__).parent / "agent" / "hyperparams" / "tqc.py"


def load_conf(monkeypatch: pytest.MonkeyPatch, **environ: str) -> dict:
    """The ``hyperparams`` dict, loaded the way rl-zoo3 loads a ``.py`` conf (``exec`` of the file)."""
    for key, value in environ.items():
        monkeypatch.setenv(key, value)
    namespace: dict = {}
    exec(CONF.read_text(), namespace)
    return namespace["hyperparams"]


def test_conf_has_every_task_and_either_strategy(monkeypatch: pytest.MonkeyPatch) -> None:
    from panda_precision_bench.registry import TASKS

    paper = load_conf(monkeypatch)
    assert set(paper) == set(TASKS)
    push = paper["PandaPush-v0"]
    assert push["replay_buffer_class"] is NextFutureHerReplayBuffer
    assert push["replay_buffer_kwargs"] == {"n_sampled_goal": 4}
    assert push["policy_kwargs"]["net_arch"] == [512, 512, 512] and push["batch_size"] == 2048
    assert push["gamma"] == 0.99 and push["monitor_kwargs"] == {"info_keywords": ("is_success",)}
    future = load_conf(monkeypatch, PPB_STRATEGY="future", PPB_PRESET="small")["PandaPush-v0"]
    assert future["replay_buffer_class"] is FutureHerReplayBuffer and future["batch_size"] == 256
    with pytest.raises(ValueError, match="unknown HER strategy"):
        load_conf(monkeypatch, PPB_STRATEGY="nope")


def test_loading_the_conf_says_it_defaults_to_the_paper_budget(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    for key in ("PPB_PRESET", "PPB_STRATEGY", "PPB_PLUGINS"):
        monkeypatch.delenv(key, raising=False)
    paper = load_conf(monkeypatch)["PandaReach-v0"]
    assert paper["n_timesteps"] == 1_000_000 and paper["buffer_size"] == 1_000_000
    assert paper["policy_kwargs"]["net_arch"] == [512, 512, 512]
    (notice,) = capsys.readouterr().err.splitlines()
    assert "preset paper (PPB_PRESET, the default), strategy next_future (PPB_STRATEGY)" in notice
    assert "1,000,000 steps per run (rl-zoo3 -n N)" in notice and "PPB_PRESET=small with -n 10000" in notice

    load_conf(monkeypatch, PPB_PRESET="small", PPB_STRATEGY="future")
    (notice,) = capsys.readouterr().err.splitlines()
    assert "preset small (PPB_PRESET), strategy future (PPB_STRATEGY)" in notice and "days" not in notice


@pytest.mark.slow
def test_rl_zoo_trains_with_the_conf_and_logs_success(tmp_path: Path) -> None:
    command = [
        sys.executable, "-m", "rl_zoo3.train", "--algo", "tqc", "--env", "PandaReach-v0",
        "--gym-packages", "panda_precision_bench", "-conf", str(CONF), "-n", "300", "--seed", "0",
        "--log-folder", str(tmp_path), "--eval-freq", "-1", "--hyperparams", "learning_starts:200",
        "--env-kwargs", "distance_threshold:0.02",
    ]  # fmt: skip
    environ = {**os.environ, "PPB_STRATEGY": "future", "PPB_PRESET": "small", "OMP_NUM_THREADS": "1"}
    result = subprocess.run(command, capture_output=True, text=True, env=environ, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    assert result.stderr.count("tqc.py: preset small (PPB_PRESET), strategy future") == 1  # said once
    assert "300 steps per run (-n)" in result.stderr  # the budget rl-zoo3 trains, not the file's default
    run = tmp_path / "tqc" / "PandaReach-v0_1"
    assert (run / "PandaReach-v0.zip").exists()
    with open(run / "0.monitor.csv", encoding="utf-8") as file:
        next(file)  # JSON header line
        episodes = list(csv.DictReader(file))
    assert len(episodes) == 6 and all(row["is_success"] in ("True", "False") for row in episodes)
    config = (run / "PandaReach-v0" / "config.yml").read_text()
    assert "baselines.agent.strategies.FutureHerReplayBuffer" in config
    assert "distance_threshold: 0.02" in (run / "PandaReach-v0" / "args.yml").read_text()


@pytest.mark.slow
def test_rl_zoo_takes_the_paper_preset_by_default(tmp_path: Path) -> None:
    """The default (paper) entries are accepted by rl-zoo3 (100 steps, before learning starts: no updates)."""
    command = [
        sys.executable, "-m", "rl_zoo3.train", "--algo", "tqc", "--env", "PandaReach-v0",
        "--gym-packages", "panda_precision_bench", "-conf", str(CONF), "-n", "100", "--seed", "0",
        "--log-folder", str(tmp_path), "--eval-freq", "-1",
    ]  # fmt: skip
    environ = {key: value for key, value in os.environ.items() if not key.startswith("PPB_")}
    result = subprocess.run(command, capture_output=True, text=True, env={**environ, "OMP_NUM_THREADS": "1"})
    assert result.returncode == 0, result.stderr[-3000:]
    assert result.stderr.count("tqc.py: preset paper (PPB_PRESET, the default), strategy next_future") == 1
    config = (tmp_path / "tqc" / "PandaReach-v0_1" / "PandaReach-v0" / "config.yml").read_text()
    assert "baselines.agent.strategies.NextFutureHerReplayBuffer" in config and "- 2048" in config
