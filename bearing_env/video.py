"""Video export: ``save_video(frames, path, fps)`` writes .mp4 (imageio with its ffmpeg wheel) or .gif;
``rollout_video(policy, env, path)`` runs an episode and writes it, drawn by ``bearing_env.render``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .io import atomic_path
from .render import Renderer
from .rollout import rollout


def save_video(frames, path, fps: int = 20) -> Path:
    """Write RGB frames (a list or an (T, H, W, 3) array) to ``path`` (.mp4 through imageio's ffmpeg
    wheel, or .gif), atomically."""
    try:
        import imageio.v3 as iio
    except ImportError as e:
        raise ImportError("video export needs the video extra: pip install 'bearing-formation[video]'") from e
    path = Path(path)
    if path.suffix.lower() not in (".mp4", ".gif"):
        raise ValueError(f"video path must end in .mp4 or .gif, got {path.name!r}")
    frames = np.asarray(frames)
    if frames.ndim != 4 or frames.shape[-1] != 3 or len(frames) == 0:
        raise ValueError(f"frames must have shape (T, H, W, 3) with T >= 1, got {frames.shape}")
    with atomic_path(path) as tmp:
        if path.suffix.lower() == ".gif":
            iio.imwrite(tmp, frames, extension=".gif", duration=1000.0 / fps, loop=0)
        else:
            iio.imwrite(tmp, frames, extension=".mp4", fps=fps, codec="libx264", macro_block_size=16)
    return path


OUTCOME_SECONDS = 1.5  # the last frame, titled with the outcome, is held this long


def rollout_video(policy, env, path, seed=0, fps: int = 20, world: int = 0, max_frames: int = 2000) -> Path:
    """Run ``policy`` for one episode of a VectorBearingEnv (``bearing_env.rollout``) and write world
    ``world`` as a video, one frame per 1/fps s of simulated time (at most ``max_frames``), on fixed
    axes that hold the whole episode (beyond 20 m of the targets, a diverging agent leaves the frame);
    the last frame says what happened (``Rollout.outcome``) and is held OUTCOME_SECONDS."""
    s = env.scenario
    every = max(1, int(round(1.0 / (fps * s.control_dt))), int(np.ceil(env.max_cycles / max_frames)))
    r = rollout(policy, env, seed=seed, record_every=every, progress=False)
    keep = r.t <= r.ended_at(world) + 0.5 * every * s.control_dt  # this world's records (ended worlds stay frozen)
    p, target, t = r.p[keep, world], r.target[keep, world], r.t[keep]
    near = np.abs(p - target[:, :1].mean(axis=1, keepdims=True)) <= 20.0  # the formation, not a runaway
    view = Renderer(s, trail=200)
    view.fix_view(np.concatenate([p[near.all(axis=2)], target.reshape(-1, s.d)]))
    frames = [view.draw(p[k], target[k], float(t[k])) for k in range(len(t) - 1)]
    rate = max(1, int(round(1.0 / (every * s.control_dt))))
    last = view.draw(p[-1], target[-1], float(t[-1]), note=r.outcome(world))
    frames += [last] * max(1, int(OUTCOME_SECONDS * rate))
    return save_video(frames, path, fps=rate)


__all__ = ["OUTCOME_SECONDS", "rollout_video", "save_video"]
