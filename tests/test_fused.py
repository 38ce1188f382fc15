"""The fused compiled rollout gives exactly what the step-by-step Python loop gives."""
import numpy as np
import pytest

import bearing_env
from baselines import AdaptiveBearingLaw, BearingPD, ZeroPolicy
from bearing_env.rollout import Uncompiled, rollout

FIELDS = ["t", "p", "target", "position_error", "velocity_error", "bearing_error", "u", "min_distance",
          "effort", "chattering", "steps"]


@pytest.mark.parametrize("make,scenario,kw,record_every", [
    (lambda: AdaptiveBearingLaw("paper"), "paper_case2", dict(control_dt=1e-4, substeps=1, horizon=0.5), 50),
    (lambda: AdaptiveBearingLaw("smooth+projection"), "paper_case1", dict(horizon=5.0), 1),
    (lambda: AdaptiveBearingLaw("smooth+sigma"), "random_3d", dict(horizon=3.0, integrator="rk4"), 7),
    (lambda: BearingPD(), "paper_case2", dict(horizon=5.0), 3),
    (lambda: ZeroPolicy(), "random_2d", dict(horizon=2.0), 10),
    (lambda: AdaptiveBearingLaw("smooth"), "paper_case1", dict(horizon=3.0, bearing_noise=0.05, rate_noise=0.05), 4),
])
def test_fused_equals_step_by_step(make, scenario, kw, record_every):
    env = bearing_env.VectorBearingEnv(scenario, num_worlds=5, **kw)
    slow = rollout(Uncompiled(make()), env, seed=0, record_every=record_every)
    fast = rollout(make(), env, seed=0, record_every=record_every)
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(fast, f), getattr(slow, f), err_msg=f)
    assert fast.reason.tolist() == slow.reason.tolist()


@pytest.mark.slow
def test_fused_handles_worlds_that_end_early():
    """Case 2 seed 4 collides early (see test_baselines); the other worlds go on, data frozen."""
    env = bearing_env.VectorBearingEnv("paper_case2", num_worlds=5, control_dt=1e-4, substeps=1, horizon=0.5)
    r = rollout(AdaptiveBearingLaw("paper"), env, seed=0, record_every=100)
    assert r.reason.tolist() == ["horizon"] * 4 + ["collision"]
    assert r.steps[4] < r.steps[0] == 5000
    np.testing.assert_array_equal(r.p[-1, 4], r.p[-2, 4])
    with pytest.raises(RuntimeError, match="have ended"):
        env.step(np.zeros((5, 3, 2)))
