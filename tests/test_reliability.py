"""Reliability: enforced decentralisation, runs that end cleanly, consistent artefacts, a read-only
install, NaN-freedom under hostile actions, the wheel's contents."""

import json
import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import bearing_env
from baselines import make_baseline
from bearing_env.audit import audit_decentralisation
from bearing_env.io import MANIFEST, MARKER, staged_dir, write_manifest, write_text
from bearing_env.registry import make_scenario

ROOT = Path(__file__).resolve().parent.parent


class Coordinating:
    """Follower i's action leans on the mean of every follower's observation: centralised."""

    def __init__(self, weight=1e-9, across_worlds=False):
        self.weight, self.across = weight, across_worlds

    def reset(self, spec, num_worlds, seed=None):
        self.p = spec.layout.p

    def act(self, obs, episode_start):
        u = -obs[..., self.p]
        axis = (0, 1) if self.across else 1
        return u + self.weight * obs.mean(axis=axis, keepdims=True)[..., self.p]


class RowWise(Coordinating):
    def act(self, obs, episode_start):
        return -obs[..., self.p]


@pytest.mark.parametrize("name", ["pd", "pid", "smooth+projection", "sampled+prior"])
def test_shipped_laws_pass_the_audit(name):
    a = audit_decentralisation(lambda: make_baseline(name), make_scenario("rand2d_f6"), steps=10)
    assert a.decentralised and a.worst == 0.0 and a.first_violation is None


@pytest.mark.parametrize(
    "policy,ok", [(lambda: Coordinating(1e-9), False), (lambda: Coordinating(1e-12, True), False), (RowWise, True)]
)
def test_the_audit_catches_one_bit_of_coordination(policy, ok):
    a = audit_decentralisation(policy, make_scenario("paper_case2"), steps=5)
    assert a.decentralised is ok
    if not ok:
        assert a.first_violation[0] == 0 and a.worst > 0


def test_a_centralised_entry_is_not_ranked(tmp_path):
    """A submitted coupling law runs in the harness, one follower per process, so it cannot couple: it is
    ranked as the per-follower law it becomes. An entry whose audit fails (only possible for code that
    runs in the evaluator) is listed with its violation and left out of every ranking."""
    import inspect

    from benchmark.aggregate import aggregate
    from benchmark.entries import Entry
    from benchmark.execute import run_jobs
    from benchmark.harness import isolation
    from benchmark.jobs import jobs_for
    from benchmark.report import markdown

    mod = tmp_path / "central_plugin.py"
    mod.write_text(
        "import numpy as np\n" + inspect.getsource(Coordinating) + "\ndef make():\n    return Coordinating(1e-6)\n"
    )
    tmp_path.chmod(0o755)  # sandboxed followers run as other uids
    sys.path.insert(0, str(tmp_path))
    try:
        entries = [
            Entry("zero", "analytic", "zero"),
            Entry("pd", "analytic", "pd"),
            Entry("central", "external", "central_plugin:make"),
        ]
        results = run_jobs(jobs_for(entries, "smoke", seeds_per_scenario=2), workers=1, progress=False)
    finally:
        sys.path.remove(str(tmp_path))
    central = [r for r in results if r["entry"] == "central"]
    assert all(
        r["audit"]["decentralised"]
        and r["audit"]["isolation"] == isolation()
        and r["audit"]["on"] == "scored episodes"
        and r["audit"]["steps"] == r["rows"][0]["steps"]
        for r in central
    )  # audited on the scored episodes themselves, all of them
    assert "central" in aggregate(results)["entries"]
    for r in results:  # as an in-process entry that coupled would be recorded
        if r["entry"] == "pd":
            r["audit"] = {"decentralised": False, "steps": 20, "worst": 1e-6, "first_violation": (0, 0, 1)}
    agg = aggregate(results)
    assert set(agg["centralised"]) == {"pd"} and "pd" not in agg["entries"]
    assert all(v["entry"] != "pd" for v in agg["per_track"].values())
    md = markdown(
        agg,
        {
            "suite": "smoke",
            "episodes": 0,
            "seeds": {"smoke_case1": 2},
            "formations": 0,
            "wall_time_s": 0,
            "workers": 1,
            "command": "test",
        },
    )
    assert "| pd |" in md and "Decentralisation audit" in md


