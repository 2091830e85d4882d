"""Goal geometry: how achieved and desired goals are compared, vectorised over any leading batch axes.

A goal is a flat vector: ``n_positions`` 3-d positions (one per object), optionally followed by one unit
quaternion ``(w, x, y, z)``. Success needs *every* position within the distance threshold and, where there is
an orientation, the rotation angle between achieved and desired orientation within the rotation threshold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def quaternion_angle(q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Geodesic angle (radians, float64, in [0, pi]) between the rotations of quaternions ``(w, x, y, z)``,
    over the last axis.

    Computed in float64 from the relative rotation ``r = conj(q1) q2`` as ``2 atan2(|r_xyz|, |r_w|)``:
    sign-safe (``q`` and ``-q`` give 0), independent of the quaternions' norms (float32 observations are
    unit only to about 1e-7, which ``2 acos(|<q1, q2>|)`` turns into angles up to 7e-4 rad), and exactly 0 for
    a quaternion against itself, since every term of ``r_xyz`` then cancels exactly. So an achieved goal
    compared with itself succeeds at any rotation threshold.
    """
    q1 = np.asarray(q1, dtype=np.float64)
    q2 = np.asarray(q2, dtype=np.float64)
    if (
        q1.ndim == 1 and q2.ndim == 1
    ):  # the per-step case, in Python floats: the same operations, a tenth of the time
        return _quaternion_angle_single(q1.tolist(), q2.tolist())
    w1, v1 = q1[..., :1], q1[..., 1:]
    w2, v2 = q2[..., :1], q2[..., 1:]
    relative_w = np.abs(np.sum(q1 * q2, axis=-1))
    relative_xyz = w1 * v2 - w2 * v1 - np.cross(v1, v2)
    return 2.0 * np.arctan2(np.sqrt(np.square(relative_xyz).sum(axis=-1)), relative_w)


def _quaternion_angle_single(q1: list[float], q2: list[float]) -> np.float64:
    """:func:`quaternion_angle` of one pair, to the same bits: NumPy sums 3 or 4 terms left to right as here,
    and the last step stays NumPy's ``arctan2`` (``math.atan2`` differs from it in the last bit for about 0.6%
    of angles)."""
    w1, x1, y1, z1 = q1
    w2, x2, y2, z2 = q2
    relative_w = abs(w1 * w2 + x1 * x2 + y1 * y2 + z1 * z2)
    relative_x = w1 * x2 - w2 * x1 - (y1 * z2 - z1 * y2)
    relative_y = w1 * y2 - w2 * y1 - (z1 * x2 - x1 * z2)
    relative_z = w1 * z2 - w2 * z1 - (x1 * y2 - y1 * x2)
    norm_xyz = math.sqrt(relative_x * relative_x + relative_y * relative_y + relative_z * relative_z)
    return 2.0 * np.arctan2(norm_xyz, relative_w)


def wrap_angle(angle: float) -> float:
    """``angle`` (radians) wrapped into [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def canonical_quaternion(quaternion: np.ndarray) -> np.ndarray:
    """The same unit quaternion with ``w >= 0``, so that each rotation is observed with one sign."""
    quaternion = np.asarray(quaternion, dtype=float)
    if quaternion.ndim == 1:  # the per-step case, without np.where's overhead
        return -quaternion if quaternion[0] < 0 else quaternion.copy()
    return np.where(quaternion[..., :1] < 0, -quaternion, quaternion)


def yaw_quaternion(yaw: float) -> np.ndarray:
    """Unit quaternion ``(w, x, y, z)`` of a rotation by ``yaw`` about the vertical."""
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def quaternion_yaw(quaternion: np.ndarray) -> float:
    """Heading of the body x axis of the rotation ``quaternion`` ``(w, x, y, z)`` in the horizontal plane."""
    w, x, y, z = quaternion
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


@dataclass(frozen=True)
class GoalLayout:
    """Shape of a task's goal vector and the distances that decide success."""

    n_positions: int = 1
    has_orientation: bool = False

    @property
    def size(self) -> int:
        return 3 * self.n_positions + (4 if self.has_orientation else 0)

    @classmethod
    def for_size(cls, size: int) -> GoalLayout:
        """The layout of a goal vector of ``size`` entries (unique: positions come in threes, an orientation
        adds 4); ``ValueError`` for a size no layout has."""
        has_orientation = size % 3 == 1
        n_positions = (size - 4) // 3 if has_orientation else size // 3
        if size % 3 == 2 or n_positions < 1:
            raise ValueError(f"no goal layout has {size} entries (3 per position, plus 4 for an orientation)")
        return cls(n_positions, has_orientation)

    def position_distance(self, achieved: np.ndarray, desired: np.ndarray) -> np.ndarray:
        """Largest Euclidean distance over the goal's positions (each object must be within threshold)."""
        n = 3 * self.n_positions
        if self.n_positions == 1:  # the same values without the reshape and the max over one position
            if not self.has_orientation:  # nor the slices
                return np.sqrt(np.square(achieved - desired).sum(axis=-1))
            return np.sqrt(np.square(achieved[..., :3] - desired[..., :3]).sum(axis=-1))
        shape = achieved.shape[:-1] + (self.n_positions, 3)
        difference = (achieved[..., :n] - desired[..., :n]).reshape(shape)
        return np.sqrt(np.square(difference).sum(axis=-1)).max(axis=-1)

    def rotation_angle(self, achieved: np.ndarray, desired: np.ndarray) -> np.ndarray | None:
        """Geodesic angle between achieved and desired orientation, ``None`` for position-only goals."""
        if not self.has_orientation:
            return None
        return quaternion_angle(achieved[..., -4:], desired[..., -4:])

    def is_success(
        self,
        achieved: np.ndarray,
        desired: np.ndarray,
        distance_threshold: float,
        rotation_threshold: float | None,
    ) -> np.ndarray:
        """Boolean success over the leading axes."""
        distance = self.position_distance(achieved, desired)
        return self.within(
            distance, self.rotation_angle(achieved, desired), distance_threshold, rotation_threshold
        )

    @staticmethod
    def within(
        distance: np.ndarray,
        angle: np.ndarray | None,
        distance_threshold: float,
        rotation_threshold: float | None,
    ) -> np.ndarray:
        """Success from precomputed distance and angle (``None`` for position-only goals)."""
        success = distance <= distance_threshold
        if angle is not None:
            success = success & (angle <= rotation_threshold)
        return success
