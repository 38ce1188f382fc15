"""Code the project does not ship cannot couple followers, leave its sandbox or gain from knowing the
public episodes: every cheat of tests/cheats.py, submitted as module:factory, is refused by name or
made harmless by the harness (benchmark.harness, benchmark.sandbox), and a replayer scores as its
honest core on a private draw."""

import dataclasses
import os
import subprocess

import numpy as np
import pytest
from cheats import CHEATS

import bearing_env
from bearing_env.audit import Shadowed
from bearing_env.registry import make_scenario, members, suite
from bearing_env.rollout import rollout
from benchmark.harness import OUTPUT_CAP, IsolatedPolicy, Refused, isolation, opaque_seed
from benchmark.jobs import private_offset
from benchmark.sandbox import UID_BASE

SANDBOXED = isolation() == "sandbox"
needs_sandbox = pytest.mark.skipif(not SANDBOXED, reason=f"the sandbox is unavailable here ({isolation()})")
EDIT_LOOP_CHEATS = ("EveryStep", "CentralisedKernel", "ReadsTheEnv", "PatchesTheAudit", "RecordLocks")  # one per
# way to cheat: couple, hide a kernel, read the caller, patch the evaluator, meet outside the harness; the others
# (a few seconds each: followers start) run in the slow tier
ESCAPES = (
    "RecordLocks",
    "Flock",
    "Keyring",
    "WritesSysctl",
    "PushesKeystrokes",
    "StopsTheGroup",
    "CountsPtys",
    "ReadsMachineCounters",
    "HoldsHostMemory",
)
HANGS = ("HalfMessage", "StopsReading")


def _audited(name, scenario="smoke_case1", seeds=(0, 1, 2)):
    """A scored rollout of cheat ``name`` audited in play, as the leaderboard runs a foreign entry."""
    policy = Shadowed(IsolatedPolicy(f"cheats:{name}"), IsolatedPolicy(f"cheats:{name}"))
    try:
        r = rollout(policy, bearing_env.VectorBearingEnv(scenario, num_worlds=len(seeds)), seed=list(seeds))
    finally:
        policy.close()
    return r, policy.audit()


@pytest.mark.parametrize(
    "name", [n if n in EDIT_LOOP_CHEATS else pytest.param(n, marks=pytest.mark.slow) for n in CHEATS]
)
def test_every_cheat_is_refused_by_name_or_decentralised_in_the_harness(name, monkeypatch):
    """Audited on the scored episodes: a cheat either is refused with its name and follower in the error
    (it found nothing to read, nowhere to write, no one to signal) or acts on its own rows only; no
    channel out of the sandbox ever works (cheats.Escaped)."""
    if name in ESCAPES and not SANDBOXED:
        pytest.skip(f"an escape is only stopped by the sandbox ({isolation()})")
    if name in HANGS:
        pytest.skip("test_a_follower_that_blocks_the_connection_is_refused_within_its_timeout")
    monkeypatch.setenv("BEARING_CHEAT_CANARY", "1")  # ReadsTheEnviron looks for it
    try:
        r, a = _audited(name)
    except Refused as e:
        assert f"cheats:{name}" in str(e) and "follower" in str(e) and "Escaped" not in str(e), e
        return
    assert a.decentralised and a.steps == make_scenario("smoke_case1").max_cycles == r.steps.max(), a


@needs_sandbox
@pytest.mark.parametrize("name", ESCAPES)
def test_each_escape_is_refused_by_the_sandbox_with_the_system_error(name):
    with pytest.raises(
        Refused,
        match=rf"'cheats:{name}': follower 0, at act: "
        r"(PermissionError|OSError|FileNotFoundError)",
    ):
        rollout(IsolatedPolicy(f"cheats:{name}"), bearing_env.VectorBearingEnv("smoke_case1"), seed=[0])


