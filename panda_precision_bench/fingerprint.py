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

The env gathers these inputs (:meth:`panda_precision_bench.env.PandaGoalEnv.fingerprint_inputs`, a
:class:`FingerprintInputs`) and this module hashes what it is given (:func:`components_of`): it imports no
other module of the package, so the env can import it.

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

import functools
import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import mujoco
import numpy as np

#: Bump when the fingerprint's recipe changes (never for a change of the dynamics themselves), and bridge
#: the earlier recipe's fingerprints (``benchmarks/fingerprint_bridge.py``).
FINGERPRINT_VERSION = 3
#: The seeds whose ``reset`` observations are hashed.
RESET_SEEDS = range(5)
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


@dataclass(frozen=True)
class FingerprintInputs:
    """Everything a dynamics fingerprint hashes, as the env gathers it
    (:meth:`panda_precision_bench.env.PandaGoalEnv.fingerprint_inputs`). This module never builds an env: it
    hashes what it is given.

    Attributes:
        model: the compiled MuJoCo model: its numeric arrays and options, but the name and path fields.
        model_files: the files the robot is compiled from, by their path inside the package; their bytes are
            hashed, their location is not.
        control_dt: the controller's period, seconds.
        workspace: the box the TCP target is clipped to, shape (2, 3): its low and high corners, metres.
        controller: the controller's parameters besides the model and the workspace (JSON values).
        settings: the env's parameters (JSON values): task, step sizes, substeps, gripper and yaw settings,
            reward type, termination, the version of what a step reads from the state.
        resets: the observation of ``reset(seed=seed)`` for each seed of :data:`RESET_SEEDS`, in that order:
            ``{seed: {key: array}}``.
    """

    model: mujoco.MjModel
    model_files: dict[str, Path]
    control_dt: float
    workspace: np.ndarray
    controller: dict[str, Any]
    settings: dict[str, Any]
    resets: dict[int, dict[str, np.ndarray]]


class FingerprintSource(Protocol):
    """What gives its fingerprint's inputs: an unwrapped :class:`~panda_precision_bench.env.PandaGoalEnv`."""

    def fingerprint_inputs(self) -> FingerprintInputs: ...


@dataclass(frozen=True)
class Recipe:
    """How :func:`components_of` turns inputs into the bytes it hashes. The package fingerprints with today's
    (:data:`TODAY`); an earlier recipe is rebuilt only to bridge the fingerprints runs recorded with it
    (``benchmarks/fingerprint_bridge.py``).

    Attributes:
        version: the recipe's number, hashed first as the component ``version``.
        canonical: the bytes of an array, its floats rounded.
        leave_out: whether a model field is left out, by name.
        model_files: whether the digests of the robot's source files are hashed.
    """

    version: int = FINGERPRINT_VERSION
    canonical: Callable[[np.ndarray], bytes] = _canonical
    leave_out: Callable[[str], bool] = is_name_or_path_field
    model_files: bool = True


TODAY = Recipe()


def components_of(inputs: FingerprintInputs, recipe: Recipe = TODAY) -> list[Component]:
    """The components of a fingerprint in hashing order, one per model array, controller or env setting group
    and reset observation, made by ``recipe``. Comparing two installs' components
    (``benchmarks/fingerprint_parts.py``) says which input makes their fingerprints differ."""
    components = []

    def add(label: str, value: Any) -> None:
        value = np.asarray(value)
        components.append(Component(label, label.encode() + recipe.canonical(value), value))

    def add_json(label: str, value: dict[str, Any]) -> None:
        components.append(Component(label, json.dumps(value, sort_keys=True).encode(), value))

    add("version", recipe.version)
    for name, array in model_arrays(inputs.model, recipe.leave_out):
        add(name, array)
    if recipe.model_files:
        add_json("model_files", file_digests(inputs.model_files))
    add("control_dt", inputs.control_dt)
    add("workspace", inputs.workspace)
    add_json("controller", inputs.controller)
    add_json("settings", inputs.settings)
    for seed, observation in inputs.resets.items():
        for key in sorted(observation):
            add(f"reset{seed}.{key}", observation[key])
    return components


def fingerprint_of(components: list[Component]) -> str:
    """The fingerprint (16 hex digits) of components from :func:`components_of`: SHA-256 over their data, in
    order."""
    digest = hashlib.sha256()
    for component in components:
        digest.update(component.data)
    return digest.hexdigest()[:16]


def fingerprint_components(env: FingerprintSource) -> list[Component]:
    """The components of ``env``'s fingerprint (:func:`components_of` of the inputs ``env`` gives). ``env``
    itself is left as it was: it runs the resets on a copy."""
    return components_of(env.fingerprint_inputs())


def dynamics_fingerprint(env: FingerprintSource) -> str:
    """The dynamics fingerprint of ``env`` (16 hex digits). ``env`` itself is left as it was."""
    return fingerprint_of(fingerprint_components(env))


#: NumPy's dispatch targets that use AVX-512; switched off, NumPy runs the code it runs on AVX2-only CPUs.
_AVX512_TARGETS = ("X86_V4", "AVX512_ICL", "AVX512_SPR", "AVX512_SKX")


def numpy_dispatch_targets() -> dict[str, bool]:
    """NumPy's dispatch targets (the SIMD code paths it is built with beyond its baseline), each with whether
    this process runs it: the CPU has its features and ``NPY_DISABLE_CPU_FEATURES`` leaves it on.

    The package's one read of NumPy's private CPU tables (``numpy._core._multiarray_umath``, NumPy 2): they
    say exactly this. Where they are not there, the same tables as NumPy's public ``show_config`` reports them
    (NumPy 1.26 and newer; ``tests/test_envs.py`` checks that both agree); empty where neither is."""
    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    except ImportError:
        return _reported_dispatch_targets()
    return {target: bool(__cpu_features__.get(target, False)) for target in __cpu_dispatch__}


def _reported_dispatch_targets() -> dict[str, bool]:
    """:func:`numpy_dispatch_targets` from ``numpy.show_config``, which drops a list that is empty."""
    try:
        simd = np.show_config(mode="dicts").get("SIMD Extensions", {})
    except TypeError:  # NumPy before 1.26: show_config has no mode and only prints
        return {}
    return {**dict.fromkeys(simd.get("not found", []), False), **dict.fromkeys(simd.get("found", []), True)}


def avx2_code_settings() -> dict[str, str]:
    """Environment variables under which a new process runs the NumPy and OpenBLAS code an AVX2-only CPU (an
    AMD EPYC, Zen 3) runs: NumPy's AVX-512 dispatch targets that this CPU runs switched off, OpenBLAS on its
    Haswell kernels. Empty where this CPU runs no AVX-512 target, since it runs that code already. For
    checking that the fingerprint does not depend on the CPU (the suite, ``benchmarks/fingerprint_bridge.py``)."""
    dispatch = numpy_dispatch_targets()
    targets = [target for target in _AVX512_TARGETS if dispatch.get(target, False)]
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
