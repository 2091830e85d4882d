"""What is wrong with a seed file of the leaderboard's evidence (its schema:
:mod:`baselines.experiments.evidence`).

:func:`check_evidence` checks every field's type, the configuration against the registries of envs, presets and
strategies, the record against itself (strategy and preset against what trained, rates against the outcomes,
episodes against the eval seed) and the chain that ties the evaluations to their kept policies. A record runs
no code: a plugin's strategy is never imported to check it.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

from baselines import current_name
from baselines.agent.envs import task_spec
from baselines.agent.evaluation import EVAL_SEED_OFFSET, MAX_EVAL_ENVS
from baselines.agent.presets import PRESETS
from baselines.agent.run_settings import recorded_settings, settings_problems
from baselines.agent.strategies import available_strategies, get_strategy
from baselines.errors import UserError
from baselines.experiments.kept_policy import chain_problems
from baselines.experiments.rundir import RunConfig
from panda_precision_bench.precision import positive_number_problem

__all__ = [
    "EVALUATION_FIELDS",
    "KEPT_POLICY_FIELDS",
    "PROVENANCE_FIELDS",
    "RESUME_FIELDS",
    "SCHEMA",
    "check_evidence",
    "is_kind",
]

SCHEMA = 1
#: Fields of a seed's provenance, each with its JSON type; the run settings' values are checked by
#: :func:`~baselines.agent.run_settings.settings_problems`.
PROVENANCE_FIELDS = {
    "dynamics_fingerprint": str,
    "max_episode_steps": int,
    "backend": str,
    "commit": str,
    "versions": dict,
    "hardware": dict,
    "device": str,
    "preset_values": dict,
    "strategy_class": str,
    "created": str,
    "wall_time_s": (int, float),
}
#: Fields of one resume: the first two always, the others in runs resumed since they were recorded.
RESUME_FIELDS = {
    "at_timesteps": int,
    "time": str,
    "commit": str,
    "versions": dict,
    "hardware": dict,
    "device": str,
}
#: Fields of ``rerun_of``, which a seed retrained to the bit records of its first training (``add --reruns``).
RERUN_OF_FIELDS = {"commit": str, "created": str}
EVALUATION_FIELDS = {
    "timesteps": int,
    "success_rate": (int, float),
    "final_success_rate": (int, float),
    "mean_return": (int, float),
    "episodes": int,
    "eval_seed": int,
    "wall_time_s": (int, float),
    "outcomes": list,
}
#: Fields of an evaluation of runs that keep their policies (:mod:`baselines.experiments.kept_policy`); evidence
#: written before lacks them.
KEPT_POLICY_FIELDS = {"policy_sha256": str, "chain": str}
#: Fields of a seed's configuration, each with its JSON type, but ``rotation_threshold`` (a number or null).
_CONFIG_FIELDS = {
    "env_id": str,
    "strategy": str,
    "preset": str,
    "distance_threshold": (int, float),
    "seed": int,
    "timesteps": int,
    "eval_freq": int,
    "eval_episodes": int,
    "n_envs": int,
    "plugins": list,
}

#: A JSON type, or several.
Kind = type | tuple[type, ...]


def _type_name(kind: Kind) -> str:
    return kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)


def is_kind(value: Any, kind: Kind) -> bool:
    """Whether ``value`` is of ``kind`` as JSON means it: a bool is no number."""
    return isinstance(value, kind) and not isinstance(value, bool) or (kind is bool and isinstance(value, bool))


def _check_config_types(config: dict[str, Any], problems: list[str]) -> None:
    for name, kind in _CONFIG_FIELDS.items():
        if not is_kind(config.get(name), kind):
            problems.append(f"config.{name}: expected {_type_name(kind)}, got {config.get(name)!r}")
    rotation = config.get("rotation_threshold")
    if rotation is not None and not is_kind(rotation, (int, float)):
        problems.append(f"config.rotation_threshold: expected a number or null, got {rotation!r}")


def _check_config_values(config: dict[str, Any], problems: list[str]) -> None:
    for name in ("timesteps", "eval_freq", "eval_episodes", "n_envs"):
        if config[name] <= 0:
            problems.append(f"config.{name}: must be positive, got {config[name]}")
    for name in ("distance_threshold", "rotation_threshold"):
        value = config.get(name)
        problem = None if value is None else positive_number_problem(value)
        if problem is not None:
            problems.append(f"config.{name}: {problem}")
    try:
        spec = task_spec(config["env_id"])
    except UserError as error:
        problems.append(f"config.env_id: {error}")
    else:
        if (config.get("rotation_threshold") is None) == spec.has_orientation:
            problems.append(
                f"config.rotation_threshold: {config['env_id']} "
                + ("needs one" if spec.has_orientation else "has no orientation goal")
            )
    if config["preset"] not in PRESETS:
        problems.append(f"config.preset: unknown preset {config['preset']!r}; known: {', '.join(PRESETS)}")
    # A plugin's strategy is never imported to check a record (a record runs no code): it is checked against
    # the class that trained it (_label_problems), a built-in one against the registry.
    if not config["plugins"] and config["strategy"] not in available_strategies():
        known = ", ".join(available_strategies())
        problems.append(f"config.strategy: unknown strategy {config['strategy']!r}; known: {known}")


def _check_config(config: Any, problems: list[str]) -> RunConfig | None:
    """The run's configuration in ``config``, or ``None`` where ``problems`` gets why it is not one."""
    if not isinstance(config, dict):
        problems.append("config: not an object")
        return None
    _check_config_types(config, problems)
    if problems:
        return None
    _check_config_values(config, problems)
    return None if problems else RunConfig.from_json(config)


