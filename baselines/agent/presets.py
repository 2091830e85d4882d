"""Named TQC + HER hyperparameter presets, the single place where agent hyperparameters are defined.

``paper``
    The paper's implementation details: 3 x 512 ReLU networks (tanh-squashed actions, TQC's default), 2 critics,
    learning rate 1e-3, batch size 2048, replay buffer 1e6, discount 0.99, ``n_sampled_goal`` k = 4. The
    remaining values (tau 0.05, learning_starts 1000, one gradient step per env step, automatic entropy
    coefficient, TQC's 25 quantiles with 2 dropped per critic) are RL Baselines3 Zoo's TQC hyperparameters
    for the panda-gym tasks, which the paper says it uses. Note that rl-zoo3 itself uses gamma 0.95 for those
    tasks; the paper states 0.99, which is what this preset uses.
``small``
    The same algorithm scaled down to train in minutes on 2 CPU cores: 2 x 256 networks, batch size 256,
    replay buffer 2e5; every other value as in ``paper``.
``push_cpu``
    The CPU-sized preset for the push family: ``small``'s 2 x 256 networks with batch size 1024 and
    discount 0.95, replay buffer 1e6. ``small`` did not learn PandaPush-v0 at 5 cm in 100k steps (at most
    0.05 success with gamma 0.99, 0.25 with 0.95; sbx, seed 0); batch 1024 with gamma 0.95 reached 0.45-0.5
    at 60-70k steps. Gamma 0.95 is RL Baselines3 Zoo's value for the panda-gym tasks (the paper states 0.99).
    Every other value as in ``paper``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import Any

from baselines.agent.strategies import Strategy

__all__ = ["PRESETS", "Preset", "get_preset"]


@dataclass(frozen=True)
class Preset:
    """TQC + HER hyperparameters (see the module docstring for where each value comes from)."""

    name: str
    net_arch: tuple[int, ...]
    n_critics: int
    learning_rate: float
    batch_size: int
    buffer_size: int
    gamma: float
    tau: float
    learning_starts: int
    train_freq: int
    gradient_steps: int
    n_sampled_goal: int
    n_quantiles: int = 25
    top_quantiles_to_drop_per_net: int = 2
    ent_coef: str = "auto"

    def tqc_kwargs(self, strategy: Strategy, backend: str = "sb3") -> dict[str, Any]:
        """Keyword arguments of the TQC class of ``backend`` (``sb3``: ``sb3_contrib.TQC``, ``sbx``:
        ``sbx.TQC``), besides policy, env and run settings, for ``strategy``: the one place where a preset
        becomes a backend's arguments. ``ValueError`` naming the value for a preset value that the backend
        cannot express (it is never dropped).

        Both constructors take the same names for every preset value (sbx's ``TQC`` passes
        ``top_quantiles_to_drop_per_net`` on to its policy, SB3's keeps it; both policies take ``net_arch``,
        ``n_critics`` and ``n_quantiles``, both default to ReLU and tanh-squashed Gaussian actors). What sbx 0.28
        cannot express: ``n_critics`` other than 2 (its TQC trains exactly two critics, ``qf1_state`` and
        ``qf2_state``, while its policy accepts any ``n_critics`` and sizes the target quantiles by it, so another
        value would train silently wrong), and an ``ent_coef`` other than ``"auto"``, ``"auto_<initial value>"``
        or a float (it asserts a float).
        """
        kwargs = {
            "learning_rate": self.learning_rate,
            "buffer_size": self.buffer_size,
            "learning_starts": self.learning_starts,
            "batch_size": self.batch_size,
            "tau": self.tau,
            "gamma": self.gamma,
            "train_freq": self.train_freq,
            "gradient_steps": self.gradient_steps,
            "ent_coef": self.ent_coef,
            "top_quantiles_to_drop_per_net": self.top_quantiles_to_drop_per_net,
            "replay_buffer_class": strategy.buffer_class,
            "replay_buffer_kwargs": strategy.replay_buffer_kwargs(self.n_sampled_goal),
            "policy_kwargs": {
                "net_arch": list(self.net_arch),
                "n_critics": self.n_critics,
                "n_quantiles": self.n_quantiles,
            },
        }
        if backend == "sb3":
            return kwargs
        if backend != "sbx":
            raise ValueError(f"unknown backend {backend!r}; known backends: sb3, sbx")
        problems = []
        if self.n_critics != 2:
            problems.append(f"n_critics={self.n_critics} (sbx's TQC trains exactly 2 critics)")
        auto = isinstance(self.ent_coef, str) and (
            self.ent_coef == "auto" or (self.ent_coef.startswith("auto_") and _is_float(self.ent_coef[5:]))
        )
        if not auto and type(self.ent_coef) is not float:
            problems.append(f"ent_coef={self.ent_coef!r} (sbx takes 'auto', 'auto_<initial value>' or a float)")
        if problems:
            raise ValueError(f"preset {self.name!r} cannot be expressed by the sbx backend: {'; '.join(problems)}")
        return kwargs

    def as_dict(self) -> dict[str, Any]:
        """All values, for run configurations."""
        values = asdict(self)
        values["net_arch"] = list(self.net_arch)
        return values


#: The paper's values (Implementation Details), with RL Baselines3 Zoo's TQC values for panda-gym for the rest.
PAPER = Preset(
    name="paper",
    net_arch=(512, 512, 512),
    n_critics=2,
    learning_rate=1e-3,
    batch_size=2048,
    buffer_size=1_000_000,
    gamma=0.99,
    tau=0.05,
    learning_starts=1000,
    train_freq=1,
    gradient_steps=1,
    n_sampled_goal=4,
)
#: The same algorithm scaled down to train on 2 CPU cores.
SMALL = replace(PAPER, name="small", net_arch=(256, 256), batch_size=256, buffer_size=200_000)

#: ``small``'s networks with a larger batch and rl-zoo3's discount: what learns Push on a CPU.
PUSH_CPU = replace(SMALL, name="push_cpu", batch_size=1024, buffer_size=1_000_000, gamma=0.95)

PRESETS: dict[str, Preset] = {preset.name: preset for preset in (PAPER, SMALL, PUSH_CPU)}


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def get_preset(name: str) -> Preset:
    """The preset called ``name``; ``ValueError`` naming the known presets otherwise."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(f"unknown preset {name!r}; known presets: {', '.join(sorted(PRESETS))}") from None
