"""Mixed precision (``--matmul-dtype bfloat16``): bfloat16 matrix products in the gradient steps, float32
everywhere else, recorded by the run, kept on resume, refused where it is not implemented; for the sb3
backend (torch autocast) and the sbx backend (a flax interceptor of ``nn.Dense``)."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.logger import configure

from baselines.agent.envs import make_goal_vec_env, task_spec
from baselines.agent.mixed_precision import use_matmul_dtype
from baselines.commands import leaderboard, train
from baselines.errors import UserError
from baselines.experiments import training
from baselines.experiments.rundir import RunDir
from tests.conftest import needs_sbx

#: An sb3 run (the torch path: autocast); the sbx path is tested on built models below.
FLAGS = ["--backend", "sb3", "--env", "PandaReach-v0", "--strategy", "next_future", "--preset", "small",
         "--eval-freq", "550", "--eval-episodes", "2", "--no-progress", "--device", "cpu", "--matmul-dtype",
         "bfloat16"]  # fmt: skip


@pytest.mark.slow
def test_bfloat16_gradient_steps_keep_float32_weights_and_losses(tmp_path: Path, capsys) -> None:
    out = tmp_path / "run"
    assert train.main([*FLAGS, "--timesteps", "1100", "--out", str(out)]) == 0
    run = RunDir(out)
    assert run.read_config_json()["matmul_dtype"] == "bfloat16"

    env = training._train_env(run.read_config())
    model, _, _ = training.load_checkpoint(run, env, "cpu")  # resuming applies it again
    assert type(model).__name__ == "TQCBFloat16Matmuls"
    seen: dict[str, object] = {}
    critic = model.policy.critic

    def record(module, inputs, output) -> None:  # runs after the float32 cast of the last layer
        seen["autocast"] = th.is_autocast_enabled("cpu")
        seen["dtype"] = output.dtype

    critic.register_forward_hook(record)
    before = [parameter.detach().clone() for parameter in critic.parameters()]
    model.set_logger(configure(None, []))
    model.train(gradient_steps=1, batch_size=64)
    env.close()
    assert seen == {"autocast": True, "dtype": th.float32}
    assert all(parameter.dtype == th.float32 for parameter in critic.parameters())
    assert any(not th.equal(a, b) for a, b in zip(before, critic.parameters(), strict=True))

    assert train.main(["--out", str(out), "--resume", "--matmul-dtype", "float32", "--no-progress"]) == 2
    assert "has matmul_dtype='bfloat16', not 'float32'" in capsys.readouterr().err
    board = tmp_path / "board"  # the leaderboard keys entries by the dtype: such a run gets its own
    assert leaderboard.main(["--dir", str(board), "add", str(out), "--allow-dirty"]) == 0
    assert "_sb3-bfloat16_" in capsys.readouterr().out


def test_unknown_dtypes_and_backends_are_refused() -> None:
    with pytest.raises(UserError, match="unknown backend .jax. \\(sb3 or sbx\\)"):
        use_matmul_dtype(object(), "bfloat16", "jax")
    for backend in ("sb3", "sbx"):
        with pytest.raises(UserError, match="unknown matmul dtype 'float16'"):
            use_matmul_dtype(object(), "float16", backend)
    use_matmul_dtype(object(), "float32", "sbx")  # float32: nothing to do


# --- sbx (jax, flax) ------------------------------------------------------------------------------------


def _bfloat16_rounded(array) -> np.ndarray:
    """``array`` rounded to bfloat16, in float64: what a bfloat16 product's operands hold."""
    import jax.numpy as jnp

    return np.asarray(jnp.asarray(array).astype(jnp.bfloat16).astype(jnp.float32), dtype=np.float64)


def _dot_generals(jaxpr) -> list:
    """The ``dot_general`` equations of ``jaxpr`` and of the jaxprs nested in it."""
    import jax

    found = []
    for eqn in jaxpr.eqns:
        if eqn.primitive.name == "dot_general":
            found.append(eqn)
        for value in eqn.params.values():
            for inner in value if isinstance(value, tuple | list) else [value]:
                if isinstance(inner, jax.extend.core.ClosedJaxpr):
                    found += _dot_generals(inner.jaxpr)
                elif isinstance(inner, jax.extend.core.Jaxpr):
                    found += _dot_generals(inner)
    return found


