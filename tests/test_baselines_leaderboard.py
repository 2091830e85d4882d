"""The leaderboard: evidence-backed entries, the checks that reject faked or mixed runs, verify, the
statistics, and reproducing a spec with a user strategy."""

from __future__ import annotations

import copy
import csv
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from baselines.agent.strategies import get_strategy
from baselines.commands import evaluate, leaderboard, train
from baselines.errors import UserError
from baselines.experiments import executors
from baselines.experiments.evidence import (
    Entry,
    entry_key,
    entry_name,
    evidence_from_run,
    read_entries,
    regroup_entries,
    write_entry,
)
from baselines.experiments.evidence_checks import check_evidence
from baselines.experiments.leaderboard import chosen, chosen_entries, load_spec, summary_table, what_differs
from baselines.experiments.leaderboard.reproduce import spec_run
from baselines.experiments.provenance import LEADERBOARD_RECORDS, git_commit
from baselines.experiments.rundir import RunDir

#: A tiny protocol: 400 steps (before learning starts, so each run takes seconds), 3 episodes every 200.
FLAGS = ["--env", "PandaReach-v0", "--strategy", "future", "--preset", "small", "--timesteps", "400",
         "--eval-freq", "200", "--eval-episodes", "3", "--no-progress", "--device", "cpu"]  # fmt: skip


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Three finished runs (seeds 0-2), and one of seed 3 with another evaluation protocol."""
    root = tmp_path_factory.mktemp("trained")
    for seed in range(3):
        assert train.main([*FLAGS, "--seed", str(seed), "--out", str(root / f"seed{seed}")]) == 0
    protocol = [*FLAGS, "--seed", "3", "--out", str(root / "other_protocol")]
    protocol[protocol.index("--eval-episodes") + 1] = "2"
    assert train.main(protocol) == 0
    return root


def _copy(trained: Path, name: str, into: Path, commit: str = "0123456789ab") -> RunDir:
    """A copy of a trained run, its commit set to ``commit`` (the suite may run in a dirty checkout)."""
    run = RunDir(shutil.copytree(trained / name, into / name))
    _edit_config(run, commit=commit)
    return run


def _edit_config(run: RunDir, **changes) -> None:
    config = json.loads(run.config_file.read_text())
    run.config_file.write_text(json.dumps({**config, **changes}))


def _edit_metrics(run: RunDir, edit) -> None:
    metrics = json.loads(run.metrics_json.read_text())
    edit(metrics)
    run.metrics_json.write_text(json.dumps(metrics))


def _resumed(run: RunDir, at_timesteps: int, **fields: str) -> None:
    """Record in ``run`` one resume at ``at_timesteps`` with ``fields`` (a commit, say)."""
    _edit_config(run, resumes=[{"at_timesteps": at_timesteps, "time": "2026-12-17T04:00:00+00:00", **fields}])


def _rows(board: Path) -> list[dict[str, str]]:
    with open(board / "results.csv", newline="") as file:
        return list(csv.DictReader(file))


def _add(board: Path, *args: str) -> int:
    return leaderboard.main(["--dir", str(board), "add", *args])


def test_add_writes_evidence_and_every_number_comes_from_it(trained: Path, tmp_path: Path) -> None:
    runs = [_copy(trained, f"seed{seed}", tmp_path) for seed in range(2)]
    board = tmp_path / "board"
    assert _add(board, *(str(run.path) for run in runs)) == 0
    (row,) = _rows(board)
    assert (row["env_id"], row["strategy"], row["preset"], row["seeds"], row["eval_episodes"]) == (
        "PandaReach-v0", "future", "small", "0 1", "3"
    )  # fmt: skip
    assert row["backend"] == "sbx" and len(row["dynamics_fingerprint"]) == 16 and row["dirty"] == "no"
    maxima = [max(e["success_rate"] for e in run.read_metrics()["evaluations"]) for run in runs]
    assert float(row["max_success_mean"]) == pytest.approx(sum(maxima) / 2, abs=1e-4)
    (entry_dir,) = (board / "evidence").iterdir()
    seed_file = json.loads((entry_dir / "seed1.json").read_text())
    assert check_evidence(seed_file, "seed1") == []
    assert len(seed_file["evaluations"][-1]["outcomes"]) == 3  # per-episode outcomes, not just rates
    assert not list(entry_dir.glob("*.zip"))  # text only, never a model
    assert "| PandaReach-v0 | 0.05 m | future | small | 400 | 200 x 3 | sbx |" in (board / "README.md").read_text()
    assert leaderboard.main(["--dir", str(board), "verify"]) == 0

    # A later seed completes the entry; another protocol is another row, never a replacement. That seed was
    # resumed on another commit: its evidence keeps the resume, and the row names both commits.
    later = _copy(trained, "seed2", tmp_path)
    _resumed(later, 200, commit="fedcba987654")
    assert _add(board, str(later.path)) == 0
    assert _add(board, str(_copy(trained, "other_protocol", tmp_path).path)) == 0
    rows = _rows(board)
    assert sorted((r["seeds"], r["eval_episodes"]) for r in rows) == [("0 1 2", "3"), ("3", "2")]
    assert next(r for r in rows if r["seeds"] == "0 1 2")["commit"] == "0123456789ab fedcba987654"
    seed_file = json.loads((entry_dir / "seed2.json").read_text())
    assert [resume["commit"] for resume in seed_file["provenance"]["resumes"]] == ["fedcba987654"]
    assert leaderboard.main(["--dir", str(board), "verify"]) == 0


def test_add_rejects_faked_incomplete_and_out_of_range_runs(
    trained: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    board = tmp_path / "board"
    fake = _copy(trained, "seed0", tmp_path / "fake")  # config.json and metrics.json only
    for path in fake.path.iterdir():
        if path.name not in ("config.json", "metrics.json"):
            shutil.rmtree(path) if path.is_dir() else path.unlink()
    unfinished = _copy(trained, "seed1", tmp_path / "unfinished")
    _edit_metrics(unfinished, lambda m: m.update(complete=False))
    cases = [(fake, "final_model.zip: missing"), (unfinished, "complete: false")]

    rate = _copy(trained, "seed2", tmp_path / "rate")
    _edit_metrics(rate, lambda m: m["evaluations"][-1].update(success_rate=7.5))
    cases.append((rate, "evaluations[2].success_rate: 7.5 but its outcomes give 0"))
    budget = _copy(trained, "seed0", tmp_path / "budget")
    _edit_config(budget, timesteps=-1000)
    cases.append((budget, "config.timesteps: must be positive"))
    for field, value, message in (
        ("env_id", "PandaJuggle-v0", "unknown environment 'PandaJuggle-v0'"),
        ("strategy", "oracle", "unknown strategy 'oracle'"),
        ("preset", "huge", "unknown preset 'huge'"),
    ):
        run = _copy(trained, "seed0", tmp_path / field)
        _edit_config(run, **{field: value})
        cases.append((run, f"config.{field}: {message}"))
    relabelled = _copy(trained, "seed0", tmp_path / "relabelled")  # a future run called next_future
    _edit_config(relabelled, strategy="next_future")
    trained_by = "'baselines.agent.strategies.FutureHerReplayBuffer'"
    cases.append((relabelled, f"provenance.strategy_class: {trained_by}, but"))
    tuned = _copy(trained, "seed0", tmp_path / "tuned")  # other hyperparameters under the preset's name
    _edit_config(tuned, preset_values={**tuned.read_config_json()["preset_values"], "gamma": 0.5})
    cases.append((tuned, "provenance.preset_values:"))
    backend = _copy(trained, "seed0", tmp_path / "backend")
    _edit_config(backend, backend="magic")
    cases.append((backend, "provenance.backend: unknown value 'magic'"))
    dirty = _copy(trained, "seed0", tmp_path / "dirty", commit="0123456789ab-dirty")
    cases.append((dirty, "provenance.commit: 0123456789ab-dirty is dirty"))
    resumed_dirty = _copy(trained, "seed1", tmp_path / "resumed_dirty")  # started clean, resumed on a dirty tree
    _resumed(resumed_dirty, 200, commit="fe-dirty")
    cases.append((resumed_dirty, "provenance.resumes[0].commit: fe-dirty is dirty"))
    dirty_and_short = _copy(trained, "seed2", tmp_path / "dirty_and_short", commit="0123456789ab-dirty")
    _edit_config(dirty_and_short, timesteps=-1000)  # each fault is reported, the dirty commit too
    cases.append((dirty_and_short, "provenance.commit: 0123456789ab-dirty is dirty"))
    cases.append((dirty_and_short, "config.timesteps: must be positive"))
    resumed_late = _copy(trained, "seed1", tmp_path / "resumed_late")
    _resumed(resumed_late, 4000)
    cases.append((resumed_late, "provenance.resumes: at_timesteps [4000] past the budget 400"))
    for run, message in cases:
        assert _add(board, str(run.path)) == 2, message
        error = capsys.readouterr().err
        assert f"{run.path}: " in error and message in error, error
    assert not (board / "evidence").exists()  # nothing was written

    assert _add(board, str(dirty.path), "--allow-dirty") == 0  # allowed, then marked
    assert _rows(board)[0]["dirty"] == "yes" and "(dirty)" in (board / "README.md").read_text()
    assert leaderboard.main(["--dir", str(board), "verify"]) == 0
    # A clean seed joining the entry keeps its mark: the dirty seed is still in it.
    assert _add(board, str(_copy(trained, "seed1", tmp_path / "clean").path)) == 0
    assert _rows(board)[0]["seeds"] == "0 1" and _rows(board)[0]["dirty"] == "yes"
    assert leaderboard.main(["--dir", str(board), "verify"]) == 0


def test_add_re_evaluates_the_last_policy_and_rejects_claims_it_does_not_reproduce(
    trained: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = _copy(trained, "seed0", tmp_path)

    def claim_a_success(metrics: dict) -> None:  # consistent rates, but not what the policy does
        last = metrics["evaluations"][-1]
        last["outcomes"][0][2] = last["outcomes"][0][3] = True
        last["success_rate"] = last["final_success_rate"] = 1 / 3

    assert not run.read_metrics()["evaluations"][-1]["outcomes"][0][2]  # the untrained policy fails
    _edit_metrics(run, claim_a_success)
    assert _add(tmp_path / "board", str(run.path)) == 2
    assert f"{run.path}: evaluations[2].chain: does not follow" in capsys.readouterr().err
    _relink(run)
    assert _add(tmp_path / "board", str(run.path)) == 2
    assert f"{run.path}: evaluations[2].outcomes: the kept policy gives" in capsys.readouterr().err


def test_add_rejects_mixed_runs_repeated_seeds_and_spec_mismatches(
    trained: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    board = tmp_path / "board"
    (board / "specs").mkdir(parents=True)
    first, second = _copy(trained, "seed0", tmp_path), _copy(trained, "other_protocol", tmp_path)
    assert _add(board, str(first.path), str(second.path)) == 2
    assert f"{second.path}: eval_episodes: differ from {first.path}" in capsys.readouterr().err
    again = _copy(trained, "seed0", tmp_path / "again")
    assert _add(board, str(first.path), str(again.path)) == 2
    assert "config.seed: the runs repeat seeds [0, 0]" in capsys.readouterr().err

    spec = {"envs": "PandaReach-v0", "strategies": "future", "preset": "small", "thresholds": 0.05,
            "seeds": [0, 1], "timesteps": 400, "eval_freq": 200, "eval_episodes": 5}  # fmt: skip
    (board / "specs" / "reach.json").write_text(json.dumps(spec))
    assert _add(board, str(first.path), "--spec", "reach") == 2
    assert f"{first.path}: config.eval_episodes 3 (spec: 5)" in capsys.readouterr().err
    (board / "specs" / "reach.json").write_text(json.dumps({**spec, "eval_episodes": 3}))
    assert _add(board, str(first.path), "--spec", "reach") == 0
    assert _add(board, str(first.path), "--spec", "reach") == 2  # already in the entry
    assert "already has seeds [0]" in capsys.readouterr().err
    (board / "specs" / "reach_sb3.json").write_text(json.dumps({**spec, "eval_episodes": 3, "backend": "sb3"}))
    assert _add(board, str(_copy(trained, "seed0", tmp_path / "sb3").path), "--spec", "reach_sb3") == 2
    assert "provenance.backend 'sbx' (spec: 'sb3')" in capsys.readouterr().err
    run = spec_run(load_spec(board, "reach_sb3")[1].runs[0], tmp_path / "run")
    assert run.spec.backend == "sb3" and run.state == "new"
    for bad, message in (({"seeds": []}, "seeds must be"), ({"timesteps": -5}, "timesteps must be a positive"),
                         ({"preset": "huge"}, "unknown preset"), ({"typo": 1}, "unknown keys ['typo']"),
                         ({"thresholds": [0.05, 0.02]}, "names 2 configurations; a spec is one entry"),
                         ({"backend": "tf"}, "backend: unknown value 'tf'"),
                         ({"backend": "sb3", "network_init": "flax"}, "'flax' is an sbx option")):  # fmt: skip
        (board / "specs" / "bad.json").write_text(json.dumps({**spec, **bad}))
        assert _add(board, str(first.path), "--spec", "bad") == 2
        assert message in capsys.readouterr().err


def test_a_rerun_to_the_bit_replaces_its_seed_and_brings_the_policies_an_older_run_did_not_keep(
    trained: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    board = tmp_path / "board"
    first = _copy(trained, "seed0", tmp_path / "first")
    assert _add(board, "--reruns", str(first.path)) == 2
    assert "no entry of these runs' configuration" in capsys.readouterr().err
    assert _add(board, str(first.path), str(_copy(trained, "seed1", tmp_path / "first").path)) == 0
    (entry_dir,) = (board / "evidence").iterdir()
    for seed in (0, 1):  # as an older ppb train recorded them: no kept policies, trained on another commit
        path = entry_dir / f"seed{seed}.json"
        doc = json.loads(path.read_text())
        for evaluation in doc["evaluations"]:
            del evaluation["policy_sha256"], evaluation["chain"]
        doc["provenance"].update(commit="aaaaaaaaaaaa", created="2026-12-01T00:00:00+00:00")
        path.write_text(json.dumps(doc))
    assert leaderboard.main(["--dir", str(board), "render"]) == 0
    before = _rows(board)

    assert _add(board, "--reruns", str(_copy(trained, "seed0", tmp_path / "rerun").path)) == 0
    seed0 = json.loads((entry_dir / "seed0.json").read_text())
    assert all("policy_sha256" in evaluation for evaluation in seed0["evaluations"])
    assert seed0["provenance"]["rerun_of"] == {"commit": "aaaaaaaaaaaa", "created": "2026-12-01T00:00:00+00:00"}
    assert check_evidence(seed0, "seed0") == []
    changed = {name for name, value in _rows(board)[0].items() if before[0][name] != value}
    assert changed == {"commit", "date"}  # the numbers stay
    assert leaderboard.main(["--dir", str(board), "verify"]) == 0

    # A run that is not the held seed's very training, or of a seed the entry lacks, replaces nothing.
    held = json.loads((entry_dir / "seed1.json").read_text())
    evaluation = held["evaluations"][1]  # one episode's return other than the rerun's, consistently recorded
    evaluation["outcomes"][0][4] += 0.003
    evaluation["mean_return"] = sum(outcome[4] for outcome in evaluation["outcomes"]) / 3
    (entry_dir / "seed1.json").write_text(json.dumps(held))
    assert _add(board, "--reruns", str(_copy(trained, "seed1", tmp_path / "rerun").path)) == 2
    assert "seed 1: evaluations[1].outcomes differs from the entry's seed" in capsys.readouterr().err
    assert _add(board, "--reruns", str(_copy(trained, "seed2", tmp_path / "rerun").path)) == 2
    assert "seed 2: not in entry" in capsys.readouterr().err
    assert json.loads((entry_dir / "seed1.json").read_text()) == held
    assert check_evidence({**seed0, "provenance": {**seed0["provenance"], "rerun_of": "aaaa"}}, "s") == [
        "s: provenance.rerun_of: expected {commit, created} as strings, got 'aaaa'"
    ]


COMMITTED_SPECS = sorted((Path(__file__).resolve().parents[1] / "leaderboard" / "specs").glob("*.json"))


@pytest.mark.parametrize("path", COMMITTED_SPECS, ids=[path.stem for path in COMMITTED_SPECS])
def test_every_committed_spec_is_valid(path: Path) -> None:
    name, spec = load_spec(path.parents[1], path.stem)
    assert name == path.stem and len(spec.runs) == len(spec.seeds) > 0


@pytest.mark.slow
def test_matmul_dtype_names_its_own_entry_and_must_match_the_spec(
    trained: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    board = tmp_path / "board"
    (board / "specs").mkdir(parents=True)
    spec = {"envs": "PandaReach-v0", "strategies": "future", "preset": "small", "thresholds": 0.05,
            "seeds": [0, 1], "timesteps": 400, "eval_freq": 200, "eval_episodes": 3}  # fmt: skip
    (board / "specs" / "reach.json").write_text(json.dumps(spec))
    (board / "specs" / "reach_bf16.json").write_text(json.dumps({**spec, "matmul_dtype": "bfloat16"}))
    float32 = _copy(trained, "seed0", tmp_path / "float32")
    bf16 = _copy(trained, "seed0", tmp_path / "bf16")
    _edit_config(bf16, matmul_dtype="bfloat16")  # 400 steps end before learning starts: the same outcomes

    assert _add(board, str(bf16.path), "--spec", "reach") == 2
    assert f"{bf16.path}: provenance.matmul_dtype 'bfloat16' (spec: 'float32')" in capsys.readouterr().err
    assert _add(board, str(float32.path), "--spec", "reach_bf16") == 2
    assert "provenance.matmul_dtype 'float32' (spec: 'bfloat16')" in capsys.readouterr().err
    assert _add(board, str(float32.path), "--spec", "reach") == 0
    assert _add(board, str(bf16.path), "--spec", "reach_bf16") == 0  # seed 0 again, but another entry
    rows = {row["matmul_dtype"]: row for row in _rows(board)}
    assert rows.keys() == {"float32", "bfloat16"}
    assert "_sbx_" in rows["float32"]["entry"] and "_sbx-bfloat16_" in rows["bfloat16"]["entry"]
    assert rows["float32"]["max_success_mean"] == rows["bfloat16"]["max_success_mean"]
    readme = (board / "README.md").read_text()
    assert "| sbx-bfloat16 |" in readme and "| sbx |" in readme
    assert leaderboard.main(["--dir", str(board), "verify"]) == 0

    loaded = load_spec(board, "reach_bf16")[1].runs[0]
    flags = spec_run(loaded, tmp_path / "run").train_args()
    assert flags[flags.index("--matmul-dtype") + 1] == "bfloat16"
    with pytest.raises(UserError, match="matmul_dtype='float32', not 'bfloat16'"):
        spec_run(loaded, float32.path)  # a float32 run is never reused for a bfloat16 spec
    (board / "specs" / "bad.json").write_text(json.dumps({**spec, "matmul_dtype": "float16"}))
    with pytest.raises(UserError, match="matmul_dtype: unknown value 'float16'"):
        load_spec(board, "bad")


@pytest.mark.slow
def test_plot_puts_chosen_entries_on_one_panel_labelled_by_what_differs(
    trained: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    board = tmp_path / "board"
    bf16 = _copy(trained, "seed0", tmp_path / "bf16")
    _edit_config(bf16, matmul_dtype="bfloat16")  # 400 steps end before learning starts: the same outcomes
    for run in (_copy(trained, "seed0", tmp_path / "f32"), _copy(trained, "seed1", tmp_path / "f32"), bf16):
        assert _add(board, str(run.path)) == 0
    names = sorted(path.name for path in (board / "evidence").iterdir())
    assert len(names) == 2 and "_sbx-bfloat16_" in names[0] and "_sbx_" in names[1]

    drawn: dict = {}
    monkeypatch.setattr(chosen, "plot_curve_panel", lambda lines, title, out, ylabel: drawn.update(
        lines=lines, title=title, out=out, ylabel=ylabel))  # fmt: skip
    out = tmp_path / "both.png"
    assert leaderboard.main(["--dir", str(board), "plot", *names, "--out", str(out)]) == 0
    assert list(drawn["lines"]) == ["future [sbx-bfloat16] (1 seed)", "future [sbx] (2 seeds)"]
    assert [len(curves) for curves in drawn["lines"].values()] == [1, 2]
    assert drawn["title"].startswith("PandaReach-v0, 0.05 m, small, 400 steps\neval 200 x 3, 1 envs, dynamics ")
    assert drawn["out"] == out and drawn["ylabel"] == "success rate"

    # Paths work as names; the final-step metric reads the evidence's other curve.
    paths = [str(board / "evidence" / name) for name in names]
    assert leaderboard.main(["--dir", str(board), "plot", *paths, "--out", str(out), "--metric",
                             "final_success_rate"]) == 0  # fmt: skip
    evidence = json.loads((board / "evidence" / names[0] / "seed0.json").read_text())["evaluations"]
    curve = drawn["lines"]["future [sbx-bfloat16] (1 seed)"][0]
    assert curve.success.tolist() == [e["final_success_rate"] for e in evidence]
    assert drawn["ylabel"] == "final success rate"

    capsys.readouterr()
    assert leaderboard.main(["--dir", str(board), "plot", names[0], "no_such_entry", "--out", str(out)]) == 2
    assert "no such entries or specs in" in capsys.readouterr().err
    assert leaderboard.main(["--dir", str(board), "plot", names[0], names[0], "--out", str(out)]) == 2
    assert f"entries named twice: {names[0]}" in capsys.readouterr().err


def test_plot_writes_the_figure(trained: Path, tmp_path: Path) -> None:
    board = tmp_path / "board"
    assert _add(board, str(_copy(trained, "seed0", tmp_path).path)) == 0
    (name,) = (path.name for path in (board / "evidence").iterdir())
    out = tmp_path / "figure.png"
    assert leaderboard.main(["--dir", str(board), "plot", name, "--out", str(out)]) == 0
    assert out.read_bytes().startswith(b"\x89PNG")


def test_seeds_tabulates_each_seed_of_the_chosen_entries_from_their_evidence(
    trained: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from baselines.experiments.seed_table import seed_table

    board = _reach_specs(tmp_path, reach={"seeds": [0, 1], "timesteps": 400, "eval_freq": 200, "eval_episodes": 3})
    runs = [_copy(trained, f"seed{seed}", tmp_path) for seed in (1, 0)]
    _resumed(runs[1], 200, commit="fedcba9876543210")
    assert _add(board, *(str(run.path) for run in runs), "--spec", "reach") == 0
    (name,) = (path.name for path in (board / "evidence").iterdir())

    # The table's numbers, on evidence whose success rates are set here (400 steps learn nothing).
    (entry,) = chosen_entries(board, ["reach"])
    docs = copy.deepcopy(entry.seeds)
    for doc, (rates, final) in zip(docs, (([0.1, 0.95, 0.5], 0.3), ([0.0, 0.4, 0.4], 0.25)), strict=True):
        for evaluation, rate in zip(doc["evaluations"], rates, strict=True):
            evaluation["success_rate"] = rate
        doc["evaluations"][-1]["final_success_rate"] = final
        doc["provenance"]["wall_time_s"] = 5400.0
    edited = Entry(entry.name, docs, entry.spec, 0.9)
    header, rule, *rows = seed_table([edited]).splitlines()
    assert header.startswith(
        "| strategy | seed | success, every 200 steps (200 to 400) | max success | first at 0.9 "
    )
    assert rule == "|---|---|---|---|---|---|---|---|"
    assert rows == [
        "| `future` | 0 | 0.95, 0.50 | 0.95 at 200 | 200 | 0.30 | 1.50 | 0123456 fedcba9 |",
        "| `future` | 1 | 0.40, 0.40 | 0.40 at 200 | never | 0.25 | 1.50 | 0123456 |",
    ]
    assert seed_table([edited], every=400).splitlines()[2] == (
        "| `future` | 0 | 0.50 | 0.95 at 200 | 200 | 0.30 | 1.50 | 0123456 fedcba9 |")  # fmt: skip
    for every, message in ((300, "no multiple of .* evaluation frequency \\(200\\)"),
                           (0, "--every must be a positive"), (800, "no evaluation after step 0")):  # fmt: skip
        with pytest.raises(UserError, match=message):
            seed_table([edited], every=every)

    # The command: by spec or entry name, the same table; entries evaluated at other steps stay apart.
    capsys.readouterr()  # what `add` printed
    assert leaderboard.main(["--dir", str(board), "seeds", "reach"]) == 0
    by_spec = capsys.readouterr().out
    assert leaderboard.main(["--dir", str(board), "seeds", str(board / "evidence" / name)]) == 0
    assert capsys.readouterr().out == by_spec == seed_table([entry])
    late = copy.deepcopy(entry.seeds)
    for doc in late:
        for evaluation in doc["evaluations"]:
            evaluation["timesteps"] += 1000
    with pytest.raises(UserError, match="evaluated at different steps"):
        seed_table([entry, Entry("late", late, "", 0.9)])
    # Entries that differ besides the strategy: each row says what tells its entry apart (the command's labels).
    bf16 = copy.deepcopy(entry.seeds)
    for doc in bf16:
        doc["provenance"]["matmul_dtype"] = "bfloat16"
    both = [entry, Entry("bf16", bf16, "", 0.9)]
    labels = what_differs(both)[2]
    assert labels == ["sbx", "sbx-bfloat16"]
    rows = seed_table(both, labels=labels).splitlines()[2:]
    assert [row.split(" | ")[0] for row in rows] == ["| `future` (sbx)"] * 2 + ["| `future` (sbx-bfloat16)"] * 2
    other = _copy(trained, "other_protocol", tmp_path)
    assert _add(board, str(other.path)) == 0
    other_name = next(path.name for path in (board / "evidence").iterdir() if path.name != name)
    # As if added under the same spec on other dynamics, say: naming the spec is then ambiguous.
    other_entry = {"spec": "reach", "success_level": 0.9}
    (board / "evidence" / other_name / "entry.json").write_text(json.dumps(other_entry))
    assert leaderboard.main(["--dir", str(board), "seeds", "reach"]) == 2
    assert f"spec reach has 2 entries, name one: {min(name, other_name)}" in capsys.readouterr().err
    assert leaderboard.main(["--dir", str(board), "seeds", "nothing"]) == 2
    assert "no such entries or specs in" in capsys.readouterr().err


def test_evidence_without_run_settings_reads_as_it_was_made(trained: Path, tmp_path: Path) -> None:
    doc = evidence_from_run(_copy(trained, "seed0", tmp_path))
    assert doc["provenance"]["matmul_dtype"] == "float32" and doc["provenance"]["network_init"] == "torch"
    del doc["provenance"]["matmul_dtype"], doc["provenance"]["network_init"]  # from before they were recorded
    assert check_evidence(doc, "old") == []
    key = entry_key(doc)  # sbx runs of that time had flax's initialisation
    assert (key["backend"], key["matmul_dtype"], key["network_init"]) == ("sbx", "float32", "flax")
    assert "_sbx-flaxinit_" in entry_name(key)
    doc["provenance"]["backend"] = "sb3"  # and sb3 runs PyTorch's, as ever
    assert entry_key(doc)["network_init"] == "torch" and "_sb3_" in entry_name(entry_key(doc))
    doc["provenance"]["matmul_dtype"] = "float8"
    assert check_evidence(doc, "bad") == [
        "bad: provenance.matmul_dtype: unknown value 'float8'; known: float32, bfloat16"
    ]
    doc["provenance"].update(matmul_dtype="float32", network_init="flax")
    assert check_evidence(doc, "bad") == [
        "bad: provenance.network_init: 'flax' is an sbx option (sb3's networks are PyTorch's)"
    ]


def test_verify_recomputes_every_row_and_fails_on_stale_dynamics_until_they_are_marked(
    trained: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    board = tmp_path / "board"
    assert _add(board, str(_copy(trained, "seed0", tmp_path).path)) == 0
    verify = ["--dir", str(board), "verify"]
    assert leaderboard.main(verify) == 0
    capsys.readouterr()

    (figure,) = (board / "figures").glob("PandaReach-v0_*.png")  # a figure of other data in its place
    original = figure.read_bytes()
    from baselines.agent.metrics import LearningCurve
    from baselines.experiments.plotting import plot_curve_panel

    other = LearningCurve(np.array([0, 200, 400]), np.array([1.0, 1.0, 1.0]))
    plot_curve_panel({"future (1 seed)": [other]}, "other", figure, description="data sha256 0")
    assert leaderboard.main(verify) == 1
    assert f"{figure}: shows other data than the evidence gives" in capsys.readouterr().err
    figure.write_bytes(original)

    results = (board / "results.csv").read_text()
    (board / "results.csv").write_text(results.replace(",0 1,", ",0 1 2,").replace("future", "next_future"))
    assert leaderboard.main(verify) == 1
    assert "results.csv: differs from what the evidence gives" in capsys.readouterr().err
    (board / "results.csv").write_text(results)

    (seed_file,) = (board / "evidence").glob("*/seed0.json")
    doc = json.loads(seed_file.read_text())
    doc["evaluations"][1]["success_rate"] = 1.0
    seed_file.write_text(json.dumps(doc))
    assert leaderboard.main(verify) == 1
    assert f"{seed_file}: evaluations[1].success_rate: 1.0 but its outcomes give" in capsys.readouterr().err

    doc["evaluations"][1]["success_rate"] = evidence_from_run(RunDir(trained / "seed0"))["evaluations"][1][
        "success_rate"
    ]
    doc["provenance"]["dynamics_fingerprint"] = "0123456789abcdef"  # made on other dynamics
    old_dir = seed_file.parent
    new_dir = old_dir.with_name(old_dir.name.replace(old_dir.name.split("_")[-2], "0123456789abcdef"))
    old_dir.rename(new_dir)
    (new_dir / "seed0.json").write_text(json.dumps(doc))
    assert leaderboard.main(["--dir", str(board), "render"]) == 0
    assert leaderboard.main(verify) == 1  # a current entry that turned stale
    captured = capsys.readouterr()
    assert "1 of 1 entries are on other dynamics than today's envs" in captured.out
    assert f"{new_dir.name}: trained on dynamics 0123456789abcdef, today's PandaReach-v0 has" in captured.err

    retire = ["--dir", str(board), "retire", new_dir.name, "--why", "made on MuJoCo 0.1"]
    assert leaderboard.main(retire) == 0
    assert leaderboard.main(verify) == 0
    assert f"stale: {new_dir.name}: dynamics 0123456789abcdef" in capsys.readouterr().out
    readme = (board / "README.md").read_text()
    stale_table = readme.split("Stale entries")[1]
    assert "`0123456789abcdef`" in stale_table and "made on MuJoCo 0.1 |" in stale_table
    assert "`0123456789abcdef`" not in readme.split("Stale entries")[0]  # never mixed with current entries
    assert [row["stale"] for row in _rows(board)] == ["made on MuJoCo 0.1"]

    # marking is for entries on other dynamics only, and a stale run is not added
    assert _add(board, str(_copy(trained, "seed1", tmp_path).path)) == 0
    current = next(p.name for p in (board / "evidence").iterdir() if p.name != new_dir.name)
    assert leaderboard.main(["--dir", str(board), "retire", current, "--why", "no"]) == 2
    assert f"on today's dynamics, so not stale: {current}" in capsys.readouterr().err
    stale_run = _copy(trained, "seed2", tmp_path)
    _edit_config(stale_run, dynamics_fingerprint="0123456789abcdef")
    assert _add(board, str(stale_run.path)) == 2
    rejected = capsys.readouterr().err
    assert "provenance.dynamics_fingerprint: '0123456789abcdef', today's PandaReach-v0 has" in rejected


def test_recipe_1_fingerprints_read_as_todays_and_regroup_merges_their_entries(
    trained: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # two seeds of one configuration recorded under recipe 1 on two kinds of CPU: the bridge table reads both
    # fingerprints (and recipe 2's, at the install path the evidence was made at) as today's, so `regroup`
    # moves them into one entry; a fingerprint it does not list stays
    from panda_precision_bench.fingerprint import BRIDGE_FILE, current_fingerprint

    earlier = json.loads(BRIDGE_FILE.read_text())["envs"]["PandaReach-v0"]["earlier"]
    (intel,) = [f for f, said in earlier.items() if said.startswith("recipe 1, NumPy with its AVX-512")]
    (amd,) = [f for f, said in earlier.items() if said.startswith("recipe 1, NumPy without AVX-512")]
    (recipe_2,) = [f for f, said in earlier.items() if said.startswith("recipe 2")]
    today = current_fingerprint("PandaReach-v0", intel)
    assert current_fingerprint("PandaReach-v0", amd) == current_fingerprint("PandaReach-v0", recipe_2) == today
    assert today != intel
    assert current_fingerprint("PandaReach-v0", "0123456789abcdef") == "0123456789abcdef"
    assert current_fingerprint("PandaPush-v0", intel) == intel  # the table is per env

    evidence = tmp_path / "board" / "evidence"
    docs = [evidence_from_run(_copy(trained, f"seed{seed}", tmp_path)) for seed in range(3)]
    for doc, recorded in zip(docs, (intel, amd, "0123456789abcdef"), strict=True):
        doc["provenance"]["dynamics_fingerprint"] = recorded
        directory = evidence / entry_name(entry_key(doc)).replace(today, recorded)  # named as recipe 1 had it
        directory.mkdir(parents=True)
        (directory / f"seed{doc['config']['seed']}.json").write_text(json.dumps(doc))
        (directory / "entry.json").write_text(json.dumps({"spec": "", "success_level": 0.9}))
    board = ["--dir", str(tmp_path / "board")]
    assert leaderboard.main([*board, "verify"]) == 1
    assert "(run `regroup`)" in capsys.readouterr().err
    assert leaderboard.main([*board, "regroup"]) == 0
    assert "moved 2 seed files" in capsys.readouterr().out
    assert sorted(path.name.split("_")[-2] for path in evidence.iterdir()) == sorted([today, "0123456789abcdef"])
    merged = evidence / entry_name(entry_key(docs[0]))
    assert sorted(path.name for path in merged.iterdir()) == ["entry.json", "seed0.json", "seed1.json"]
    unknown = next(path.name for path in evidence.iterdir() if "0123456789abcdef" in path.name)
    assert leaderboard.main([*board, "retire", unknown, "--why", "other dynamics"]) == 0
    assert leaderboard.main([*board, "verify"]) == 0
    assert sorted(row["seeds"] for row in _rows(tmp_path / "board")) == ["0 1", "2"]

    # a seed file that would replace another run's, or entries that disagree, move nothing
    clash = copy.deepcopy(docs[1])
    clash["provenance"]["created"] = "2026-12-20T17:00:00+00:00"  # another run of seed 1
    directory = evidence / entry_name(entry_key(clash)).replace(today, amd)
    directory.mkdir()
    (directory / "seed1.json").write_text(json.dumps(clash))
    (directory / "entry.json").write_text(json.dumps({"spec": "other", "success_level": 0.9}))
    with pytest.raises(UserError, match="nothing regrouped") as error:
        regroup_entries(evidence)
    assert "would replace" in str(error.value) and "disagree" in str(error.value)
    assert (directory / "seed1.json").exists()


@pytest.mark.slow
def test_comparisons_use_rliable_statistics(trained: Path, tmp_path: Path) -> None:
    from baselines.experiments.statistics import iqm_interval, probability_of_improvement

    assert iqm_interval([0.0, 0.5, 0.5, 1.0])[0] == pytest.approx(0.5)
    point, low, high = probability_of_improvement([[1.0], [0.9], [1.0]], [[0.1], [0.2], [0.0]])
    assert point == 1.0 and low == 1.0 and high == 1.0
    point, low, high = probability_of_improvement([[0.5], [0.5]], [[0.5], [0.5]])
    assert point == 0.5  # ties count half

    board = tmp_path / "board"
    future = _copy(trained, "seed0", tmp_path)
    other = _copy(trained, "seed1", tmp_path)
    # a future run standing in for a next_future one: both labels changed, as the label check requires (the class
    # under the path runs recorded before baselines/agent/, which add accepts as the same class)
    _edit_config(other, strategy="next_future", strategy_class="baselines.strategies.NextFutureHerReplayBuffer")
    _edit_metrics(other, lambda m: m["config"].update(strategy="next_future"))
    _relink(other)  # the chain starts from the configuration
    assert _add(board, str(future.path)) == 0
    assert _add(board, str(other.path)) == 0
    readme = (board / "README.md").read_text()
    cells = []
    for summary in (max, np.mean):  # max success, and mean success over evaluations
        a, b = (summary([e["success_rate"] for e in run.read_metrics()["evaluations"]]) for run in (other, future))
        expected = 1.0 if a > b else 0.5 if a == b else 0.0  # one run each
        cells.append(f"{expected:.2f} [{expected:.2f}, {expected:.2f}]")
    assert f"| next_future | 1 / 1 (too few for a claim) | {cells[0]} | {cells[1]} |" in readme
    profile = "performance_profiles_small_sbx.png"  # one per preset and backend, never pooled
    assert profile in readme and (board / "figures" / profile).exists()


@pytest.mark.slow
def test_aggregate_pools_comparisons_of_different_seed_counts(trained: Path, tmp_path: Path) -> None:
    """Comparisons of one preset and backend with other seed counts (three seeds a side at one threshold, one
    at another) are all pooled, each weighing the same, and the README names each with its seed counts."""
    from baselines.experiments.statistics import task_weighted_iqm

    board = tmp_path / "board"
    base = [evidence_from_run(_copy(trained, f"seed{seed}", tmp_path)) for seed in range(3)]
    for strategy in ("future", "next_future"):
        for threshold, n_seeds in ((0.05, 3), (0.02, 1)):
            docs = [copy.deepcopy(doc) for doc in base[:n_seeds]]
            trained_by = get_strategy(strategy).class_path
            for doc in docs:
                doc["config"].update(strategy=strategy, distance_threshold=threshold)
                doc["provenance"]["strategy_class"] = trained_by
                _relink_record(doc)
            write_entry(board / "evidence", docs, "", 0.9, allow_dirty=False)
    assert leaderboard.main(["--dir", str(board), "render"]) == 0
    readme = (board / "README.md").read_text()
    (line,) = [line for line in readme.splitlines() if line.startswith("- small, sbx: ")]
    assert "PandaReach-v0_d0.02_small_400steps_sbx_" in line and "(future 1, next_future 1)" in line
    assert "PandaReach-v0_d0.05_small_400steps_sbx_" in line and "(future 3, next_future 3)" in line
    maxima = [np.array([max(e["success_rate"] for e in doc["evaluations"]) for doc in base[:n]]) for n in (3, 1)]
    (row,) = [r for r in readme.splitlines() if r.startswith("| small, sbx | next_future |")]
    assert row.split(" | ")[2].startswith(f"{task_weighted_iqm(maxima):.2f} [")
    assert row.endswith("| 0.50 [0.50, 0.50] |")  # the same runs on both sides: every pair ties
    assert (board / "figures" / "performance_profiles_small_sbx.png").exists()


PLUGIN = '''
import numpy as np

from baselines.agent.strategies import FutureHerReplayBuffer, register_strategy


@register_strategy("final_test")
class FinalHerReplayBuffer(FutureHerReplayBuffer):
    """HER's "final" strategy: relabel with the episode's last achieved goal."""

    def _goal_positions(self, current: np.ndarray, ep_length: np.ndarray) -> np.ndarray:
        return ep_length - 1
'''


@pytest.mark.slow
def test_reproduce_trains_a_user_strategy_and_reuses_only_identical_runs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plugin = tmp_path / "final_plugin.py"
    plugin.write_text(PLUGIN)
    board = tmp_path / "board"
    (board / "specs").mkdir(parents=True)
    spec = {"envs": "PandaReach-v0", "strategies": "final_test", "preset": "small", "thresholds": 0.05,
            "seeds": [0, 1], "timesteps": 1100, "eval_freq": 550, "eval_episodes": 2,
            "plugins": [str(plugin)]}  # fmt: skip
    (board / "specs" / "reach_final.json").write_text(json.dumps(spec))
    argv = [
        "--dir",
        str(board),
        "reproduce",
        "reach_final",
        "--runs-root",
        str(tmp_path / "runs"),
        "--jobs",
        "2",
        "--device",
        "cpu",
        "--allow-dirty",
    ]  # fmt: skip  (the suite may run in a dirty checkout)
    assert leaderboard.main(argv) == 0
    assert "2 runs to train, 2 at a time" in capsys.readouterr().out
    (row,) = _rows(board)
    assert (row["strategy"], row["seeds"], row["timesteps"], row["spec"]) == (
        "final_test",
        "0 1",
        "1100",
        "reach_final",
    )
    run = RunDir(tmp_path / "runs" / "reach_final" / "seed1")
    assert run.read_config_json()["strategy_class"] == "final_plugin.FinalHerReplayBuffer"

    assert leaderboard.main(argv) == 0  # finished runs are reused, not retrained
    assert "to train" not in capsys.readouterr().out
    assert evaluate.main([str(run.path), "--thresholds", "0.05", "--episodes", "2"]) == 0  # loads the plugin
    assert "held-out episodes (seed 2000001)" in capsys.readouterr().out

    # The entry made stale (as if trained on other dynamics): reproducing its spec on today's dynamics starts a
    # new entry beside it instead of skipping the seeds the stale one holds.
    (entry,) = read_entries(board / "evidence")[0]
    stale = [{**doc, "provenance": {**doc["provenance"], "dynamics_fingerprint": "0" * 16}} for doc in entry.seeds]
    shutil.rmtree(board / "evidence" / entry.name)
    write_entry(board / "evidence", stale, entry.spec, entry.success_level, allow_dirty=True)
    rerun = [*argv[: argv.index("--runs-root") + 1], str(tmp_path / "runs_today"), *argv[argv.index("--jobs") :]]
    assert leaderboard.main(rerun) == 0
    assert "2 runs to train" in capsys.readouterr().out
    rows = _rows(board)
    assert sorted(row["dynamics_fingerprint"] == "0" * 16 for row in rows) == [False, True]
    assert all(row["seeds"] == "0 1" for row in rows)
    assert leaderboard.main(["--dir", str(board), "verify"]) == 1  # until the stale entry is marked
    stale_name = next(row["entry"] for row in rows if row["dynamics_fingerprint"] == "0" * 16)
    assert leaderboard.main(["--dir", str(board), "retire", stale_name, "--why", "test"]) == 0
    assert leaderboard.main(["--dir", str(board), "verify"]) == 0

    (board / "specs" / "reach_final.json").write_text(json.dumps({**spec, "eval_episodes": 3}))
    assert leaderboard.main(argv) == 2  # a run of another protocol is never reused
    assert "eval_episodes=2, not 3" in capsys.readouterr().err


def _reach_specs(tmp_path: Path, **specs: dict) -> Path:
    """A leaderboard directory under ``tmp_path`` with short PandaReach-v0 specs, each name's fields over
    common ones."""
    board = tmp_path / "board"
    (board / "specs").mkdir(parents=True)
    base = {"envs": "PandaReach-v0", "strategies": "future", "preset": "small", "thresholds": 0.05,
            "timesteps": 1100}  # fmt: skip
    for name, fields in specs.items():
        (board / "specs" / f"{name}.json").write_text(json.dumps({**base, **fields}))
    return board


def test_verify_fails_when_a_spec_changes_after_its_runs_were_added(
    trained: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    board = _reach_specs(tmp_path, reach={"seeds": [0, 1], "timesteps": 400, "eval_freq": 200, "eval_episodes": 3})
    assert _add(board, str(_copy(trained, "seed0", tmp_path).path), "--spec", "reach") == 0
    assert leaderboard.main(["--dir", str(board), "verify"]) == 0
    spec = board / "specs" / "reach.json"
    spec.write_text(spec.read_text().replace('"eval_episodes": 3', '"eval_episodes": 5'))
    assert leaderboard.main(["--dir", str(board), "verify"]) == 1
    assert "seed 0: config.eval_episodes 3 (spec: 5), spec reach changed?" in capsys.readouterr().err
    spec.write_text(spec.read_text().replace('"eval_episodes": 5', '"eval_episodes": 3').replace("[0, 1]", "[1]"))
    assert leaderboard.main(["--dir", str(board), "verify"]) == 1
    assert "seed 0: config.seed: 0 is not a seed of spec reach, spec reach changed?" in capsys.readouterr().err


@pytest.mark.slow
def test_reproduce_check_retrains_seeds_and_finds_them_identical_on_this_machine(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    board = _reach_specs(tmp_path, a={"seeds": [0], "eval_freq": 550, "eval_episodes": 2})
    common = ["--runs-root", str(tmp_path / "runs"), "--jobs", "1", "--device", "cpu"]
    assert leaderboard.main(["--dir", str(board), "reproduce", "a", *common, "--allow-dirty"]) == 0
    capsys.readouterr()
    check = ["--dir", str(board), "reproduce", "a", "--check", "--seeds", "0", *common]
    assert leaderboard.main(check) == 0
    out = capsys.readouterr().out
    assert "| 0 | 1100 | 1100 |" in out and "| identical |" in out and "every seed reproduces" in out
    assert RunDir(tmp_path / "runs" / "check" / "a" / "seed0").read_metrics()["complete"]
    assert leaderboard.main([*check, "--until", "550"]) == 0  # a prefix of the run
    assert "| 0 | 550 | 550 |" in capsys.readouterr().out
    assert leaderboard.main([*check, "--until", "500"]) == 2
    assert "must be a multiple of spec a's evaluation period 550" in capsys.readouterr().err
    assert leaderboard.main([*check[:-6], "--seeds", "3", *common]) == 2
    assert "has no seed 3 (it has [0])" in capsys.readouterr().err
    assert len(_rows(board)) == 1  # a check adds nothing

    # Evidence of an older ppb train kept no policies: the check says how its identical rerun gives them back.
    (seed_file,) = (board / "evidence").glob("*/seed0.json")
    doc = json.loads(seed_file.read_text())
    for evaluation in doc["evaluations"]:
        del evaluation["policy_sha256"], evaluation["chain"]
    seed_file.write_text(json.dumps(doc))
    assert leaderboard.main(check) == 0
    hint = re.search(r"`python -m baselines\.leaderboard add (\S+) --spec a --reruns`", capsys.readouterr().out)
    upgrade = ["--dir", str(board), "add", hint.group(1), "--spec", "a", "--reruns", "--allow-dirty"]
    assert leaderboard.main(upgrade) == 0  # --allow-dirty: the suite may run in a dirty checkout
    assert "policy_sha256" in json.loads(seed_file.read_text())["evaluations"][-1]
    assert leaderboard.main(check) == 0 and "--reruns`" not in capsys.readouterr().out


def test_agreement_tells_identical_close_and_parted_runs_apart() -> None:
    from baselines.experiments.agreement import TOLERANCE, agreement

    def evaluations(successes: list[float]) -> list[dict]:
        return [
            {
                "timesteps": 1000 * i,
                "success_rate": s,
                "final_success_rate": s,
                "mean_return": -1.0,
                "outcomes": [[i, 0, s > 0.5, s > 0.5, -1.0]],
            }  # fmt: skip
            for i, s in enumerate(successes)
        ]

    committed = evaluations([0.0, 0.2, 0.9, 0.9, 1.0, 1.0, 1.0])
    same = agreement(0, committed, evaluations([0.0, 0.2, 0.9, 0.9, 1.0, 1.0, 1.0]), 1000, 0.9)
    assert same.bit_identical and same.identical_until == 6000 and not same.outside()
    close = agreement(0, committed, evaluations([0.0, 0.2, 0.6, 0.9, 0.9, 1.0, 1.0]), 1000, 0.9)
    assert not close.bit_identical and close.identical_until == 1000
    assert close.steps_to_level == (2000, 3000) and close.level_gap() == 1 and not close.outside()
    parted = agreement(0, committed, evaluations([0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6]), 1000, 0.9)
    assert parted.steps_to_level == (2000, None) and parted.level_gap() == 5  # never: one past the horizon
    assert [problem.split()[0] for problem in parted.outside()] == list(TOLERANCE)
    prefix = agreement(0, committed, evaluations([0.0, 0.2, 0.9]), 1000, 0.9)
    assert prefix.horizon == 2000 and prefix.bit_identical  # compared over the steps both ran


@pytest.mark.slow
def test_reproduce_runs_seed_by_seed_across_specs_with_each_specs_settings(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    board = _reach_specs(
        tmp_path, a={"seeds": [0, 1], "matmul_dtype": "bfloat16"}, b={"seeds": [0], "backend": "sb3"}
    )
    started = []

    def run_local(todo: list, jobs: int, device: str, progress: executors.Progress) -> dict:
        started.extend(todo)
        progress.update(0, 1, 0)
        return {todo[-1].path: "exit code 1, log x"}

    monkeypatch.setattr(executors, "run_local", run_local)
    argv = ["--dir", str(board), "reproduce", "a", "b", "--runs-root", str(tmp_path / "runs"), "--jobs", "3"]
    assert leaderboard.main(argv) == 2
    captured = capsys.readouterr()
    assert "] reproduce: 0 done, 1 running, 0 failed, 2 pending" in captured.out  # its progress, named for it
    assert "training failed for " + str(tmp_path / "runs" / "a" / "seed1") in captured.err
    assert [(run.path.parent.name, run.spec.seed, run.state) for run in started] == [
        ("a", 0, "new"),
        ("b", 0, "new"),
        ("a", 1, "new"),
    ]
    assert started[0].spec.settings == {"backend": "sbx", "matmul_dtype": "bfloat16", "network_init": "torch"}
    assert started[1].spec.settings == {"backend": "sb3", "matmul_dtype": "float32", "network_init": "torch"}
    flags = started[1].train_args()
    assert flags[flags.index("--backend") + 1] == "sb3" and flags[flags.index("--seed") + 1] == "0"


@pytest.mark.slow
def test_reproduce_trains_only_the_seeds_asked_for_and_with_the_ray_executor_on_ray(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    # Completing an entry over several sittings: --seeds picks the seeds it lacks; the sweep's executor flags
    # send the trainings to a Ray cluster instead of this machine.
    board = _reach_specs(tmp_path, a={"seeds": [0, 1, 2]}, b={"seeds": [0, 1, 2, 3]})
    calls = []

    def fake_executor(name: str):
        def train(todo: list, *args: object) -> dict:
            calls.append((name, [(run.path.parent.name, run.spec.seed) for run in todo], args))
            return {todo[0].path: "exit code 1, log x"}  # stop before adding anything

        return train

    monkeypatch.setattr(executors, "run_local", fake_executor("local"))
    monkeypatch.setattr(executors, "run_ray", fake_executor("ray"))
    monkeypatch.setattr(executors, "import_ray", lambda: (None, None))
    argv = ["--dir", str(board), "reproduce", "a", "b", "--runs-root", str(tmp_path / "runs")]
    assert leaderboard.main([*argv, "--seeds", "1-2", "--jobs", "2"]) == 2
    (name, trained, (jobs, device, _)) = calls.pop()
    assert (name, trained, jobs, device) == ("local", [("a", 1), ("b", 1), ("a", 2), ("b", 2)], 2, "auto")
    assert "4 runs to train, 2 at a time" in capsys.readouterr().out

    assert leaderboard.main([*argv, "--seeds", "2", "--executor", "ray", "--address", "auto", "--gpus-per-trial",
                             "0.25"]) == 2  # fmt: skip
    (name, trained, (executor, runs_root, _)) = calls.pop()
    assert (name, trained, runs_root) == ("ray", [("a", 2), ("b", 2)], tmp_path / "runs")
    assert (executor.address, executor.gpus_per_trial) == ("auto", 0.25)
    assert "2 runs to train, Ray Tune trials" in capsys.readouterr().out

    assert leaderboard.main([*argv, "--seeds", "2-3"]) == 2  # a seed one spec lacks: nothing is trained
    assert "spec a has no seed 3 (its seeds: 0, 1, 2)" in capsys.readouterr().err
    assert leaderboard.main([*argv, "--seeds", "2-1"]) == 2
    assert "range '2-1' is empty" in capsys.readouterr().err
    assert leaderboard.main([*argv, "--address", "auto", "--num-cpus", "2", "--executor", "ray"]) == 2
    assert "--num-cpus sizes a local Ray instance" in capsys.readouterr().err
    assert not calls


def test_the_figures_legend_counts_one_seed_in_the_singular() -> None:
    from baselines.experiments.plotting import seeds_label

    assert [seeds_label(count) for count in (1, 2, 10)] == ["1 seed", "2 seeds", "10 seeds"]


def test_the_bootstrap_statistics_equal_rliables_to_the_bit() -> None:
    from rliable import metrics

    from baselines.experiments import statistics

    generator = np.random.default_rng(0)
    for runs_x, runs_y, tasks in ((3, 3, 1), (6, 3, 1), (5, 4, 3), (10, 10, 2)):
        x = np.round(generator.uniform(size=(runs_x, tasks)), 1)  # rounded: ties, as max success rates have
        y = np.round(generator.uniform(size=(runs_y, tasks)), 1)
        assert statistics._iqm(x)[0] == metrics.aggregate_iqm(x)
        assert statistics._improvement(x, y)[0] == metrics.probability_of_improvement(x, y)
        assert statistics._improvement(x, x)[0] == metrics.probability_of_improvement(x, x) == 0.5


def test_the_leaderboards_own_records_leave_a_checkout_clean(tmp_path: Path) -> None:
    """``reproduce`` rewrites leaderboard/README.md and results.csv once its runs finish; a run resumed after it
    in the same checkout trained on clean source, and its commit says so. Any other change is dirty."""

    def git(*args: str) -> str:
        return subprocess.run(["git", *args], cwd=tmp_path, check=True, capture_output=True, text=True).stdout

    for path in [*LEADERBOARD_RECORDS, "leaderboard/specs/a.json", "baselines/experiments/training.py"]:
        file = tmp_path / path / "x.json" if "." not in Path(path).name else tmp_path / path
        file.parent.mkdir(parents=True, exist_ok=True)
        file.write_text("before\n")
    git("init", "-q")
    git("add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "start")
    commit = git("rev-parse", "--short=12", "HEAD").strip()
    (tmp_path / "leaderboard" / "README.md").write_text("rendered again\n")
    (tmp_path / "leaderboard" / "results.csv").write_text("rendered again\n")
    (tmp_path / "leaderboard" / "evidence" / "x.json").write_text("another seed\n")
    assert git_commit(tmp_path) == commit
    (tmp_path / "leaderboard" / "specs" / "a.json").write_text("another spec\n")
    assert git_commit(tmp_path) == f"{commit}-dirty"
    git("checkout", "--", "leaderboard/specs")
    (tmp_path / "baselines" / "experiments" / "training.py").write_text("changed\n")
    assert git_commit(tmp_path) == f"{commit}-dirty"


@pytest.mark.slow
def test_parallel_adds_of_one_configuration_lose_no_seed(trained: Path, tmp_path: Path) -> None:
    # each add reads the evidence, writes its seed and renders the tables: under the board's lock a second
    # add renders from evidence that holds the first one's seed, so the last to render leaves all three
    board = tmp_path / "board"
    runs = [_copy(trained, f"seed{seed}", tmp_path) for seed in range(3)]
    adds = [
        subprocess.Popen(
            [sys.executable, "-m", "baselines.leaderboard", "--dir", str(board), "add", str(run.path)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for run in runs
    ]
    for add in adds:
        out, err = add.communicate(timeout=600)
        assert add.returncode == 0, err
    assert [row["seeds"] for row in _rows(board)] == ["0 1 2"]
    assert leaderboard.main(["--dir", str(board), "verify"]) == 0


def test_the_readmes_results_table_is_the_leaderboards_summary() -> None:
    root = Path(__file__).resolve().parents[1]
    text = (root / "README.md").read_text()
    match = re.search(r"<!-- BEGIN results-table -->\n(.*?)\n<!-- END results-table -->", text, re.S)
    assert match, "the README lacks the results table markers"
    stale = "README results table is stale: paste `python -m baselines.leaderboard summary` into it"
    assert match.group(1).strip() == summary_table(root / "leaderboard").strip(), stale


def _relink_record(record: dict) -> None:
    """Recompute the chain of a metrics or evidence ``record`` after its configuration or evaluations were
    edited, as a forger would."""
    from baselines.experiments.kept_policy import chain_start, link

    previous = chain_start(record["config"])
    for evaluation in record["evaluations"]:
        evaluation["chain"] = previous = link(previous, evaluation["policy_sha256"], evaluation)


def _relink(run: RunDir) -> None:
    _edit_metrics(run, _relink_record)


@pytest.mark.slow
def test_add_evaluates_every_kept_policy_again_and_refuses_a_bent_record(
    trained: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    board = tmp_path / "board"
    raised = _copy(trained, "seed0", tmp_path / "raised")  # every evaluation but the last claims all successes

    def succeed(metrics: dict) -> None:
        for evaluation in metrics["evaluations"][:-1]:
            evaluation["outcomes"] = [[*o[:2], True, True, o[4]] for o in evaluation["outcomes"]]
            evaluation["success_rate"] = evaluation["final_success_rate"] = 1.0

    _edit_metrics(raised, succeed)
    assert _add(board, str(raised.path)) == 2
    assert f"{raised.path}/metrics.json" not in (err := capsys.readouterr().err) and "evaluations[0].chain" in err
    _relink(raised)  # a consistent forgery: only evaluating the kept policies again shows it
    assert _add(board, str(raised.path)) == 2
    assert f"{raised.path}: evaluations[0].outcomes: the kept policy gives" in capsys.readouterr().err

    swapped = _copy(trained, "seed1", tmp_path / "swapped")  # another run's policy in place of one
    shutil.copyfile(RunDir(trained / "seed2").policy_file(400), swapped.policy_file(400))
    assert _add(board, str(swapped.path)) == 2
    assert "evaluations[2].policy_sha256: step000000400.npz is another policy" in capsys.readouterr().err

    missing = _copy(trained, "seed2", tmp_path / "missing")
    missing.policy_file(200).unlink()
    assert _add(board, str(missing.path)) == 2
    assert "evaluations[1]: its kept policy step000000200.npz is missing" in capsys.readouterr().err

    assert not (board / "evidence").exists()
    assert _add(board, str(_copy(trained, "seed2", tmp_path / "genuine").path)) == 0


class _Payload:
    """Unpickling this runs ``os.system``: what a crafted model file can carry."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        import os

        return os.system, (f"touch {self.marker}",)


@pytest.mark.slow
def test_a_crafted_model_file_runs_no_code_under_add_verify_or_eval(
    trained: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import base64
    import zipfile

    import cloudpickle

    marker = tmp_path / "code_ran"
    run = _copy(trained, "seed0", tmp_path / "crafted")
    with zipfile.ZipFile(run.final_model) as archive:
        files = {name: archive.read(name) for name in archive.namelist()}
    data = json.loads(files["data"])
    data["observation_space"][":serialized:"] = base64.b64encode(cloudpickle.dumps(_Payload(marker))).decode()
    files["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(run.final_model, "w") as archive:
        for name, content in files.items():
            archive.writestr(name, content)
    board = tmp_path / "board"
    assert _add(board, str(run.path)) == 0  # judged from its kept policies, plain arrays
    assert leaderboard.main(["--dir", str(board), "verify"]) == 0
    capsys.readouterr()
    assert evaluate.main([str(run.path), "--thresholds", "0.05", "--episodes", "2"]) == 0
    assert not marker.exists()
