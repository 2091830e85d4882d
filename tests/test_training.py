"""Training runs end to end: the learning test, and resuming a killed run without losing anything."""

from __future__ import annotations

import json
import os
import pickle
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import panda_precision_bench  # noqa: F401  (registers the environments)
from baselines.agent.learner import load_policy
from baselines.commands import train
from baselines.experiments.rundir import RunDir
from baselines.experiments.training import checkpoint_step
from panda_precision_bench.fingerprint import BRIDGE_FILE


@pytest.mark.slow
def test_next_future_tqc_learns_reach_at_1cm(tmp_path: Path) -> None:
    """The ``small`` preset learns PandaReach-v0 at a 1 cm threshold within 6000 env steps.

    The run is trained to 4000 steps, then extended with ``--resume --timesteps`` 1000 steps at a time until
    an evaluation reaches 0.9 (seeds 0-2 got there at 4000-5000 steps), which keeps the test near 2 minutes
    on 2 CPU cores and exercises extending a finished run.
    """
    out = tmp_path / "reach"
    flags = ["--env", "PandaReach-v0", "--strategy", "next_future", "--distance-threshold", "0.01",
             "--preset", "small", "--seed", "0", "--eval-freq", "500", "--eval-episodes", "20"]  # fmt: skip
    for budget in (4000, 5000, 6000):
        start = [] if budget == 4000 else ["--resume"]
        assert train.main([*flags, *start, "--timesteps", str(budget), "--out", str(out), "--no-progress"]) == 0
        rows = RunDir(out).read_metrics()["evaluations"]
        assert [row["timesteps"] for row in rows] == list(range(0, budget + 1, 500))
        if max(row["success_rate"] for row in rows) >= 0.9:
            break
    assert max(row["success_rate"] for row in rows) >= 0.9, rows


TRAIN = [sys.executable, "-m", "baselines.commands.train"]


def _train_command(out: Path, *extra: str) -> list[str]:
    return [*TRAIN, "--out", str(out), "--no-progress", "--device", "cpu", *extra]


def test_a_checkpoints_reset_records_replay_the_episode_an_uninterrupted_run_plays() -> None:
    from baselines.agent.envs import make_goal_vec_env, replay_resets, reset_records

    actions = np.random.default_rng(0).uniform(-1, 1, size=(60, 1, 3))
    live = make_goal_vec_env("PandaReach-v0", 1, 0.05, None)
    live.seed(7)
    live.reset()
    assert reset_records(live) == [{"seed": 7}]
    for action in actions[:50]:  # the 50th step ends the episode, and the env resets itself
        observation, *_ = live.step(action)
    records = reset_records(live)
    assert records is not None and "generator" in records[0]
    then = [live.step(action)[0] for action in actions[50:]]
    assert reset_records(live) is None  # mid-episode: nothing a resume could replay

    resumed = make_goal_vec_env("PandaReach-v0", 1, 0.05, None)
    resumed.seed(123)  # a seed asked for is overridden by the replay
    replay_resets(resumed, records)
    again = resumed.reset()
    assert all(np.array_equal(again[key], observation[key]) for key in observation)
    assert reset_records(resumed) == records  # a resumed run's next checkpoint can be replayed in turn
    for action, expected in zip(actions[50:], then, strict=True):
        stepped = resumed.step(action)[0]
        assert all(np.array_equal(stepped[key], expected[key]) for key in expected)
    live.close()
    resumed.close()


