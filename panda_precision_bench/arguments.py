"""argparse types shared by ``ppb`` and the commands that plug into it (``baselines`` imports these; this
package never imports ``baselines``).

Thresholds are checked by :func:`panda_precision_bench.precision.positive_number_problem`, the one rule every
threshold goes through; these wrappers only turn its verdict into an ``argparse.ArgumentTypeError``.
"""

from __future__ import annotations

import argparse

from panda_precision_bench.precision import positive_number_problem, validate_thresholds

__all__ = ["positive_float", "positive_int", "threshold_list"]


def positive_int(text: str) -> int:
    """argparse type: a positive integer."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text}")
    return value


def positive_float(text: str) -> float:
    """argparse type: a positive finite number (a threshold)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}") from None
    problem = positive_number_problem(value)
    if problem is not None:
        raise argparse.ArgumentTypeError(problem)
    return value


def threshold_list(text: str) -> list[float]:
    """argparse type: comma-separated positive finite thresholds, e.g. ``0.05,0.02,0.01``."""
    try:
        values = [float(item) for item in text.split(",") if item.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None
    try:
        return list(validate_thresholds("thresholds", values))
    except ValueError as error:
        raise argparse.ArgumentTypeError(
            f"expected positive comma-separated thresholds, got {text!r}: {error}"
        ) from None