def test_staged_dir_swaps_a_whole_run_in_and_keeps_the_old_one_on_failure(tmp_path):
    out = tmp_path / "lb"
    with staged_dir(out) as d:
        write_text(d / "a.txt", "one")
        write_manifest(d, run=1)
    assert json.loads((out / MANIFEST).read_text())["files"].keys() == {"a.txt"}
    with pytest.raises(KeyboardInterrupt), staged_dir(out) as d:
        write_text(d / "b.txt", "two")
        raise KeyboardInterrupt  # an interrupted second run
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "a.txt", MANIFEST]
    assert [p.name for p in tmp_path.iterdir()] == ["lb"]  # no staging folder left behind
    with staged_dir(out) as d:
        write_text(d / "c.txt", "three")
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "c.txt"]
    user = tmp_path / "mine"
    user.mkdir()
    (user / "notes.txt").write_text("keep me")
    for planted in ({}, {MANIFEST: "{}"}, {"leaderboard.json": "{}"}, {MARKER: "{}"}):  # any manifest is not ours
        for name, text in planted.items():
            (user / name).write_text(text)
        with pytest.raises(ValueError, match="did not write"), staged_dir(user):
            pass
        assert (user / "notes.txt").read_text() == "keep me"


@pytest.mark.parametrize("where", [".", "..", "baselines/tuned", "agents/checkpoints/x", "bearing_env", "tests/out"])
def test_output_folders_the_package_reads_or_that_hold_the_work_are_refused(where, monkeypatch):
    """--out . would replace the working folder (and fail after the whole run); output inside the
    package's folders would be read back as the package's (a gains file, a checkpoint)."""
    from bearing_env.io import ensure_writable

    monkeypatch.chdir(ROOT)
    before = sorted(p.name for p in (ROOT / "baselines" / "tuned").iterdir())
    for call in (lambda: staged_dir(where).__enter__(), lambda: ensure_writable(where)):
        with pytest.raises(ValueError, match="--out"):
            call()
    assert sorted(p.name for p in (ROOT / "baselines" / "tuned").iterdir()) == before
    assert not (ROOT / "agents" / "checkpoints" / "x").exists() and not (ROOT / "tests" / "out").exists()


def test_artefacts_get_the_users_umask(tmp_path):
    old = os.umask(0o027)
    try:
        with staged_dir(tmp_path / "run") as d:
            write_text(d / "x.md", "x")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "run" / "x.md").stat().st_mode) == 0o640
    assert stat.S_IMODE((tmp_path / "run").stat().st_mode) == 0o750


def test_leaderboard_validates_entries_before_any_job(tmp_path):
    from benchmark.cli import main

    bad = tmp_path / "broken.zip"
    bad.write_bytes(b"not a zip")
    bad.with_suffix(".json").write_text(
        json.dumps({"algo": "ppo", "layout": {"max_degree": 4, "d": 2, "size": 32}, "action_scale": 1.0})
    )
    pytest.importorskip("stable_baselines3")
    t0 = time.perf_counter()
    assert main(["leaderboard", "--suite", "smoke", "--policy", str(bad), "--out", str(tmp_path / "lb")]) == 2
    assert time.perf_counter() - t0 < 60 and not (tmp_path / "lb").exists()


_POOL = """
import sys, time
sys.path.insert(0, {root!r})
from benchmark.execute import init_worker
from concurrent.futures import ProcessPoolExecutor
import multiprocessing, os
if __name__ == "__main__":
    pool = ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn"), initializer=init_worker,
                               initargs=((), os.getpid()))
    pids = [f.result() for f in [pool.submit(os.getpid) for _ in range(4)]]
    print(" ".join(map(str, set(pids))), flush=True)
    time.sleep(600)
"""


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as f:  # a zombie waiting for its reaper counts as gone
        return f.read().split()[2] != "Z"


def _parent_of(proc: Path) -> int | None:
    try:
        return int((proc / "stat").read_text().rsplit(")", 1)[1].split()[1])
    except (OSError, IndexError, ValueError):
        return None


@pytest.mark.skipif(not Path("/proc").exists(), reason="uses /proc")
def test_pool_workers_exit_when_the_parent_is_killed(tmp_path):
    script = tmp_path / "pool.py"
    script.write_text(_POOL.format(root=str(ROOT)))
    parent = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    workers = [int(x) for x in parent.stdout.readline().split()]
    assert workers and all(_alive(w) for w in workers)
    children = [int(p.name) for p in Path("/proc").iterdir() if p.name.isdigit() and _parent_of(p) == parent.pid]
    workers = sorted(set(workers) | set(children))  # the pool and multiprocessing's resource tracker
    assert len(workers) >= 3
    parent.send_signal(signal.SIGKILL)
    parent.wait()
    deadline = time.time() + 20
    while time.time() < deadline and any(_alive(w) for w in workers):
        time.sleep(0.2)
    assert not any(_alive(w) for w in workers)


