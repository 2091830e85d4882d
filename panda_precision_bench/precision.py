"""Success thresholds: named precision presets and the validation every threshold goes through."""

from __future__ import annotations

import math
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


def validate_positive(name: str, value: object) -> float:
    """``value`` as a float if it is a positive finite number, else a ``ValueError`` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a positive number, got {value!r}")
    value = float(value)
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be positive and finite, got {value!r}")
    return value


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
