"""Training a TQC + HER agent into a run directory, with periodic evaluation, checkpoints and resuming.

Evaluation, metrics writing and checkpointing happen together every ``eval_freq`` env steps (and at the end),
at the start of a rollout: then every collected transition is in the replay buffer and every gradient step
for it is done. ``eval_freq`` is a multiple of ``n_envs * max_episode_steps``, so with the tasks' time-limit-only
episodes a checkpoint falls on an episode boundary of every env and resuming loses no transition: the resumed
run restores model, optimiser states, replay buffer, metrics rows and RNG states and starts fresh episodes
(with env seeds derived from the step count, so they are new episodes, not replays of the first ones). A
resumed run is therefore statistically, not bit-for-bit, the same as an uninterrupted one.

Two backends train the same TQC + HER (the same HER replay buffers of :mod:`baselines.agent.strategies`, the same
callback, checkpoints and run directory): ``sb3`` (``sb3_contrib.TQC``, PyTorch; the paper's reference) and
``sbx`` (``sbx.TQC``, Stable Baselines Jax; the default, :data:`~baselines.agent.run_settings.DEFAULT_BACKEND`). A
run records its backend, matmul dtype and network initialisation in ``config.json``
(:mod:`baselines.agent.run_settings`); resuming, ``ppb eval`` and the leaderboard's re-evaluation load the model
with that backend's class.
"""

from __future__ import annotations

import shutil
import sys
import time
from pathlib import Path
from typing import Any

from sb3_contrib import TQC
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnv
from tqdm import tqdm

from baselines.agent.envs import make_goal_vec_env, replay_resets, reset_records
from baselines.agent.evaluation import EVAL_SEED_OFFSET, evaluate, make_eval_env
from baselines.agent.learner import (
    agent_device,
    algorithm_class,
    build_agent,
    load_file,
    rng_state,
    set_rng_state,
)
from baselines.agent.mixed_precision import use_matmul_dtype
from baselines.agent.network_init import use_network_init
from baselines.agent.presets import get_preset
from baselines.agent.run_settings import new_run_settings, recorded_settings, settings_problems
from baselines.agent.sbx_speedups import use_compilation_cache, use_sbx_speedups
from baselines.agent.strategies import get_strategy, load_plugins
from baselines.errors import UserError
from baselines.experiments.kept_policy import chain_start, link, policy_arrays, write_policy
from baselines.experiments.provenance import (
    dynamics,
    git_commit,
    hardware,
    package_versions,
    recorded_dynamics,
    utc_now,
)
from baselines.experiments.rundir import RunConfig, RunDir

__all__ = ["TB_LOG_NAME", "Interrupted", "checkpoint_step", "load_checkpoint", "resume", "start"]

TB_LOG_NAME = "TQC"


class Interrupted(KeyboardInterrupt):
    """Ctrl-C during training, raised once the progress bar is closed; ``step`` is the env step reached."""

    def __init__(self, step: int) -> None:
        super().__init__(step)
        self.step = step


def checkpoint_step(run: RunDir) -> int | None:
    """The env step of the run's latest checkpoint, ``None`` if it has none."""
    checkpoint = run.latest_checkpoint()
    return None if checkpoint is None else int(checkpoint.name.removeprefix("step_"))


