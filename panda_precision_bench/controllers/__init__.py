"""Controllers that turn end-effector commands into joint targets."""

from panda_precision_bench.controllers.ee_controller import (
    DEFAULT_WORKSPACE,
    EndEffectorController,
    Workspace,
)

__all__ = ["DEFAULT_WORKSPACE", "EndEffectorController", "Workspace"]
