"""Which generated formations can a bearing-only law hold? The study behind ``WellPosed``.

Formations are drawn by ``random_formation(..., well_posed=None)`` (rigidity only) for d = 2, 3
and several n_f; each is run with bearing PD (k_p 40, k_v 10) at 100 Hz from starts within 0.5 m
of the targets, with the followers' own weight compensated exactly (an oracle, in 3-D only): what
fails then fails for lack of conditioning, not for lack of a model. We record the conditioning
measures of ``geometry.conditioning`` and the success rate, and report success by measure.

    python -m studies.conditioning --out docs/conditioning        (about 2 minutes on 2 cores)
"""

from __future__ import annotations

import argparse
import csv
import io
from pathlib import Path

import numpy as np

from baselines import BearingPD, BearingPID
from bearing_env import VectorBearingEnv
from bearing_env.core.geometry import conditioning
from bearing_env.io import save_figure, write_text
from bearing_env.rollout import Uncompiled, rollout
from bearing_env.scenarios import WELL_POSED, random_formation
from bearing_env.scoring import failed, succeeded

MEASURES = ("lambda_min", "local", "gravity_compliance")
N_F = (3, 5, 8, 10)
EPISODE_SEEDS = tuple(range(5))


class GravityCompensatedPD(BearingPD):
    """Bearing PD plus the followers' true weight (an oracle for the study only)."""

    def __init__(self, weight: np.ndarray, **gains):
        super().__init__(**gains)
        self.weight = weight  # (n_f, d)

    def act(self, obs, episode_start):
        return super().act(obs, episode_start) + self.weight


def study_one(d: int, n_f: int, seed: int) -> dict:
    s = random_formation(3, n_f, d, seed=seed, well_posed=None, horizon=30.0, init_radius=0.5)
    c = conditioning(s.p_star_array, s.edges, s.n_l)
    weight = np.zeros((s.n_f, d))
    if d == 3:
        weight[:, 2] = s.follower_theta[:, 1]
    env = VectorBearingEnv(s, num_worlds=len(EPISODE_SEEDS))
    r = rollout(
        Uncompiled(GravityCompensatedPD(weight, k_p=40.0, k_v=10.0)), env, seed=list(EPISODE_SEEDS), record_every=50
    )
    pid = rollout(BearingPID(), env, seed=list(EPISODE_SEEDS), record_every=50)  # no oracle: integral action
    edges = np.array([np.linalg.norm(s.p_star_array[j] - s.p_star_array[i]) for i, j in s.edges])
    return {
        "d": d,
        "n_f": n_f,
        "seed": seed,
        **c,
        "mean_edge": float(edges.mean()),
        "pd_sag_kp40": 9.81 * float(edges.mean()) * c["gravity_compliance"] / 40.0,
        "success": _success(r),
        "failure": float(failed(r).mean()),
        "success_pid": _success(pid),
    }


def _success(r) -> float:
    return float(np.mean(succeeded(r)))


def table_by(rows: list[dict], measure: str, edges: list[float]) -> list[str]:
    out = [f"| {measure} | formations | oracle-PD success | PID success |", "|---|---:|---:|---:|"]
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = [r for r in rows if lo <= r[measure] < hi]
        if sel:
            out.append(
                f"| [{lo:g}, {hi:g}) | {len(sel)} | {np.mean([r['success'] for r in sel]):.0%} | "
                f"{np.mean([r['success_pid'] for r in sel]):.0%} |"
            )
    return out


