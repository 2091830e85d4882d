"""Fetch, into ``.whl/``, the wheels a GPU machine of this workplace lacks to run ``train_throughput.sh``.

The GPU machines' image has Python 3.12 with PyTorch, JAX (CUDA), flax, optax, NumPy, SciPy and more, but
none of the simulation and RL packages, and it reaches no package index. This downloads, for CPython 3.12 on
manylinux x86-64 and at the versions installed here (so that the GPU runs what this machine runs), the
packages of :data:`WHEELS`, then slims the two large ones to what the benchmark reads (the device's working
tree travels with a 64 MiB limit): example-robot-data to the Panda's URDF and collision meshes (131 to about
0.1 MB), gymnasium-robotics to its Python code (26 to about 1 MB; its envs' model files are never loaded
here). MuJoCo's viewer packages (``mujoco-studio``) are left out: ``import mujoco`` does not need them.

    python benchmarks/gpu/carry_wheels.py          # then run benchmarks/gpu/train_throughput.sh there
"""

from __future__ import annotations

import argparse
import base64
import hashlib
import shutil
import subprocess
import sys
import tempfile
import zipfile
from importlib.metadata import version
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
#: Distributions to carry: those of ``pip install -e .`` (without its test extra) that the GPU image lacks and
#: the benchmark imports, with their own needs; every other one is on the image.
WHEELS = (
    "mujoco",
    "mujoco-core",
    "glfw",
    "pyopengl",
    "gymnasium",
    "farama-notifications",
    "gymnasium-robotics",
    "pettingzoo",
    "example-robot-data",
    "cmeel",
    "mink",
    "qpsolvers",
    "daqp",
    "stable-baselines3",
    "sb3-contrib",
    "sbx-rl",
    "tfp-nightly",
    "dm-tree",
    "gast",
    "decorator",
)
PLATFORMS = ("manylinux_2_28_x86_64", "manylinux_2_27_x86_64", "manylinux_2_17_x86_64", "manylinux2014_x86_64")
PLATFORMS += ("manylinux1_x86_64", "manylinux_2_24_x86_64", "manylinux_2_5_x86_64")
#: What of each slimmed wheel is kept: its metadata and the files under these prefixes.
KEEP = {
    "example_robot_data": (
        "cmeel.prefix/share/example-robot-data/robots/panda_description/urdf/",
        "cmeel.prefix/share/example-robot-data/robots/panda_description/meshes/collision/",
        "cmeel.prefix/share/example-robot-data/robots/panda_description/LICENSE",
    ),
    "gymnasium_robotics": ("gymnasium_robotics/",),
}
#: Files dropped from kept folders: gymnasium-robotics' model files (XML, meshes, textures).
DROP_SUFFIXES = {"gymnasium_robotics": (".xml", ".stl", ".STL", ".png", ".obj", ".msh", ".gif", ".npy")}
#: The device's working tree travels with at most 64 MiB; the repository itself takes about 11.
BUDGET_MB = 50


def download(out: Path) -> list[Path]:
    """The wheels of :data:`WHEELS` at this machine's versions, for CPython 3.12, into ``out``."""
    requirements = [f"{name}=={version(name)}" for name in WHEELS]
    command = [sys.executable, "-m", "pip", "download", "--quiet", "--no-deps", "--only-binary=:all:"]
    command += ["--python-version", "3.12", "--implementation", "cp", "-d", str(out)]
    for platform in PLATFORMS:
        command += ["--platform", platform]
    subprocess.run([*command, *requirements], check=True)
    return sorted(out.glob("*.whl"))


def _record_line(name: str, data: bytes) -> str:
    digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
    return f"{name},sha256={digest},{len(data)}"


def slim(wheel: Path, keep: tuple[str, ...], drop_suffixes: tuple[str, ...]) -> None:
    """Rewrite ``wheel`` in place with its ``.dist-info`` and the files under ``keep`` alone, less those
    ending in ``drop_suffixes``, and a RECORD that lists what is left."""
    with zipfile.ZipFile(wheel) as source:
        names = [
            name
            for name in source.namelist()
            if ".dist-info/" in name or (name.startswith(keep) and not name.endswith(drop_suffixes))
        ]
        record = next(name for name in names if name.endswith(".dist-info/RECORD"))
        files = {name: source.read(name) for name in names if name != record}
    with tempfile.NamedTemporaryFile(dir=wheel.parent, suffix=".whl", delete=False) as handle:
        temporary = Path(handle.name)
    with zipfile.ZipFile(temporary, "w", zipfile.ZIP_DEFLATED) as target:
        for name, data in files.items():
            target.writestr(name, data)
        lines = [_record_line(name, data) for name, data in files.items()] + [f"{record},,"]
        target.writestr(record, "\n".join(lines) + "\n")
    temporary.replace(wheel)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=REPO / ".whl", help="folder for the wheels (emptied first)")
    args = parser.parse_args()
    if args.out.exists():
        shutil.rmtree(args.out)
    args.out.mkdir(parents=True)
    wheels = download(args.out)
    for wheel in wheels:
        project = wheel.name.split("-")[0]
        if project in KEEP:
            slim(wheel, KEEP[project], DROP_SUFFIXES.get(project, ()))
    total = sum(wheel.stat().st_size for wheel in wheels) / 2**20
    for wheel in wheels:
        print(f"{wheel.stat().st_size / 2**20:7.2f} MB  {wheel.name}")
    print(f"{total:7.2f} MB in {len(wheels)} wheels, in {args.out}")
    if total > BUDGET_MB:
        print(f"over {BUDGET_MB} MB: with the repository they would pass the device's 64 MiB", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
