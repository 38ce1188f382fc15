"""Design constants of the sampled-time law, chosen on validation formations (never test, never held out).

The train split cannot choose the sampled law's adaptation dead zone: on its 110 episodes every
candidate scores the same objective (to 1e-3) and the same success (109/110), because its
formations converge before the dead zone matters. This study draws validation formations from
seeds 5 000 000 + k (2-D two-link, n_f 5..10, per-follower parameter factors in [0.5, 2.5]; no
other command uses these seeds, the held-out check uses 7 000 000 + k) and runs ``sampled-tuned``
with each candidate dead zone, at the gains ``bearing tune`` had chosen with no dead zone
(:data:`STUDY_GAINS`, so the study reruns as it ran); the shipped default is the candidate with
the most successes (ties: the smaller dead zone). The entry was then re-tuned with that default.

    python -m studies.design --out docs/design        (about 2 minutes on 2 cores)
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from baselines import make_baseline
from bearing_env import VectorBearingEnv
from bearing_env.io import write_json, write_text
from bearing_env.registry import TEST_SEEDS
from bearing_env.rollout import rollout
from bearing_env.scoring import succeeded
from studies.heldout import fresh_scenarios

VALIDATION_SEED = 5_000_000
CANDIDATES = (0.0, 0.005, 0.01, 0.02, 0.05)
# sampled-tuned as `bearing tune --entry sampled` chose it with dead zone 0 (per-neighbour η̇ bound)
STUDY_GAINS = {
    "k_p": 75.59212341545181,
    "k_v": 3.6028721982770153,
    "adaptation_gain": 74.33729426942257,
    "k_s": 18.00827957502343,
}


def study(
    entry: str = "sampled", gains=STUDY_GAINS, formations: int = 20, candidates=CANDIDATES, progress: bool = True
) -> dict:
    from tqdm.auto import tqdm

    scenarios = fresh_scenarios(formations, VALIDATION_SEED, dims=(2,), n_f_range=(5, 11))
    seeds = list(TEST_SEEDS)
    out = {}
    for dz in tqdm(candidates, desc="dead zone", disable=not progress):
        per = {}
        for s in scenarios:
            r = rollout(
                make_baseline(entry, dead_zone=dz, **gains),
                VectorBearingEnv(s, num_worlds=len(seeds)),
                seed=seeds,
                record_every=100,
            )
            final = r.position_error[-1].max(axis=1)
            ok = succeeded(r)
            per[s.name] = {"success": int(ok.sum()), "median_final": float(np.median(final))}
        out[dz] = {
            "success": sum(v["success"] for v in per.values()),
            "episodes": len(seeds) * len(scenarios),
            "per_formation": per,
        }
    best = max(candidates, key=lambda dz: (out[dz]["success"], -dz))
    return {
        "entry": entry,
        "gains": dict(gains),
        "validation_seed": VALIDATION_SEED,
        "formations": formations,
        "results": out,
        "chosen": best,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m studies.design", description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="output folder (dead_zone.md, dead_zone.json)")
    ap.add_argument("--formations", type=int, default=20, help="validation formations (default %(default)s)")
    args = ap.parse_args(argv)
    res = study(formations=args.formations)
    lines = [
        "# The sampled law's adaptation dead zone, chosen on validation formations",
        "",
        f"Command: `python -m studies.design --out {args.out}`. {args.formations} 2-D formations from seeds "
        f"{VALIDATION_SEED}+k, 10 starts each, 30 s at 100 Hz, entry `{res['entry']}`. Success = final position "
        "error < 0.05 m without collision or divergence. Gains: "
        + ", ".join(f"{k} {v:.3g}" for k, v in res["gains"].items())
        + " (tuned with no dead zone).",
        "",
        "| dead zone (m/s) | successes | of |",
        "|---:|---:|---:|",
    ]
    lines += [f"| {dz:g} | {v['success']} | {v['episodes']} |" for dz, v in res["results"].items()]
    lines += ["", f"Chosen: {res['chosen']:g} m/s (most successes; ties go to the smaller dead zone)."]
    write_json(Path(args.out) / "dead_zone.json", res)
    write_text(Path(args.out) / "dead_zone.md", "\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