def test_a_read_only_home_still_imports_with_one_warning(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(HOME="/proc/no-such-home", XDG_CACHE_HOME="", TMPDIR=str(tmp_path))
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    code = "import bearing_env, numba; print(numba.config.CACHE_DIR)"
    p = subprocess.run([sys.executable, "-c", code], cwd=cwd, env=env, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip().startswith(str(tmp_path)) and p.stderr.count("not writable") == 1
    assert list(cwd.iterdir()) == []  # an empty XDG_CACHE_HOME does not put the cache in the working directory


@pytest.mark.parametrize("planted", ["world-writable", "link", "group-readable"])
def test_a_planted_cache_fallback_is_emptied_refused_or_narrowed(tmp_path, planted):
    """With the home cache unwritable the cache falls back to TMPDIR/bearing-formation-UID: a folder
    others could write into is emptied before use (its pickles could be anyone's), a link is refused,
    a folder of ours only readable by others is narrowed to 0700."""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(HOME="/proc/no-such-home", XDG_CACHE_HOME="", TMPDIR=str(tmp_path))
    fallback = tmp_path / f"bearing-formation-{os.getuid()}"
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    if planted == "link":
        fallback.symlink_to(elsewhere)
    else:
        fallback.mkdir()
        (fallback / "planted.nbi").write_text("pickled code")
        fallback.chmod(0o777 if planted == "world-writable" else 0o750)
    code = "import bearing_env, numba; print(numba.config.CACHE_DIR)"
    p = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    if planted == "link":
        assert p.returncode != 0 and "is a link or another user's folder" in p.stderr
        assert list(elsewhere.iterdir()) == []
        return
    assert p.returncode == 0, p.stderr
    assert stat.S_IMODE(fallback.stat().st_mode) == 0o700
    assert (fallback / "planted.nbi").exists() == (planted == "group-readable")


@pytest.mark.slow
def test_hostile_actions_never_emit_nan():
    """Actions up to 1e6, denormals, signed zeros and sign flips every step, on a 2-D two-link, a
    payload and a 3-D gravity scenario: every observation and reward stays finite."""
    rng = np.random.default_rng(0)
    steps = 0
    for name in ("paper_case1", "payload_friction", "gravity3d_f4"):
        env = bearing_env.VectorBearingEnv(name, num_worlds=256, u_max=1e6, max_cycles=800)
        obs, _ = env.reset(seed=0)
        shape = (env.num_worlds, env.n_f, env.d)
        for _ in range(800):
            scale = rng.choice([0.0, 5e-324, 1e-310, 1.0, 1e3, 1e6], size=shape)
            u = scale * rng.choice([-1.0, 1.0], size=shape)
            obs, rew, term, trunc, info = env.step(u)
            assert np.isfinite(obs).all() and np.isfinite(rew).all()
            steps += env.num_worlds
            if (term | trunc).any():
                obs, _ = env.reset_worlds(term | trunc)
    assert steps >= 6e5


@pytest.mark.slow
def test_the_wheel_ships_checkpoints_and_tuned_gains_and_no_stray_package(tmp_path):
    import zipfile

    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            str(ROOT),
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(tmp_path),
        ],
        check=True,
        timeout=300,
    )
    names = zipfile.ZipFile(next(tmp_path.glob("*.whl"))).namelist()
    shipped = {
        str(f.relative_to(ROOT))
        for f in (ROOT / "agents" / "checkpoints").glob("*/*")
        if f.suffix in (".zip", ".pt", ".json")
    }
    assert len(shipped) >= 4 * 2 * 5 * 2 and shipped <= set(names)  # >= 4 entries x 2 d x 5 seeds x (zip, config)
    assert {str(f.relative_to(ROOT)) for f in (ROOT / "agents" / "searches").glob("*.json")} <= set(names)
    assert any(n.startswith("baselines/tuned/") and n.endswith(".json") for n in names)
    top = {n.split("/")[0] for n in names if not n.split("/")[0].endswith((".dist-info", ".data"))}
    assert top == {"bearing_env", "baselines", "agents", "benchmark"}, top


