"""Check (or write) the bridge table from fingerprints of recipe version 1 to today's recipe.

Recipe version 1 of the dynamics fingerprint rounded floats through NumPy's ``log10`` and ``10 **``, which
run AVX-512 code on CPUs that have it (an Intel Xeon here) and other code elsewhere (an AMD EPYC, Zen 3): equal
inputs gave two fingerprints per env, one per kind of CPU. Today's recipe rounds with exact operations only.
Runs recorded version 1 fingerprints; ``panda_precision_bench/fingerprint_bridge.json`` lists, per env, the
version 1 fingerprints of today's inputs and the fingerprint they have today, and the leaderboard and
``--resume`` read recorded fingerprints through it (``panda_precision_bench.fingerprint.current_fingerprint``).

This script computes both recipes' fingerprints of every env twice, in two processes: with NumPy as it is,
and with NumPy's AVX-512 code paths switched off (``NPY_DISABLE_CPU_FEATURES``) and OpenBLAS on its Haswell
kernels (``OPENBLAS_CORETYPE``), which is what a CPU without AVX-512 runs (the AMD EPYC's recorded
fingerprints are this path's). Today's recipe must give one fingerprint for both; each version 1 fingerprint
must be the table's. On a CPU without AVX-512 only the one path it runs is checked.

    python benchmarks/fingerprint_bridge.py            # check the committed table: exit 0 if it holds here
    python benchmarks/fingerprint_bridge.py --write    # (re)write it, for the package versions installed

The table holds for the package versions it names (MuJoCo, mink, daqp, NumPy, gymnasium): elsewhere the
script says so and checks nothing. It describes the dynamics of the commit that wrote it, and stays true when
the dynamics change later (recipe 1 fingerprints name those dynamics only); check it at that commit then.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
from typing import Any

import numpy as np

#: What picks the CPU-specific code of NumPy and of its OpenBLAS: cleared for each worker, then set as asked.
_CPU_SETTINGS = ("NPY_DISABLE_CPU_FEATURES", "OPENBLAS_CORETYPE")
_PATHS = {
    "avx512": "NumPy with its AVX-512 code (as on an Intel Xeon)",
    "avx2": "NumPy without AVX-512 code (as on an AMD EPYC, Zen 3)",
}


def _canonical_v1(array: np.ndarray) -> bytes:
    """Recipe version 1's bytes of ``array``: floats rounded to 10 significant digits through log10."""
    array = np.ascontiguousarray(array)
    if not np.issubdtype(array.dtype, np.floating):
        return array.tobytes()
    finite = np.isfinite(array)
    values = np.where(finite, array, 0.0).astype(np.float64)
    magnitude = np.where(values == 0.0, 1.0, np.abs(values))
    scale = 10.0 ** (np.floor(np.log10(magnitude)) - 9)
    mantissa = np.round(values / scale).astype(np.int64)
    return mantissa.tobytes() + scale.tobytes() + np.where(finite, 0, np.sign(array)).astype(np.int8).tobytes()


def fingerprints_here() -> dict[str, dict[str, str]]:
    """``{env_id: {"v1": ..., "today": ...}}`` for every registered env, in this process."""
    import gymnasium as gym

    import panda_precision_bench  # noqa: F401  (registers the environments)
    from panda_precision_bench.fingerprint import fingerprint_components, fingerprint_of
    from panda_precision_bench.registry import TASKS

    found = {}
    for env_id in TASKS:
        components = fingerprint_components(gym.make(env_id).unwrapped)
        digest = hashlib.sha256()
        for component in components:
            if isinstance(component.value, dict):
                digest.update(component.data)
            else:
                value = np.asarray(1) if component.label == "version" else component.value
                digest.update(component.label.encode() + _canonical_v1(value))
        found[env_id] = {"v1": digest.hexdigest()[:16], "today": fingerprint_of(components)}
    return found


def _in_subprocess(settings: dict[str, str]) -> dict[str, dict[str, str]]:
    env = {name: value for name, value in os.environ.items() if name not in _CPU_SETTINGS}
    result = subprocess.run(
        [sys.executable, __file__, "--worker"],
        env={**env, **settings},
        capture_output=True,
        text=True,
        check=False,
    )
    if result.returncode != 0:
        sys.exit(f"the worker failed:\n{result.stderr}")
    return json.loads(result.stdout)


