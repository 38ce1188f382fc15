"""Lemma 2 / Theorem 1 certificates reproduce the paper and hold along a simulated run."""

import numpy as np
import pytest

import bearing_env
from baselines import AdaptiveBearingLaw
from bearing_env.certify import certify, lambda_min_Bff_along, s_along
from bearing_env.rollout import rollout


def test_reproduces_the_paper_case1():
    c = certify("paper_case1", 0.93)
    assert c.lambda_min_Bff == pytest.approx(0.99950, abs=1e-5)
    assert c.lambda_lower == pytest.approx(0.06548, abs=1e-5)  # paper: 0.065
    assert c.V_bar == pytest.approx(2.12926, abs=1e-5)  # paper: 2.13
    assert c.V0 == pytest.approx(1.30871, abs=1e-5)  # paper: 1.31
    assert c.V0_bearing == pytest.approx(1.24926, abs=1e-5)
    assert c.V0_parameter == pytest.approx(0.05945, abs=1e-5)
    assert c.s0 == pytest.approx(0.2484, abs=1e-4)
    assert c.mu_bar == pytest.approx(0.981, abs=1e-3)
    assert c.holds


def test_mu_bar_is_where_lambda_lower_crosses_zero():
    c = certify("paper_case1", 0.93)
    assert certify("paper_case1", c.mu_bar * 0.999).lambda_lower > 0
    assert certify("paper_case1", c.mu_bar * 1.001).lambda_lower < 0


def test_fails_honestly_outside_the_region():
    c = certify("paper_case2", 0.93, seed=0)  # starts up to 4 m off: outside Ω_c
    assert not c.conditions["V0_below_Vbar"] and not c.holds
    assert "| NO |" in c.table()
    c = certify("paper_case1", 0.93, gains=bearing_env.certify.Gains(beta=0.001))
    assert not c.conditions["beta"]


@pytest.mark.parametrize("name", ["random_2d", "random_3d"])
def test_works_for_generated_scenarios(name):
    s = bearing_env.make_scenario(name)
    c = certify(s, 0.1, p_f=s.p_star_array[s.n_l :] + 0.01)
    assert c.lambda_min_Bff > 0 and 0 < c.mu_bar and np.isfinite(c.V0)
    assert c.conditions["initial_in_Omega"]


@pytest.mark.parametrize("mu", [-1.0, 0.0, 2.5, 1e308, float("nan")])
def test_bad_mu(mu):
    with pytest.raises(ValueError, match=r"mu .* must be in \(0, 2\]"):
        certify("paper_case1", mu)


def test_certificate_holds_along_case1():
    """While the certificate holds, s(t) < μ² and λ_min(B_ff(t)) ≥ λ̲(μ) (Lemma 2, Theorem 1)."""
    mu = 0.93
    c = certify("paper_case1", mu)
    env = bearing_env.VectorBearingEnv("paper_case1", horizon=30.0)
    r = rollout(AdaptiveBearingLaw("smooth+projection"), env, seed=0, record_every=5)
    p, target = r.p[:, 0], r.target[:, 0]
    s_t = s_along(env.scenario, p, target)
    assert s_t[0] == pytest.approx(c.s0)
    assert np.all(s_t < mu**2)
    assert np.all(lambda_min_Bff_along(env.scenario, p) >= c.lambda_lower)


def test_the_certificate_reads_true_for_every_case(capsys):
    """The README's own example (a file scenario with constant-velocity leaders, μ above μ̄): no row
    claims `0 > inf … yes`; γ and β say δ_a = 0 asks nothing of them; the CLI says at which μ the
    theorem fails and that the certified share is at the best μ below μ̄. With accelerating leaders
    and λ̲(μ) ≤ 0 the γ row is n/a, not a requirement of inf."""
    from bearing_env.certify import certify as cert
    from benchmark.cli import main

    assert main(["certify", "--scenario", "examples/my_formation.toml"]) == 0
    out = capsys.readouterr().out
    assert "inf" not in out and "δ_a = 0 (the leaders do not accelerate)" in out
    assert "does NOT hold (the rows marked NO) at mu = 0.93" in out
    assert "each start at the best mu below mu_bar = " in out
    table = cert("paper_case1", 1.9).table()  # the paper's Case 1 (accelerating leaders) far above μ̄
    gamma_row = next(line for line in table.splitlines() if line.startswith("| γ"))
    assert gamma_row.endswith("no bound while λ̲(μ) ≤ 0 | n/a |") and "inf" not in table
