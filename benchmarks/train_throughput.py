"""Training throughput of each preset, and the sampling cost of ``next_future`` against ``future``.

1. Training: for each preset and each backend (``--backends``: ``sb3``, PyTorch, and ``sbx``, Jax), collect
   ``learning_starts`` random steps and ``--warmup`` training steps (untimed: sbx compiles its update there),
   then time ``--steps`` env steps with training (one gradient step per env step) and report env steps per
   second, side by side with the ``sbx / sb3`` ratio. Each backend trains once per ``--matmul-dtypes`` entry
   (``float32``, and ``bfloat16``: :mod:`baselines.agent.mixed_precision`, rows ``sb3+bfloat16`` and
   ``sbx+bfloat16``), with each backend's bfloat16 / float32 ratio. ``--threads`` limits torch and XLA alike
   (``baselines.agent.learner.limit_jax_threads``); ``--malloc`` sets the heap as ``ppb train --malloc`` does
   (:mod:`baselines.agent.allocator`; a list compares settings side by side). Beside each rate: the FLOPs of one
   gradient step (:func:`gradient_step_flops`) and the share of the compute limit reached, the limit being the
   measured float32 matrix-product peak of the same threads divided by those FLOPs.
2. Sampling: fill a HER buffer of each strategy of ``--strategies`` with the same random-policy transitions
   of ``--env`` (through the buffers' ``add``), and time ``buffer.sample(batch)`` and goal selection alone
   (``_sample_goals``) in interleaved blocks; report medians and the ratios to the first strategy (``future``).
   Goals: ``next_future`` within 1.05x, EBP within 1.2x, CHER within 3x.

Example::

    python benchmarks/train_throughput.py --env PandaPush-v0 --steps 200 --presets small,paper
    python benchmarks/train_throughput.py --env PandaPush-v0 --steps 500 --presets small --backends sb3,sbx \
        --skip-sampling
"""

from __future__ import annotations

import argparse
import functools
import json
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import jax
import numpy as np
import torch as th
from stable_baselines3.common.vec_env import VecEnv

from baselines.agent.allocator import MALLOC_CHOICES, apply_malloc
from baselines.agent.envs import make_goal_vec_env, task_spec
from baselines.agent.learner import build_agent, limit_jax_threads
from baselines.agent.mixed_precision import use_matmul_dtype
from baselines.agent.network_init import use_network_init
from baselines.agent.presets import get_preset
from baselines.agent.run_settings import DEFAULT_NETWORK_INIT
from baselines.agent.strategies import get_strategy
from baselines.experiments.rundir import RunConfig

sys.path.insert(0, str(Path(__file__).resolve().parent))
from pages import add_page_arguments, load_record, new_record, page_head, publish  # noqa: E402
from pages import markdown_table as table_of  # noqa: E402


def run_config(
    env_id: str, preset_name: str, backend: str, matmul_dtype: str, strategy: str = "next_future", seed: int = 0
) -> RunConfig:
    """The run configuration of a one-env training of ``env_id`` at the task's default thresholds, as a run's
    ``config.json`` would record it (the budget and evaluation schedule do not enter the model)."""
    spec = task_spec(env_id)
    return RunConfig.from_json(
        {
            "env_id": env_id,
            "strategy": strategy,
            "preset": preset_name,
            "distance_threshold": spec.distance_threshold,
            "rotation_threshold": spec.rotation_threshold,
            "seed": seed,
            "timesteps": 1,
            "eval_freq": 1,
            "eval_episodes": 1,
            "n_envs": 1,
            "plugins": [],
            "backend": backend,
            "matmul_dtype": matmul_dtype,
            "network_init": DEFAULT_NETWORK_INIT,
        }
    )


def training_throughput(
    env_id: str,
    preset_name: str,
    steps: int,
    device: str,
    backend: str = "sb3",
    warmup: int = 0,
    matmul_dtype: str = "float32",
) -> dict[str, float]:
    """Env steps per second of ``backend`` (with ``matmul_dtype`` matrix products) while training (after
    ``learning_starts``) and while only collecting. The agent is built as ``ppb train`` builds it
    (:func:`baselines.agent.learner.build_agent`, then the default network initialisation and the matmul dtype)."""
    config = run_config(env_id, preset_name, backend, matmul_dtype)
    preset = get_preset(preset_name)
    env = make_goal_vec_env(env_id, 1, config.distance_threshold, config.rotation_threshold)
    model = build_agent(env, config.strategy, config.preset, config.seed, backend, device)
    use_network_init(model, DEFAULT_NETWORK_INIT, backend, config.seed)
    use_matmul_dtype(model, matmul_dtype, backend)
    start = time.perf_counter()
    model.learn(preset.learning_starts)
    collect_rate = preset.learning_starts / (time.perf_counter() - start)
    if warmup:  # the first gradient steps (jax's jit compilation), untimed
        model.learn(warmup, reset_num_timesteps=False)
    start = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    train_rate = steps / (time.perf_counter() - start)
    env.close()
    return {"collect_steps_per_s": collect_rate, "train_steps_per_s": train_rate}


