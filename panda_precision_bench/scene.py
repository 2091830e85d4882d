"""Assembling a task's world: the shared table scene, the Panda at its base, and the task's objects."""

from __future__ import annotations

import mujoco

from panda_precision_bench.assets import SCENE_XML
from panda_precision_bench.robot import ROBOT_BASE_POSITION, ROBOT_PREFIX, build_panda_spec
from panda_precision_bench.tasks.base import Task


def build_scene_spec(task: Task, physics_timestep: float) -> mujoco.MjSpec:
    """The scene spec with the Panda attached at :data:`ROBOT_BASE_POSITION` and the task's bodies added."""
    spec = mujoco.MjSpec.from_file(str(SCENE_XML))
    spec.option.timestep = physics_timestep
    frame = spec.worldbody.add_frame(pos=list(ROBOT_BASE_POSITION))
    robot = build_panda_spec()
    frame.attach_body(robot.body("panda_link0"), ROBOT_PREFIX, "")
    task.build_scene(spec)
    return spec


def build_scene(task: Task, physics_timestep: float = 0.002) -> mujoco.MjModel:
    """Compile the scene of ``task``."""
    return build_scene_spec(task, physics_timestep).compile()
