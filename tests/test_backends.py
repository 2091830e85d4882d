"""Training backends: the sbx backend (Stable Baselines Jax) end to end, and the presets' mapping to backends."""

from __future__ import annotations

import argparse
import csv
import json
import pickle
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from baselines.agent import learner
from baselines.agent.presets import SMALL
from baselines.agent.run_settings import recorded_settings
from baselines.agent.strategies import get_strategy
from baselines.commands import evaluate, leaderboard, sweep, train
from baselines.experiments import executors, training
from baselines.experiments.rundir import RunDir
from tests.conftest import needs_sbx

#: A tiny sbx run: 300 training steps past learning_starts (1000), 2 evaluation episodes.
FLAGS = ["--backend", "sbx", "--env", "PandaReach-v0", "--strategy", "next_future", "--preset", "small",
         "--eval-freq", "650", "--eval-episodes", "2", "--no-progress", "--device", "cpu"]  # fmt: skip


def test_presets_map_to_each_backend_and_refuse_what_sbx_cannot_express() -> None:
    strategy = get_strategy("next_future")
    sb3, sbx = SMALL.tqc_kwargs(strategy, "sb3"), SMALL.tqc_kwargs(strategy, "sbx")
    assert sb3 == sbx and sb3["policy_kwargs"] == {"net_arch": [256, 256], "n_critics": 2, "n_quantiles": 25}
    assert replace(SMALL, n_critics=5).tqc_kwargs(strategy, "sb3")["policy_kwargs"]["n_critics"] == 5
    with pytest.raises(ValueError, match=r"'small' cannot be expressed by the sbx backend: n_critics=5"):
        replace(SMALL, n_critics=5).tqc_kwargs(strategy, "sbx")
    with pytest.raises(ValueError, match=r"ent_coef='fixed'"):
        replace(SMALL, ent_coef="fixed").tqc_kwargs(strategy, "sbx")
    assert replace(SMALL, ent_coef="auto_0.1").tqc_kwargs(strategy, "sbx")["ent_coef"] == "auto_0.1"
    with pytest.raises(ValueError, match="unknown backend 'tf'"):
        SMALL.tqc_kwargs(strategy, "tf")


def test_a_run_without_a_recorded_backend_is_an_sb3_run(tmp_path: Path) -> None:
    run = RunDir(tmp_path)
    run.config_file.write_text(json.dumps({"env_id": "PandaReach-v0"}))
    assert recorded_settings(run.read_config_json()) == {
        "backend": "sb3",
        "matmul_dtype": "float32",
        "network_init": "torch",
    }


