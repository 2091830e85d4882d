"""Where and how a sweep's runs train: locally as subprocesses, a few at a time, or as Ray Tune trials; the
progress lines of either. Each run is trained by ``python -m baselines.commands.train`` (``ppb train``) with its
output in ``<run dir>.log``, and dies with the process that started it. Used by ``ppb sweep`` and the
leaderboard's ``reproduce``."""

from __future__ import annotations

import argparse
import ctypes
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from baselines.agent.run_settings import SETTINGS
from baselines.errors import UserError
from baselines.experiments.run_spec import RunSpec, run_flags
from baselines.experiments.rundir import run_state
from panda_precision_bench.arguments import positive_float, positive_int

__all__ = [
    "Progress",
    "Run",
    "add_executor_arguments",
    "check_executor",
    "jobs_at_once",
    "start_training",
    "steps_left",
    "train_runs",
]


#: Seconds between two looks at the running trainings.
POLL_S = 1.0


#: Seconds between two progress lines when only the step counts changed (a change of state prints at once).
PRINT_S = 30.0


@dataclass(frozen=True)
class Run:
    """One run of a grid: where it lives, the spec it must hold and its state on disk (:func:`run_state`):
    ``new``, ``resume``, ``done`` or ``conflict`` (explained in ``problem``)."""

    path: Path
    spec: RunSpec
    state: str
    problem: str = ""

    @property
    def log(self) -> Path:
        return self.path.with_name(self.path.name + ".log")

    @property
    def name(self) -> str:
        s = self.spec
        return f"{s.env_id}/{s.strategy}/d{s.distance_threshold:g}/seed{s.seed}"

    def train_args(self) -> list[str]:
        """``baselines.commands.train`` flags for this run (new or resumed), without device and thread settings;
        a resumed run is given its run settings too, which ``ppb train`` checks against the recorded ones."""
        if self.state == "resume":
            resume = ["--resume", "--timesteps", str(self.spec.timesteps)]
            return ["--out", str(self.path), *resume, *run_flags(self.spec, SETTINGS)]
        return ["--out", str(self.path), *run_flags(self.spec)]


def steps_done(run: Run) -> int:
    """Env steps of the last evaluation written by the run (0 if none yet or unreadable mid-replace)."""
    try:
        rows = json.loads((run.path / "metrics.json").read_text(encoding="utf-8"))["evaluations"]
    except (OSError, ValueError, KeyError):
        return 0
    return rows[-1]["timesteps"] if rows else 0


def steps_left(run: Run) -> int:
    """Env steps this run still has to train."""
    if run.state == "done" or run.state == "conflict":
        return 0
    return run.spec.timesteps - (steps_done(run) if run.state == "resume" else 0)


def duration(seconds: float) -> str:
    """A duration in seconds as minutes, hours or days."""
    if seconds < 3600:
        return f"{seconds / 60:.1f} min"
    if seconds < 2 * 86400:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:.1f} days"


def child_env(threads: int) -> dict[str, str]:
    """The environment of a training: BLAS and OpenMP limited to ``threads``, so parallel runs don't fight."""
    return {**os.environ, "OMP_NUM_THREADS": str(threads), "MKL_NUM_THREADS": str(threads)}


def _die_with_parent() -> Callable[[], None] | None:
    """A ``preexec_fn`` (Linux) that makes the child get SIGKILL when its parent dies, so that a killed sweep (or
    Ray worker) leaves no training behind writing into a run directory that the next sweep resumes. The libc
    function is looked up here, before the fork."""
    if sys.platform != "linux":
        return None
    prctl = ctypes.CDLL(None, use_errno=True).prctl
    return lambda: prctl(1, signal.SIGKILL)  # 1 = PR_SET_PDEATHSIG


def start_training(run: Run, device: str, threads: int) -> subprocess.Popen:
    """Start ``python -m baselines.commands.train`` for ``run`` with ``threads`` CPU threads,
    appending its stdout and stderr to ``run.log``; the training gets SIGKILL if this process dies."""
    command = [sys.executable, "-m", "baselines.commands.train", *run.train_args()]
    command += ["--device", device, "--torch-threads", str(threads), "--no-progress"]
    run.log.parent.mkdir(parents=True, exist_ok=True)
    with open(run.log, "a", encoding="utf-8") as log:
        log.write(f"# {time.strftime('%Y-%m-%d %H:%M:%S')} sweep: {' '.join(command)}\n")
        log.flush()
        return subprocess.Popen(
            command, stdout=log, stderr=subprocess.STDOUT, env=child_env(threads), preexec_fn=_die_with_parent()
        )


