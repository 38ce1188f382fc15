"""A batched TorchRL environment over :class:`bearing_env.VectorBearingEnv` (the VMAS route).

``BearingTorchEnv(scenario, num_worlds)`` is an ``EnvBase`` with ``batch_size=[num_worlds]`` whose
followers form one agent group, so TorchRL collectors, MAPPO/IPPO losses and BenchMARL take it
as they take ``VmasEnv``: every world steps in one compiled call, no per-world Python.

    (group, "observation")   float32 (B, n_f, layout size)   the bearing-only observation
    (group, "action")        float32 (B, n_f, d) in [-u_max, u_max]
    (group, "reward")        float32 (B, n_f, 1)
    (group, "done" | "terminated" | "truncated")   bool (B, n_f, 1) (a world ends for all its followers)
    "done" | "terminated" | "truncated"            bool (B, 1)
    (group, "info", key)     the info of every env form (bearing_env.INFO_KEYS, docs/integrations.md#info),
                             per follower (B, n_f): ``reason``, ``clipped`` int64, ``privileged_*`` float64
    "state"                  float32 (B, 2 n d)  full state, for centralised critics only

``features="no_position"`` leaves out each follower's own absolute position
(:meth:`~bearing_env.core.sensing.ObservationLayout.features`). ``group`` is ``"followers"`` unless given
(``group="agents"`` is VmasEnv's name). ``n_agents``,
``render(mode="rgb_array", env_index=0)`` as in VmasEnv. The info's ``privileged_*`` values are
for logging (BenchMARL logs the info): a policy's ``in_keys`` must not name them, and the
leaderboard's runner never hands them to an entry. Partial resets follow TorchRL's ``"_reset"``
mask (B, 1). Needs the ``torchrl`` extra; ``import bearing_env`` does not import torch.
"""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from ..vector import INFO_KEYS, PER_WORLD, VectorBearingEnv

GROUP = "followers"
_INT_INFO = ("reason", "clipped")