def accepted(rows, wp) -> list[dict]:
    return [r for r in rows if not wp.violations(r, r["d"])]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="output folder (conditioning.md, .csv, .png)")
    ap.add_argument("--formations", type=int, default=30, help="formations per (d, n_f) (default %(default)s)")
    args = ap.parse_args(argv)
    from tqdm.auto import tqdm

    jobs = [(d, n_f, 10_000 + k) for d in (2, 3) for n_f in N_F for k in range(args.formations)]
    rows = [study_one(*j) for j in tqdm(jobs, desc="formations")]
    out = Path(args.out)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    write_text(out / "conditioning.csv", buf.getvalue())

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), dpi=110)
    jitter = np.random.default_rng(0).uniform(-0.02, 0.02, len(rows))
    for ax, m in zip(axes, MEASURES):
        key = "success_pid" if m == "gravity_compliance" else "success"
        for d, marker in ((2, "o"), (3, "^")):
            sel = [
                (r, j)
                for r, j in zip(rows, jitter)
                if r["d"] == d
                and (m != "gravity_compliance" or d == 3)
                and (m == "lambda_min" or r["lambda_min"] >= WELL_POSED.min_lambda)
            ]
            if sel:
                ax.scatter(
                    [r[m] for r, _ in sel],
                    [r[key] + j for r, j in sel],
                    marker=marker,
                    alpha=0.5,
                    label=f"{d}-D",
                    color="tab:blue" if d == 2 else "tab:orange",
                )
        ax.set_xscale("log")
        ax.set_xlabel(m + ("" if m == "lambda_min" else f"  (λ_min ≥ {WELL_POSED.min_lambda})"))
        ax.set_ylabel(("PID" if key == "success_pid" else "oracle-PD") + " success rate (5 starts)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    limits = {
        "lambda_min": WELL_POSED.min_lambda,
        "local": WELL_POSED.min_local,
        "gravity_compliance": WELL_POSED.max_gravity_compliance,
    }
    for ax, m in zip(axes, MEASURES):
        ax.axvline(limits[m], color="k", ls=":", lw=1)
    fig.suptitle(
        "Success vs formation conditioning (left, middle: PD with exact weight compensation; right: PID); "
        "dotted: WellPosed"
    )
    fig.tight_layout()
    save_figure(fig, out / "conditioning.png")
    plt.close(fig)

    acc = accepted(rows, WELL_POSED)
    rej = [r for r in rows if r not in acc]
    lines = [
        "# Formation conditioning: the study behind `WellPosed`",
        "",
        f"Command: `python -m studies.conditioning --out {out}`; {len(rows)} formations "
        f"({args.formations} per d ∈ {{2, 3}} and n_f ∈ {N_F}), each run from {len(EPISODE_SEEDS)} starts "
        "within 0.5 m of the targets for 30 s at 100 Hz with bearing PD (k_p 40, k_v 10), the weight "
        "compensated exactly in 3-D (an oracle: failures are conditioning, not modelling), and with bearing PID "
        "(paper k_p, k_v; k_i 10; no oracle: its integral must find the weight). Success = final "
        "position error < 0.05 m without collision or divergence.",
        "",
        f"Thresholds in force (`bearing_env.scenarios.WELL_POSED`): λ_min(B*_ff) ≥ {WELL_POSED.min_lambda}, "
        f"every follower's λ_min(Σ_j P_g*ij) ≥ {WELL_POSED.min_local}, 3-D gravity compliance ≤ "
        f"{WELL_POSED.max_gravity_compliance} (bearing PD with gain k_p sags by m g d̄ · compliance / k_p).",
        "",
        f"Accepted: {len(acc)} formations, oracle-PD success {np.mean([r['success'] for r in acc]):.1%} of "
        f"episodes (worst formation {min(r['success'] for r in acc):.0%}), "
        f"PID {np.mean([r['success_pid'] for r in acc]):.1%}; "
        f"rejected: {len(rej)}, oracle-PD {np.mean([r['success'] for r in rej]) if rej else float('nan'):.1%}, "
        f"PID {np.mean([r['success_pid'] for r in rej]) if rej else float('nan'):.1%}.",
        "",
    ]
    for m, edges in (
        ("lambda_min", [0, 1e-3, 3e-3, 0.01, 0.03, 0.05, 0.1, 0.3, 10]),
        ("local", [0, 0.05, 0.1, 0.2, 0.3, 0.5, 1, 10]),
        ("gravity_compliance", [0, 1, 2, 3, 5, 10, 1e9]),
    ):
        floor = WELL_POSED.min_lambda
        sel = [
            r
            for r in rows
            if (m != "gravity_compliance" or r["d"] == 3) and (m == "lambda_min" or r["lambda_min"] >= floor)
        ]
        lines += [f"## By {m}" + (" (3-D)" if m == "gravity_compliance" else ""), ""]
        if m != "lambda_min":
            lines += [f"Formations with λ_min(B*_ff) ≥ {floor} only.", ""]
        lines += table_by(sel, m, edges) + [""]
    lines += ["![conditioning](conditioning.png)", ""]
    write_text(out / "conditioning.md", "\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