class Progress:
    """Grid-level progress lines: done / running / failed / pending counts and the aggregate env steps/s of
    this sweep's trainings (read from their ``metrics.json``, so it moves at evaluation points)."""

    def __init__(self, todo: Sequence[Run], done_before: int, failed_before: int, label: str = "sweep") -> None:
        self.todo = list(todo)
        self.label = label  # the command the lines come from
        self.done_before = done_before
        self.failed_before = failed_before
        self.base = {run.path: steps_done(run) if run.state == "resume" else 0 for run in todo}
        self.to_train = sum(steps_left(run) for run in todo)
        self.start = time.monotonic()
        self.last: tuple[int, ...] = ()
        self.last_print = -math.inf

    def update(self, finished: int, running: int, failed: int) -> None:
        """Print a line if the counts (among the runs to train) changed, or the env steps did and
        :data:`PRINT_S` passed since the last line."""
        trained = sum(max(0, steps_done(run) - self.base[run.path]) for run in self.todo)
        counts = (finished, running, failed)
        now = time.monotonic()
        if counts == self.last[:3] and (trained == self.last[3] or now - self.last_print < PRINT_S):
            return
        self.last, self.last_print = (*counts, trained), now
        pending = len(self.todo) - finished - running - failed
        rate = trained / max(now - self.start, 1e-9)
        # A run's steps count at its evaluations, so the estimate moves in steps of eval_freq.
        left = f", about {duration((self.to_train - trained) / rate)} left" if rate > 0 else ""
        print(
            f"[{time.strftime('%H:%M:%S')}] {self.label}: {self.done_before + finished} done, {running} running, "
            f"{self.failed_before + failed} failed, {pending} pending; {trained} of {self.to_train} env steps "
            f"trained, {rate:.1f} env steps/s{left}",
            flush=True,
        )


def run_local(todo: Sequence[Run], jobs: int, device: str, progress: Progress) -> dict[Path, str]:
    """Train ``todo`` as subprocesses, ``jobs`` at a time, one thread each, in order; ``{path: problem}`` of
    the failed. Interrupted (Ctrl-C, or an exception), it stops the running trainings and starts no more."""
    pending = list(reversed(todo))
    running: dict[subprocess.Popen, Run] = {}
    failed: dict[Path, str] = {}
    finished = 0
    try:
        while pending or running:
            while pending and len(running) < jobs:
                run = pending.pop()
                running[start_training(run, device, threads=1)] = run
            for process in [p for p in running if p.poll() is not None]:
                run = running.pop(process)
                if process.returncode == 0:
                    finished += 1
                else:
                    failed[run.path] = f"exit code {process.returncode}, log {run.log}"
            progress.update(finished, len(running), len(failed))
            if running:
                time.sleep(POLL_S)
    finally:  # interrupted: stop the trainings; they resume from their checkpoints next time
        for process in running:
            process.terminate()
        for process in running:
            process.wait()
    return failed


def _ray_trial(config: dict[str, Any]) -> dict[str, int]:
    """One Ray Tune trial: train (or resume) one run directory with the ordinary training command.

    The state is decided here, when the trial starts, so that a trial retried after its worker died resumes
    from the run's last checkpoint. A training that exits with an error is reported, not retried (it would fail
    again); one killed by a signal raises, so that Tune retries it."""
    trial = config["trial"]
    path = Path(trial["path"])
    wanted = RunSpec.from_json(trial["spec"])
    run = Run(path, wanted, *run_state(path, wanted))
    if run.state == "done":
        return {"returncode": 0}
    if run.state == "conflict":
        return {"returncode": 2}
    process = start_training(run, trial["device"], trial["threads"])
    try:
        returncode = process.wait()
    finally:
        if process.poll() is None:  # the trial was cancelled
            process.kill()
    if returncode < 0:
        raise RuntimeError(f"the training of {path} was killed by signal {-returncode}; log {run.log}")
    return {"returncode": returncode}


def import_ray() -> tuple[Any, Any]:
    """``(ray, ray.tune)``; :class:`UserError` saying how to install them if they are missing."""
    try:
        import ray
        from ray import tune
    except ImportError:
        raise UserError('the ray executor needs Ray Tune: pip install -e ".[sweep]"') from None
    return ray, tune


