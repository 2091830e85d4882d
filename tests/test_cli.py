"""The ``ppb`` command line and the README's registry table."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

from panda_precision_bench.cli import envs_table_markdown, main, presets_table_markdown
from panda_precision_bench.registry import TASKS

README = Path(__file__).resolve().parents[1] / "README.md"


def test_envs_lists_every_registered_env(capsys):
    assert main(["envs"]) == 0
    out = capsys.readouterr().out
    assert all(env_id in out for env_id in TASKS)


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
    assert message in capsys.readouterr().err


def test_console_script_help():
    result = subprocess.run(
        [sys.executable, "-m", "panda_precision_bench.cli", "demo", "--help"], capture_output=True, text=True
    )
    assert result.returncode == 0 and "--distance-threshold" in result.stdout
