"""Speed-ups of sbx's TQC around its gradient update that leave training bit-identical.

On the CPU, sbx's jitted gradient update (``TQC._train``) is most of a training step (``python
benchmarks/train_step_parts.py``) and is left exactly as it is: the same executables see the same inputs. What
is made cheaper is the work around it, each part computing the same values as sbx's own code:

* **Acting** (:func:`use_sbx_speedups`). sbx's ``TQCPolicy._predict`` calls ``reset_noise``, which splits the
  policy's PRNG key op by op (``jax.random.split`` outside ``jit``, then indexing the result: several eagerly
  dispatched primitives, about 0.3-0.5 ms a step), and ``BaseJaxPolicy.sample_action`` / ``select_action``
  take the actor's whole ``TrainState`` (parameters and both Adam moments, about 32 arrays to flatten and
  pass). The fast path splits the key in one jitted call (threefry is integer arithmetic: the same keys) and
  passes the actor's parameters only, with its ``apply_fn`` as a static argument: the traced computation of the
  action is sbx's, less the unused optimiser state, so the actions are the same bits. It sets ``policy.key``
  and ``policy.noise_key`` as ``reset_noise`` does, so a checkpoint holds the same keys.
* **Compiling** (:func:`use_compilation_cache`). A Reach run of the small preset compiles 64 XLA executables
  (seconds of XLA compilation, most of it at the start: docs/training_speed.md). JAX's persistent compilation
  cache stores them on disk, so that the second and later runs of a sweep load them instead (about 1 s); a
  loaded executable is the compiled one, serialised, so it computes the same bits. Tracing and lowering to
  MLIR (about 2 s) are not cached. The cache lives in a directory per machine (CPU model and feature flags,
  jaxlib version), since an executable compiled for one CPU's instruction set is not one to run on another,
  and is read and written under JAX's file lock, so that parallel runs never read an entry half written.

What is not changed, measured (``benchmarks/train_overhead.py``): ``TQC.train``'s four ``.item()`` reads of the
losses (about 5 us each once the update has finished, which the next action waits for anyway) and its
``torch.nn.Module.__setattr__`` writes of the train states (about 4 us each).

The acting fast path is the agent's class swapped for a subclass overriding ``predict`` (SB3 saves an agent's
attributes, never its class), not a change to the policy object: sbx pickles the whole policy into
``model.zip``, so a patched policy would put references to this module into saved models. Saved models
therefore hold nothing of this module, and load with or without it; a loaded model gets the speed-ups again
where agents are built or loaded (:func:`baselines.agent.learner.build_agent`,
:func:`~baselines.agent.learner.build_policy`, :func:`baselines.experiments.training.load_checkpoint`).
"""

from __future__ import annotations

import functools
import hashlib
import os
import platform
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces

__all__ = [
    "XLA_CACHE_ENV",
    "compilation_cache_dir",
    "fast_policy_predict",
    "split_key",
    "use_compilation_cache",
    "use_sbx_speedups",
    "with_fast_predict",
]

#: Environment variable naming the compilation cache's directory (a machine-specific subdirectory is added);
#: ``off`` disables the cache. Unset: ``$XDG_CACHE_HOME/panda_precision_bench/xla`` (``~/.cache/...``).
XLA_CACHE_ENV = "PPB_XLA_CACHE"
#: Size above which JAX evicts the least recently used cache entries. A size turns on JAX's file lock around
#: each cache read and write, so that the parallel runs of a sweep never read an entry half written.
_CACHE_MAX_BYTES = 2 * 1024**3


def _host_key() -> str:
    """A short digest of what an XLA CPU executable is compiled for: CPU model and feature flags, machine
    architecture, jaxlib version."""
    import jaxlib

    cpu = ""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as file:
            lines = [line for line in file if line.startswith(("model name", "flags", "Features", "CPU part"))]
        cpu = "".join(sorted(set(lines)))
    except OSError:
        cpu = platform.processor()
    text = f"{platform.machine()}\n{cpu}\njaxlib {jaxlib.__version__}"
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def compilation_cache_dir() -> Path | None:
    """The directory of this machine's compilation cache (module docstring), ``None`` where
    :data:`XLA_CACHE_ENV` is ``off``."""
    value = os.environ.get(XLA_CACHE_ENV)
    if value is not None and value.strip().lower() in ("off", "0", "false", "no", ""):
        return None
    if value:
        root = Path(value).expanduser()
    else:
        root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "panda_precision_bench" / "xla"
    return root / _host_key()


def use_compilation_cache(backend: str) -> Path | None:
    """Turn on JAX's persistent compilation cache for the ``sbx`` backend (module docstring), caching every
    executable whatever its compile time; to be called before the agent is built, whose construction compiles
    the first ones. Returns the cache's directory, ``None`` for another backend or where the cache is off.

    A directory already configured (``JAX_COMPILATION_CACHE_DIR`` or ``jax.config``) is kept, with JAX's own
    thresholds. A directory that cannot be created leaves the cache off: it only saves time."""
    if backend != "sbx":
        return None
    import jax

    configured = jax.config.jax_compilation_cache_dir
    if configured:
        return Path(configured)
    path = compilation_cache_dir()
    if path is None:
        return None
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)  # JAX's minimum entry size is 0
    if jax.config.jax_compilation_cache_max_size == -1:
        jax.config.update("jax_compilation_cache_max_size", _CACHE_MAX_BYTES)
    jax.config.update("jax_compilation_cache_dir", str(path))
    return path


