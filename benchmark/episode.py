"""One episode of one entry, plotted (``bearing rollout``): the entry resolved as on the
leaderboard, the paper's Fig. 1/2 panels, a JSON summary and optionally a video."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bearing_env import VectorBearingEnv
from bearing_env.io import ensure_writable, write_json
from bearing_env.rollout import rollout

from .entries import Entry, entries_from
from .evaluate import first_policy_and_env
from .figures import formation_figure_panels

VIDEO_SUFFIXES = (".mp4", ".gif")


@dataclass
class Episode:
    """An entry ready to act on a scenario: the entry, its policy and the env it acts in."""

    entry: Entry
    policy: object
    env: VectorBearingEnv


def prepare(
    scenario="paper_case1", policy: str = "smooth+projection", horizon: float | None = None, trust: bool = False
) -> Episode:
    """The entry ``policy`` (a baseline, module:factory or checkpoint) on ``scenario``; an RL folder
    acts with its first checkpoint (the lowest seed) that can act on this scenario."""
    env = VectorBearingEnv(scenario, **({} if horizon is None else {"horizon": horizon}))
    entry = entries_from([policy], trust=trust)[0]
    agent = entry.load()
    if entry.kind == "rl":
        usable = first_policy_and_env(entry, env.scenario)
        if usable is None:
            agent.obs_max_degree(env.scenario)  # raises, saying why
        agent, env = usable
    return Episode(entry, agent, env)


def run_episode(episode: Episode, out, seed: int = 0, video: str | None = None, progress: bool = True) -> dict:
    """Roll the episode out from ``seed``; write its four panels, ``SCENARIO_ENTRY.json`` and the
    video (``.mp4`` or ``.gif``) into ``out``; returns the summary (``finite``: no NaN anywhere)."""
    out = ensure_writable(out)  # an unwritable --out fails now, not after the episode
    if video and not video.lower().endswith(VIDEO_SUFFIXES):
        raise ValueError(f"--video {video}: the file must end in .mp4 or .gif")
    s, entry = episode.env.scenario, episode.entry
    r = rollout(episode.policy, episode.env, seed=seed, progress=progress)
    tag = entry.name.replace(":", "-").replace("/", "-")
    files = formation_figure_panels(r, s, out, f"{s.name}_{tag}_", f"{s.name}, {entry.name}")
    result = {
        "scenario": s.name,
        "policy": entry.name,
        "seed": seed,
        "ended": str(r.reason[0]),
        "final_position_error": r.position_error[-1, 0].tolist(),
        "final_velocity_error": r.velocity_error[-1, 0].tolist(),
        "control_effort": r.effort[0].tolist(),
        "figures": files,
        "finite": bool(np.all(np.isfinite(r.position_error))),
    }
    if video:
        from bearing_env.video import rollout_video

        result["video"] = str(rollout_video(entry.load(), episode.env, video, seed=seed))  # resets the env
    write_json(Path(out) / f"{s.name}_{tag}.json", result)
    return result


__all__ = ["Episode", "VIDEO_SUFFIXES", "prepare", "run_episode"]
