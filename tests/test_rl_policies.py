"""The RL entries' building blocks: the set encoder, the residual map, the multi-scenario VecEnv,
action repeat, and checkpoints that refuse a layout they cannot read."""

from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from gymnasium import spaces  # noqa: E402
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import bearing_env  # noqa: E402
from agents.checkpoint import RLPolicy  # noqa: E402
from agents.features import ActionMap, BearingSetExtractor, gate, plain_features  # noqa: E402
from agents.train import Trainer  # noqa: E402
from agents.vec_env import FollowerVecEnv  # noqa: E402
from baselines import make_baseline  # noqa: E402
from bearing_env.core.sensing import ObservationLayout  # noqa: E402
from bearing_env.policy import spec_of  # noqa: E402
from bearing_env.rollout import Uncompiled, rollout  # noqa: E402

D2 = 2
CHECKPOINTS = Path(__file__).resolve().parent.parent / "agents" / "checkpoints"
SHIPPED = sorted(
    p.name
    for p in CHECKPOINTS.iterdir()  # what make train ships (make train-marl: .pt, tests/test_marl)
    if (p / "manifest.json").exists() and any(p.glob("*.zip"))
)


def _observations(rng, n, D, d, degree):
    """n observations (no position) with ``degree`` real slots first, the rest padding."""
    lay = ObservationLayout(D, d)
    obs = np.zeros((n, lay.size))
    for k in range(degree):
        sl = lay.slot(k)
        g = rng.normal(size=(n, d))
        gs = rng.normal(size=(n, d))
        obs[:, sl] = np.concatenate(
            [
                np.ones((n, 1)),
                g / np.linalg.norm(g, axis=1, keepdims=True),
                rng.normal(scale=0.3, size=(n, d)),
                gs / np.linalg.norm(gs, axis=1, keepdims=True),
            ],
            1,
        )
    obs[:, lay.v] = rng.normal(size=(n, d))
    return lay, obs[:, lay.features("no_position")]


def _case(seed, d, degree, D=6, integral=False):
    """A random generator, an extractor for d and 4 observations with ``degree`` of D slots real (then
    z_i with ``integral``)."""
    torch.manual_seed(0)
    n = len(ObservationLayout(D, d).features("no_position")) + (d if integral else 0)
    rng = np.random.default_rng(seed)
    lay, obs = _observations(rng, 4, D, d, degree)
    if integral:
        obs = np.concatenate([obs, rng.normal(size=(4, d))], 1)
    return rng, BearingSetExtractor(spaces.Box(-np.inf, np.inf, (n,), np.float32), d=d, integral=integral), lay, obs


def _features(ex, x):
    return ex(torch.as_tensor(x, dtype=torch.float32)).detach().numpy()


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([2, 3]), st.integers(1, 6))
def test_set_features_are_permutation_invariant(seed, d, degree):
    rng, ex, lay, x = _case(seed, d, degree)
    perm = rng.permutation(6)  # padded slots move too: only the set of real slots matters
    slots = x[:, : 6 * lay.slot_size].reshape(4, 6, lay.slot_size)[:, perm].reshape(4, -1)
    y = np.concatenate([slots, x[:, 6 * lay.slot_size :]], 1)
    np.testing.assert_allclose(_features(ex, x), _features(ex, y), rtol=1e-5, atol=1e-6)


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([2, 3]), st.integers(0, 6), st.integers(1, 5), st.booleans())
def test_the_set_encoder_computes_its_formula(seed, d, degree, formations, integral):
    """The encoder skips padded slots, computes φ(0, 0, g*) once per distinct g* and ρ(0, v)'s first
    layer on v alone: its features and their gradients equal the formula's computed in full (float64),
    with g* repeated across rows as in a batch from few formations; z_i, if read, is a feature as is."""
    rng, ex, lay, x = _case(seed, d, degree, integral=integral)
    x = np.repeat(x, 8, axis=0)
    x[:, -d:] = rng.normal(size=(len(x), d))  # v or z (the last d entries once the position is dropped)
    for k in range(degree):
        sl = lay.slot(k)
        x[:, sl.stop - d : sl.stop] = x[rng.integers(0, formations, len(x)), sl.stop - d : sl.stop]
        x[::3, sl.start] = 0.0  # some rows have fewer real slots
    ex = ex.double()
    obs = torch.as_tensor(x)
    got, want = ex(obs), plain_features(ex, obs)
    torch.testing.assert_close(got, want, rtol=1e-12, atol=1e-12)
    if integral:
        assert torch.equal(got[:, 2 * d : 3 * d], obs[:, -d:])
    grads = [torch.autograd.grad(f.square().sum(), list(ex.parameters())) for f in (ex(obs), plain_features(ex, obs))]
    for a, b in zip(*grads):
        torch.testing.assert_close(a, b, rtol=1e-10, atol=1e-12)


