"""Plumbing shared by the compiled baselines: memory allocation at reset, and ``act`` as one call
of the kernel that ``compiled(episode_start)`` returns (the same kernel the env's compiled loop runs).

A compiled baseline names its kernel ``law`` and that kernel's fused rollout ``rollout_driver``: a
module-level ``@njit(cache=True)`` function whose body is ``return fused_rollout(law, env_step,
args)``, which ``rollout`` hands to the env's compiled loop. It is written out once per law because
numba's on-disk cache serves no function made by a factory (a closure over the law misses the cache
in every process), and a law without one compiles the generic loop once per process."""

from __future__ import annotations

import numpy as np

from bearing_env.policy import PolicySpec, check_episode_start, check_observation


class CompiledPolicy:
    """Subclasses define ``compiled(episode_start) -> (kernel, args)`` with ``kernel(obs, u, *args)``
    one control step, and allocate their memory in ``reset_memory``."""

    spec: PolicySpec | None = None
    by_dimension: dict | None = None  # {d: a policy of this class with d-D gains}: applied at reset (tuned entries)
    law = None  # the compiled kernel law(obs, u, *args): warmup compiles each once
    rollout_driver = None  # its cached fused rollout, staticmethod(driver)

    def reset(self, spec: PolicySpec, num_worlds: int, seed: int | None = None) -> None:
        if self.by_dimension:  # gains tuned per dimension (baselines.tuned_dimensions): this scenario's
            if spec.d not in self.by_dimension:
                raise ValueError(
                    f"{self.name}: gains tuned for {sorted(self.by_dimension)}-D formations only, not {spec.d}-D"
                )
            self.__dict__.update(vars(self.by_dimension[spec.d]))
        self.spec = spec
        self._u = np.zeros((num_worlds, spec.n_f, spec.d))
        self.reset_memory(spec, num_worlds)

    def reset_memory(self, spec: PolicySpec, num_worlds: int) -> None:
        """Allocate the policy's memory (none for memoryless laws)."""

    def act(self, obs: np.ndarray, episode_start: np.ndarray) -> np.ndarray:
        if self.spec is None:
            raise RuntimeError("call reset(spec, num_worlds) before act()")
        obs = check_observation(obs, self.spec, self._u.shape[0])
        fn, args = self.compiled(check_episode_start(episode_start, self._u.shape[0]))
        fn(obs, self._u, *args)
        return self._u.copy()

    def compiled(self, episode_start: np.ndarray):
        raise NotImplementedError
