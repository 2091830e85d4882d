"""Grids of runs: the one JSON format of ``ppb sweep --grid`` files and leaderboard specs, expanded into
:class:`~baselines.experiments.run_spec.RunSpec` s.

A grid is the product of its envs, strategies, distance thresholds and seeds, with shared values of the other
RunSpec fields. Its keys:

``envs``, ``strategies``
    a name or a list of names (or comma-separated text);
``thresholds``
    a distance threshold in m or a list of them (or comma-separated text); default: each task's own;
``seeds``
    a seed, a list of seeds, or text such as ``"0-9"`` or ``"0,3,5"``;
``timesteps``
    every run's budget, or a budget per threshold, ``{"0.02": 20000, "0.002": 60000}``, covering each
    threshold of the grid;
the other RunSpec fields (``preset``, ``eval_freq``, ``eval_episodes``, ``n_envs``, ``rotation_threshold``, ...)
    one value for every run (``rotation_threshold`` for the orientation tasks among the envs);
    a run setting not given is an existing run's own, else a new run's default;
``success_level``
    the leaderboard's level of sample efficiency (default 0.9);
``notes``
    free text.

A leaderboard spec is a grid of one env, one strategy and one threshold: one entry, trained over its seeds.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import product
from pathlib import Path
from typing import Any

from baselines.agent.run_settings import SETTINGS
from baselines.errors import UserError
from baselines.experiments.run_spec import FIELDS, RunSpec

__all__ = ["DEFAULT_LEVEL", "GRID_KEYS", "Grid", "load_grid", "load_grid_file", "parse_seeds"]

#: The grid keys that take a list: the axes of the product, each for one RunSpec field.
AXES = {"envs": "env_id", "strategies": "strategy", "thresholds": "distance_threshold", "seeds": "seed"}
#: Every key of a grid (:mod:`baselines.experiments.grid`); ``notes`` is free text, ignored.
GRID_KEYS = (*AXES, *sorted(FIELDS - set(AXES.values())), "success_level", "notes")
REQUIRED_KEYS = ("envs", "strategies", "seeds", "timesteps")
#: The keys of the specs of before specs were grids, and what replaced them.
_OLD_SPEC_KEYS = {"env_id": "envs", "strategy": "strategies", "distance_threshold": "thresholds"}
DEFAULT_LEVEL = 0.9


@dataclass(frozen=True)
class Grid:
    """A validated grid: its axes (``thresholds`` ``None``: each task's own), the run settings it names
    (``settings``; the others are a run's own), the leaderboard's ``success_level``, and ``runs``: every
    point's RunSpec, seed by seed (the first seed of every configuration, then the second, ...)."""

    envs: tuple[str, ...]
    strategies: tuple[str, ...]
    thresholds: tuple[float, ...] | None
    seeds: tuple[int, ...]
    settings: dict[str, str]
    success_level: float
    runs: tuple[RunSpec, ...]


def load_grid(values: dict[str, Any], import_plugins: bool = True) -> Grid:
    """Validate grid ``values`` (a file's keys, overridden by flags) into a :class:`Grid`: an unknown key, an
    uncovered threshold of a per-threshold budget or any run's bad field is a :class:`UserError` naming it
    (``import_plugins``: :meth:`RunSpec.build`'s)."""
    _check_keys(values)
    envs = _names("envs", values["envs"])
    strategies = _names("strategies", values["strategies"])
    thresholds = None if values.get("thresholds") is None else _numbers("thresholds", values["thresholds"])
    seeds = parse_seeds(values["seeds"])
    shared = {key: values.get(key) for key in FIELDS - set(AXES.values()) - {"timesteps", "rotation_threshold"}}
    runs = []
    for seed, env_id, strategy in product(seeds, envs, strategies):
        task_thresholds = thresholds or (_default_threshold(env_id),)
        rotation = values.get("rotation_threshold") if _has_orientation(env_id) else None
        for threshold in task_thresholds:
            runs.append(
                RunSpec.build(
                    import_plugins,
                    **shared,
                    env_id=env_id,
                    strategy=strategy,
                    distance_threshold=threshold,
                    rotation_threshold=rotation,
                    seed=seed,
                    timesteps=_budget(values["timesteps"], threshold),
                )
            )
    settings = {name: values[name] for name in SETTINGS if values.get(name) is not None}
    return Grid(envs, strategies, thresholds, seeds, settings, _level(values), tuple(runs))


def load_grid_file(path: str | Path) -> dict[str, Any]:
    """The keys of a grid JSON file; :class:`UserError` if it is missing, invalid or not an object."""
    try:
        values = json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise UserError(f"no grid file {path}") from None
    except (OSError, ValueError) as error:
        raise UserError(f"grid file {path} is unreadable ({error})") from None
    if not isinstance(values, dict):
        raise UserError(f"grid file {path} must hold a JSON object")
    return values


def parse_seeds(value: str | int | Sequence[int]) -> tuple[int, ...]:
    """Seeds from ``"0-9"``, ``"0,3,5"``, ``"0-4,8"``, one integer or a list of integers; :class:`UserError` for
    anything else (negative, reversed range, duplicates, empty)."""
    if isinstance(value, str):
        seeds = [seed for item in value.split(",") for seed in _seed_range(value, item.strip())]
    elif isinstance(value, int) and not isinstance(value, bool):
        seeds = [value]
    elif isinstance(value, list) and all(isinstance(seed, int) and not isinstance(seed, bool) for seed in value):
        seeds = list(value)
    else:
        raise UserError(f"bad seed list {value!r}: give a string like '0-9' or '0,3,5', or a list of integers")
    if not seeds or min(seeds) < 0 or len(set(seeds)) != len(seeds):
        raise UserError(f"bad seed list {value!r}: seeds must be distinct non-negative integers")
    return tuple(seeds)


def _seed_range(value: str, item: str) -> range:
    """The seeds of ``item``, one part of the seed list ``value``: ``"3"`` or ``"0-4"``."""
    low, dash, high = item.partition("-")
    try:
        bounds = (int(low), int(high)) if dash else (int(low), int(low))
    except ValueError:
        raise UserError(f"bad seed list {value!r}: {item!r} is not a seed or a range A-B") from None
    if bounds[0] > bounds[1]:
        raise UserError(f"bad seed list {value!r}: range {item!r} is empty")
    return range(bounds[0], bounds[1] + 1)


def _check_keys(values: dict[str, Any]) -> None:
    """Unknown keys (an old spec key with its replacement) and missing required keys are errors."""
    unknown = sorted(values.keys() - set(GRID_KEYS))
    if unknown:
        renamed = [f"{key} is now {_OLD_SPEC_KEYS[key]}" for key in unknown if key in _OLD_SPEC_KEYS]
        hint = f" ({'; '.join(renamed)}: a spec is a grid of one env, strategy and threshold)" if renamed else ""
        raise UserError(f"unknown keys {unknown}{hint}; known: {', '.join(GRID_KEYS)}")
    missing = [key for key in REQUIRED_KEYS if values.get(key) is None]
    if missing:
        raise UserError(f"the grid needs {', '.join(missing)} (flags {', '.join('--' + key for key in missing)})")


def _names(key: str, value: str | Sequence[str]) -> tuple[str, ...]:
    """A name, comma-separated names or a list of names, non-empty and without repeats."""
    names = [name.strip() for name in value.split(",")] if isinstance(value, str) else value
    if (
        not isinstance(names, list)
        or not names
        or not all(isinstance(name, str) and name for name in names)
        or len(set(names)) != len(names)
    ):
        raise UserError(f"bad {key} {value!r}: give a name or distinct names")
    return tuple(names)


def _numbers(key: str, value: Any) -> tuple[float, ...]:
    """A number, comma-separated numbers or a list of numbers, without repeats (each threshold is checked
    where every one is: :meth:`RunSpec.build`)."""
    items = value.split(",") if isinstance(value, str) else value if isinstance(value, list) else [value]
    try:
        numbers = tuple(float(item) for item in items if not isinstance(item, bool))
    except (TypeError, ValueError):
        numbers = ()
    if not numbers or len(numbers) != len(items) or len(set(numbers)) != len(numbers):
        raise UserError(f"bad {key} {value!r}: give a number or distinct numbers")
    return numbers


def _budget(timesteps: Any, threshold: float) -> Any:
    """The budget of the runs at ``threshold``: ``timesteps`` itself, or its value for that threshold."""
    if not isinstance(timesteps, dict):
        return timesteps
    budgets = {}
    for key, value in timesteps.items():
        try:
            budgets[float(key)] = value
        except ValueError:
            raise UserError(f"timesteps: {key!r} is not a threshold") from None
    if threshold not in budgets:
        raise UserError(f"timesteps: no budget for threshold {threshold:g} (budgets for: {', '.join(timesteps)})")
    return budgets[threshold]


def _level(values: dict[str, Any]) -> float:
    level = values.get("success_level", DEFAULT_LEVEL)
    if isinstance(level, bool) or not isinstance(level, (int, float)) or not 0 < level <= 1:
        raise UserError(f"success_level must be in (0, 1], got {level!r}")
    return level


def _default_threshold(env_id: str) -> float:
    from baselines.agent.envs import task_spec  # imports the simulator

    return task_spec(env_id).distance_threshold


def _has_orientation(env_id: str) -> bool:
    from baselines.agent.envs import task_spec

    return task_spec(env_id).has_orientation