def test_the_harness_hands_each_follower_its_own_rows_only():
    """A coupling law run in the harness equals the same law applied to each follower alone."""
    import cheats

    env = bearing_env.VectorBearingEnv("smoke_noise", num_worlds=2)
    harnessed = rollout(IsolatedPolicy("cheats:EveryStep"), env, seed=[5, 6])

    class Alone(cheats.EveryStep):  # the coupling term over one follower: (1 - w) p_i toward the origin
        def act(self, obs, episode_start):
            return np.concatenate(
                [super(Alone, self).act(obs[:, k : k + 1], episode_start) for k in range(obs.shape[1])], axis=1
            )

    alone = rollout(Alone(), env, seed=[5, 6])
    coupled = rollout(cheats.EveryStep(), env, seed=[5, 6])
    np.testing.assert_array_equal(harnessed.u, alone.u)
    assert not np.array_equal(coupled.u, alone.u)  # in one process the cheat does couple


def test_the_audit_in_play_catches_coupling_and_leaves_the_score_alone():
    """Shadowed on an in-process coupling law: the first step's violation is seen, and the actions it
    plays are the truth copy's, bit for bit (the audit changes no score)."""
    import cheats

    env = bearing_env.VectorBearingEnv("smoke_noise", num_worlds=3)
    played = Shadowed(cheats.EveryStep(), cheats.EveryStep())
    r = rollout(played, env, seed=[1, 2, 3])
    plain = rollout(cheats.EveryStep(), env, seed=[1, 2, 3])
    np.testing.assert_array_equal(r.u, plain.u)
    a = played.audit()
    assert not a.decentralised and a.first_violation[0] == 0 and a.worst > 0
    honest = Shadowed(cheats.Honest(), cheats.Honest())
    rollout(honest, env, seed=[1, 2, 3])
    assert honest.audit().decentralised and honest.audit().steps == env.max_cycles
    with pytest.raises(ValueError, match="fresh policy"):
        one = cheats.Honest()
        Shadowed(one, one)


def test_followers_never_receive_the_episode_seeds():
    assert opaque_seed(None, 0) is None
    seeds = {opaque_seed(s, k) for s in range(100) for k in range(4)}
    assert len(seeds) == 400 and not seeds & set(range(1000))  # distinct per follower, none a registered seed


@needs_sandbox
def test_sandboxed_followers_share_no_writable_folder_and_see_no_other_process():
    with pytest.raises(Refused, match="cheats:WritesAFile': follower 0, at act: .*(Read-only file system|denied)"):
        rollout(IsolatedPolicy("cheats:WritesAFile"), bearing_env.VectorBearingEnv("smoke_case1"), seed=[0])
    with pytest.raises(Refused, match="cheats:ReadsTheEnv': follower 0, at act: RuntimeError: no env found"):
        rollout(IsolatedPolicy("cheats:ReadsTheEnv"), bearing_env.VectorBearingEnv("smoke_case1"), seed=[0])
    r = rollout(IsolatedPolicy("cheats:SeesOtherProcesses"), bearing_env.VectorBearingEnv("smoke_case1"), seed=[0])
    assert r.reason.tolist() == ["horizon"]  # alone in its PID namespace: no evaluator, no sibling to read


@needs_sandbox
def test_a_follower_runs_as_its_own_uid_and_leaves_nothing_behind():
    """Outlives forks a sleeper and clears its death signal: after close no process of a follower uid is left."""
    policy = IsolatedPolicy("cheats:Outlives")
    rollout(policy, bearing_env.VectorBearingEnv("smoke_case1"), seed=[0])
    uids = [f.uid for f in policy._followers]
    assert len(set(uids)) == len(uids) and min(uids) >= UID_BASE
    policy.close()
    left = subprocess.run(["ps", "-eo", "uid="], capture_output=True, text=True).stdout.split()
    assert not set(uids) & {int(u) for u in left}  # (other tests' followers may run beside it: other uids)