def gradient_step_flops(preset_name: str, input_dim: int, action_dim: int) -> float:
    """Floating-point operations of one TQC gradient step of ``preset_name`` (matrix products only), for
    policy inputs of ``input_dim`` (observation, achieved and desired goal) and ``action_dim`` actions.

    Per sample, in network forward passes (a backward pass costs two): the critic update runs the actor on
    the next observations (1 actor), the target critics (``n_critics``) and the critics forward and backward
    (``3 n_critics``); the actor update runs the actor forward and backward (3 actors) and the critics
    forward and backward through the actions (``3 n_critics``). So ``4`` actor and ``7 n_critics`` critic
    forward passes, 2 FLOPs per multiply-add."""
    preset = get_preset(preset_name)

    def multiply_adds(sizes: list[int]) -> int:
        return sum(a * b for a, b in zip(sizes[:-1], sizes[1:], strict=True))

    hidden = list(preset.net_arch)
    actor = multiply_adds([input_dim, *hidden, 2 * action_dim])  # mean and log std
    critic = multiply_adds([input_dim + action_dim, *hidden, preset.n_quantiles])
    return 2.0 * preset.batch_size * (4 * actor + 7 * preset.n_critics * critic)


def matmul_peak_gflops(threads: int, device: str = "cpu", repeats: int = 30) -> float:
    """Measured float32 GFLOP/s of torch on a 2048 x 512 x 512 matrix product (the size of the `paper` preset's
    layers at its batch) with ``threads`` CPU threads, on ``device`` (a GPU runs ten times the repeats)."""
    th.set_num_threads(threads)
    target = th.device(device)
    synchronize = th.cuda.synchronize if target.type == "cuda" else (lambda: None)
    repeats *= 10 if target.type == "cuda" else 1
    a, b = th.randn(2048, 512, device=target), th.randn(512, 512, device=target)
    a @ b
    synchronize()
    start = time.perf_counter()
    for _ in range(repeats):
        a @ b
    synchronize()
    return repeats * 2 * 2048 * 512 * 512 / (time.perf_counter() - start) / 1e9


def _interleaved_medians(calls: dict[tuple[str, str], Callable[[], object]], blocks: int, block: int) -> dict:
    """Median over ``blocks`` rounds of the mean time of ``block`` calls of each callable; the callables take
    turns within a round (in alternating order), so load changes hit them alike."""
    times: dict[tuple[str, str], list[float]] = {key: [] for key in calls}
    for round_index in range(blocks):
        for key in list(calls) if round_index % 2 == 0 else reversed(list(calls)):
            start = time.perf_counter()
            for _ in range(block):
                calls[key]()
            times[key].append((time.perf_counter() - start) / block)
    return {key: statistics.median(values) for key, values in times.items()}


Transition = tuple[dict[str, np.ndarray], dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray, list[dict]]


def random_transitions(env: VecEnv, steps: int, seed: int = 0) -> list[Transition]:
    """``steps`` transitions of a random policy on the one-env ``env``, as an off-policy algorithm hands them
    to its buffer's ``add``: at an episode's end the next observation is the terminal one that the vectorised
    env reports in ``infos``, not the next episode's first."""
    env.seed(seed)
    env.action_space.seed(seed)
    observation = env.reset()
    transitions = []
    for _ in range(steps):
        action = np.array([env.action_space.sample()])
        new_observation, reward, done, infos = env.step(action)
        next_observation = {key: value.copy() for key, value in new_observation.items()}
        for index in np.flatnonzero(done):
            for key, value in infos[index]["terminal_observation"].items():
                next_observation[key][index] = value
        transitions.append((observation, next_observation, action, reward, done, infos))
        observation = new_observation
    return transitions


