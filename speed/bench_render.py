"""Frame rate of ``render()`` (rgb_array, 480 x 480) and of video export, one row per scenario.

Each row: the median over --repeats runs of the frames/s of 60 consecutive frames (one env step
between frames, the step excluded from the time), after a warm-up frame; then the frames/s of
writing those 60 frames as MP4 and as GIF (``bearing_env.video.save_video``, median of --repeats)
and each file's size.

    python speed/bench_render.py            (prints a markdown table; make bench-full puts it in docs/performance.md)
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import bearing_env

SCENARIOS = ("paper_case1", "rand2d_f10", "gravity3d_f6")


def frame_rate(name: str, frames: int = 60) -> tuple[float, np.ndarray]:
    """(frames/s of ``frames`` renders, one step apart, the steps untimed; the frames)."""
    env = bearing_env.parallel_env(name, render_mode="rgb_array")
    env.reset(seed=0)
    env.render()
    spent, drawn = 0.0, []
    for _ in range(frames):
        env.step({a: np.full(env.scenario.d, 5.0) for a in env.agents})
        t0 = time.perf_counter()
        drawn.append(env.render())
        spent += time.perf_counter() - t0
    return frames / spent, np.asarray(drawn)


def export(frames: np.ndarray, suffix: str) -> tuple[float, int]:
    """(frames/s of writing ``frames`` as a ``suffix`` video, its size in bytes)."""
    import tempfile
    from pathlib import Path

    from bearing_env.video import save_video

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"v{suffix}"
        t0 = time.perf_counter()
        save_video(frames, path)
        return len(frames) / (time.perf_counter() - t0), path.stat().st_size


def table(repeats: int) -> list[str]:
    """The markdown table, one row per scenario, printed as it goes."""
    lines = [
        "| scenario | d | followers | render frames/s | MP4 export frames/s | MP4 kB | GIF export frames/s | GIF kB |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    print("\n".join(lines), flush=True)
    for name in SCENARIOS:
        s = bearing_env.make_scenario(name)
        runs = [frame_rate(name) for _ in range(repeats)]
        fps, frames = statistics.median(r for r, _ in runs), runs[0][1]
        mp4 = [export(frames, ".mp4") for _ in range(repeats)]
        gif = [export(frames, ".gif") for _ in range(repeats)]
        lines.append(
            f"| {name} | {s.d} | {s.n_f} | {fps:.0f} | {statistics.median(r for r, _ in mp4):.0f} | "
            f"{mp4[0][1] / 1e3:.0f} | {statistics.median(r for r, _ in gif):.0f} | {gif[0][1] / 1e3:.0f} |"
        )
        print(lines[-1], flush=True)
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="timed runs per row (default %(default)s)")
    table(ap.parse_args(argv).repeats)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
