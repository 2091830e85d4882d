"""``ppb sweep``: grid parsing and validation, the dry run, and tiny sweeps that finish, skip, fail, get killed
and resume, locally and (if Ray is installed) with Ray Tune."""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import pytest

from baselines.commands import sweep, train
from baselines.errors import UserError
from baselines.experiments import executors
from baselines.experiments.grid import load_grid
from baselines.experiments.leaderboard import load_spec
from baselines.experiments.provenance import dynamics
from baselines.experiments.run_spec import FIELDS, RunSpec, run_flags
from baselines.experiments.rundir import RunDir

ROOT = Path(__file__).resolve().parents[1]
#: A grid of two tiny runs: 200 steps (all before learning_starts, so no gradient steps), evaluated every 100.
TINY = ["--envs", "PandaReach-v0", "--strategies", "future", "--seeds", "0-1", "--thresholds", "0.05"]
TINY += ["--preset", "small", "--timesteps", "200", "--eval-freq", "100", "--eval-episodes", "2"]
#: Runs long enough (about 3 s between the first checkpoint and the end) to be killed mid-way.
LONGER = ["--timesteps", "1000", "--eval-freq", "200"]

BROKEN_PLUGIN = """
from baselines.agent.strategies import FutureHerReplayBuffer, register_strategy


@register_strategy("broken")
class BrokenHerReplayBuffer(FutureHerReplayBuffer):
    def __init__(self, *args, **kwargs):
        raise RuntimeError("this strategy is broken on purpose")
"""


def run_path(out: Path, seed: int, strategy: str = "future") -> Path:
    return out / "PandaReach-v0" / strategy / "d0.05" / f"seed{seed}"


def sweep_command(out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "baselines.commands.sweep", *TINY, "--out", str(out), *extra]


