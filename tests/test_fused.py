"""The fused compiled rollout gives exactly what the step-by-step Python loop gives."""

import os
import subprocess
import sys

import numba
import numpy as np
import pytest

import bearing_env
from baselines import AdaptiveBearingLaw, BearingPD, ZeroPolicy
from bearing_env.core.step import env_step
from bearing_env.rollout import Uncompiled, rollout

FIELDS = [
    "t",
    "p",
    "target",
    "position_error",
    "velocity_error",
    "bearing_error",
    "u",
    "min_distance",
    "effort",
    "chattering",
    "steps",
]


@pytest.mark.parametrize(
    "make,scenario,kw,record_every",
    [
        (lambda: AdaptiveBearingLaw("paper"), "paper_case2", dict(control_dt=1e-4, substeps=1, horizon=0.5), 50),
        (lambda: AdaptiveBearingLaw("smooth+projection"), "paper_case1", dict(horizon=5.0), 1),
        (lambda: AdaptiveBearingLaw("smooth+sigma"), "random_3d", dict(horizon=3.0, integrator="rk4"), 7),
        (lambda: BearingPD(), "paper_case2", dict(horizon=5.0), 3),
        (lambda: ZeroPolicy(), "random_2d", dict(horizon=2.0), 10),
        (
            lambda: AdaptiveBearingLaw("smooth"),
            "paper_case1",
            dict(horizon=3.0, bearing_noise=0.05, rate_noise=0.05),
            4,
        ),
    ],
)
def test_fused_equals_step_by_step(make, scenario, kw, record_every):
    env = bearing_env.VectorBearingEnv(scenario, num_worlds=5, **kw)
    slow = rollout(Uncompiled(make()), env, seed=0, record_every=record_every)
    fast = rollout(make(), env, seed=0, record_every=record_every)
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(fast, f), getattr(slow, f), err_msg=f)
    assert fast.reason.tolist() == slow.reason.tolist()


@pytest.mark.slow
def test_fused_handles_worlds_that_end_early():
    """Case 2 seed 32 collides after 0.1 s (a start found by scanning seeds 0-39); the other worlds
    go on, its data frozen."""
    env = bearing_env.VectorBearingEnv("paper_case2", num_worlds=5, control_dt=1e-4, substeps=1, horizon=0.5)
    r = rollout(AdaptiveBearingLaw("paper"), env, seed=[0, 1, 2, 3, 32], record_every=100)
    assert r.reason.tolist() == ["horizon"] * 4 + ["collision"]
    assert r.steps[4] < r.steps[0] == 5000
    np.testing.assert_array_equal(r.p[-1, 4], r.p[-2, 4])
    with pytest.raises(RuntimeError, match="have ended"):
        env.step(np.zeros((5, 3, 2)))


class _Halving:
    """A compiled policy whose law has no cached driver: the generic fused loop runs it."""

    def reset(self, spec, num_worlds, seed=None):
        self.u = np.zeros((num_worlds, spec.n_f, spec.d))

    def act(self, obs, episode_start):
        _halving_law(obs, self.u)
        return self.u.copy()

    def compiled(self, episode_start):
        return _halving_law, ()


@numba.njit
def _halving_law(obs, u):
    u[:] = -0.5 * obs[:, :, -u.shape[2] :]  # damp the own velocity


def test_a_law_without_a_driver_runs_in_the_generic_loop():
    assert getattr(_Halving(), "rollout_driver", None) is None
    env = bearing_env.VectorBearingEnv("paper_case1", num_worlds=3, horizon=1.0)
    slow = rollout(Uncompiled(_Halving()), env, seed=0, record_every=5)
    fast = rollout(_Halving(), env, seed=0, record_every=5)
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(fast, f), getattr(slow, f), err_msg=f)


