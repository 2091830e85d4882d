"""The task interface: a task knows its scene, how to reset it, its goal sampling and its goal test."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import mujoco
import numpy as np

from panda_precision_bench.goals import GoalLayout
from panda_precision_bench.tasks.objects import goal_marker_name


class Task(ABC):
    """One manipulation problem on the shared table, composed with the robot by :class:`PandaGoalEnv`.

    Lifecycle: :meth:`build_scene` adds the task's bodies to the scene spec, including one goal marker per
    goal position (:func:`~panda_precision_bench.tasks.objects.add_goal_marker` with index 0, 1, ...); after
    compilation :meth:`bind` receives the model and data; each episode calls :meth:`reset_objects` then
    :meth:`sample_goal`, and :meth:`show_goal` moves the markers to the goal.
    """

    #: Shape of the goal vector and its success test.
    goal_layout: ClassVar[GoalLayout] = GoalLayout()
    #: Fingers held closed unless the user asks otherwise.
    block_gripper_default: ClassVar[bool] = True
    #: Hand yaw is part of the action unless the user asks otherwise.
    ee_yaw_control_default: ClassVar[bool] = False

    def __init__(self) -> None:
        self.goal = np.zeros(self.goal_layout.size)

    @abstractmethod
    def build_scene(self, spec: mujoco.MjSpec) -> None:
        """Add objects and goal markers to the scene before it is compiled."""

    def bind(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Keep the compiled model and data, find the goal markers, then call :meth:`bind_objects`."""
        self.model, self.data = model, data
        self._markers = [
            int(model.body(goal_marker_name(index)).mocapid[0]) for index in range(self.goal_layout.n_positions)
        ]
        self.bind_objects(model, data)

    @abstractmethod
    def bind_objects(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Look up the task's bodies in the compiled model."""

    @abstractmethod
    def reset_objects(self, rng: np.random.Generator) -> None:
        """Place the objects for a new episode (positions in ``data.qpos``; kinematics not yet updated)."""

    @abstractmethod
    def sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        """A new desired goal."""

    @abstractmethod
    def achieved_goal(self) -> np.ndarray:
        """The goal the scene achieves now."""

    @abstractmethod
    def observation(self) -> np.ndarray:
        """Task part of the observation (object states); empty for tasks without objects."""

    def show_goal(self) -> None:
        """Move the goal markers to :attr:`goal` (for rendering; they have no physical effect)."""
        for index, marker in enumerate(self._markers):
            self.data.mocap_pos[marker] = self.goal[3 * index : 3 * index + 3]
        if self.goal_layout.has_orientation:
            self.data.mocap_quat[self._markers[0]] = self.goal[-4:]
