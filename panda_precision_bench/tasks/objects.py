"""Scene pieces shared by the tasks: free rigid objects and transparent goal markers."""

from __future__ import annotations

import mujoco
import numpy as np

from panda_precision_bench.goals import canonical_quaternion

#: Size of the state of one object in the observation: position, quaternion, linear and angular velocity.
OBJECT_STATE_SIZE = 13
CUBE_HALF_SIZE = 0.02
# Plastic on wood-like table; the fingertip pads have their own, higher friction (see robot.py).
OBJECT_FRICTION = (0.8, 0.005, 0.0001)
#: Colour (RGBA) of the object of the one-object tasks (cube or puck).
CUBE_RGBA = (0.1, 0.35, 0.9, 1.0)
#: Opacity of a goal marker.
GHOST_ALPHA = 0.3


def ghost_rgba(rgba: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    """The colour of an object's goal marker: the object's colour, mostly transparent."""
    return (*rgba[:3], GHOST_ALPHA)


def add_free_box(
    spec: mujoco.MjSpec,
    name: str,
    half_size: float = CUBE_HALF_SIZE,
    rgba: tuple[float, float, float, float] = CUBE_RGBA,
    mass: float = 0.1,
) -> mujoco.MjsBody:
    """A free cube ``name`` (geom ``name``), 100 g by default."""
    body = spec.worldbody.add_body(name=name, pos=[0.0, 0.0, half_size])
    body.add_freejoint(name=f"{name}_joint")
    body.add_geom(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[half_size] * 3,
        rgba=list(rgba),
        mass=mass,
        friction=list(OBJECT_FRICTION),
        condim=4,
    )
    return body


#: Colours of the tiles that tell a cube's faces apart, for the faces +x, -x, +y, -y, +z, -z.
FACE_TILE_RGB = (
    (0.9, 0.1, 0.1),
    (0.1, 0.7, 0.2),
    (0.95, 0.8, 0.1),
    (0.6, 0.2, 0.8),
    (1.0, 1.0, 1.0),
    (0.1, 0.1, 0.1),
)


def add_face_tiles(
    body: mujoco.MjsBody,
    faces: range | tuple[int, ...] = range(6),
    alpha: float = 1.0,
    half_size: float = CUBE_HALF_SIZE,
) -> None:
    """Thin coloured tiles on faces of the cube ``body`` (indices into :data:`FACE_TILE_RGB`), so that
    renders show its orientation. They are massless and never collide: they change nothing physical."""
    for face in faces:
        axis, sign = face // 2, 1.0 if face % 2 == 0 else -1.0
        size, pos = [0.6 * half_size] * 3, [0.0, 0.0, 0.0]
        size[axis], pos[axis] = 0.0005, sign * (half_size + 0.0005)
        body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=size,
            pos=pos,
            rgba=[*FACE_TILE_RGB[face], alpha],
            contype=0,
            conaffinity=0,
            density=0.0,
        )


def goal_marker_name(index: int) -> str:
    """Name of the marker body of the ``index``-th goal position."""
    return f"goal_{index}"


def add_goal_marker(
    spec: mujoco.MjSpec,
    index: int,
    geom_type: mujoco.mjtGeom,
    size: list[float],
    rgba: tuple[float, float, float, float],
) -> mujoco.MjsBody:
    """A mocap body that shows the ``index``-th goal position as a transparent ghost; it never collides."""
    body = spec.worldbody.add_body(name=goal_marker_name(index), mocap=True)
    body.add_geom(type=geom_type, size=size, rgba=list(rgba), contype=0, conaffinity=0, group=2)
    return body


class FreeBody:
    """State access to a body with a free joint in a compiled model."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, name: str) -> None:
        self.data = data
        self.body_id = model.body(name).id
        joint = model.joint(f"{name}_joint")
        qpos, dof = int(joint.qposadr[0]), int(joint.dofadr[0])
        self._qpos, self._position = slice(qpos, qpos + 7), slice(qpos, qpos + 3)
        self._qvel = slice(dof, dof + 6)
        self._linear_velocity, self._angular_velocity = slice(dof, dof + 3), slice(dof + 3, dof + 6)

    @property
    def position(self) -> np.ndarray:
        """Position of the body's frame (m, shape (3,)), a view of ``qpos``."""
        return self.data.qpos[self._position]

    @property
    def quaternion(self) -> np.ndarray:
        """Orientation ``(w, x, y, z)`` with ``w >= 0``."""
        return canonical_quaternion(self.data.qpos[self._qpos][3:])

    def set_pose(self, position: np.ndarray, quaternion: np.ndarray = (1.0, 0.0, 0.0, 0.0)) -> None:
        """Place the body at rest."""
        self.data.qpos[self._qpos] = np.concatenate([position, quaternion])
        self.data.qvel[self._qvel] = 0.0

    def state(self) -> np.ndarray:
        """Position, quaternion, world linear velocity and world angular velocity (13 values)."""
        data = self.data
        # A free joint's angular velocity is expressed in the body frame; report it in the world frame.
        angular = data.xmat[self.body_id].reshape(3, 3) @ data.qvel[self._angular_velocity]
        # One concatenate, not four writes into an empty array: each NumPy call costs 2-4 us in a step.
        state = np.concatenate((data.qpos[self._qpos], data.qvel[self._linear_velocity], angular))
        if state[3] < 0:  # canonical_quaternion's w >= 0, written in place (a step's hot path)
            state[3:7] = -state[3:7]
        return state
