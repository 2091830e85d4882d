"""Behaviour every registered environment must have: gymnasium/SB3 conformance, rewards, seeding, copies,
thresholds and clear errors on bad input."""

import copy
import hashlib
import os
import pickle
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from panda_precision_bench import PRECISION_PRESETS, get_spec
from panda_precision_bench.registry import TASKS

from .conftest import robot_description, rollout


def _random_actions(env: gym.Env, n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1, 1, size=(n, *env.action_space.shape)).astype(np.float32)


def test_spaces_match_registry(env_id):
    spec = get_spec(env_id)
    env = gym.make(env_id)
    assert env.spec.max_episode_steps == spec.max_episode_steps
    assert env.observation_space["observation"].shape == (spec.obs_dim,)
    assert env.observation_space["desired_goal"].shape == (spec.goal_dim,)
    assert env.observation_space["achieved_goal"].shape == (spec.goal_dim,)
    assert env.unwrapped.distance_threshold == spec.distance_threshold
    if spec.has_orientation:
        assert env.unwrapped.rotation_threshold == spec.rotation_threshold
    observation, info = env.reset(seed=0)
    assert all(value.dtype == np.float32 for value in observation.values())
    assert env.observation_space.contains(observation)
    assert {"is_success", "distance"} <= set(info)
    assert ("angle" in info) == spec.has_orientation


@pytest.mark.parametrize("block_gripper", [True, False])
@pytest.mark.parametrize("ee_yaw_control", [False, True])
def test_each_action_dimension_drives_its_part_and_the_observation_reports_it(block_gripper, ee_yaw_control):
    # Through the registry's layout only (no index written here): +z lifts the TCP, the finger dimension
    # closes the fingers, the yaw dimension turns the hand; and the robot's observation entries are the
    # robot's measured state, at the layout's indices.
    env = gym.make("PandaPush-v0", block_gripper=block_gripper, ee_yaw_control=ee_yaw_control)
    base = env.unwrapped
    layout = base.arm.layout
    assert env.action_space.shape == (3 + (not block_gripper) + ee_yaw_control,)
    env.reset(seed=0)
    start_z, start_opening, start_yaw = base.robot.tcp_position[2], base.robot.finger_opening, base.robot.tcp_yaw
    for _ in range(3):
        observation, *_ = env.step(layout.action([0.0, 0.0, 1.0], finger=-1.0, yaw=1.0))
    robot, entries = base.robot, observation["observation"]
    assert robot.tcp_position[2] > start_z + 0.08  # about 5 cm a step once moving
    assert robot.finger_opening < (start_opening - 0.05 if not block_gripper else 1e-3)
    if ee_yaw_control:
        assert robot.tcp_yaw > start_yaw + 0.5
    else:
        assert abs(robot.tcp_yaw - start_yaw) < 0.01
    np.testing.assert_allclose(entries[:3], robot.tcp_position, atol=1e-6)
    np.testing.assert_allclose(entries[3:6], robot.tcp_linear_velocity, atol=1e-5)
    if not block_gripper:
        assert entries[layout.finger_observation_index] == pytest.approx(robot.finger_opening, abs=1e-6)
    if ee_yaw_control:
        assert entries[layout.yaw_observation_index] == pytest.approx(robot.tcp_yaw, abs=1e-6)
    # After the robot's entries comes the cube's state.
    np.testing.assert_allclose(entries[layout.observation_size :][:3], base.task.cube.position, atol=1e-6)


def test_gymnasium_check_env_is_clean(env_id):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym_check_env(gym.make(env_id).unwrapped, skip_render_check=True)


def test_sb3_check_env_is_clean(env_id):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check_env(gym.make(env_id).unwrapped, warn=True)


