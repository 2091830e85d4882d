"""Model files: the scene written for this package and the Panda description shipped by example-robot-data."""

from __future__ import annotations

from functools import cache
from importlib.metadata import PackageNotFoundError, distribution
from pathlib import Path

ASSETS_DIR = Path(__file__).resolve().parent
SCENE_XML = ASSETS_DIR / "scene.xml"

_PANDA_DESCRIPTION = "cmeel.prefix/share/example-robot-data/robots/panda_description"


@cache
def panda_description_dir() -> Path:
    """Folder of example-robot-data's ``panda_description`` (URDF and STL collision meshes)."""
    try:
        path = Path(str(distribution("example-robot-data").locate_file(_PANDA_DESCRIPTION)))
    except PackageNotFoundError as error:
        raise RuntimeError("example-robot-data is not installed: pip install example-robot-data") from error
    if not (path / "urdf" / "panda.urdf").is_file():
        raise RuntimeError(f"example-robot-data is installed but {path}/urdf/panda.urdf is missing")
    return path