@functools.cache
def _jitted() -> tuple[Callable[..., Any], Callable[..., Any], Callable[..., Any]]:
    """The jitted key split, stochastic action and deterministic action (built once jax is imported)."""
    import jax

    def split(key: jax.Array) -> tuple[jax.Array, jax.Array]:
        new_key, noise_key = jax.random.split(key, 2)
        return new_key, noise_key

    def sample(apply_fn: Callable[..., Any], params: Any, observations: jax.Array, key: jax.Array) -> jax.Array:
        return apply_fn(params, observations).sample(seed=key)

    def mode(apply_fn: Callable[..., Any], params: Any, observations: jax.Array) -> jax.Array:
        return apply_fn(params, observations).mode()

    return jax.jit(split), jax.jit(sample, static_argnums=0), jax.jit(mode, static_argnums=0)


def split_key(key: Any) -> tuple[Any, Any]:
    """``jax.random.split(key, 2)`` as two keys, in one jitted call: the keys of sbx's
    ``TQCPolicy.reset_noise`` (new ``policy.key``, ``policy.noise_key``)."""
    return _jitted()[0](key)


@functools.cache
def _sbx_predict_class(cls: type) -> bool:
    """Whether the policy class ``cls`` is sbx's TQC policy (or a subclass) with sbx's own ``predict``,
    ``_predict``, ``reset_noise`` and ``prepare_obs``, the code :func:`fast_policy_predict` reproduces."""
    try:
        from sbx.common.policies import BaseJaxPolicy
        from sbx.tqc.policies import TQCPolicy
    except ImportError:
        return False
    return (
        issubclass(cls, TQCPolicy)
        and cls.predict is BaseJaxPolicy.predict
        and cls._predict is TQCPolicy._predict
        and cls.reset_noise is TQCPolicy.reset_noise
        and cls.prepare_obs is BaseJaxPolicy.prepare_obs
    )


def _has_sbx_predict(policy: Any) -> bool:
    """Whether ``policy`` acts through sbx's own TQC acting code (:func:`_sbx_predict_class`), none of it
    replaced on the instance."""
    attributes = vars(policy)
    return _sbx_predict_class(type(policy)) and not any(
        name in attributes for name in ("predict", "_predict", "reset_noise", "prepare_obs")
    )


def fast_policy_predict(
    policy: Any,
    observation: np.ndarray | dict[str, np.ndarray],
    state: tuple[np.ndarray, ...] | None = None,
    deterministic: bool = False,
) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
    """``policy.predict(observation, state, deterministic=deterministic)`` of an sbx ``TQCPolicy``, the same
    actions and the same key updates, with the key split in one jitted call and the actor's parameters alone
    passed to the jitted action (module docstring). The steps after the action are sbx's
    ``BaseJaxPolicy.predict``'s."""
    split, sample, mode = _jitted()
    observations, vectorized_env = policy.prepare_obs(observation)
    actor_state = policy.actor_state
    if deterministic:
        actions = mode(actor_state.apply_fn, actor_state.params, observations)
    else:
        if not policy.use_sde:  # sbx's reset_noise
            policy.key, policy.noise_key = split(policy.key)
        actions = sample(actor_state.apply_fn, actor_state.params, observations, policy.noise_key)
    actions = np.array(actions).reshape((-1, *policy.action_space.shape))
    if isinstance(policy.action_space, spaces.Box):
        if policy.squash_output:
            actions = policy.unscale_action(np.clip(actions, -1, 1))
        else:
            actions = np.clip(actions, policy.action_space.low, policy.action_space.high)
    if not vectorized_env:
        actions = actions.squeeze(axis=0)
    return actions, state


@functools.cache
def with_fast_predict(algorithm: type) -> type:
    """A subclass of the sbx TQC class ``algorithm`` whose ``predict`` (acting during training and
    evaluation) is :func:`fast_policy_predict` wherever the policy is sbx's own TQC policy."""

    class FastPredict(algorithm):  # type: ignore[misc, valid-type]
        _ppb_fast_predict = True

        def predict(
            self,
            observation: np.ndarray | dict[str, np.ndarray],
            state: tuple[np.ndarray, ...] | None = None,
            episode_start: np.ndarray | None = None,
            deterministic: bool = False,
        ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
            if _has_sbx_predict(self.policy):
                return fast_policy_predict(self.policy, observation, state, deterministic)
            return super().predict(observation, state, episode_start, deterministic)

    FastPredict.__name__ = FastPredict.__qualname__ = f"{algorithm.__name__}WithFastPredict"
    return FastPredict


def use_sbx_speedups(model: Any, backend: str) -> None:
    """Give ``model`` (a TQC of ``backend``) the bit-identical acting fast path (module docstring); nothing for
    the ``sb3`` backend, for a policy that is not sbx's TQC policy, or a second time."""
    if backend != "sbx" or getattr(type(model), "_ppb_fast_predict", False):
        return
    if not _has_sbx_predict(model.policy):
        return
    model.__class__ = with_fast_predict(type(model))
