"""The old paths of moved modules (``baselines.MOVED_MODULES`` and the other aliases outside the layer folders)
still name the same objects: checkpoints pickle classes under them, evidence records them, plugins, rl-zoo3 and
``python -m`` use them."""

from __future__ import annotations

import importlib
import pickle
import subprocess
import sys
from pathlib import Path

import pytest

import baselines
from baselines import MOVED_MODULES, current_name
from baselines.agent import strategies
from baselines.experiments import leaderboard as library

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize(("old", "new"), sorted(MOVED_MODULES.items()))
def test_an_old_module_path_is_the_moved_module_itself(old: str, new: str) -> None:
    assert importlib.import_module(old) is importlib.import_module(new)


def test_every_alias_file_of_a_moved_module_is_in_the_table() -> None:
    # the rest of the aliases re-export (the leaderboard) or run (rl-zoo3's conf) rather than being the module
    files = {f"baselines.{path.stem}" for path in (ROOT / "baselines").glob("*.py")}
    assert files - {"baselines.__init__", "baselines.errors"} == set(MOVED_MODULES)


def test_a_recorded_old_class_path_names_the_class_of_its_new_path() -> None:
    new = strategies.get_strategy("cher_next_future").class_path
    assert new == "baselines.agent.strategies.CherNextFutureHerReplayBuffer"  # what new runs record
    assert current_name("baselines.strategies.CherNextFutureHerReplayBuffer") == new
    assert current_name(new) == new
    assert current_name("final_plugin.FinalHerReplayBuffer") == "final_plugin.FinalHerReplayBuffer"
    assert current_name("baselines.strategiesX.A") == "baselines.strategiesX.A"


def test_a_class_pickled_under_its_old_path_unpickles_as_the_same_class() -> None:
    pickled = pickle.dumps(strategies.NextFutureHerReplayBuffer, protocol=0)
    old = pickled.replace(b"baselines.agent.strategies", b"baselines.strategies")
    assert old != pickled and pickle.loads(old) is strategies.NextFutureHerReplayBuffer


def test_the_leaderboard_package_re_exports_its_library_and_command_line() -> None:
    from baselines import leaderboard
    from baselines.commands.leaderboard import main

    assert leaderboard.main is main
    assert all(getattr(leaderboard, name) is getattr(library, name) for name in library.__all__)


def test_rl_zoo_conf_at_its_old_path_is_the_conf() -> None:
    def conf(*parts: str) -> dict:
        namespace: dict = {}
        exec(Path(baselines.__file__).parent.joinpath(*parts).read_text(), namespace)
        return namespace["hyperparams"]

    assert repr(conf("hyperparams", "tqc.py")) == repr(conf("agent", "hyperparams", "tqc.py"))


@pytest.mark.slow
@pytest.mark.parametrize("module", ["baselines.sweep", "baselines.study", "baselines.leaderboard"])
def test_python_m_of_an_old_path_runs_the_command(module: str) -> None:
    result = subprocess.run([sys.executable, "-m", module, "--help"], capture_output=True, text=True, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith(f"usage: python -m {module} ")
