"""Plumbing shared by the compiled baselines: memory allocation at reset, and ``act`` as one call
of the kernel that ``compiled(episode_start)`` returns (the same kernel the env's compiled loop runs)."""
from __future__ import annotations

import numpy as np

from bearing_env.policy import PolicySpec, check_observation


class CompiledPolicy:
    """Subclasses define ``compiled(episode_start) -> (kernel, args)`` with ``kernel(obs, u, *args)``
    one control step, and allocate their memory in ``reset_memory``."""

    spec: PolicySpec | None = None

    def reset(self, spec: PolicySpec, num_worlds: int, seed: int | None = None) -> None:
        self.spec = spec
        self._u = np.zeros((num_worlds, spec.n_f, spec.d))
        self.reset_memory(spec, num_worlds)

    def reset_memory(self, spec: PolicySpec, num_worlds: int) -> None:
        """Allocate the policy's memory (none for memoryless laws)."""

    def act(self, obs: np.ndarray, episode_start: np.ndarray) -> np.ndarray:
        if self.spec is None:
            raise RuntimeError("call reset(spec, num_worlds) before act()")
        obs = check_observation(obs, self.spec, self._u.shape[0])
        fn, args = self.compiled(episode_start)
        fn(obs, self._u, *args)
        return self._u.copy()

    def compiled(self, episode_start: np.ndarray):
        raise NotImplementedError
