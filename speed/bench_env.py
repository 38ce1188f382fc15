"""Speed of bearing-formation, measured against its peers in the same run.

Sections: batched throughput against VMAS (the batched MARL simulator BenchMARL users pick), the
faithful Case 1 (paper law at 1e-4 s, 10^6 control steps) through the public rollout against a
hand-fused loop of the same kernels, the ParallelEnv against PettingZoo MPE2, the native SB3 VecEnv
against SuperSuit's adapter, training throughput (speed/bench_train.py), and cold against warm starts
(speed/bench_cold.py adds `make leaderboard`). Each number is the median of --repeats timed runs
after a warm-up; ratios are of two medians of the same run.

``--quick`` measures the ratios only (a few minutes): ours against VMAS at B = 1024, the faithful
rollout against its hand-fused limit, the ParallelEnv against MPE2, the native VecEnv against
SuperSuit's (environment steps), RL evaluation against analytic entries, and the first reset + step
of a fresh process on the warm cache; it writes a page of its own, not docs/performance.md.

    python speed/bench_env.py --out docs/performance.md             (or: make bench-full)
    python speed/bench_env.py --quick --out results/bench/quick.md  (or: make bench)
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
from timing import check_section, interleaved, marks, median_time, replace_section

import bearing_env
from baselines import AdaptiveBearingLaw
from bearing_env.core.elementary import sincos
from bearing_env.io import machine
from bearing_env.policy import spec_of
from bearing_env.rollout import Uncompiled, rollout


@njit(cache=True, error_model="numpy")
def _hand_fused(n_steps, p, v, eta, th, u_max, prm, phys, nb, degree, g_star):
    """The faithful run written by hand for one 2-D world of two-link followers: the paper's law
    (exact sgn; η, Θ̂ by Euler), the actuator bound, semi-implicit Euler of the plant, the leaders'
    table, in scalars with nothing else (no observation vector, errors, reward, termination, trace).
    Operations are in the kernels' order, so the final state equals the rollout's bit for bit."""
    n_l, n = phys.n_l, p.shape[0]
    u = np.empty((n - n_l, 2))
    for step in range(n_steps):
        for f in range(n - n_l):  # the law, on the current state
            i = n_l + f
            e0 = 0.0
            e1 = 0.0
            for k in range(degree[f]):
                j = nb[f, k]
                dist = max(np.sqrt((p[j, 0] - p[i, 0]) ** 2 + (p[j, 1] - p[i, 1]) ** 2), 1e-12)
                g0 = (p[j, 0] - p[i, 0]) / dist
                g1 = (p[j, 1] - p[i, 1]) / dist
                gv = g0 * (v[j, 0] - v[i, 0]) + g1 * (v[j, 1] - v[i, 1])
                r0 = ((v[j, 0] - v[i, 0]) - g0 * gv) / dist
                r1 = ((v[j, 1] - v[i, 1]) - g1 * gv) / dist
                s0, s1 = np.sign(r0), np.sign(r1)
                gs = g0 * s0 + g1 * s1
                e0 += prm.k_p * (g0 - g_star[f, k, 0]) + prm.k_v * r0 + prm.gamma * (s0 - g0 * gs)
                e1 += prm.k_p * (g1 - g_star[f, k, 1]) + prm.k_v * r1 + prm.gamma * (s1 - g1 * gs)
            sn, c = sincos(p[i, 1])  # the kernels' libm-free sin and cos (bearing_env.core.elementary)
            x0, x1 = eta[f, 0], eta[f, 1]
            y01 = 2.0 * c * e0 + c * e1 - sn * v[i, 1] * x0 - sn * (v[i, 0] + v[i, 1]) * x1
            y11 = c * e0 + sn * v[i, 0] * x0
            y12 = e0 + e1
            q0, q1 = v[i, 0] - x0, v[i, 1] - x1
            u0 = e0 - prm.beta * np.sign(q0) - prm.k_s * q0 + e0 * th[f, 0] + y01 * th[f, 1] + e1 * th[f, 2]
            u1 = e1 - prm.beta * np.sign(q1) - prm.k_s * q1 + 0.0 * th[f, 0] + y11 * th[f, 1] + y12 * th[f, 2]
            th[f, 0] -= prm.dt * prm.lam[0] * (0.0 + e0 * q0 + 0.0 * q1)
            th[f, 1] -= prm.dt * prm.lam[1] * (0.0 + y01 * q0 + y11 * q1)
            th[f, 2] -= prm.dt * prm.lam[2] * (0.0 + e1 * q0 + y12 * q1)
            eta[f, 0] += prm.dt * e0
            eta[f, 1] += prm.dt * e1
            u[f, 0] = min(max(u0, -u_max), u_max)
            u[f, 1] = min(max(u1, -u_max), u_max)
        for f in range(n - n_l):  # the plant under the held u
            i = n_l + f
            t = phys.theta[f]
            sn, c = sincos(p[i, 1])
            ts = t[1] * sn
            m00, m01, m11 = t[0] + 2.0 * t[1] * c + phys.payload, t[2] + t[1] * c, t[2] + phys.payload
            r0 = u[f, 0] - phys.friction * v[i, 0] + ts * (v[i, 1] * v[i, 0] + (v[i, 0] + v[i, 1]) * v[i, 1])
            r1 = u[f, 1] - phys.friction * v[i, 1] - ts * v[i, 0] * v[i, 0]
            det = m00 * m11 - m01 * m01
            v[i, 0] += phys.h * ((m11 * r0 - m01 * r1) / det)
            p[i, 0] += phys.h * v[i, 0]
            v[i, 1] += phys.h * ((m00 * r1 - m01 * r0) / det)
            p[i, 1] += phys.h * v[i, 1]
        for i in range(n_l):
            for a in range(2):
                p[i, a] = phys.p_l0[i, a] + phys.leader_disp[step + 1, a]
                v[i, a] = phys.leader_vel[step + 1, a]


def faithful_limit(env):
    """Time the hand-fused loop from the state after ``env.reset(seed=0)``; returns (seconds, final p)."""
    policy = AdaptiveBearingLaw("paper")
    policy.reset(spec_of(env), 1)
    env.reset(seed=0)
    _, (eta, theta_hat, prm) = policy.compiled(np.ones(1, dtype=bool))
    assert prm.eps == 0 and not (prm.project or prm.normalise) and prm.sigma == prm.dead_zone == prm.eta_dot_max == 0
    p, v = env.sim.p[0].copy(), env.sim.v[0].copy()
    sens = env._sens
    t0 = time.perf_counter()
    _hand_fused(
        env.max_cycles,
        p,
        v,
        eta[0].copy(),
        theta_hat[0].copy(),
        env.scenario.u_max,
        prm,
        env._phys,
        sens.neighbours,
        sens.degree,
        sens.g_star,
    )
    return time.perf_counter() - t0, p


def faithful(repeats, loop: bool = True):
    """The public rollout of the paper's law on Case 1 at 1e-4 s and its hand-fused limit, timed in
    turns (interleaved: a slow minute of the machine hits both alike), the limit's final state checked
    against the rollout's; and (``loop``) the step-by-step Python loop, else None."""
    env = bearing_env.VectorBearingEnv("paper_case1", control_dt=1e-4, substeps=1)

    def public():
        t0 = time.perf_counter()
        rollout(AdaptiveBearingLaw("paper"), env, seed=0, record_every=100)
        return time.perf_counter() - t0

    t = interleaved({"fused": public, "limit": lambda: faithful_limit(env)[0]}, repeats)
    public()
    final = env.positions()[0]  # before faithful_limit, which resets env
    if not np.array_equal(faithful_limit(env)[1], final):
        raise AssertionError("the hand-fused loop did not reproduce the rollout's final state")
    if not loop:
        return t["fused"], t["limit"], None
    short = bearing_env.VectorBearingEnv("paper_case1", control_dt=1e-4, substeps=1, horizon=5.0)
    loop = (
        median_time(
            lambda: rollout(Uncompiled(AdaptiveBearingLaw("paper")), short, seed=0, record_every=100),
            max(1, repeats // 2),
        )
        * 20
    )  # 5 s of 100 s
    return t["fused"], t["limit"], loop


# world-steps per timed run of a batched simulator (ours and VMAS alike): 2·10^5 keeps each run at tens of
# milliseconds or more, where 2·10^4 (20 steps at B = 1024, ~7 ms) let thread wake-ups and a busy minute decide;
# at most 800 steps a run (5.1·10^4 world-steps at B = 64): 3 125 steps of VMAS's navigation at B = 64 took 9-41 s
# a run, more than a third of make bench-full; 800 steps are tens of milliseconds of ours and seconds of VMAS's
WORLD_STEPS, MAX_STEPS = 200_000, 800


def run_steps(B: int) -> int:
    """Steps per timed run of B worlds."""
    return min(MAX_STEPS, max(20, WORLD_STEPS // B))


# random actions cycle through a bank drawn before timing (a policy's actions change every step; drawing
# them inside the timed loop would time the random generator), centred so that they sum to zero: a bank's
# mean is a constant force over a whole run, which drove followers away until most steps also reset ended
# worlds.
ACTION_BANK = 16


def centred(bank):
    """The bank minus its mean action (per world and agent): cycling through it exerts no net force."""
    return bank - bank.mean(axis=0, keepdims=True)


def vector_runner(scenario, B):
    """One timed run of VectorBearingEnv.step (random actions from a bank, ended worlds reset, as a
    training loop) → world-steps/s."""
    env = bearing_env.VectorBearingEnv(scenario, num_worlds=B)
    env.reset(seed=0)
    bank = centred(np.random.default_rng(0).uniform(-1, 1, (ACTION_BANK, B, env.n_f, env.d)))
    steps = run_steps(B)

    def run():
        t0 = time.perf_counter()
        for k in range(steps):
            if env.done.any():
                env.reset_worlds(env.done)
            env.step(bank[k % ACTION_BANK])
        return B * steps / (time.perf_counter() - t0)

    return run


def vmas_runner(scenario, B):
    """One timed run of VMAS's env.step on the CPU (torch, all cores), its own random actions from a
    bank (halved, so that the centred bank stays within VMAS's action range) → world-steps/s."""
    import vmas

    env = vmas.make_env(scenario, num_envs=B, device="cpu", continuous_actions=True, seed=0)
    env.reset()
    import torch

    drawn = [0.5 * torch.stack([env.get_random_action(a) for _ in range(ACTION_BANK)]) for a in env.agents]
    bank = [list(step) for step in zip(*(centred(x) for x in drawn))]  # bank[k][agent]
    steps = run_steps(B)

    def run():
        t0 = time.perf_counter()
        for k in range(steps):
            env.step(bank[k % ACTION_BANK])
        return B * steps / (time.perf_counter() - t0)

    return run


# the like-for-like point-mass case: the paper formation with double-integrator followers, one substep
POINT_MASS = dict(model=bearing_env.FollowerModel("double_integrator"), substeps=1)


def parallel_rate(make, steps, repeats):
    env = make()
    env.reset(seed=0)
    spaces = {a: env.action_space(a) for a in env.possible_agents}
    for sp in spaces.values():
        sp.seed(0)

    def run():
        for _ in range(steps):
            if not env.agents:
                env.reset()
            env.step({a: spaces[a].sample() for a in env.agents})

    return steps / median_time(run, repeats)


def sb3_rates(worlds, repeats, train_steps: int | None):
    """Row-steps/s of the native SB3 VecEnv and SuperSuit's adapter, and (``train_steps``) PPO's
    training steps/s on each."""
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
        if not train_steps:
            continue
        # no seed: SuperSuit's vector env lacks seed()
        model = PPO("MlpPolicy", venv, n_steps=256, batch_size=rows * 64, device="cpu", verbose=0)
        t0 = time.perf_counter()
        model.learn(train_steps)
        out[name + "_ppo"] = model.num_timesteps / (time.perf_counter() - t0)
    return rows, out


FIRST_STEP = (
    "import time; t=time.perf_counter(); import numpy as np, bearing_env; "
    "e=bearing_env.parallel_env(); e.reset(seed=0); e.step({a: np.zeros(2) for a in e.agents}); "
    "print(time.perf_counter()-t)"
)


def first_step(env: dict) -> float:
    """Seconds of the first ParallelEnv reset + step in a fresh process with environment ``env`` (import
    included)."""
    return float(
        subprocess.run([sys.executable, "-c", FIRST_STEP], env=env, capture_output=True, text=True, check=True).stdout
    )


def first_step_times(repeats):
    """:func:`first_step` on an empty numba cache (min(repeats, 2) runs, each about 25 s of compiling), and
    after one `bearing warmup` (what make runs after installing; one run: 2-3 minutes of compiling, whose
    spread is small beside it) in ``repeats`` fresh processes."""
    cold = []
    for _ in range(min(repeats, 2)):
        with tempfile.TemporaryDirectory() as cache:
            cold.append(first_step(dict(os.environ, NUMBA_CACHE_DIR=cache)))
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "benchmark.cli", "warmup"], env=env, capture_output=True, check=True)
        warmup = time.perf_counter() - t0
        warm = [first_step(env) for _ in range(repeats)]
    return statistics.median(cold), warmup, statistics.median(warm)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="timed runs per row (median reported)")
    ap.add_argument("--out", help="the page whose marked sections this run rewrites (docs/performance.md)")
    ap.add_argument("--skip-peers", action="store_true", help="skip VMAS / MPE2 / SuperSuit rows (not installed)")
    ap.add_argument("--skip-train", action="store_true", help="skip the training-throughput table")
    ap.add_argument("--train-steps", type=int, default=50_000, help="PPO steps per training run")
    ap.add_argument("--quick", action="store_true", help="the ratios only, into a page of their own (module docstring)")
    args = ap.parse_args(argv)
    for name in SECTIONS if args.out and not args.quick else ():  # the page holds the prose: refused before timing
        check_section(args.out, name)
    import torch

    torch.set_num_threads(os.cpu_count() or 1)
    sections: dict[str, list[str]] = {}
    try:
        _measure(args, sections)
    except KeyboardInterrupt:
        print(f"interrupted: {args.out or 'nothing'} holds the sections measured so far", file=sys.stderr)
        return 130
    return 0


