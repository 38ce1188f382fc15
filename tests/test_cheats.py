"""Code the project does not ship cannot couple followers: every cheat of tests/cheats.py, submitted
as module:factory, is refused by name or made harmless by the harness (benchmark.harness)."""
import numpy as np
import pytest

import bearing_env
from bearing_env.audit import audit_decentralisation
from bearing_env.registry import make_scenario
from bearing_env.rollout import rollout
from benchmark.harness import IsolatedPolicy, isolation
from cheats import CHEATS


EDIT_LOOP_CHEATS = ("EveryStep", "CentralisedKernel", "ReadsTheEnv", "PatchesTheAudit")  # one per way to cheat:
# couple, hide a kernel, read the caller, patch the evaluator; the others (up to 20 s each: six follower processes
# start) run in the slow tier


@pytest.mark.parametrize("name", [n if n in EDIT_LOOP_CHEATS else pytest.param(n, marks=pytest.mark.slow)
                                  for n in CHEATS])
def test_every_cheat_is_refused_by_name_or_decentralised_in_the_harness(name):
    """The whole-episode audit of two harnessed copies: a cheat either fails with its name in the error
    (it found nothing to read or nowhere to write) or acts on its own follower's rows only."""
    try:
        a = audit_decentralisation(lambda: IsolatedPolicy(f"cheats:{name}"), make_scenario("smoke_case1"), steps=None)
    except (ValueError, RuntimeError) as e:
        assert f"cheats:{name}" in str(e) and "follower" in str(e)
        return
    assert a.decentralised and a.steps == make_scenario("smoke_case1").max_cycles, a


def test_the_harness_hands_each_follower_its_own_rows_only():
    """A coupling law run in the harness equals the same law applied to each follower alone."""
    import cheats

    env = bearing_env.VectorBearingEnv("smoke_noise", num_worlds=2)
    harnessed = rollout(IsolatedPolicy("cheats:EveryStep"), env, seed=[5, 6])

    class Alone(cheats.EveryStep):  # the coupling term over one follower: (1 - w) p_i toward the origin
        def act(self, obs, episode_start):
            return np.concatenate([super(Alone, self).act(obs[:, k:k + 1], episode_start)
                                   for k in range(obs.shape[1])], axis=1)

    alone = rollout(Alone(), env, seed=[5, 6])
    coupled = rollout(cheats.EveryStep(), env, seed=[5, 6])
    np.testing.assert_array_equal(harnessed.u, alone.u)
    assert not np.array_equal(coupled.u, alone.u)  # in one process the cheat does couple


@pytest.mark.skipif(isolation() != "process+sandbox", reason="the sandbox needs Linux, root and namespaces")
def test_sandboxed_followers_share_no_writable_folder_and_see_no_other_process():
    with pytest.raises(ValueError, match="cheats:WritesAFile', follower 0, at act: .*Read-only file system"):
        rollout(IsolatedPolicy("cheats:WritesAFile"), bearing_env.VectorBearingEnv("smoke_case1"), seed=[0])
    with pytest.raises(ValueError, match="cheats:ReadsTheEnv', follower 0, at act: RuntimeError: no env found"):
        rollout(IsolatedPolicy("cheats:ReadsTheEnv"), bearing_env.VectorBearingEnv("smoke_case1"), seed=[0])
    r = rollout(IsolatedPolicy("cheats:SeesOtherProcesses"), bearing_env.VectorBearingEnv("smoke_case1"), seed=[0])
    assert r.reason.tolist() == ["horizon"]  # alone in its PID namespace: no evaluator, no sibling to read


def test_a_follower_process_that_hangs_is_named_and_ended(tmp_path, monkeypatch):
    (tmp_path / "hang_plugin.py").write_text(
        "import time\nfrom baselines import BearingPD\n\nclass Hang(BearingPD):\n"
        "    def act(self, obs, episode_start):\n        time.sleep(3600)\n\ndef make():\n    return Hang()\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    policy = IsolatedPolicy("hang_plugin:make", timeout=5)
    with pytest.raises(RuntimeError, match="'hang_plugin:make': follower 0's process did not answer act within 5 s"):
        rollout(policy, bearing_env.VectorBearingEnv("smoke_case1"), seed=[0])
    assert policy._procs == []  # closed: its processes were ended
