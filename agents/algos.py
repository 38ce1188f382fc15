"""The RL algorithm registry: every SB3 algorithm ``bearing train`` offers, declared once.

An :class:`Algo` says where the class lives, which SB3 policy class it uses, whether its policy
carries memory (a recurrent state: no action repeat, the state reset by ``episode_start``),
whether it is off-policy (a replay buffer; twin critics), and its default hyperparameters.
``bearing train --algo``, :func:`agents.train.hyperparameters`, checkpoint loading
(:mod:`agents.checkpoint`) and the checkpoint-size bounds read it; adding an algorithm is one entry
here (docs/architecture.md, "How to extend it": its ``hyperparameters`` are data, no classes, since a
checkpoint's pickled policy_kwargs are refused if they name code; the recipe's ``n_steps`` and
``n_epochs`` apply to an algorithm that has them). Importing this module imports neither torch nor SB3.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Algo:
    name: str
    module: str  # where the class is (stable_baselines3, sb3_contrib)
    cls: str
    policy: str  # the SB3 policy class name it is built with
    hyperparameters: dict = field(default_factory=dict)
    recurrent: bool = False  # the policy holds a recurrent state (LSTM): no decision period
    off_policy: bool = False  # a replay buffer and twin critics (no n_steps / n_epochs)
    deepsets: bool = False  # offers the permutation-invariant set policy (an actor-critic with a shared extractor)

    def load(self):
        """The SB3 class (imports its library)."""
        return getattr(importlib.import_module(self.module), self.cls)


PPO = dict(
    n_steps=256,
    batch_size=1024,
    n_epochs=10,
    learning_rate=3e-4,
    gamma=0.995,
    gae_lambda=0.95,
    clip_range=0.2,
    policy_kwargs=dict(net_arch=[128, 128], log_std_init=-1.0),
)

ALGOS: dict[str, Algo] = {
    a.name: a
    for a in (
        Algo("ppo", "stable_baselines3", "PPO", "MlpPolicy", PPO, deepsets=True),
        Algo(
            "recurrent_ppo",
            "sb3_contrib",
            "RecurrentPPO",
            "MlpLstmPolicy",
            dict(PPO, policy_kwargs=dict(net_arch=[128], lstm_hidden_size=64, log_std_init=-1.0)),
            recurrent=True,
        ),
        Algo(
            "sac",
            "stable_baselines3",
            "SAC",
            "MlpPolicy",
            dict(
                buffer_size=200_000,
                learning_starts=5_000,
                batch_size=256,
                gamma=0.995,
                train_freq=1,
                gradient_steps=4,
                policy_kwargs=dict(net_arch=[128, 128]),
            ),
            off_policy=True,
        ),
    )
}


def algo(name) -> Algo:
    """The registered algorithm ``name``, or a ValueError naming the known ones."""
    if name not in ALGOS:
        raise ValueError(f"unknown algorithm {name!r}; known: {list(ALGOS)}")
    return ALGOS[name]


__all__ = ["ALGOS", "Algo", "algo"]
