"""The training recipe, declared once: :class:`TrainConfig` holds every option ``bearing train`` has a
default for (the CLI's defaults are its fields' defaults, so ``bearing train --out X`` asks for the
shipped recipe), and :data:`RUNS` names the shipped entries' runs as changes to it. ``make train``
runs ``bearing train --run NAME`` for every name of ``python -m agents.recipe``; an option given on the
command line beside ``--run`` overrides the run's value.

Standard library only: the Makefile lists the runs with the system Python, before any install.
"""

from __future__ import annotations

import dataclasses
import sys
from dataclasses import dataclass


@dataclass(frozen=True)
class TrainConfig:
    """One training run's options (``bearing train``'s names; None: resolved from the others by
    ``agents.train.resolve_options``, e.g. the set policy and a 0.05 s decision period for ppo)."""

    algo: str = "ppo"
    suite: str | None = None  # None: default+2d+sampled (the shipped 2-D entries' train split)
    formations: int | None = None  # None: bearing_env.suite.FIT_FORMATIONS per train distribution
    timesteps: int = 3_000_000  # environment steps, per follower row
    eval_every: int = 200_000
    num_worlds: int = 1  # one world per formation
    horizon: float | None = None
    frame_stack: int = 1
    integral: str | bool = False
    no_normalize: bool = False
    action_scale: float = 20.0
    action_bound: float | str = "reach"
    reward: str = "log"
    reward_scale: float = 1.0
    policy: str | None = None
    base: str | None = None
    decision_period: float | None = None
    gamma_horizon: float = 2.0
    sde: bool = False
    log_std_init: float | None = None
    n_steps: int = 128
    n_epochs: int = 5
    learning_rate: float | None = None
    curriculum: float | None = None
    name: str | None = None
    features: str | None = None
    obs_max_degree: int = 7
    fresh: bool = False  # a new train formation every episode; the listed ones held out for selection
    log: tuple[str, ...] | None = None  # LOG_FORMATS written to OUT/logs/; None: csv (+ tensorboard if installed)

    def replace(self, **changes) -> TrainConfig:
        return dataclasses.replace(self, **changes)


LOG_FORMATS = ("csv", "json", "tensorboard", "stdout", "log", "wandb")  # SB3's output formats, and wandb
RECIPE = TrainConfig()
D2, D3 = "default+2d+sampled", "default+3d"  # the 2-D and 3-D train splits of the shipped entries

RUNS: dict[str, TrainConfig] = {}
for _d, _suite in (("d2", D2), ("d3", D3)):
    RUNS[f"ppo-deepsets-{_d}"] = RECIPE.replace(suite=_suite, name="ppo-deepsets")
    RUNS[f"ppo-integral-{_d}"] = RECIPE.replace(suite=_suite, name="ppo-integral", integral="gated")
    for _entry, _base in (("residual-pd", "pd-tuned"), ("residual-sampled", "sampled-tuned")):
        RUNS[f"{_entry}-{_d}"] = RECIPE.replace(suite=_suite, name=_entry, base=_base, timesteps=1_000_000)


# the from-scratch ablations of docs/rl.md (``make ablations``, 3 seeds each): the protocol (a fresh train
# formation every episode, selection on the held-out listed ones) and one change to it per run
ABLATIONS: dict[str, TrainConfig] = {}
for _d, _suite in (("d2", D2), ("d3", D3)):
    _fresh = RECIPE.replace(suite=_suite, name="fresh", fresh=True)
    ABLATIONS[f"fresh-{_d}"] = _fresh
    ABLATIONS[f"fresh-every-period-{_d}"] = _fresh.replace(name="fresh-every-period", decision_period=0.0)
    ABLATIONS[f"fresh-curriculum-{_d}"] = _fresh.replace(name="fresh-curriculum", curriculum=0.3)
    ABLATIONS[f"fresh-integral-{_d}"] = _fresh.replace(name="fresh-integral", integral="gated")
    ABLATIONS[f"fresh-recurrent-{_d}"] = _fresh.replace(name="fresh-recurrent", algo="recurrent_ppo")
    # the residual on sampled+prior-tuned: not shipped, the ship gate refuses it (on the retuned base its 3-D
    # seed 2 is selected at step 0, the base's own law: docs/rl.md)
    ABLATIONS[f"residual-prior-{_d}"] = RUNS[f"residual-pd-{_d}"].replace(
        name="residual-prior", base="sampled+prior-tuned"
    )


def fields() -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(TrainConfig))


__all__ = ["ABLATIONS", "D2", "D3", "LOG_FORMATS", "RECIPE", "RUNS", "TrainConfig", "fields"]

if __name__ == "__main__":  # the run names, for the Makefile
    print(" ".join(ABLATIONS if sys.argv[1:] == ["ablations"] else RUNS))
    sys.exit(0)
