"""The paper's Section IV, Case 1 and Case 2: Fig. 1 and 2 panels and a summary (`make reproduce`).

Each case is run with the ``paper`` variant at a 1e-4 s control period (1 physics substep) and
with ``smooth+projection`` at 100 Hz (10 substeps of 1 ms); Case 1 for 100 s, Case 2 for 30 s.
As in the paper, the input is not saturated (``u_max = NO_SATURATION``): a clip would hide the
sampled-time divergence of the sgn law.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from baselines import AdaptiveBearingLaw
from bearing_env import VectorBearingEnv
from bearing_env.certify import certify
from bearing_env.io import write_json, write_text
from bearing_env.rollout import rollout
from bearing_env.scenarios import NO_SATURATION
from benchmark.figures import formation_figure_panels

RUNS = [  # (figure, scenario, horizon, variant, timing)
    ("fig1", "paper_case1", 100.0, "paper", dict(control_dt=1e-4, substeps=1)),
    ("fig1", "paper_case1", 100.0, "smooth+projection", dict(control_dt=0.01, substeps=10)),
    ("fig2", "paper_case2", 30.0, "paper", dict(control_dt=1e-4, substeps=1)),
    ("fig2", "paper_case2", 30.0, "smooth+projection", dict(control_dt=0.01, substeps=10)),
]


def _at(r, t):
    return float(r.position_error[min(np.searchsorted(r.t, t - 1e-9), len(r.t) - 1), 0].max())


def run(out: Path, seed: int = 0, quick: bool = False, progress: bool = True) -> dict:
    out = Path(out)
    summary = {"seed": seed, "certificates": {}, "runs": []}
    for name in ("paper_case1", "paper_case2"):
        summary["certificates"][name] = certify(name, 0.93, seed=seed).as_dict()
    for fig, scenario, horizon, variant, timing in RUNS:
        horizon = min(horizon, 10.0) if quick else horizon
        env = VectorBearingEnv(scenario, horizon=horizon, u_max=NO_SATURATION, **timing)
        law = AdaptiveBearingLaw(variant)
        record_every = max(1, int(round(0.01 / timing["control_dt"])))
        r = rollout(law, env, seed=seed, record_every=record_every, progress=progress)
        tag = f"{variant}_{timing['control_dt']:g}s"
        files = formation_figure_panels(
            r, env.scenario, out, f"{fig}_{tag}_", f"{scenario}, {variant}, control period {timing['control_dt']:g} s"
        )
        half = len(r.t) // 2
        vel_after_5 = r.velocity_error[np.searchsorted(r.t, 5.0) :, 0]
        summary["runs"].append(
            {
                "figure": fig,
                "scenario": scenario,
                "variant": variant,
                "control_dt": timing["control_dt"],
                "substeps": timing["substeps"],
                "horizon": horizon,
                "ended": str(r.reason[0]),
                "end_time": float(r.steps[0] * timing["control_dt"]),
                "position_error_at_10s": _at(r, 10.0),
                "position_error_final": float(r.position_error[-1, 0].max()),
                "position_error_max_last_half": float(r.position_error[half:, 0].max()),
                "velocity_error_max_after_5s": float(vel_after_5.max()) if len(vel_after_5) else None,
                "velocity_error_final": float(r.velocity_error[-1, 0].max()),
                "control_effort": float(r.effort[0].sum()),
                "theta_hat_final": law.theta_hat[0].tolist(),
                "figures": files,
            }
        )
    write_json(out / "summary.json", summary)
    write_text(out / "summary.md", summary_markdown(summary))
    return summary


def summary_markdown(summary: dict) -> str:
    c1 = summary["certificates"]["paper_case1"]
    lines = [
        "# Reproduction of Section IV",
        "",
        "## Certificates (μ = 0.93, paper gains)",
        "",
        "| scenario | λ_min(B*_ff) | λ̲(μ) | μ̄ | V̄(μ) | V(0) | s(0) | all conditions hold |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, c in summary["certificates"].items():
        lines.append(
            f"| {name} | {c['lambda_min_Bff']:.5f} | {c['lambda_lower']:.5f} | {c['mu_bar']:.4f} | "
            f"{c['V_bar']:.5f} | {c['V0']:.5f} | {c['s0']:.4f} | {'yes' if c['holds'] else 'no'} |"
        )
    lines += [
        "",
        f"Paper (Case 1): λ̲(0.93) = 0.065, V̄ = 2.13, V(0) = 1.31; here {c1['lambda_lower']:.3f}, "
        f"{c1['V_bar']:.2f}, {c1['V0']:.2f}.",
        "",
        "## Runs (max over followers; no input saturation, as in the paper)",
        "",
        "| fig | scenario | variant | control period (s) | ended | at (s) | pos. err @10 s | final pos. err | "
        "max pos. err, last half | max vel. err after 5 s | effort ∫‖u‖² |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in summary["runs"]:
        vel = "–" if r["velocity_error_max_after_5s"] is None else f"{r['velocity_error_max_after_5s']:.2e}"
        lines.append(
            f"| {r['figure']} | {r['scenario']} | {r['variant']} | {r['control_dt']:g} | {r['ended']} | "
            f"{r['end_time']:.2f} | {r['position_error_at_10s']:.4f} | {r['position_error_final']:.2e} | "
            f"{r['position_error_max_last_half']:.2e} | {vel} | {r['control_effort']:.3g} |"
        )
    lines += ["", "Figures: " + ", ".join(f"`{f}`" for r in summary["runs"] for f in r["figures"]), ""]
    return "\n".join(lines)


def main(argv=None) -> int:
    import argparse

    from bearing_env.io import ensure_writable

    ap = argparse.ArgumentParser(prog="python -m studies.reproduce", description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="output folder for PNGs, summary.json, summary.md")
    ap.add_argument("--seed", type=int, default=0, help="seed for Case 2's random starts (default %(default)s)")
    ap.add_argument("--quick", action="store_true", help="10 s horizons instead of 100 s / 30 s")
    args = ap.parse_args(argv)
    if args.seed < 0:
        ap.error(f"--seed: must be >= 0, got {args.seed}")
    ensure_writable(args.out)
    summary = run(Path(args.out), seed=args.seed, quick=args.quick)
    print((Path(args.out) / "summary.md").read_text())
    return 0 if summary else 1


if __name__ == "__main__":
    raise SystemExit(main())