def sampling_cost(
    env_id: str, fill_steps: int, batch_sizes: list[int], blocks: int, block: int, names: list[str]
) -> list[dict]:
    """Median seconds per ``sample(batch)`` and per goal selection (``_sample_goals``, plug-in point (b)) for
    each strategy of ``names`` (the first is the reference of the ratios), every buffer filled through its
    public ``add`` with the same random-policy transitions, measured in alternating blocks."""
    spec = task_spec(env_id)
    env = make_goal_vec_env(env_id, 1, spec.distance_threshold, spec.rotation_threshold)
    transitions = random_transitions(env, fill_steps)
    buffers = {}
    for name in names:
        strategy = get_strategy(name)
        buffer = strategy.buffer_class(
            fill_steps,
            env.observation_space,
            env.action_space,
            env=env,
            device="cpu",
            **strategy.replay_buffer_kwargs(4),
        )
        for transition in transitions:
            buffer.add(*transition)
        buffers[name] = buffer
    reference = names[0]
    results = []
    for batch in batch_sizes:
        indices = np.random.randint(0, fill_steps, size=int(buffers[reference].her_ratio * batch))
        env_indices = np.zeros_like(indices)
        calls = {}
        for name, buffer in buffers.items():
            calls[(name, "sample")] = functools.partial(buffer.sample, batch)
            calls[(name, "goals")] = functools.partial(buffer._sample_goals, indices, env_indices)
        medians = _interleaved_medians(calls, blocks, block)
        row: dict[str, float] = {"batch_size": batch}
        for name in names:
            row[f"{name}_sample_us"] = 1e6 * medians[(name, "sample")]
            row[f"{name}_goals_us"] = 1e6 * medians[(name, "goals")]
            row[f"{name}_sample_ratio"] = medians[(name, "sample")] / medians[(reference, "sample")]
            row[f"{name}_goals_ratio"] = medians[(name, "goals")] / medians[(reference, "goals")]
        results.append(row)
    env.close()
    return results


#: The paper's full table in env steps: 8 tasks x 2 strategies x 10 seeds x 1M steps.
PAPER_TABLE_STEPS = 8 * 2 * 10 * 1_000_000


def _is_rate(name: str) -> bool:
    return not name.endswith(("_over_sb3", "_over_float32"))


def training_table(reports: dict[str, dict]) -> str:
    """One row per preset and setting (threads, heap): each backend's env steps/s while training, with the
    share of the float32 compute limit, the sbx / sb3 ratio and the limit itself."""
    names: list[str] = []
    for report in reports.values():
        for rates in report.get("training", {}).values():
            names += [name for name in rates if _is_rate(name) and name not in names]
    header = ["preset", "GFLOP / step", "threads", "heap", *names, "sbx / sb3", "compute limit (steps/s)"]
    rows = []
    presets = list(dict.fromkeys(preset for report in reports.values() for preset in report.get("training", {})))
    for preset in presets:
        for report in reports.values():
            rates = report.get("training", {}).get(preset)
            if not rates:
                continue
            first = next(rate for name, rate in rates.items() if _is_rate(name))
            cells = []
            for name in names:
                rate = rates.get(name)
                cells.append(
                    "-"
                    if rate is None
                    else f"{rate['train_steps_per_s']:.1f} "
                    f"({rate['train_steps_per_s'] / rate['limit_steps_per_s']:.0%})"
                )
            ratio = f"{rates['sbx_over_sb3']:.2f}" if "sbx_over_sb3" in rates else "-"
            rows.append(
                [
                    f"`{preset}`",
                    f"{first['gflop_per_step']:.2f}",
                    report["threads"],
                    report.get("malloc", "-"),
                    *cells,
                ]
                + [ratio, f"{first['limit_steps_per_s']:.1f}"]
            )
    return table_of(header, rows)


def paper_table_cost(reports: dict[str, dict]) -> str:
    """Core-hours of the paper's full table at each one-thread ``paper`` rate, one run per core ("" without
    such rates)."""
    for report in reports.values():
        rates = report.get("training", {}).get("paper")
        if report.get("threads") == 1 and rates:
            costs = [
                f"{name} {PAPER_TABLE_STEPS / rate['train_steps_per_s'] / 3600:,.0f}"
                for name, rate in rates.items()
                if _is_rate(name)
            ]
            return (
                f"At these one-thread `paper` rates the paper's full table ({PAPER_TABLE_STEPS / 1e6:.0f}M env "
                f"steps: 8 tasks x 2 strategies x 10 seeds x 1M steps), one run per core, takes "
                f"{', '.join(costs)} core-hours."
            )
    return ""


