"""The goal-conditioned environment: the Panda, its end-effector controller and a task, composed.

Follows gymnasium-robotics' ``GoalEnv`` conventions: ``Dict(observation, achieved_goal, desired_goal)``
observations, ``compute_reward(achieved_goal, desired_goal, info)`` vectorised over leading axes, and
``info["is_success"]``.
"""

from __future__ import annotations

import contextlib
import copy
import io
import math
import os
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

# gymnasium-robotics prints a notice about its Adroit envs to stderr on import; it does not concern us.
with contextlib.redirect_stderr(io.StringIO()):
    from gymnasium_robotics.core import GoalEnv

from panda_precision_bench.arm import MAX_HAND_YAW, ArmLayout, PandaArm
from panda_precision_bench.controllers import DEFAULT_WORKSPACE, EndEffectorController, Workspace
from panda_precision_bench.fingerprint import RESET_SEEDS, FingerprintInputs, components_of, fingerprint_of
from panda_precision_bench.precision import (
    PRECISION_PRESETS,
    Precision,
    resolve_thresholds,
    validate_positive,
)
from panda_precision_bench.registry import get_spec
from panda_precision_bench.robot import PandaRobot, model_source_files
from panda_precision_bench.scene import PHYSICS_TIMESTEP, build_scene
from panda_precision_bench.tasks.base import Task

__all__ = ["MAX_HAND_YAW", "OBSERVATION_BOUND", "PandaGoalEnv"]

#: Bound of every observation entry (metres, m/s, rad/s); far beyond anything a stable simulation reaches,
#: observations are clipped to it so that they always lie in the observation space.
OBSERVATION_BOUND = 100.0
#: Version of what a step reads from the simulation state (observations, goals, the next IK target); part of
#: the dynamics fingerprint. 1: body and site poses and velocities as ``mj_step`` leaves them, from the start
#: of the last substep; 2: recomputed after the last substep. Poses 2 ms old put the TCP 2 mm behind the
#: objects' ``qpos`` at 1 m/s, which reads as up to 5 mm of slip of a carried cube and places each IK target
#: behind the hand.
STATE_READOUT_VERSION = 2
_MAX_GOAL_RESAMPLES = 1000
_INSTABILITY_WARNINGS = [
    int(warning)
    for warning in (
        mujoco.mjtWarning.mjWARN_BADQPOS,
        mujoco.mjtWarning.mjWARN_BADQVEL,
        mujoco.mjtWarning.mjWARN_BADQACC,
    )
]