def test_make_with_module_prefix_without_prior_import():
    code = (
        "import gymnasium; env = gymnasium.make('panda_precision_bench:PandaPush-v0'); "
        "env.reset(seed=0); print(env.unwrapped.spec.id)"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "PandaPush-v0"


def test_batch_compute_reward_matches_step_and_per_sample(env_id):
    env = gym.make(env_id, distance_threshold=0.05)
    base = env.unwrapped
    observation, _ = env.reset(seed=3)
    achieved, desired, step_rewards = [], [], []
    for action in _random_actions(env, 20):
        observation, reward, _, _, info = env.step(action)
        achieved.append(observation["achieved_goal"])
        desired.append(observation["desired_goal"])
        step_rewards.append(reward)
    achieved, desired = np.array(achieved), np.array(desired)
    batch = base.compute_reward(achieved, desired, None)
    assert batch.shape == (len(achieved),)
    np.testing.assert_array_equal(batch, np.array(step_rewards, dtype=np.float32))
    # Relabel with achieved goals of other steps (HER's usage) so that both outcomes occur.
    rng = np.random.default_rng(0)
    relabelled = achieved[rng.integers(0, len(achieved), size=len(achieved))]
    relabelled[::2] = achieved[::2]  # exact hits: reward 0
    batch = base.compute_reward(achieved, relabelled, None)
    single = np.array([base.compute_reward(a, d, None) for a, d in zip(achieved, relabelled, strict=True)])
    np.testing.assert_array_equal(batch, single)
    assert set(np.unique(batch)) <= {-1.0, 0.0} and (batch[::2] == 0).all()
    grid = base.compute_reward(achieved.reshape(4, 5, -1), relabelled.reshape(4, 5, -1), None)
    np.testing.assert_array_equal(grid, batch.reshape(4, 5))


def test_dense_reward_is_negative_distance():
    env = gym.make("PandaPush-v0", reward_type="dense")
    observation, info = env.reset(seed=0)
    _, reward, _, _, info = env.step(np.zeros(3, dtype=np.float32))
    assert reward == pytest.approx(-info["distance"], rel=1e-5)


def test_same_seed_same_trajectory_bit_for_bit(env_id):
    actions = _random_actions(gym.make(env_id), 25, seed=1)
    first = rollout(gym.make(env_id), actions, seed=7)
    second = rollout(gym.make(env_id), actions, seed=7)
    for a, b in zip(first, second, strict=True):
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])
    other = rollout(gym.make(env_id), actions[:1], seed=8)
    assert not np.array_equal(other[0]["desired_goal"], first[0]["desired_goal"])


@pytest.mark.parametrize("duplicate", [pickle.loads, copy.deepcopy], ids=["pickle", "deepcopy"])
def test_copies_continue_identically(env_id, duplicate):
    env = gym.make(env_id)
    actions = _random_actions(env, 10, seed=2)
    rollout(env, actions[:5], seed=4)
    clone = duplicate(pickle.dumps(env)) if duplicate is pickle.loads else duplicate(env)
    for action in actions[5:]:
        expected, *_ = env.step(action)
        observed, *_ = clone.step(action)
        np.testing.assert_array_equal(expected["observation"], observed["observation"])


def test_gymnasium_make_vec():
    envs = gym.make_vec("PandaReach-v0", num_envs=2, vectorization_mode="sync")
    observations, _ = envs.reset(seed=0)
    assert observations["observation"].shape == (2, get_spec("PandaReach-v0").obs_dim)
    observations, rewards, *_ = envs.step(envs.action_space.sample())
    assert rewards.shape == (2,)
    envs.close()


@pytest.mark.slow
def test_sb3_subproc_vec_env():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    envs = make_vec_env("panda_precision_bench:PandaPush-v0", n_envs=2, seed=0, vec_env_cls=SubprocVecEnv)
    observations = envs.reset()
    assert observations["desired_goal"].shape == (2, 3)
    stepped, rewards, _, _ = envs.step(np.zeros((2, 3), dtype=np.float32))
    envs.close()
    # The env in the first subprocess (seeded 0) does what the same env does here.
    local = gym.make("PandaPush-v0")
    expected, _ = local.reset(seed=0)
    np.testing.assert_array_equal(observations["desired_goal"][0], expected["desired_goal"])
    expected, reward, *_ = local.step(np.zeros(3, dtype=np.float32))
    np.testing.assert_array_equal(stepped["observation"][0], expected["observation"])
    assert rewards[0] == reward


@pytest.mark.parametrize("precision", ["standard", "ultra"])
def test_no_episode_starts_solved(env_id, precision):
    # At the loosest preset a naive sampler would start some episodes solved; reset must draw again.
    env = gym.make(env_id, precision=precision)
    for seed in range(300):
        _, info = env.reset(seed=seed)
        assert not info["is_success"], f"seed {seed} starts solved"


