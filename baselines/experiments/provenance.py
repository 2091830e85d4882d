"""Where a result comes from: package versions, source commit, time."""

from __future__ import annotations

import datetime
import platform
import subprocess
from collections.abc import Mapping
from importlib import metadata
from pathlib import Path
from typing import Any

__all__ = [
    "cpu_model",
    "dynamics",
    "git_commit",
    "hardware",
    "numerics",
    "package_versions",
    "recorded_dynamics",
    "utc_now",
]

_PACKAGES = (
    "panda-precision-bench",
    "stable-baselines3",
    "sb3-contrib",
    "torch",
    "gymnasium",
    "mujoco",
    # the robot's URDF and meshes
    "example-robot-data",
    # the end-effector controller's IK and its QP solver
    "mink",
    "daqp",
    "numpy",
    # the sbx backend ("not installed" where it is not)
    "sbx-rl",
    "jax",
    "jaxlib",
    "flax",
    "optax",
)


def dynamics(env_id: str) -> dict[str, object]:
    """The dynamics a run of ``env_id`` trains on: the env's fingerprint (see
    :mod:`panda_precision_bench.fingerprint`) and its episode length, which lives outside the env."""
    import gymnasium as gym

    import panda_precision_bench  # noqa: F401  (registers the environments)

    env = gym.make(env_id)
    try:
        return {
            "dynamics_fingerprint": env.unwrapped.dynamics_fingerprint,
            "max_episode_steps": env.spec.max_episode_steps,
        }
    finally:
        env.close()


def recorded_dynamics(env_id: str, record: Mapping[str, Any]) -> dict[str, object]:
    """The dynamics that ``record`` (a run's ``config.json`` or an evidence file's provenance) names, in the
    form :func:`dynamics` gives today: its fingerprint read in today's recipe
    (:func:`~panda_precision_bench.fingerprint.current_fingerprint`, so recipe 1's of the same dynamics
    compare equal) and its episode length."""
    from panda_precision_bench.fingerprint import current_fingerprint

    fingerprint = current_fingerprint(env_id, str(record.get("dynamics_fingerprint")))
    return {"dynamics_fingerprint": fingerprint, "max_episode_steps": record.get("max_episode_steps")}


def _cpuinfo() -> dict[str, str]:
    """The first processor's fields of Linux's ``/proc/cpuinfo`` (empty elsewhere)."""
    cpuinfo = Path("/proc/cpuinfo")
    fields: dict[str, str] = {}
    if cpuinfo.exists():
        for line in cpuinfo.read_text(errors="replace").splitlines():
            if not line.strip():
                break
            name, _, value = line.partition(":")
            fields[name.strip()] = value.strip()
    return fields


def cpu_model() -> str:
    """The CPU's model name (Linux ``/proc/cpuinfo``), else what :mod:`platform` says, else ``"unknown"``."""
    return _cpuinfo().get("model name") or platform.processor() or "unknown"


#: Instruction-set features that change floating-point results (other kernels, other summation orders, fused
#: multiply-adds, bfloat16 units), by their ``/proc/cpuinfo`` flag.
NUMERIC_FEATURES = ("fma", "avx2", "avx512f", "avx512_bf16", "amx_bf16", "amx_tile")


def numerics() -> dict[str, object]:
    """What tells two machines' floating-point results apart beside the package versions: the CPU (model
    name, family, model and stepping, which tell generations apart where the name does not), its features of
    :data:`NUMERIC_FEATURES`, the BLAS libraries in use with the kernel each picked for this CPU and its
    thread count, and the thread settings of XLA and OpenMP."""
    import os

    import threadpoolctl

    info = _cpuinfo()
    flags = set(info.get("flags", "").split())
    blas = [
        {key: pool.get(key) for key in ("internal_api", "version", "architecture", "num_threads")}
        for pool in threadpoolctl.threadpool_info()
        if pool.get("user_api") == "blas"
    ]
    variables = ("XLA_FLAGS", "PJRT_NPROC", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "OPENBLAS_CORETYPE")
    return {
        "cpu": cpu_model(),
        "cpu_id": "/".join(info.get(key, "?") for key in ("cpu family", "model", "stepping")),
        "cpu_features": [feature for feature in NUMERIC_FEATURES if feature in flags],
        "blas": blas,
        "threads": {name: os.environ.get(name) for name in variables},
    }


def hardware() -> dict[str, object]:
    """The machine a run trains on: :func:`numerics`, core count, torch's thread count, the GPU and the
    platform."""
    import os

    import torch

    gpu = torch.cuda.get_device_name(0) if torch.cuda.is_available() else None
    return {
        **numerics(),
        "cores": os.cpu_count(),
        "torch_threads": torch.get_num_threads(),
        "gpu": gpu,
        "platform": platform.platform(),
    }


def package_versions() -> dict[str, str]:
    """Python and key package versions (``"not installed"`` where a distribution is not installed)."""
    versions = {"python": platform.python_version()}
    for name in _PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


#: What the leaderboard writes into a checkout (its tables, figures and the evidence of runs): records of
#: results, not the source that trains them. ``reproduce`` rewrites them once its runs finish, so a run
#: resumed afterwards in the same checkout would otherwise be recorded as trained on a dirty tree.
LEADERBOARD_RECORDS = (
    "leaderboard/evidence",
    "leaderboard/figures",
    "leaderboard/results.csv",
    "leaderboard/README.md",
)


def git_commit(root: Path | None = None) -> str:
    """Commit of the source tree holding this package (or of ``root``), with ``-dirty`` for uncommitted changes
    to tracked files other than :data:`LEADERBOARD_RECORDS`; ``"unknown"`` outside a git checkout (e.g. an
    installed wheel) or without commits."""
    root = Path(__file__).resolve().parents[2] if root is None else root
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "--short=12", "HEAD"], cwd=root, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no", "--", ":/"]
            + [f":(top,exclude){path}" for path in LEADERBOARD_RECORDS],
            cwd=root,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return f"{commit}-dirty" if dirty else commit


def utc_now() -> str:
    """Current UTC time, ISO 8601 to the second."""
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
