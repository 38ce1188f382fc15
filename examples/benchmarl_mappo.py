"""MAPPO, IPPO or MASAC on a bearing-formation task through BenchMARL's own experiment runner.

The task (:mod:`bearing_env.integrations.benchmarl`) is batched like VMAS: BenchMARL's collector
steps ``--envs`` worlds in one call. BenchMARL's experiment defaults (``ExperimentConfig``
``base_experiment.yaml``) apply except what is set below.

    pip install -e '.[rl,benchmarl]'
    python examples/benchmarl_mappo.py --algorithm mappo --scenario case2 --iterations 20
"""

from __future__ import annotations

import argparse
from pathlib import Path


def experiment(
    algorithm: str = "mappo",
    scenario: str = "case2",
    iterations: int = 2,
    envs: int = 16,
    frames: int = 2000,
    horizon: float = 5.0,
    seed: int = 0,
    folder: str | None = None,
    video: bool = False,
    checkpoint: bool = False,
    normalized: bool = False,
):
    """BenchMARL's ``Experiment`` (agents.marl.experiment: BenchMARL's defaults, 4 minibatches of ``frames`` / 4
    per iteration, lr 3e-4). video: evaluate once at the end; VideoCallback draws world 0 into
    videos/<scenario>_iter<k>.mp4 (BenchMARL's own render needs torchvision). checkpoint: BenchMARL's own
    checkpoint at the end, <folder>/<run>/checkpoints/checkpoint_<frames>.pt, which bearing leaderboard
    --policy ranks (agents.foreign reads its actor's weights as data; with ``normalized``, the task's
    normalized=True spaces, record that beside it: agents.foreign.describe(path, observation="normalized"))."""
    from agents.marl import experiment as build
    from bearing_env.integrations.benchmarl import VideoCallback

    return build(
        algorithm,
        scenario,
        seed=seed,
        folder=folder,
        horizon=horizon,
        iterations=iterations,
        frames_per_batch=frames,
        envs=envs,
        checkpoint=checkpoint,
        normalized=normalized,
        evaluation=video,
        callbacks=[VideoCallback()] if video else [],
    )


def main(argv=None):
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    ap.add_argument("--algorithm", default="mappo", choices=["mappo", "ippo", "masac"], help="BenchMARL algorithm")
    ap.add_argument("--scenario", default="case2", help="a registered scenario (bearing scenarios)")
    ap.add_argument("--iterations", type=int, default=2, help="BenchMARL iterations (collect, then train)")
    ap.add_argument("--envs", type=int, default=16, help="batched worlds per collection")
    ap.add_argument("--frames", type=int, default=2000, help="frames (world steps) per iteration")
    ap.add_argument("--horizon", type=float, default=5.0, help="episode length (s)")
    ap.add_argument(
        "--folder", default=None, help="BenchMARL's output folder, created if missing; None: a temporary one"
    )
    ap.add_argument(
        "--checkpoint",
        action="store_true",
        help="write BenchMARL's checkpoint at the end (then: bearing leaderboard --policy <its .pt>)",
    )
    ap.add_argument(
        "--video", action="store_true", help="evaluate at the end and write the video of world 0 (FOLDER/<run>/videos/)"
    )
    ap.add_argument(
        "--normalized", action="store_true", help="train on the normalized=True spaces (float32 in [-1, 1])"
    )
    args = ap.parse_args(argv)
    exp = experiment(
        args.algorithm,
        args.scenario,
        args.iterations,
        args.envs,
        args.frames,
        args.horizon,
        folder=args.folder,
        video=args.video,
        checkpoint=args.checkpoint,
        normalized=args.normalized,
    )
    exp.run()
    print(
        f"{args.algorithm} on {args.scenario}: {exp.n_iters_performed} iterations, {exp.total_frames} frames; "
        f"BenchMARL's logs in {exp.folder_name}"
    )
    from agents.foreign import describe

    for path in sorted(Path(exp.folder_name).glob("checkpoints/*.pt")):
        describe(path, observation="normalized" if args.normalized else "raw")  # the spaces it was trained on
        print(f"checkpoint: {path} (bearing leaderboard --policy {path})")
    return exp


if __name__ == "__main__":
    main()