@pytest.mark.slow
def test_resume_continues_a_killed_run_without_losing_anything(tmp_path: Path) -> None:
    out = tmp_path / "run"
    run = RunDir(out)
    flags = ["--env", "PandaReach-v0", "--strategy", "future", "--preset", "small", "--seed", "3",
             "--timesteps", "1600", "--eval-freq", "200", "--eval-episodes", "2"]  # fmt: skip
    process = subprocess.Popen(_train_command(out, *flags), stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:  # kill it once it has checkpointed during training (learning starts at step 1000)
        deadline = time.monotonic() + 300
        while run.latest_checkpoint() is None or run.latest_checkpoint().name < "step_0000001200":
            assert process.poll() is None, process.stdout.read().decode()
            assert time.monotonic() < deadline
            time.sleep(0.05)
    finally:
        os.kill(process.pid, signal.SIGKILL)
        process.wait()
    killed_at = json.loads((run.latest_checkpoint() / "state.json").read_text())["num_timesteps"]
    rows_before = run.read_metrics()["evaluations"]
    assert 1200 <= killed_at < 1600 and not run.read_metrics()["complete"]
    assert not run.final_model.exists()

    result = subprocess.run(_train_command(out, "--resume"), capture_output=True, text=True)
    assert result.returncode == 0, result.stderr

    metrics = run.read_metrics()
    assert metrics["complete"]
    rows = metrics["evaluations"]
    assert [row["timesteps"] for row in rows] == list(range(0, 1601, 200))
    assert rows[: len(rows_before)] == [row for row in rows_before if row["timesteps"] <= killed_at]
    assert run.metrics_csv.read_text().count("\n") == len(rows) + 1
    (resumed,) = run.read_config_json()["resumes"]
    assert resumed["at_timesteps"] == killed_at
    # What the run continued on is recorded too: a resume may come from another commit, machine or thread count.
    config_json = run.read_config_json()
    assert resumed["commit"] == config_json["commit"] and resumed["versions"] == config_json["versions"]
    assert resumed["hardware"]["cores"] == config_json["hardware"]["cores"] and resumed["device"] == "jax:cpu"

    assert load_policy(run.final_model, "cpu", "sbx").num_timesteps == 1600
    with open(run.latest_checkpoint() / "replay_buffer.pkl", "rb") as file:
        buffer = pickle.load(file)
    assert buffer.pos == 1600 and (buffer.ep_length[:1600] == 50).all()  # every transition, in whole episodes

    again = subprocess.run(_train_command(out, "--resume"), capture_output=True, text=True)
    assert again.returncode == 0 and run.read_metrics()["evaluations"] == rows  # a finished run stays as it is

    # Killed at the start of an episode, the resumed run is the uninterrupted run to the bit: the same episodes
    # (the resets replayed), the same random draws, the same policy at every evaluation.
    whole = RunDir(tmp_path / "uninterrupted")
    result = subprocess.run(_train_command(whole.path, *flags), capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert killed_at % 50 == 0  # every eval_freq (200) is an episode boundary (Reach: 50 steps)
    assert [r["policy_sha256"] for r in rows] == [r["policy_sha256"] for r in whole.read_metrics()["evaluations"]]
    assert [r["outcomes"] for r in rows] == [r["outcomes"] for r in whole.read_metrics()["evaluations"]]

    # The run records the dynamics it trained on, and refuses to be extended on other dynamics.
    config = run.read_config_json()
    assert config["dynamics_fingerprint"] == gym.make("PandaReach-v0").unwrapped.dynamics_fingerprint
    assert config["max_episode_steps"] == 50
    run.config_file.write_text(json.dumps({**config, "dynamics_fingerprint": "0123456789abcdef"}))
    other = subprocess.run(_train_command(out, "--resume", "--timesteps", "1800"), capture_output=True, text=True)
    assert other.returncode != 0 and "dynamics 0123456789abcdef" in other.stderr
    # The same dynamics recorded under recipe 1 of the fingerprint (on an AMD EPYC, say) resume.
    recipe_1 = next(iter(json.loads(BRIDGE_FILE.read_text())["envs"]["PandaReach-v0"]["earlier"]))
    run.config_file.write_text(json.dumps({**config, "dynamics_fingerprint": recipe_1}))
    same = subprocess.run(_train_command(out, "--resume", "--timesteps", "1800"), capture_output=True, text=True)
    assert same.returncode == 0, same.stderr
    assert run.read_metrics()["evaluations"][-1]["timesteps"] == 1800


def _default_sigint() -> None:
    """In the child: SIGINT raises KeyboardInterrupt even where the tests run with it ignored (background jobs)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.slow
def test_ctrl_c_says_what_was_kept_and_lost_and_how_to_resume(tmp_path: Path) -> None:
    out = tmp_path / "run"
    run = RunDir(out)
    flags = ["--env", "PandaReach-v0", "--preset", "small", "--timesteps", "100000", "--eval-freq", "50",
             "--eval-episodes", "2"]  # fmt: skip
    command = [*TRAIN, "--out", str(out), "--device", "cpu", *flags]  # with a bar
    with open(tmp_path / "stderr.txt", "w+", encoding="utf-8") as stderr:
        process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=stderr, preexec_fn=_default_sigint)
        try:  # Ctrl-C once a checkpoint after step 0 exists
            deadline = time.monotonic() + 300
            while (checkpoint_step(run) or 0) < 50:
                assert process.poll() is None and time.monotonic() < deadline
                time.sleep(0.05)
            process.send_signal(signal.SIGINT)
            assert process.wait(timeout=120) == 130
        finally:
            if process.poll() is None:
                process.kill()
                process.wait()
        stderr.seek(0)
        err = stderr.read()
    assert "Traceback" not in err
    kept = checkpoint_step(run)
    assert kept is not None and kept >= 50 and kept % 50 == 0  # a checkpoint after step 0, at an evaluation
    interrupted, *report = err.replace("\r", "\n").splitlines()[-4:]  # the bar redraws its line with \r
    assert interrupted.startswith("interrupted at step "), err[-2000:]  # on a line of its own, not the bar's
    step = int(interrupted.removeprefix("interrupted at step "))
    assert kept <= step < 100000  # stopped mid-run, at or after its last checkpoint
    assert report == [
        f"kept: the checkpoint at step {kept} in {run.checkpoints}",
        f"lost: the {step - kept} step(s) since that checkpoint" if step > kept else "lost: nothing",
        f"to continue: ppb train --out {out} --resume",
    ]

    resumed = subprocess.run(
        _train_command(out, "--resume", "--timesteps", str(kept + 50)), capture_output=True, text=True
    )
    assert resumed.returncode == 0 and f"resuming from step {kept} of {kept + 50}" in resumed.stderr
    again = subprocess.run(
        _train_command(out, "--resume", "--timesteps", str(kept + 50)), capture_output=True, text=True
    )
    assert again.returncode == 0 and f"already complete at step {kept + 50}" in again.stderr