SECTIONS = ("head", "batched", "ratios", "faithful", "pettingzoo", "train", "render", "cold", "rl_eval", "profile")
QUICK = {  # --quick's sections, in its page's order
    "ratios": "The ratios",
    "batched": "Batched throughput (world-steps/s)",
    "faithful": "The faithful rollout against its hand-fused limit",
    "pettingzoo": "The ParallelEnv and the SB3 VecEnv against MPE2 and SuperSuit",
    "rl_eval": "Learned entries against analytic ones",
    "cold": "The first step of a fresh process",
}
NOT_MEASURED = "*not measured*: the run stopped before this section."


def _write(args, sections: dict, done: bool, took: dict | None = None) -> None:
    """The measured sections of docs/performance.md (the page holds the prose; each section is a marked
    block, ``speed/timing.replace_section``), written after every section: an interrupted run leaves a page
    whose unreached sections say *not measured* and whose head says it is partial; ``took`` is the wall
    seconds of each section."""
    if not args.out:
        return
    import numba
    import torch

    vmas_v = ""
    if not args.skip_peers and "batched" in sections:
        import vmas

        vmas_v = f", VMAS {vmas.__version__}"
    head = (
        f"Machine: {machine()['cpu']} ({platform.machine()}), {os.cpu_count()} cores, Python "
        f"{platform.python_version()}, "
        f"numpy {np.__version__}, numba {numba.__version__}, torch {torch.__version__}{vmas_v}; median of "
        f"{args.repeats} timed runs after a warm-up, ratios of two medians of the same run.\nCommand: "
        + (
            f"`python speed/bench_env.py --quick --out {args.out}` (`make bench`; everything: `make bench-full`)."
            if args.quick
            else "`python speed/bench_env.py --out docs/performance.md` (`make bench-full`)."
        )
        + ("" if done else "\n\n**Partial page**: the run stopped before the sections marked *not measured*.")
    )
    if took:
        head += (
            "\nWall time of each section in this run: "
            + ", ".join(f"{name} {s:.0f} s" for name, s in took.items())
            + f"; {sum(took.values()):.0f} s in all."
        )
    texts = {"head": head} | {k: "\n".join(v) for k, v in sections.items()}
    if args.quick:  # a page of its own
        from bearing_env.io import write_text

        parts = ["# Quick bench", head] + [f"## {title}\n\n{texts.get(k, NOT_MEASURED)}" for k, title in QUICK.items()]
        write_text(args.out, "\n\n".join(parts) + "\n")
        return
    for name in SECTIONS:
        begin, end = marks(name)
        text = texts.get(name, NOT_MEASURED)
        replace_section(args.out, name, text if text.startswith(begin) else f"{begin}\n{text}\n{end}")


