"""Check (or write) the bridge table from fingerprints of earlier recipes to today's recipe.

Runs recorded the fingerprint of the recipe of their day, and two earlier recipes depended on more than the
dynamics:

* recipe 1 rounded floats through NumPy's ``log10`` and ``10 **``, which run AVX-512 code on CPUs that have it
  (an Intel Xeon) and other code elsewhere (an AMD EPYC, Zen 3): equal inputs gave two fingerprints per env;
* recipes 1 and 2 hashed the model fields that MuJoCo derives from the mesh files' paths (``npaths``,
  ``nbuffer``, ``mesh_pathadr``), so they depended on the length of the path example-robot-data was installed
  at, too.

``panda_precision_bench/fingerprint_bridge.json`` lists, per env, the fingerprints the earlier recipes give
today's inputs with the robot's files at a path of the length the committed evidence was made with
(``description_path_length``), and the fingerprint the same inputs have today. The leaderboard and
``--resume`` read recorded fingerprints through it (``panda_precision_bench.fingerprint.current_fingerprint``).

This script computes every recipe's fingerprint of every env in worker processes, with the robot built from a
``panda_description`` reached through a path of exactly that length (a symbolic link), once with NumPy as it
is and, on a CPU with AVX-512, once with NumPy's AVX-512 code paths switched off (``NPY_DISABLE_CPU_FEATURES``)
and OpenBLAS on its Haswell kernels (``OPENBLAS_CORETYPE``), which is what a CPU without AVX-512 runs. Today's
recipe must give one fingerprint on every path and at every path length; each earlier one must be the
table's. A fingerprint of a code path this CPU does not run is not checked here; ``--write`` keeps it from
the table where this CPU's fingerprints of the same env agree with the table.

    python benchmarks/fingerprint_bridge.py            # check the committed table: exit 0 if it holds here
    python benchmarks/fingerprint_bridge.py --write    # (re)write it, for the package versions installed

The table holds for the package versions it names: elsewhere the script says so and checks nothing. It
describes the dynamics of the commit that wrote it, and stays true when the dynamics change later (earlier
recipes' fingerprints name those dynamics only); check it at that commit then.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import panda_precision_bench  # noqa: F401  (registers the environments)
from baselines.experiments.provenance import package_versions
from baselines.experiments.rundir import atomic_write_text
from panda_precision_bench.assets import DESCRIPTION_VARIABLE, _installed_description_dir
from panda_precision_bench.fingerprint import (
    BRIDGE_FILE,
    DYNAMICS_PACKAGES,
    Recipe,
    avx2_code_settings,
    components_of,
    fingerprint_of,
)
from panda_precision_bench.registry import TASKS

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


def _names_only(name: str) -> bool:
    """The model fields recipes 1 and 2 left out: names and paths, and the addresses into the names."""
    return name.startswith("name_") or name in ("names", "paths")


#: Recipes 1 and 2: today's inputs but the file digests, with the path-derived model fields that recipe 3
#: leaves out; recipe 1 rounds through log10, recipe 2 as today. The package hashes them (inputs, order,
#: hashing are its own); only their rounding and leave-out live here, since the package's fingerprints are
#: today's recipe's and it must offer no rounding through log10, which gives other bytes on other CPUs.
EARLIER_RECIPES = {
    "v1": Recipe(version=1, canonical=_canonical_v1, leave_out=_names_only, model_files=False),
    "v2": Recipe(version=2, leave_out=_names_only, model_files=False),
}


def fingerprints_here() -> dict[str, dict[str, str]]:
    """``{env_id: {"v1": ..., "v2": ..., "today": ...}}`` for every registered env, in this process."""
    found = {}
    for env_id in TASKS:
        env = gym.make(env_id).unwrapped
        inputs = env.fingerprint_inputs()
        earlier = {name: fingerprint_of(components_of(inputs, recipe)) for name, recipe in EARLIER_RECIPES.items()}
        found[env_id] = {**earlier, "today": env.dynamics_fingerprint}
    return found


def _description_at_length(length: int, workdir: Path) -> Path:
    """A symbolic link to the installed ``panda_description`` whose path has ``length`` characters."""
    base = workdir / "d"
    pad = length - len(str(base)) - 1
    if pad < 1:
        sys.exit(f"the temporary directory {workdir} is too long for a path of {length} characters")
    link = base / ("x" * pad)
    base.mkdir()
    link.symlink_to(_installed_description_dir())
    assert len(str(link)) == length
    return link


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


def computed_paths(length: int) -> dict[str, dict[str, dict[str, str]]]:
    """The fingerprints of each NumPy code path this machine can run, by path name, with the robot's files at
    a path of ``length`` characters; today's recipe also at the installed path, under ``"installed"``."""
    avx2 = avx2_code_settings()
    with tempfile.TemporaryDirectory() as workdir:
        at_length = {DESCRIPTION_VARIABLE: str(_description_at_length(length, Path(workdir)))}
        if avx2:
            paths = {"avx512": _in_subprocess(at_length), "avx2": _in_subprocess({**at_length, **avx2})}
        else:
            paths = {"avx2": _in_subprocess(at_length)}
    return {**paths, "installed": _in_subprocess({})}


