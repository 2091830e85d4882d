"""PyTorch's default initialisation for the sbx backend's networks (the ``network_init`` run setting).

sb3's TQC builds its actor and critics from ``torch.nn.Linear`` layers, which PyTorch initialises with
U(-b, b), b = 1 / sqrt(fan_in), for weights and biases alike. sbx builds the same networks from flax's
``nn.Dense``: LeCun-normal kernels (standard deviation 1 / sqrt(fan_in)) and zero biases. With flax's
initialisation sbx learns more slowly than sb3, with PyTorch's like sb3 (the measured comparison:
``docs/results_history.md``). ``network_init="torch"``
redraws every dense layer of a newly built sbx TQC that way, so both backends start from one distribution;
``"flax"`` keeps sbx's own. A loaded model keeps its saved weights: the setting acts on new runs only.
"""

from __future__ import annotations

from typing import Any

from baselines.agent.run_settings import settings_problems
from baselines.errors import UserError

__all__ = ["torch_style_params", "use_network_init"]

#: The flax train states of an sbx TQC policy that hold dense layers (its entropy coefficient holds none).
_SBX_NETWORK_STATES = ("actor_state", "qf1_state", "qf2_state")


def torch_style_params(params: Any, key: Any) -> Any:
    """``params`` (a flax parameter tree) with every dense layer's ``kernel`` (shape ``(..., fan_in,
    features)``) and ``bias`` drawn from U(-1/sqrt(fan_in), 1/sqrt(fan_in)) in float32 with the jax PRNG
    ``key``; every other leaf unchanged."""
    import jax
    import jax.numpy as jnp
    from flax import traverse_util

    flat = traverse_util.flatten_dict(params)
    fan_ins = {path[:-1]: leaf.shape[-2] for path, leaf in flat.items() if path[-1] == "kernel"}
    redrawn = {}
    for index, path in enumerate(sorted(flat)):  # sorted: the same draw for the same tree, whatever its order
        leaf = flat[path]
        layer = path[:-1]
        if path[-1] in ("kernel", "bias") and layer in fan_ins:
            bound = 1.0 / fan_ins[layer] ** 0.5
            leaf = jax.random.uniform(jax.random.fold_in(key, index), leaf.shape, jnp.float32, -bound, bound)
        redrawn[path] = leaf
    return traverse_util.unflatten_dict(redrawn)


def use_network_init(model: Any, network_init: str, backend: str, seed: int) -> None:
    """Give the newly built TQC ``model`` of ``backend`` the ``network_init`` initialisation (module
    docstring), drawn from ``seed``; critics' target networks are set equal to the critics, as at
    construction. :class:`UserError` for an unknown value or ``flax`` on sb3."""
    problems = settings_problems({"backend": backend, "network_init": network_init})
    if problems:
        raise UserError(f"--network-init {network_init}: {'; '.join(problems)}")
    if backend != "sbx" or network_init != "torch":  # sb3 is PyTorch already; sbx's own is flax's
        return
    import jax

    key = jax.random.PRNGKey(seed)
    for index, name in enumerate(_SBX_NETWORK_STATES):
        state = getattr(model.policy, name)
        params = torch_style_params(state.params, jax.random.fold_in(key, index))
        state = state.replace(params=params)
        if hasattr(state, "target_params"):
            state = state.replace(target_params=params)
        setattr(model.policy, name, state)