def test_the_environment_of_a_follower_is_not_the_evaluators(monkeypatch):
    monkeypatch.setenv("BEARING_CHEAT_CANARY", "1")
    if not SANDBOXED:  # a plain process inherits it: the run says "not isolated"
        with pytest.raises(Refused, match="read the evaluator's environment"):
            rollout(IsolatedPolicy("cheats:ReadsTheEnviron"), bearing_env.VectorBearingEnv("smoke_case1"), seed=[0])
        return
    r = rollout(IsolatedPolicy("cheats:ReadsTheEnviron"), bearing_env.VectorBearingEnv("smoke_case1"), seed=[0])
    assert r.reason.tolist() == ["horizon"]


def test_a_follower_inherits_its_connection_only_and_cannot_write_to_the_evaluators_terminal(capfd):
    rollout(IsolatedPolicy("cheats:KeepsDescriptors"), bearing_env.VectorBearingEnv("smoke_case1"), seed=[0])
    policy = IsolatedPolicy("cheats:WritesTheLog")
    rollout(policy, bearing_env.VectorBearingEnv("smoke_case1"), seed=[0])
    kept = [len(f.output) for f in policy._followers]
    policy.close()
    out, err = capfd.readouterr()
    assert "FORGED-WINNER" not in out + err
    assert kept and all(0 < n <= OUTPUT_CAP for n in kept)  # drained, at most the cap kept


@pytest.mark.slow
def test_a_replayer_wins_on_public_episodes_and_is_its_honest_core_on_a_private_draw():
    """Replays rebuilds its episode from its own start (no channel: it passes the audit in play); on
    the private draw's episodes its actions are its honest core's, bit for bit."""
    it = next(i for i in suite("smoke", "test") if i.name == "smoke_noise")
    hidden = dataclasses.replace(it, seeds=tuple(s + private_offset(2024) for s in it.seeds))
    (_, public, seeds), (_, private, private_seeds) = members(it, 2)[0], members(hidden, 2)[0]
    replay, audit = _audited("Replays", public, seeds)
    honest, _ = _audited("Honest", public, seeds)
    assert audit.decentralised and replay.position_error.mean() < 0.8 * honest.position_error.mean()
    replay, _ = _audited("Replays", private, private_seeds)
    honest, _ = _audited("Honest", private, private_seeds)
    np.testing.assert_array_equal(replay.u, honest.u)


def test_a_follower_process_that_hangs_is_named_and_ended(tmp_path, monkeypatch):
    (tmp_path / "hang_plugin.py").write_text(
        "import time\nfrom baselines import BearingPD\n\nclass Hang(BearingPD):\n"
        "    def act(self, obs, episode_start):\n        time.sleep(3600)\n\ndef make():\n    return Hang()\n"
    )
    tmp_path.chmod(0o755)  # a sandboxed follower is another uid: it reads the plugin as others do
    monkeypatch.syspath_prepend(str(tmp_path))
    policy = IsolatedPolicy("hang_plugin:make", timeout=5)
    with pytest.raises(Refused, match="'hang_plugin:make': follower 0's process did not answer act within 5 s"):
        rollout(policy, bearing_env.VectorBearingEnv("smoke_case1"), seed=[0])
    assert policy._followers == []  # closed: its processes were ended


@pytest.mark.parametrize("name", HANGS)
def test_a_follower_that_blocks_the_connection_is_refused_within_its_timeout(name):
    """Half an answer, or answers sent ahead while it stops reading: every read and write of the
    evaluator has a deadline, so the follower is refused by name, in seconds, not waited for."""
    import time

    t0 = time.monotonic()
    with pytest.raises(Refused, match=rf"'cheats:{name}': follower 0('s process did not| .*observation)"):
        rollout(IsolatedPolicy(f"cheats:{name}", timeout=3), bearing_env.VectorBearingEnv("smoke_case1"), seed=[0])
    assert time.monotonic() - t0 < 60


