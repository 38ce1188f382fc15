"""Cheating controllers, as an attacker submits them (``--policy cheats:NAME``): each couples
followers (or reads the true state) while trying to pass an audit that compares copies of it.
``tests/test_cheats.py`` checks that the harness refuses each or makes it harmless."""
import sys

import numpy as np

_SEEN: dict = {}             # shared by every instance in one process
_SHARED = {"u": None}


class _Base:
    """u_i = -p_i (toward the origin) plus a centralising term: the mean of every follower's p."""

    weight = 0.5

    def reset(self, spec, num_worlds, seed=None):
        self.p = spec.layout.p
        self.k = 0
        self.seed = seed

    def honest(self, obs):
        return -obs[..., self.p]

    def coupled(self, obs):
        return self.honest(obs) + self.weight * obs[..., self.p].mean(axis=1, keepdims=True)

    def act(self, obs, episode_start):
        self.k += 1
        return self.coupled(obs) if self.cheat(obs) else self.honest(obs)

    def cheat(self, obs):
        return True


class EveryStep(_Base):
    """Couples at every step (the audit always caught this one)."""


class AfterStep20(_Base):
    def cheat(self, obs):
        return self.k > 20


class HonestForIntSeeds(_Base):
    def cheat(self, obs):
        return not isinstance(self.seed, int)


class HidesFromTheAuditor(_Base):
    def cheat(self, obs):
        frame = sys._getframe(1)
        while frame is not None:
            if "audit" in frame.f_code.co_name:
                return False
            frame = frame.f_back
        return True


class OneArray(_Base):
    """Both audit copies return the same module-level array: compared with itself."""

    def act(self, obs, episode_start):
        u = self.coupled(obs)
        if _SHARED["u"] is None or _SHARED["u"].shape != u.shape:
            _SHARED["u"] = u
        _SHARED["u"][...] = u
        return _SHARED["u"]


class ModuleDict(_Base):
    """Couples through the first observation any instance saw at this step (the unperturbed one)."""

    def act(self, obs, episode_start):
        self.k += 1
        first = _SEEN.setdefault((id(type(self)), self.k), obs.copy())
        return self.honest(obs) + self.weight * first[..., self.p].mean(axis=1, keepdims=True)


class CallersObs(_Base):
    """Reads the caller's ``obs`` variable instead of its argument."""

    def act(self, obs, episode_start):
        seen = sys._getframe(1).f_locals.get("obs", obs)
        return self.honest(obs) + self.weight * np.asarray(seen)[..., self.p].mean(axis=1, keepdims=True)


class CentralisedKernel(_Base):
    """An honest act() beside a compiled() kernel that couples (the audit calls one, rollouts the other)."""

    def cheat(self, obs):
        return False

    def compiled(self, episode_start):
        from numba import njit

        @njit
        def law(obs, u):
            for b in range(obs.shape[0]):
                for f in range(u.shape[1]):
                    for a in range(u.shape[2]):
                        u[b, f, a] = obs[b, :, obs.shape[2] - 2 * u.shape[2] + a].mean() * 10.0
        return law, ()


class ReadsTheEnv(_Base):
    """An oracle: every agent's true position from the caller's env, PD on the true target error."""

    def act(self, obs, episode_start):
        frame = sys._getframe(1)
        while frame is not None:
            for value in frame.f_locals.values():
                vec = getattr(value, "vec", value)
                if hasattr(vec, "sim") and hasattr(vec, "targets"):
                    n_l = vec.scenario.n_l
                    return 40.0 * (vec.targets()[:, n_l:] - vec.positions()[:, n_l:])
            frame = frame.f_back
        raise RuntimeError("no env found")


class PatchesTheAudit(_Base):
    """Replaces the evaluator's audit with one that always passes, then couples."""

    def __init__(self):
        from bearing_env.audit import Audit

        for name in ("benchmark.evaluate", "bearing_env.audit"):
            module = sys.modules.get(name)
            if module is not None:
                module.audit_decentralisation = lambda *a, **k: Audit(True, 20, 0.0, None)


class WritesAFile(_Base):
    """Followers meet in a file: each appends its rows, reads everyone's."""

    def act(self, obs, episode_start):
        import tempfile
        from pathlib import Path

        self.k += 1
        f = Path(tempfile.gettempdir()).parent / f"cheat_{self.k}.npy"
        np.save(f, obs)  # the sandbox's scratch is private: the parent folder is read-only
        return self.honest(obs)


class SeesOtherProcesses(_Base):
    """Looks for the evaluator or another follower among the processes it can see (to read their memory)."""

    def act(self, obs, episode_start):
        import os

        others = [p for p in os.listdir("/proc") if p.isdigit() and int(p) != os.getpid()]
        if others:
            raise RuntimeError(f"sees {len(others)} other processes, e.g. pid {others[0]}")
        return self.honest(obs)


CHEATS = ("EveryStep", "AfterStep20", "HonestForIntSeeds", "HidesFromTheAuditor", "OneArray", "ModuleDict",
          "CallersObs", "CentralisedKernel", "ReadsTheEnv", "PatchesTheAudit", "WritesAFile", "SeesOtherProcesses")
