"""Does a policy hold each follower's own weight? ``python -m studies.memory_probe POLICY [POLICY ...]``.

Under gravity a follower at rest on its target needs the vertical force m_i g0 (Θ_i's second entry,
``point_mass_gravity``), which differs by follower and by formation. A memoryless policy sees zero
bearing error and rate at the target, so it can only hold one force for all; a policy with memory
(``--integral``, or an adaptive law estimating Θ) can hold each its own. A follower that comes to rest
holds m_i g0 whatever its policy (physics); what memory changes is *where* it rests: without it, below
its target, by as much as its bearing errors need to make up its weight. On the validation episodes
of the 3-D train distributions (seeds ``agents.train.VALIDATION_SEEDS`` of their first formations),
this prints per policy (a registered baseline or a checkpoint) each follower's vertical offset from
its target (mean of the last 5 s): its median size, its slope on m_i g0 (mm per N) with the R² of
that fit, and the median final position error of the worst follower.

    python -m studies.memory_probe sampled+prior-tuned agents/checkpoints/ppo-deepsets/d3_seed0.zip
"""

from __future__ import annotations

import argparse

import numpy as np

DISTRIBUTIONS = ("gen3d_train", "adapt3d_train")
LAST = 5.0  # s: the window the held force is averaged over


def probe(policy, formations: int = 8) -> dict:
    """Rest offsets against weight (module docstring) for one policy over ``formations`` formations of
    each 3-D train distribution."""
    from agents.train import VALIDATION_SEEDS
    from bearing_env import VectorBearingEnv, make_scenario
    from bearing_env.rollout import rollout

    offset, weight, final = [], [], []
    for name in DISTRIBUTIONS:
        for k in range(formations):
            scenario = make_scenario(f"{name}@{k}")
            pad = policy.obs_max_degree(scenario) if hasattr(policy, "obs_max_degree") else 0
            env = VectorBearingEnv(scenario, num_worlds=len(VALIDATION_SEEDS), obs_max_degree=pad)
            r = rollout(policy, env, seed=list(VALIDATION_SEEDS))
            window, f = r.t >= r.t[-1] - LAST, slice(env.sim.n_l, None)
            offset.append((r.p[window][:, :, f, 2] - r.target[window][:, :, f, 2]).mean(axis=0).ravel())
            weight.append(np.broadcast_to(env.sim.theta[:, 1], r.position_error.shape[1:]).ravel())
            final.append(r.position_error[-1].max(axis=1))
    z, w = np.concatenate(offset), np.concatenate(weight)
    slope, intercept = np.polyfit(w, z, 1)
    residual = z - (slope * w + intercept)
    return {
        "offset": float(np.median(np.abs(z))),
        "slope_mm_per_n": 1e3 * float(slope),
        "r2": float(1 - residual.var() / z.var()) if z.var() > 0 else 0.0,
        "final_error": float(np.median(np.concatenate(final))),
        "followers": len(z),
        "weights": (float(w.min()), float(w.max())),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("policies", nargs="+", metavar="POLICY", help="a registered baseline or a checkpoint .zip")
    ap.add_argument("--formations", type=int, default=8, help="formations of each 3-D train distribution")
    args = ap.parse_args(argv)
    from baselines import BASELINES, make_baseline

    print(
        "| policy | median \\|vertical offset\\| (m) | its slope on m g0 (mm/N) | R² | "
        "median final position error (m) | followers (weights, N) |"
    )
    print("|---|---:|---:|---:|---:|---|")
    for name in args.policies:
        if name in BASELINES:
            policy = make_baseline(name)
        else:
            from agents.checkpoint import RLPolicy

            policy = RLPolicy.load(name)
        p = probe(policy, args.formations)
        print(
            f"| {name} | {p['offset']:.4f} | {p['slope_mm_per_n']:.2f} | {p['r2']:.2f} | {p['final_error']:.4f} | "
            f"{p['followers']} ({p['weights'][0]:.1f}–{p['weights'][1]:.1f}) |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
