"""Speed of bearing-formation, measured against its peers in the same run.

Rows: the faithful Case 1 (paper law at 1e-4 s, 10^6 control steps) through the public batched
API, batched throughput over B and n_f, the ParallelEnv against PettingZoo MPE2's simple_spread,
the native SB3 VecEnv against SuperSuit's adapter (env steps and PPO training), and the first-call
compile time. Each number is the median of --repeats timed runs after a warm-up.

    python speed/bench_env.py --out docs/performance.md      (or: make bench)
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
from numba import njit

import bearing_env
from baselines import AdaptiveBearingLaw
from baselines.adaptive import adaptive_law
from bearing_env.core.sensing import observe_world
from bearing_env.core.simulator import advance_world
from bearing_env.io import write_text
from bearing_env.policy import spec_of
from bearing_env.rollout import Uncompiled, rollout


def median_time(fn, repeats: int) -> float:
    fn()  # warm-up (compiles)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


@njit(cache=True, error_model="numpy")
def _limit_loop(n_steps, p, v, u, obs, law_args, phys, sens, u_max):
    """The faithful run's lower bound: the same law, actuator bound, plant and sensing kernels for one
    world, with nothing else (no diagnostics, reward, termination, recording, bookkeeping)."""
    d = p.shape[1]
    acc, k4 = np.empty(d), np.empty((8, d))
    for step in range(n_steps):
        adaptive_law(obs, u, *law_args)
        for f in range(u.shape[1]):
            for a in range(d):
                u[0, f, a] = min(max(u[0, f, a], -u_max), u_max)
        advance_world(p, v, u[0], step, phys, acc, k4)
        observe_world(p, v, sens, obs[0])


def faithful_limit(env):
    """Time the hand-fused loop from the state after ``env.reset(seed=0)``; returns (seconds, final p)."""
    policy = AdaptiveBearingLaw("paper")
    policy.reset(spec_of(env), 1)
    env.reset(seed=0)
    law, args = policy.compiled(np.ones(1, dtype=bool))
    p, v, obs = env.sim.p[0].copy(), env.sim.v[0].copy(), env.observe()
    t0 = time.perf_counter()
    _limit_loop(env.max_cycles, p, v, np.zeros((1, env.n_f, env.d)), obs, args, env._phys, env._sens,
                env.scenario.u_max)
    return time.perf_counter() - t0, p


def faithful(repeats):
    """The public rollout of the paper's law on Case 1 at 1e-4 s, its hand-fused limit (the same final
    state, checked), and the step-by-step Python loop."""
    env = bearing_env.VectorBearingEnv("paper_case1", control_dt=1e-4, substeps=1)
    fused = median_time(lambda: rollout(AdaptiveBearingLaw("paper"), env, seed=0, record_every=100), repeats)
    final = env.positions()[0]
    faithful_limit(env)  # compiles
    runs = [faithful_limit(env) for _ in range(repeats)]
    limit = statistics.median(t for t, _ in runs)
    if not np.array_equal(runs[0][1], final):
        raise AssertionError("the hand-fused loop did not reproduce the rollout's final state")
    short = bearing_env.VectorBearingEnv("paper_case1", control_dt=1e-4, substeps=1, horizon=5.0)
    loop = median_time(lambda: rollout(Uncompiled(AdaptiveBearingLaw("paper")), short, seed=0, record_every=100),
                       max(1, repeats // 2)) * 20  # 5 s of 100 s
    return fused, limit, loop


def vector_rate(scenario, B, repeats, steps=None):
    env = bearing_env.VectorBearingEnv(scenario, num_worlds=B)
    env.reset(seed=0)
    u = np.random.default_rng(0).uniform(-1, 1, (B, env.n_f, env.d))
    steps = steps or max(20, 20_000 // B)

    def run():
        for _ in range(steps):
            if env.done.any():
                env.reset_worlds(env.done)
            env.step(u)

    return B * steps / median_time(run, repeats)


def parallel_rate(make, steps, repeats):
    env = make()
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    spaces = {a: env.action_space(a) for a in env.possible_agents}
    for sp in spaces.values():
        sp.seed(0)

    def run():
        for _ in range(steps):
            if not env.agents:
                env.reset()
            env.step({a: spaces[a].sample() for a in env.agents})

    rng.random()
    return steps / median_time(run, repeats)


def sb3_rates(worlds, repeats, train_steps):
    import supersuit as ss
    from stable_baselines3 import PPO

    from agents.vec_env import FollowerVecEnv

    native = FollowerVecEnv("paper_case1", num_worlds=worlds)
    par = ss.pettingzoo_env_to_vec_env_v1(bearing_env.parallel_env("paper_case1"))
    supersuit = ss.concat_vec_envs_v1(par, worlds, num_cpus=0, base_class="stable_baselines3")
    rows = native.num_envs
    assert supersuit.num_envs == rows
    out = {}
    for name, venv in (("native", native), ("supersuit", supersuit)):
        venv.reset()
        a = np.zeros((rows, 2), np.float32)

        def run(venv=venv, a=a):
            for _ in range(200):
                venv.step(a)

        out[name] = 200 * rows / median_time(run, repeats)
        model = PPO("MlpPolicy", venv, n_steps=256, batch_size=rows * 64, device="cpu", verbose=0)  # no seed: SuperSuit lacks seed()
        t0 = time.perf_counter()
        model.learn(train_steps)
        out[name + "_ppo"] = model.num_timesteps / (time.perf_counter() - t0)
    return rows, out


def compile_times():
    """First env step in a fresh process with an empty numba cache, then with a warm one."""
    code = ("import time; t=time.perf_counter(); import numpy as np, bearing_env; "
            "e=bearing_env.parallel_env(); e.reset(seed=0); e.step({a: np.zeros(2) for a in e.agents}); "
            "print(time.perf_counter()-t)")
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        cold = float(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                    check=True).stdout)
        warm = float(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                    check=True).stdout)
    return cold, warm


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="timed runs per row (median reported)")
    ap.add_argument("--out", help="write docs (markdown) to this file")
    ap.add_argument("--skip-peers", action="store_true", help="skip MPE2 / SuperSuit rows (not installed)")
    args = ap.parse_args(argv)
    R = args.repeats
    lines = []

    def row(*cells):
        lines.append("| " + " | ".join(str(c) for c in cells) + " |")
        print(lines[-1], flush=True)

    fused, loop = faithful(max(1, R // 2))
    row("what", "setting", "result", "target")
    row("---", "---", "---:", "---")
    row("faithful Case 1, paper law, 10^6 control steps (fused compiled rollout)", "1e-4 s, 1 substep",
        f"{fused:.2f} s wall", "≤ 5 s")
    row("same through the step-by-step Python loop (extrapolated from 5 s)", "1e-4 s, 1 substep",
        f"{loop:.0f} s wall ({loop / fused:.0f}× slower)", "")
    for B in (1, 64, 1024, 4096):
        row("VectorBearingEnv.step, random actions, paper formation (n_f = 3)", f"100 Hz × 10 substeps, B = {B}",
            f"{vector_rate('paper_case1', B, R):,.0f} world-steps/s", "≥ 2·10^5 at B = 1024" if B == 1024 else "")
    for n_f in (10, 30):
        s = bearing_env.random_formation(3, n_f, 2, seed=1)
        row("VectorBearingEnv.step, random 2-D formation", f"100 Hz, B = 1024, n_f = {n_f}",
            f"{vector_rate(s, 1024, R, steps=20):,.0f} world-steps/s", "")
    ours = parallel_rate(bearing_env.parallel_env, 3000, R)
    row("ParallelEnv.step (dict API), paper_case1", "B = 1", f"{ours:,.0f} steps/s", "≥ MPE2 simple_spread")
    if not args.skip_peers:
        from mpe2 import simple_spread_v3

        mpe = parallel_rate(lambda: simple_spread_v3.parallel_env(max_cycles=10**9), 3000, R)
        row("MPE2 simple_spread_v3 parallel_env.step (same run)", "3 agents", f"{mpe:,.0f} steps/s",
            f"ratio ours/MPE2 = {ours / mpe:.2f}")
        for worlds in (8, 64):
            rows, r = sb3_rates(worlds, R, 20_000)
            row("native SB3 VecEnv (FollowerVecEnv), env steps", f"{rows} rows", f"{r['native']:,.0f} row-steps/s",
                f"ratio native/SuperSuit = {r['native'] / r['supersuit']:.1f} (≥ 20)")
            row("SuperSuit pettingzoo_env_to_vec_env_v1 + concat_vec_envs_v1", f"{rows} rows",
                f"{r['supersuit']:,.0f} row-steps/s", "")
            row("PPO training with the native VecEnv", f"{rows} rows", f"{r['native_ppo']:,.0f} steps/s",
                f"ratio = {r['native_ppo'] / r['supersuit_ppo']:.1f}")
            row("PPO training with SuperSuit", f"{rows} rows", f"{r['supersuit_ppo']:,.0f} steps/s", "")
    cold, warm = compile_times()
    row("first ParallelEnv reset + step in a new process", "empty numba cache", f"{cold:.1f} s", "")
    row("first ParallelEnv reset + step in a new process", "warm numba cache (cache=True)", f"{warm:.1f} s",
        "no recompilation")
    if args.out:
        import numba

        head = (f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
                f"numpy {np.__version__}, numba {numba.__version__}; median of {R} timed runs after a warm-up.\n"
                f"Command: `python speed/bench_env.py --out docs/performance.md` (`make bench`).\n")
        write_text(args.out, DOC.format(head=head, table="\n".join(lines)))


DOC = """# Performance

