"""Skills of the closed fingertip pads used as a pusher, shared by the pushing oracles (Push, Slide,
PushAndRotate, PushAndBalance, Flip): the pads' geometry, an approach that passes over the object, and the
:class:`PosePusher` that pushes a cube to a position and yaw.

(``push.py`` is the oracle of PandaPush; this module holds what the pushing oracles have in common.)
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from panda_precision_bench.scripted.common import move_action
from panda_precision_bench.tasks.objects import CUBE_HALF_SIZE

if TYPE_CHECKING:
    from panda_precision_bench.env import PandaGoalEnv

#: Half extent (x, y), around the TCP, of the closed fingertip pads (the robot model's fingertip boxes).
PAD_HALF_EXTENT = np.array([0.00875, 0.0152])
#: Horizontal distance from a stand point within which :func:`approach` comes down and corrects on the way.
SETTLE_RADIUS = 0.01
#: TCP height (m) at which the hand passes over a 4 cm cube (the fingertips clear its top by 4.5 cm).
TRAVEL_HEIGHT = 0.075
#: Horizontal distance (m) from a 4 cm cube's centre within which :func:`approach` lifts over it: its half
#: diagonal and 2.5 cm.
CUBE_KEEP_OUT = CUBE_HALF_SIZE * math.sqrt(2) + 0.025
#: Finger action that keeps the pads closed, where the fingers move.
CLOSE_FINGERS = -1.0


def closed_pads_action(env: PandaGoalEnv, translation: np.ndarray) -> np.ndarray:
    """The full action for ``env``: ``translation`` (dx, dy, dz), the fingers closing where they move (the
    closed pads are the pusher) and no turn where the hand yaw is controlled (it stays where it is)."""
    return env.arm.action(translation, finger=CLOSE_FINGERS, yaw=0.0)


def pad_reach(direction: np.ndarray) -> float:
    """Distance from the TCP to the edge of the closed pads along the horizontal unit ``direction``."""
    return float(np.abs(direction) @ PAD_HALF_EXTENT)


def approach(
    env: PandaGoalEnv,
    stand: np.ndarray,
    obstacle: np.ndarray,
    keep_out: float,
    low: float,
    high: float,
    tolerance: float = 0.004,
) -> np.ndarray | None:
    """Action that brings the TCP to ``stand`` (x, y) at height ``low`` without hitting the object at
    ``obstacle`` (x, y), or ``None`` once it is there.

    The hand travels at ``high`` where its path passes within ``keep_out`` of the obstacle and nearer to it
    than the path's ends (lifting in place first if it is low there), and at ``low`` elsewhere, and comes
    down, at half speed, only above ``stand``.
    """
    hand = env.robot.tcp_position
    to_stand = float(np.linalg.norm(hand[:2] - stand))
    if to_stand <= SETTLE_RADIUS:
        if to_stand <= tolerance and abs(hand[2] - low) <= 0.003:
            return None
        return move_action(env, np.array([*stand, low]), speed=0.5)
    # Sliding along the object (the path no nearer to it than its ends) needs no lift.
    ends = min(float(np.linalg.norm(hand[:2] - obstacle)), float(np.linalg.norm(stand - obstacle)))
    near = _segment_distance(obstacle, hand[:2], stand) < min(keep_out, ends - 0.002)
    if near and hand[2] < high - 0.01:
        return move_action(env, np.array([*hand[:2], high]))
    return move_action(env, np.array([*stand, high if near else low]))


def _segment_distance(point: np.ndarray, start: np.ndarray, end: np.ndarray) -> float:
    segment = end - start
    length2 = float(segment @ segment)
    t = 0.0 if length2 == 0 else float(np.clip((point - start) @ segment / length2, 0.0, 1.0))
    return float(np.linalg.norm(start + t * segment - point))


def _unit(angle: float) -> np.ndarray:
    return np.array([math.cos(angle), math.sin(angle)])


#: Pad corners within this distance (m) of the deepest one along a push count as leading with it.
_LEAD_TOLERANCE = 0.002
_PAD_CORNERS = np.array([[sx, sy] for sx in (-1.0, 1.0) for sy in (-1.0, 1.0)]) * PAD_HALF_EXTENT


def leading_span(normal: np.ndarray, tangent: np.ndarray) -> tuple[float, float, float]:
    """How far the closed pads reach from the TCP against a face with outward ``normal``, and the span,
    along the face's ``tangent`` and relative to the TCP, of the corners that touch it first (one corner, or
    two where a pad edge is nearly parallel to the face)."""
    reach = -_PAD_CORNERS @ normal
    along = _PAD_CORNERS[reach > reach.max() - _LEAD_TOLERANCE] @ tangent
    return float(reach.max()), float(along.min()), float(along.max())


class PosePusher:
    """Pushes a cube resting on one face to a goal position and yaw, with the closed pads as pusher, in
    straight strokes. It keeps the current stroke (direction, TCP end point, steps left) and plan (stand point,
    direction, length, and the cube pose it was made for, re-planned once the cube has moved), and the sign of
    the last turn; nothing else.

    A stroke pushes one side face (the one facing away from the stroke's direction) along a fixed direction
    for a planned length, the pads touching the face at an offset ``e`` from its middle. The pads grip the
    face, so the touched point moves with them and the cube turns in proportion to ``e`` (6 to 12 radians
    per metre of stroke at the largest offset, measured). A stroke goes towards the goal with the offset that
    spreads the yaw error over the distance; when the yaw needs more travel than the distance offers,
    strokes at the largest offset push the cube past the goal (not beyond :attr:`max_cube_x`) and back from
    the other side. A pad edge flush with the face is put wholly to one side of the middle: across it, it
    would hold the yaw. Between strokes the pusher re-plans from the new pose. Like Push's oracle it stops
    once position and yaw are within :attr:`hold_fraction` of the env's thresholds (further strokes would as
    likely spoil the pose as improve it), and starts again beyond them.
    """

    push_height = CUBE_HALF_SIZE
    travel_height = TRAVEL_HEIGHT
    #: Gap, along the stroke, between pads and cube from which a stroke starts.
    standoff = 0.008
    #: Offset over turn per metre of stroke (m^2): 6-12 rad/m measured at the largest offset (theory, with
    #: ``c**2 + a**2`` for half side ``a`` and friction radius ``c``, promises 24).
    turn_radius_sq = 0.0016
    #: Largest offset (m) from the middle of the face, and the offset beyond which a flush pad edge is put
    #: wholly to one side of it.
    max_offset = 0.015
    flush_offset = 0.004
    #: Stroke lengths (m), and the push per step (m): with the hand covering each commanded step, over 50 seeds
    #: at 5 cm and 150 steps, 8, 12, 18, 24 and 30 mm per step solve 76%, 64-74%, 74-84%, 74-80% and 80-82%;
    #: a longer stroke (0.15) or offset (0.02) solves 80% and 71% over 100 seeds against 82%.
    max_stroke = 0.1
    min_stroke = 0.004
    push_step = 0.018
    #: Share of the env's distance and rotation thresholds within which the pusher stops.
    hold_fraction = 0.5
    #: TCP travel (m) per step at a full action at low speed: a held action of 0.1 moves it 5.1 mm per step,
    #: 0.24 moves it 12.2 mm. Over seeds 0-99 at 5 cm / 0.3 rad, 0.048, 0.0495 and 0.051 solve Flip 88, 85
    #: and 92% and PushAndRotate 93, 88 and 89%: no trend beyond the episodes' noise, and the oracles' other
    #: settings are tuned with 0.048.
    hand_step = 0.048
    #: A stroke ends once the TCP is this close (m) to its end, or after its planned steps and this many more
    #: (a blocked hand does not go on pushing).
    stroke_tolerance = 0.001
    extra_stroke_steps = 3
    #: Cube motion (m, and rad of face angle) since a stroke was planned after which it is planned again.
    replan_motion = 0.003
    #: Largest cube x (m) a stroke pushes to: at push height the hand reaches x = 0.19-0.2 (measured), and
    #: a cube beyond 0.15 (the goals' edge) puts the stand point on its far side out of reach, so that the
    #: hand hovers short of it to the episode's end. A stroke past the goal to turn the cube stops there.
    max_cube_x = 0.15
    #: Gap (m) between pads and cube that the hand opens, moving horizontally, before it travels elsewhere:
    #: a fast lift swings the hand 8 mm sideways, so 6 mm let it hit and tip the cube; over 100 seeds 9, 12
    #: and 15 mm solved 79%, 82% and 79% (30 seeds: 6 mm 60%, 20 mm 57%).
    clear_gap = 0.012

    def __init__(self, env: PandaGoalEnv) -> None:
        self.env = env
        self.reset()

    def reset(self) -> None:
        """Forget the current stroke (for a new episode)."""
        self._stroke: tuple[np.ndarray, np.ndarray, int] | None = None  # direction, TCP end (x, y), steps left
        # stand, direction, length, and the cube pose (x, y, face angle) it was planned for
        self._plan: tuple[np.ndarray, np.ndarray, float, np.ndarray] | None = None
        self._done = False
        self._turn_sign: float | None = None

    def act(self, cube: np.ndarray, face_angle: float, yaw_error: float, goal: np.ndarray) -> np.ndarray:
        """Action pushing the cube at ``cube`` (x, y), whose side faces have outward normals at ``face_angle``
        plus multiples of a quarter turn, towards ``goal`` (x, y) and by ``yaw_error`` radians about the
        vertical."""
        error = goal - cube
        distance = float(np.linalg.norm(error))
        share, env = (1.0 if self._done else self.hold_fraction), self.env
        self._done = distance < share * env.distance_threshold and abs(yaw_error) < share * env.rotation_threshold
        hand = env.robot.tcp_position
        if self._stroke is not None:
            direction, end, steps = self._stroke
            near = float(np.linalg.norm(hand[:2] - cube)) < CUBE_HALF_SIZE * math.sqrt(2) + 0.035
            left = float((end - hand[:2]) @ direction)
            if left > self.stroke_tolerance and steps > 0 and near and not self._done:
                self._stroke = (direction, end, steps - 1)
                return self._push(direction, min(self.push_step, left))
            self._stroke = self._plan = None
        if self._done:
            return self._retreat(cube)
        pose = np.array([*cube, face_angle])
        if self._plan is None or np.abs(pose - self._plan[3]).max() > self.replan_motion:
            self._plan = (*self._plan_stroke(cube, face_angle, yaw_error, error, distance, hand[:2]), pose)
        stand, direction, length, _ = self._plan
        if hand[2] < self.push_height + 0.015 and float(np.linalg.norm(hand[:2] - stand)) > SETTLE_RADIUS:
            clearance = self._clearance(cube, face_angle, hand[:2])
            if clearance < self.clear_gap:
                # Pads at the cube and low: back off horizontally before the approach lifts, or the grippy
                # pads drag the face up and tip the cube.
                away = hand[:2] - cube
                target = hand[:2] + (self.clear_gap + 0.002 - clearance) * away / float(np.linalg.norm(away))
                return move_action(self.env, np.array([*target, self.push_height]), 0.5)
        action = approach(self.env, stand, cube, CUBE_KEEP_OUT, self.push_height, self.travel_height)
        if action is not None:
            return action
        steps = math.ceil((length + self.standoff) / self.push_step) + self.extra_stroke_steps
        self._stroke, self._plan = (direction, hand[:2] + (length + self.standoff) * direction, steps), None
        return self.act(cube, face_angle, yaw_error, goal)

    def _push(self, direction: np.ndarray, step: float) -> np.ndarray:
        """One push step of ``step`` metres along ``direction`` at push height. The hand moves an action's
        share of :attr:`hand_step` per step at low speed, so the stroke is asked for directly, not through
        :func:`move_action`'s proportional approach."""
        height = move_action(self.env, np.array([0.0, 0.0, self.push_height]))[2]
        return np.array([*(step / self.hand_step * direction), height])

    def _clearance(self, cube: np.ndarray, face_angle: float, hand: np.ndarray) -> float:
        """Horizontal gap (m) between the closed pads around ``hand`` and the cube, by separating axes (exact
        when a corner faces a side, less when two corners face each other)."""
        corners = hand + _PAD_CORNERS
        gap = -math.inf
        for normal in (
            _unit(face_angle),
            _unit(face_angle + math.pi / 2),
            np.array([1.0, 0.0]),
            np.array([0.0, 1.0]),
        ):
            offsets = (corners - cube) @ normal
            if normal[0] == 1.0 or normal[1] == 1.0:  # a pad axis: the cube's extent along it
                cube_extent = CUBE_HALF_SIZE * (abs(math.cos(face_angle)) + abs(math.sin(face_angle)))
            else:
                cube_extent = CUBE_HALF_SIZE
            gap = max(gap, float(offsets.min()) - cube_extent, -float(offsets.max()) - cube_extent)
        return gap

    def _plan_stroke(
        self,
        cube: np.ndarray,
        face_angle: float,
        yaw_error: float,
        error: np.ndarray,
        distance: float,
        hand: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """Stand point, direction and length of the next stroke."""
        if abs(yaw_error) > 2.5 and self._turn_sign is not None and yaw_error * self._turn_sign < 0:
            yaw_error += math.copysign(2 * math.pi, self._turn_sign)  # near a half turn: keep turning one way
        self._turn_sign = math.copysign(1.0, yaw_error)
        if distance > 0.01:
            direction, length = error / distance, distance
        else:  # little or no way to go: push on from where the hand is, to turn
            away = cube - hand
            direction, length = away / max(float(np.linalg.norm(away)), 1e-6), 0.0
        normals = [_unit(face_angle + k * math.pi / 2) for k in range(4)]
        normal = normals[int(np.argmax([float(-n @ direction) for n in normals]))]
        tangent = np.array([-normal[1], normal[0]])
        # A push off the face's normal turns the cube by itself; the offset makes up the rest.
        slant = math.atan2(float(direction @ tangent), float(-direction @ normal))
        natural = -CUBE_HALF_SIZE * math.tan(slant)
        offset = self.turn_radius_sq * yaw_error / max(length, 1e-6) + natural
        if abs(offset) > self.max_offset:
            offset = math.copysign(self.max_offset, offset)
            length = float(
                np.clip(abs(self.turn_radius_sq * yaw_error / (offset - natural)), 0.0, self.max_stroke)
            )
        stroke = -normal if distance <= 0.01 else direction
        if stroke[0] > 0:
            length = min(length, (self.max_cube_x - float(cube[0])) / float(stroke[0]))
        length = float(np.clip(length, self.min_stroke, self.max_stroke))
        reach, low, high = leading_span(normal, tangent)
        if high - low > 1e-6 and abs(offset) > self.flush_offset:
            shift = offset - low if offset > 0 else offset - high
        else:
            shift = offset - (low + high) / 2
        touch = cube + (CUBE_HALF_SIZE + reach) * normal + shift * tangent  # the TCP where the pads touch
        # Stand back along the stroke's own line: from a stand off the face's normal a slanted stroke slides
        # the pads along the face before they touch it, past the planned offset and, at the largest, off it.
        return touch - self.standoff * stroke, stroke, length

    def _retreat(self, cube: np.ndarray) -> np.ndarray:
        """Back off from the cube horizontally, then stay."""
        hand = self.env.robot.tcp_position
        away = hand[:2] - cube
        if float(np.linalg.norm(away)) < CUBE_HALF_SIZE * math.sqrt(2) + 0.03:
            return move_action(self.env, np.array([*(cube + 0.06 * away / np.linalg.norm(away)), hand[2]]), 0.3)
        return np.zeros(3)
