"""The ``ppb`` command line and the README's registry table."""

import argparse
import os
import re
import shutil
import subprocess
import sys
import types
from importlib.metadata import EntryPoint
from pathlib import Path

import pytest

from panda_precision_bench import cli
from panda_precision_bench.arguments import positive_float, positive_int, threshold_list
from panda_precision_bench.cli import envs_table_markdown, main, presets_table_markdown
from panda_precision_bench.registry import TASKS

README = Path(__file__).resolve().parents[1] / "README.md"
PPB = [sys.executable, "-m", "panda_precision_bench.cli"]


def headless() -> dict[str, str]:
    """The environment of a machine without a display, on which MUJOCO_GL was not chosen."""
    return {
        key: value for key, value in os.environ.items() if key not in ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL")
    }


def test_envs_lists_every_registered_env(capsys):
    assert main(["envs"]) == 0
    out = capsys.readouterr().out
    assert all(env_id in out for env_id in TASKS)
    assert all(line == line.rstrip() for line in out.splitlines())


@pytest.mark.slow
def test_envs_into_a_closed_pipe_exits_quietly():
    """`ppb envs | head -1`: the reader is gone before ppb writes (the pipe is closed at once)."""
    process = subprocess.Popen(PPB + ["envs"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    process.stdout.close()
    err = process.stderr.read()
    assert process.wait() == 141 and err == ""  # as a command killed by SIGPIPE, without a traceback


@pytest.mark.parametrize("name, table", [("envs", envs_table_markdown), ("presets", presets_table_markdown)])
def test_readme_tables_are_generated_from_the_registry(name, table):
    text = README.read_text()
    match = re.search(rf"<!-- BEGIN {name}-table -->\n(.*?)\n<!-- END {name}-table -->", text, re.S)
    assert match, f"README lacks the generated {name} table markers"
    assert match.group(1).strip() == table(), f"README {name} table is stale: run `ppb envs --markdown`"


def test_demo_scripted_prints_success_rate(capsys):
    assert main(["demo", "PandaReach-v0", "--episodes", "2", "--distance-threshold", "0.01"]) == 0
    out = capsys.readouterr().out
    assert "success rate (goal achieved at any step): 1.000" in out
    assert "distance_threshold=0.01 m" in out


def test_demo_records_a_video(tmp_path):
    video = tmp_path / "reach.mp4"
    assert main(["demo", "PandaReach-v0", "--policy", "random", "--episodes", "1", "--video", str(video)]) == 0
    assert video.stat().st_size > 1000


@pytest.mark.parametrize(
    "argv, message",
    [
        (["demo", "PandaNope-v0"], "unknown environment 'PandaNope-v0'"),
        (["demo", "PandaReach-v0", "--distance-threshold", "-1"], "distance_threshold must be positive"),
    ],
)
def test_demo_bad_input_is_a_clear_error(capsys, argv, message):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err  # the prefix of the baselines' commands


@pytest.mark.slow
def test_demo_video_without_a_display_renders_with_egl(tmp_path):
    video = tmp_path / "reach.mp4"
    command = PPB + ["demo", "PandaReach-v0", "--policy", "random", "--episodes", "1", "--video", str(video)]
    result = subprocess.run(command, capture_output=True, text=True, env=headless())
    assert result.returncode == 0, result.stderr[-3000:]
    assert "note: no display, rendering offscreen with MUJOCO_GL=egl" in result.stderr
    assert "Traceback" not in result.stderr and "GLFW" not in result.stderr
    assert video.stat().st_size > 1000


@pytest.mark.slow
def test_demo_render_without_a_display_says_what_to_do():
    command = PPB + ["demo", "PandaReach-v0", "--episodes", "1", "--render"]
    result = subprocess.run(command, capture_output=True, text=True, env=headless())
    assert result.returncode == 2
    (line,) = result.stderr.splitlines()
    assert line.startswith("error: --render opens a window, but there is no display") and "--video" in line


@pytest.mark.slow
def test_console_script_lists_the_core_and_the_plugged_in_commands():
    ppb = shutil.which("ppb")
    assert ppb is not None, "the ppb console script is not installed (pip install -e .)"
    result = subprocess.run([ppb, "--help"], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    listed = re.findall(r"^    (\w+) ", result.stdout, re.M)
    assert listed[:2] == ["envs", "demo"] and set(listed[2:]) == {"train", "eval", "plot", "sweep", "study"}
    demo = subprocess.run([ppb, "demo", "--help"], capture_output=True, text=True)
    assert demo.returncode == 0 and "--distance-threshold" in demo.stdout


def test_the_core_cli_does_not_import_the_baselines():
    code = (
        "import sys, panda_precision_bench.cli; print(sorted(m for m in sys.modules if m.startswith('baselines')))"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "[]"


def _plugins(monkeypatch: pytest.MonkeyPatch, *plugins: tuple[str, str]) -> None:
    """Make ``ppb`` see these ``(name, "module:function")`` entry points instead of the installed ones."""
    points = [EntryPoint(name, value, cli.COMMANDS_GROUP) for name, value in plugins]
    monkeypatch.setattr(cli, "entry_points", lambda group: points if group == cli.COMMANDS_GROUP else [])


def test_a_plugin_command_is_added_and_run(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]):
    def register(subparsers: argparse._SubParsersAction, name: str) -> None:
        parser = subparsers.add_parser(name, help="say hello")
        parser.add_argument("--who", default="world")
        parser.set_defaults(func=lambda args: print(f"hello {args.who}") or 0)

    def replace_envs(subparsers: argparse._SubParsersAction, name: str) -> None:
        raise AssertionError("a plugin must not replace a core command")

    plugin = types.ModuleType("ppb_test_plugin")
    plugin.register, plugin.replace_envs = register, replace_envs
    monkeypatch.setitem(sys.modules, "ppb_test_plugin", plugin)
    _plugins(monkeypatch, ("hello", "ppb_test_plugin:register"), ("envs", "ppb_test_plugin:replace_envs"))
    assert main(["hello", "--who", "panda"]) == 0
    assert capsys.readouterr().out == "hello panda\n"
    assert main(["envs"]) == 0 and "PandaReach-v0" in capsys.readouterr().out


def test_a_plugin_that_cannot_be_imported_is_a_one_line_error(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
):
    _plugins(monkeypatch, ("train", "no_such_baselines.commands:register"))
    assert "unavailable: ModuleNotFoundError" in cli.build_parser().format_help()
    assert main(["train", "--env", "PandaReach-v0", "--out", "runs/x", "--help"]) == 2  # any flags
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err == (
        "error: ppb train is unavailable: cannot load no_such_baselines.commands:register "
        "(ModuleNotFoundError: No module named 'no_such_baselines')\n"
    )
    assert main(["demo", "PandaReach-v0", "--episodes", "1"]) == 0  # the core commands still work

    # a command of the baselines, on a core install without them: the error names the extra to install
    _plugins(monkeypatch, ("train", "baselines.no_such_module:register"))
    assert main(["train", "--env", "PandaReach-v0"]) == 2
    assert "pip install 'panda-precision-bench[baselines]'" in capsys.readouterr().err


@pytest.mark.parametrize(
    "parse, text, value",
    [
        (positive_int, "3", 3),
        (positive_float, "0.005", 0.005),
        (positive_float, "2", 2.0),
        (threshold_list, "0.05,0.01", [0.05, 0.01]),
        (threshold_list, "0.05, 0.02,", [0.05, 0.02]),
    ],
)
def test_flag_types_accept_good_values(parse, text, value):
    assert parse(text) == value


@pytest.mark.parametrize(
    "parse, text, message",
    [
        (positive_int, "0", "must be a positive integer, got 0"),
        (positive_int, "1.5", "must be a positive integer, got '1.5'"),
        (positive_float, "-0.01", "must be positive and finite, got -0.01"),
        (positive_float, "nan", "must be positive and finite, got nan"),
        (positive_float, "inf", "must be positive and finite, got inf"),
        (positive_float, "1cm", "must be a positive number, got '1cm'"),
        (threshold_list, "", "thresholds must list at least one threshold"),
        (threshold_list, "0.05,0", "thresholds[1] must be positive and finite, got 0.0"),
        (threshold_list, "0.05,a", "expected comma-separated numbers, got '0.05,a'"),
    ],
)
def test_flag_types_reject_bad_values(parse, text, message):
    with pytest.raises(argparse.ArgumentTypeError) as error:
        parse(text)
    assert message in str(error.value)


def test_every_relative_link_of_the_readme_exists():
    root = README.parent
    links = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", README.read_text())
    local = [link for link in links if "://" not in link]
    assert local, "the README links nothing"
    assert [link for link in local if not (root / link).exists()] == []
