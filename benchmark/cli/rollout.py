"""``bearing rollout``: one episode of a baseline, controller or checkpoint, plotted."""

from __future__ import annotations

import json

from .common import POSITIVE, SEED, command, trust_arg


def add(sub) -> None:
    o = command(
        sub,
        "rollout",
        "roll out one episode of a baseline, controller or checkpoint and plot it",
        "bearing rollout --scenario paper_case2 --policy paper --out results/rollout",
        run,
    )
    o.add_argument("--scenario", default="paper_case1", help="a registered scenario")
    o.add_argument(
        "--policy",
        default="smooth+projection",
        help="a registered baseline (bearing scenarios lists them), module:factory, an SB3 checkpoint "
        ".zip, a TorchRL/BenchMARL .pt or an RLlib module folder",
    )
    o.add_argument("--seed", type=SEED, default=0, help="seed of the start (and noise)")
    o.add_argument("--horizon", type=POSITIVE, default=None, help="episode length in seconds (default: the scenario's)")
    o.add_argument("--out", required=True, help="output folder")
    o.add_argument(
        "--video",
        default=None,
        metavar="FILE",
        help="also write the episode as a video: FILE.mp4 or FILE.gif (needs the video extra; a GIF writes "
        "about 4x slower and is about 10x larger: docs/performance.md)",
    )
    trust_arg(o)


def run(args) -> int:
    from ..episode import prepare, run_episode

    ep = prepare(args.scenario, args.policy, args.horizon, trust=args.trust_checkpoint)
    s, env = ep.env.scenario, ep.env
    print(
        f"{s.name}: n = {s.n} (leaders {s.n_l}, followers {s.n_f}), d = {s.d}, model {s.model.name}, "
        f"leaders {type(s.leader_motion).__name__}, control period {s.control_dt} s x {s.substeps} substeps, "
        f"horizon {s.horizon} s\nobservation {env.observation_space.shape} per follower, action "
        f"{env.action_space.shape} in [-{s.u_max:g}, {s.u_max:g}]"
        + (f"; then rendering {args.video}" if args.video else "")
    )
    result = run_episode(ep, args.out, seed=args.seed, video=args.video)
    print(json.dumps({k: result[k] for k in ("ended", "final_position_error", "final_velocity_error")}, indent=1))
    print(f"wrote {len(result['figures'])} figures and a JSON summary to {args.out}/")
    return 0 if result["finite"] else 1
