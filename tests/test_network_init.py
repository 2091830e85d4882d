"""The ``network_init`` run setting: PyTorch's nn.Linear initialisation for the sbx backend's networks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from baselines.agent import learner
from baselines.agent.network_init import torch_style_params, use_network_init
from baselines.commands import train
from baselines.errors import UserError
from baselines.experiments import training
from baselines.experiments.rundir import RunConfig
from tests.conftest import needs_sbx

#: A one-env Reach run, as its ``config.json`` records it.
CONFIG = RunConfig.from_json(
    {
        "env_id": "PandaReach-v0",
        "strategy": "next_future",
        "preset": "small",
        "distance_threshold": 0.05,
        "rotation_threshold": None,
        "seed": 0,
        "timesteps": 1000,
        "eval_freq": 500,
        "eval_episodes": 2,
        "n_envs": 1,
        "plugins": [],
        "backend": "sbx",
        "matmul_dtype": "float32",
        "network_init": "torch",
    }
)


def _layers(params) -> dict[str, dict[str, np.ndarray]]:
    from flax import traverse_util

    layers: dict[str, dict[str, np.ndarray]] = {}
    for path, leaf in traverse_util.flatten_dict(params).items():
        layers.setdefault("/".join(path[:-1]), {})[path[-1]] = np.asarray(leaf)
    return layers


@needs_sbx
def test_torch_style_params_are_uniform_within_one_over_root_fan_in() -> None:
    import jax
    import jax.numpy as jnp

    params = {"params": {"Dense_0": {"kernel": jnp.zeros((400, 300)), "bias": jnp.zeros(300)},
                         "log_alpha": jnp.full((1,), 0.5)}}  # fmt: skip
    drawn = torch_style_params(params, jax.random.PRNGKey(0))
    kernel, bias = (np.asarray(drawn["params"]["Dense_0"][k]) for k in ("kernel", "bias"))
    bound = 1 / 400**0.5
    for values in (kernel, bias):
        assert values.dtype == np.float32 and np.abs(values).max() <= bound
        assert np.abs(values).max() > 0.98 * bound  # fills the interval: uniform, not normal
    assert kernel.std() == pytest.approx(bound / 3**0.5, rel=0.02)  # U(-b, b) has std b / sqrt(3)
    assert abs(kernel.mean()) < 0.01 * bound
    assert np.asarray(drawn["params"]["log_alpha"]) == pytest.approx([0.5])  # not a dense layer: unchanged
    again = torch_style_params(params, jax.random.PRNGKey(0))
    assert np.array_equal(np.asarray(again["params"]["Dense_0"]["kernel"]), kernel)
    other = torch_style_params(params, jax.random.PRNGKey(1))
    assert not np.array_equal(np.asarray(other["params"]["Dense_0"]["kernel"]), kernel)


@needs_sbx
def test_sbx_with_torch_init_starts_from_sb3s_distribution_layer_by_layer() -> None:
    """Every dense layer of an sbx TQC with ``network_init="torch"`` has the spread of the same layer of an
    sb3 TQC of the same preset (PyTorch's own initialisation), and flax's differs from it."""
    env = training._train_env(CONFIG)
    sb3 = learner.build_agent(env, CONFIG.strategy, CONFIG.preset, CONFIG.seed, "sb3", "cpu")
    torch_layers = [m for m in sb3.policy.modules() if type(m).__name__ == "Linear"]
    sbx = learner.build_agent(env, CONFIG.strategy, CONFIG.preset, CONFIG.seed, "sbx", "cpu")
    flax_actor = _layers(sbx.policy.actor_state.params)
    use_network_init(sbx, "torch", "sbx", seed=0)
    networks = [_layers(getattr(sbx.policy, name).params) for name in ("actor_state", "qf1_state", "qf2_state")]
    layers = [layer for network in networks for layer in network.values()]
    # sb3: actor (2 hidden, mu, log_std), its critic's 2 q-networks (3 layers each) and their targets
    assert len(torch_layers) == 4 + 2 * 2 * 3 and len(layers) == 4 + 2 * 3
    sb3_spreads = sorted(
        (m.in_features, m.out_features, round(float(m.weight.detach().std()), 3)) for m in torch_layers
    )
    for layer in layers:
        fan_in, features = layer["kernel"].shape
        bound = 1 / fan_in**0.5
        assert np.abs(layer["kernel"]).max() <= bound and np.abs(layer["bias"]).max() <= bound
        assert np.any(layer["bias"] != 0)  # flax's biases start at zero, PyTorch's do not
        same_shape = [std for i, o, std in sb3_spreads if (i, o) == (fan_in, features)]
        assert same_shape, (fan_in, features)
        assert float(layer["kernel"].std()) == pytest.approx(same_shape[0], rel=0.15, abs=0.003)
    assert all(not np.any(layer["bias"]) for layer in flax_actor.values())  # sbx's own: zero biases
    for name in ("qf1_state", "qf2_state"):  # the targets start equal to the critics, as at construction
        assert _equal(getattr(sbx.policy, name).params, getattr(sbx.policy, name).target_params)
    rebuilt = learner.build_agent(env, CONFIG.strategy, CONFIG.preset, CONFIG.seed, "sbx", "cpu")
    use_network_init(rebuilt, "torch", "sbx", seed=0)
    assert _equal(rebuilt.policy.actor_state.params, sbx.policy.actor_state.params)  # the seed decides
    env.close()


def _equal(params, others) -> bool:
    import jax

    leaves, other_leaves = jax.tree_util.tree_leaves(params), jax.tree_util.tree_leaves(others)
    return len(leaves) == len(other_leaves) and all(
        np.array_equal(a, b) for a, b in zip(leaves, other_leaves, strict=True)
    )


@needs_sbx
def test_flax_init_keeps_sbxs_own_and_bad_values_are_refused() -> None:
    env = training._train_env(CONFIG)
    sbx = learner.build_agent(env, CONFIG.strategy, CONFIG.preset, CONFIG.seed, "sbx", "cpu")
    before = sbx.policy.actor_state.params
    use_network_init(sbx, "flax", "sbx", seed=0)
    assert _equal(before, sbx.policy.actor_state.params)
    env.close()
    with pytest.raises(UserError, match="'flax' is an sbx option"):
        use_network_init(object(), "flax", "sb3", seed=0)
    with pytest.raises(UserError, match="network_init: unknown value 'xavier'"):
        use_network_init(object(), "xavier", "sbx", seed=0)


def test_train_refuses_flax_init_on_sb3_before_writing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    flags = ["--backend", "sb3", "--env", "PandaReach-v0", "--timesteps", "100", "--no-progress", "--network-init",
             "flax"]  # fmt: skip
    assert train.main([*flags, "--out", str(out)]) == 2
    assert "'flax' is an sbx option" in capsys.readouterr().err and not out.exists()