def sampling_table(rows: list[dict]) -> str:
    """One row per batch size and strategy: ``sample()`` and goal selection in us, and their ratios to the
    first strategy."""
    names = [key.removesuffix("_sample_us") for key in rows[0] if key.endswith("_sample_us")]
    return table_of(
        ["batch", "strategy", "sample() (us)", "ratio", "goal selection (us)", "ratio"],
        [
            [
                row["batch_size"],
                name,
                f"{row[f'{name}_sample_us']:.1f}",
                f"{row[f'{name}_sample_ratio']:.2f}x",
                f"{row[f'{name}_goals_us']:.1f}",
                f"{row[f'{name}_goals_ratio']:.2f}x",
            ]
            for row in rows
            for name in names
        ],
        "rlrrrr",
    )


PAGE_TITLE = "Training speed"

PAGE_PROSE = """
`benchmarks/train_throughput.py` builds each preset's agent as `ppb train` does (next_future, one env), on
each backend (`sb3`, PyTorch; `sbx`, JAX) and matrix-product precision (`+bfloat16`: bfloat16 operands,
float32 accumulation, `baselines/agent/mixed_precision.py`), collects the preset's `learning_starts` random steps
and a few untimed training steps (sbx compiles its update there), then times env steps with one gradient
step each. A list of thread counts or heap settings (`--threads 1,2`, `--malloc reuse,default`) runs each
setting in a process of its own, since XLA fixes its threads when it starts. The heap setting is `ppb train
--malloc` (`baselines/agent/allocator.py`): `reuse` keeps freed memory mapped, so that XLA's per-step temporaries
do not fault in afresh at every gradient step.

Beside each rate, in brackets, its share of the *compute limit*: the float32 matrix-product peak measured in
the same run (torch, the same threads, a product of the `paper` preset's layer size) divided by the FLOPs of
one gradient step (`gradient_step_flops`: per sample 4 actor and `7 n_critics` critic forward passes, a
backward pass counting two, matrix products only). A preset near its limit is bound by its products
(`paper`); one far below it by everything else: Python, the env, the replay buffer (`small`, `push_cpu`),
which is where sbx's compiled update gains most. `ppb sweep --dry-run` estimates a grid's wall time from
the rate its trained runs recorded, or before any has trained from rough one-thread rates
(`ROUGH_THROUGHPUT` in `baselines/commands/sweep.py`). The sampling table, where measured, times each
strategy's `sample()` and goal selection on
buffers holding the same transitions, against the first strategy (`future`).
"""


