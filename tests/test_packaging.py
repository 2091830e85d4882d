"""The package's metadata and what its core install imports."""

import subprocess
import sys
from pathlib import Path

import pytest
from packaging.requirements import Requirement

from panda_precision_bench.fingerprint import MODEL_PACKAGES

tomllib = pytest.importorskip("tomllib")  # Python 3.11 and newer

PYPROJECT = Path(__file__).resolve().parent.parent / "pyproject.toml"


def test_every_package_that_shapes_the_model_or_the_controller_is_pinned():
    # a new version of any of them may change trajectories, and a fresh install must train on the dynamics
    # the leaderboard's entries were made with
    dependencies = [Requirement(text) for text in tomllib.loads(PYPROJECT.read_text())["project"]["dependencies"]]
    by_name = {requirement.name.lower(): requirement for requirement in dependencies}
    for name in MODEL_PACKAGES:
        assert name in by_name, f"{name} is not a dependency"
        (specifier,) = by_name[name].specifier
        assert specifier.operator == "==", f"{name}: {by_name[name]} is not pinned"


def test_the_envs_import_no_learning_stack():
    # the core install is the envs alone: importing the package and making an env must not pull in the
    # baselines' libraries, even where they are installed (mink's qpsolvers probes jax unless told not to)
    script = (
        "import sys, gymnasium, panda_precision_bench\n"
        "gymnasium.make('PandaPush-v0').reset(seed=0)\n"
        "print(*sorted(m for m in ('torch', 'jax', 'stable_baselines3', 'sbx', 'ray', 'pandas', 'matplotlib')"
        " if m in sys.modules))\n"
        "import qpsolvers\n"
        "print(*qpsolvers.available_solvers)\n"
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    imported, solvers = result.stdout.splitlines()
    assert imported == ""
    plain = subprocess.run(
        [sys.executable, "-c", "import qpsolvers; print(*qpsolvers.available_solvers)"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert solvers == plain.stdout.strip() and "daqp" in solvers.split()  # the same solvers found
