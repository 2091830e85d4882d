"""The Franka Panda: its MuJoCo model, built from example-robot-data's URDF, and access to its state.

The URDF gives kinematics, inertias, joint ranges and effort/velocity limits. Everything MuJoCo needs beyond
that is added here, in one place, with the reason for each value:

* servos on the seven arm joints that track a joint trajectory within each control period: the setpoint
  ramps at the commanded joint velocity (MuJoCo integrator dynamics, ``ctrl`` = velocity, ``act`` =
  setpoint) and the damping acts on the velocity error, not the velocity, so that a moving arm does not lag
  its setpoint; stiffness close to Franka's joint impedance controller and force limits equal to the URDF
  efforts (87 N m for joints 1-4, 12 N m for joints 5-7);
* gravity compensation on every robot body (``gravcomp=1``), so that a still arm holds its pose to well
  under a millimetre instead of sagging under the position servo;
* joint armature and damping, which keep the 2 ms explicit-contact simulation stable;
* one position actuator driving both fingers, coupled by the URDF ``mimic`` (compiled to a stiff equality),
  with a 70 N force limit (the Franka Hand's continuous grasp force) and high-friction fingertip pads, named
  ``<finger>_pad<i>`` so that grasping tasks can make their contacts with objects stiffer
  (:data:`FINGER_GRASP_SOLREF`, :data:`FINGER_GRASP_SOLREFFRICTION`);
* a ``tcp`` site between the fingertips (the URDF's ``panda_hand_tcp`` frame, 10.34 cm below the hand).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import mujoco
import numpy as np

from panda_precision_bench.assets import panda_description_dir

#: Prefix of the robot's element names inside a scene (the robot-only IK model has none).
ROBOT_PREFIX = "robot/"
ARM_JOINTS = tuple(f"panda_joint{i}" for i in range(1, 8))
FINGER_JOINTS = ("panda_finger_joint1", "panda_finger_joint2")
FINGER_BODIES = ("panda_leftfinger", "panda_rightfinger")
TCP_SITE = "tcp"
HAND_BODY = "panda_hand"
FINGER_ACTUATOR = "fingers"

#: Where the robot base stands, in the table frame (as in panda-gym, so that goal ranges compare).
ROBOT_BASE_POSITION = (-0.6, 0.0, 0.0)
#: Arm configuration at reset: the hand points down with the fingers closing along the world y axis.
HOME_ARM_QPOS = np.array([0.0, 0.25, 0.0, -2.2, 0.0, 2.45, np.pi / 4])
#: Largest distance between the fingertips (each finger travels 4 cm).
MAX_FINGER_OPENING = 0.08

# Servo stiffness (N m / rad) and damping (N m s / rad) of the arm actuators. The damping acts on the error
# between the commanded and the measured joint velocity (velocity feed-forward), so it costs no tracking lag;
# kv = kp / 20 settles a stop without ringing, and less damping lets pushes kick objects away.
ARM_KP = np.array([4500.0, 4500.0, 3500.0, 3500.0, 2000.0, 2000.0, 2000.0])
ARM_KV = ARM_KP / 20.0
ARM_ARMATURE = 0.1
ARM_DAMPING = 1.0
# Finger servo: 2000 N/m drives a finger across its 4 cm travel in about 0.1 s; 70 N caps the squeeze.
FINGER_KP = 2000.0
FINGER_KV = 60.0
FINGER_FORCE_LIMIT = 70.0
# Fingertip pads: rubber on plastic, with torsional friction so that a grasped cube does not spin.
FINGER_PAD_FRICTION = (1.5, 0.02, 0.0002)
# Contacts of the pads with a grasped object resolve in 4 ms, twice the 2 ms timestep (the stiffest MuJoCo's
# refsafe allows), instead of MuJoCo's default 20 ms: with 20 ms a closing finger sinks up to 1 cm into a
# cube and a cube carried at full speed creeps out of the grasp (friction is velocity-level, so creep scales
# with the time constant). Grasping tasks set it on explicit pad-object contact pairs; pushing keeps the
# default: stiff pads kick a pushed cube away (the push oracle solves 61% at 2 cm with them, 95% without).
FINGER_GRASP_SOLREF = (0.004, 1.0)
# Their friction, in MuJoCo's direct form (-stiffness, -damping; friction only uses the damping): 800 /s,
# 1.6 times what the 4 ms time constant gives, corrects slip faster: a cube carried at full speed for 2 s
# creeps 1.9 mm at most. The correction per 2 ms step stays below 2 (1.7), where it would start to oscillate.
FINGER_GRASP_SOLREFFRICTION = (-1.0, -800.0)
# The mimic equality resolves in 4 ms too: with the default 20 ms the grip force alone holds the fingers
# 2 cm out of symmetry, so that a grasped cube sits 1 cm off the TCP.
FINGER_COUPLING_SOLREF = (0.004, 1.0)


@dataclass(frozen=True)
class JointLimits:
    """Joint limits read from the URDF (MuJoCo keeps ranges and forces but drops velocities)."""

    velocity: dict[str, float]


@dataclass(frozen=True)
class _Urdf:
    """The URDF as MuJoCo's importer reads it, the joint limits it states, and the mesh files it names (in
    ``meshes/collision``)."""

    text: str
    limits: JointLimits
    mesh_files: tuple[str, ...]


def _read_urdf() -> _Urdf:
    """The URDF, rewritten for MuJoCo's importer: visual ``.dae`` meshes are removed (MuJoCo cannot read
    Collada), so the STL collision meshes are rendered."""
    root_dir = panda_description_dir()
    tree = ET.parse(root_dir / "urdf" / "panda.urdf")
    robot = tree.getroot()
    for link in robot.iter("link"):
        for visual in link.findall("visual"):
            link.remove(visual)
    mesh_files = []
    for mesh in robot.iter("mesh"):
        name = mesh.get("filename").rsplit("/", 1)[-1]
        mesh.set("filename", name)
        mesh_files.append(name)
    velocity = {
        joint.get("name"): float(joint.find("limit").get("velocity"))
        for joint in robot.iter("joint")
        if joint.find("limit") is not None
    }
    mujoco_ext = ET.SubElement(robot, "mujoco")
    ET.SubElement(
        mujoco_ext,
        "compiler",
        meshdir=str(root_dir / "meshes" / "collision"),
        fusestatic="false",
        discardvisual="false",
        balanceinertia="true",
    )
    return _Urdf(
        ET.tostring(robot, encoding="unicode"), JointLimits(velocity=velocity), tuple(dict.fromkeys(mesh_files))
    )


@cache
def _urdf_cached() -> _Urdf:
    return _read_urdf()


def model_source_files() -> dict[str, Path]:
    """The files of example-robot-data that the Panda's models are compiled from, the URDF and the collision
    meshes it names, each by its path inside ``panda_description`` (which does not depend on where the
    package is installed)."""
    root_dir = panda_description_dir()
    names = ["urdf/panda.urdf", *(f"meshes/collision/{name}" for name in _urdf_cached().mesh_files)]
    return {name: root_dir / name for name in names}


def joint_velocity_limits() -> dict[str, float]:
    """Velocity limit (rad/s) of each arm joint, from the URDF."""
    velocity = _urdf_cached().limits.velocity
    return {name: velocity[name] for name in ARM_JOINTS}


def build_panda_spec() -> mujoco.MjSpec:
    """A fresh ``MjSpec`` of the Panda with actuators, gravity compensation, TCP site and contact settings.

    Robot geoms use ``contype=1, conaffinity=0``: they collide with the world and the objects (which have
    ``conaffinity=1``) but not with each other, which saves most of the collision checks.
    """
    spec = mujoco.MjSpec.from_string(_urdf_cached().text)
    for body in spec.bodies:
        if body.name.startswith("panda_"):
            body.gravcomp = 1.0
        for geom in body.geoms:
            geom.contype, geom.conaffinity = 1, 0
            geom.rgba = [0.95, 0.95, 0.95, 1.0] if "finger" not in body.name else [0.25, 0.25, 0.25, 1.0]
            geom.group = 1
    for name in FINGER_BODIES:
        for index, geom in enumerate(spec.body(name).geoms):
            geom.name = f"{name}_pad{index}"
            geom.friction = FINGER_PAD_FRICTION
            geom.condim = 4
            geom.priority = 1  # the pad's friction wins over the object's
    velocity_limits = _urdf_cached().limits.velocity
    for index, name in enumerate(ARM_JOINTS):
        joint = spec.joint(name)
        joint.armature = ARM_ARMATURE
        joint.damping = [ARM_DAMPING, 0.0, 0.0]
        # force = kp (act - q) - kv qdot with act' = ctrl: the setpoint act ramps at the commanded velocity
        # ctrl; PandaRobot.track offsets it by kv / kp * ctrl, which turns -kv qdot into kv (ctrl - qdot).
        actuator = spec.add_actuator(name=f"actuator{index + 1}", target=name)
        actuator.trntype = mujoco.mjtTrn.mjTRN_JOINT
        actuator.dyntype = mujoco.mjtDyn.mjDYN_INTEGRATOR
        actuator.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        actuator.gainprm = [ARM_KP[index]] + [0.0] * 9
        actuator.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        actuator.biasprm = [0.0, -ARM_KP[index], -ARM_KV[index]] + [0.0] * 7
        actuator.actearly = True  # the force of a substep uses the setpoint at its end
        actuator.actlimited = mujoco.mjtLimited.mjLIMITED_TRUE
        actuator.actrange = joint.range
        limit = velocity_limits[name]
        actuator.ctrlrange = [-limit, limit]
        actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        actuator.forcerange = joint.actfrcrange
        actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    for name in FINGER_JOINTS:
        spec.joint(name).armature = 0.01
    for equality in spec.equalities:  # the finger mimic is the URDF's only equality
        equality.solref = FINGER_COUPLING_SOLREF
    fingers = spec.add_actuator(name=FINGER_ACTUATOR, target=FINGER_JOINTS[0])
    fingers.trntype = mujoco.mjtTrn.mjTRN_JOINT
    fingers.set_to_position(kp=FINGER_KP, kv=FINGER_KV)
    fingers.ctrlrange = [0.0, MAX_FINGER_OPENING / 2]
    fingers.forcerange = [-FINGER_FORCE_LIMIT, FINGER_FORCE_LIMIT]
    fingers.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    fingers.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    spec.body("panda_hand_tcp").add_site(name=TCP_SITE, size=[0.005, 0, 0], rgba=[1, 0, 0, 0.0], group=3)
    return spec


@cache
def build_ik_model() -> mujoco.MjModel:
    """The arm alone, for inverse kinematics: no objects and no fingers (the TCP hangs off the hand), which
    keeps the IK problem to the seven arm joints. The base stands where it stands in the scenes, so that
    IK targets are world positions."""
    spec = build_panda_spec()
    spec.body("panda_link0").pos = ROBOT_BASE_POSITION
    for name in FINGER_BODIES:
        spec.delete(spec.body(name))
    return spec.compile()


def _index(ids: np.ndarray) -> slice | np.ndarray:
    """``ids`` as a slice where they are consecutive (the robot's joints and actuators are, in every scene
    built here), else as an index array: a slice reads a view and writes without fancy indexing, at a third
    of the cost, which a step's several state accesses add up to."""
    ids = np.asarray(ids)
    if len(ids) and np.array_equal(ids, np.arange(ids[0], ids[0] + len(ids))):
        return slice(int(ids[0]), int(ids[0]) + len(ids))
    return ids.copy()