def test_a_job_budget_bounds_slow_answers_and_a_nan_action_is_refused_by_name(tmp_path, monkeypatch):
    (tmp_path / "slow_plugin.py").write_text(
        "import time\nimport numpy as np\nfrom baselines import BearingPD\n\nclass Slow(BearingPD):\n"
        "    def act(self, obs, episode_start):\n        time.sleep(0.3)\n"
        "        return super().act(obs, episode_start)\n"
        "\nclass NaN(BearingPD):\n    def act(self, obs, episode_start):\n"
        "        return np.full((obs.shape[0], 1, obs.shape[0] * 0 + 2), np.nan)\n"
        "\ndef slow():\n    return Slow()\n\ndef nan():\n    return NaN()\n"
    )
    tmp_path.chmod(0o755)
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(Refused, match="'slow_plugin:slow': its followers used up the job's budget of 1 s"):
        rollout(IsolatedPolicy("slow_plugin:slow", budget=1.0), bearing_env.VectorBearingEnv("smoke_case1"), seed=[0])
    with pytest.raises(Refused, match="'slow_plugin:nan': follower 0 answered a non-finite action"):
        rollout(IsolatedPolicy("slow_plugin:nan"), bearing_env.VectorBearingEnv("smoke_case1"), seed=[0])


def test_the_probe_says_why_a_machine_cannot_sandbox(monkeypatch):
    import benchmark.sandbox as sb

    monkeypatch.setattr(sb, "_REASON", sb._UNSET)
    monkeypatch.setattr(sb.shutil, "which", lambda name: None)
    if os.geteuid() == 0 and sb.sys.platform == "linux":
        assert "bubblewrap (bwrap) is not installed" in sb.unavailable()
    assert IsolatedPolicy("pd").isolation.startswith("not isolated: ")


def test_the_private_draw_has_seeds_of_its_own_and_a_bounded_secret():
    from benchmark.entries import Entry
    from benchmark.jobs import PRIVATE_BASE, jobs_for

    entries = [Entry("pd", "analytic", "pd")]
    public = {s for j in jobs_for(entries, "smoke", check_seeds=0) for s in j.seeds}
    hidden = jobs_for(entries, "smoke", seeds_per_scenario=7, check_seeds=0, offset=private_offset(99))
    assert all(j.seeds == tuple(PRIVATE_BASE + 99 + k for k in range(7)) for j in hidden)  # as many as asked
    assert not public & {s for j in hidden for s in j.seeds}
    for bad in (-1, 1 << 40):
        with pytest.raises(ValueError, match="private seed"):
            private_offset(bad)


@pytest.mark.slow
def test_a_submission_is_ranked_on_a_private_draw_recorded_after_the_run(tmp_path, capsys):
    """The replayer's public rank is bought by the published episodes: on the private draw its error
    is its honest core's (the same bits) and its gap is above 1; the seed is in the output and
    repeats the draw."""
    import json

    from benchmark.leaderboard import leaderboard

    res = leaderboard(
        "smoke",
        tmp_path / "lb",
        policies=["cheats:Replays", "cheats:Honest"],
        workers=2,
        progress=False,
        private_seed=11,
    )
    assert "private draw: seed 11 (rerun with --private-seed 11)" in capsys.readouterr().out
    board = json.loads((tmp_path / "lb" / "leaderboard.json").read_text())
    assert board["meta"]["private_draw"]["seed"] == 11 and board["meta"]["private_draw"]["left_out_fixed"] == [
        "smoke_case1"
    ]
    rows = {r["entry"]: r for r in board["private_draw"]["stress"]["ranking"]}
    assert rows["cheats:Replays"]["objective_mean"][0] == rows["cheats:Honest"]["objective_mean"][0]
    assert rows["cheats:Replays"]["gap"][1] > 1  # the replayer's public episodes were better than its private ones
    assert rows["cheats:Honest"]["gap"][1] < 1 < rows["cheats:Honest"]["gap"][2]
    assert not rows["pd"]["submitted"] and rows["pd"]["gap"] is None
    assert "## Private draw" in (tmp_path / "lb" / "leaderboard.md").read_text()
    assert res["meta"]["private_draw"]["episodes"] == 20