class _RunCallback(BaseCallback):
    """Evaluates, writes metrics and checkpoints every ``eval_freq`` env steps; drives a tqdm progress bar."""

    def __init__(
        self,
        run: RunDir,
        config: RunConfig,
        eval_env: VecEnv,
        rows: list[dict[str, Any]],
        wall_time_s: float,
        progress: bool,
        backend: str,
        rng: dict[str, Any] | None = None,
    ) -> None:
        super().__init__()
        self.run, self.config, self.eval_env, self.rows = run, config, eval_env, rows
        self.backend = backend
        self._rng = rng  # a resumed run's checkpointed RNG states
        self._wall_time_before = wall_time_s
        self._progress = progress
        self._bar: tqdm | None = None  # opened when training starts

    def _on_training_start(self) -> None:
        if self._rng is not None:  # here, not on loading: setting up the learner draws from NumPy's generator
            set_rng_state(self._rng, self.model)
        self._session_start = time.monotonic()
        self._next_eval = self.rows[-1]["timesteps"] + self.config.eval_freq if self.rows else 0
        self._bar = tqdm(
            total=self.config.timesteps,
            initial=self.model.num_timesteps,
            unit="step",
            desc=f"{self.config.env_id} {self.config.strategy} [{self.config.preset}] seed {self.config.seed}",
            disable=not self._progress,
            dynamic_ncols=True,
        )

    def _on_rollout_start(self) -> None:
        if self.model.num_timesteps >= self._next_eval:
            self._evaluate_and_checkpoint(complete=False)
            self._next_eval += self.config.eval_freq

    def _on_step(self) -> bool:
        self._bar.update(self.training_env.num_envs)
        return True

    def _on_training_end(self) -> None:
        self._evaluate_and_checkpoint(complete=True)
        self.close_progress()

    def close_progress(self) -> None:
        """Close the progress bar (ending its line), if training got far enough to open it."""
        if self._bar is not None:
            self._bar.close()

    def _wall_time(self) -> float:
        return self._wall_time_before + time.monotonic() - self._session_start

    def _evaluate_and_checkpoint(self, complete: bool) -> None:
        result = evaluate(
            self.model, self.eval_env, self.config.eval_episodes, self.config.seed + EVAL_SEED_OFFSET
        )
        step = self.model.num_timesteps
        row = {"timesteps": step, **result.as_dict(), "wall_time_s": round(self._wall_time(), 3)}
        policy = write_policy(self.run.policy_file(step), policy_arrays(self.model, self.backend))
        previous = self.rows[-1]["chain"] if self.rows and "chain" in self.rows[-1] else None
        if previous is not None or not self.rows:  # a run begun before kept policies starts no chain
            row["policy_sha256"] = policy
            row["chain"] = link(previous or chain_start(self.config.to_json()), policy, row)
        self.rows.append(row)
        for key in ("success_rate", "final_success_rate", "mean_return"):
            self.logger.record(f"eval/{key}", getattr(result, key))
        self.logger.dump(step)
        self._bar.set_postfix(success=f"{result.success_rate:.2f}", refresh=False)

        def save(directory: Path) -> None:
            self.model.save(directory / "model.zip")
            self.model.save_replay_buffer(directory / "replay_buffer.pkl")

        state = {"num_timesteps": step, "rows": self.rows, "wall_time_s": self._wall_time()}
        rng = {**rng_state(self.model), "env_resets": reset_records(self.model.get_env())}
        self.run.write_checkpoint(step, save, state, rng)
        if complete:
            _save_atomically(self.model, self.run.final_model)
        self.run.write_metrics(self.config, self.rows, complete=complete)


def _save_atomically(model: TQC, path: Path) -> None:
    """``model.save(path)`` through a temporary file and ``os.replace``."""
    tmp = path.with_name(f".{path.name}.tmp")
    model.save(tmp)
    tmp.replace(path)


def _learn(
    model: TQC,
    run: RunDir,
    config: RunConfig,
    rows: list[dict[str, Any]],
    wall_time_s: float,
    progress: bool,
    backend: str,
    rng: dict[str, Any] | None = None,
) -> None:
    eval_env = make_eval_env(
        config.env_id, config.eval_episodes, config.distance_threshold, config.rotation_threshold
    )
    callback = _RunCallback(run, config, eval_env, rows, wall_time_s, progress, backend, rng)
    try:
        model.learn(
            total_timesteps=config.timesteps - model.num_timesteps,
            callback=callback,
            tb_log_name=TB_LOG_NAME,
            reset_num_timesteps=False,
        )
    except KeyboardInterrupt:
        callback.close_progress()  # so that what follows is not glued to the bar
        raise Interrupted(model.num_timesteps) from None
    finally:
        eval_env.close()
        model.env.close()


def _train_env(config: RunConfig) -> VecEnv:
    return make_goal_vec_env(config.env_id, config.n_envs, config.distance_threshold, config.rotation_threshold)


def _software_and_machine(model: TQC, backend: str) -> dict[str, Any]:
    """What a run records of the code, packages and machine that train it: at its start, and again at each
    resume (a resumed run may continue on another commit, machine or thread count)."""
    return {
        "device": agent_device(model, backend),
        "hardware": hardware(),
        "versions": package_versions(),
        "commit": git_commit(),
    }


def start(
    config: RunConfig, run: RunDir, device: str, progress: bool, settings: dict[str, str] | None = None
) -> None:
    """Train a new run of ``config`` with ``settings`` (backend, matmul dtype, network initialisation; see
    :mod:`baselines.agent.run_settings`, defaults for those missing) into the (new or empty) directory ``run``."""
    if run.path.exists() and any(run.path.iterdir()):
        raise UserError(
            f"{run.path} is not empty; pass --resume to continue the run in it, or choose another --out"
        )
    settings = new_run_settings(settings)
    problems = settings_problems(settings)
    if problems:
        raise UserError("; ".join(problems))
    backend = settings["backend"]
    preset = get_preset(config.preset)
    strategy = get_strategy(config.strategy)
    try:
        preset.tqc_kwargs(strategy, backend)  # a preset value the backend cannot express: before any file
    except ValueError as error:
        raise UserError(str(error)) from None
    algorithm_class(backend)
    run.path.mkdir(parents=True, exist_ok=True)
    model = build_agent(
        _train_env(config), config.strategy, config.preset, config.seed, backend, device, str(run.tensorboard)
    )
    use_network_init(model, settings["network_init"], backend, config.seed)
    use_matmul_dtype(model, settings["matmul_dtype"], backend)
    run.write_config(
        config,
        {
            "preset_values": preset.as_dict(),
            "strategy_class": strategy.class_path,
            "strategy_kwargs": dict(strategy.buffer_kwargs),
            **dynamics(config.env_id),
            **settings,
            **_software_and_machine(model, backend),
            "created": utc_now(),
        },
    )
    _learn(model, run, config, rows=[], wall_time_s=0.0, progress=progress, backend=backend)


