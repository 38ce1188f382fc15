"""Formations nobody looked at: tuned entries on freshly generated scenarios.

The sampled-time law was designed while looking at the suite's scenarios, and every entry's gains
were tuned on its train split; this check draws new well-posed formations from seeds no command
uses (7 000 000 + k), 2-D two-link and 3-D point masses under gravity, with per-follower parameter
factors in [0.5, 2.5], and runs the given entries at 100 Hz from starts within 0.5 m.

    python -m studies.heldout --out docs/heldout        (about 2 minutes on 2 cores)
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from bearing_env.io import write_json, write_text
from bearing_env.registry import TEST_SEEDS
from bearing_env.scenarios import random_formation
from bearing_env.scoring import row_failed
from benchmark.aggregate import success_ci
from benchmark.entries import entries_from
from benchmark.execute import run_jobs
from benchmark.jobs import Job

ENTRIES = (
    "pd-tuned",
    "pid-tuned",
    "pid-gated-tuned",
    "smooth+projection-tuned",
    "smooth+projection+prior-tuned",
    "sampled-tuned",
    "sampled+prior-tuned",
)
BASE_SEED = 7_000_000


def fresh_scenarios(count: int, base_seed: int = BASE_SEED, dims=(2, 3), n_f_range=(3, 9)) -> list:
    """``count`` well-posed formations from seeds base_seed + k, alternating over ``dims``."""
    out = []
    for k in range(count):
        rng = np.random.default_rng(base_seed + k)
        d = dims[k % len(dims)]
        n_f = int(rng.integers(*n_f_range))
        out.append(
            random_formation(
                3,
                n_f,
                d,
                seed=base_seed + k,
                horizon=30.0,
                init_radius=0.5,
                theta_scale=tuple(rng.uniform(0.5, 2.5, n_f)),
                name=f"fresh_{d}d_{k}",
            )
        )
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="output folder (heldout.md, heldout.json)")
    ap.add_argument("--formations", type=int, default=20, help="fresh formations (default %(default)s)")
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args(argv)
    entries = entries_from(ENTRIES)
    jobs = [Job(e, s, "heldout", TEST_SEEDS) for e in entries for s in fresh_scenarios(args.formations)]
    results = run_jobs(jobs, workers=args.workers, desc="held-out formations")
    lines = [
        "# Held-out formations",
        "",
        f"Command: `python -m studies.heldout --out {args.out}`. {args.formations} formations drawn from seeds "
        f"{BASE_SEED}+k (never used elsewhere), alternating 2-D two-link and 3-D point mass with gravity, "
        "n_f in 3..8, per-follower parameter factors uniform in [0.5, 2.5], 10 starts within 0.5 m each, 30 s at "
        "100 Hz. Success = final position error < 0.05 m without collision or divergence.",
        "",
        "| entry | 2-D success [95 % CI] | 3-D success [95 % CI] | failures | median RMS pos. err (m) |",
        "|---|---|---|---:|---:|",
    ]
    summary = {}
    for e in entries:
        rows = [r for res in results if res["entry"] == e.name for r in res["rows"]]
        two = [r for r in rows if "_2d_" in r["scenario"]]
        three = [r for r in rows if "_3d_" in r["scenario"]]
        s2, s3 = (success_ci(sum(r["success"] for r in x), len(x)) for x in (two, three))
        fail = np.mean([row_failed(r) for r in rows])
        rms = float(np.median([r["rms_position_error"] for r in rows]))
        summary[e.name] = {
            "success_2d": s2,
            "success_3d": s3,
            "failure_rate": float(fail),
            "median_rms": rms,
            "per_scenario": {
                res["scenario"]: float(np.mean([r["success"] for r in res["rows"]]))
                for res in results
                if res["entry"] == e.name
            },
        }
        lines.append(
            f"| {e.name} | {s2[0]:.0%} [{s2[1]:.0%}, {s2[2]:.0%}] | {s3[0]:.0%} [{s3[1]:.0%}, {s3[2]:.0%}] | "
            f"{fail:.0%} | {rms:.3g} |"
        )
    out = Path(args.out)
    write_json(out / "heldout.json", summary)
    write_text(out / "heldout.md", "\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