class PandaRobot:
    """Reads and commands the Panda inside a compiled scene.

    Args:
        model: the compiled scene containing the Panda.
        data: its data.
        prefix: prefix of the robot's names in ``model`` (see :func:`panda_precision_bench.scene.build_scene`).
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, prefix: str = ROBOT_PREFIX) -> None:
        self.model, self.data = model, data
        arm_ids = [model.joint(prefix + name).id for name in ARM_JOINTS]
        finger_ids = [model.joint(prefix + name).id for name in FINGER_JOINTS]
        self.arm_qpos_adr = _index(model.jnt_qposadr[arm_ids])
        self.arm_dof_adr = _index(model.jnt_dofadr[arm_ids])
        self.finger_qpos_adr = _index(model.jnt_qposadr[finger_ids])
        self.finger_dof_adr = _index(model.jnt_dofadr[finger_ids])
        actuator_ids = np.array([model.actuator(f"{prefix}actuator{i + 1}").id for i in range(7)])
        self.arm_actuators = _index(actuator_ids)
        self.arm_setpoint_adr = _index(model.actuator_actadr[actuator_ids])
        self._feed_forward = ARM_KV / ARM_KP
        self.finger_actuator = model.actuator(prefix + FINGER_ACTUATOR).id
        self.tcp_site = model.site(prefix + TCP_SITE).id
        self._velocity_buffer = np.zeros(6)

    def reset(self, arm_qpos: np.ndarray = HOME_ARM_QPOS, finger_opening: float = MAX_FINGER_OPENING) -> None:
        """Put the robot at rest at ``arm_qpos`` with the fingers ``finger_opening`` apart."""
        self.data.qpos[self.arm_qpos_adr] = arm_qpos
        self.data.qpos[self.finger_qpos_adr] = finger_opening / 2
        self.data.qvel[self.arm_dof_adr] = 0.0
        self.data.qvel[self.finger_dof_adr] = 0.0
        self.command(arm_qpos, finger_opening)

    def command(self, arm_qpos: np.ndarray, finger_opening: float) -> None:
        """Hold the arm at ``arm_qpos`` (radians) and drive the fingers ``finger_opening`` (metres) apart."""
        self.track(arm_qpos, np.zeros(7), finger_opening)

    def track(self, arm_qpos: np.ndarray, arm_velocity: np.ndarray, finger_opening: float) -> None:
        """Move the arm servo setpoints from ``arm_qpos`` at ``arm_velocity`` (rad/s, held until the next
        call) and drive the fingers ``finger_opening`` (metres) apart.

        The stored setpoint leads by ``kv / kp * arm_velocity``: with it the servo's damping acts on the
        velocity error, so a joint moving at the commanded velocity feels no drag and follows the ramp.
        """
        self.data.act[self.arm_setpoint_adr] = arm_qpos + self._feed_forward * arm_velocity
        self.data.ctrl[self.arm_actuators] = arm_velocity
        self.data.ctrl[self.finger_actuator] = finger_opening / 2

    @property
    def arm_setpoint(self) -> np.ndarray:
        """Current position setpoints of the arm servos (radians), feed-forward lead included."""
        return self.data.act[self.arm_setpoint_adr]

    @property
    def arm_qpos(self) -> np.ndarray:
        """Arm joint positions (radians, shape (7,)), a copy."""
        return self.data.qpos[self.arm_qpos_adr].copy()

    @property
    def finger_opening(self) -> float:
        """Distance between the fingertips, in metres."""
        return float(self.data.qpos[self.finger_qpos_adr].sum())

    @property
    def finger_velocities(self) -> np.ndarray:
        """Velocities of the two finger joints, in m/s (shape (2,))."""
        return self.data.qvel[self.finger_dof_adr]

    @property
    def tcp_position(self) -> np.ndarray:
        return self.data.site_xpos[self.tcp_site]

    @property
    def tcp_rotation(self) -> np.ndarray:
        return self.data.site_xmat[self.tcp_site].reshape(3, 3)

    @property
    def tcp_yaw(self) -> float:
        """Rotation of the downward-pointing hand about the vertical; zero (TCP x axis along world x, fingers
        closing along world y) at :data:`HOME_ARM_QPOS`."""
        rotation = self.tcp_rotation
        return float(np.arctan2(rotation[1, 0], rotation[0, 0]))

    @property
    def tcp_linear_velocity(self) -> np.ndarray:
        """World-frame linear velocity of the TCP."""
        mujoco.mj_objectVelocity(
            self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, self.tcp_site, self._velocity_buffer, 0
        )
        return self._velocity_buffer[3:]