def load_checkpoint(run: RunDir, env: VecEnv, device: str) -> tuple[TQC, dict[str, Any], dict[str, Any]]:
    """Model (with its replay buffer), state and RNG states of the run's latest checkpoint; the RNG states are
    set where training resumes (:class:`_RunCallback`)."""
    checkpoint = run.latest_checkpoint()
    if checkpoint is None:
        raise UserError(f"{run.path} has no checkpoint to resume from")
    state, rng = run.read_checkpoint(checkpoint)
    model_file, buffer_file = checkpoint / "model.zip", checkpoint / "replay_buffer.pkl"
    settings = recorded_settings(run.read_config_json())
    backend = settings["backend"]
    algorithm = algorithm_class(backend)
    use_compilation_cache(backend)
    model = load_file(
        model_file,
        lambda: algorithm.load(model_file, env=env, device=device, tensorboard_log=str(run.tensorboard)),
    )
    load_file(buffer_file, lambda: model.load_replay_buffer(buffer_file))
    use_matmul_dtype(model, settings["matmul_dtype"], backend)
    use_sbx_speedups(model, backend)
    if model.num_timesteps != state["num_timesteps"]:
        raise UserError(
            f"checkpoint {checkpoint} is inconsistent: model at step {model.num_timesteps}, "
            f"state at step {state['num_timesteps']}"
        )
    return model, state, rng


def _say(message: str) -> None:
    """A status line on stderr (stdout is for results)."""
    print(message, file=sys.stderr)


def resume(run: RunDir, timesteps: int | None, device: str, progress: bool) -> RunConfig:
    """Continue the run in ``run`` from its latest checkpoint, up to ``timesteps`` (default: the run's own);
    a run killed before its first checkpoint (step 0) is started again."""
    config = run.read_config()
    if timesteps is not None:
        if timesteps % config.n_envs:
            raise UserError(f"--timesteps must be a multiple of the run's --n-envs ({config.n_envs})")
        config = config.with_timesteps(timesteps)
    metrics = run.read_metrics(missing_ok=True)
    if metrics["complete"] and metrics["evaluations"][-1]["timesteps"] == config.timesteps:
        _say(f"the run in {run.path} is already complete at step {config.timesteps}; --timesteps N extends it")
        return config
    try:
        load_plugins(config.plugins)
        get_strategy(config.strategy)
    except ValueError as error:
        raise UserError(str(error)) from None
    if run.latest_checkpoint() is None:  # killed before its first checkpoint: nothing to keep, start again
        _say(f"{run.path} has no checkpoint yet (stopped before its first one): starting the run again")
        settings = recorded_settings(run.read_config_json())
        shutil.rmtree(run.path)
        start(config, run, device, progress, settings)
        return config
    config_json = run.read_config_json()
    recorded = config_json.get("dynamics_fingerprint")
    today = dynamics(config.env_id)["dynamics_fingerprint"]
    if recorded_dynamics(config.env_id, config_json)["dynamics_fingerprint"] != today:
        raise UserError(
            f"{run.path} was trained on {config.env_id} dynamics {recorded}, today's env has {today}: "
            "resuming would mix two dynamics in one run; start a new run"
        )
    env = _train_env(config)
    model, state, rng = load_checkpoint(run, env, device)
    if model.num_timesteps > config.timesteps:
        raise UserError(f"the run is already at step {model.num_timesteps}, past --timesteps {config.timesteps}")
    _say(f"resuming from step {model.num_timesteps} of {config.timesteps}")
    if rng.get("env_resets") is not None:  # the episodes an uninterrupted run plays from here
        replay_resets(env, rng["env_resets"])
    else:  # a checkpoint mid-episode, or one of an older ppb train: fresh episodes
        _say("the checkpoint holds no episode start to replay: the run continues on fresh episodes")
        env.seed(config.seed + model.num_timesteps)
    extra = {k: v for k, v in config_json.items() if k not in config.to_json()}
    backend = recorded_settings(config_json)["backend"]
    this_resume = {"at_timesteps": model.num_timesteps, "time": utc_now(), **_software_and_machine(model, backend)}
    extra["resumes"] = [*extra.get("resumes", []), this_resume]
    run.write_config(config, extra)
    if model.num_timesteps == config.timesteps:  # killed after the final checkpoint, or nothing left to do
        _save_atomically(model, run.final_model)
        run.write_metrics(config, state["rows"], complete=True)
        return config
    run.final_model.unlink(missing_ok=True)  # extending a finished run: its final model is no longer final
    rows = list(state["rows"])
    _learn(model, run, config, rows, state["wall_time_s"], progress, backend, rng)
    return config