def trainings(out: Path) -> list[tuple[int, int]]:
    """``(pid, parent pid)`` of the running ``baselines.commands.train`` processes writing below ``out``."""
    found = []
    for proc in Path("/proc").iterdir():
        try:
            command = (proc / "cmdline").read_bytes().split(b"\0")
            parent = int((proc / "stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        if b"baselines.commands.train" in command and any(part.startswith(str(out).encode()) for part in command):
            found.append((int(proc.name), parent))
    return found


def wait_for(condition, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.1)


def mid_run_checkpoint(path: Path) -> bool:
    """A checkpoint after step 0 exists and the run is not complete yet."""
    run = RunDir(path)
    latest = run.latest_checkpoint()
    return latest is not None and latest.name != "step_0000000000" and not run.final_model.exists()


def assert_complete(path: Path, timesteps: int = 200) -> None:
    metrics = RunDir(path).read_metrics()
    assert metrics["complete"] and metrics["evaluations"][-1]["timesteps"] == timesteps


def test_parse_seeds():
    assert sweep.parse_seeds("0-3") == (0, 1, 2, 3)
    assert sweep.parse_seeds("0,3,5") == (0, 3, 5)
    assert sweep.parse_seeds("0-1,7") == (0, 1, 7)
    assert sweep.parse_seeds([2, 4]) == (2, 4)
    assert sweep.parse_seeds(3) == (3,)
    for bad in ("", "a", "3-1", "0,0", "-1", "0-", [1.5], [True], True, -1):
        with pytest.raises(UserError, match="bad seed list"):
            sweep.parse_seeds(bad)


@pytest.mark.parametrize(
    "flags, message",
    [
        (["--envs", "PandaNope-v0"], "unknown environment 'PandaNope-v0'"),
        (["--strategies", "future,nope"], "unknown HER strategy 'nope'"),
        (["--preset", "huge"], "unknown preset 'huge'"),
        (["--seeds", "5-2"], "range '5-2' is empty"),
        (["--thresholds", "0.05,-1"], "distance_threshold must be positive and finite, got -1.0"),
        (["--thresholds", "0.05,x"], "bad thresholds '0.05,x'"),
        (["--plugin", "missing_plugin.py"], "strategy plugin file not found"),
        (["--grid", "no_such_grid.json"], "no grid file no_such_grid.json"),
    ],
)
def test_bad_grids_are_one_line_errors(tmp_path, capsys, flags, message):
    assert sweep.main([*TINY, "--out", str(tmp_path), "--dry-run", *flags]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err and err.count("\n") == 1


def test_grid_file_keys_are_checked(tmp_path, capsys):
    grid = tmp_path / "grid.json"
    grid.write_text(json.dumps({"envs": ["PandaReach-v0"], "seed": [0]}))
    assert sweep.main(["--grid", str(grid), "--out", str(tmp_path), "--dry-run"]) == 2
    assert "unknown keys ['seed']" in capsys.readouterr().err
    grid.write_text(json.dumps({"envs": ["PandaReach-v0"], "strategies": "future"}))
    assert sweep.main(["--grid", str(grid), "--out", str(tmp_path), "--dry-run"]) == 2
    assert "needs seeds, timesteps (flags --seeds, --timesteps)" in capsys.readouterr().err
    with pytest.raises(UserError, match=r"unknown keys \['env_id'\] \(env_id is now envs"):  # an old spec's key
        load_grid({"env_id": "PandaReach-v0", "strategies": "future", "seeds": 0, "timesteps": 100})


GRID = {"envs": "PandaReach-v0", "strategies": "future", "seeds": "0-1", "preset": "small", "eval_freq": 100}


def test_per_threshold_budgets_expand_to_each_runs_own_and_must_cover_every_threshold():
    grid = load_grid({**GRID, "thresholds": [0.02, 0.002], "timesteps": {"0.02": 200, "0.002": 600, "0.5": 9}})
    assert [(run.seed, run.distance_threshold, run.timesteps) for run in grid.runs] == [
        (0, 0.02, 200), (0, 0.002, 600), (1, 0.02, 200), (1, 0.002, 600)
    ]  # fmt: skip
    with pytest.raises(UserError, match="timesteps: no budget for threshold 0.002"):
        load_grid({**GRID, "thresholds": "0.02,0.002", "timesteps": {"0.02": 200}})
    with pytest.raises(UserError, match="timesteps: no budget for threshold 0.05"):  # the task's own threshold
        load_grid({**GRID, "timesteps": {"0.02": 200}})
    with pytest.raises(UserError, match="timesteps must be a positive integer, got 0"):
        load_grid({**GRID, "thresholds": 0.02, "timesteps": {"0.02": 0}})


def test_a_spec_a_grid_row_and_train_flags_give_the_same_run_spec(tmp_path):
    """The three ways a run is asked for make one RunSpec: a leaderboard spec's seed, the grid row of the same
    values, and the ``ppb train`` flags a sweep gives that row."""
    values = {**GRID, "thresholds": 0.02, "timesteps": 400, "eval_freq": 120, "rotation_threshold": None}
    (tmp_path / "specs").mkdir()
    (tmp_path / "specs" / "reach.json").write_text(json.dumps({**values, "matmul_dtype": "bfloat16"}))
    _, spec = load_spec(tmp_path, "reach")
    row = load_grid({**values, "matmul_dtype": "bfloat16"}).runs[1]
    parser = argparse.ArgumentParser()
    train.add_arguments(parser)
    args = parser.parse_args(run_flags(row) + ["--out", "unused"])
    from_flags = RunSpec.build(**{name: getattr(args, name) for name in FIELDS})
    assert spec.runs[1] == row == from_flags
    assert row.eval_freq == 150 and row.seed == 1 and row.matmul_dtype == "bfloat16"  # whole episodes of 50
    assert RunSpec.from_json({**row.to_json(), **row.settings}) == row  # what config.json records reads back


def test_thresholds_default_to_each_tasks_own(tmp_path, capsys):
    flags = ["--envs", "PandaReach-v0,PandaPickAndPlaceRotate-v0", "--strategies", "future", "--seeds", "0"]
    assert sweep.main([*flags, "--timesteps", "2000", "--out", str(tmp_path), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "PandaReach-v0/future/d0.05/seed0" in out and "PandaPickAndPlaceRotate-v0/future/d0.05/seed0" in out


def test_paper_grid_dry_run_and_overrides(tmp_path, capsys):
    paper = str(ROOT / "leaderboard" / "grids" / "paper.json")
    assert sweep.main(["--grid", paper, "--out", str(tmp_path), "--dry-run", "--jobs", "2"]) == 0
    out = capsys.readouterr().out
    assert "160 runs: 160 new, 0 resume, 0 done, 0 conflict" in out
    assert "env steps: 160000000 in all, 160000000 left to train" in out
    # 1.6e8 steps at 3.3 steps/s (paper, sbx, float32), 2 jobs: 2.42e7 s
    rough = "estimated wall time: 280.6 days at 3.3 env steps/s per run (a rough default for preset paper, sbx"
    assert rough in out
    assert "new      PandaFlip-v0/next_future/d0.05/seed9" in out
    flags = ["--seeds", "0", "--envs", "PandaPush-v0", "--timesteps", "5000", "--preset", "small"]
    assert sweep.main(["--grid", paper, "--out", str(tmp_path), "--dry-run", "--jobs", "1", *flags]) == 0
    out = capsys.readouterr().out
    assert "2 runs: 2 new" in out and "env steps: 10000 in all" in out


def fake_run(path: Path, seed: int, timesteps: int, complete: bool) -> None:
    """A run directory of the TINY grid with hand-made evaluations every 100 steps up to ``timesteps``."""
    values = {"envs": "PandaReach-v0", "strategies": "future", "seeds": [seed], "thresholds": [0.05]}
    grid = sweep.load_grid({**values, "preset": "small", "timesteps": 200, "eval_freq": 100, "eval_episodes": 2})
    (config,) = grid.runs
    run = RunDir(path)
    run.write_config(config, dynamics("PandaReach-v0"))
    rows = [
        {"timesteps": t, "success_rate": 0.0, "final_success_rate": 0.0, "mean_return": -50.0, "episodes": 2,
         "wall_time_s": 1.0}
        for t in range(0, timesteps + 1, 100)
    ]  # fmt: skip
    run.write_metrics(config, rows, complete=complete)


def test_dry_run_states(tmp_path, capsys):
    fake_run(run_path(tmp_path, 0), seed=0, timesteps=200, complete=True)
    fake_run(run_path(tmp_path, 1), seed=1, timesteps=100, complete=False)
    fake_run(run_path(tmp_path, 2), seed=7, timesteps=100, complete=False)  # seed 7 in seed2's directory
    assert sweep.main([*TINY, "--seeds", "0-3", "--out", str(tmp_path), "--dry-run", "--jobs", "2"]) == 0
    out = capsys.readouterr().out
    assert "done     PandaReach-v0/future/d0.05/seed0\n" in out
    assert "resume   PandaReach-v0/future/d0.05/seed1\n" in out
    assert "conflict PandaReach-v0/future/d0.05/seed2" in out and "seed=7, not 2" in out
    assert "new      PandaReach-v0/future/d0.05/seed3\n" in out
    assert "4 runs: 1 new, 1 resume, 1 done, 1 conflict" in out
    assert "env steps: 800 in all, 300 left to train" in out  # 200 of seed3 + 100 of seed1
    # seed0 trained 200 steps in 1 s, seed1 100 in 1 s: the median, not the rough default
    assert "at 150 env steps/s per run (measured: the median of 2 trained runs of this grid" in out
    assert list(tmp_path.iterdir()) == [tmp_path / "PandaReach-v0"]  # a dry run writes nothing


def test_progress_counts_steps_against_what_is_left_and_estimates_the_time(tmp_path, capsys, monkeypatch):
    """A resumed run counts from its checkpoint: 5000 steps trained of the 95000 it had left, plus a new run's
    5000; 50 steps/s over 100 s leaves 95000 steps, about 31.7 minutes."""
    resumed, new = tmp_path / "resumed", tmp_path / "new"
    resumed.mkdir()
    metrics = resumed / "metrics.json"
    metrics.write_text(json.dumps({"evaluations": [{"timesteps": 55000}]}))
    runs = [
        executors.Run(resumed, SimpleNamespace(timesteps=150000), "resume"),
        executors.Run(new, SimpleNamespace(timesteps=5000), "new"),
    ]
    clock = iter([0.0, 100.0])
    monkeypatch.setattr(executors.time, "monotonic", lambda: next(clock))
    progress = executors.Progress(runs, done_before=0, failed_before=0)
    metrics.write_text(json.dumps({"evaluations": [{"timesteps": 55000}, {"timesteps": 60000}]}))
    progress.update(0, 2, 0)
    out = capsys.readouterr().out
    assert "sweep: 0 done, 2 running, 0 failed, 0 pending; 5000 of 100000 env steps trained, 50.0 env" in out
    assert out.rstrip().endswith(", about 31.7 min left")


@pytest.mark.slow
def test_failed_runs_are_reported_without_stopping_the_others(tmp_path, capsys):
    """One job: the broken run fails first, the next one still trains; a conflicting directory is reported."""
    plugin = tmp_path / "broken_her.py"
    plugin.write_text(BROKEN_PLUGIN)
    out = tmp_path / "runs"
    fake_run(run_path(out, 0, "next_future"), seed=5, timesteps=100, complete=False)
    flags = ["--strategies", "broken,future,next_future", "--seeds", "0", "--timesteps", "100", "--jobs", "1"]
    assert sweep.main([*TINY, *flags, "--plugin", str(plugin), "--out", str(out)]) == 1
    captured = capsys.readouterr()
    assert_complete(run_path(out, 0), timesteps=100)
    broken_log = run_path(out, 0, "broken").with_name("seed0.log")
    assert f"failed: {run_path(out, 0, 'broken')}: exit code 1, log {broken_log}" in captured.err
    assert "this strategy is broken on purpose" in broken_log.read_text()
    assert f"failed: {run_path(out, 0, 'next_future')}: " in captured.err and "seed=5, not 0" in captured.err
    assert "sweep: 3 runs: 0 already done, 1 trained now, 2 failed" in captured.out


@pytest.mark.slow
def test_killed_sweep_resumes_then_skips(tmp_path, capsys):
    """SIGKILL the sweep once seed0 is mid-run: its trainings die with it, the same command resumes every run
    that had a checkpoint from that checkpoint and completes the grid, and once more skips every run."""
    process = subprocess.Popen(
        sweep_command(tmp_path, *LONGER, "--jobs", "1"), stdout=subprocess.DEVNULL, cwd=ROOT
    )
    try:
        wait_for(lambda: mid_run_checkpoint(run_path(tmp_path, 0)), 120, "a checkpoint of seed0")
        running = trainings(tmp_path)
    finally:
        process.send_signal(signal.SIGKILL)
        process.wait()
    assert [parent for _, parent in running] == [process.pid]  # one job: the sweep's own training, found
    wait_for(lambda: not trainings(tmp_path), 10, "the trainings to die with the sweep")
    killed_at = {}
    for seed in (0, 1):
        run = RunDir(run_path(tmp_path, seed))
        if run.latest_checkpoint() is not None and not run.final_model.exists():
            created = run.read_config_json()["created"]
            killed_at[seed] = (created, int(run.latest_checkpoint().name.removeprefix("step_")))
    assert 0 in killed_at and killed_at[0][1] > 0

    assert sweep.main([*TINY, *LONGER, "--jobs", "2", "--out", str(tmp_path)]) == 0  # both at once
    for seed in (0, 1):
        assert_complete(run_path(tmp_path, seed), timesteps=1000)
    for seed, (created, step) in killed_at.items():  # continued from the checkpoint, not started again
        config = RunDir(run_path(tmp_path, seed)).read_config_json()
        assert config["created"] == created and config["resumes"][0]["at_timesteps"] == step
    assert "sweep: 2 runs: 0 already done, 2 trained now, 0 failed" in capsys.readouterr().out
    logs = [run_path(tmp_path, 0).with_name(f"seed{seed}.log") for seed in (0, 1)]
    assert all("--torch-threads 1" in log.read_text() and "final success" in log.read_text() for log in logs)
    before = [log.read_text() for log in logs]

    assert sweep.main([*TINY, *LONGER, "--out", str(tmp_path)]) == 0
    assert "sweep: 2 runs: 2 already done, 0 trained now, 0 failed" in capsys.readouterr().out
    assert [log.read_text() for log in logs] == before  # no training started


@pytest.mark.slow
def test_a_run_of_another_backend_or_dtype_is_a_conflict(tmp_path, capsys):
    """A run trained with the sweep's --matmul-dtype records it, and a finished run recorded with another
    backend or dtype than the sweep asks for is a conflict, never counted as done (that the flags reach each
    training's command: tests/test_backends.py)."""
    assert (
        sweep.main([*TINY, "--seeds", "0", "--matmul-dtype", "bfloat16", "--jobs", "1", "--out", str(tmp_path)])
        == 0
    )
    assert RunDir(run_path(tmp_path, 0)).read_config_json()["matmul_dtype"] == "bfloat16"
    capsys.readouterr()
    cases = [(["--matmul-dtype", "bfloat16", "--backend", "sbx"], "done    "), ([], "done    "),
             (["--matmul-dtype", "float32"], "conflict"), (["--backend", "sb3"], "conflict"),
             (["--network-init", "flax"], "conflict")]  # fmt: skip
    for flags, state in cases:
        assert sweep.main([*TINY, "--seeds", "0", *flags, "--out", str(tmp_path), "--dry-run"]) == 0
        assert f"{state} PandaReach-v0/future/d0.05/seed0" in capsys.readouterr().out
    assert sweep.main([*TINY, "--seeds", "0", "--matmul-dtype", "float32", "--out", str(tmp_path)]) == 1
    assert "matmul_dtype='bfloat16', not 'float32'" in capsys.readouterr().err
    assert sweep.main([*TINY, "--seeds", "0", "--backend", "sb3", "--out", str(tmp_path), "--dry-run"]) == 0
    assert "backend='sbx', not 'sb3'" in capsys.readouterr().out


def test_missing_ray_is_one_clear_error(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # makes ``import ray`` fail
    assert sweep.main([*TINY, "--out", str(tmp_path), "--executor", "ray"]) == 2
    assert capsys.readouterr().err == 'error: the ray executor needs Ray Tune: pip install -e ".[sweep]"\n'
    assert not any(tmp_path.iterdir())


@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason='needs Ray Tune: pip install -e ".[sweep]"')
def test_ray_sweep_retries_a_dead_worker_from_its_checkpoint(tmp_path):
    """Kill the Ray worker of a trial mid-run: Tune retries the trial, which resumes from the checkpoint."""
    command = sweep_command(tmp_path, *LONGER, "--executor", "ray", "--num-cpus", "2", "--max-failures", "2")
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, cwd=ROOT)
    try:
        wait_for(lambda: mid_run_checkpoint(run_path(tmp_path, 0)), 150, "a checkpoint of seed0")
        ((training, worker),) = trainings(run_path(tmp_path, 0))
        assert os.getpriority(os.PRIO_PROCESS, training) == 0  # not Ray's worker niceness of 15
        os.kill(worker, signal.SIGKILL)
        output, _ = process.communicate(timeout=150)
    finally:
        process.kill()
    assert process.returncode == 0, output.decode()[-3000:]
    config = json.loads((run_path(tmp_path, 0) / "config.json").read_text())
    assert config["resumes"][0]["at_timesteps"] > 0
    for seed in (0, 1):
        assert_complete(run_path(tmp_path, seed), timesteps=1000)


def test_dry_run_estimates_a_new_grid_with_the_rough_rate_of_its_backend_and_precision(tmp_path, capsys):
    flags = ["--out", str(tmp_path), "--dry-run", "--jobs", "1"]
    assert sweep.main([*TINY, *flags, "--backend", "sb3", "--matmul-dtype", "bfloat16"]) == 0
    assert (
        "at 46.8 env steps/s per run (a rough default for preset small, sb3, bfloat16 products"
        in capsys.readouterr().out
    )
