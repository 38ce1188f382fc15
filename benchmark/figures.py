"""Figures people would rather look at than read: formation trajectories and error curves."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bearing_env.io import save_figure  # noqa: E402


def _follower_labels(scenario):
    """The env's agent names (the paper numbers agents from 1: follower_i is its agent i + 1, said in
    the legend's title)."""
    return [f"follower_{i}" for i in range(scenario.n_l, scenario.n)]


LEGEND_TITLE = "env name (the paper's agent i + 1)"


def trajectories(ax, scenario, p, target, world=0, snapshots=5):
    """Paths of all agents with formation snapshots (edges drawn) at evenly spaced samples."""
    P, n_l = p[:, world], scenario.n_l
    for i in range(scenario.n):
        ax.plot(
            P[:, i, 0],
            P[:, i, 1],
            color="tab:red" if i < n_l else "tab:blue",
            lw=1,
            alpha=0.8,
            label=("leader paths" if i == 0 else "follower paths" if i == n_l else None),
        )
    for n, k in enumerate(np.linspace(0, len(P) - 1, snapshots).astype(int)):
        shade = str(0.85 - 0.5 * n / max(snapshots - 1, 1))  # later snapshots darker
        for e, (i, j) in enumerate(scenario.edges):
            ax.plot(
                *P[k, [i, j], :2].T,
                color=shade,
                lw=0.8,
                label="sensing edges (snapshots, later darker)" if n == snapshots - 1 and e == 0 else None,
            )
        ax.scatter(
            P[k, :n_l, 0],
            P[k, :n_l, 1],
            marker="^",
            color="tab:red",
            s=30,
            zorder=3,
            label="leaders (snapshots)" if n == 0 else None,
        )
        ax.scatter(
            P[k, n_l:, 0],
            P[k, n_l:, 1],
            color="tab:blue",
            s=20,
            zorder=3,
            label="followers (snapshots)" if n == 0 else None,
        )
    ax.scatter(
        target[-1, world, :, 0],
        target[-1, world, :, 1],
        s=70,
        facecolors="none",
        edgecolors="k",
        zorder=2,
        label="final target",
    )
    for i in range(n_l, scenario.n):  # the env's names, at the final positions
        ax.annotate(f"follower_{i}", P[-1, i, :2], fontsize=6, xytext=(3, 3), textcoords="offset points")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)" + (" (3-D scenario: x-y projection)" if scenario.d == 3 else ""))
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best", fontsize=8)


FLOOR = 1e-6  # errors below this are drawn at it (a log axis has no zero)


def error_curves(ax, scenario, t, err, ylabel, world=0):
    """Per-follower error curves on a log axis (mm-level convergence and divergence both show)."""
    labels = _follower_labels(scenario)
    for f in range(err.shape[2]):
        ax.semilogy(t, np.maximum(err[:, world, f], FLOOR), lw=1, label=labels[f])
    ax.set_xlabel("t (s)")
    ax.set_ylabel(ylabel + f" (log; floor {FLOOR:g})")
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="best", fontsize=8, title=LEGEND_TITLE, title_fontsize=7)


def formation_figure_panels(rollout, scenario, out_dir: Path, prefix: str, title: str) -> list[str]:
    """The four panels of the paper's Fig. 1/2 as separate PNGs, each titled with what happened
    (``Rollout.outcome``); returns the file names."""
    outcome = rollout.outcome(0)
    out_dir = Path(out_dir)
    panels = [
        ("a_trajectories", lambda ax: trajectories(ax, scenario, rollout.p, rollout.target)),
        (
            "b_position_error",
            lambda ax: error_curves(ax, scenario, rollout.t, rollout.position_error, r"$\|p_i - p_i^*\|$ (m)"),
        ),
        (
            "c_velocity_error",
            lambda ax: error_curves(ax, scenario, rollout.t, rollout.velocity_error, r"$\|v_i - v_r\|$ (m/s)"),
        ),
        (
            "d_bearing_error",
            lambda ax: error_curves(ax, scenario, rollout.t, rollout.bearing_error, r"$\sum_j \|g_{ij} - g_{ij}^*\|$"),
        ),
    ]
    names = []
    for suffix, draw in panels:
        fig, ax = plt.subplots(figsize=(6, 4.5), dpi=110)
        draw(ax)
        ax.set_title(
            f"{title} ({suffix[0]}): {outcome}",
            fontsize=10,
            color="tab:red" if outcome.startswith(("diverged", "collision")) else "k",
        )
        fig.tight_layout()
        name = f"{prefix}{suffix}.png"
        save_figure(fig, out_dir / name)
        plt.close(fig)
        names.append(name)
    return names
