"""The on-disk layout of a training run, with atomic writes.

A run directory holds::

    config.json            RunSpec, preset values, package versions, commit, creation time
    metrics.json           {"config": ..., "complete": bool, "evaluations": [row, ...]}
    metrics.csv            the same rows, each with the run's env, strategy, preset, thresholds and seed
    checkpoints/LATEST     name of the newest complete checkpoint directory
    checkpoints/step_N/    model.zip, replay_buffer.pkl, rng.pkl, state.json (num_timesteps, rows, wall time)
    final_model.zip        the trained policy, once training reached its timesteps
    policies/stepN.npz     the actor's parameters each evaluation evaluated (baselines.experiments.kept_policy)
    tensorboard/           TensorBoard event files

Every file is written to a temporary name and moved into place with ``os.replace`` (checkpoint directories are
renamed into place whole, then ``LATEST`` is switched), so a run killed at any moment leaves the previous
complete version of each file.
"""

from __future__ import annotations

import csv
import functools
import io
import json
import os
import pickle
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from baselines.agent.metrics import LearningCurve
from baselines.errors import UserError
from baselines.experiments.provenance import dynamics, recorded_dynamics
from baselines.experiments.run_spec import RunSpec

__all__ = ["RunConfig", "RunDir", "atomic_write_text", "run_state"]

#: The name the trainer, evaluator and evidence know a run's specification by.
RunConfig = RunSpec

#: Columns of a metrics row, in CSV order after the identifying columns.
METRIC_COLUMNS = (
    "timesteps",
    "success_rate",
    "final_success_rate",
    "mean_return",
    "episodes",
    "eval_seed",
    "wall_time_s",
)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same directory and ``os.replace``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as file:
            file.write(data)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp creates 0600; give the usual permissions
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8, newlines as they are) to ``path`` atomically (:func:`atomic_write_bytes`)."""
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: Path, value: Any) -> None:
    atomic_write_text(path, json.dumps(value, indent=2) + "\n")


class RunDir:
    """Paths and atomic reads/writes of one run directory (see the module docstring for the layout)."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.config_file = self.path / "config.json"
        self.metrics_json = self.path / "metrics.json"
        self.metrics_csv = self.path / "metrics.csv"
        self.final_model = self.path / "final_model.zip"
        self.checkpoints = self.path / "checkpoints"
        self.policies = self.path / "policies"
        self.tensorboard = self.path / "tensorboard"

    def exists(self) -> bool:
        return self.config_file.exists()

    def write_config(self, spec: RunSpec, extra: dict[str, Any]) -> None:
        """``config.json``: the spec's configuration and run settings, then ``extra`` (provenance)."""
        atomic_write_json(self.config_file, {**spec.to_json(), **spec.settings, **extra})

    def read_config(self) -> RunSpec:
        return RunSpec.from_json(self._read_json(self.config_file, "run configuration"))

    def read_config_json(self) -> dict[str, Any]:
        """The whole config file, including preset values and provenance."""
        return self._read_json(self.config_file, "run configuration")

    def write_metrics(self, config: RunSpec, rows: list[dict[str, Any]], complete: bool) -> None:
        """Write the evaluation rows as ``metrics.json`` and ``metrics.csv``."""
        atomic_write_json(
            self.metrics_json, {"config": config.to_json(), "complete": complete, "evaluations": rows}
        )
        text = io.StringIO()
        # The CSV has the summary columns; per-episode outcomes stay in metrics.json.
        writer = csv.DictWriter(
            text, fieldnames=[*config.identity(), *METRIC_COLUMNS], lineterminator="\n", extrasaction="ignore"
        )
        writer.writeheader()
        for row in rows:
            writer.writerow({**config.identity(), **row})
        atomic_write_text(self.metrics_csv, text.getvalue())

    def read_metrics(self, missing_ok: bool = False) -> dict[str, Any]:
        """``metrics.json``; with ``missing_ok``, a run without one (stopped before its first evaluation) reads as
        a record of no evaluations."""
        if missing_ok and not self.metrics_json.exists():
            return {"complete": False, "evaluations": []}
        return self._read_json(self.metrics_json, "metrics file")

    def learning_curve(self, metric: str = "success_rate") -> LearningCurve:
        rows = self.read_metrics()["evaluations"]
        if not rows:
            raise UserError(f"{self.metrics_json} has no evaluations yet")
        return LearningCurve(
            np.array([row["timesteps"] for row in rows], dtype=np.int64),
            np.array([row[metric] for row in rows], dtype=float),
        )

    def policy_file(self, num_timesteps: int) -> Path:
        """The kept policy of the evaluation at ``num_timesteps`` (:mod:`baselines.experiments.kept_policy`)."""
        return self.policies / f"step{num_timesteps:09d}.npz"

    def latest_checkpoint(self) -> Path | None:
        """Directory of the newest complete checkpoint, or ``None`` if none was written."""
        latest = self.checkpoints / "LATEST"
        if not latest.exists():
            return None
        return self.checkpoints / latest.read_text(encoding="utf-8").strip()

    def write_checkpoint(self, num_timesteps: int, save: Any, state: dict[str, Any], rng: dict[str, Any]) -> Path:
        """Write a checkpoint: ``save(directory)`` stores the model and replay buffer there, ``state`` goes to
        ``state.json`` and ``rng`` to ``rng.pkl``; older checkpoints are removed once it is in place."""
        self.checkpoints.mkdir(parents=True, exist_ok=True)
        name = f"step_{num_timesteps:010d}"
        tmp = Path(tempfile.mkdtemp(dir=self.checkpoints, prefix=f".{name}."))
        try:
            os.chmod(tmp, 0o777 & ~_umask())
            save(tmp)
            (tmp / "state.json").write_text(json.dumps(state, indent=2) + "\n", encoding="utf-8")
            with open(tmp / "rng.pkl", "wb") as file:
                pickle.dump(rng, file)
            final = self.checkpoints / name
            if final.exists():
                shutil.rmtree(final)
            os.replace(tmp, final)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        atomic_write_text(self.checkpoints / "LATEST", name + "\n")
        for old in self.checkpoints.iterdir():
            if old.name != name and old.name.startswith("step_"):
                shutil.rmtree(old)
        return final

    def read_checkpoint(self, checkpoint: Path) -> tuple[dict[str, Any], dict[str, Any]]:
        """``(state, rng)`` of a checkpoint; :class:`UserError` if they are missing or corrupt."""
        state = self._read_json(checkpoint / "state.json", "checkpoint state")
        try:
            with open(checkpoint / "rng.pkl", "rb") as file:
                rng = pickle.load(file)
        except (OSError, EOFError, pickle.UnpicklingError) as error:
            raise UserError(f"checkpoint {checkpoint} is unreadable ({error})") from None
        return state, rng

    @staticmethod
    def _read_json(path: Path, what: str) -> dict[str, Any]:
        try:
            return json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise UserError(f"no {what} at {path}") from None
        except (OSError, ValueError) as error:
            raise UserError(f"{what} {path} is unreadable ({error})") from None