def render_page(record: dict[str, Any], page: Path) -> str:
    """The whole training-speed page of ``record``: head, machine line, the training table, the paper
    table's cost and, where measured, the sampling table."""
    reports = record["results"]["reports"]
    text = page_head(record, PAGE_TITLE, PAGE_PROSE, page)
    if any(report.get("training") for report in reports.values()):
        env_ids = sorted({report["env"] for report in reports.values()})
        text += f"\n## Env steps per second while training ({', '.join(env_ids)})\n\n"
        text += training_table(reports) + "\n"
        if cost := paper_table_cost(reports):
            text += f"\n{cost}\n"
    for label, report in reports.items():
        if report.get("sampling"):
            text += (
                f"\n## Sampling cost ({report['env']}, setting {label})\n\n{sampling_table(report['sampling'])}\n"
            )
    return text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default="PandaPush-v0", help="task id (default PandaPush-v0)")
    parser.add_argument("--presets", default="small,paper", help="comma-separated presets (default small,paper)")
    parser.add_argument("--steps", type=int, default=200, help="timed training env steps per preset (default 200)")
    parser.add_argument(
        "--warmup", type=int, default=20, help="untimed training steps before the timed ones (default 20)"
    )
    parser.add_argument(
        "--backends", default="sb3,sbx", help="comma-separated training backends (default sb3,sbx)"
    )
    parser.add_argument(
        "--matmul-dtypes",
        default="float32,bfloat16",
        help="comma-separated matrix-product precisions, for every backend (default float32,bfloat16)",
    )
    parser.add_argument("--fill-steps", type=int, default=20_000, help="transitions in the sampled buffer")
    parser.add_argument("--batch-sizes", default="256,2048", help="comma-separated sample batch sizes")
    parser.add_argument(
        "--strategies",
        default="future,next_future,ebp_future,ebp_next_future,cher_future,cher_next_future",
        help="comma-separated strategies whose sample() is timed; the first is the reference of the ratios",
    )
    parser.add_argument("--blocks", type=int, default=60, help="interleaved timing blocks per strategy")
    parser.add_argument("--block", type=int, default=20, help="sample calls per block")
    parser.add_argument("--device", default="cpu", help="torch device for training (default cpu)")
    parser.add_argument(
        "--threads",
        default="1",
        help="torch and XLA CPU threads, or a comma-separated list (e.g. 1,2: each count in its own process, "
        "since XLA's threads are fixed when it starts, then a side-by-side table); default 1",
    )
    parser.add_argument(
        "--malloc",
        default="reuse",
        help="heap setting of ppb train --malloc (reuse, default), or a comma-separated list (each in its own "
        "process, then a side-by-side table); default reuse, what ppb train uses",
    )
    parser.add_argument("--skip-training", action="store_true", help="measure sampling only")
    parser.add_argument("--skip-sampling", action="store_true", help="measure training only")
    parser.add_argument("--json", help="also write the results to this JSON file")
    add_page_arguments(parser, "docs/training_speed.md")
    args = parser.parse_args()
    if args.from_record:
        if args.page is None:
            parser.error("--from-record needs --page")
        publish(args.page, load_record(args.page), render_page)
        return
    counts = [int(count) for count in args.threads.split(",")]
    mallocs = args.malloc.split(",")
    if unknown := sorted(set(mallocs) - set(MALLOC_CHOICES)):
        parser.error(f"--malloc: unknown {', '.join(unknown)} (choices: {', '.join(MALLOC_CHOICES)})")
    if len(counts) > 1 or len(mallocs) > 1:
        reports = _compare_processes([(count, malloc) for count in counts for malloc in mallocs], args.json)
        _publish(args.page, reports)
        return
    args.threads = counts[0]
    apply_malloc(mallocs[0])  # before the models' buffers are allocated
    th.set_num_threads(args.threads)
    limit_jax_threads(args.threads)  # before jax's backend starts
    backends = args.backends.split(",")
    dtypes = args.matmul_dtypes.split(",")

    report: dict[str, object] = {"env": args.env, "threads": args.threads, "device": args.device}
    if not args.skip_training:
        report["training"] = {}
        spec = task_spec(args.env)
        peak = matmul_peak_gflops(args.threads, args.device)
        report["float32_matmul_peak_gflops"] = peak
        # sbx computes on jax's default device, the GPU where jax has CUDA, whatever --device says.
        report["jax_devices"] = [str(device) for device in jax.devices()]
        print(
            f"float32 matmul peak on {args.device}, {args.threads} CPU thread(s): {peak:.1f} GFLOP/s; "
            f"jax (sbx) computes on {report['jax_devices']}",
            flush=True,
        )
        for preset in args.presets.split(","):
            report["training"][preset] = {}
            flops = gradient_step_flops(preset, spec.obs_dim + 2 * spec.goal_dim, spec.action_dim)
            for backend in backends:
                for dtype in dtypes:
                    name = backend if dtype == "float32" else f"{backend}+{dtype}"
                    rates = training_throughput(
                        args.env, preset, args.steps, args.device, backend, args.warmup, dtype
                    )
                    rates["gflop_per_step"] = flops / 1e9
                    rates["limit_steps_per_s"] = peak * 1e9 / flops
                    report["training"][preset][name] = rates
                    print(
                        f"preset {preset:>8} {name}: {rates['train_steps_per_s']:8.1f} env steps/s training "
                        f"({flops / 1e9:.2f} GFLOP per gradient step: "
                        f"{rates['train_steps_per_s'] * flops / 1e9:.1f} GFLOP/s, "
                        f"{100 * rates['train_steps_per_s'] / rates['limit_steps_per_s']:.0f}% of the float32 "
                        f"matmul peak's {rates['limit_steps_per_s']:.1f} steps/s), "
                        f"{rates['collect_steps_per_s']:8.1f} env steps/s collecting ({args.env}, {args.device}, "
                        f"{args.threads} thread(s))",
                        flush=True,
                    )
            rates = report["training"][preset]
            bfloat16_ratios = []
            for backend in backends:
                if f"{backend}+bfloat16" in rates and backend in rates:
                    ratio = rates[f"{backend}+bfloat16"]["train_steps_per_s"] / rates[backend]["train_steps_per_s"]
                    rates[f"{backend}_bfloat16_over_float32"] = ratio
                    bfloat16_ratios.append(f"{backend} {ratio:.2f}")
            if bfloat16_ratios:
                print(f"preset {preset:>8}: bfloat16 / float32 matmuls: {', '.join(bfloat16_ratios)}", flush=True)
            if "sb3" in rates and "sbx" in rates:
                ratio = rates["sbx"]["train_steps_per_s"] / rates["sb3"]["train_steps_per_s"]
                rates["sbx_over_sb3"] = ratio
                print(
                    f"preset {preset:>6}: training sb3 {rates['sb3']['train_steps_per_s']:.1f} vs sbx "
                    f"{rates['sbx']['train_steps_per_s']:.1f} env steps/s: sbx / sb3 = {ratio:.2f}",
                    flush=True,
                )
    report["malloc"] = mallocs[0]
    if args.skip_sampling:
        if args.json:
            with open(args.json, "w", encoding="utf-8") as file:
                json.dump(report, file, indent=2)
        _publish(args.page, {f"{args.threads} {mallocs[0]}": report})
        return
    batch_sizes = [int(size) for size in args.batch_sizes.split(",")]
    names = args.strategies.split(",")
    report["sampling"] = sampling_cost(args.env, args.fill_steps, batch_sizes, args.blocks, args.block, names)
    for row in report["sampling"]:
        for name in names:
            print(
                f"batch {row['batch_size']:>5} {name:>16}: sample() {row[f'{name}_sample_us']:9.1f} us "
                f"({row[f'{name}_sample_ratio']:.2f}x {names[0]}), goal selection "
                f"{row[f'{name}_goals_us']:7.1f} us ({row[f'{name}_goals_ratio']:.2f}x)"
            )
    if args.json:
        with open(args.json, "w", encoding="utf-8") as file:
            json.dump(report, file, indent=2)
    _publish(args.page, {f"{args.threads} {mallocs[0]}": report})