def test_threshold_arguments_and_presets():
    env = gym.make("PandaPush-v0", distance_threshold=0.01).unwrapped
    assert env.distance_threshold == 0.01
    env = gym.make("PandaPush-v0", precision="ultra").unwrapped
    assert env.distance_threshold == PRECISION_PRESETS["ultra"].distance
    env = gym.make("PandaPush-v0", precision="ultra", distance_threshold=0.03).unwrapped
    assert env.distance_threshold == 0.03  # explicit values win over the preset
    orientation_ids = [env_id for env_id, spec in TASKS.items() if spec.has_orientation]
    for env_id in orientation_ids:
        env = gym.make(env_id, precision="tight", rotation_threshold=0.4).unwrapped
        assert (env.distance_threshold, env.rotation_threshold) == (PRECISION_PRESETS["tight"].distance, 0.4)


def test_thresholds_decide_success():
    env = gym.make("PandaReach-v0", distance_threshold=0.05)
    base = env.unwrapped
    observation, _ = env.reset(seed=0)
    goal = observation["desired_goal"]
    achieved = goal + np.array([0.007, 0.0, 0.0], dtype=np.float32)  # 7 mm off
    assert base.compute_reward(achieved, goal, None) == 0.0
    base.set_thresholds(distance_threshold=0.005)
    assert base.compute_reward(achieved, goal, None) == -1.0
    base.set_thresholds(distance_threshold=0.01)
    assert base.compute_reward(achieved, goal, None) == 0.0
    # The step reward and info follow the new threshold too.
    _, reward, _, _, info = env.step(np.zeros(3, dtype=np.float32))
    assert reward == (0.0 if info["distance"] <= 0.01 else -1.0)
    assert info["is_success"] == (info["distance"] <= 0.01)


def test_terminate_on_success_option():
    from panda_precision_bench.scripted import scripted_policy

    env = gym.make("PandaReach-v0", terminate_on_success=True)
    policy = scripted_policy(env)
    observation, _ = env.reset(seed=0)
    steps = 0
    terminated = truncated = False
    while not (terminated or truncated):
        observation, reward, terminated, truncated, info = env.step(policy(observation))
        steps += 1
    assert terminated and not truncated and steps < 50
    assert info["is_success"] and reward == 0.0
    # By default an episode runs to its time limit even when solved (HER needs that).
    env = gym.make("PandaReach-v0")
    policy = scripted_policy(env)
    observation, _ = env.reset(seed=0)
    outcomes = [env.step(policy(observation))[2:4] for _ in range(50)]
    assert not any(terminated for terminated, _ in outcomes) and outcomes[-1][1]


@pytest.mark.parametrize(
    "action, message",
    [
        (np.array([np.nan, 0.0, 0.0]), "finite"),
        (np.array([np.inf, 0.0, 0.0]), "finite"),
        (np.zeros(4), "shape"),
        (np.zeros((1, 3)), "shape"),
    ],
)
def test_bad_actions_raise(action, message):
    env = gym.make("PandaPush-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.step(action)


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        ({"distance_threshold": -0.01}, ValueError, "distance_threshold"),
        ({"distance_threshold": 0.0}, ValueError, "distance_threshold"),
        ({"distance_threshold": float("nan")}, ValueError, "distance_threshold"),
        ({"distance_threshold": float("inf")}, ValueError, "distance_threshold"),
        ({"distance_threshold": "1cm"}, ValueError, "distance_threshold"),
        ({"precision": "sloppy"}, ValueError, "unknown precision preset 'sloppy'"),
        ({"rotation_threshold": 0.1}, ValueError, "no orientation goal"),
        ({"reward_type": "shaped"}, ValueError, "reward_type"),
        ({"max_step_size": 0.0}, ValueError, "max_step_size"),
        ({"distanse_threshold": 0.01}, TypeError, "distanse_threshold"),
    ],
)
def test_bad_arguments_fail_at_make(kwargs, error, message):
    with pytest.raises(error, match=message):
        gym.make("PandaPush-v0", **kwargs)


def test_bad_thresholds_rejected_by_set_thresholds():
    env = gym.make("PandaPush-v0").unwrapped
    with pytest.raises(ValueError, match="distance_threshold"):
        env.set_thresholds(distance_threshold=-1.0)
    assert env.distance_threshold == 0.05