def run_ray(todo: Sequence[Run], args: argparse.Namespace, out: Path, progress: Progress) -> dict[Path, str]:
    """Train ``todo`` as Ray Tune trials, one per run with ``--cpus-per-trial`` CPUs and ``--gpus-per-trial``
    GPUs; ``{path: problem}`` of the failed runs."""
    ray, tune = import_ray()
    threads = max(1, math.floor(args.cpus_per_trial))
    trials = [
        {
            "path": str(run.path),
            "spec": {**run.spec.to_json(), **run.spec.settings},
            "device": args.device,
            "threads": threads,
        }
        for run in todo
    ]
    if args.address is None:
        # Ray runs its workers, and so the trainings, at niceness 15: beside any other job on the same cores
        # they starve. The raylet of the local instance that ray.init starts reads this; a cluster's raylets
        # keep their own setting.
        os.environ.setdefault("RAY_worker_niceness", "0")
    ray.init(address=args.address, num_cpus=args.num_cpus, include_dashboard=False, log_to_driver=False)
    tuner = tune.Tuner(
        tune.with_resources(_ray_trial, {"cpu": args.cpus_per_trial, "gpu": args.gpus_per_trial}),
        param_space={"trial": tune.grid_search(trials)},
        tune_config=tune.TuneConfig(max_concurrent_trials=args.jobs, trial_dirname_creator=_trial_name),
        run_config=tune.RunConfig(
            name=f"sweep-{time.strftime('%Y%m%d-%H%M%S')}",
            storage_path=str(
                (out / ".ray_tune").absolute()
            ),  # Tune's own records; the run directories are the output
            failure_config=tune.FailureConfig(max_failures=args.max_failures),
            verbose=0,
        ),
    )
    stop = threading.Event()
    threading.Thread(target=_watch, args=(progress, stop), daemon=True).start()
    try:
        results = tuner.fit()
    finally:
        stop.set()
        ray.shutdown()
    failed = {}
    for result in results:
        path = Path(result.config["trial"]["path"])
        log = path.with_name(path.name + ".log")
        if result.error is not None:
            failed[path] = f"{str(result.error).strip().splitlines()[-1]}; log {log}"
        elif result.metrics.get("returncode") != 0:
            failed[path] = f"exit code {result.metrics.get('returncode')}, log {log}"
    return failed


def _trial_name(trial: Any) -> str:
    """Tune's directory name of a trial: its run's path below the sweep's root."""
    config = trial.config["trial"]["spec"]
    return f"{config['env_id']}_{config['strategy']}_d{config['distance_threshold']:g}_seed{config['seed']}"


def _watch(progress: Progress, stop: threading.Event, started: float | None = None) -> None:
    """Progress lines while Tune runs: a run is finished once complete on disk, and running once its log was
    written during this sweep (Tune reports a trial only when it ends)."""
    started = time.time() if started is None else started
    while not stop.wait(POLL_S):
        finished = running = 0
        for run in progress.todo:
            if run_state(run.path, run.spec)[0] == "done":
                finished += 1
            elif run.log.exists() and run.log.stat().st_mtime >= started:
                running += 1
        progress.update(finished, running, 0)


def add_executor_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the flags of where and how many trainings run (``--device``, ``--executor``, ``--jobs`` and the Ray
    executor's) to ``parser``: ``ppb sweep``'s, shared with the leaderboard's ``reproduce``."""
    parser.add_argument("--device", default="auto", help="torch device of the trainings (default auto)")
    parser.add_argument("--executor", choices=("local", "ray"), default="local", help="local (default) or ray")
    parser.add_argument(
        "--jobs",
        type=positive_int,
        help="trainings at a time (default: one per CPU, with ray one per --cpus-per-trial CPUs of this machine)",
    )
    ray = parser.add_argument_group("ray executor")
    ray.add_argument("--address", help="Ray cluster to connect to, e.g. auto (default: start a local instance)")
    ray.add_argument("--cpus-per-trial", type=positive_float, default=1.0, help="CPUs per run (default 1)")
    ray.add_argument(
        "--gpus-per-trial", type=_non_negative, default=0.0, help="GPUs per run, fractions share one (default 0)"
    )
    ray.add_argument(
        "--num-cpus", type=positive_int, help="CPUs of the local instance (default: all); not with --address"
    )
    ray.add_argument(
        "--max-failures", type=int, default=3, help="retries of a trial whose worker died (default 3)"
    )


def _non_negative(text: str) -> float:
    """argparse type: a non-negative finite number."""
    value = float(text)
    if not 0 <= value < math.inf:
        raise argparse.ArgumentTypeError(f"must be a non-negative number, got {text}")
    return value


def check_executor(args: argparse.Namespace, training: bool = True) -> None:
    """:class:`UserError` for executor flags that contradict each other, or for the Ray executor without Ray
    Tune installed where ``training``: before anything is trained."""
    if args.address and args.num_cpus:
        raise UserError("--num-cpus sizes a local Ray instance; a cluster given by --address has its own")
    if args.executor == "ray" and training:
        import_ray()


def train_runs(todo: Sequence[Run], args: argparse.Namespace, out: Path, progress: Progress) -> dict[Path, str]:
    """Train ``todo`` with the executor of ``args`` (:func:`add_executor_arguments`; Ray Tune keeps its records
    under ``out``); ``{path: problem}`` of the failed runs."""
    if args.executor == "ray":
        return run_ray(todo, args, out, progress)
    return run_local(todo, jobs_at_once(args), args.device, progress)


def jobs_at_once(args: argparse.Namespace) -> int:
    """Trainings at a time: ``--jobs``, else one per CPU (per ``--cpus-per-trial`` CPUs with Ray)."""
    if args.jobs:
        return args.jobs
    if args.executor == "ray":
        return max(1, math.floor((args.num_cpus or os.cpu_count() or 1) / args.cpus_per_trial))
    return os.cpu_count() or 1