def _descriptions(path: str, length: int) -> dict[str, str]:
    return {
        "v1": f"recipe 1, {_PATHS[path]}, model files at a path of {length} characters",
        "v2": f"recipe 2, model files at a path of {length} characters",
    }


def _today(paths: dict[str, dict[str, dict[str, str]]], env_id: str) -> str:
    today = {found[env_id]["today"] for found in paths.values()}
    if len(today) != 1:
        sys.exit(f"{env_id}: today's recipe gives {sorted(today)} on these code paths and install paths")
    return today.pop()


def table_from(
    paths: dict[str, dict[str, dict[str, str]]], versions: dict[str, str], length: int, previous: dict[str, Any]
) -> dict[str, Any]:
    """The bridge table of ``paths``, keeping ``previous``'s fingerprints of code paths not computed here
    where the ones computed here for the same env are in ``previous``."""
    envs = {}
    for env_id in paths["installed"]:
        earlier = {}
        for path, found in paths.items():
            if path != "installed":
                earlier.update({found[env_id][v]: text for v, text in _descriptions(path, length).items()})
        known = previous.get("envs", {}).get(env_id, {}).get("earlier", {})
        if all(fingerprint in known for fingerprint in earlier if "recipe 1" in earlier[fingerprint]):
            for path in set(_PATHS) - set(paths):  # checked where it was written
                text = _descriptions(path, length)["v1"]
                earlier.update({f: text for f, said in known.items() if _PATHS[path] in said})
        envs[env_id] = {"fingerprint": _today(paths, env_id), "earlier": dict(sorted(earlier.items()))}
    return {
        "about": "Fingerprints of earlier recipes (left) are the same inputs as today's fingerprint of the env; "
        "written and checked by benchmarks/fingerprint_bridge.py",
        "versions": versions,
        "description_path_length": length,
        "envs": envs,
    }


def check(table: dict[str, Any], paths: dict[str, dict[str, dict[str, str]]]) -> list[str]:
    """Every way the committed ``table`` disagrees with the fingerprints computed here."""
    problems = []
    length = table["description_path_length"]
    for env_id in paths["installed"]:
        row = table["envs"].get(env_id)
        if row is None:
            problems.append(f"{env_id}: not in the table")
            continue
        if _today(paths, env_id) != row["fingerprint"]:
            problems.append(f"{env_id}: today {_today(paths, env_id)}, the table {row['fingerprint']}")
        for path, found in paths.items():
            if path == "installed":
                continue
            for version, text in _descriptions(path, length).items():
                if row["earlier"].get(found[env_id][version]) != text:
                    problems.append(f"{env_id}: {text} gives {found[env_id][version]}, not in the table as that")
    return problems


def _print_fingerprints(paths: dict[str, dict[str, dict[str, str]]], length: int) -> None:
    print(f"NumPy code paths computed here: {', '.join(_PATHS[p] for p in paths if p != 'installed')}")
    print(f"earlier recipes with the robot's files at a path of {length} characters")
    for env_id, found in paths["installed"].items():
        cells = "  ".join(
            f"{p} v1 {f[env_id]['v1']} v2 {f[env_id]['v2']}" for p, f in paths.items() if p != "installed"
        )
        print(f"{env_id:28} today {found['today']}  {cells}")


def _report(problems: list[str]) -> None:
    """Print ``problems`` and exit: 0 where there are none."""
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--write", action="store_true", help="write the table instead of checking it")
    parser.add_argument(
        "--path-length",
        type=int,
        help="with --write: the length of the panda_description path the evidence was made with "
        "(default: the table's)",
    )
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        print(json.dumps(fingerprints_here()))
        return

    versions = {name: package_versions().get(name, "absent") for name in DYNAMICS_PACKAGES}
    table = json.loads(BRIDGE_FILE.read_text(encoding="utf-8"))
    length = args.path_length or table["description_path_length"]
    paths = computed_paths(length)
    _print_fingerprints(paths, length)
    if args.write:
        atomic_write_text(BRIDGE_FILE, json.dumps(table_from(paths, versions, length, table), indent=2) + "\n")
        print(f"wrote {BRIDGE_FILE}")
        return
    if table["versions"] != versions:
        sys.exit(f"the table is for {table['versions']}, this install has {versions}: nothing checked")
    _report(check(table, paths))


if __name__ == "__main__":
    main()
