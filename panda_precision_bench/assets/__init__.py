"""Model files: the scene written for this package and the Panda description shipped by example-robot-data."""

from __future__ import annotations

import os
from functools import cache
from importlib.metadata import PackageNotFoundError, distribution
from pathlib import Path

ASSETS_DIR = Path(__file__).resolve().parent
SCENE_XML = ASSETS_DIR / "scene.xml"
#: Names a ``panda_description`` folder to build the robot from instead of example-robot-data's (a modified
#: copy, say: the dynamics fingerprint hashes the files' content, so it tells such a robot apart). Read when
#: a process first builds the robot.
DESCRIPTION_VARIABLE = "PANDA_PRECISION_BENCH_DESCRIPTION"

_PANDA_DESCRIPTION = "cmeel.prefix/share/example-robot-data/robots/panda_description"


@cache
def _installed_description_dir() -> Path:
    try:
        return Path(str(distribution("example-robot-data").locate_file(_PANDA_DESCRIPTION)))
    except PackageNotFoundError as error:
        raise RuntimeError("example-robot-data is not installed: pip install example-robot-data") from error


def panda_description_dir() -> Path:
    """Folder of the ``panda_description`` (URDF and STL collision meshes) the robot is built from:
    example-robot-data's, or the one :data:`DESCRIPTION_VARIABLE` names."""
    override = os.environ.get(DESCRIPTION_VARIABLE)
    path = Path(override) if override else _installed_description_dir()
    if not (path / "urdf" / "panda.urdf").is_file():
        source = DESCRIPTION_VARIABLE if override else "example-robot-data is installed but"
        raise RuntimeError(f"{source} {path}: {path}/urdf/panda.urdf is missing")
    return path
