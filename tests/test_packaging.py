"""The package's metadata: what it pins, and why."""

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