def _measure(args, sections: dict) -> None:
    """Every section in turn, each printed row by row and written to --out as soon as it is complete,
    with its wall time."""
    R = args.repeats
    took: dict[str, float] = {}
    last = time.perf_counter()

    def done(name: str, lines=None) -> None:
        nonlocal last
        if lines is not None:
            sections[name] = list(lines)
        now = time.perf_counter()
        took[name], last = now - last, now
        print(f"[{name}: {took[name]:.0f} s]", file=sys.stderr, flush=True)
        _write(args, sections, done=name == ("rl_eval" if args.quick else "train"), took=took)

    def table(name, header):
        sections[name] = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]

    def row(name, *cells):
        sections[name].append("| " + " | ".join(str(c) for c in cells) + " |")
        print(sections[name][-1], flush=True)

    sizes = (1024,) if args.quick else (64, 1024, 4096)
    table("batched", ["simulator", "scenario", *(f"B = {B}" for B in sizes)])
    point_mass = bearing_env.make_scenario("paper_case1", **POINT_MASS)
    rows = {
        "paper": ("VectorBearingEnv", "paper formation, two-link followers, 100 Hz × 10 substeps"),
        "point": ("VectorBearingEnv", "paper formation, double-integrator followers, 1 substep"),
    }
    if not args.skip_peers:
        rows |= {name: ("VMAS (torch CPU)", name) for name in ("simple_spread", "navigation")}
    rate = {}
    for B in sizes:
        runners = {"paper": vector_runner("paper_case1", B), "point": vector_runner(point_mass, B)}
        if not args.skip_peers:
            runners |= {name: vmas_runner(name, B) for name in ("simple_spread", "navigation")}
        for k, r in interleaved(runners, R).items():
            rate[k, B] = r
    for k, (sim, what) in rows.items():
        row("batched", sim, what, *(f"{rate[k, B]:,.0f}" for B in sizes))
    for n_f in () if args.quick else (10, 30):
        s = bearing_env.random_formation(3, n_f, 2, seed=1)
        big = interleaved({"x": vector_runner(s, 1024)}, R)["x"]
        row(
            "batched",
            "VectorBearingEnv",
            f"random 2-D formation, n_f = {n_f}, two-link, 10 substeps",
            "",
            f"{big:,.0f}",
            "",
        )
    ratios = []
    if not args.skip_peers:
        ratios = [
            f"point-mass case / VMAS simple_spread at B = 1024: "
            f"**{rate['point', 1024] / rate['simple_spread', 1024]:.2f}×** (target ≥ 5×)",
            f"two-link case at 10 substeps / VMAS simple_spread at B = 1024: "
            f"**{rate['paper', 1024] / rate['simple_spread', 1024]:.2f}×** (target ≥ 2×)",
            f"point-mass case / VMAS navigation at B = 1024: {rate['point', 1024] / rate['navigation', 1024]:.0f}×",
        ]
    sections["ratios"] = [f"- {x}" for x in ratios]
    done("batched")

    fused, limit, loop = faithful(R, loop=not args.quick)
    table("faithful", ["path", "wall time", "vs the limit"])
    row(
        "faithful",
        "public `rollout(AdaptiveBearingLaw('paper'), env)` (cached fused driver)",
        f"{fused:.2f} s",
        f"**{fused / limit:.2f}×** (target ≤ 3×)",
    )
    row(
        "faithful",
        "hand-fused limit: law, actuator bound, plant, sensing, nothing else (same final state)",
        f"{limit:.2f} s",
        "1",
    )
    if loop is not None:
        row(
            "faithful",
            "step-by-step Python loop (`Uncompiled`, extrapolated from 5 s)",
            f"{loop:.0f} s",
            f"{loop / limit:.0f}×",
        )
    done("faithful")

    table("pettingzoo", ["what", "setting", "result", "ratio"])
    par = parallel_rate(bearing_env.parallel_env, 3000, R)
    row("pettingzoo", "ParallelEnv.step (dict API), paper_case1", "B = 1", f"{par:,.0f} steps/s", "")
    if not args.skip_peers:
        import importlib.util

        import mpe2

        name = next(v for v in ("simple_spread_v4", "simple_spread_v3") if importlib.util.find_spec(f"mpe2.{v}"))
        spread = importlib.import_module(f"mpe2.{name}")  # mpe2 1.2 renamed v3 to v4
        mpe = parallel_rate(lambda: spread.parallel_env(max_cycles=10**9), 3000, R)
        row(
            "pettingzoo",
            f"MPE2 {mpe2.__version__} {name} parallel_env.step",
            "3 agents",
            f"{mpe:,.0f} steps/s",
            f"ours / MPE2 = {par / mpe:.2f}",
        )
        for worlds in (64,) if args.quick else (8, 64):
            rows, r = sb3_rates(worlds, R, None if args.quick else 20_000)
            row(
                "pettingzoo",
                "native SB3 VecEnv (FollowerVecEnv), env steps",
                f"{rows} rows",
                f"{r['native']:,.0f} row-steps/s",
                f"native / SuperSuit = {r['native'] / r['supersuit']:.1f}",
            )
            row(
                "pettingzoo",
                "SuperSuit pettingzoo_env_to_vec_env_v1 + concat_vec_envs_v1",
                f"{rows} rows",
                f"{r['supersuit']:,.0f} row-steps/s",
                "",
            )
            if args.quick:
                continue
            row(
                "pettingzoo",
                "PPO (MlpPolicy) training on the native VecEnv",
                f"{rows} rows",
                f"{r['native_ppo']:,.0f} steps/s",
                f"{r['native_ppo'] / r['supersuit_ppo']:.1f}",
            )
            row(
                "pettingzoo",
                "PPO (MlpPolicy) training on SuperSuit",
                f"{rows} rows",
                f"{r['supersuit_ppo']:,.0f} steps/s",
                "",
            )
    done("pettingzoo")

    table("cold", ["what", "result"])
    if args.quick:
        warm = statistics.median(first_step(dict(os.environ)) for _ in range(R))
        row("cold", "first `parallel_env().reset(); step()` in a fresh process, the cache in use", f"{warm:.2f} s")
        done("cold")
        done("rl_eval", __import__("bench_rl_eval").table(max(1, R // 2), before=False))
        return
    cold, warmup_s, warm = first_step_times(R)
    row(
        "cold",
        f"first `parallel_env().reset(); step()` in a fresh process, empty numba cache (median of {min(R, 2)})",
        f"{cold:.1f} s",
    )
    row("cold", "`bearing warmup` on an empty cache (make runs it after installing; one run)", f"{warmup_s:.0f} s")
    row(
        "cold",
        "first `parallel_env().reset(); step()` in a fresh process after the warmup",
        f"{warm:.2f} s (target ≤ 3 s)",
    )
    done("cold")
    done("profile", __import__("profile_step").table(R))
    done("rl_eval", __import__("bench_rl_eval").table(max(1, R // 2)))
    done("render", [f"Medians of {max(1, R // 2)} runs.", "", *__import__("bench_render").table(max(1, R // 2))])
    if args.skip_train:
        sections["train"] = ["(skipped: --skip-train)"]
    done("train", None if args.skip_train else __import__("bench_train").table(args.train_steps, max(3, R // 2)))


if __name__ == "__main__":
    raise SystemExit(main())
