"""Scripted oracle policies: hand-written closed-loop controllers that show each task is solvable and how
precisely.

Each policy maps an env's current state to an action; it reads the unwrapped env's robot and task directly
(an oracle may see everything). ``scripted_policy(env)`` returns the policy registered for the env's task.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from panda_precision_bench.env import PandaGoalEnv
from panda_precision_bench.tasks import PushTask, ReachTask, Task
from panda_precision_bench.tasks.objects import CUBE_HALF_SIZE

Policy = Callable[[dict[str, np.ndarray]], np.ndarray]


def _move_action(env: PandaGoalEnv, target: np.ndarray, speed: float = 1.0) -> np.ndarray:
    """Translation part of an action that moves the TCP towards ``target`` (at most ``speed`` of a full step)."""
    return np.clip((target - env.robot.tcp_position) / env.max_step_size, -speed, speed)


class ReachOracle:
    """Straight to the goal."""

    def __init__(self, env: PandaGoalEnv) -> None:
        self.env = env

    def __call__(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        return _move_action(self.env, observation["desired_goal"].astype(float))


class PushOracle:
    """Closed-loop pushing with the closed fingers.

    The pusher stands behind the cube on the line from the goal through the cube. When it is off that line
    it lifts over the cube and comes down behind it; on the line it pushes the cube forward by the remaining
    distance, slowing down near the goal so that the cube does not slide past.
    """

    #: Height of the TCP while pushing (cube centre) and while passing over the cube.
    push_height = CUBE_HALF_SIZE
    travel_height = 0.075
    #: Distance from the cube centre to the TCP when the pads touch the cube face.
    contact_offset = CUBE_HALF_SIZE + 0.012
    #: Largest sideways error, in metres, tolerated while pushing.
    lateral_tolerance = 0.008

    def __init__(self, env: PandaGoalEnv) -> None:
        self.env = env

    def __call__(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        env = self.env
        cube = np.asarray(observation["achieved_goal"], dtype=float)
        goal = np.asarray(observation["desired_goal"], dtype=float)
        hand = env.robot.tcp_position
        to_goal = goal[:2] - cube[:2]
        distance = np.linalg.norm(to_goal)
        if distance < 1e-3:
            return _move_action(env, np.array([*hand[:2], self.push_height]))
        direction = to_goal / distance
        behind = cube[:2] - direction * (self.contact_offset + 0.01)
        relative = hand[:2] - cube[:2]
        along = relative @ direction  # negative when the hand is behind the cube
        lateral = relative - along * direction
        on_line = np.linalg.norm(lateral) < self.lateral_tolerance and along < -self.contact_offset + 0.01
        if on_line:
            if hand[2] > self.push_height + 0.01:
                return _move_action(env, np.array([*hand[:2], self.push_height]))
            # Push the cube on by the remaining distance, correcting drift off the line.
            push_to = cube[:2] - direction * self.contact_offset + direction * distance - lateral
            speed = float(np.clip(distance / 0.05, 0.15, 1.0))
            return _move_action(env, np.array([*push_to, self.push_height]), speed)
        near_cube = np.linalg.norm(relative) < self.contact_offset + 0.03
        if near_cube and hand[2] < self.travel_height - 0.01 and along > -self.contact_offset:
            return _move_action(env, np.array([*hand[:2], self.travel_height]))
        if np.linalg.norm(hand[:2] - behind) > 0.01:
            height = self.travel_height if np.linalg.norm(relative) < 0.08 else self.push_height
            return _move_action(env, np.array([*behind, max(height, hand[2] if near_cube else height)]))
        return _move_action(env, np.array([*behind, self.push_height]))


ORACLES: dict[type[Task], Callable[[PandaGoalEnv], Policy]] = {
    ReachTask: ReachOracle,
    PushTask: PushOracle,
}


def scripted_policy(env) -> Policy:
    """The oracle for ``env``'s task (``env`` may be wrapped)."""
    base = env.unwrapped
    try:
        oracle = ORACLES[type(base.task)]
    except KeyError:
        raise ValueError(f"no scripted policy for {type(base.task).__name__}") from None
    return oracle(base)


def run_episode(env, policy: Policy, seed: int | None = None) -> dict[str, float | bool]:
    """One episode; returns whether the goal was achieved at any step and at the final step."""
    observation, info = env.reset(seed=seed)
    ever, steps = info["is_success"], 0
    while True:
        observation, _, terminated, truncated, info = env.step(policy(observation))
        ever, steps = ever or info["is_success"], steps + 1
        if terminated or truncated:
            return {"success_any": bool(ever), "success_final": bool(info["is_success"]), "steps": steps,
                    "final_distance": info["distance"]}
