"""The TQC + HER agent of the baselines: its class per backend, its construction from a strategy, a preset and the
run settings, CPU thread limits, loading a saved agent, and the random states it trains with.

This is the agent layer's entry point; it knows nothing of run directories, specs or the leaderboard (the
experiments layer, :mod:`baselines.experiments.training` and up, builds agents through it). Two backends train the
same TQC + HER: ``sb3`` (``sb3_contrib.TQC``, PyTorch; the paper's reference) and ``sbx`` (``sbx.TQC``, Stable
Baselines Jax; the default, :data:`~baselines.agent.run_settings.DEFAULT_BACKEND`).
"""

from __future__ import annotations

import os
import pickle
import random
import sys
import warnings
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import torch as th
from sb3_contrib import TQC
from stable_baselines3.common.buffers import DictReplayBuffer
from stable_baselines3.common.vec_env import VecEnv

from baselines.agent.envs import make_goal_vec_env
from baselines.agent.mixed_precision import use_matmul_dtype
from baselines.agent.presets import get_preset
from baselines.agent.run_settings import BACKENDS
from baselines.agent.sbx_speedups import use_compilation_cache, use_sbx_speedups
from baselines.agent.strategies import get_strategy
from baselines.errors import UserError

__all__ = [
    "CORRUPT_FILE_ERRORS",
    "agent_device",
    "algorithm_class",
    "build_agent",
    "build_policy",
    "limit_jax_threads",
    "load_file",
    "load_policy",
    "rng_state",
    "set_rng_state",
]

Loaded = TypeVar("Loaded")
#: Exceptions with which SB3 / pickle / zipfile report an unreadable model or replay-buffer file.
CORRUPT_FILE_ERRORS = (
    zipfile.BadZipFile,
    EOFError,
    pickle.UnpicklingError,
    ValueError,
    KeyError,
    RuntimeError,
    OSError,
)


def algorithm_class(backend: str) -> type:
    """The TQC class of ``backend``; :class:`UserError` for an unknown backend or a missing ``sbx``."""
    if backend == "sb3":
        return TQC
    if backend == "sbx":
        try:
            from sbx import TQC as SbxTQC
        except ImportError:
            raise UserError('the sbx backend needs Stable Baselines Jax: pip install "sbx-rl>=0.28"') from None
        return SbxTQC
    raise UserError(f"unknown backend {backend!r}; known backends: {', '.join(BACKENDS)}")


def limit_jax_threads(threads: int) -> dict[str, str]:
    """Limit the CPU threads of XLA (the sbx backend) to ``threads``; to be called before jax's CPU backend
    starts (at its first computation), since XLA reads these variables then. Importing jax before is fine.
    Returns what it set.

    * ``PJRT_NPROC``: the size of the PJRT CPU client's intra-op thread pool (by default one thread per core),
      which is what bounds the threads of jax's CPU runtime.
    * ``XLA_FLAGS=--xla_cpu_multi_thread_eigen=false`` (for one thread): Eigen's multi-threaded kernels off,
      for jaxlibs whose CPU runtime still threads through Eigen. (``intra_op_parallelism_threads`` is a
      TensorFlow option, not an XLA flag, and is not set.)
    """
    bridge = sys.modules.get("jax._src.xla_bridge")
    if bridge is not None and getattr(bridge, "_backends", None):
        warnings.warn("jax's backend has already started: its CPU thread count can no longer be set", stacklevel=2)
    values = {"PJRT_NPROC": str(threads)}
    if threads == 1:
        flags = os.environ.get("XLA_FLAGS", "")
        if "xla_cpu_multi_thread_eigen" not in flags:
            flags = f"{flags} --xla_cpu_multi_thread_eigen=false".strip()
        values["XLA_FLAGS"] = flags
    os.environ.update(values)
    return values


def _tqc_kwargs(preset: str, strategy: str, backend: str) -> dict[str, Any]:
    try:
        return get_preset(preset).tqc_kwargs(get_strategy(strategy), backend)
    except ValueError as error:  # a preset value the backend cannot express
        raise UserError(str(error)) from None


