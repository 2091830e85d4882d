"""What defines one training run: :class:`RunSpec`, everything that changes its result, validated in one place.

A RunSpec is made from ``ppb train``'s flags, from a row of a ``ppb sweep`` grid and from a leaderboard spec (a
grid of one env, strategy and threshold, :mod:`baselines.experiments.grid`), each through :meth:`RunSpec.build`,
and it is what a run directory's ``config.json`` records (:mod:`baselines.experiments.rundir`). A new field of a
run is a field of the dataclass with its flag's help in the field's metadata and its default in :data:`DEFAULTS`:
``ppb train`` and ``ppb sweep`` take it as a flag, a grid file as a key, and ``config.json`` records it.

Its configuration fields (:data:`CONFIG_FIELDS`) are what ``metrics.json``, the leaderboard's evidence and the
kept policies' chain hold (:meth:`RunSpec.to_json`); the run settings
(:data:`~baselines.agent.run_settings.SETTINGS`) are recorded beside them in ``config.json`` and in the evidence's
provenance.
"""

from __future__ import annotations

import argparse
import functools
import math
import sys
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from baselines.agent.run_settings import (
    BACKENDS,
    MATMUL_DTYPES,
    NETWORK_INITS,
    SETTINGS,
    new_run_settings,
    recorded_settings,
    settings_problems,
)
from baselines.errors import UserError
from panda_precision_bench.arguments import positive_float, positive_int

__all__ = ["CONFIG_FIELDS", "DEFAULTS", "RunSpec", "absolute_plugin", "add_run_arguments", "run_flags"]


def _flag(help: str, flag: str | None = None, **argparse_kwargs: Any) -> Any:
    """A RunSpec field whose ``ppb train`` / ``ppb sweep`` flag is ``flag`` (default ``--field-name``)."""
    return field(metadata={"help": help, "flag": flag, "argparse": argparse_kwargs})


@dataclass(frozen=True)
class RunSpec:
    """Everything that defines a training run (thresholds resolved to numbers, plugin files to absolute paths,
    ``eval_freq`` to whole episodes of all envs)."""

    env_id: str = _flag("task id, e.g. PandaReach-v0 (required for a new run)", flag="--env")
    strategy: str = _flag("registered HER strategy")
    preset: str = _flag("hyperparameter preset of baselines/agent/presets.py: paper, small, push_cpu")
    distance_threshold: float = _flag("success distance threshold in m (default: the task's)", type=positive_float)
    rotation_threshold: float | None = _flag(
        "success rotation threshold in rad of orientation tasks (default: the task's)", type=positive_float
    )
    seed: int = _flag("random seed", type=int)
    timesteps: int = _flag("total env steps (required for a new run)", type=positive_int)
    eval_freq: int = _flag(
        "env steps between evaluations and checkpoints, rounded up to whole episodes of all envs",
        type=positive_int,
    )
    eval_episodes: int = _flag("episodes per evaluation", type=positive_int)
    n_envs: int = _flag("parallel training envs", type=positive_int)
    plugins: tuple[str, ...] = _flag(
        "module name or .py file registering extra HER strategies (repeatable)",
        flag="--plugin",
        action="append",
        metavar="MODULE_OR_FILE",
    )
    backend: str = _flag(
        "training backend: sbx (Jax, sbx.TQC) or sb3 (PyTorch, sb3_contrib.TQC, the paper's reference); an "
        "existing run's own if not given",
        choices=BACKENDS,
    )
    matmul_dtype: str = _flag(
        "matrix-product precision of the gradient steps: float32 or bfloat16 (mixed precision, float32 weights "
        "and losses; either backend); an existing run's own if not given",
        choices=MATMUL_DTYPES,
    )
    network_init: str = _flag(
        "initialisation of the networks: torch (PyTorch's nn.Linear, what sb3 uses) or flax (sbx only: flax's "
        "nn.Dense); an existing run's own if not given",
        choices=NETWORK_INITS,
    )

    @classmethod
    def build(cls, import_plugins: bool = True, **given: Any) -> RunSpec:
        """The spec of ``given`` field values (missing or ``None``: :data:`DEFAULTS`, thresholds the task's),
        validated; :class:`UserError` naming what is wrong. Without ``import_plugins`` a strategy that plugins
        provide is not looked up (a record or spec is checked without running code)."""
        values = {**DEFAULTS, **{name: value for name, value in given.items() if value is not None}}
        if unknown := sorted(values.keys() - FIELDS):
            raise TypeError(f"RunSpec has no fields {unknown}")
        if missing := [name for name in ("env_id", "timesteps") if name not in values]:
            raise UserError(f"a run needs {' and '.join(missing)}")
        task = _task(values["env_id"])
        values["plugins"] = tuple(absolute_plugin(plugin) for plugin in values["plugins"])
        _check_names(values, import_plugins)
        values.setdefault("distance_threshold", task.distance_threshold)
        values.setdefault("rotation_threshold", task.rotation_threshold)
        _check_thresholds(values)
        for name in ("timesteps", "eval_freq", "eval_episodes", "n_envs"):
            _check_int(name, values[name], low=1)
        _check_int("seed", values["seed"], low=0)
        if problems := settings_problems(values):
            raise UserError("; ".join(problems))
        if values["timesteps"] % values["n_envs"]:
            raise UserError(f"timesteps ({values['timesteps']}) must be a multiple of n_envs ({values['n_envs']})")
        episode_steps = values["n_envs"] * task.max_episode_steps
        eval_freq = math.ceil(values["eval_freq"] / episode_steps) * episode_steps
        if eval_freq != values["eval_freq"]:
            _note(f"note: eval_freq {values['eval_freq']} rounded up to {eval_freq} (whole episodes of all envs)")
        return cls(**{**values, "eval_freq": eval_freq})

    @classmethod
    def from_json(cls, values: Mapping[str, Any]) -> RunSpec:
        """The spec a run's ``config.json`` records (its other keys ignored; run settings it lacks take the values
        of their time, :func:`~baselines.agent.run_settings.recorded_settings`), or a configuration record merged
        with its provenance's settings."""
        config = {name: values[name] for name in CONFIG_FIELDS if name != "plugins"}
        return cls(**config, plugins=tuple(values.get("plugins", ())), **recorded_settings(values))

    def to_json(self) -> dict[str, Any]:
        """The configuration record: every field but the run settings (what metrics.json and evidence hold, and
        what the kept policies' chain starts from)."""
        values = {name: value for name, value in asdict(self).items() if name in CONFIG_FIELDS}
        return {**values, "plugins": list(self.plugins)}

    @property
    def settings(self) -> dict[str, str]:
        """The run settings (:mod:`baselines.agent.run_settings`)."""
        return {name: getattr(self, name) for name in SETTINGS}

    def identity(self) -> dict[str, Any]:
        """The columns that name the run in every metrics row."""
        names = ("env_id", "strategy", "preset", "distance_threshold", "rotation_threshold", "seed")
        return {name: getattr(self, name) for name in names}

    def with_timesteps(self, timesteps: int) -> RunSpec:
        """The same run with another budget (an extended or shortened run)."""
        return replace(self, timesteps=timesteps)

    def differences(self, other: RunSpec) -> list[tuple[str, Any, Any]]:
        """``(field, this value, other's value)`` of every field in which the two differ."""
        return [
            (f.name, getattr(self, f.name), getattr(other, f.name))
            for f in fields(self)
            if getattr(self, f.name) != getattr(other, f.name)
        ]