def run_state(path: Path, wanted: RunSpec) -> tuple[str, str]:
    """``(state, problem)`` of the directory ``path`` that should hold the run ``wanted``: ``new`` (nothing
    there yet), ``resume`` (interrupted, or a shorter budget), ``done`` (complete at the budget) or ``conflict``
    (it holds another run: another field but a shorter budget, another run setting, or other dynamics than
    today's env; ``problem`` says which and what to do)."""
    run = RunDir(path)
    if not path.exists() or not any(path.iterdir()):
        return "new", ""
    try:
        config_json = run.read_config_json()
        have = RunSpec.from_json(config_json)
        metrics = run.read_metrics(missing_ok=True)
    except (UserError, KeyError) as error:
        return "conflict", f"{path} holds no readable run ({error}): move it away or change --out"
    different = [
        f"{name}={mine!r}, not {theirs!r}"
        for name, mine, theirs in have.differences(wanted)
        if name != "timesteps"
    ]
    if have.timesteps > wanted.timesteps:
        different.append(f"timesteps={have.timesteps}, more than {wanted.timesteps}")
    today, recorded = _today_dynamics(wanted.env_id), recorded_dynamics(wanted.env_id, config_json)
    different += [
        f"{name}={config_json.get(name)!r}, today's env has {value!r}"
        for name, value in today.items()
        if recorded[name] != value
    ]
    if different:
        return "conflict", f"{path} holds a different run ({'; '.join(different)}): move it away or change --out"
    rows = metrics["evaluations"]
    if metrics["complete"] and rows and rows[-1]["timesteps"] == wanted.timesteps:
        return "done", ""
    return "resume", ""


@functools.cache
def _today_dynamics(env_id: str) -> dict[str, object]:
    """:func:`~baselines.experiments.provenance.dynamics`, made once per env (it builds the env)."""
    return dynamics(env_id)
