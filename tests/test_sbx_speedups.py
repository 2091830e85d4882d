"""The sbx speed-ups (:mod:`baselines.agent.sbx_speedups`) change nothing a training computes: the same keys, the
same actions, the same parameters after a short training, and saved models that do not name them."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from baselines.agent import sbx_speedups
from baselines.agent.envs import make_goal_vec_env, task_spec
from baselines.agent.presets import SMALL
from baselines.agent.strategies import get_strategy
from tests.conftest import needs_sbx

#: A short training: past ``learning_starts`` by a few hundred gradient steps, on small batches.
LEARNING_STARTS, TRAINING_STEPS = 100, 200


def _model(speedups: bool) -> Any:
    from sbx import TQC

    spec = task_spec("PandaReach-v0")
    env = make_goal_vec_env("PandaReach-v0", 1, spec.distance_threshold, spec.rotation_threshold)
    kwargs = SMALL.tqc_kwargs(get_strategy("next_future"), "sbx")
    policy_kwargs = {**kwargs.get("policy_kwargs", {}), "net_arch": [64, 64]}
    kwargs.update(learning_starts=LEARNING_STARTS, batch_size=64, policy_kwargs=policy_kwargs)
    model = TQC("MultiInputPolicy", env, seed=3, verbose=0, **kwargs)
    if speedups:
        sbx_speedups.use_sbx_speedups(model, "sbx")
        assert type(model).__name__ == "TQCWithFastPredict"
    return model


def _trained(speedups: bool) -> dict[str, Any]:
    """What a short training leaves: the actions taken, every parameter, the PRNG keys, the last losses and
    the deterministic and stochastic actions for a batch of observations."""
    import jax

    model = _model(speedups)
    steps = LEARNING_STARTS + TRAINING_STEPS
    model.learn(steps)
    losses = {key: value for key, value in model.logger.name_to_value.items() if key.startswith("train/")}
    policy = model.policy
    observations = {key: value[:steps:7] for key, value in model.replay_buffer.observations.items()}
    observations = {key: value.reshape(-1, *value.shape[2:]) for key, value in observations.items()}
    result = {
        "actions": model.replay_buffer.actions[:steps].copy(),
        "parameters": [
            np.asarray(leaf)
            for state in (policy.actor_state, policy.qf1_state, policy.qf2_state, model.ent_coef_state)
            for leaf in jax.tree_util.tree_leaves(state.params)
        ],
        "keys": [np.asarray(key) for key in (model.key, policy.key, policy.noise_key)],
        "losses": losses,
        "deterministic": model.predict(observations, deterministic=True)[0],
        "stochastic": model.predict(observations, deterministic=False)[0],
        "policy_key_after": np.asarray(policy.key),
    }
    model.env.close()
    return result


@needs_sbx
def test_split_key_is_reset_noise() -> None:
    """The jitted split gives the keys of sbx's own ``reset_noise``, call after call."""
    model = _model(speedups=False)
    policy = model.policy
    key = policy.key
    for _ in range(20):
        policy.reset_noise()
        key, noise_key = sbx_speedups.split_key(key)
        assert np.asarray(key).tobytes() == np.asarray(policy.key).tobytes()
        assert np.asarray(noise_key).tobytes() == np.asarray(policy.noise_key).tobytes()
    model.env.close()


@needs_sbx
def test_fast_predict_is_sbx_predict() -> None:
    """Stochastic and deterministic actions, for one observation and a batch, equal sbx's ``predict``."""
    model = _model(speedups=False)
    policy = model.policy
    observation = model.env.reset()
    batch = {key: np.repeat(value, 5, axis=0) for key, value in observation.items()}
    for obs in (observation, batch, {key: value[0] for key, value in observation.items()}):
        for deterministic in (True, False):
            key = policy.key
            expected, _ = policy.predict(obs, deterministic=deterministic)
            expected_keys = np.asarray(policy.key), np.asarray(policy.noise_key)
            policy.key = key
            actual, _ = sbx_speedups.fast_policy_predict(policy, obs, deterministic=deterministic)
            assert actual.shape == expected.shape and actual.tobytes() == expected.tobytes()
            assert np.asarray(policy.key).tobytes() == expected_keys[0].tobytes()
            assert np.asarray(policy.noise_key).tobytes() == expected_keys[1].tobytes()
    model.env.close()


@needs_sbx
def test_training_with_speedups_is_bit_identical() -> None:
    """A short training with the speed-ups takes the same actions and ends with the same parameters, keys
    and losses as one without."""
    plain, fast = _trained(speedups=False), _trained(speedups=True)
    assert plain["actions"].tobytes() == fast["actions"].tobytes()
    for a, b in zip(plain["parameters"], fast["parameters"], strict=True):
        assert a.tobytes() == b.tobytes()
    for a, b in zip(plain["keys"], fast["keys"], strict=True):
        assert a.tobytes() == b.tobytes()
    assert plain["losses"] == fast["losses"]
    for name in ("deterministic", "stochastic", "policy_key_after"):
        assert plain[name].tobytes() == fast[name].tobytes(), name


@needs_sbx
def test_saved_model_does_not_name_the_speedups(tmp_path: Path) -> None:
    """A model saved with the speed-ups names neither them nor their class, and loads as a plain sbx TQC."""
    from sbx import TQC

    from baselines.agent.learner import load_policy

    model = _model(speedups=True)
    model.save(tmp_path / "model.zip")
    with zipfile.ZipFile(tmp_path / "model.zip") as archive:
        data = archive.read("data").decode()
    assert "sbx_speedups" not in data and "FastPredict" not in data
    json.loads(data)
    loaded = load_policy(tmp_path / "model.zip", "cpu", "sbx")
    assert type(loaded) is TQC
    model.env.close()


@pytest.mark.parametrize("value", ["off", "0", ""])
def test_compilation_cache_off(monkeypatch: pytest.MonkeyPatch, value: str) -> None:
    monkeypatch.setenv(sbx_speedups.XLA_CACHE_ENV, value)
    assert sbx_speedups.compilation_cache_dir() is None


def test_compilation_cache_dir(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """The cache's directory is under the variable's path, or the user's cache directory, per machine."""
    monkeypatch.setenv(sbx_speedups.XLA_CACHE_ENV, str(tmp_path / "xla"))
    path = sbx_speedups.compilation_cache_dir()
    assert path is not None and path.parent == tmp_path / "xla" and len(path.name) == 16
    monkeypatch.delenv(sbx_speedups.XLA_CACHE_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    assert sbx_speedups.compilation_cache_dir() == tmp_path / "cache" / "panda_precision_bench" / "xla" / path.name