def test_sweep_passes_the_backend_to_train(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    commands = []
    monkeypatch.setattr(executors.subprocess, "Popen", lambda command, **kwargs: commands.append(command))
    parser = argparse.ArgumentParser()
    sweep.add_arguments(parser)
    grid = ["--out", "x", "--envs", "PandaReach-v0", "--strategies", "future", "--seeds", "0"]
    grid += ["--timesteps", "1000"]
    for given in (["--backend", "sbx", "--matmul-dtype", "bfloat16"], []):
        (spec,) = sweep.load_grid(sweep.grid_values(parser.parse_args([*grid, *given]))).runs
        executors.start_training(sweep.Run(tmp_path / "run", spec, "resume"), "cpu", 1)

    def value(command: list[str], flag: str) -> str:
        return command[command.index(flag) + 1]

    assert (value(commands[0], "--backend"), value(commands[0], "--matmul-dtype")) == ("sbx", "bfloat16")
    assert value(commands[1], "--matmul-dtype") == "float32"  # a grid's unnamed setting: the default


def test_rl_zoo_conf_refuses_the_sbx_backend(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PPB_BACKEND", "sbx")
    conf = Path(learner.__file__).parent / "hyperparams" / "tqc.py"
    with pytest.raises(ValueError, match="rl-zoo3 cannot drive that backend"):
        exec(conf.read_text(), {})


@pytest.fixture(scope="module")
def sbx_run(tmp_path_factory: pytest.TempPathFactory) -> RunDir:
    """A finished sbx run of 1300 steps, extended with ``--resume --timesteps 1500``."""
    out = tmp_path_factory.mktemp("sbx") / "run"
    assert train.main([*FLAGS, "--timesteps", "1300", "--out", str(out)]) == 0
    run = RunDir(out)
    assert [row["timesteps"] for row in run.read_metrics()["evaluations"]] == [0, 650, 1300]
    assert train.main(["--out", str(out), "--resume", "--timesteps", "1500", "--no-progress"]) == 0
    return run


@pytest.mark.slow
@needs_sbx
def test_sbx_run_records_its_backend_checkpoints_resumes_and_evaluates(sbx_run: RunDir, capsys) -> None:
    run = sbx_run
    config = run.read_config_json()
    assert config["backend"] == "sbx" and config["device"] == "jax:cpu" and config["network_init"] == "torch"
    assert config["versions"]["sbx-rl"] != "not installed" and config["versions"]["jax"] != "not installed"
    assert config["hardware"]["threads"]["PJRT_NPROC"] == "1"
    assert config["resumes"][0]["at_timesteps"] == 1300
    metrics = run.read_metrics()
    assert metrics["complete"] and [row["timesteps"] for row in metrics["evaluations"]] == [0, 650, 1300, 1500]
    assert list(run.tensorboard.rglob("events.out.tfevents.*"))

    from sbx import TQC

    assert isinstance(learner.load_policy(run.final_model, "cpu", "sbx"), TQC)
    checkpoint = run.latest_checkpoint()
    assert checkpoint.name == "step_0000001500"
    with open(checkpoint / "rng.pkl", "rb") as file:
        rng = pickle.load(file)
    env = training._train_env(run.read_config())
    model, state, loaded = training.load_checkpoint(run, env, "cpu")
    env.close()
    assert isinstance(model, TQC) and state["num_timesteps"] == 1500 and model.replay_buffer.pos == 1500
    learner.set_rng_state(loaded, model)  # as a resumed run does where training starts: the jax keys come back
    assert np.array_equal(np.asarray(model.key), rng["jax_key"])
    assert all(np.array_equal(np.asarray(a), b) for a, b in zip((model.policy.key, model.policy.noise_key),
                                                                 rng["jax_policy_keys"], strict=True))  # fmt: skip
    assert rng["env_resets"] == [{"generator": rng["env_resets"][0]["generator"]}]  # 1500: an episode's start

    assert train.main(["--out", str(run.path), "--resume", "--backend", "sb3", "--no-progress"]) == 2
    assert "has backend='sbx', not 'sb3'" in capsys.readouterr().err
    assert train.main(["--out", str(run.path), "--resume", "--network-init", "flax", "--no-progress"]) == 2
    assert "has network_init='torch', not 'flax'" in capsys.readouterr().err

    assert evaluate.main([str(run.path), "--episodes", "2", "--thresholds", "0.05,0.01", "--device", "cpu"]) == 0
    curve = json.loads((run.path / "precision_curve.json").read_text())
    assert [row["episodes"] for row in curve["results"]] == [2, 2]


@pytest.mark.slow
@needs_sbx
def test_sbx_evidence_is_accepted_by_the_leaderboard(sbx_run: RunDir, tmp_path: Path) -> None:
    board = tmp_path / "board"
    assert leaderboard.main(["--dir", str(board), "add", str(sbx_run.path), "--allow-dirty"]) == 0
    with open(board / "results.csv", newline="") as file:
        (row,) = list(csv.DictReader(file))
    assert row["backend"] == "sbx" and row["network_init"] == "torch" and row["seeds"] == "0"
    assert leaderboard.main(["--dir", str(board), "verify"]) == 0  # re-evaluates the sbx final model


@needs_sbx
@pytest.mark.slow
def test_next_future_sbx_learns_reach_at_5cm(tmp_path: Path) -> None:
    """The ``small`` preset on the sbx backend learns PandaReach-v0 at a 5 cm threshold: trained to 3500 steps
    (measured with PyTorch's initialisation, the default: seed 0 at 0.55 at step 2500 and 1.00 at 3000, 54 s
    of training while two trainings shared the 2 CPU cores), extended once
    to 4500 with ``--resume --timesteps`` if no evaluation reached 0.9 by then."""
    out = tmp_path / "reach"
    flags = ["--backend", "sbx", "--env", "PandaReach-v0", "--strategy", "next_future", "--distance-threshold",
             "0.05", "--preset", "small", "--seed", "0", "--eval-freq", "500", "--eval-episodes", "20",
             "--no-progress"]  # fmt: skip
    for budget in (3500, 4500):
        start = [] if budget == 3500 else ["--resume"]
        assert train.main([*flags, *start, "--timesteps", str(budget), "--out", str(out)]) == 0
        rows = RunDir(out).read_metrics()["evaluations"]
        if max(row["success_rate"] for row in rows) >= 0.9:
            break
    assert max(row["success_rate"] for row in rows) >= 0.9, rows
