"""The task table: every environment id with its task, dimensions, default thresholds and episode length.

This table is the one source of these facts: registration with gymnasium, ``ppb envs``, the tests and the
README table are all generated from it. Each entry also names the task's scripted oracle
(:mod:`panda_precision_bench.scripted`).
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym

from panda_precision_bench.arm import ArmLayout
from panda_precision_bench.precision import PRECISION_PRESETS, Precision
from panda_precision_bench.tasks import (
    FlipTask,
    PickAndPlaceRotateTask,
    PickAndPlaceTask,
    PushAndBalanceTask,
    PushAndRotateTask,
    PushTask,
    ReachTask,
    SlideTask,
    StackTask,
    Task,
)
from panda_precision_bench.tasks.objects import OBJECT_STATE_SIZE

ENTRY_POINT = "panda_precision_bench.env:PandaGoalEnv"


@dataclass(frozen=True)
class TaskSpec:
    """One registered environment. Dimensions are those of the task's default gripper and yaw settings.
    ``oracle`` names the class of the task's scripted policy as ``"module:attribute"`` (``None``: the task has
    none); :func:`panda_precision_bench.scripted.oracle_class` imports it on first use.

    The oracle is named, as gymnasium names an env's entry point (:data:`ENTRY_POINT`), rather than imported:
    the oracles read the env, which reads this table, so importing them here would make the three one cycle.
    Oracles that registered themselves would break the cycle too, but the table would then be complete only
    once every oracle module had been imported, and what ``ppb envs`` or a test saw would depend on what ran
    before it; named here, the table stays the one place that says which task has which oracle."""

    env_id: str
    task_class: type[Task]
    max_episode_steps: int
    n_objects: int
    description: str
    default_precision: Precision = PRECISION_PRESETS["standard"]
    oracle: str | None = None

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
    def arm_layout(self) -> ArmLayout:
        """The action and robot-observation layout of the task's default gripper and yaw settings."""
        return ArmLayout(self.task_class.block_gripper_default, self.task_class.ee_yaw_control_default)

    @property
    def action_dim(self) -> int:
        return self.arm_layout.action_size

    @property
    def obs_dim(self) -> int:
        return self.arm_layout.observation_size + self.n_objects * OBJECT_STATE_SIZE


TASKS: dict[str, TaskSpec] = {
    spec.env_id: spec
    for spec in (
        TaskSpec(
            "PandaReach-v0",
            ReachTask,
            50,
            0,
            "move the TCP to a point above the table (sanity task)",
            oracle="panda_precision_bench.scripted.reach:ReachOracle",
        ),
        TaskSpec(
            "PandaPush-v0",
            PushTask,
            50,
            1,
            "push a 4 cm cube to a goal on the table, gripper closed",
            oracle="panda_precision_bench.scripted.push:PushOracle",
        ),
        TaskSpec(
            "PandaPickAndPlace-v0",
            PickAndPlaceTask,
            50,
            1,
            "grasp a 4 cm cube, bring it to a goal on the table or in the air",
            oracle="panda_precision_bench.scripted.pick:PickAndPlaceOracle",
        ),
        TaskSpec(
            "PandaStack-v0",
            StackTask,
            100,
            2,
            "stack a green cube on a red one at a spot on the table",
            oracle="panda_precision_bench.scripted.stack:StackOracle",
        ),
        TaskSpec(
            "PandaPickAndPlaceRotate-v0",
            PickAndPlaceRotateTask,
            50,
            1,
            "pick and place a cube at a goal position and yaw, hand yaw controlled",
            oracle="panda_precision_bench.scripted.pick:PickAndPlaceRotateOracle",
        ),
        # 100 steps: the oracle strikes by step 25 and the puck glides for up to 2 s (50 steps); its first
        # success (5 cm) comes at step 60 (median), 67 (90th percentile).
        TaskSpec(
            "PandaSlide-v0",
            SlideTask,
            100,
            1,
            "strike a puck over a slippery table to rest at a goal beyond reach, gripper closed",
            oracle="panda_precision_bench.scripted.slide:SlideOracle",
        ),
        # 250 steps: the pads' flat edge aligns the pushed face with itself, so a push turns the cube only about
        # 3-7 rad per metre; the oracle's first success (5 cm, seeds 0-99) comes at step 42 (median), 114 (90th
        # percentile), 212 at most, within the limit with room to spare.
        TaskSpec(
            "PandaPushAndRotate-v0",
            PushAndRotateTask,
            250,
            1,
            "push a 4 cm cube to a goal position and yaw on the table, gripper closed",
            oracle="panda_precision_bench.scripted.push_and_rotate:PushAndRotateOracle",
        ),
        # 100 steps: the oracle reaches the goal at step 48 (median), 87 (90th percentile), then holds it there.
        TaskSpec(
            "PandaPushAndBalance-v0",
            PushAndBalanceTask,
            100,
            1,
            "push a 4 cm cube up a 45 degree slope to a goal on it and hold it there, gripper closed",
            oracle="panda_precision_bench.scripted.push_and_balance:PushAndBalanceOracle",
        ),
        # 300 steps: up to two tips, then PushAndRotate's pushing; the oracle's first success (5 cm, seeds 0-99)
        # comes at step 62 (median), 139 (90th percentile), 202 at most. 250 steps keep 98% at 5 cm but tight
        # poses need the rest: 92% at 1 cm and 75% at 5 mm, against 95% and 83% with 300.
        TaskSpec(
            "PandaFlip-v0",
            FlipTask,
            300,
            1,
            "tip a cube with coloured faces over to a goal face up, position and yaw",
            oracle="panda_precision_bench.scripted.flip:FlipOracle",
        ),
    )
}


def spec_of_task(task_class: type[Task]) -> TaskSpec | None:
    """The registered spec whose task is exactly ``task_class`` (subclasses do not count), or ``None``."""
    return next((spec for spec in TASKS.values() if spec.task_class is task_class), None)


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