def _expected_episodes(eval_seed: int, episodes: int) -> list[tuple[int, int]]:
    """(env_seed, index) of every episode of an evaluation: SB3's ``evaluate_policy`` plays
    ``(episodes + i) // n`` episodes on env ``i`` of ``n = min(episodes, MAX_EVAL_ENVS)``, seeded ``seed + i``."""
    n_envs = min(episodes, MAX_EVAL_ENVS)
    return [(eval_seed + i, k) for i in range(n_envs) for k in range((episodes + i) // n_envs)]


def _is_outcome(outcome: Any) -> bool:
    """Whether ``outcome`` is ``[env_seed, index, success, final_success, return]``."""
    return (
        isinstance(outcome, list)
        and len(outcome) == 5
        and is_kind(outcome[0], int)
        and is_kind(outcome[1], int)
        and isinstance(outcome[2], bool)
        and isinstance(outcome[3], bool)
        and is_kind(outcome[4], (int, float))
    )


def _check_outcomes(evaluation: dict[str, Any], where: str, max_steps: int | None, problems: list[str]) -> None:
    """The outcomes of a well-formed ``evaluation`` against its eval seed, its rates and the sparse reward."""
    outcomes = evaluation["outcomes"]
    if [tuple(o[:2]) for o in outcomes] != _expected_episodes(evaluation["eval_seed"], evaluation["episodes"]):
        problems.append(f"{where}.outcomes: not the episodes that eval seed {evaluation['eval_seed']} plays")
    if any(o[3] and not o[2] for o in outcomes):
        problems.append(f"{where}.outcomes: an episode succeeds at its last step but at no step")
    if max_steps is not None and any(not -max_steps <= o[4] <= 0 for o in outcomes):
        problems.append(f"{where}.outcomes: a return outside [-{max_steps}, 0] (sparse reward)")
    n = len(outcomes)
    recomputed = {
        "success_rate": sum(o[2] for o in outcomes) / n,
        "final_success_rate": sum(o[3] for o in outcomes) / n,
        "mean_return": sum(o[4] for o in outcomes) / n,
    }
    for name, value in recomputed.items():
        if not math.isclose(evaluation[name], value, abs_tol=1e-5):
            problems.append(f"{where}.{name}: {evaluation[name]} but its outcomes give {value:.6g}")
    for name in ("success_rate", "final_success_rate"):
        if not 0.0 <= evaluation[name] <= 1.0:
            problems.append(f"{where}.{name}: {evaluation[name]} is not in [0, 1]")


def _check_evaluation(
    evaluation: Any, where: str, config: RunConfig, max_steps: int | None, problems: list[str]
) -> None:
    if not isinstance(evaluation, dict):
        problems.append(f"{where}: not an object")
        return
    for name, kind in EVALUATION_FIELDS.items():
        if not is_kind(evaluation.get(name), kind):
            problems.append(f"{where}.{name}: expected {_type_name(kind)}, got {evaluation.get(name)!r}")
            return
    outcomes = evaluation["outcomes"]
    if evaluation["episodes"] != config.eval_episodes or len(outcomes) != config.eval_episodes:
        problems.append(
            f"{where}.episodes: {evaluation['episodes']} episodes and {len(outcomes)} outcomes, the run's "
            f"protocol has {config.eval_episodes}"
        )
        return
    if evaluation["eval_seed"] != config.seed + EVAL_SEED_OFFSET:
        problems.append(f"{where}.eval_seed: {evaluation['eval_seed']}, expected seed + {EVAL_SEED_OFFSET}")
    if not all(_is_outcome(outcome) for outcome in outcomes):
        problems.append(f"{where}.outcomes: each must be [env_seed, index, success, final_success, return]")
        return
    _check_outcomes(evaluation, where, max_steps, problems)


def _check_resumes(resumes: Any, where: str, config: RunConfig | None, problems: list[str]) -> None:
    if not isinstance(resumes, list):
        problems.append(f"{where}: expected a list, got {resumes!r}")
        return
    steps: list[int] = []
    for index, resume in enumerate(resumes):
        if not isinstance(resume, dict):
            problems.append(f"{where}[{index}]: not an object")
            continue
        for name, kind in RESUME_FIELDS.items():
            required = name in ("at_timesteps", "time")
            if (required or name in resume) and not is_kind(resume.get(name), kind):
                problems.append(f"{where}[{index}].{name}: expected {_type_name(kind)}, got {resume.get(name)!r}")
        if is_kind(resume.get("at_timesteps"), int):
            steps.append(resume["at_timesteps"])
    # A run killed twice before its next checkpoint resumes twice from the same step: never earlier, never past
    # the budget.
    if any(b < a for a, b in zip(steps, steps[1:], strict=False)) or any(step < 0 for step in steps):
        problems.append(f"{where}: at_timesteps must not decrease or be negative, got {steps}")
    if config is not None and any(step > config.timesteps for step in steps):
        problems.append(f"{where}: at_timesteps {steps} past the budget {config.timesteps}")


def _max_steps(provenance: dict[str, Any]) -> int | None:
    """The recorded episode length, where it is an integer."""
    return provenance.get("max_episode_steps") if is_kind(provenance.get("max_episode_steps"), int) else None


def _check_provenance(
    provenance: dict[str, Any], where: str, config: RunConfig | None, problems: list[str]
) -> None:
    for name, kind in PROVENANCE_FIELDS.items():
        if not is_kind(provenance.get(name), kind):
            problems.append(f"{where}.{name}: expected {_type_name(kind)}, got {provenance.get(name)!r}")
    problems += [f"{where}.{problem}" for problem in settings_problems(recorded_settings(provenance))]
    if not re.fullmatch(r"[0-9a-f]{16}", str(provenance.get("dynamics_fingerprint"))):
        problems.append(f"{where}.dynamics_fingerprint: not 16 hex digits")
    max_steps = _max_steps(provenance)
    if max_steps is not None and max_steps <= 0:
        problems.append(f"{where}.max_episode_steps: must be positive")
    _check_resumes(provenance.get("resumes", []), f"{where}.resumes", config, problems)
    if "rerun_of" in provenance:
        origin = provenance["rerun_of"]
        if not isinstance(origin, dict) or not all(is_kind(origin.get(n), k) for n, k in RERUN_OF_FIELDS.items()):
            problems.append(f"{where}.rerun_of: expected {{commit, created}} as strings, got {origin!r}")


def _label_problems(config: RunConfig, provenance: dict[str, Any]) -> list[str]:
    """Where the record contradicts itself: the strategy named against the buffer class that trained, the
    preset named against the hyperparameters recorded. A plugin's strategy is not imported (a record never
    runs code): its class must come from one of the run's plugin files."""
    problems = []
    trained = provenance.get("strategy_class")
    if not config.plugins:
        try:
            builtin = get_strategy(config.strategy)
        except ValueError as error:
            return [f"config.strategy: {error}"]
        # a path recorded before the class's module moved names the same class
        if not isinstance(trained, str) or current_name(trained) != builtin.class_path:
            problems.append(
                f"provenance.strategy_class: {trained!r}, but strategy {config.strategy!r} is {builtin.class_path}"
            )
    elif isinstance(trained, str):
        modules = {Path(plugin).stem for plugin in config.plugins}
        if trained.split(".")[0] not in modules:
            problems.append(
                f"provenance.strategy_class: {trained!r} is neither built in as {config.strategy!r} nor from the "
                f"run's plugins {sorted(modules)}"
            )
    preset = PRESETS.get(config.preset)
    if preset is not None and provenance.get("preset_values") != preset.as_dict():
        problems.append(
            f"provenance.preset_values: {provenance.get('preset_values')!r} are not preset {config.preset!r}'s "
            f"{preset.as_dict()!r}"
        )
    return problems


def _check_timesteps(evaluations: list[Any], where: str, config: RunConfig, problems: list[str]) -> None:
    """The evaluations' steps: from 0, increasing, the last at the budget (a complete run)."""
    steps = [e.get("timesteps") for e in evaluations if isinstance(e, dict)]
    if not all(isinstance(step, int) for step in steps):
        return
    if steps[0] != 0 or any(b <= a for a, b in zip(steps, steps[1:], strict=False)):
        problems.append(f"{where}: must start at 0 and increase, got {steps}")
    if steps[-1] != config.timesteps:
        problems.append(
            f"{where}: the last evaluation is at step {steps[-1]}, the budget is {config.timesteps}: the run is "
            "not complete"
        )


def check_evidence(doc: Any, where: str) -> list[str]:
    """Everything wrong with the seed file ``doc`` (empty if it is valid), each problem naming ``where`` and
    the field."""
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        return [f"{where}: not a schema {SCHEMA} evidence file"]
    config_problems: list[str] = []
    config = _check_config(doc.get("config"), config_problems)
    problems = [f"{where}: {problem}" for problem in config_problems]
    provenance = doc.get("provenance")
    if not isinstance(provenance, dict):
        return [*problems, f"{where}: provenance: not an object"]
    _check_provenance(provenance, f"{where}: provenance", config, problems)
    if config is None:
        return problems
    problems += [f"{where}: {problem}" for problem in _label_problems(config, provenance)]
    evaluations = doc.get("evaluations")
    if not isinstance(evaluations, list) or not evaluations:
        return [*problems, f"{where}: evaluations: none"]
    for index, evaluation in enumerate(evaluations):
        _check_evaluation(evaluation, f"{where}: evaluations[{index}]", config, _max_steps(provenance), problems)
    if not problems:
        problems += [f"{where}: {problem}" for problem in chain_problems(config.to_json(), evaluations)]
    _check_timesteps(evaluations, f"{where}: evaluations.timesteps", config, problems)
    return problems