_BOUNDSCHECK = """
import sys
import numpy as np
import bearing_env
from bearing_env import VectorBearingEnv
from bearing_env.rollout import rollout
from baselines import make_baseline
for scen in ("paper_case1", "gravity3d_f4"):
    for name in filter(None, sys.argv[1].split(",")):
        r = rollout(make_baseline(name), VectorBearingEnv(scen, num_worlds=3, max_cycles=20), seed=0)
        assert np.isfinite(r.position_error).all()
    if sys.argv[2] != "steps":
        continue
    env = VectorBearingEnv(scen, num_worlds=2, max_cycles=20, obs_max_degree=9)
    env.reset(seed=1)
    for k in range(20):
        env.step(np.ones((2, env.n_f, env.d)))
    pz = bearing_env.parallel_env(scen, max_cycles=5)
    pz.reset(seed=0)
    for k in range(5):
        pz.step({a: np.zeros(env.d) for a in pz.agents})
print("ok")
"""


@pytest.mark.slow
@pytest.mark.parametrize(
    "laws,steps",
    [("pd,pid", "-"), ("smooth+projection,sampled+prior", "-"), ("", "steps")],
    ids=["pid-family", "adaptive-family", "steps"],
)
def test_kernels_stay_in_bounds_under_numba_boundscheck(tmp_path, laws, steps):
    """The public paths (env step, fused rollouts of each law family, ParallelEnv, padded layouts)
    compiled with bounds checks: an out-of-bounds index raises IndexError instead of reading memory.
    One process per test (each compiles for about half a minute; in one test they took over one)."""
    env = dict(os.environ, NUMBA_BOUNDSCHECK="1", NUMBA_OPT="0", NUMBA_CACHE_DIR=str(tmp_path))  # OPT 0: compiles fast
    p = subprocess.run(
        [sys.executable, "-c", _BOUNDSCHECK, laws, steps], env=env, capture_output=True, text=True, timeout=600
    )
    assert p.returncode == 0 and p.stdout.strip() == "ok", p.stderr[-3000:]


@pytest.mark.slow
def test_ctrl_c_ends_a_leaderboard_with_one_line_exit_130_and_the_old_output_intact(tmp_path):
    """SIGINT while the jobs run: one line on stderr, exit 130, the previous run's folder as it was,
    no staging folder left (the resumable shards stay, by design)."""
    out = tmp_path / "lb"
    with staged_dir(out) as d:
        write_text(d / "leaderboard.md", "the previous run")
    cmd = [
        sys.executable,
        "-m",
        "benchmark.cli",
        "leaderboard",
        "--suite",
        "smoke",
        "--workers",
        "1",
        "--no-progress",
        "--out",
        str(out),
    ]
    # SIGINT at its default in the child: a runner started in the background by a non-interactive shell
    # ignores SIGINT, that disposition survives exec, and Python then installs no KeyboardInterrupt handler
    p = subprocess.Popen(
        cmd,
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    shards = tmp_path / ".lb.shards"
    t0 = time.time()
    while not (shards.is_dir() and any(shards.iterdir())) and time.time() - t0 < 120 and p.poll() is None:
        time.sleep(0.1)  # interrupt once the first job has finished: mid-run
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    assert err.strip().splitlines() == ["bearing leaderboard: interrupted; earlier output is unchanged"], err
    assert (out / "leaderboard.md").read_text() == "the previous run"
    assert sorted(q.name for q in tmp_path.iterdir()) == [".lb.shards", "lb"]


@pytest.mark.slow  # one sandboxed episode (~30 s)
def test_a_module_factory_from_the_working_folder_runs_and_a_missing_one_is_refused_at_once(tmp_path, monkeypatch):
    """`bearing ... --policy mymod:factory` finds mymod.py in the working folder (the followers, sandboxed, are
    handed that folder read-only); a module on no path is refused in the parent, before any process starts,
    naming the module."""
    from benchmark import cli
    from benchmark.entries import entries_from

    (tmp_path / "mymod.py").write_text(
        "from baselines import make_baseline\n\n\ndef factory():\n    return make_baseline('pd')\n"
    )
    os.chmod(tmp_path, 0o755)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "path", [p for p in sys.path if p and os.path.realpath(p) != str(tmp_path.resolve())])
    with pytest.raises(ValueError, match="no module 'mymod' in the working folder or on the import path"):
        entries_from(["mymod:factory"])  # not on this process's path: refused without starting anything
    assert cli.main(["rollout", "--policy", "nosuchmod:factory", "--scenario", "smoke_noise", "--out", "o"]) == 2
    assert cli.main(["rollout", "--policy", "mymod:factory", "--scenario", "smoke_noise", "--out", "o"]) == 0
    assert json.loads((tmp_path / "o" / "smoke_noise_mymod-factory.json").read_text())["finite"]