FIELDS = frozenset(f.name for f in fields(RunSpec))
#: The fields of the configuration record (:meth:`RunSpec.to_json`), in its order.
CONFIG_FIELDS = tuple(f.name for f in fields(RunSpec) if f.name not in SETTINGS)
#: The values of a new run's fields that no flag, grid key or spec key gives (thresholds: the task's).
DEFAULTS: dict[str, Any] = {
    "strategy": "next_future",
    "preset": "small",
    "seed": 0,
    "eval_freq": 1000,
    "eval_episodes": 20,
    "n_envs": 1,
    "plugins": (),
    **new_run_settings(),
}


def add_run_arguments(parser: argparse._ActionsContainer, names: Iterable[str]) -> None:
    """Add the flags of the RunSpec fields ``names`` to ``parser``, each with its default in the help; every flag
    defaults to ``None`` (not given)."""
    wanted = set(names)
    for f in fields(RunSpec):
        if f.name in wanted:
            meta = f.metadata
            default = DEFAULTS.get(f.name)
            help = meta["help"] + (f" (default {default})" if default not in (None, ()) else "")
            parser.add_argument(
                meta["flag"] or "--" + f.name.replace("_", "-"), dest=f.name, help=help, **meta["argparse"]
            )


def _task(env_id: Any) -> Any:
    """The task spec of ``env_id``; imported here, since the registry imports the simulator."""
    from baselines.agent.envs import task_spec

    if not isinstance(env_id, str):
        raise UserError(f"env_id must be a task id, got {env_id!r}")
    return task_spec(env_id)


def _check_names(values: dict[str, Any], import_plugins: bool) -> None:
    """The strategy (after loading the plugins) and the preset exist; imported here, since they import torch."""
    from baselines.agent.presets import get_preset
    from baselines.agent.strategies import get_strategy, load_plugins

    for name in ("strategy", "preset"):
        if not isinstance(values[name], str):
            raise UserError(f"{name} must be a name, got {values[name]!r}")
    try:
        get_preset(values["preset"])
        if import_plugins or not values["plugins"]:
            load_plugins(values["plugins"])
            get_strategy(values["strategy"])
    except ValueError as error:
        raise UserError(str(error)) from None


def _check_thresholds(values: dict[str, Any]) -> None:
    """Both thresholds as the env takes them (:func:`baselines.agent.envs.threshold_kwargs`), stored as floats."""
    from baselines.agent.envs import threshold_kwargs

    kwargs = threshold_kwargs(values["env_id"], values["distance_threshold"], values["rotation_threshold"])
    values.update(kwargs)


def _check_int(name: str, value: Any, low: int) -> None:
    """``value`` (of a JSON file, which argparse has not parsed) is an integer of at least ``low`` (0 or 1)."""
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        kind = "a positive" if low else "a non-negative"
        raise UserError(f"{name} must be {kind} integer, got {value!r}")


def absolute_plugin(plugin: str) -> str:
    """Plugin files as absolute paths, so that the run can be resumed or evaluated from anywhere."""
    return str(Path(plugin).resolve()) if plugin.endswith(".py") else plugin


@functools.cache
def _note(text: str) -> None:
    """``text`` on stderr, once per process (a grid's runs share their notes)."""
    print(text, file=sys.stderr)


def run_flags(spec: RunSpec, names: Iterable[str] | None = None) -> list[str]:
    """The ``ppb train`` flags that give a new run the fields ``names`` of ``spec`` (default: all of them), the
    inverse of :func:`add_run_arguments`."""
    wanted = FIELDS if names is None else set(names)
    flags: list[str] = []
    for f in fields(RunSpec):
        value = getattr(spec, f.name)
        if f.name not in wanted or value is None:
            continue
        flag = f.metadata["flag"] or "--" + f.name.replace("_", "-")
        for item in value if f.name == "plugins" else (value,):
            flags += [flag, repr(item) if isinstance(item, float) else str(item)]
    return flags