def build_agent(
    env: VecEnv,
    strategy: str,
    preset: str,
    seed: int,
    backend: str,
    device: str,
    tensorboard_log: str | None = None,
) -> TQC:
    """A new TQC agent of ``backend`` on ``env`` with the ``preset``'s hyperparameters and the HER buffer of
    ``strategy``, seeded with ``seed``; :class:`UserError` for a preset value the backend cannot express."""
    kwargs = _tqc_kwargs(preset, strategy, backend)
    use_compilation_cache(backend)  # before the agent's construction compiles
    model = algorithm_class(backend)(
        "MultiInputPolicy",
        env,
        seed=seed,
        device=device,  # sbx accepts and ignores it: jax places arrays on its default device
        tensorboard_log=tensorboard_log,
        verbose=0,
        **kwargs,
    )
    use_sbx_speedups(model, backend)
    return model


def build_policy(
    env_id: str,
    thresholds: tuple[float, float | None],
    preset: str,
    seed: int,
    settings: Mapping[str, str],
    device: str = "cpu",
) -> TQC:
    """An agent for prediction only on ``env_id`` at ``thresholds`` (distance, rotation), with the ``preset`` and
    the run ``settings`` (backend, matmul dtype), its actor freshly initialised to take a kept policy's arrays
    (:func:`baselines.experiments.kept_policy.load_policy_arrays`): its replay buffer is a one-transition plain
    buffer instead of a strategy's HER buffer, so no plugin is imported for it."""
    backend = settings["backend"]
    kwargs = _tqc_kwargs(preset, "future", backend)
    kwargs.update(replay_buffer_class=DictReplayBuffer, replay_buffer_kwargs={}, buffer_size=1)
    env = make_goal_vec_env(env_id, 1, *thresholds)
    model = algorithm_class(backend)("MultiInputPolicy", env, seed=seed, device=device, verbose=0, **kwargs)
    use_matmul_dtype(model, settings["matmul_dtype"], backend)
    use_sbx_speedups(model, backend)
    return model


def load_file(path: Path, load: Callable[[], Loaded]) -> Loaded:
    """``load()``, turning the errors of a corrupt or truncated checkpoint file into a :class:`UserError`."""
    try:
        return load()
    except CORRUPT_FILE_ERRORS as error:
        raise UserError(f"{path} is corrupt or unreadable ({type(error).__name__}: {error})") from None


def load_policy(path: Path, device: str, backend: str) -> TQC:
    """A saved agent of ``backend`` for prediction only: its HER replay buffer (which would need an env) is
    replaced by a one-transition plain buffer; :class:`UserError` if the file is corrupt."""
    algorithm = algorithm_class(backend)
    custom_objects = {"replay_buffer_class": DictReplayBuffer, "replay_buffer_kwargs": {}, "buffer_size": 1}
    return load_file(path, lambda: algorithm.load(path, device=device, custom_objects=custom_objects))


def agent_device(model: TQC, backend: str) -> str:
    if backend == "sbx":
        import jax

        return f"jax:{jax.default_backend()}"
    return str(model.device)


def rng_state(model: TQC) -> dict[str, Any]:
    state = {"numpy": np.random.get_state(), "torch": th.get_rng_state(), "python": random.getstate()}
    if hasattr(model, "key"):  # sbx: the jax PRNG key of the updates, which loading resets to the seed's
        state["jax_key"] = np.asarray(model.key)
    if hasattr(model.policy, "noise_key"):  # sbx: the keys of the exploring actions, reset by loading as well
        state["jax_policy_keys"] = (np.asarray(model.policy.key), np.asarray(model.policy.noise_key))
    return state


def set_rng_state(state: dict[str, Any], model: TQC) -> None:
    np.random.set_state(state["numpy"])
    th.set_rng_state(state["torch"])
    random.setstate(state["python"])
    if "jax_key" in state:
        import jax.numpy as jnp

        model.key = jnp.asarray(state["jax_key"])
    if "jax_policy_keys" in state:
        import jax.numpy as jnp

        model.policy.key, model.policy.noise_key = (jnp.asarray(key) for key in state["jax_policy_keys"])
