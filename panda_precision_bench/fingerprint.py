"""A fingerprint of an env's dynamics: results made on other dynamics can be recognised by it.

The fingerprint is a SHA-256 (first 16 hex digits) over everything that changes a seeded trajectory:

* the compiled MuJoCo model, every numeric array and option (names and file paths left out, so that the
  install location does not matter; floats rounded to 40 bits below each array's largest magnitude, so that
  the last bits of compiled inertias and the noise of computed zeros do not either);
* the controller's parameters: control period, workspace, task costs and damping, solver, joint limits;
* the env's parameters: step sizes, substeps, gripper and yaw settings, reward type, termination, and the
  version of what a step reads from the state (``env.STATE_READOUT_VERSION``);
* the start states and goals that ``reset`` draws for a few seeds (this catches a change of the task's
  sampling ranges or reset logic without stepping the physics, which could amplify rounding differences
  between machines).

Thresholds and the episode length are left out: they are the protocol, which a run records beside the
fingerprint (the episode length lives in gymnasium's ``TimeLimit`` wrapper, outside the env).

The rounding is exact binary arithmetic (``frexp``, ``ldexp``, ``rint``), never a math library call, so equal
inputs give equal fingerprints on every CPU. Recipe version 1 rounded to 10 significant digits through
``log10`` and ``10 **``, which NumPy computes with AVX-512 code on CPUs that have it: one fingerprint on an
Intel Xeon, another on an AMD EPYC, for inputs equal to the bit. :func:`current_fingerprint` reads such
earlier fingerprints through the committed bridge table (``fingerprint_bridge.json``, checked by
``benchmarks/fingerprint_bridge.py``).
"""

from __future__ import annotations

import copy
import functools
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

if TYPE_CHECKING:
    from panda_precision_bench.env import PandaGoalEnv

#: Bump when the fingerprint's recipe changes (never for a change of the dynamics themselves), and bridge
#: the earlier recipe's fingerprints (``benchmarks/fingerprint_bridge.py``).
FINGERPRINT_VERSION = 2
_RESET_SEEDS = range(5)
#: Bits kept below each float array's largest magnitude: about 12 significant digits at that magnitude.
_KEPT_BITS = 40
BRIDGE_FILE = Path(__file__).with_name("fingerprint_bridge.json")
#: The packages whose versions the dynamics depend on (of those a run records).
DYNAMICS_PACKAGES = ("mujoco", "mink", "daqp", "numpy", "gymnasium")


def _canonical(array: np.ndarray) -> bytes:
    """Bytes of ``array`` with floats rounded to multiples of ``2**(e - _KEPT_BITS)``, where ``2**e`` bounds
    the array's largest finite magnitude (infinities and NaN kept apart). Exact operations only, so the bytes
    do not depend on the CPU or on NumPy's SIMD code paths."""
    array = np.ascontiguousarray(array)
    if not np.issubdtype(array.dtype, np.floating):
        return array.tobytes()
    finite = np.isfinite(array)
    values = np.where(finite, array, 0.0).astype(np.float64)
    _, exponent = np.frexp(np.abs(values).max(initial=0.0))
    multiples = np.rint(np.ldexp(values, _KEPT_BITS - int(exponent))).astype(np.int64)
    markers = np.where(finite, 0, np.where(np.isnan(array), 2, np.sign(array))).astype(np.int8)
    return multiples.tobytes() + np.int32(exponent).tobytes() + markers.tobytes()


def _model_arrays(model: mujoco.MjModel) -> list[tuple[str, np.ndarray]]:
    """Every numeric array of ``model`` and of its options, by name; names and paths excluded."""
    arrays = []
    for owner, prefix in ((model, ""), (model.opt, "opt.")):
        for name in sorted(dir(owner)):
            if name.startswith("_") or name.startswith("name_") or name in ("names", "paths"):
                continue
            value = getattr(owner, name)
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                value = np.asarray(value)
            if isinstance(value, np.ndarray) and value.dtype != object:
                arrays.append((prefix + name, value))
    return arrays


@dataclass(frozen=True)
class Component:
    """One input of the fingerprint: ``data`` is exactly what is hashed for it, ``value`` what it was made
    from (an array, or a dict of settings)."""

    label: str
    data: bytes
    value: np.ndarray | dict[str, Any]


