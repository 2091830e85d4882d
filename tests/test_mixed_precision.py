"""Mixed precision (``--matmul-dtype bfloat16``): bfloat16 matrix products in the gradient steps, float32
everywhere else, recorded by the run, kept on resume, refused where it is not implemented."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch as th
from stable_baselines3.common.logger import configure

from baselines import leaderboard, training
from baselines.commands import train
from baselines.errors import UserError
from baselines.mixed_precision import use_matmul_dtype
from baselines.rundir import RunDir

FLAGS = ["--env", "PandaReach-v0", "--strategy", "next_future", "--preset", "small", "--eval-freq", "550",
         "--eval-episodes", "2", "--no-progress", "--device", "cpu", "--matmul-dtype", "bfloat16"]  # fmt: skip


def test_bfloat16_gradient_steps_keep_float32_weights_and_losses(tmp_path: Path, capsys) -> None:
    out = tmp_path / "run"
    assert train.main([*FLAGS, "--timesteps", "1100", "--out", str(out)]) == 0
    run = RunDir(out)
    assert run.read_config_json()["matmul_dtype"] == "bfloat16"

    env = training._train_env(run.read_config())
    model, _ = training.load_checkpoint(run, env, "cpu")  # resuming applies it again
    assert type(model).__name__ == "TQCBFloat16Matmuls"
    seen: dict[str, object] = {}
    critic = model.policy.critic

    def record(module, inputs, output) -> None:  # runs after the float32 cast of the last layer
        seen["autocast"] = th.is_autocast_enabled("cpu")
        seen["dtype"] = output.dtype

    critic.register_forward_hook(record)
    before = [parameter.detach().clone() for parameter in critic.parameters()]
    model.set_logger(configure(None, []))
    model.train(gradient_steps=1, batch_size=64)
    env.close()
    assert seen == {"autocast": True, "dtype": th.float32}
    assert all(parameter.dtype == th.float32 for parameter in critic.parameters())
    assert any(not th.equal(a, b) for a, b in zip(before, critic.parameters(), strict=True))

    assert train.main(["--out", str(out), "--resume", "--matmul-dtype", "float32", "--no-progress"]) == 2
    assert "has matmul_dtype='bfloat16', not 'float32'" in capsys.readouterr().err
    board = tmp_path / "board"
    assert leaderboard.main(["--dir", str(board), "add", str(out), "--allow-dirty"]) == 2
    assert "matmul_dtype 'bfloat16': the leaderboard takes float32 runs only" in capsys.readouterr().err


def test_mixed_precision_is_refused_where_it_is_not_implemented() -> None:
    with pytest.raises(UserError, match="sb3 backend only, not sbx"):
        use_matmul_dtype(object(), "bfloat16", "sbx")
    with pytest.raises(UserError, match="unknown matmul dtype 'float16'"):
        use_matmul_dtype(object(), "float16", "sb3")
