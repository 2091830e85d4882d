"""Mixed precision for training: bfloat16 matrix products, float32 weights, activations and losses.

CPUs with bfloat16 units (AMX) and GPUs multiply bfloat16 matrices several times faster than float32 ones;
in jax only with bfloat16 operands and a float32 result (``lax.dot_general(..., preferred_element_type=
float32)``), since XLA upcasts a bfloat16 x bfloat16 -> bfloat16 product (measurements:
``docs/speed_history.md``, Training). With
``matmul_dtype="bfloat16"`` only the gradient steps (``train()``) multiply in bfloat16, and only the
operands of the matrix products are rounded: activations, the quantile Huber losses, the gradients'
accumulation and the Adam updates stay in float32, the weights are float32 throughout and saved as such,
and acting and evaluation (``predict``) run the float32 networks.

* sb3: each gradient step runs under ``torch.autocast`` (its linear layers multiply in bfloat16) and every
  linear layer's output is cast back to float32.
* sbx: sbx's networks (``sbx.common.policies``) build their ``flax.linen.Dense`` layers without a dtype. For
  the gradient steps, the ``apply_fn`` of each of the policy's train states (actor, critics) is wrapped so
  that it applies the network under a :func:`flax.linen.intercept_methods` interceptor
  (:func:`bfloat16_dense`), which computes each plain float32 ``nn.Dense`` from the layer's own parameters
  as ``bfloat16_matmul(x, kernel) + bias``; after the step the float32 ``apply_fn`` is put back.
  :func:`bfloat16_matmul` is a ``jax.custom_vjp`` whose backward products (``g W^T`` and ``x^T g``) are
  bfloat16-operand, float32-result products too: left to autodiff, XLA would run the weight gradient, a
  product over the batch dimension, in float32 (below), which would leave most of the gain unused. The
  wrapper compares equal for equal ``apply_fn``s, so the jitted
  update compiles once for bfloat16 (sbx compiles it once more after the first step, in either dtype); a
  ``param_resets`` rebuild of the states within ``train()`` is wrapped again. Where a product is too small
  for YNNPACK (``g W^T`` with 3 action outputs), XLA runs it in float32 from the rounded operands.

XLA's CPU compiler (jax 0.10) sends a bfloat16 x bfloat16 -> float32 ``dot`` to its fast library (YNNPACK)
only when both operands are row-major and contracted in the standard way (or the right one on its last
dimension); otherwise it upcasts the operands to float32 before layout assignment, whatever their dtype
(``x^T g`` written as a ``dot_general`` over dimension 0, or over a ``transpose``, runs at float32 speed).
:func:`_materialized_transpose` writes the transpose so that XLA copies it into a row-major array first; the
copy costs far less than the float32 product it avoids. The weight gradient is always ``x^T g``, never
``(g^T x)^T``: XLA folds such an outer transpose into the product after its upcasting decision, into a
bfloat16 product that nothing on the CPU runs (``UNIMPLEMENTED: Unsupported element type for
DotThunk::Execute: BF16 x BF16 = F32``). These layout rules are XLA's CPU compiler's of jax 0.10; other
jaxlibs and GPUs may route products otherwise.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from typing import Any

import torch as th

from baselines.agent.run_settings import DEFAULT_MATMUL_DTYPE, MATMUL_DTYPES
from baselines.errors import UserError

__all__ = [
    "bfloat16_apply",
    "bfloat16_dense",
    "bfloat16_matmul",
    "use_matmul_dtype",
]


def _float32_output(module: th.nn.Module, inputs: Any, output: th.Tensor) -> th.Tensor:
    return output.float()


def use_matmul_dtype(model: Any, matmul_dtype: str, backend: str) -> None:
    """Make ``model`` (a TQC of ``backend``) train with ``matmul_dtype`` matrix products (module docstring);
    :class:`UserError` for an unknown dtype or backend."""
    if matmul_dtype not in MATMUL_DTYPES:
        raise UserError(f"unknown matmul dtype {matmul_dtype!r}; known: {', '.join(MATMUL_DTYPES)}")
    if matmul_dtype == DEFAULT_MATMUL_DTYPE:
        return
    if backend == "sb3":
        for module in model.policy.modules():
            if isinstance(module, th.nn.Linear):
                module.register_forward_hook(_float32_output)
        training = _bfloat16_training
    elif backend == "sbx":
        training = _sbx_bfloat16_training
    else:
        raise UserError(f"--matmul-dtype {matmul_dtype}: unknown backend {backend!r} (sb3 or sbx)")
    # A subclass rather than a wrapped attribute: SB3 (and sbx) save an agent's attributes, never its class.
    model.__class__ = training(type(model))


@functools.cache
def _bfloat16_training(algorithm: type) -> type:
    """``algorithm`` (sb3) whose gradient steps run under bfloat16 autocast."""

    def train(self: Any, *args: Any, **kwargs: Any) -> Any:
        with th.autocast(device_type=self.device.type, dtype=th.bfloat16):
            return algorithm.train(self, *args, **kwargs)

    return type(f"{algorithm.__name__}BFloat16Matmuls", (algorithm,), {"train": train, "__module__": __name__})


# --- sbx (jax, flax) ------------------------------------------------------------------------------------
# jax and flax are imported inside the functions: the sb3 backend must not need them.


def _materialized_transpose(a: Any) -> Any:
    """``a.T`` of a matrix, written so that XLA materializes it row-major (a plain ``a.T`` becomes a
    column-major layout, which makes XLA run the product that reads it in float32: module docstring)."""
    rows, columns = a.shape
    return a.reshape(rows, columns, 1).transpose(1, 0, 2).reshape(columns, rows)


def _product(a: Any, b: Any, contract_b: int = 0) -> Any:
    """``a @ b`` (``a @ b.T`` for ``contract_b=1``) of bfloat16 matrices, accumulated and returned in
    float32."""
    import jax.numpy as jnp
    from jax import lax

    return lax.dot_general(a, b, (((1,), (contract_b,)), ((), ())), preferred_element_type=jnp.float32)


@functools.cache
def _bfloat16_matmul_2d() -> Callable[[Any, Any], Any]:
    import jax
    import jax.numpy as jnp

    @jax.custom_vjp
    def matmul(x: Any, kernel: Any) -> Any:
        return _product(x.astype(jnp.bfloat16), kernel.astype(jnp.bfloat16))

    def forward(x: Any, kernel: Any) -> tuple[Any, tuple[Any, Any]]:
        x16, kernel16 = x.astype(jnp.bfloat16), kernel.astype(jnp.bfloat16)
        return _product(x16, kernel16), (x16, kernel16)

    def backward(residuals: tuple[Any, Any], g: Any) -> tuple[Any, Any]:
        x16, kernel16 = residuals
        g16 = g.astype(jnp.bfloat16)
        dx = _product(g16, kernel16, contract_b=1)  # g W^T: W read on its last dimension, no transpose
        # x^T g, not (g^T x)^T even where g is the smaller one to transpose (module docstring: XLA would
        # fold that outer transpose into a product that neither YNNPACK nor its fallback DotThunk runs)
        dkernel = _product(_materialized_transpose(x16), g16)
        return dx, dkernel

    matmul.defvjp(forward, backward)
    return matmul


def bfloat16_matmul(x: Any, kernel: Any) -> Any:
    """``x @ kernel`` over the last dimension of ``x`` (float32) with a 2-D ``kernel`` (float32): the operands
    rounded to bfloat16, the products accumulated and returned in float32, forward and backward (the
    gradients ``g kernel^T`` and ``x^T g`` are such products too)."""
    lead = x.shape[:-1]
    y = _bfloat16_matmul_2d()(x.reshape(-1, x.shape[-1]), kernel)
    return y.reshape(*lead, kernel.shape[1])


def bfloat16_dense(next_fun: Callable[..., Any], args: tuple, kwargs: dict, context: Any) -> Any:
    """A :func:`flax.linen.intercept_methods` interceptor: a plain float32 ``nn.Dense`` called on a float32
    input computes ``bfloat16_matmul(x, kernel) + bias`` from its own parameters; every other method call
    runs unchanged."""
    import flax.linen as nn
    import jax.numpy as jnp
    from flax.linen.dtypes import promote_dtype

    module = context.module
    plain = (
        type(module) is nn.Dense  # a subclass may compute something else
        and context.method_name == "__call__"
        and len(args) == 1
        and not kwargs
        and module.dtype is None
        and module.param_dtype == jnp.float32
        and module.dot_general is None
        and module.dot_general_cls is None
        and module.promote_dtype is promote_dtype
    )
    if not plain or jnp.result_type(args[0]) != jnp.float32 or jnp.ndim(args[0]) < 1:
        return next_fun(*args, **kwargs)
    inputs = jnp.asarray(args[0])
    # Dense.__call__ is compact; the interceptor runs in its context, so ``param`` reads (or at init creates)
    # the layer's own parameters under their usual names.
    kernel = module.param("kernel", module.kernel_init, (inputs.shape[-1], module.features), module.param_dtype)
    y = bfloat16_matmul(inputs, kernel)
    if module.use_bias:
        bias = module.param("bias", module.bias_init, (module.features,), module.param_dtype)
        y = y + jnp.reshape(bias, (1,) * (y.ndim - 1) + (-1,))
    return y


@dataclasses.dataclass(frozen=True)
class _BFloat16Apply:
    """``apply_fn`` run with bfloat16 matrix products. Equal (and of equal hash) for equal ``apply_fn``s: a
    ``TrainState``'s ``apply_fn`` is static in jit's cache key, so the jitted update compiles once, not once
    per wrapping."""

    apply_fn: Callable[..., Any]

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        import flax.linen as nn

        with nn.intercept_methods(bfloat16_dense):
            return self.apply_fn(*args, **kwargs)


def bfloat16_apply(apply_fn: Callable[..., Any]) -> Callable[..., Any]:
    """``apply_fn`` (a flax ``Module.apply``) with bfloat16 matrix products in its ``nn.Dense`` layers. A
    jitted ``apply_fn`` is unwrapped first: a jit traced earlier in float32 would otherwise be reused from its
    cache, and one traced here would serve later float32 calls."""
    import jax

    if isinstance(apply_fn, _BFloat16Apply):
        return apply_fn
    if isinstance(apply_fn, jax.stages.Wrapped):  # jax.jit(f)
        apply_fn = apply_fn.__wrapped__
    return _BFloat16Apply(apply_fn)


def _train_states(policy: Any) -> list[str]:
    """Names of the policy's flax train states (TQC: ``actor_state``, ``qf1_state``, ``qf2_state``)."""
    from flax.training.train_state import TrainState

    return [name for name, value in vars(policy).items() if isinstance(value, TrainState)]


