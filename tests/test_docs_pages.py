"""The measurement pages of ``docs/`` are written by the benchmarks that measure them.

Each page-writing benchmark renders its whole page from a measurement record (``benchmarks/pages.py``): a
tiny measurement must produce a page with the fixed head, the machine and date line and the table, and every
committed page must be exactly what its script renders from its committed record, so that a number edited
into a page by hand, or a record changed without its page, fails here.
"""

from __future__ import annotations

import importlib
import re
import sys
from pathlib import Path
from types import ModuleType

import pytest

ROOT = Path(__file__).resolve().parent.parent
BENCHMARKS = ROOT / "benchmarks"
DOCS = ROOT / "docs"

#: Generated page -> the benchmark that writes it and a header cell of its table.
GENERATED = {
    "speed.md": ("env_throughput", "| env | env steps/s | physics limit steps/s |"),
    "step_profile.md": ("step_profile", "| part | timed (us) |"),
    "soak.md": ("soak", "| steps | resident MB |"),
    "oracles.md": ("oracle_success", "| env | steps | 5 cm / 0.3 rad |"),
    "training_speed.md": ("train_throughput", "| preset | GFLOP / step | threads |"),
}


def benchmark(name: str) -> ModuleType:
    """The benchmark script ``benchmarks/NAME.py`` as a module."""
    if str(BENCHMARKS) not in sys.path:
        sys.path.insert(0, str(BENCHMARKS))
    return importlib.import_module(name)


def assert_page(text: str, script: str, table_header: str, date: str, cpu: str) -> None:
    pages = benchmark("pages")
    lines = text.splitlines()
    assert lines[0] == pages.GENERATED_MARK.format(script=f"benchmarks/{script}.py")
    assert lines[1].startswith("# ")
    assert f"python benchmarks/{script}.py" in text and "--page" in text, "the page names its command"
    machine = [line for line in lines if line.startswith("**Measured**")]
    assert len(machine) == 1, "the machine and date are stated once"
    assert date in machine[0] and cpu in machine[0]
    assert text.index(machine[0]) < text.index(table_header), "the machine line is at the top, above the tables"


def test_a_tiny_env_throughput_measurement_writes_its_page(tmp_path, monkeypatch):
    env_throughput = benchmark("env_throughput")
    page = tmp_path / "speed.md"
    argv = ["--env", "PandaReach-v0", "--steps", "20", "--rounds", "1", "--no-panda-gym", "--page", str(page)]
    monkeypatch.setattr(sys, "argv", ["env_throughput.py", *argv])
    env_throughput.main()
    record = benchmark("pages").load_record(page)
    text = page.read_text()
    assert_page(text, "env_throughput", GENERATED["speed.md"][1], record["date"], record["machine"]["cpu"])
    assert re.search(r"^\| PandaReach-v0 \| \d+ \| \d+ \| \d+% \| skipped \| - \| \d+ \|$", text, re.M)
    assert not list(tmp_path.glob("**/*.tmp")), "the temporary files are replaced, not left behind"


def test_a_tiny_soak_writes_its_page_with_the_verdicts(tmp_path):
    soak = benchmark("soak")
    page = tmp_path / "soak.md"
    assert soak.main(["--env", "PandaReach-v0", "--steps", "40", "--window", "20", "--page", str(page)]) == 0
    record = benchmark("pages").load_record(page)
    text = page.read_text()
    assert_page(text, "soak", GENERATED["soak.md"][1], record["date"], record["machine"]["cpu"])
    assert re.search(r"^\| 40 \| \d+\.\d \| \d+ \|$", text, re.M)
    assert "Memory growth after the first window" in text


def test_a_canned_oracle_record_renders_both_tables(tmp_path):
    oracle_success = benchmark("oracle_success")
    cell = {"any": 1.0, "final": 0.5, "first_success": [3, 7, 8]}
    record = {
        "script": "benchmarks/oracle_success.py",
        "command": "python benchmarks/oracle_success.py --episodes 2 --page docs/oracles.md",
        "date": "2031-01-02",
        "machine": {"cpu": "Test CPU 9000", "cores": 4, "affinity": [0]},
        "versions": {"mujoco": "9.9.9"},
        "commit": "abc123",
        "settings": {"episodes": 2, "seed": 0, "max_episode_steps": None},
        "results": {
            "presets": {"PandaReach-v0": dict.fromkeys(["standard", "tight", "precise", "ultra"], cell)},
            "fine": {"PandaReach-v0": {"0.001": {"any": 0.0, "final": 0.0, "first_success": None}}},
        },
    }
    text = oracle_success.render_page(record, tmp_path / "oracles.md")
    assert_page(text, "oracle_success", GENERATED["oracles.md"][1], "2031-01-02", "Test CPU 9000, 4 cores")
    assert "(pinned to core 0)" in text and "MuJoCo 9.9.9" in text and "commit abc123" in text
    assert "| PandaReach-v0 | 50 | 100 / 50 | 100 / 50 | 100 / 50 | 100 / 50 | 3 / 7 / 8 |" in text
    assert "| PandaReach-v0 | 50 | 0 / 0 | - |" in text


@pytest.mark.parametrize("name", sorted(GENERATED))
def test_each_committed_page_is_what_its_script_renders_from_its_record(name):
    script, table_header = GENERATED[name]
    page = DOCS / name
    record = benchmark("pages").load_record(page)
    assert record["script"] == f"benchmarks/{script}.py"
    rendered = benchmark(script).render_page(record, Path("docs") / name)
    expected = rendered if rendered.endswith("\n") else rendered + "\n"
    assert page.read_text() == expected, (
        f"docs/{name} differs from its record: regenerate it with `python benchmarks/{script}.py --page "
        f"docs/{name} --from-record` (or measure again)"
    )
    assert_page(
        page.read_text(),
        script,
        table_header,
        record["date"] or "unrecorded",
        record["machine"]["cpu"] or "unrecorded",
    )


def test_every_relative_link_of_the_docs_and_the_agent_reference_exists():
    files = [*DOCS.glob("*.md"), ROOT / "baselines" / "README.md"]
    missing = []
    for file in files:
        for link in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", file.read_text()):
            if "://" not in link and not (file.parent / link).exists():
                missing.append(f"{file.relative_to(ROOT)}: {link}")
    assert missing == []