@settings(max_examples=50, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.sampled_from([0.0, -0.0, 1.0, -1.0, 0.5, 2.0]),
            st.sampled_from([0.0, 1.0, -3.0]),
            st.sampled_from([0.25, -0.25]),
        ),
        min_size=0,
        max_size=40,
    ),
    st.sampled_from([2, 3]),
)
def test_distinct_rows_is_unique_with_its_inverse(rows, d):
    from agents.features import _distinct_rows

    x = torch.tensor([r[:d] for r in rows], dtype=torch.float32).reshape(len(rows), d)
    distinct, which = _distinct_rows(x)
    want, want_which = torch.unique(x, dim=0, return_inverse=True)
    assert torch.equal(distinct, want) and torch.equal(which, want_which)
    assert torch.equal(distinct[which], x)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([2, 3]), st.integers(0, 4))
def test_a_padded_slot_cannot_move_the_features(seed, d, degree):
    """Whatever a slot with mask 0 holds, even values no sensor emits, the output is bit-identical;
    and the encoder reads any number of slots (2 real ones in 3 slots or in 6)."""
    rng, ex, lay, x = _case(seed, d, degree)
    junk = x.copy()
    for k in range(degree, 6):
        sl = lay.slot(k)
        junk[:, sl.start + 1 : sl.stop] = rng.choice([1e6, -1e6, 3.0, np.nan], size=(4, lay.slot_size - 1))
    a = _features(ex, x)
    np.testing.assert_array_equal(_features(ex, junk), a)
    if degree <= 3:
        short = np.concatenate([x[:, : 3 * lay.slot_size], x[:, 6 * lay.slot_size :]], 1)
        np.testing.assert_array_equal(_features(ex, short), a)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([2, 3]), st.integers(1, 6))
def test_zero_bearing_error_and_rate_give_zero_features(seed, d, degree):
    _, ex, lay, x = _case(seed, d, degree)
    for k in range(degree):  # g = g*, ġ = 0; velocity and g* arbitrary
        sl = lay.slot(k)
        x[:, sl.start + 1 : sl.start + 1 + d] = x[:, sl.start + 1 + 2 * d : sl.stop]
        x[:, sl.start + 1 + d : sl.start + 1 + 2 * d] = 0.0
    assert not _features(ex, x).any()


def _deepsets(scenario, out, **kw):
    return Trainer(
        "ppo",
        scenario,
        num_worlds=2,
        horizon=1.0,
        normalize=False,
        features="no_position",
        policy="deepsets",
        out=out,
        action_scale=20.0,
        n_steps=8,
        **kw,
    )


