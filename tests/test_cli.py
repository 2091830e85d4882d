"""The ``ppb`` command line and the README's registry table."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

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


def test_demo_video_without_a_display_renders_with_egl(tmp_path):
    video = tmp_path / "reach.mp4"
    command = PPB + ["demo", "PandaReach-v0", "--policy", "random", "--episodes", "1", "--video", str(video)]
    result = subprocess.run(command, capture_output=True, text=True, env=headless())
    assert result.returncode == 0, result.stderr[-3000:]
    assert "note: no display, rendering offscreen with MUJOCO_GL=egl" in result.stderr
    assert "Traceback" not in result.stderr and "GLFW" not in result.stderr
    assert video.stat().st_size > 1000


def test_demo_render_without_a_display_says_what_to_do():
    command = PPB + ["demo", "PandaReach-v0", "--episodes", "1", "--render"]
    result = subprocess.run(command, capture_output=True, text=True, env=headless())
    assert result.returncode == 2
    (line,) = result.stderr.splitlines()
    assert line.startswith("error: --render opens a window, but there is no display") and "--video" in line


def test_console_script_help():
    result = subprocess.run(PPB + ["demo", "--help"], capture_output=True, text=True)
    assert result.returncode == 0 and "--distance-threshold" in result.stdout
