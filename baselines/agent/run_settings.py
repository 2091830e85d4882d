"""The settings that decide how a run trains besides its :class:`~baselines.experiments.rundir.RunConfig`, in one
place.

``backend``
    ``sb3`` (``sb3_contrib.TQC``, PyTorch; the paper's reference) or ``sbx`` (``sbx.TQC``, Stable Baselines Jax).
``matmul_dtype``
    the dtype of the gradient steps' matrix products, ``float32`` or ``bfloat16``
    (:mod:`baselines.agent.mixed_precision`).
``network_init``
    how the actor's and critics' dense layers are drawn: ``torch`` (PyTorch's ``nn.Linear`` default, what sb3
    always uses) or ``flax`` (flax's ``nn.Dense`` default, sbx's own); :mod:`baselines.agent.network_init`.

Each is recorded in a run's ``config.json``, copied into its evidence's provenance, part of a leaderboard
entry's key and label, a ``ppb train`` / ``ppb sweep`` flag and a leaderboard spec key. Runs and evidence from
before a setting was recorded read the value they were made with (:func:`recorded_settings`): ``sb3``,
``float32``, and their backend's own initialisation (sbx: ``flax``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = [
    "BACKENDS",
    "DEFAULT_BACKEND",
    "DEFAULT_MATMUL_DTYPE",
    "DEFAULT_NETWORK_INIT",
    "MATMUL_DTYPES",
    "NETWORK_INITS",
    "SETTINGS",
    "new_run_settings",
    "recorded_settings",
    "settings_label",
    "settings_problems",
]

#: The backend of new runs (``ppb train --backend``), and every backend a run may name. ``sbx``, the faster
#: per env step (docs/training_speed.md), since the two learn alike (baselines/README.md, Backends); ``sb3``
#: stays the paper's reference implementation.
DEFAULT_BACKEND = "sbx"
BACKENDS = ("sb3", "sbx")
MATMUL_DTYPES = ("float32", "bfloat16")
DEFAULT_MATMUL_DTYPE = "float32"
#: PyTorch's initialisation for every new run: sb3 has no other, and sbx with it learns like sb3
#: (baselines/README.md, Backends).
NETWORK_INITS = ("torch", "flax")
DEFAULT_NETWORK_INIT = "torch"
SETTINGS = ("backend", "matmul_dtype", "network_init")
#: The initialisation each backend's runs had before ``network_init`` was recorded: its library's own.
_NATIVE_INIT = {"sb3": "torch", "sbx": "flax"}
_CHOICES = {"backend": BACKENDS, "matmul_dtype": MATMUL_DTYPES, "network_init": NETWORK_INITS}
_NEW_RUN_DEFAULTS = {
    "backend": DEFAULT_BACKEND,
    "matmul_dtype": DEFAULT_MATMUL_DTYPE,
    "network_init": DEFAULT_NETWORK_INIT,
}


def new_run_settings(given: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The settings of a new run: those of ``given`` (a spec, parsed flags' ``vars()``, ...) that are set, the
    defaults for those missing or ``None``."""
    given = given or {}
    return {
        name: default if given.get(name) is None else given[name] for name, default in _NEW_RUN_DEFAULTS.items()
    }


def recorded_settings(record: Mapping[str, Any]) -> dict[str, Any]:
    """The settings of a run's ``config.json`` or an evidence file's provenance (``record``), with the values
    of their time for those it lacks (module docstring)."""
    backend = record.get("backend", "sb3")
    return {
        "backend": backend,
        "matmul_dtype": record.get("matmul_dtype", DEFAULT_MATMUL_DTYPE),
        "network_init": record.get("network_init", _NATIVE_INIT.get(backend, DEFAULT_NETWORK_INIT)),
    }


def settings_problems(settings: Mapping[str, Any]) -> list[str]:
    """What is wrong with ``settings``: unknown values, or a combination no backend can train."""
    problems = [
        f"{name}: unknown value {settings[name]!r}; known: {', '.join(choices)}"
        for name, choices in _CHOICES.items()
        if name in settings and settings[name] not in choices
    ]
    if settings.get("backend") == "sb3" and settings.get("network_init") == "flax":
        problems.append("network_init: 'flax' is an sbx option (sb3's networks are PyTorch's)")
    return problems


def settings_label(settings: Mapping[str, Any]) -> str:
    """The backend with every setting that differs from a new run's default: ``sb3``, ``sb3-bfloat16``,
    ``sbx-flaxinit``."""
    parts = [settings["backend"]]
    if settings["matmul_dtype"] != DEFAULT_MATMUL_DTYPE:
        parts.append(settings["matmul_dtype"])
    if settings["network_init"] != DEFAULT_NETWORK_INIT:
        parts.append(f"{settings['network_init']}init")
    return "-".join(parts)