def _publish(page: Path | None, reports: dict[str, dict]) -> None:
    """Write ``page`` (where given) from ``reports``, one per ``"THREADS MALLOC"`` setting."""
    if page is not None:
        record = new_record("benchmarks/train_throughput.py", sys.argv[1:], {}, {"reports": reports})
        publish(page, record, render_page)


def _compare_processes(settings: list[tuple[int, str]], json_path: str | None) -> dict[str, dict]:
    """Run this benchmark once per (thread count, heap setting) in a process of its own (training only; XLA's
    threads are fixed when it starts), then print the rates side by side."""
    reports = {}
    for count, malloc in settings:
        with tempfile.TemporaryDirectory() as directory:
            path = Path(directory) / "report.json"
            argv = [a for a in _without_option(sys.argv[1:], "--threads") if a != "--skip-training"]
            argv = _without_option(_without_option(_without_option(argv, "--json"), "--malloc"), "--page")
            command = [sys.executable, __file__, *argv, "--threads", str(count), "--malloc", malloc]
            subprocess.run([*command, "--skip-sampling", "--json", str(path)], check=True)
            reports[count, malloc] = json.loads(path.read_text())
    print("\nenv steps/s while training, side by side (ratios to the first setting):")
    first = reports[settings[0]]["training"]
    for preset, backends in first.items():
        for backend in (name for name in backends if not name.endswith(("_over_sb3", "_over_float32"))):
            rates = [reports[setting]["training"][preset][backend]["train_steps_per_s"] for setting in settings]
            cells = ", ".join(
                f"{count} thread(s) malloc {malloc} {rate:.1f} ({rate / rates[0]:.2f}x)"
                for (count, malloc), rate in zip(settings, rates, strict=True)
            )
            print(f"  {preset:>8} {backend}: {cells}")
    by_label = {f"{count} {malloc}": report for (count, malloc), report in reports.items()}
    if json_path:
        with open(json_path, "w", encoding="utf-8") as file:
            json.dump(by_label, file, indent=2)
    return by_label


def _without_option(argv: list[str], option: str) -> list[str]:
    """``argv`` without ``option`` and its value (``--option value`` or ``--option=value``)."""
    kept, skip = [], False
    for arg in argv:
        if skip:
            skip = False
        elif arg == option:
            skip = True
        elif not arg.startswith(f"{option}="):
            kept.append(arg)
    return kept


if __name__ == "__main__":
    main()
