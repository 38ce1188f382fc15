"""Where a step's time goes: the compiled kernel (serial and parallel), the sensor alone, and the
Python around the kernel in ``VectorBearingEnv.step``; for the faithful Case 1, the paper's law
against the zero law in the same fused loop (the law's share of a step).

Every figure is the median of --repeats timed batches after a warm-up, the figures of a table timed
in turns (speed/timing.py).
`make bench-full` puts this table in docs/performance.md (speed/bench_env.py calls :func:`table`).

    python speed/profile_step.py
"""

from __future__ import annotations

import argparse

import numpy as np
from timing import interleaved, per_call

import bearing_env
from baselines import AdaptiveBearingLaw, ZeroPolicy
from bearing_env.core import sensing
from bearing_env.core.step import env_step, env_step_parallel, resolve
from bearing_env.rollout import rollout

B = 1024
CASES = {
    "two-link, 10 substeps": dict(),
    "double integrator, 1 substep": dict(model=bearing_env.FollowerModel("double_integrator"), substeps=1),
}


def step_parts(overrides: dict, repeats: int) -> dict:
    """Seconds per call at B worlds of: resetting two of them, the public step, the parallel and serial
    kernels, the sensor."""
    env = bearing_env.VectorBearingEnv("paper_case1", num_worlds=B, **overrides)
    env.reset(seed=0)
    u = np.random.default_rng(0).uniform(-1, 1, (B, env.n_f, env.d)) * 1e-3  # small: no world ends
    args = (~env.done, u, env.sim.state(), env._phys, env._sens, env._task, env._out, env._work)
    parallel, serial = resolve(env_step_parallel, *args), resolve(env_step, *args)
    out = env._out
    two = np.zeros(B, dtype=bool)
    two[[1, B // 2]] = True
    return interleaved(
        {
            "reset": per_call(lambda: env.reset_worlds(two), 200),
            "reset views": per_call(lambda: env.reset_worlds(two, copy=False), 200),
            "step": per_call(lambda: env.step(u, only_running=True), 200),  # ~2 700 steps in: a collision
            "parallel": per_call(lambda: parallel(*args), 200),
            "serial": per_call(lambda: serial(*args), 50),
            "sensor": per_call(lambda: sensing.observe(env.sim.p, env.sim.v, env._sens, out.obs, out.bear_err), 50),
        },
        repeats,
    )


def faithful_parts(repeats: int) -> dict:
    """Seconds per control step of the fused Case 1 rollout at 1e-4 s (10^6 steps) with the paper's
    law and with the zero law (the step and the loop alone)."""
    env = bearing_env.VectorBearingEnv("paper_case1", control_dt=1e-4, substeps=1)
    t = interleaved(
        {
            name: per_call(lambda make=make: rollout(make(), env, seed=0, record_every=100), 1)
            for name, make in (("paper", lambda: AdaptiveBearingLaw("paper")), ("zero", ZeroPolicy))
        },
        repeats,
    )
    return {k: v / env.max_cycles for k, v in t.items()}


def table(repeats: int) -> list[str]:
    """The markdown table, printed as it goes."""
    lines = [
        f"B = {B} worlds of the paper formation (ns per world-step; the public step and the Python "
        "around its kernel in µs per call); median of "
        f"{repeats} batches. `python speed/profile_step.py`",
        "",
        "| followers | `step()` | kernel, 2 threads | kernel, 1 thread | sensor alone, 1 thread | "
        "Python around the kernel | `reset_worlds` of 2 worlds | the same, `copy=False` |",
        "|---|---|---|---|---|---|---|---|",
    ]
    print("\n".join(lines), flush=True)
    for name, kw in CASES.items():
        t = step_parts(kw, repeats)
        lines.append(
            f"| {name} | {t['step'] * 1e6:.0f} µs | {t['parallel'] / B * 1e9:.0f} ns | "
            f"{t['serial'] / B * 1e9:.0f} ns | {t['sensor'] / B * 1e9:.0f} ns | "
            f"{(t['step'] - t['parallel']) * 1e6:.0f} µs | {t['reset'] * 1e6:.0f} µs | "
            f"{t['reset views'] * 1e6:.0f} µs |"
        )
        print(lines[-1], flush=True)
    f = faithful_parts(max(1, repeats // 2))
    lines += [
        "",
        f"Faithful Case 1 (one world, 1e-4 s, fused): {f['paper'] * 1e9:.0f} ns per control step with the "
        f"paper's law, {f['zero'] * 1e9:.0f} ns with the zero law: the law is {f['paper'] - f['zero']:.1e} s "
        f"({(f['paper'] - f['zero']) * 1e9:.0f} ns) of a step.",
    ]
    print(lines[-1], flush=True)
    return lines


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7, help="timed batches per figure (median reported)")
    table(ap.parse_args(argv).repeats)


if __name__ == "__main__":
    main()
