"""The faithful track's step: the coarsest control period at which the paper's law agrees with itself.

For each candidate period dt (1 ms, 0.5 ms, 0.25 ms, 0.125 ms), the continuous-time laws run the faithful
track's test scenarios on their test seeds at dt and at dt/2 (physics step = control period); a law
passes at dt when every episode keeps its outcome (failure or not, success or not) and the median
relative change of its RMS position error is within ``benchmark.aggregate.STEP_TOLERANCE``
(:func:`benchmark.aggregate.step_check`, the check the leaderboard runs on its own faithful track).
The track runs at the coarsest dt at which ``paper`` passes (``bearing_env.suite.FAITHFUL``).

    python -m studies.faithful_step --out docs/faithful_step      (about 2 minutes on 2 cores)
"""

from __future__ import annotations

import argparse
from pathlib import Path

from bearing_env.io import write_json, write_text
from bearing_env.registry import make_scenario, suite
from benchmark.aggregate import STEP_TOLERANCE, step_check
from benchmark.entries import entries_from
from benchmark.execute import run_jobs
from benchmark.jobs import Job, refined

ENTRIES = ("paper", "smooth", "projection", "sigma", "smooth+projection")
STEPS = (1e-3, 5e-4, 2.5e-4, 1.25e-4)


def check(entries, dt: float, workers=None, progress: bool = True) -> dict:
    """step_check of ``entries`` on the faithful test scenarios at control period ``dt`` against dt/2."""
    jobs = [
        Job(e, make_scenario(it.name, control_dt=dt, substeps=1), "faithful", it.seeds, it.name)
        for e in entries
        for it in suite("default+faithful", "test")
    ]
    results = run_jobs(
        jobs + [refined(j) for j in jobs],
        workers=workers,
        progress=progress,
        desc=f"step {dt * 1e3:g} ms vs {dt * 5e2:g} ms",
    )
    return step_check([r for r in results if not r.get("refined")], [r for r in results if r.get("refined")])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="output folder (faithful_step.md, faithful_step.json)")
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args(argv)
    entries = entries_from(ENTRIES)
    checks = {dt: check(entries, dt, args.workers) for dt in STEPS}
    passing = [dt for dt in STEPS if checks[dt]["paper"]["passes"]]
    chosen = max(passing) if passing else None
    lines = [
        "# The faithful track's step",
        "",
        f"Command: `python -m studies.faithful_step --out {args.out}`. Each continuous-time law on the faithful "
        "track's test scenarios and seeds at control period dt and at dt/2 (physics step = control period). "
        f"Passes: every episode keeps its outcome and the median change of its RMS error is within "
        f"{STEP_TOLERANCE:.0%}.",
        "",
        "| law | " + " | ".join(f"{dt * 1e3:g} ms vs {dt * 5e2:g} ms" for dt in STEPS) + " |",
        "|---|" + "---|" * len(STEPS),
    ]
    for e in ENTRIES:
        cells = []
        for dt in STEPS:
            c = checks[dt][e]
            cells.append(
                f"{'passes' if c['passes'] else '**fails**'}: {c['outcome_kept']}/{c['episodes']} outcomes "
                f"kept, median change {c['median_change']:.1%}"
            )
        lines.append(f"| {e} | " + " | ".join(cells) + " |")
    lines += [
        "",
        f"The coarsest step at which `paper` passes: {chosen * 1e3:g} ms."
        if chosen
        else "`paper` passes at none of these steps.",
        f"The suite's faithful track runs at {make_scenario('case1_8khz').control_dt * 1e3:g} ms.",
    ]
    out = Path(args.out)
    write_json(
        out / "faithful_step.json",
        {"steps": list(STEPS), "checks": {str(dt): c for dt, c in checks.items()}, "coarsest_passing": chosen},
    )
    write_text(out / "faithful_step.md", "\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
