"""A fingerprint of an env's dynamics: results made on other dynamics can be recognised by it.

The fingerprint is a SHA-256 (first 16 hex digits) over everything that changes a seeded trajectory:

* the compiled MuJoCo model, every numeric array and option, floats rounded to 40 bits below each array's
  largest magnitude (so that the last bits of compiled inertias and the noise of computed zeros do not
  matter). Names and file paths are left out, and so is every field derived from them (addresses into the
  name and path buffers, their sizes, the buffer's size): they say where the files lie, not what they hold;
* the content of the files the robot is compiled from (example-robot-data's URDF and the collision meshes it
  names), by SHA-256, labelled by their path inside the package;
* the controller's parameters: control period, workspace, task costs and damping, solver, joint limits;
* the env's parameters: step sizes, substeps, gripper and yaw settings, reward type, termination, and the
  version of what a step reads from the state (``env.STATE_READOUT_VERSION``);
* the start states and goals that ``reset`` draws for a few seeds (this catches a change of the task's
  sampling ranges or reset logic without stepping the physics, which could amplify rounding differences
  between machines).

Thresholds and the episode length are left out: they are the protocol, which a run records beside the
fingerprint (the episode length lives in gymnasium's ``TimeLimit`` wrapper, outside the env).

The rounding is exact binary arithmetic (``frexp``, ``ldexp``, ``rint``), never a math library call, so equal
inputs give equal fingerprints on every CPU and at every install path. Fingerprints of earlier recipes
(recipe 1 rounded through NumPy's ``log10``, which depends on the CPU's SIMD code; recipe 2 hashed the
path-derived fields, which depend on the install path's length) are read in today's recipe through the
committed bridge table (``fingerprint_bridge.json``, checked by ``benchmarks/fingerprint_bridge.py``):
:func:`current_fingerprint`.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

if TYPE_CHECKING:
    from panda_precision_bench.env import PandaGoalEnv

#: Bump when the fingerprint's recipe changes (never for a change of the dynamics themselves), and bridge
#: the earlier recipe's fingerprints (``benchmarks/fingerprint_bridge.py``).
FINGERPRINT_VERSION = 3
_RESET_SEEDS = range(5)
#: Bits kept below each float array's largest magnitude: about 12 significant digits at that magnitude.
_KEPT_BITS = 40
BRIDGE_FILE = Path(__file__).with_name("fingerprint_bridge.json")
#: The packages that shape the model or the controller: the simulator, the robot's description, the IK and its
#: QP solver. Each is pinned to one version in ``pyproject.toml`` (a test checks it) and recorded by every run.
MODEL_PACKAGES = ("mujoco", "example-robot-data", "mink", "daqp")
#: The packages whose versions the dynamics depend on: those above, and the array library and env API
#: around them (recorded by every run, not pinned: ranges a user's environment must be free to choose).
DYNAMICS_PACKAGES = (*MODEL_PACKAGES, "numpy", "gymnasium")
#: Model fields that hold or index names and file paths, or whose value depends on their lengths.
_NAME_AND_PATH_FIELDS = frozenset({"names", "paths", "names_map", "nnames", "nnames_map", "npaths", "nbuffer"})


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


def is_name_or_path_field(name: str) -> bool:
    """Whether the model field ``name`` holds names or paths, points into them (``name_bodyadr``,
    ``mesh_pathadr``), or has a value that depends on their lengths (``nbuffer``)."""
    return name in _NAME_AND_PATH_FIELDS or name.startswith("name_") or name.endswith("_pathadr")


def model_arrays(
    model: mujoco.MjModel, leave_out: Callable[[str], bool] = is_name_or_path_field
) -> list[tuple[str, np.ndarray]]:
    """Every numeric array of ``model`` and of its options, by name, but those ``leave_out`` names."""
    arrays = []
    for owner, prefix in ((model, ""), (model.opt, "opt.")):
        for name in sorted(dir(owner)):
            if name.startswith("_") or leave_out(name):
                continue
            value = getattr(owner, name)
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                value = np.asarray(value)
            if isinstance(value, np.ndarray) and value.dtype != object:
                arrays.append((prefix + name, value))
    return arrays


def file_digests(files: dict[str, Path]) -> dict[str, str]:
    """The SHA-256 (hex) of each file's bytes, by the name ``files`` gives it."""
    return {name: hashlib.sha256(path.read_bytes()).hexdigest() for name, path in files.items()}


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
    from panda_precision_bench.robot import model_source_files

    env = copy.deepcopy(env)
    components = []

    def add(label: str, value) -> None:
        value = np.asarray(value)
        components.append(Component(label, label.encode() + _canonical(value), value))

    def add_json(label: str, value: dict[str, Any]) -> None:
        components.append(Component(label, json.dumps(value, sort_keys=True).encode(), value))

    add("version", FINGERPRINT_VERSION)
    for name, array in model_arrays(env.model):
        add(name, array)
    add_json("model_files", file_digests(model_source_files()))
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
