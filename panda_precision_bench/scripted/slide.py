"""Oracle for PandaSlide."""

from __future__ import annotations

import copy
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from panda_precision_bench.scripted.common import Oracle
from panda_precision_bench.scripted.pusher_skills import PAD_HALF_EXTENT, approach, closed_pads_action
from panda_precision_bench.tasks.slide import PUCK_HALF_HEIGHT, PUCK_RADIUS, SLIDE_FRICTION

if TYPE_CHECKING:
    from panda_precision_bench.env import PandaGoalEnv

#: The farthest the hand can push a puck's centre in x (TCP reach at the table 0.21, plus pads and radius).
PUCK_REACH_X = 0.25


class SlideOracle(Oracle):
    """A calibrated strike: one shove whose strength and aim are found by simulating it.

    On a slippery table the puck leaves the pads at the *peak* speed of the hand within a control step, plus
    some rebound, so its launch speed is neither the step-average speed an action asks for nor a smooth
    function of it. The oracle therefore plans each strike on a private copy of the env synced to the real
    state. The hand stands still behind the puck, the leading corner of the closed pads :attr:`run_up` from
    it on the aiming line through the puck centre (a corner contact pushes along that line, whatever its
    direction); a shove is :attr:`shove_steps` steps of action ``strength`` along the line, then a retreat.
    Once the puck has left the pads its point of rest is its position plus ``v|v| / (2 mu g)``. Bisection on
    the strength puts that point level with the goal; a sideways miss turns the aiming line (the hand moves
    to the new stand point and the strike is planned again). The real env then replays the planned actions.
    If the puck stops short, still within reach, the oracle strikes again.
    """

    #: TCP height while striking (the pads then cover the puck's side) and while passing over the puck.
    strike_height = PUCK_HALF_HEIGHT + 0.003
    travel_height = 0.07
    #: Gap between the pads' corner and the puck from which a shove starts: the hand meets the puck at speed,
    #: which launches it faster than a shove from contact does (up to about 0.75 m/s).
    run_up = 0.015
    #: Steps of a shove at the planned action, then steps moving back so that the pads leave the puck.
    shove_steps = 2
    retreat_steps = 2
    #: Puck speed (m/s) below which it counts as resting, and hand speed below which a shove may start.
    rest_speed = 0.002
    hand_rest_speed = 0.005
    #: Distance (m) from the stand point within which the hand may strike.
    stand_tolerance = 3e-4
    #: Bisection steps on the strength, and the predicted miss (m) below which planning stops.
    bisections = 14
    plan_tolerance = 5e-4
    #: Re-aimings allowed per strike.
    max_aims = 5

    def __init__(self, env: PandaGoalEnv) -> None:
        super().__init__(env)
        self._twin = copy.deepcopy(env)
        self.deceleration = SLIDE_FRICTION * float(np.linalg.norm(env.model.opt.gravity))
        self.reset()

    def reset(self) -> None:
        """Forget the planned strike and the aim (for a new episode)."""
        self._planned: list[np.ndarray] = []
        self._aim, self._aims = 0.0, 0

    def __call__(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        goal = np.asarray(observation["desired_goal"][:2], dtype=float)
        if not self._planned:
            translation = self._translation(observation, goal)
            if translation is not None:
                return closed_pads_action(self.env, translation)
        return self._planned.pop(0)

    def _translation(self, observation: dict[str, np.ndarray], goal: np.ndarray) -> np.ndarray | None:
        """The hand's move this step, or ``None`` once a strike is planned (into :attr:`_planned`)."""
        env = self.env
        puck = np.asarray(observation["achieved_goal"][:2], dtype=float)
        distance = float(np.linalg.norm(goal - puck))
        moving = float(np.linalg.norm(env.task.puck.state()[7:9])) > self.rest_speed
        if moving or distance < self.plan_tolerance or puck[0] > PUCK_REACH_X:
            return np.zeros(3)
        direction = _rotate((goal - puck) / distance, self._aim)
        stand = puck - _corner(direction) - (PUCK_RADIUS + self.run_up) * direction
        action = approach(env, stand, puck, PUCK_RADIUS + 0.04, self.strike_height, self.travel_height, 0.001)
        if action is not None:
            return action
        hand = env.robot.tcp_position
        settled = float(np.linalg.norm(env.robot.tcp_linear_velocity)) < self.hand_rest_speed
        if not settled or float(np.linalg.norm(hand[:2] - stand)) > self.stand_tolerance:
            return (np.array([*stand, self.strike_height]) - hand) / env.max_step_size
        actions, rest = self._plan(direction, puck, goal)
        to_goal = goal - puck
        travel = rest - puck
        sideways = float(travel[0] * to_goal[1] - travel[1] * to_goal[0]) / distance  # > 0: right of the goal
        if abs(sideways) > self.plan_tolerance and self._aims < self.max_aims:
            self._aim += sideways / distance
            self._aims += 1
            return np.zeros(3)
        self._planned, self._aim, self._aims = actions, 0.0, 0
        return None

    def _plan(
        self, direction: np.ndarray, puck: np.ndarray, goal: np.ndarray
    ) -> tuple[list[np.ndarray], np.ndarray]:
        """The shove along ``direction`` whose simulated puck stops level with ``goal``: its actions and the
        point of rest. The glide grows with the strength, in steps where the pads meet the puck at another
        phase of a control step; bisection finds the crossing."""
        to_goal = goal - puck
        lowest, highest = 0.02, 1.0
        best: tuple[float, list[np.ndarray], np.ndarray] | None = None
        for _ in range(self.bisections):
            strength = (lowest + highest) / 2
            actions, rest = self._simulate(direction, strength)
            short = float((goal - rest) @ to_goal) / float(np.linalg.norm(to_goal))
            if best is None or abs(short) < best[0]:
                best = (abs(short), actions, rest)
            if abs(short) < self.plan_tolerance:
                break
            lowest, highest = (strength, highest) if short > 0 else (lowest, strength)
        return best[1], best[2]

    def _simulate(self, direction: np.ndarray, strength: float) -> tuple[list[np.ndarray], np.ndarray]:
        """Run a shove of ``strength`` along ``direction`` on the twin from the real state: its actions and the
        puck's predicted point of rest."""
        env, twin = self.env, self._twin
        mujoco.mj_copyData(twin.data, twin.model, env.data)
        moves = [strength * direction] * self.shove_steps + [-0.5 * direction] * self.retreat_steps
        actions = []
        for move in moves:
            dz = (self.strike_height - twin.robot.tcp_position[2]) / twin.max_step_size
            action = closed_pads_action(twin, np.clip(np.array([*move, dz]), -1.0, 1.0))
            twin.step(action)
            actions.append(action)
        state = twin.task.puck.state()
        velocity = state[7:9]
        return actions, state[:2] + velocity * float(np.linalg.norm(velocity)) / (2 * self.deceleration)


def _rotate(vector: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([c * vector[0] - s * vector[1], s * vector[0] + c * vector[1]])


def _corner(direction: np.ndarray) -> np.ndarray:
    """Offset from the TCP of the corner of the closed pads that leads in the horizontal ``direction``."""
    return np.where(direction >= 0, 1.0, -1.0) * PAD_HALF_EXTENT