def _swap_apply_fns(policy: Any, bfloat16: bool) -> None:
    """Give each of the policy's train states its bfloat16 (or back its float32) ``apply_fn``."""
    for name in _train_states(policy):
        state = getattr(policy, name)
        apply_fn = state.apply_fn
        if bfloat16:
            new = bfloat16_apply(apply_fn)
        else:
            new = apply_fn.apply_fn if isinstance(apply_fn, _BFloat16Apply) else apply_fn
        if new is not apply_fn:
            setattr(policy, name, state.replace(apply_fn=new))


@functools.cache
def _sbx_bfloat16_training(algorithm: type) -> type:
    """``algorithm`` (sbx) whose gradient steps apply the networks with bfloat16 matrix products."""

    def train(self: Any, *args: Any, **kwargs: Any) -> Any:
        _swap_apply_fns(self.policy, bfloat16=True)
        try:
            return algorithm.train(self, *args, **kwargs)
        finally:  # the states _train returns carry the apply_fns that went in
            _swap_apply_fns(self.policy, bfloat16=False)

    def _maybe_reset_params(self: Any) -> None:  # within train(), a reset builds new float32 states
        swapped = any(
            isinstance(getattr(self.policy, name).apply_fn, _BFloat16Apply) for name in _train_states(self.policy)
        )
        algorithm._maybe_reset_params(self)
        if swapped:
            _swap_apply_fns(self.policy, bfloat16=True)

    return type(
        f"{algorithm.__name__}BFloat16Matmuls",
        (algorithm,),
        {"train": train, "_maybe_reset_params": _maybe_reset_params, "__module__": __name__},
    )
