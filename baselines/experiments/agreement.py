"""How closely a rerun of a seed agrees with its committed evidence (``leaderboard reproduce --check``).

Training is deterministic on one machine with one set of packages: a rerun there gives the committed
evaluations to the bit, every episode's outcome and return included. On another CPU the simulation and the
networks round differently (other BLAS kernels, other vector code in XLA); the two runs agree for a while,
then part like two nearby seeds. :data:`TOLERANCE` says how far apart the summaries of two such runs may
be: a rerun outside it points to other dynamics, packages or code, not to rounding.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from baselines.agent.metrics import LearningCurve, steps_to_success

__all__ = ["TOLERANCE", "Agreement", "agreement", "agreement_table", "differing_field", "machine_text"]

#: The largest differences between a rerun on another CPU and the committed seed that still count as a
#: reproduction: max success rate, steps to the success level (in evaluations), and the mean success rate
#: over all evaluations (the area under the learning curve). Once two runs part they differ as two seeds
#: do, so the bounds are about the spread between two seeds of one entry (Reach at 5 mm: mean success
#: within 0.02-0.07 std, steps to 0.9 within 1-5 evaluations). The differences measured are in
#: ``docs/reproducibility.md``.
TOLERANCE = {"max_success": 0.1, "steps_to_level_evaluations": 3, "mean_success": 0.1}


def _curve(evaluations: Sequence[dict[str, Any]]) -> LearningCurve:
    return LearningCurve(
        np.array([e["timesteps"] for e in evaluations], dtype=np.int64),
        np.array([e["success_rate"] for e in evaluations], dtype=float),
    )


def differing_field(a: dict[str, Any], b: dict[str, Any]) -> str | None:
    """The first field in which two evaluations differ (the outcomes, which name each episode, before the rates
    computed from them); ``None`` where they agree to the bit."""
    names = ("timesteps", "outcomes", "success_rate", "final_success_rate", "mean_return")
    return next((name for name in names if a[name] != b[name]), None)


@dataclass(frozen=True)
class Agreement:
    """One seed's committed evaluations (``a``) against its rerun's (``b``), over the steps both cover.

    ``identical_until`` is the last evaluated step up to which every evaluation is the same to the bit
    (``None`` if the first already differs); ``steps_to_level`` are ``None`` where the level is never reached.
    """

    seed: int
    horizon: int
    eval_freq: int
    identical_until: int | None
    bit_identical: bool
    max_success: tuple[float, float]
    mean_success: tuple[float, float]
    steps_to_level: tuple[int | None, int | None]

    def level_gap(self) -> float:
        """The steps-to-level difference in evaluations; a level never reached counts as one evaluation
        past the horizon."""
        a, b = (self.horizon + self.eval_freq if s is None else s for s in self.steps_to_level)
        return abs(a - b) / self.eval_freq

    def outside(self) -> list[str]:
        """The summaries that differ by more than :data:`TOLERANCE` (empty for a reproduction)."""
        gaps = {
            "max_success": abs(self.max_success[0] - self.max_success[1]),
            "steps_to_level_evaluations": self.level_gap(),
            "mean_success": abs(self.mean_success[0] - self.mean_success[1]),
        }
        return [
            f"{name} {gap:.3g} > {TOLERANCE[name]}" for name, gap in gaps.items() if gap > TOLERANCE[name] + 1e-9
        ]


def agreement(
    seed: int, committed: Sequence[dict[str, Any]], rerun: Sequence[dict[str, Any]], eval_freq: int, level: float
) -> Agreement:
    """The :class:`Agreement` of two runs' evaluation records over the steps both evaluated."""
    horizon = min(committed[-1]["timesteps"], rerun[-1]["timesteps"])
    a = [e for e in committed if e["timesteps"] <= horizon]
    b = [e for e in rerun if e["timesteps"] <= horizon]
    if [e["timesteps"] for e in a] != [e["timesteps"] for e in b]:
        raise ValueError(f"seed {seed}: the runs evaluated at different steps")
    identical_until = None
    for x, y in zip(a, b, strict=True):
        if differing_field(x, y) is not None:
            break
        identical_until = x["timesteps"]
    curves = _curve(a), _curve(b)
    return Agreement(
        seed=seed,
        horizon=horizon,
        eval_freq=eval_freq,
        identical_until=identical_until,
        bit_identical=identical_until == horizon,
        max_success=tuple(float(c.success.max()) for c in curves),
        mean_success=tuple(float(c.success.mean()) for c in curves),
        steps_to_level=tuple(steps_to_success(c, level) for c in curves),
    )


def _pair(values: tuple[Any, Any], digits: int = 2) -> str:
    return " / ".join(
        "never" if v is None else (f"{v:.{digits}f}" if isinstance(v, float) else str(v)) for v in values
    )


def agreement_table(agreements: Sequence[Agreement], level: float) -> str:
    """A Markdown table of ``agreements``, committed / rerun in each cell, with each seed's verdict."""
    lines = [
        f"| seed | steps compared | identical to the bit up to | max success | steps to {level:g} "
        "| mean success over evaluations | verdict |",
        "|---|---|---|---|---|---|---|",
    ]
    for a in agreements:
        outside = a.outside()
        verdict = "identical" if a.bit_identical else ("within tolerance" if not outside else "; ".join(outside))
        identical = "none" if a.identical_until is None else str(a.identical_until)
        lines.append(
            f"| {a.seed} | {a.horizon} | {identical} | {_pair(a.max_success)} | {_pair(a.steps_to_level)} "
            f"| {_pair(a.mean_success, 3)} | {verdict} |"
        )
    return "\n".join(lines) + "\n"


def machine_text(hardware: dict[str, Any]) -> str:
    """A run's recorded ``hardware`` in a few words: CPU, its generation and features, BLAS kernel, and the
    settings that change numerics (older records hold the CPU's name only)."""
    parts = [str(hardware.get("cpu", "unknown CPU"))]
    if "cpu_id" in hardware:
        parts.append(f"family/model/stepping {hardware['cpu_id']}")
    if hardware.get("cpu_features"):
        parts.append(" ".join(hardware["cpu_features"]))
    parts += list(
        dict.fromkeys(f"{b['internal_api']} {b['architecture']} kernels" for b in hardware.get("blas", []))
    )
    settings = {
        name: value
        for name, value in hardware.get("threads", {}).items()
        if value and name in ("XLA_FLAGS", "OPENBLAS_CORETYPE")
    }
    parts += [f"{name}={value}" for name, value in settings.items()]
    return ", ".join(parts)
