"""A batched TorchRL environment over :class:`bearing_env.VectorBearingEnv` (the VMAS route).

``BearingTorchEnv(scenario, num_worlds)`` is an ``EnvBase`` with ``batch_size=[num_worlds]`` whose
followers form one agent group, so TorchRL collectors, MAPPO/IPPO losses and BenchMARL take it
as they take VMAS: every world steps in one compiled call, no per-world Python.

    ("followers", "observation")  float32 (B, n_f, layout size)   the bearing-only observation
    ("followers", "action")       float32 (B, n_f, d) in [-u_max, u_max]
    ("followers", "reward")       float32 (B, n_f, 1)
    "done" / "terminated" / "truncated"   bool (B, 1) (a world ends for all its followers)
    "state"                       float32 (B, 2 n d)  full state, for centralised critics only

Diagnostics a policy must not see (true errors) are not in the tensordict at all; they stay in
``env.vec.diagnostics()``. Partial resets follow TorchRL's ``"_reset"`` mask (B, 1). Needs the
``torchrl`` extra; ``import bearing_env`` does not import torch.
"""
from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from ..vector import VectorBearingEnv

GROUP = "followers"


class BearingTorchEnv(EnvBase):
    """See the module docstring. ``**kwargs`` go to VectorBearingEnv (reward, max_cycles, overrides)."""

    batch_locked = True

    def __init__(self, scenario="paper_case1", num_worlds: int = 64, *, seed: int = 0, device="cpu", **kwargs):
        self.vec = VectorBearingEnv(scenario, num_worlds=num_worlds, **kwargs)
        B, n_f, d, size = self.vec.num_worlds, self.vec.n_f, self.vec.d, self.vec.layout.size
        super().__init__(batch_size=torch.Size([B]), device=device)
        self.n_f, self.d = n_f, d
        u_max = float(self.vec.scenario.u_max)
        obs = self.vec.observation_space
        self.observation_spec = Composite(
            {GROUP: Composite(observation=Bounded(torch.as_tensor(np.broadcast_to(obs.low, (B, n_f, size)).copy()),
                                                  torch.as_tensor(np.broadcast_to(obs.high, (B, n_f, size)).copy()),
                                                  (B, n_f, size), dtype=torch.float32, device=device),
                              shape=(B, n_f)),
             "state": Unbounded((B, self.vec.state_space.shape[0]), dtype=torch.float32, device=device)},
            shape=(B,))
        self.action_spec = Composite(
            {GROUP: Composite(action=Bounded(-u_max, u_max, (B, n_f, d), dtype=torch.float32, device=device),
                              shape=(B, n_f))}, shape=(B,))
        self.reward_spec = Composite(
            {GROUP: Composite(reward=Unbounded((B, n_f, 1), dtype=torch.float32, device=device), shape=(B, n_f))},
            shape=(B,))
        flag = Categorical(2, (B, 1), dtype=torch.bool, device=device)
        self.done_spec = Composite(done=flag.clone(), terminated=flag.clone(), truncated=flag.clone(), shape=(B,))
        self._seed = int(seed)

    def _set_seed(self, seed: int | None):
        self._seed = 0 if seed is None else int(seed)
        return seed

    def _out(self, obs, term=None, trunc=None, rew=None) -> TensorDict:
        B = self.batch_size[0]
        zeros = torch.zeros((B, 1), dtype=torch.bool, device=self.device)
        term = zeros if term is None else torch.as_tensor(term, device=self.device).reshape(B, 1)
        trunc = zeros if trunc is None else torch.as_tensor(trunc, device=self.device).reshape(B, 1)
        group = {"observation": torch.as_tensor(obs, dtype=torch.float32, device=self.device)}
        if rew is not None:
            group["reward"] = torch.as_tensor(rew, dtype=torch.float32, device=self.device).unsqueeze(-1)
        return TensorDict({GROUP: TensorDict(group, batch_size=(B, self.n_f)),
                           "state": torch.as_tensor(self.vec.state(), dtype=torch.float32, device=self.device),
                           "done": term | trunc, "terminated": term, "truncated": trunc}, batch_size=(B,),
                          device=self.device)

    def _reset(self, tensordict: TensorDict | None = None, **kwargs) -> TensorDict:
        mask = None if tensordict is None else tensordict.get("_reset", None)
        if mask is None or bool(mask.all()):
            obs, _ = self.vec.reset(seed=self._seed)
            self._seed += self.batch_size[0]  # the next full reset draws fresh episodes
        else:
            obs, _ = self.vec.reset_worlds(mask.reshape(-1).cpu().numpy())
        return self._out(obs)

    def _step(self, tensordict: TensorDict) -> TensorDict:
        u = tensordict.get((GROUP, "action")).detach().cpu().numpy().astype(np.float64)
        obs, rew, term, trunc, _ = self.vec.step(np.clip(u, -self.vec.scenario.u_max, self.vec.scenario.u_max))
        return self._out(obs, term, trunc, rew)


__all__ = ["BearingTorchEnv", "GROUP"]