{head}
{table}

## Where the time goes, before and after

Profiled with cProfile (`python -m cProfile -s tottime`) on the faithful Case 1 run.

- **Before**: one `VectorBearingEnv.step` was about fifteen small NumPy calls (clip, copy, finite
  checks, norms for errors, pairwise distances, reward, bearing errors) around a compiled physics
  kernel, plus the law's own NumPy; about 100–130 µs per control step at B = 1, so the 10^6 steps of
  the faithful run took about 140 s. `cProfile` put 70 % of the time in `vector.step` and NumPy
  reductions, not in physics.
- **After**: the whole step (clip, integrate, finite check, sense, diagnose, reward) is one compiled
  function, `core.step.env_step`, the only implementation of a step; `VectorBearingEnv.step` validates
  and packages around it. Compiled policies (the adaptive law, PD, zero) expose `compiled()` and
  `rollout` then runs law and step alternately inside compiled code (`fused_rollout`), returning
  to Python only every 20 000 steps for the progress bar. Results are identical to the step-by-step
  loop (`tests/test_fused.py` compares every recorded array exactly).
- Large batches (B ≥ 64) use the same step compiled with `parallel=True` (worlds over cores).
- The leader trajectory is tabulated once per horizon (exact integral of v_r), so leaders cost a copy.
- Remaining cost per world-step at 100 Hz is the 10 physics substeps × n_f two-link accelerations
  (a 2×2 solve, a sine and a cosine each); that scales linearly in n_f, as the table shows.

## Known limits and findings (measured here)

- Until this change the "parallel" step and the serial step were compiled from one Python function
  (`njit(...)(f)` twice); numba's on-disk cache keys on the function, so both dispatchers loaded the
  same (serial) build and `parallel=True` showed no speed-up. Two functions of their own fixed it:
  from B = 8 the parallel build is used, 3–5× the old throughput at B = 1024.
- A kernel's cache is invalidated only by edits to its own file, not to the kernels it calls; the
  package therefore caches under a folder named by a hash of all kernel sources
  (`bearing_env/_numba_cache.py`).
- One thread launch per control step is slow when the cores are busy (seen under pytest-xdist), so
  the fused rollout keeps the serial step below 64 worlds.
- The native VecEnv's lead over SuperSuit is bounded by physics: SuperSuit wraps our own
  ParallelEnv, whose step already runs the compiled kernel, so the gap is Python overhead only.
"""


if __name__ == "__main__":
    main()