def test_unknown_task_name():
    with pytest.raises(gym.error.NameNotFound):
        gym.make("PandaPsuh-v0")
    with pytest.raises(ValueError, match="unknown environment 'PandaPsuh-v0'; known: PandaReach-v0"):
        get_spec("PandaPsuh-v0")


def test_physics_divergence_ends_episode_with_flag():
    env = gym.make("PandaPush-v0")
    observation, _ = env.reset(seed=0)
    env.unwrapped.data.qvel[:] = 1e12  # a state MuJoCo cannot integrate
    observation, reward, terminated, truncated, info = env.step(np.zeros(3, dtype=np.float32))
    assert info["physics_error"] is True
    assert truncated and not terminated
    assert all(np.isfinite(value).all() for value in observation.values())
    assert reward in (0.0, -1.0)
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(np.zeros(3, dtype=np.float32))
    _, info = env.reset(seed=1)  # the env recovers
    assert "physics_error" not in info


def test_rgb_array_rendering_shows_goal_marker():
    env = gym.make("PandaReach-v0", render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    image = env.render()
    assert image.shape == (120, 160, 3) and image.dtype == np.uint8
    assert image.std() > 10  # a real picture, not a blank buffer
    env.close()


@pytest.mark.parametrize("env_id", ["PandaReach-v0", "PandaPickAndPlace-v0"])
def test_a_step_reads_poses_and_velocities_of_the_state_it_ends_in(env_id):
    """After ``step``, the TCP pose and velocity and the observation agree with the kinematics of the final
    ``qpos`` / ``qvel`` (``mj_step`` alone leaves them from the last substep's start, 2 ms old)."""
    import mujoco

    env = gym.make(env_id).unwrapped
    env.reset(seed=0)
    for _ in range(4):  # a full-speed move, where a 2 ms lag is 2 mm
        observation, *_ = env.step(np.ones(env.action_space.shape, dtype=np.float32))
    read = env.robot.tcp_position.copy(), env.robot.tcp_linear_velocity.copy()
    fresh = mujoco.MjData(env.model)
    fresh.qpos[:], fresh.qvel[:], fresh.act[:] = env.data.qpos, env.data.qvel, env.data.act
    mujoco.mj_forward(env.model, fresh)
    tcp = env.robot.tcp_site
    velocity = np.zeros(6)
    mujoco.mj_objectVelocity(env.model, fresh, mujoco.mjtObj.mjOBJ_SITE, tcp, velocity, 0)
    assert np.linalg.norm(velocity[3:]) > 0.5  # m/s: moving fast enough that a lag would show
    np.testing.assert_allclose(read[0], fresh.site_xpos[tcp], atol=1e-12)
    np.testing.assert_allclose(read[1], velocity[3:], atol=1e-9)
    np.testing.assert_allclose(observation["observation"][:3], fresh.site_xpos[tcp], atol=1e-6)  # float32


def test_dynamics_fingerprint_tells_dynamics_apart_and_ignores_thresholds():
    fingerprint = gym.make("PandaPush-v0").unwrapped.dynamics_fingerprint
    assert len(fingerprint) == 16 and int(fingerprint, 16) >= 0
    assert gym.make("PandaPush-v0").unwrapped.dynamics_fingerprint == fingerprint
    assert gym.make("PandaPush-v0", distance_threshold=0.005).unwrapped.dynamics_fingerprint == fingerprint
    changed = [
        gym.make("PandaPush-v0", max_step_size=0.04),
        gym.make("PandaPush-v0", n_substeps=10),
        gym.make("PandaPush-v0", block_gripper=False),
        gym.make("PandaPickAndPlace-v0"),
    ]
    assert len({env.unwrapped.dynamics_fingerprint for env in changed} | {fingerprint}) == len(changed) + 1
    env = gym.make("PandaPush-v0").unwrapped
    env.model.geom_friction[:, 0] *= 1.01  # a model change alone
    assert env.dynamics_fingerprint != fingerprint


def test_fingerprint_components_say_which_input_changed():
    # benchmarks/fingerprint_parts.py tells two machines' fingerprints apart by their components: a change of
    # one model array shows in that component alone, and the fingerprint is the hash of all of them in order
    from panda_precision_bench.fingerprint import fingerprint_components

    env = gym.make("PandaPush-v0").unwrapped
    before = fingerprint_components(env)
    labels = [component.label for component in before]
    assert len(set(labels)) == len(labels) and "reset4.observation" in labels and "controller" in labels
    env.model.geom_friction[:, 0] *= 1.01
    after = fingerprint_components(env)
    assert [a.label for a, b in zip(before, after, strict=True) if a.data != b.data] == ["geom_friction"]
    assert hashlib.sha256(b"".join(c.data for c in after)).hexdigest()[:16] == env.dynamics_fingerprint


def test_the_fingerprint_hashes_the_inputs_it_is_given():
    # the env gathers what is hashed; the fingerprint module only hashes it, so a caller may hash inputs of
    # its own making: a change of one of them shows in that component alone
    import dataclasses

    from panda_precision_bench.fingerprint import components_of, fingerprint_components, fingerprint_of

    env = gym.make("PandaPush-v0").unwrapped
    inputs = env.fingerprint_inputs()
    assert list(inputs.resets) == [0, 1, 2, 3, 4]
    assert fingerprint_of(components_of(inputs)) == env.dynamics_fingerprint
    assert [c.data for c in components_of(inputs)] == [c.data for c in fingerprint_components(env)]
    changed = dataclasses.replace(inputs, settings={**inputs.settings, "n_substeps": 10})
    before, after = components_of(inputs), components_of(changed)
    assert [a.label for a, b in zip(before, after, strict=True) if a.data != b.data] == ["settings"]


def test_fingerprint_does_not_depend_on_where_the_model_files_lie_but_on_what_they_hold(tmp_path: Path):
    # MuJoCo keeps the mesh files' paths in the model, so the path buffer's size and the addresses into it
    # depend on the install location's length: the fingerprint leaves them out and hashes the files instead
    from panda_precision_bench.assets import panda_description_dir
    from panda_precision_bench.robot import model_source_files

    installed = gym.make("PandaPush-v0").unwrapped
    longer = tmp_path / ("a-longer-install-path-" * 4) / "panda_description"
    longer.parent.mkdir()
    longer.symlink_to(panda_description_dir())
    copy = tmp_path / "copy"
    for name, path in model_source_files().items():
        (copy / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(path, copy / name)

    def fingerprint(description: Path) -> tuple[str, int]:
        with robot_description(description):
            env = gym.make("PandaPush-v0").unwrapped
            return env.dynamics_fingerprint, env.model.npaths

    through_longer, npaths = fingerprint(longer)
    assert through_longer == installed.dynamics_fingerprint and npaths != installed.model.npaths
    assert fingerprint(copy)[0] == installed.dynamics_fingerprint  # equal files elsewhere
    for name, offset in (("meshes/collision/hand.stl", 10), ("urdf/panda.urdf", 30)):  # STL header, a comment
        original = (copy / name).read_bytes()
        changed = bytearray(original)
        changed[offset] ^= 0x01
        (copy / name).write_bytes(bytes(changed))
        assert fingerprint(copy)[0] != installed.dynamics_fingerprint, name
        (copy / name).write_bytes(original)


def test_fingerprint_rounding_ignores_noise_below_the_arrays_scale():
    from panda_precision_bench.fingerprint import _canonical

    values = np.array([0.8, -0.25, 5.6e-17, 1e-8])  # a computed zero's noise beside unit-scale values
    noisy = values * (1 + np.array([1, -1, 0, 1]) * 2.0**-52) + np.array([0, 0, -1.4e-17, 0])
    assert _canonical(noisy) == _canonical(values)
    assert _canonical(values + [0, 0, 0, 1e-9]) != _canonical(values)  # 1e-9 of 0.8 is kept
    assert _canonical(np.array([1e-8])) != _canonical(np.array([1.1e-8]))  # small arrays keep their own scale
    assert _canonical(np.array([np.inf, -np.inf, np.nan])) != _canonical(np.array([-np.inf, np.inf, np.nan]))


def test_fingerprint_does_not_depend_on_the_cpus_numpy_and_openblas_code():
    # recipe 1 rounded through NumPy's log10, whose AVX-512 code gave other fingerprints than an AVX2-only
    # CPU for the same inputs. Here a second process runs the code an AVX2-only CPU runs (NumPy's AVX-512
    # dispatch off, OpenBLAS on its Haswell kernels); that it really runs other code shows in NumPy's arctan2
    from panda_precision_bench.fingerprint import avx2_code_settings

    settings = avx2_code_settings()
    if not settings:
        pytest.skip("this CPU runs NumPy's AVX2 code only: there is no second code path to compare with")
    env_ids = ["PandaReach-v0", "PandaPush-v0", "PandaPickAndPlaceRotate-v0"]
    angles = np.random.default_rng(0).normal(size=(2, 4096))
    script = (
        "import sys, hashlib, numpy as np, gymnasium as gym, panda_precision_bench\n"
        "angles = np.random.default_rng(0).normal(size=(2, 4096))\n"
        "print(hashlib.sha256(np.arctan2(*angles).tobytes()).hexdigest())\n"
        "print(*(gym.make(e).unwrapped.dynamics_fingerprint for e in sys.argv[1:]))\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", script, *env_ids], env={**os.environ, **settings}, capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr
    arctan_digest, fingerprints = result.stdout.splitlines()
    assert arctan_digest != hashlib.sha256(np.arctan2(*angles).tobytes()).hexdigest()
    assert fingerprints.split() == [gym.make(e).unwrapped.dynamics_fingerprint for e in env_ids]


def test_numpy_dispatch_targets_read_privately_agree_with_numpys_public_report(monkeypatch):
    # avx2_code_settings reads NumPy's private CPU tables through numpy_dispatch_targets alone; where they are
    # gone it reads show_config's report of the same tables. On the NumPy installed both must agree, so the
    # fallback is known to work before a NumPy release takes the private tables away
    from panda_precision_bench import fingerprint

    private = fingerprint.numpy_dispatch_targets()
    reported = fingerprint._reported_dispatch_targets()
    if np.lib.NumpyVersion(np.__version__) >= "2.0.0":
        assert private, "numpy._core._multiarray_umath no longer has __cpu_dispatch__: the fallback is in use"
    assert private == reported
    monkeypatch.setitem(sys.modules, "numpy._core._multiarray_umath", None)  # `import` raises ImportError
    assert fingerprint.numpy_dispatch_targets() == reported
    settings = fingerprint.avx2_code_settings()
    assert set(settings) <= {"NPY_DISABLE_CPU_FEATURES", "OPENBLAS_CORETYPE"}
    assert all(private[target] for target in settings.get("NPY_DISABLE_CPU_FEATURES", "").split())


def test_computing_the_fingerprint_leaves_the_env_as_it_was():
    first, second = gym.make("PandaPush-v0"), gym.make("PandaPush-v0")
    actions = _random_actions(first, 20)
    first.reset(seed=3), second.reset(seed=3)
    assert first.unwrapped.dynamics_fingerprint  # computed mid-episode on one env only
    for action in actions:
        a, b = first.step(action)[0], second.step(action)[0]
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])