def computed_paths() -> dict[str, dict[str, dict[str, str]]]:
    """The fingerprints of each NumPy code path this machine can run, by path name."""
    from panda_precision_bench.fingerprint import avx2_code_settings

    avx2 = avx2_code_settings()
    if not avx2:
        return {"avx2": _in_subprocess({})}
    return {"avx512": _in_subprocess({}), "avx2": _in_subprocess(avx2)}


def table_from(paths: dict[str, dict[str, dict[str, str]]], versions: dict[str, str]) -> dict[str, Any]:
    """The bridge table of ``paths`` (each must agree on today's fingerprints)."""
    envs = {}
    for env_id in next(iter(paths.values())):
        today = {found[env_id]["today"] for found in paths.values()}
        if len(today) != 1:
            sys.exit(f"{env_id}: today's recipe gives {sorted(today)} on NumPy's code paths: not CPU-independent")
        earlier = {found[env_id]["v1"]: f"recipe 1, {_PATHS[path]}" for path, found in paths.items()}
        envs[env_id] = {"fingerprint": today.pop(), "earlier": earlier}
    return {
        "about": "Fingerprints of recipe version 1 (left) are the same inputs as today's fingerprint of the env; "
        "written and checked by benchmarks/fingerprint_bridge.py",
        "versions": versions,
        "envs": envs,
    }


def check(table: dict[str, Any], paths: dict[str, dict[str, dict[str, str]]]) -> list[str]:
    """Every way the committed ``table`` disagrees with the fingerprints computed here."""
    problems = []
    for path, found in paths.items():
        for env_id, fingerprints in found.items():
            row = table["envs"].get(env_id)
            if row is None:
                problems.append(f"{env_id}: not in the table")
                continue
            where = f"{env_id} ({_PATHS[path]})"
            if fingerprints["today"] != row["fingerprint"]:
                problems.append(f"{where}: today {fingerprints['today']}, the table {row['fingerprint']}")
            if row["earlier"].get(fingerprints["v1"]) != f"recipe 1, {_PATHS[path]}":
                problems.append(f"{where}: recipe 1 gives {fingerprints['v1']}, not in the table as that path")
    return problems


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--write", action="store_true", help="write the table instead of checking it")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        print(json.dumps(fingerprints_here()))
        return

    from baselines.provenance import package_versions
    from baselines.rundir import atomic_write_text
    from panda_precision_bench.fingerprint import BRIDGE_FILE, DYNAMICS_PACKAGES

    versions = {name: package_versions().get(name, "absent") for name in DYNAMICS_PACKAGES}
    paths = computed_paths()
    print(f"NumPy code paths computed here: {', '.join(_PATHS[path] for path in paths)}")
    for env_id in paths[next(iter(paths))]:
        cells = "  ".join(f"{path} v1 {found[env_id]['v1']}" for path, found in paths.items())
        print(f"{env_id:28} today {paths[next(iter(paths))][env_id]['today']}  {cells}")
    if args.write:
        if len(paths) < 2:
            sys.exit("this CPU runs one of NumPy's code paths only: write the table on a CPU with AVX-512")
        atomic_write_text(BRIDGE_FILE, json.dumps(table_from(paths, versions), indent=2) + "\n")
        print(f"wrote {BRIDGE_FILE}")
        return
    table = json.loads(BRIDGE_FILE.read_text(encoding="utf-8"))
    if table["versions"] != versions:
        sys.exit(f"the table is for {table['versions']}, this install has {versions}: nothing checked")
    problems = check(table, paths)
    for problem in problems:
        print(problem)
    if problems:
        print(
            f"{len(problems)} disagreements. The table describes the dynamics of the commit that wrote it "
            "(git log -1 -- panda_precision_bench/fingerprint_bridge.json): after a change of the dynamics, check "
            "it at that commit."
        )
    else:
        print("the table holds here")
    sys.exit(1 if problems else 0)


if __name__ == "__main__":
    main()