def fingerprint_components(env: PandaGoalEnv) -> list[Component]:
    """The inputs of ``env``'s fingerprint in hashing order, one per model array, controller or env setting
    group and reset observation. ``env`` itself is left as it was: the resets run on a copy. Comparing two
    installs' components (``benchmarks/fingerprint_parts.py``) says which input makes their fingerprints
    differ."""
    from panda_precision_bench.env import STATE_READOUT_VERSION

    env = copy.deepcopy(env)
    components = []

    def add(label: str, value) -> None:
        value = np.asarray(value)
        components.append(Component(label, label.encode() + _canonical(value), value))

    def add_json(label: str, value: dict[str, Any]) -> None:
        components.append(Component(label, json.dumps(value, sort_keys=True).encode(), value))

    add("version", FINGERPRINT_VERSION)
    for name, array in _model_arrays(env.model):
        add(name, array)
    controller = env.controller
    add("control_dt", controller.control_dt)
    add("workspace", [controller.workspace.low, controller.workspace.high])
    add_json("controller", controller.parameters())
    settings = {
        "task": type(env.task).__qualname__,
        "max_step_size": env.max_step_size,
        "max_yaw_step": env.max_yaw_step,
        "n_substeps": env.n_substeps,
        "block_gripper": env.block_gripper,
        "ee_yaw_control": env.ee_yaw_control,
        "reward_type": env.reward_type,
        "terminate_on_success": env.terminate_on_success,
        "state_readout_version": STATE_READOUT_VERSION,
    }
    add_json("settings", settings)
    for seed in _RESET_SEEDS:
        observation, _ = env.reset(seed=seed)
        for key in sorted(observation):
            add(f"reset{seed}.{key}", observation[key])
    return components


def fingerprint_of(components: list[Component]) -> str:
    """The fingerprint (16 hex digits) of components from :func:`fingerprint_components`: SHA-256 over their
    data, in order."""
    digest = hashlib.sha256()
    for component in components:
        digest.update(component.data)
    return digest.hexdigest()[:16]


def dynamics_fingerprint(env: PandaGoalEnv) -> str:
    """The dynamics fingerprint of ``env`` (16 hex digits). ``env`` itself is left as it was."""
    return fingerprint_of(fingerprint_components(env))


#: NumPy's dispatch targets that use AVX-512; switched off, NumPy runs the code it runs on AVX2-only CPUs.
_AVX512_TARGETS = ("X86_V4", "AVX512_ICL", "AVX512_SPR", "AVX512_SKX")


def avx2_code_settings() -> dict[str, str]:
    """Environment variables under which a new process runs the NumPy and OpenBLAS code an AVX2-only CPU (an
    AMD EPYC, Zen 3) runs: NumPy's AVX-512 dispatch targets that this CPU runs switched off, OpenBLAS on its
    Haswell kernels. Empty where this CPU runs no AVX-512 target, since it runs that code already. For
    checking that the fingerprint does not depend on the CPU (the suite, ``benchmarks/fingerprint_bridge.py``)."""
    from numpy._core import _multiarray_umath

    features, dispatch = _multiarray_umath.__cpu_features__, _multiarray_umath.__cpu_dispatch__
    targets = [target for target in _AVX512_TARGETS if target in dispatch and features.get(target, False)]
    if not targets:
        return {}
    return {"NPY_DISABLE_CPU_FEATURES": " ".join(targets), "OPENBLAS_CORETYPE": "Haswell"}


@functools.cache
def _bridge() -> dict[str, dict[str, Any]]:
    return json.loads(BRIDGE_FILE.read_text(encoding="utf-8"))["envs"]


def current_fingerprint(env_id: str, recorded: str) -> str:
    """``recorded`` (a fingerprint some run recorded for ``env_id``) in today's recipe: an earlier recipe's
    fingerprint that the bridge table lists becomes the fingerprint of the same inputs today; any other value
    is returned as it is (today's recipe, or dynamics the table does not know)."""
    bridged = _bridge().get(env_id)
    if bridged is not None and recorded in bridged["earlier"]:
        return bridged["fingerprint"]
    return recorded
