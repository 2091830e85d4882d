"""The initialisation experiment of baselines/README.md (Backends); not part of the package.

Gives sbx's networks PyTorch's default ``nn.Linear`` initialisation, U(-1/sqrt(fan_in), 1/sqrt(fan_in)) for
kernels and biases, instead of flax's LeCun-normal kernels and zero biases, to test whether initialisation
explains why sbx learns 5 mm Reach more slowly than sb3. Active only with ``PPB_TORCH_INIT=1``, in every
Python process that finds this directory on ``PYTHONPATH`` (sbx looks ``nn.Dense`` up at call time, so
replacing ``flax.linen.Dense`` suffices)::

    PYTHONPATH=benchmarks/sbx_torch_init:. PPB_TORCH_INIT=1 ppb sweep --backend sbx ...
"""

import os

if os.environ.get("PPB_TORCH_INIT") == "1":
    import flax.linen as nn
    import jax
    import jax.numpy as jnp

    def _uniform(bound):
        return lambda key, shape, dtype=jnp.float32: jax.random.uniform(key, shape, dtype, -bound, bound)

    class TorchInitDense(nn.Dense):
        @nn.compact
        def __call__(self, inputs):
            fan_in = inputs.shape[-1]
            bound = 1.0 / fan_in**0.5
            kernel = self.param("kernel", _uniform(bound), (fan_in, self.features), self.param_dtype)
            bias = self.param("bias", _uniform(bound), (self.features,), self.param_dtype)
            return inputs @ kernel + bias

    nn.Dense = TorchInitDense