def test_actions_outside_the_box_are_clipped_to_it_as_in_panda_gym():
    big, unit = gym.make("PandaPickAndPlace-v0"), gym.make("PandaPickAndPlace-v0")
    big.reset(seed=1), unit.reset(seed=1)
    action = np.array([5.0, -3.0, 1.5, -7.0], dtype=np.float32)
    for _ in range(3):
        a, b = big.step(action)[0], unit.step(np.clip(action, -1.0, 1.0))[0]
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])
    with pytest.raises(ValueError):
        big.step(np.array([np.nan, 0.0, 0.0, 0.0], dtype=np.float32))


def test_rendering_without_an_opengl_context_says_how_to_get_one():
    script = (
        "import gymnasium, panda_precision_bench\n"
        "env = gymnasium.make('PandaReach-v0', render_mode='rgb_array')\n"
        "env.reset(seed=0)\n"
        "env.render()\n"
    )
    environ = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY")}
    result = subprocess.run([sys.executable, "-c", script], env=environ, capture_output=True, text=True)
    if result.returncode == 0:
        pytest.skip("this machine makes an OpenGL context without MUJOCO_GL (it has a display)")
    assert "RuntimeError: rendering needs an OpenGL context" in result.stderr
    assert "set MUJOCO_GL=egl" in result.stderr
