"""Success thresholds: named precision presets and the validation every threshold goes through."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass


@dataclass(frozen=True)
class Precision:
    """A pair of success thresholds: distance in metres, rotation in radians."""

    distance: float
    rotation: float


#: Named presets, loosest first. ``standard`` is panda-gym's 5 cm.
PRECISION_PRESETS: dict[str, Precision] = {
    "standard": Precision(distance=0.05, rotation=0.3),
    "tight": Precision(distance=0.02, rotation=0.2),
    "precise": Precision(distance=0.01, rotation=0.1),
    "ultra": Precision(distance=0.005, rotation=0.05),
}


#: The distance thresholds of a precision curve (``ppb eval``'s default): every preset's, loosest first.
PRESET_DISTANCES: tuple[float, ...] = tuple(preset.distance for preset in PRECISION_PRESETS.values())


def positive_number_problem(value: object) -> str | None:
    """What keeps ``value`` from being a threshold (a positive finite number, not a bool), as the end of a
    sentence ("must be ..."), or ``None`` if it is one. Every threshold check calls this, through
    :func:`validate_positive` or a wrapper that adds its own context and error type."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return f"must be a positive number, got {value!r}"
    if not math.isfinite(value) or value <= 0:
        return f"must be positive and finite, got {float(value)!r}"
    return None


def validate_positive(name: str, value: object) -> float:
    """``value`` as a float if it is a positive finite number, else a ``ValueError`` naming ``name``."""
    problem = positive_number_problem(value)
    if problem is not None:
        raise ValueError(f"{name} {problem}")
    return float(value)


def validate_thresholds(name: str, values: Iterable[object], *, distinct: bool = False) -> tuple[float, ...]:
    """A non-empty list of thresholds (each as :func:`validate_positive` checks it; ``distinct``: no repeats),
    else a ``ValueError`` naming ``name``."""
    values = list(values)
    if not values:
        raise ValueError(f"{name} must list at least one threshold")
    thresholds = tuple(validate_positive(f"{name}[{index}]", value) for index, value in enumerate(values))
    if distinct and len(set(thresholds)) != len(thresholds):
        raise ValueError(f"{name} must not repeat a threshold, got {values}")
    return thresholds


def resolve_thresholds(
    default: Precision,
    precision: str | None = None,
    distance_threshold: float | None = None,
    rotation_threshold: float | None = None,
) -> Precision:
    """Thresholds from a task default, overridden by a preset name, overridden in turn by explicit values."""
    resolved = default
    if precision is not None:
        if precision not in PRECISION_PRESETS:
            known = ", ".join(PRECISION_PRESETS)
            raise ValueError(f"unknown precision preset {precision!r}; known presets: {known}")
        resolved = PRECISION_PRESETS[precision]
    distance = resolved.distance if distance_threshold is None else distance_threshold
    rotation = resolved.rotation if rotation_threshold is None else rotation_threshold
    return Precision(
        distance=validate_positive("distance_threshold", distance),
        rotation=validate_positive("rotation_threshold", rotation),
    )