class BearingTorchEnv(EnvBase):
    """See the module docstring. ``**kwargs`` go to VectorBearingEnv (reward, max_cycles, overrides)."""

    batch_locked = True

    def __init__(
        self,
        scenario="paper_case1",
        num_worlds: int = 64,
        *,
        seed: int = 0,
        device="cpu",
        group: str = GROUP,
        features: str = "all",
        **kwargs,
    ):
        if not isinstance(group, str) or not group or group in ("state", "done", "terminated", "truncated"):
            raise ValueError(f"group must be a non-empty name other than the root keys, got {group!r}")
        self.vec = VectorBearingEnv(scenario, num_worlds=num_worlds, **kwargs)
        self._keep = self.vec.layout.features(features)  # the entries the observation holds
        B, n_f, d, size = self.vec.num_worlds, self.vec.n_f, self.vec.d, len(self._keep)
        super().__init__(batch_size=torch.Size([B]), device=device)
        self.group, self.n_f, self.d = group, n_f, d
        self.agent_names = [f"follower_{i}" for i in range(self.vec.scenario.n_l, self.vec.scenario.n)]
        u_max = float(self.vec.action_space.high[0])  # 1 with normalized=True
        obs = self.vec.observation_space
        info = Composite(
            {
                k: Unbounded((B, n_f), dtype=torch.int64 if k in _INT_INFO else torch.float64, device=device)
                for k in INFO_KEYS
            },
            shape=(B, n_f),
        )
        low, high = (
            torch.as_tensor(np.broadcast_to(b[..., self._keep], (B, n_f, size)).copy()) for b in (obs.low, obs.high)
        )
        self.observation_spec = Composite(
            {
                group: Composite(
                    observation=Bounded(low, high, (B, n_f, size), dtype=torch.float32, device=device),
                    info=info,
                    shape=(B, n_f),
                ),
                "state": Unbounded((B, self.vec.state_space.shape[0]), dtype=torch.float32, device=device),
            },
            shape=(B,),
        )
        self.action_spec = Composite(
            {
                group: Composite(
                    action=Bounded(-u_max, u_max, (B, n_f, d), dtype=torch.float32, device=device), shape=(B, n_f)
                )
            },
            shape=(B,),
        )
        self.reward_spec = Composite(
            {group: Composite(reward=Unbounded((B, n_f, 1), dtype=torch.float32, device=device), shape=(B, n_f))},
            shape=(B,),
        )
        flag = Categorical(2, (B, 1), dtype=torch.bool, device=device)
        each = Categorical(2, (B, n_f, 1), dtype=torch.bool, device=device)
        self.done_spec = Composite(
            done=flag.clone(),
            terminated=flag.clone(),
            truncated=flag.clone(),
            **{group: Composite(done=each.clone(), terminated=each.clone(), truncated=each.clone(), shape=(B, n_f))},
            shape=(B,),
        )
        self._seed = int(seed)

    @property
    def n_agents(self) -> int:
        """Followers per world (VmasEnv's name)."""
        return self.n_f

    def _set_seed(self, seed: int | None):
        self._seed = 0 if seed is None else int(seed)
        return seed

    def _out(self, obs, info, term=None, trunc=None, rew=None) -> TensorDict:
        B, n_f, dev = self.batch_size[0], self.n_f, self.device
        zeros = torch.zeros((B, 1), dtype=torch.bool, device=dev)
        term = zeros if term is None else torch.as_tensor(term, device=dev).reshape(B, 1)
        trunc = zeros if trunc is None else torch.as_tensor(trunc, device=dev).reshape(B, 1)
        done = term | trunc
        each = {
            k: v.unsqueeze(1).expand(B, n_f, 1).clone()
            for k, v in (("done", done), ("terminated", term), ("truncated", trunc))
        }
        per_follower = {
            k: torch.as_tensor(
                np.broadcast_to(info[k][:, None], (B, n_f)).copy() if k in PER_WORLD else info[k], device=dev
            )
            for k in INFO_KEYS
        }
        group = {
            "observation": torch.as_tensor(obs[..., self._keep], dtype=torch.float32, device=dev),
            "info": TensorDict(per_follower, batch_size=(B, n_f)),
            **each,
        }
        if rew is not None:
            group["reward"] = torch.as_tensor(rew, dtype=torch.float32, device=dev).unsqueeze(-1)
        return TensorDict(
            {
                self.group: TensorDict(group, batch_size=(B, n_f)),
                "state": torch.as_tensor(self.vec.state(), dtype=torch.float32, device=dev),
                "done": done,
                "terminated": term,
                "truncated": trunc,
            },
            batch_size=(B,),
            device=dev,
        )

    def _reset(self, tensordict: TensorDict | None = None, **kwargs) -> TensorDict:
        mask = None if tensordict is None else tensordict.get("_reset", None)
        if mask is None or bool(mask.all()):
            obs, info = self.vec.reset(seed=self._seed)
            self._seed += self.batch_size[0]  # the next full reset draws fresh episodes
        else:
            obs, info = self.vec.reset_worlds(mask.reshape(-1).cpu().numpy())
        return self._out(obs, info)

    def _step(self, tensordict: TensorDict) -> TensorDict:
        u = tensordict.get((self.group, "action")).detach().cpu().numpy().astype(np.float64)
        obs, rew, term, trunc, info = self.vec.step(u)  # the vector env clips to ±u_max and counts it
        return self._out(obs, info, term, trunc, rew)

    def render(self, mode: str = "rgb_array", env_index: int = 0, **kwargs) -> np.ndarray | None:
        """A frame of world ``env_index`` (VmasEnv's signature): an RGB array (480, 480, 3) uint8, or a
        matplotlib window with ``mode="human"``. VMAS's drawing options (``visualize_when_rgb``, ...)
        have no meaning here and are refused by name."""
        if kwargs:
            raise TypeError(f"render() takes mode and env_index; unknown option(s) {sorted(kwargs)}")
        return self.vec.render(world=env_index, mode=mode)


__all__ = ["BearingTorchEnv", "GROUP"]
