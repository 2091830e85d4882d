"""Mixed precision for training: bfloat16 matrix products, float32 weights, activations and losses.

CPUs with AMX (and GPUs) multiply bfloat16 matrices several times faster than float32 ones (here a
2048 x 512 x 512 product: 56 GFLOP/s in float32, 313 under torch's bfloat16 autocast, one thread). With
``matmul_dtype="bfloat16"`` the sb3 backend runs each gradient step under ``torch.autocast`` (its linear
layers multiply in bfloat16) and casts every linear layer's output back to float32, so that activations,
the quantile Huber losses, gradients' accumulation and the Adam updates stay in float32; the weights are
float32 throughout and saved as such. Acting and evaluation stay in float32.

The sbx backend has no such option yet: its networks (``sbx.common.policies``) build their ``nn.Dense``
layers without a ``dtype``.
"""

from __future__ import annotations

import functools
from typing import Any

import torch as th

from baselines.errors import UserError

__all__ = ["DEFAULT_MATMUL_DTYPE", "MATMUL_DTYPES", "use_matmul_dtype"]

MATMUL_DTYPES = ("float32", "bfloat16")
DEFAULT_MATMUL_DTYPE = "float32"


def _float32_output(module: th.nn.Module, inputs: Any, output: th.Tensor) -> th.Tensor:
    return output.float()


def use_matmul_dtype(model: Any, matmul_dtype: str, backend: str) -> None:
    """Make ``model`` (a TQC of ``backend``) train with ``matmul_dtype`` matrix products (module docstring);
    :class:`UserError` for an unknown dtype or one the backend does not offer."""
    if matmul_dtype not in MATMUL_DTYPES:
        raise UserError(f"unknown matmul dtype {matmul_dtype!r}; known: {', '.join(MATMUL_DTYPES)}")
    if matmul_dtype == DEFAULT_MATMUL_DTYPE:
        return
    if backend != "sb3":
        raise UserError(f"--matmul-dtype {matmul_dtype} is implemented for the sb3 backend only, not {backend}")
    for module in model.policy.modules():
        if isinstance(module, th.nn.Linear):
            module.register_forward_hook(_float32_output)
    # A subclass rather than a wrapped attribute: SB3 saves an agent's attributes, never its class.
    model.__class__ = _bfloat16_training(type(model))


@functools.cache
def _bfloat16_training(algorithm: type) -> type:
    """``algorithm`` whose gradient steps run under bfloat16 autocast."""

    def train(self: Any, *args: Any, **kwargs: Any) -> Any:
        with th.autocast(device_type=self.device.type, dtype=th.bfloat16):
            return algorithm.train(self, *args, **kwargs)

    return type(f"{algorithm.__name__}BFloat16Matmuls", (algorithm,), {"train": train})
