"""The policy each evaluation evaluated, kept as plain arrays, and the chain that ties a run's record to them.

At every evaluation a run writes its actor's parameters to ``policies/step<N>.npz`` (NumPy arrays only: tens
to hundreds of KB, never the replay buffer) and records in that evaluation the policy's digest and a link,
the SHA-256 of the previous link, the digest and the evaluation's own record; the first link starts from the
SHA-256 of the run's configuration (but its budget). ``leaderboard add`` loads every kept policy into an
agent built from the validated configuration, without unpickling anything, evaluates it again on the recorded
episodes and checks the chain. That shows a record consistent with its policies and its configuration; only
``reproduce --check`` shows that the configuration trains them.
"""

from __future__ import annotations

import hashlib
import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from baselines.errors import UserError
from baselines.experiments.rundir import METRIC_COLUMNS, atomic_write_bytes

__all__ = [
    "chain_problems",
    "chain_start",
    "link",
    "load_policy_arrays",
    "policy_arrays",
    "policy_digest",
    "read_policy",
    "write_policy",
]


def _sbx_leaves(model: Any) -> list[tuple[str, Any]]:
    import jax

    leaves, _ = jax.tree_util.tree_flatten_with_path(model.policy.actor_state.params)
    return [(jax.tree_util.keystr(path), leaf) for path, leaf in leaves]


def policy_arrays(model: Any, backend: str) -> dict[str, np.ndarray]:
    """The actor's parameters of ``model`` (a TQC of ``backend``), by name: what deterministic actions are
    computed from."""
    if backend == "sbx":
        return {name: np.asarray(leaf) for name, leaf in _sbx_leaves(model)}
    return {name: tensor.detach().cpu().numpy() for name, tensor in model.actor.state_dict().items()}


def load_policy_arrays(model: Any, backend: str, arrays: dict[str, np.ndarray]) -> None:
    """Put ``arrays`` (from :func:`policy_arrays` of an agent of the same configuration) into ``model``'s
    actor; :class:`UserError` where a name, shape or dtype differs."""
    own = policy_arrays(model, backend)
    if own.keys() != arrays.keys() or any(
        (own[name].shape, own[name].dtype) != (arrays[name].shape, arrays[name].dtype) for name in own
    ):
        described = {name: (value.shape, str(value.dtype)) for name, value in arrays.items()}
        raise UserError(f"the kept policy's arrays {described} are not this configuration's actor")
    if backend == "sbx":
        import jax
        import jax.numpy as jnp

        state = model.policy.actor_state
        _, treedef = jax.tree_util.tree_flatten(state.params)
        leaves = [jnp.asarray(arrays[name]) for name, _ in _sbx_leaves(model)]
        model.policy.actor_state = state.replace(params=jax.tree_util.tree_unflatten(treedef, leaves))
    else:
        import torch

        model.actor.load_state_dict({name: torch.from_numpy(value.copy()) for name, value in arrays.items()})


def policy_digest(arrays: dict[str, np.ndarray]) -> str:
    """SHA-256 (hex) of ``arrays``: names, dtypes, shapes and bytes, in name order."""
    digest = hashlib.sha256()
    for name in sorted(arrays):
        value = np.ascontiguousarray(arrays[name])
        digest.update(json.dumps([name, str(value.dtype), list(value.shape)]).encode())
        digest.update(value.tobytes())
    return digest.hexdigest()


def write_policy(path: Path, arrays: dict[str, np.ndarray]) -> str:
    """Write ``arrays`` to ``path`` (``.npz``, atomically) and return their :func:`policy_digest`."""
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    atomic_write_bytes(path, buffer.getvalue())
    return policy_digest(arrays)


def read_policy(path: Path) -> dict[str, np.ndarray]:
    """The arrays of a kept policy file, read without unpickling (``allow_pickle=False``: an object array is
    refused); :class:`UserError` for a missing or malformed file."""
    try:
        with np.load(path, allow_pickle=False) as archive:
            return {name: archive[name] for name in archive.files}
    except (OSError, ValueError, EOFError) as error:
        raise UserError(f"{path}: not a kept policy ({type(error).__name__}: {error})") from None


def chain_start(config: dict[str, Any]) -> str:
    """The link before a run's first evaluation: the SHA-256 of its configuration (``RunConfig.to_json``) but
    the budget, which ``--resume --timesteps`` may extend (the evidence checks the last evaluation against
    the budget)."""
    fixed = {name: value for name, value in config.items() if name != "timesteps"}
    return hashlib.sha256(json.dumps(fixed, sort_keys=True).encode()).hexdigest()


#: The fields of an evaluation record that its link covers: the metrics and the episodes' outcomes, but the
#: wall time, which a resumed run recomputes.
LINKED_FIELDS = (*(name for name in METRIC_COLUMNS if name != "wall_time_s"), "outcomes")


def link(previous: str, policy: str, evaluation: dict[str, Any]) -> str:
    """The link of ``evaluation`` (its record), whose policy has digest ``policy``, after ``previous``."""
    record = {name: evaluation[name] for name in LINKED_FIELDS}
    return hashlib.sha256((previous + policy + json.dumps(record, sort_keys=True)).encode()).hexdigest()


def chain_problems(config: dict[str, Any], evaluations: list[dict[str, Any]]) -> list[str]:
    """Where the evaluation records of a run (with ``config``, its ``RunConfig.to_json``) break their chain:
    a record edited after it was made, a record dropped or reordered, or policy fields on some evaluations
    only. Records without policy fields at all (runs from before policies were kept) have no chain."""
    kept = ["policy_sha256" in evaluation or "chain" in evaluation for evaluation in evaluations]
    if not any(kept):
        return []
    if not all(kept):
        return ["evaluations: policy_sha256 and chain on some evaluations only"]
    previous = chain_start(config)
    for index, evaluation in enumerate(evaluations):
        expected = link(previous, str(evaluation.get("policy_sha256")), evaluation)
        if evaluation.get("chain") != expected:
            return [f"evaluations[{index}].chain: does not follow from the record, its policy and the ones before"]
        previous = expected
    return []