def test_the_set_policy_represents_bearing_pd_exactly(tmp_path):
    """A linear action layer [k_p/scale I, k_v/scale I, 0] with zero bias is the bearing PD law."""
    tr = _deepsets("paper_case2", out=tmp_path)
    k_p, k_v, scale = 3.0, 1.5, 20.0
    net = tr.model.policy.action_net
    with torch.no_grad():
        net.weight.zero_()
        net.bias.zero_()
        net.weight[:, :D2] = torch.eye(D2) * k_p / scale
        net.weight[:, D2 : 2 * D2] = torch.eye(D2) * k_v / scale
    env = bearing_env.VectorBearingEnv("paper_case2", num_worlds=3, horizon=1.0)
    a, b = (rollout(p, env, seed=[4, 5, 6]) for p in (tr.policy(), make_baseline("pd", k_p=k_p, k_v=k_v)))
    assert np.abs(a.u).max() < scale  # no clipping: the comparison is of the laws
    np.testing.assert_allclose(a.u, b.u, rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(a.position_error, b.position_error, rtol=1e-3, atol=1e-5)


def test_the_integral_memory_makes_the_set_policy_the_bearing_pid_law(tmp_path):
    """With the integral (eq. integral), the action layer [k_p/scale I, k_v/scale I, k_i/scale I, 0] is
    baselines.pid's law step for step (z read before it integrates, as ξ), in the compiled loop (z kept in
    the kernel's buffers) as on torch."""
    tr = _deepsets("paper_case2", out=tmp_path, integral=True)
    k_p, k_v, k_i, scale = 3.0, 1.5, 4.0, 20.0
    net = tr.model.policy.action_net
    with torch.no_grad():
        net.weight.zero_()
        net.bias.zero_()
        for k, gain in enumerate((k_p, k_v, k_i)):
            net.weight[:, k * D2 : (k + 1) * D2] = torch.eye(D2) * gain / scale
    policy = tr.policy()
    assert policy.compiled is not None and tr.config["integral"]
    env = bearing_env.VectorBearingEnv("paper_case2", num_worlds=3, horizon=2.0)
    a, b = (
        rollout(p, env, seed=[4, 5, 6]) for p in (policy, make_baseline("pid", k_p=k_p, k_v=k_v, k_i=k_i, windup=1e9))
    )
    assert np.abs(a.u).max() < scale
    np.testing.assert_allclose(a.u, b.u, rtol=1e-4, atol=1e-4)
    tr.save(tmp_path / "best.zip")
    loaded = RLPolicy.load(tmp_path / "best.zip")
    np.testing.assert_allclose(rollout(loaded, env, seed=[4, 5, 6]).u, a.u, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("mode", [True, "gated"])
def test_the_compiled_memory_is_the_torch_memory_and_restarts_with_its_world(tmp_path, mode):
    """A set policy with the memory (eq. integral / gated integral) in the compiled kernel acts as on torch
    (agents.memory.BearingIntegral): with a strong weight on z_i, the forces agree step by step, and a
    world that restarts mid-way starts with an empty memory in both while the others keep theirs."""
    from bearing_env.policy import spec_of

    tr = _deepsets("paper_case2", out=tmp_path, integral=mode, decision_period=0.05)
    with torch.no_grad():
        tr.model.policy.action_net.weight[:, 2 * D2 : 3 * D2] = torch.eye(D2) * 0.5
    tr.save(tmp_path / "best.zip")
    forms = [RLPolicy.load(tmp_path / "best.zip") for _ in range(2)]
    forms[1].__dict__.update(network_kernel=None, _law=None)  # torch and the step-by-step loop
    assert forms[0].compiled is not None and forms[1].compiled is None
    env = bearing_env.VectorBearingEnv("paper_case2", num_worlds=3, horizon=4.0)
    for p in forms:
        p.reset(spec_of(env), 3, [4, 5, 6])
    obs, _ = env.reset(seed=[4, 5, 6])
    rng = np.random.default_rng(0)
    for k in range(200):
        start = np.array([k == 0, k in (0, 137), k == 0])
        u = [p.act(obs, start) for p in forms]
        np.testing.assert_allclose(u[0], u[1], rtol=1e-5, atol=1e-5)
        obs, _, term, trunc, info = env.step(u[0] + rng.normal(0, 1, u[0].shape))
        assert not (term | trunc).any(), info["reason"]
    z = forms[0]._net.z.reshape(3, -1, D2)
    np.testing.assert_allclose(z, forms[1]._integral.z, rtol=1e-9, atol=1e-12)
    assert np.abs(z).max() > 1e-3


@pytest.mark.parametrize("mode", [True, "gated"])
def test_the_training_env_keeps_each_followers_integral_across_episode_ends(mode):
    """The VecEnv's last d entries are z: the decision period times the summed bearing errors of the
    follower's earlier decisions in this episode (eq. integral; gated: ε s/(ε² + ‖s‖²), eq. gated integral),
    terminal observation included; 0 after a restart."""
    from agents.memory import GATE_EPS, error_sum

    venv = FollowerVecEnv("paper_case2", num_worlds=2, decision_period=0.05, features="no_position", integral=mode)
    venv.parts[0].set_max_cycles(12)  # the episode ends inside the third decision
    venv.seed(0)
    obs = venv.reset()
    lay, dt = venv.layout, 0.05
    full = np.zeros((len(obs), lay.size))

    def errors(x):  # Σ_j e_ij from the rows the policy reads (slots first, then v, z), gated by eq. (gated integral)
        full[:, : lay.max_degree * lay.slot_size] = x[:, : lay.max_degree * lay.slot_size]
        s = error_sum(full, lay)
        return s if mode is True else GATE_EPS * s / (GATE_EPS**2 + np.sum(s * s, -1, keepdims=True))

    z = np.zeros((len(obs), D2))
    rng = np.random.default_rng(0)
    for step in range(5):
        np.testing.assert_allclose(obs[:, -D2:], z, rtol=1e-6, atol=1e-7)
        z = z + dt * errors(obs)
        obs, _, dones, infos = venv.step(rng.uniform(-1, 1, (len(obs), D2)).astype(np.float32))
        assert dones.all() == (step == 2)
        for r in np.flatnonzero(dones):
            np.testing.assert_allclose(infos[r]["terminal_observation"][-D2:], z[r], rtol=1e-6, atol=1e-7)
        z[dones] = 0.0
    assert np.abs(z).max() > (0.01 if mode is True else 0.0)
    if mode == "gated":  # at most Δ/2 per decision, and far from the target (‖s‖ of order 1) far less
        assert np.abs(z).max() <= 3 * dt / 2


def test_an_unknown_integral_is_refused_by_name():
    with pytest.raises(ValueError, match="unknown integral 'leaky'.*plain.*gated"):
        FollowerVecEnv("paper_case2", num_worlds=1, features="no_position", integral="leaky")


@pytest.mark.parametrize("bound, bias, force", [(1.0, 4.0, 20.0), ("reach", 4.0, 80.0), ("reach", 9.0, 100.0)])
def test_the_action_bound_sets_the_largest_force(tmp_path, bound, bias, force):
    """action_bound A: actions in [-A, A], force = action_scale · a. "reach" makes A = u_max / scale (100 N /
    20 N = 5 on paper_case2): a constant action of 4 is 80 N, not 20 N clipped; 9 is clipped to A (100 N).
    The compiled kernel and the torch forward clip alike; the VecEnv's space, the config and the
    leaderboard's force bound say A."""
    from benchmark.entries import conditions, entries_from

    tr = _deepsets("paper_case2", out=tmp_path, action_bound=bound)
    A = 5.0 if bound == "reach" else 1.0
    assert tr.env.action_space.high.tolist() == [A, A] and tr.config["action_bound"] == A
    net = tr.model.policy.action_net
    with torch.no_grad():
        net.weight.zero_()
        net.bias.fill_(bias)
    env = bearing_env.VectorBearingEnv("paper_case2", num_worlds=2, horizon=0.05)
    compiled, on_torch = tr.policy(), tr.policy()
    on_torch.__dict__.update(network_kernel=None, _law=None)
    for p in (compiled, on_torch):
        r = rollout(p, env, seed=[1, 2])
        np.testing.assert_allclose(r.u[1:], force, rtol=1e-6)  # u[0]: the record before the first step
    tr.save(tmp_path / "best.zip")
    assert conditions(entries_from([str(tmp_path / "best.zip")])[0])["force_bound"] == 20.0 * A


def test_a_residual_at_zero_correction_is_its_base_exactly(tmp_path):
    """Trained from zero: the action layer starts at 0, so the entry acts bit-identically to its base
    over a whole episode, whatever the network computes before that layer."""
    tr = _deepsets("paper_case2", out=tmp_path, base="sampled-tuned")
    assert not tr.model.policy.action_net.weight.any() and not tr.model.policy.action_net.bias.any()
    env = bearing_env.VectorBearingEnv("paper_case2", num_worlds=3, horizon=3.0)
    a, b = (rollout(p, env, seed=[1, 2, 3]) for p in (tr.policy(), make_baseline("sampled-tuned")))
    np.testing.assert_array_equal(a.u, b.u)
    np.testing.assert_array_equal(a.position_error, b.position_error)


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_the_residual_vanishes_at_the_target_and_is_bounded(seed):
    rng = np.random.default_rng(seed)
    env = bearing_env.VectorBearingEnv("paper_case2", num_worlds=2)
    obs, _ = env.reset(seed=int(rng.integers(1000)))
    amap = ActionMap(7.0, make_baseline("pd-tuned"))
    amap.reset(spec_of(env), 2)
    base = make_baseline("pd-tuned")
    base.reset(spec_of(env), 2)
    a = rng.uniform(-5, 5, (2, 3, 2))  # clipped to [-1, 1]
    starts = np.ones(2, bool)
    du = amap.forces(obs, a, starts) - base.act(obs, starts)
    assert np.all(np.linalg.norm(du, axis=-1) <= 7.0 * np.sqrt(2) + 1e-12)
    lay = env.layout
    at_target = obs.copy()
    o = lay.unpack(at_target)
    o.g[...] = o.g_star  # views: every bearing error is 0
    assert not gate(at_target, lay).any()
    np.testing.assert_array_equal(amap.forces(at_target, a, starts), base.act(at_target, starts))


def test_multi_scenario_rows_keep_sb3_truncation_semantics():
    """Two scenarios of different sizes and horizons in one VecEnv: each part's worlds end on their
    own step with TimeLimit.truncated and a terminal observation, the others run on."""
    venv = FollowerVecEnv(["paper_case1", "rand2d_f5_train"], num_worlds=2)
    venv.parts[0].set_max_cycles(3)
    venv.parts[1].set_max_cycles(5)
    n0 = 2 * 3
    assert venv.num_envs == n0 + 2 * 5
    assert venv.layout.max_degree >= bearing_env.make_scenario("rand2d_f5_train").max_degree
    venv.reset()
    for t in range(1, 6):
        obs, _, dones, infos = venv.step(np.zeros((venv.num_envs, 2), np.float32))
        assert dones[:n0].all() == (t == 3) and dones[n0:].all() == (t == 5)
        assert not dones[:n0].any() or t == 3
        for r in np.flatnonzero(dones):
            assert infos[r]["TimeLimit.truncated"] is True
            assert not np.array_equal(infos[r]["terminal_observation"], obs[r])
        for r in np.flatnonzero(~dones):
            assert infos[r] == {}


def test_action_repeat_holds_the_action_and_ends_mid_decision():
    """decision_period 0.05 s at a 0.01 s control period: 5 control steps per decision, the reward is
    their mean, and an episode that ends inside a decision ends there (truncated, not continued)."""
    venv = FollowerVecEnv("paper_case2", num_worlds=2, decision_period=0.05, reward="log", action_scale=5.0)
    ref = bearing_env.VectorBearingEnv("paper_case2", num_worlds=2, reward="log")
    venv.parts[0].set_max_cycles(7)
    ref.set_max_cycles(7)
    venv.seed(0)
    venv.reset()
    ref.reset(seed=[0, 3])
    a = np.random.default_rng(1).uniform(-1, 1, (6, 2)).astype(np.float32)
    _, rew, dones, _ = venv.step(a)
    want = np.mean([ref.step(a.reshape(2, 3, 2).astype(np.float64) * 5.0)[1] for _ in range(5)], axis=0)
    np.testing.assert_allclose(rew, want.reshape(-1).astype(np.float32), rtol=1e-6)
    assert not dones.any()
    _, _, dones, infos = venv.step(a)
    assert dones.all() and all(i["TimeLimit.truncated"] for i in infos)
    with pytest.raises(ValueError, match="not a multiple"):
        FollowerVecEnv("paper_case2", decision_period=0.015)


def test_the_policy_holds_its_decision_for_the_decision_period(tmp_path):
    """A decision every 5 control steps, held in between, in the compiled loop and step by step alike."""
    tr = _deepsets("paper_case2", out=tmp_path, decision_period=0.05)
    policy = tr.policy()
    assert policy.compiled is not None
    runs = [
        rollout(p, bearing_env.VectorBearingEnv("paper_case2", num_worlds=2, horizon=0.2), seed=0)
        for p in (policy, Uncompiled(policy))
    ]
    np.testing.assert_array_equal(runs[0].u, runs[1].u)
    r = runs[0]
    assert r.steps.tolist() == [20, 20]
    u = r.u[1:21, 0, 0]  # sample 0 is the start, before any action
    assert np.all(u[1:5] == u[0]) and np.all(u[6:10] == u[5])
    assert len(np.unique(u, axis=0)) == 4  # four decisions


def test_checkpoints_refuse_a_layout_they_cannot_read(tmp_path):
    tr = _deepsets("paper_case2", out=tmp_path)
    tr.save(tmp_path / "set.zip")
    policy = RLPolicy.load(tmp_path / "set.zip")
    assert policy.obs_max_degree(bearing_env.make_scenario("rand2d_f10_train")) == 0  # any degree
    with pytest.raises(ValueError, match="acts in 2-D; scenario 'rand3d_f6_train' is 3-D"):
        policy.obs_max_degree(bearing_env.make_scenario("rand3d_f6_train"))
    env3 = bearing_env.VectorBearingEnv("rand3d_f6_train")
    with pytest.raises(ValueError, match="not another d"):
        policy.reset(spec_of(env3), 1)
    mlp = Trainer("ppo", "paper_case2", num_worlds=2, horizon=1.0, out=tmp_path, n_steps=8)  # 4 slots
    mlp.save(tmp_path / "mlp.zip")
    policy = RLPolicy.load(tmp_path / "mlp.zip")
    with pytest.raises(ValueError, match="reads 4 neighbour slots; scenario 'rand2d_f10_train' has followers with 5"):
        policy.obs_max_degree(bearing_env.make_scenario("rand2d_f10_train"))
    with pytest.raises(ValueError, match="obs_max_degree=4"):
        policy.reset(spec_of(bearing_env.VectorBearingEnv("paper_case2", obs_max_degree=5)), 1)


def test_the_deepsets_recipe_is_checked():
    with pytest.raises(ValueError, match="fixed scales"):
        Trainer("ppo", "paper_case2", policy="deepsets", normalize=True, out="unused")
    with pytest.raises(ValueError, match="mix dimensions"):
        FollowerVecEnv(["paper_case2", "rand3d_f6_train"])
    with pytest.raises(ValueError, match="unknown baseline"):
        FollowerVecEnv("paper_case2", base="pdd")


def test_shipped_rl_entries_load_safely_act_in_their_d_and_pass_the_audit():
    """Every shipped checkpoint: three training seeds per entry and d, loaded without unpickling,
    decentralised by the audit on a scenario of its d (rows are computed independently)."""
    from bearing_env.audit import audit_decentralisation
    from benchmark.entries import rl_entries

    entries = [e for e in rl_entries() if e.source.endswith(tuple(SHIPPED))]
    assert len(entries) == len(SHIPPED) >= 4
    for e in entries:
        checkpoints = e.checkpoints()
        seeds = len(checkpoints) // 2
        assert seeds >= 5 and sorted(c.stem for c in checkpoints) == [
            f"d{d}_seed{k}" for d in (2, 3) for k in range(seeds)
        ]
        for c in checkpoints:
            policy = RLPolicy.load(c)
            s = bearing_env.make_scenario("rand2d_f6" if policy.config["layout"]["d"] == 2 else "rand3d_f4")
            a = audit_decentralisation(
                lambda c=c: RLPolicy.load(c), s, steps=5, env_kwargs={"obs_max_degree": policy.obs_max_degree(s)}
            )
            assert a.decentralised, (c, a)


@pytest.mark.parametrize("entry", SHIPPED)
@pytest.mark.parametrize("d", [2, 3])
def test_the_compiled_network_is_the_torch_network(entry, d):
    """Every shipped set policy is evaluated by agents.compiled (CPU-independent); it computes what
    torch computes, to float32 rounding, on observations with padded slots and any degree (then z_i,
    for a policy with the memory)."""
    path = Path("agents/checkpoints") / entry / f"d{d}_seed0.zip"
    policy = RLPolicy.load(path)
    kernel = policy.network_kernel
    assert kernel is not None and kernel.memory == (d if policy.config.get("integral") else 0)
    rng = np.random.default_rng(d)
    for degree in (1, 4, 7):
        _, x = _observations(rng, 32, degree + 2, d, degree)
        x = np.concatenate([x, rng.normal(0, 2, (len(x), kernel.memory))], 1)
        with torch.no_grad():
            ref = (
                policy.model.policy.get_distribution(torch.as_tensor(x, dtype=torch.float32))
                .get_actions(deterministic=True)
                .numpy()
            )
        np.testing.assert_allclose(kernel(x), np.clip(ref, -policy.action_bound, policy.action_bound), atol=1e-5)


@pytest.mark.parametrize("d", [2, 3])
def test_the_compiled_network_gives_each_row_the_same_bits_in_any_batch(d):
    """The kernel evaluates rows four at a time (each weight loaded once for the four) and the rest one at
    a time: a follower's action is the same bits whichever batch, and place in it, its decision falls in."""
    kernel = RLPolicy.load(Path("agents/checkpoints/ppo-integral") / f"d{d}_seed0.zip").network_kernel
    rng = np.random.default_rng(d)
    _, x = _observations(rng, 11, 5, d, 3)
    x[::3, 1 + 3 * d :] = 0.0  # some followers with one real slot of the three
    x = np.concatenate([x, rng.normal(0, 2, (len(x), kernel.memory))], 1)
    alone = np.concatenate([kernel(x[i : i + 1]) for i in range(len(x))])
    for order in (np.arange(len(x)), rng.permutation(len(x))):
        np.testing.assert_array_equal(kernel(x[order]), alone[order])


@pytest.mark.parametrize("entry", SHIPPED)
def test_shipped_policies_run_in_the_compiled_loop_with_torchs_outcomes(entry):
    """Every shipped checkpoint is a kernel law of the fused rollout (agents.compiled); its episodes
    equal the step-by-step loop's bit for bit and the torch forward's (float32) in how they end and
    in error level, with actions within 1e-6 of torch in float64."""
    for d, scenario in ((2, "gen2d@1000001"), (3, "gen3d@1000001")):
        path = Path("agents/checkpoints") / entry / f"d{d}_seed0.zip"
        runs = []
        for form in ("compiled", "python", "torch"):
            policy = RLPolicy.load(path)
            if form == "torch":
                policy.__dict__.update(network_kernel=None, _law=None)
            assert (policy.compiled is not None) == (form != "torch")
            env = bearing_env.VectorBearingEnv(scenario, num_worlds=3, obs_max_degree=0, horizon=15.0)
            runs.append(rollout(Uncompiled(policy) if form == "python" else policy, env, seed=[0, 1, 2]))
        compiled, python, torch_run = runs
        np.testing.assert_array_equal(compiled.u, python.u)
        np.testing.assert_array_equal(compiled.position_error, python.position_error)
        assert compiled.reason.tolist() == torch_run.reason.tolist()
        # the same error level; success itself can flip: ppo-deepsets never settles, its final error
        # wanders around the 5 cm threshold, and float32 rounding moves it there (docs/rl.md)
        final = [r.position_error[-1].max(axis=1) for r in (compiled, torch_run)]
        np.testing.assert_allclose(np.median(final[0]), np.median(final[1]), rtol=0.5)
        policy = RLPolicy.load(path)
        policy.model.policy.double()
        x = np.random.default_rng(d).normal(0, 0.3, (64, 5 * (1 + 3 * d) + d + policy.network_kernel.memory))
        x[:, [k * (1 + 3 * d) for k in range(5)]] = np.random.default_rng(d).integers(0, 2, (64, 5))
        pi = policy.model.policy
        with torch.no_grad():  # the deterministic action without SB3's float32 preprocessing
            ref = pi.action_net(pi.mlp_extractor.forward_actor(pi.pi_features_extractor(torch.as_tensor(x)))).numpy()
        np.testing.assert_allclose(
            policy.network_kernel(x), np.clip(ref, -policy.action_bound, policy.action_bound), atol=1e-6
        )


_FRESH_RL = """
import bearing_env
from agents import compiled
from agents.checkpoint import RLPolicy
from bearing_env.rollout import rollout
for entry in ENTRIES:
    rollout(RLPolicy.load(f"agents/checkpoints/{entry}/d2_seed0.zip"), bearing_env.VectorBearingEnv("paper_case1"),
            seed=0, max_steps=3)
for f in (compiled.set_rollout, compiled.residual_pid_rollout, compiled.residual_adaptive_rollout):
    print(f.__name__, sum(f.stats.cache_misses.values()))
"""


@pytest.mark.integration  # a fresh process
def test_the_rl_laws_load_from_the_cache_in_a_fresh_process():
    import subprocess
    import sys

    for _ in range(2):
        p = subprocess.run(
            [sys.executable, "-c", f"ENTRIES = {SHIPPED!r}\n" + _FRESH_RL], capture_output=True, text=True, timeout=600
        )
        assert p.returncode == 0, p.stderr[-3000:]
    misses = dict(line.split() for line in p.stdout.split("\n") if line)
    assert misses == {"set_rollout": "0", "residual_pid_rollout": "0", "residual_adaptive_rollout": "0"}


def test_rl_runs_count_world_episodes_of_full_length():
    """Every row decides once per step, so ``steps / rows`` decisions per row; each of a part's worlds
    plays one full episode per H_k / Δ of them (Δ: the decision period, else the control period)."""
    from agents.budget import episodes_played

    names = ["case2_train", "case1_random_start"]
    built = [bearing_env.make_scenario(n) for n in names]
    rows = 3 * sum(s.n_f for s in built)
    config = {"decision_period": 0.05, "num_worlds": 3, "scenarios": names, "rows": rows, "overrides": {}}
    decisions = 1200
    want = sum(3 * decisions * 0.05 / s.horizon for s in built)
    assert episodes_played(config)(decisions * rows) == pytest.approx(want)
    assert episodes_played(dict(config, decision_period=None))(decisions * rows) == pytest.approx(
        sum(3 * decisions * s.control_dt / s.horizon for s in built)
    )


def test_the_memory_probe_sees_pd_rest_below_its_targets_and_the_adaptive_law_on_them():
    """Under gravity a memoryless law rests where its bearing errors make up the weight (below the
    target, lower for heavier followers); the adaptive law with its estimate of Θ rests on it."""
    from studies.memory_probe import probe

    # the laws at their own gains (tuned ones move with every tuning: the tuned sampled law does not adapt)
    pd, adaptive = (probe(make_baseline(name), formations=1) for name in ("pd", "sampled+prior"))
    assert pd["offset"] > 0.05 and pd["slope_mm_per_n"] < 0
    assert adaptive["offset"] < 0.005 < pd["offset"] / 10


def test_warmup_compiles_every_shipped_rl_entry_once_and_the_residuals_after_their_base_laws():
    """bearing warmup's RL groups: each shipped entry's first checkpoint in exactly one group, the
    residuals (whose drivers link their base's law) in the group that starts after the laws."""
    from agents.ship import CHECKPOINTS
    from benchmark.warmup import rl_groups

    alone, residual = rl_groups()
    names = [Path(p).parent.name for p in alone + residual]
    shipped = sorted(p.parent.name for p in CHECKPOINTS.glob("*/d2_seed0.*") if p.suffix in (".zip", ".pt"))
    assert sorted(names) == shipped and len(set(names)) == len(names)
    assert {Path(p).parent.name for p in residual} == {n for n in shipped if n.startswith("residual-")}