class PandaGoalEnv(GoalEnv):
    """A Franka Panda solving a goal-conditioned task on a table, under end-effector control.

    The env composes the arm (:attr:`arm`, a :class:`~panda_precision_bench.arm.PandaArm`: action layout,
    action to servo commands, the robot's share of the observation) and the task (:attr:`task`: scene,
    objects, goals); it steps the physics, checks it for divergence and computes rewards. An observation is
    the arm's entries followed by the task's.

    Args:
        task: a registered env id (``"PandaPush-v0"``) or a :class:`Task` subclass.
        distance_threshold: success radius in metres (every object position must lie within it).
        rotation_threshold: success angle in radians, for tasks whose goal has an orientation.
        precision: a preset name from :data:`PRECISION_PRESETS`; explicit thresholds override it.
        reward_type: ``"sparse"`` (0 on success, -1 otherwise) or ``"dense"`` (minus the distance; for
            orientation goals minus ``distance + angle * distance_threshold / rotation_threshold``).
        block_gripper: hold the fingers closed and drop the finger action; task default if ``None``.
        ee_yaw_control: add a hand-yaw action; task default if ``None``.
        max_step_size: TCP target displacement, in metres, of a full action (5 cm as in panda-gym and Fetch).
            The target is relative to the measured TCP (as in panda-gym); the servos follow each step within
            the control period, so a held full action moves the hand about 4.9 cm per 40 ms step (1.2 m/s).
        max_yaw_step: hand rotation, in radians, of a full yaw action.
        n_substeps: physics steps per control step (20 x 2 ms = 25 Hz control).
        physics_timestep: MuJoCo timestep in seconds (default the scene's, ``assets/scene.xml``).
        terminate_on_success: end the episode at the first success. Off by default: HER relabels goals in
            hindsight and assumes every episode runs to its time limit (panda-gym terminates on success).
        workspace: box the TCP target is clipped to.
        render_mode: ``"rgb_array"`` (offscreen) or ``"human"`` (MuJoCo viewer).
        width, height, camera: image size and camera name for rendering.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 25}

    def __init__(
        self,
        task: str | type[Task],
        *,
        distance_threshold: float | None = None,
        rotation_threshold: float | None = None,
        precision: str | None = None,
        reward_type: str = "sparse",
        block_gripper: bool | None = None,
        ee_yaw_control: bool | None = None,
        max_step_size: float = 0.05,
        max_yaw_step: float = 0.25,
        n_substeps: int = 20,
        physics_timestep: float = PHYSICS_TIMESTEP,
        terminate_on_success: bool = False,
        workspace: Workspace = DEFAULT_WORKSPACE,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        camera: str = "front",
    ) -> None:
        task_class, default_precision = _resolve_task(task)
        if reward_type not in ("sparse", "dense"):
            raise ValueError(f"reward_type must be 'sparse' or 'dense', got {reward_type!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        if not (isinstance(n_substeps, int) and n_substeps > 0):
            raise ValueError(f"n_substeps must be a positive integer, got {n_substeps!r}")
        max_step_size = validate_positive("max_step_size", max_step_size)
        max_yaw_step = validate_positive("max_yaw_step", max_yaw_step)
        physics_timestep = validate_positive("physics_timestep", physics_timestep)

        self.task = task_class()
        self.goal_layout = self.task.goal_layout
        self._check_rotation_applies(rotation_threshold)
        thresholds = resolve_thresholds(default_precision, precision, distance_threshold, rotation_threshold)
        self.distance_threshold, self.rotation_threshold = thresholds.distance, thresholds.rotation
        self.reward_type = reward_type
        layout = ArmLayout(
            block_gripper=task_class.block_gripper_default if block_gripper is None else bool(block_gripper),
            ee_yaw_control=task_class.ee_yaw_control_default if ee_yaw_control is None else bool(ee_yaw_control),
        )
        self.n_substeps = n_substeps
        self.terminate_on_success = bool(terminate_on_success)

        self.model = build_scene(self.task, physics_timestep)
        self.data = mujoco.MjData(self.model)
        self.robot = PandaRobot(self.model, self.data)
        self.task.bind(self.model, self.data)
        self.controller = EndEffectorController(physics_timestep * n_substeps, workspace)
        self.arm = PandaArm(self.robot, self.controller, layout, max_step_size, max_yaw_step)

        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(self.arm.action_size,), dtype=np.float32)
        self._observation: dict[str, np.ndarray] | None = None
        self._fingerprint: str | None = None
        self._reset_physics(np.random.default_rng(0))
        sample = self._get_obs()
        goal_space = gym.spaces.Box(-OBSERVATION_BOUND, OBSERVATION_BOUND, (self.goal_layout.size,), np.float32)
        self.observation_space = gym.spaces.Dict(
            {
                "observation": gym.spaces.Box(
                    -OBSERVATION_BOUND, OBSERVATION_BOUND, sample["observation"].shape, np.float32
                ),
                "achieved_goal": goal_space,
                "desired_goal": goal_space,
            }
        )

        self.render_mode = render_mode
        self._renderer = None
        self._render_size = (width, height)
        self._camera = camera

    # -- the arm's settings ----------------------------------------------------------------------------
    @property
    def block_gripper(self) -> bool:
        """Whether the fingers are held closed (no finger action nor observation entry)."""
        return self.arm.layout.block_gripper

    @property
    def ee_yaw_control(self) -> bool:
        """Whether the hand yaw has an action dimension and an observation entry."""
        return self.arm.layout.ee_yaw_control

    @property
    def max_step_size(self) -> float:
        """TCP target displacement, in metres, of a full translation action."""
        return self.arm.max_step_size

    @property
    def max_yaw_step(self) -> float:
        """Hand rotation, in radians, of a full yaw action."""
        return self.arm.max_yaw_step

    # -- thresholds ---------------------------------------------------------------------------------------
    def set_thresholds(
        self, distance_threshold: float | None = None, rotation_threshold: float | None = None
    ) -> None:
        """Change the success thresholds of this env (for example to evaluate a policy at several precisions).

        Args:
            distance_threshold: new distance threshold in metres, ``None`` keeps the current one.
            rotation_threshold: new rotation threshold in radians, ``None`` keeps the current one; only for
                tasks whose goal has an orientation.
        """
        self._check_rotation_applies(rotation_threshold)
        if distance_threshold is not None:
            self.distance_threshold = validate_positive("distance_threshold", distance_threshold)
        if rotation_threshold is not None:
            self.rotation_threshold = validate_positive("rotation_threshold", rotation_threshold)

    def _check_rotation_applies(self, rotation_threshold: float | None) -> None:
        if rotation_threshold is not None and not self.goal_layout.has_orientation:
            raise ValueError(
                f"{type(self.task).__name__} has no orientation goal: rotation_threshold does not apply"
            )

    @property
    def dynamics_fingerprint(self) -> str:
        """A hash (16 hex digits) of everything that shapes this env's trajectories: the compiled model, the
        controller, the env's settings and the task's start and goal sampling, not the thresholds
        (:mod:`panda_precision_bench.fingerprint`). Computed once, on a copy."""
        if self._fingerprint is None:
            self._fingerprint = fingerprint_of(components_of(self.fingerprint_inputs()))
        return self._fingerprint

    def fingerprint_inputs(self) -> FingerprintInputs:
        """What this env's dynamics fingerprint hashes: its model, the robot's source files, the controller's
        and the env's settings, and the observations of a reset for each of the fingerprint's seeds. The
        resets run on a copy, so this env is left as it was."""
        env = copy.deepcopy(self)
        controller = env.controller
        settings = {
            "task": type(env.task).__qualname__,
            "max_step_size": env.max_step_size,
            "max_yaw_step": env.max_yaw_step,
            "n_substeps": env.n_substeps,
            "block_gripper": env.block_gripper,
            "ee_yaw_control": env.ee_yaw_control,
            "reward_type": env.reward_type,
            "terminate_on_success": env.terminate_on_success,
            "state_readout_version": STATE_READOUT_VERSION,
        }
        return FingerprintInputs(
            model=env.model,
            model_files=model_source_files(),
            control_dt=controller.control_dt,
            workspace=np.asarray([controller.workspace.low, controller.workspace.high]),
            controller=controller.parameters(),
            settings=settings,
            resets={seed: _copied(env.reset(seed=seed)[0]) for seed in RESET_SEEDS},
        )

    @property
    def precision(self) -> Precision:
        return Precision(distance=self.distance_threshold, rotation=self.rotation_threshold)

    # -- goal env API -----------------------------------------------------------------------------------
    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> np.ndarray:
        """Reward for any leading batch shape of goals; ``info`` is not used. ``step`` computes its reward
        through the same two functions, so both agree exactly."""
        return self._reward(*self._evaluate(np.asarray(achieved_goal), np.asarray(desired_goal)))

    def _evaluate(
        self, achieved: np.ndarray, desired: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
        """Distance, angle (``None`` for position goals) and success, over any leading axes."""
        distance = self.goal_layout.position_distance(achieved, desired)
        angle = self.goal_layout.rotation_angle(achieved, desired)
        success = self.goal_layout.within(distance, angle, self.distance_threshold, self.rotation_threshold)
        return distance, angle, success

    def _reward(self, distance: np.ndarray, angle: np.ndarray | None, success: np.ndarray) -> np.ndarray:
        if self.reward_type == "sparse":
            return np.asarray(success, dtype=np.float32) - np.float32(1.0)
        if angle is not None:
            distance = distance + angle * (self.distance_threshold / self.rotation_threshold)
        return np.asarray(-distance, dtype=np.float32)

    def compute_terminated(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> np.ndarray:
        if not self.terminate_on_success:
            return np.zeros(np.shape(achieved_goal)[:-1], dtype=bool)
        return self.goal_layout.is_success(
            achieved_goal, desired_goal, self.distance_threshold, self.rotation_threshold
        )

    def compute_truncated(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> np.ndarray:
        """Time limits are applied by gymnasium's ``TimeLimit`` wrapper (``max_episode_steps``)."""
        return np.zeros(np.shape(achieved_goal)[:-1], dtype=bool)

    # -- episode ---------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed, options=options)
        self._reset_physics(self.np_random)
        observation = self._get_obs()
        if self.render_mode == "human":
            self.render()
        return observation, self._outcome(observation)[1]

    def _reset_physics(self, rng: np.random.Generator) -> None:
        self._physics_error = False
        mujoco.mj_resetData(self.model, self.data)
        self.arm.reset()
        self.task.reset_objects(rng)
        mujoco.mj_forward(self.model, self.data)
        achieved = self.task.achieved_goal()
        for _ in range(_MAX_GOAL_RESAMPLES):
            goal = self.task.sample_goal(rng)
            if not self.goal_layout.is_success(achieved, goal, self.distance_threshold, self.rotation_threshold):
                break
        else:
            raise RuntimeError(f"{type(self.task).__name__}: every sampled goal is already achieved at reset")
        self.task.goal = goal
        self.task.show_goal()
        mujoco.mj_forward(self.model, self.data)

    def step(self, action: np.ndarray):
        if self._physics_error:
            raise RuntimeError("the simulation diverged in the last step (info['physics_error']); call reset()")
        self.arm.apply(self._check_action(action))
        mujoco.mj_step(self.model, self.data, nstep=self.n_substeps)

        if self._physics_failed():
            self._physics_error = True
            observation = {key: value.copy() for key, value in self._observation.items()}  # the last valid one
            reward, info = self._outcome(observation)
            info["physics_error"] = True
            return observation, reward, False, True, info
        # mj_step leaves poses and velocities of the last substep's start: bring them to the state it ended in
        # (positions, then the centre-of-mass frames and velocities that mj_objectVelocity reads; 0.3-0.5% of
        # a step, measured).
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)
        mujoco.mj_comVel(self.model, self.data)
        observation = self._get_obs()
        reward, info = self._outcome(observation)
        terminated = self.terminate_on_success and info["is_success"]
        if self.render_mode == "human":
            self.render()
        return observation, reward, terminated, False, info

    def _physics_failed(self) -> bool:
        # After a divergence MuJoCo resets the state itself and counts an instability warning. The sum of qpos
        # is finite exactly when every entry is (MuJoCo keeps them far below overflow); in Python floats, as
        # the counts, because each NumPy call costs 2-4 us here (its code cold after the physics).
        counts = self.data.warning.number.tolist()
        return any(counts[warning] for warning in _INSTABILITY_WARNINGS) or not math.isfinite(
            sum(self.data.qpos.tolist())
        )

    def _check_action(self, action: np.ndarray) -> list[float]:
        """The action as floats clipped to [-1, 1]; an error for a wrong shape or a non-finite entry."""
        action = np.asarray(action, dtype=np.float64)
        if action.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {action.shape}")
        values = action.tolist()  # Python floats: np.isfinite and np.clip cost 2-4 us each here
        if not all(map(math.isfinite, values)):
            raise ValueError(f"action must be finite, got {action}")
        return [min(max(value, -1.0), 1.0) for value in values]

    def _get_obs(self) -> dict[str, np.ndarray]:
        # One concatenate into float32 rather than writes into an empty array: each NumPy call costs 2-4 us here.
        observation = np.concatenate((*self.arm.observation_parts(), self.task.observation()), dtype=np.float32)
        np.minimum(observation, OBSERVATION_BOUND, out=observation)
        np.maximum(observation, -OBSERVATION_BOUND, out=observation)
        self._observation = {
            "observation": observation,
            "achieved_goal": np.asarray(self.task.achieved_goal(), dtype=np.float32),
            "desired_goal": np.asarray(self.task.goal, dtype=np.float32),
        }
        return self._observation

    def _outcome(self, observation: dict[str, np.ndarray]) -> tuple[float, dict[str, Any]]:
        """Reward and info of an observation."""
        distance, angle, success = self._evaluate(observation["achieved_goal"], observation["desired_goal"])
        is_success = bool(success)
        info: dict[str, Any] = {"is_success": is_success, "distance": float(distance)}
        if angle is not None:
            info["angle"] = float(angle)
        if self.reward_type == "sparse":  # _reward's values, without its two NumPy calls
            return (0.0 if is_success else -1.0), info
        return float(self._reward(distance, angle, success)), info

    # -- rendering -------------------------------------------------------------------------------------
    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        if self._renderer is None:
            from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer

            width, height = self._render_size
            self.model.vis.global_.offwidth = max(self.model.vis.global_.offwidth, width)
            self.model.vis.global_.offheight = max(self.model.vis.global_.offheight, height)
            self._renderer = MujocoRenderer(
                self.model, self.data, width=width, height=height, camera_name=self._camera
            )
        try:
            return self._renderer.render(self.render_mode)
        except mujoco.FatalError as error:  # no OpenGL context: say how to get one, not MuJoCo's bare message
            self._renderer = None
            raise RuntimeError(
                f"rendering needs an OpenGL context and MuJoCo could not make one ({error}). On a machine "
                "without a display, set MUJOCO_GL=egl (or osmesa) in the environment before Python starts, as "
                "`ppb demo --video` does; MUJOCO_GL is currently "
                f"{os.environ.get('MUJOCO_GL', 'unset')!r}"
            ) from error

    def __getstate__(self) -> dict[str, Any]:
        # An OpenGL context cannot travel; a copy renders with a context of its own.
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def _copied(observation: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """An observation whose arrays no later step or reset writes to."""
    return {key: value.copy() for key, value in observation.items()}


def _resolve_task(task: str | type[Task]) -> tuple[type[Task], Precision]:
    if isinstance(task, type) and issubclass(task, Task):
        return task, PRECISION_PRESETS["standard"]
    spec = get_spec(task)
    return spec.task_class, spec.default_precision