_FRESH = """
import numpy as np, bearing_env
from baselines import AdaptiveBearingLaw, BearingPID, ZeroPolicy
from bearing_env.core.step import account_step, env_step, env_step_parallel
from bearing_env.rollout import Uncompiled, rollout
policies = (AdaptiveBearingLaw("sampled"), BearingPID(), ZeroPolicy())
for policy in policies:
    rollout(policy, bearing_env.VectorBearingEnv("random_3d"), seed=0, max_steps=3)
rollout(Uncompiled(ZeroPolicy()), bearing_env.VectorBearingEnv("random_3d"), seed=0, max_steps=3)
par = bearing_env.parallel_env()
par.reset(seed=0)
par.step({a: np.zeros(2) for a in par.agents})
vec = bearing_env.VectorBearingEnv("paper_case1", num_worlds=64)
vec.reset(seed=0)
vec.step(np.zeros((64, 3, 2)))
for f in [*(p.rollout_driver for p in policies), account_step, env_step, env_step_parallel]:
    print(f.__name__, sum(f.stats.cache_misses.values()))
"""


@pytest.mark.integration  # a fresh process
def test_fresh_processes_load_every_kernel_from_the_cache():
    """The fused drivers and step kernels are cacheable (no function passed as a value): a second
    fresh process compiles nothing (the first may, if the cache is cold)."""
    for _ in range(2):
        p = subprocess.run([sys.executable, "-c", _FRESH], capture_output=True, text=True, timeout=600)
        assert p.returncode == 0, p.stderr[-3000:]
    misses = dict(line.split() for line in p.stdout.split("\n") if line)
    assert set(misses) >= {
        "adaptive_rollout",
        "pid_rollout",
        "zero_rollout",
        "account_step",
        "env_step",
        "env_step_parallel",
    }
    assert all(v == "0" for v in misses.values()), misses


_BESIDE = """
import numpy as np, bearing_env
from baselines import ZeroPolicy
from baselines.pd import zero_rollout
from bearing_env.rollout import rollout
rollout(ZeroPolicy(), bearing_env.VectorBearingEnv("paper_case1"), seed=0, max_steps=3)
print(sum(zero_rollout.stats.cache_misses.values()))
"""


@pytest.mark.slow
@pytest.mark.alone  # three cold compiles in a row
def test_drivers_compiled_beside_a_cached_parallel_step_load_in_a_third_process(tmp_path):
    """The sequence that once wrote a broken driver (a segfault at the next load): one process caches
    the parallel step, a second compiles and caches a driver, a third loads and runs it."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    first = (
        "import numpy as np, bearing_env; e = bearing_env.VectorBearingEnv('paper_case1', num_worlds=64); "
        "e.reset(seed=0); e.step(np.zeros((64, 3, 2)))"
    )
    out = []
    for code in (first, _BESIDE, _BESIDE):
        p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600)
        assert p.returncode == 0, (code[:60], p.returncode, p.stderr[-3000:])
        out.append(p.stdout.strip())
    assert out == ["", "1", "0"]  # compiled by the second process, loaded by the third


def test_every_registered_scenario_gives_the_kernels_one_signature():
    """`bearing warmup` compiles the step for paper_case1's argument types; every registered scenario
    (2-D and 3-D, files, generated formations), and one whose arrays arrive read-only (as Ray's
    zero-copy unpickling delivers them to its workers), must give the same types, or its first
    episode in a fresh process recompiles."""
    from bearing_env.registry import SCENARIOS

    def signature(name):
        env = bearing_env.VectorBearingEnv(name, num_worlds=2)
        args = (
            ~env.done,
            np.zeros((2, env.n_f, env.d)),
            env.sim.state(),
            env._phys,
            env._sens,
            env._task,
            env._out,
            env._work,
        )
        return tuple(str(env_step.typeof_pyval(a)) for a in args)

    reference = signature("paper_case1")
    for r in SCENARIOS.query():
        assert signature(r.name) == reference, r.name
    case1 = bearing_env.make_scenario("paper_case1")
    frozen = np.array(case1.p_star_array)
    frozen.setflags(write=False)
    case1.__dict__["p_star_array"] = frozen  # the cached property, as a Ray worker unpickles it
    assert signature(case1) == reference
