"""mink, imported once for the controller, and the one private part of it the controller uses.

* ``import mink`` imports qpsolvers (for ``mink.solve_ik``), which probes every QP solver it knows by importing
  it. Its probes of the JAX-based solvers (jaxopt, qpax) import jax first, 2.6 s, and then fail where those
  solvers are not installed. Where neither is installed, the import here makes jax unimportable for the
  length of that probe alone, so the probe fails at once, as it would have failed anyway: qpsolvers finds
  the same solvers, and ``import panda_precision_bench`` stays free of the learning stack.
* :data:`se3` is mink's compiled SE3 module (``mink.lie._lie_ops_c``), the operations its ``FrameTask`` calls,
  called on one reading of the TCP pose. It is private to mink; mink is pinned (``pyproject.toml``) and
  ``tests/test_controller.py`` checks it against mink's public ``SE3``.
"""

from __future__ import annotations

import importlib.util
import sys

__all__ = ["mink", "se3"]

_JAX_QP_SOLVERS = ("jaxopt", "qpax")


def _import_mink():
    probe_needs_jax = any(importlib.util.find_spec(name) is not None for name in _JAX_QP_SOLVERS)
    if "jax" in sys.modules or probe_needs_jax or "qpsolvers" in sys.modules:
        import mink

        return mink
    sys.modules["jax"] = None  # type: ignore[assignment]  # `import jax` raises ImportError
    try:
        import mink
    finally:
        del sys.modules["jax"]
    return mink


mink = _import_mink()

from mink.lie import _lie_ops_c as se3  # noqa: E402  (after mink, imported above)
