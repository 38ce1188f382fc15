"""The SB3 entries' permutation-invariant encoder as a BenchMARL model: :class:`SetEncoderConfig`.

    from agents.marl_model import SetEncoderConfig
    Experiment(task=task, algorithm_config=IppoConfig.get_from_yaml(), model_config=SetEncoderConfig(),
               critic_model_config=SetEncoderConfig(), ...)   # MAPPO: an MlpConfig critic on the state

The model is :class:`agents.features.BearingSetExtractor` (the deep-sets encoder of ``rl:ppo-deepsets``,
the same weights layout) and one linear head, initialised at zero so that the untrained actor's mean
action is 0 (no force) and its value 0. It reads one follower's observation without its own position
(the task's ``features="no_position"``: the encoder's input), per follower and with one set of
parameters for the group; a centralised model (MAPPO's critic on the full state) is BenchMARL's MLP.
Needs the ``rl`` and ``benchmarl`` extras.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from benchmarl.models.common import Model, ModelConfig
from gymnasium import spaces
from torch import nn

from .features import BearingSetExtractor, plain_features

_BASE = (
    "input_spec",
    "output_spec",
    "agent_group",
    "input_has_agent_dim",
    "n_agents",
    "centralised",
    "share_params",
    "device",
    "action_spec",
    "model_index",
    "is_critic",
)


class SetEncoder(Model):
    """BearingSetExtractor then a linear head, per follower (see the module docstring)."""

    def __init__(self, hidden: int, width: int, zero_head: bool, **kwargs):
        super().__init__(**{k: kwargs.pop(k) for k in _BASE})
        if kwargs:
            raise ValueError(f"SetEncoder: unknown options {sorted(kwargs)}")
        if not self.input_has_agent_dim or self.centralised:
            raise ValueError(
                "SetEncoder reads each follower's own observation: use it for decentralised models "
                "(the actor, IPPO's critic); a critic on the full state is an MlpConfig"
            )
        if len(self.in_keys) != 1:
            raise ValueError(f"SetEncoder reads one observation, got the keys {self.in_keys}")
        group = self.agent_group
        d = int(self.action_spec[group, "action"].shape[-1])
        size = int(self.input_leaf_spec.shape[-1])
        self.extractor = BearingSetExtractor(spaces.Box(-np.inf, np.inf, (size,)), d, hidden=hidden, width=width)
        self.head = nn.Linear(self.extractor.features_dim, int(self.output_leaf_spec.shape[-1]))
        if zero_head:  # the untrained actor acts at 0 and the untrained critic values 0
            nn.init.zeros_(self.head.weight)
            nn.init.zeros_(self.head.bias)
        self.to(self.device)

    def _forward(self, tensordict):
        x = tensordict.get(self.in_key)
        lead = x.shape[:-1]
        # the encoder's formula written out (masked sums, no data-dependent indexing): TorchRL's value
        # estimators call the critic under torch.vmap, which the faster forward's nonzero() cannot run in
        y = self.head(plain_features(self.extractor, x.reshape(-1, x.shape[-1])))
        tensordict.set(self.out_key, y.reshape(*lead, y.shape[-1]))
        return tensordict


@dataclass
class SetEncoderConfig(ModelConfig):
    """BenchMARL's config of :class:`SetEncoder`: φ's and ρ's widths (those of the SB3 recipe) and the
    zero-initialised head."""

    hidden: int = 64
    width: int = 64
    zero_head: bool = True

    @staticmethod
    def associated_class():
        return SetEncoder


class SetActor:
    """A set-encoder actor's deterministic action as a :class:`bearing_env.policy.Policy` (what selection
    scores and a rollout runs): each follower's own row without its position through the encoder and
    the head's loc half, then BenchMARL's action map: ``u_max · tanh(loc)`` (``tanh``, a TanhNormal) or
    ``loc`` in newtons (a Gaussian, clipped to ±u_max by the env)."""

    name = "set-actor"

    def __init__(self, encoder: SetEncoder, tanh: bool):
        self.extractor, self.head, self.tanh = encoder.extractor, encoder.head, bool(tanh)
        self.spec = None

    def reset(self, spec, num_worlds: int, seed: int | None = None) -> None:
        if spec.d != self.extractor.d:
            raise ValueError(f"the set actor acts in {self.extractor.d}-D, the scenario is {spec.d}-D")
        self.spec, self._keep = spec, spec.layout.features("no_position")

    def act(self, obs: np.ndarray, episode_start: np.ndarray) -> np.ndarray:
        if self.spec is None:
            raise RuntimeError("call reset(spec, num_worlds) before act()")
        B, n_f, _ = obs.shape
        rows = torch.as_tensor(np.ascontiguousarray(obs[..., self._keep].reshape(B * n_f, -1)), dtype=torch.float32)
        with torch.no_grad():
            loc = self.head(self.extractor(rows))[:, : self.spec.d].double().numpy()
        u = self.spec.u_max * np.tanh(loc) if self.tanh else loc
        return u.reshape(B, n_f, self.spec.d)


def mean_action(model: SetEncoder, observation: torch.Tensor) -> torch.Tensor:
    """The head's first half on (..., n_agents, size) observations: the actor's loc (before BenchMARL's
    action map) for followers' rows."""
    from tensordict import TensorDict

    td = TensorDict({model.in_key: observation}, batch_size=observation.shape[:-2])
    out = model(td).get(model.out_key)
    return out[..., : out.shape[-1] // 2]


__all__ = ["SetActor", "SetEncoder", "SetEncoderConfig", "mean_action"]
