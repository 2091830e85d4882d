"""Assembling a task's world: the shared table scene, the Panda at its base, and the task's objects."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco

from panda_precision_bench.assets import SCENE_XML
from panda_precision_bench.robot import ROBOT_BASE_POSITION, ROBOT_PREFIX, build_panda_spec
from panda_precision_bench.tasks.base import Task

#: Robot bodies that never reach the table top with the TCP inside the controller's workspace (the shoulder
#: and upper arm stay above z = 0.1 m: ``tests/test_controller.py`` measures it). Their contacts with the
#: table, and every robot contact with the floor under the table, are excluded: MuJoCo would otherwise test
#: those mesh pairs at every substep, about 40 us of the 290 us an env step of physics takes.
ROBOT_BODIES_ABOVE_THE_TABLE = ("panda_link1", "panda_link2", "panda_link3")
#: The physics timestep in seconds, as the scene file states it (2 ms): the default of every scene built here.
PHYSICS_TIMESTEP = float(ET.parse(SCENE_XML).getroot().find("option").get("timestep"))


def build_scene_spec(task: Task, physics_timestep: float = PHYSICS_TIMESTEP) -> mujoco.MjSpec:
    """The scene spec with the Panda attached at :data:`ROBOT_BASE_POSITION` and the task's bodies added."""
    spec = mujoco.MjSpec.from_file(str(SCENE_XML))
    spec.option.timestep = physics_timestep
    frame = spec.worldbody.add_frame(pos=list(ROBOT_BASE_POSITION))
    robot = build_panda_spec()
    frame.attach_body(robot.body("panda_link0"), ROBOT_PREFIX, "")
    for body in spec.bodies:
        if body.name.startswith(ROBOT_PREFIX):
            spec.add_exclude(bodyname1="world", bodyname2=body.name)  # the floor
    for name in ROBOT_BODIES_ABOVE_THE_TABLE:
        spec.add_exclude(bodyname1="table", bodyname2=ROBOT_PREFIX + name)
    task.build_scene(spec)
    return spec


def build_scene(task: Task, physics_timestep: float = PHYSICS_TIMESTEP) -> mujoco.MjModel:
    """Compile the scene of ``task``."""
    return build_scene_spec(task, physics_timestep).compile()
