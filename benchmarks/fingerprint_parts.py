"""Which inputs of the dynamics fingerprint differ between two installs or machines, and by how much.

The fingerprint (``panda_precision_bench/fingerprint.py``) hashes a few hundred components per env: every
array of the compiled model, the controller's and the env's settings, the observations of a few seeded
resets. Where two machines give an env different fingerprints, save the components on one and compare the
other's with them:

    python benchmarks/fingerprint_parts.py --save here.json        # on one machine (or before an upgrade)
    python benchmarks/fingerprint_parts.py --against here.json     # on the other: each differing component

Each component is saved as a digest of what is hashed for it, and, where it holds at most
``--max-values`` numbers, with the numbers themselves, so that a comparison prints both sides' values and the
largest difference (a computed zero that reads 1e-16 on one CPU and 0 on another, say).
"""

from __future__ import annotations

import argparse
import hashlib
import json
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import panda_precision_bench  # noqa: F401  (registers the environments)
from baselines.experiments.provenance import cpu_model, package_versions
from baselines.experiments.rundir import atomic_write_text
from panda_precision_bench.arguments import positive_int
from panda_precision_bench.fingerprint import DYNAMICS_PACKAGES, Component, fingerprint_components, fingerprint_of
from panda_precision_bench.registry import TASKS


def describe(component: Component, max_values: int) -> dict[str, Any]:
    """A component as saved: the digest (12 hex digits) of its hashed data and, if small, its values."""
    saved: dict[str, Any] = {"digest": hashlib.sha256(component.data).hexdigest()[:12]}
    if isinstance(component.value, dict):
        saved["values"] = component.value
    elif component.value.size <= max_values:
        saved["values"] = np.asarray(component.value, dtype=np.float64).ravel().tolist()
    return saved


def env_parts(env_id: str, max_values: int) -> dict[str, Any]:
    """``env_id``'s fingerprint and its components, by label."""
    components = fingerprint_components(gym.make(env_id).unwrapped)
    parts = {c.label: describe(c, max_values) for c in components}
    return {"fingerprint": fingerprint_of(components), "parts": parts}


def differences(here: dict[str, Any], there: dict[str, Any]) -> list[str]:
    """One line per component that differs between two saved envs (added, missing or other data)."""
    lines = []
    for label in sorted(here["parts"].keys() | there["parts"].keys()):
        mine, theirs = here["parts"].get(label), there["parts"].get(label)
        if mine is None or theirs is None:
            lines.append(f"  {label}: only {'there' if mine is None else 'here'}")
        elif mine["digest"] != theirs["digest"]:
            line = f"  {label}: digest {mine['digest']} here, {theirs['digest']} there"
            a, b = mine.get("values"), theirs.get("values")
            if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
                gap = np.abs(np.subtract(a, b))
                worst = int(np.argmax(gap))
                line += f"; largest difference {gap[worst]:.3g} at index {worst}"
                line += f" ({a[worst]!r} here, {b[worst]!r} there)"
            elif a is not None and b is not None:
                line += f"; here {a}, there {b}"
            lines.append(line)
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", action="append", choices=list(TASKS), help="env id (repeatable); default all")
    parser.add_argument("--save", type=Path, metavar="FILE.json", help="save the components of each env")
    parser.add_argument(
        "--against", type=Path, metavar="FILE.json", help="compare with components saved by --save"
    )
    parser.add_argument(
        "--max-values", type=positive_int, default=32, help="save the values of components this small (default 32)"
    )
    args = parser.parse_args()
    reference: dict[str, Any] = {}
    if args.against is not None:
        try:
            reference = json.loads(args.against.read_text())
            reference["envs"]  # noqa: B018  (the file's layout, checked before any work)
        except (OSError, ValueError, KeyError, TypeError) as error:
            parser.error(f"--against {args.against}: not a file saved by --save ({error!r})")
        print(f"against {args.against}: {reference.get('cpu')}, {reference.get('versions')}")
    saved = {
        "cpu": cpu_model(),
        "versions": {name: value for name, value in package_versions().items() if name in DYNAMICS_PACKAGES},
        "envs": {
            env_id: env_parts(env_id, args.max_values) for env_id in tqdm(args.env or list(TASKS), desc="envs")
        },
    }
    print(f"here: {saved['cpu']}, {saved['versions']}")
    for env_id, here in saved["envs"].items():
        there = reference.get("envs", {}).get(env_id)
        if args.against is None:
            print(f"{env_id:28s} {here['fingerprint']}")
        elif there is None:
            print(f"{env_id:28s} {here['fingerprint']}  not in {args.against}")
        else:
            same = here["fingerprint"] == there["fingerprint"]
            print(f"{env_id:28s} {here['fingerprint']} here, {there['fingerprint']} there{'' if same else ':'}")
            for line in differences(here, there):
                print(line)
    if args.save is not None:
        atomic_write_text(args.save, json.dumps(saved, separators=(",", ":")) + "\n")  # compact: ~45 KB an env


if __name__ == "__main__":
    main()
