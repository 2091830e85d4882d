"""The task table: every environment id with its task, dimensions, default thresholds and episode length.

This table is the one source of these facts: registration with gymnasium, ``ppb envs``, the tests and the
README table are all generated from it.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym

from panda_precision_bench.env import action_size, robot_observation_size
from panda_precision_bench.precision import PRECISION_PRESETS, Precision
from panda_precision_bench.tasks import PushTask, ReachTask, Task
from panda_precision_bench.tasks.objects import OBJECT_STATE_SIZE

ENTRY_POINT = "panda_precision_bench.env:PandaGoalEnv"


@dataclass(frozen=True)
class TaskSpec:
    """One registered environment. Dimensions are those of the task's default gripper and yaw settings."""

    env_id: str
    task_class: type[Task]
    max_episode_steps: int
    n_objects: int
    description: str
    default_precision: Precision = PRECISION_PRESETS["standard"]

    @property
    def goal_dim(self) -> int:
        return self.task_class.goal_layout.size

    @property
    def has_orientation(self) -> bool:
        return self.task_class.goal_layout.has_orientation

    @property
    def distance_threshold(self) -> float:
        return self.default_precision.distance

    @property
    def rotation_threshold(self) -> float | None:
        return self.default_precision.rotation if self.has_orientation else None

    @property
    def action_dim(self) -> int:
        return action_size(self.task_class.block_gripper_default, self.task_class.ee_yaw_control_default)

    @property
    def obs_dim(self) -> int:
        robot = robot_observation_size(
            self.task_class.block_gripper_default, self.task_class.ee_yaw_control_default
        )
        return robot + self.n_objects * OBJECT_STATE_SIZE


TASKS: dict[str, TaskSpec] = {
    spec.env_id: spec
    for spec in (
        TaskSpec("PandaReach-v0", ReachTask, 50, 0, "move the TCP to a point above the table (sanity task)"),
        TaskSpec("PandaPush-v0", PushTask, 50, 1, "push a 4 cm cube to a goal on the table, gripper closed"),
    )
}


def get_spec(env_id: str) -> TaskSpec:
    """The spec of ``env_id`` (with or without the ``panda_precision_bench:`` prefix)."""
    env_id = env_id.removeprefix("panda_precision_bench:")
    try:
        return TASKS[env_id]
    except KeyError:
        raise ValueError(f"unknown environment {env_id!r}; known: {', '.join(TASKS)}") from None


def register_envs() -> None:
    """Register every environment of :data:`TASKS` with gymnasium (idempotent)."""
    for spec in TASKS.values():
        if spec.env_id in gym.registry:
            continue
        gym.register(
            id=spec.env_id,
            entry_point=ENTRY_POINT,
            max_episode_steps=spec.max_episode_steps,
            kwargs={"task": spec.env_id},
        )


def table_rows() -> list[dict[str, object]]:
    """The registry as rows, for ``ppb envs`` and the README."""
    return [
        {
            "id": spec.env_id,
            "obs": spec.obs_dim,
            "goal": spec.goal_dim,
            "action": spec.action_dim,
            "distance_threshold": spec.distance_threshold,
            "rotation_threshold": "-" if spec.rotation_threshold is None else spec.rotation_threshold,
            "steps": spec.max_episode_steps,
            "task": spec.description,
        }
        for spec in TASKS.values()
    ]