@needs_sbx
def test_intercepted_dense_multiplies_bfloat16_operands_into_float32_forward_and_backward() -> None:
    import flax.linen as nn
    import jax
    import jax.numpy as jnp

    from baselines.agent.mixed_precision import bfloat16_apply, bfloat16_dense

    dense = nn.Dense(40)
    x = jax.random.normal(jax.random.key(0), (64, 48))
    params = dense.init(jax.random.key(1), x)
    with nn.intercept_methods(bfloat16_dense):  # the interceptor creates the layer's usual parameters
        same = dense.init(jax.random.key(1), x)
    assert jax.tree.all(jax.tree.map(lambda a, b: bool(jnp.array_equal(a, b)), params, same))
    kernel, bias = (np.asarray(params["params"][name], dtype=np.float64) for name in ("kernel", "bias"))
    cotangent = jax.random.normal(jax.random.key(2), (64, 40))

    def loss(apply, params, x):
        return (apply(params, x) * cotangent).sum()

    apply16 = bfloat16_apply(dense.apply)
    y32, y16 = dense.apply(params, x), jax.jit(apply16)(params, x)
    assert y16.dtype == jnp.float32 and not np.array_equal(y16, y32)  # bfloat16 is really used
    # bfloat16 operands, float32 accumulation: the float64 product of the rounded operands, to float32's error
    expected = _bfloat16_rounded(x) @ _bfloat16_rounded(kernel) + bias
    np.testing.assert_allclose(y16, expected, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(y16, y32, rtol=0, atol=0.02 * float(np.abs(y32).max()))
    assert np.abs(y32 - expected).max() > 10 * np.abs(y16 - expected).max()  # float32 is not that product

    (d_params16, dx16), (d_params32, dx32) = (
        jax.jit(jax.grad(functools.partial(loss, apply), argnums=(0, 1)))(params, x)
        for apply in (apply16, dense.apply)
    )
    g = _bfloat16_rounded(cotangent)
    # the custom vjp: g W^T and x^T g are bfloat16-operand products too
    np.testing.assert_allclose(dx16, g @ _bfloat16_rounded(kernel).T, rtol=1e-5, atol=1e-4)
    np.testing.assert_allclose(d_params16["params"]["kernel"], _bfloat16_rounded(x).T @ g, rtol=1e-5, atol=1e-4)
    np.testing.assert_allclose(d_params16["params"]["bias"], d_params32["params"]["bias"], rtol=1e-5, atol=1e-5)
    for grad16, grad32 in ((dx16, dx32), (d_params16["params"]["kernel"], d_params32["params"]["kernel"])):
        assert grad16.dtype == jnp.float32 and not np.array_equal(grad16, grad32)
        np.testing.assert_allclose(grad16, grad32, rtol=0, atol=0.02 * float(np.abs(grad32).max()))

    # and all three products of the gradient are written so: bfloat16 operands, float32 results
    jaxpr = jax.make_jaxpr(jax.grad(functools.partial(loss, apply16), argnums=(0, 1)))(params, x).jaxpr
    dots = _dot_generals(jaxpr)
    assert len(dots) == 3
    for eqn in dots:
        assert [var.aval.dtype for var in eqn.invars] == [jnp.bfloat16, jnp.bfloat16]
        assert eqn.params["preferred_element_type"] == jnp.float32
    assert len(_dot_generals(jax.make_jaxpr(functools.partial(loss, dense.apply))(params, x).jaxpr)) == 1


def _tiny_sbx_tqc(env):
    """An sbx TQC with small networks whose replay buffer holds 64 random steps (no gradient step yet)."""
    from sbx import TQC

    model = TQC("MultiInputPolicy", env, seed=0, learning_starts=64, batch_size=64, buffer_size=1000,
                policy_kwargs={"net_arch": [64, 64], "n_quantiles": 5})  # fmt: skip
    model.learn(64)
    model.set_logger(configure(None, []))
    return model


STATES = ("actor_state", "qf1_state", "qf2_state")


def _train_state(model) -> tuple:
    policy = model.policy
    return (*(getattr(policy, name) for name in STATES), model.ent_coef_state, model.key, model._n_updates)


def _set_train_state(model, state: tuple) -> None:
    for name, value in zip(STATES, state, strict=False):
        setattr(model.policy, name, value)
    model.ent_coef_state, model.key, model._n_updates = state[len(STATES) :]


def _params(model) -> list:
    import jax

    return jax.tree.leaves([getattr(model.policy, name).params for name in STATES])


@pytest.fixture
def reach_env():
    spec = task_spec("PandaReach-v0")
    env = make_goal_vec_env("PandaReach-v0", 1, spec.distance_threshold, spec.rotation_threshold)
    yield env
    env.close()


@pytest.mark.slow
@needs_sbx
def test_sbx_bfloat16_gradient_steps_keep_float32_params_and_act_in_float32(reach_env) -> None:
    import jax

    from baselines.agent.mixed_precision import bfloat16_apply

    model = _tiny_sbx_tqc(reach_env)
    start, before = _train_state(model), _params(model)
    float32 = []
    for _ in range(2):  # float32 steps from one state are bit for bit reproducible
        _set_train_state(model, start)
        np.random.seed(0)  # the replay buffer's sampling
        model.train(gradient_steps=2, batch_size=64)
        float32.append(_params(model))
    assert all(np.array_equal(a, b) for a, b in zip(*float32, strict=True))
    float32 = float32[0]
    _set_train_state(model, start)

    use_matmul_dtype(model, "bfloat16", "sbx")
    assert type(model).__name__ == "TQCBFloat16Matmuls"
    np.random.seed(0)
    model.train(gradient_steps=2, batch_size=64)  # the same batches from the same state
    bfloat16 = _params(model)
    assert all(param.dtype == np.float32 for param in bfloat16)
    assert all(not np.array_equal(a, b) for a, b in zip(before, bfloat16, strict=True))  # it trained
    # ... but not as the float32 step did: the interceptor was applied in train()
    assert any(not np.array_equal(a, b) for a, b in zip(float32, bfloat16, strict=True))
    for a, b, initial in zip(float32, bfloat16, before, strict=True):  # Adam's steps, nearly the float32 ones
        assert np.abs((b - initial) - (a - initial)).mean() < 0.25 * np.abs(a - initial).mean()
    # the float32 apply_fns are back, and the jitted update does not compile again for the next steps
    assert all(
        getattr(model.policy, name).apply_fn is state.apply_fn
        for name, state in zip(STATES, start[:3], strict=True)
    )
    model.train(gradient_steps=2, batch_size=64)  # sbx compiles again once: a new state's step is an int
    compiled = type(model)._train.__func__._cache_size()
    for _ in range(2):
        model.train(gradient_steps=2, batch_size=64)
    assert type(model)._train.__func__._cache_size() == compiled

    # acting is float32: bit for bit a float32 apply of the trained params
    observation, _ = model.policy.prepare_obs(reach_env.reset())
    params = model.policy.actor_state.params
    actions = model.policy._predict(observation, deterministic=True)
    float32_actions = jax.jit(lambda p, o: model.policy.actor.apply(p, o).mode())(params, observation)
    bfloat16_actions = jax.jit(lambda p, o: bfloat16_apply(model.policy.actor.apply)(p, o).mode())(
        params, observation
    )
    assert actions.dtype == np.float32 and np.array_equal(actions, float32_actions)
    assert not np.array_equal(actions, bfloat16_actions)  # which a bfloat16 apply would not be


@pytest.mark.slow
@needs_sbx
def test_sbx_bfloat16_model_saves_float32_params_and_loads_plain(reach_env, tmp_path: Path) -> None:
    import jax
    import jax.numpy as jnp
    from sbx import TQC

    model = _tiny_sbx_tqc(reach_env)
    use_matmul_dtype(model, "bfloat16", "sbx")
    model.train(gradient_steps=1, batch_size=64)
    model.save(tmp_path / "model.zip")
    model.save_replay_buffer(tmp_path / "buffer.pkl")

    loaded = TQC.load(tmp_path / "model.zip", env=reach_env)  # as training.load_checkpoint does
    assert type(loaded) is TQC
    saved = _params(loaded)
    assert all(a.dtype == np.float32 and np.array_equal(a, b) for a, b in zip(saved, _params(model), strict=True))
    assert all(
        type(getattr(loaded.policy, name).apply_fn).__name__ == "method" for name in STATES
    )  # flax's bound Module.apply, not the bfloat16 wrapper
    use_matmul_dtype(loaded, "bfloat16", "sbx")  # what resuming does
    assert type(loaded).__name__ == "TQCBFloat16Matmuls" and isinstance(loaded, TQC)
    loaded.load_replay_buffer(tmp_path / "buffer.pkl")
    loaded.set_logger(configure(None, []))
    loaded.train(gradient_steps=1, batch_size=64)
    assert all(not np.array_equal(a, b) for a, b in zip(saved, _params(loaded), strict=True))
    assert all(param.dtype == np.float32 for param in _params(loaded))
    optimizer_state = jax.tree.leaves([getattr(loaded.policy, name).opt_state for name in STATES])
    assert not any(getattr(leaf, "dtype", None) == jnp.bfloat16 for leaf in optimizer_state)


@pytest.mark.slow
@needs_sbx
def test_sbx_bfloat16_run_records_its_dtype_and_resumes_with_it(tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert train.main([*FLAGS, "--backend", "sbx", "--timesteps", "1100", "--out", str(out)]) == 0
    run = RunDir(out)
    config = run.read_config_json()
    assert config["matmul_dtype"] == "bfloat16" and config["backend"] == "sbx"
    env = training._train_env(run.read_config())
    model, _, _ = training.load_checkpoint(run, env, "cpu")  # resuming applies it again
    env.close()
    classes = type(model).__mro__  # the bfloat16 agent, under the acting speed-up's class (sbx_speedups)
    assert any(
        c.__name__ == "TQCBFloat16Matmuls" and c.__module__ == "baselines.agent.mixed_precision" for c in classes
    )
    assert any(c.__module__.startswith("sbx.") for c in classes)
