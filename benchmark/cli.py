"""The ``bearing`` command line: scenarios, certify, reproduce, rollout, train, leaderboard.

Every command that takes ``--scenario`` accepts every registered scenario (``bearing scenarios``
lists them); ``--import MODULE`` (any command, repeatable) imports your module first so the
scenarios and baselines it registers are known. ``--policy`` takes a registered baseline, a
``module:factory`` or an RL checkpoint.
"""
from __future__ import annotations

import argparse
import importlib
import json
import math
import sys
from pathlib import Path

from bearing_env.paper import PAPER_GAINS


def _scenarios(args) -> int:
    from bearing_env.core.geometry import lambda_min_Bff
    from bearing_env.registry import SCENARIOS, make_scenario

    tags = args.tags.split("+") if args.tags else ()
    rows = [("name", "tags", "n_f", "d", "model", "control", "λ_min(B*_ff)", "seeds")]
    for r in SCENARIOS.query(*tags):
        s = make_scenario(r.name)
        rows.append((r.name, ",".join(sorted(r.tags)), str(s.n_f), str(s.d), s.model.name,
                     f"{1 / s.control_dt:g} Hz", f"{lambda_min_Bff(s.p_star_array, s.edges, s.n_l):.4f}",
                     str(len(r.seeds))))
    widths = [max(len(row[k]) for row in rows) for k in range(len(rows[0]))]
    for row in rows:
        print("  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip())
    from baselines import BASELINES

    print("\nbaselines: " + ", ".join(r.name for r in BASELINES))
    return 0


def _scenario_arg(name: str):
    """A registered name, or a .json / .toml scenario file (with its gains table, if any)."""
    if name.endswith((".json", ".toml")):
        from bearing_env.scenario_file import load_scenario_file

        return load_scenario_file(name)
    from bearing_env.registry import make_scenario

    return make_scenario(name), None


def _certify(args) -> int:
    from bearing_env.certify import certified_fraction, certify

    scenario, file_gains = _scenario_arg(args.scenario)
    given = {k: getattr(args, k) for k in ("k_p", "adaptation_gain", "beta", "gamma") if getattr(args, k) is not None}
    gains = (file_gains or PAPER_GAINS).replace(**given)
    c = certify(scenario, args.mu, seed=args.seed, gains=gains)
    frac = certified_fraction(scenario, gains=gains)
    print(f"Certificate for {scenario.name} at mu = {args.mu} (seed {args.seed}); gains {gains}\n")
    print(c.table())
    print(f"\nV(0) = {c.V0:.5f}  (bearing {c.V0_bearing:.5f}, velocity {c.V0_velocity:.5f}, "
          f"eta {c.V0_eta:.5f}, parameter {c.V0_parameter:.5f});  delta_a = {c.delta_a:.5f}")
    print(f"Theorem 1 {'holds' if c.holds else 'does NOT hold'} for this initial state and these gains.")
    print(f"Certified share of the start distribution (some mu < mu_bar, {frac.starts} draws"
          f"{'' if frac.distinct else '; starts are fixed'}): {frac.fraction:.1%}")
    if args.json:
        from bearing_env.io import write_json

        write_json(args.json, c.as_dict() | {"certified_fraction": frac.fraction, "certified_starts": frac.starts})
    return 0


def _reproduce(args) -> int:
    from bearing_env.io import ensure_writable

    from .reproduce import run

    ensure_writable(args.out)
    summary = run(Path(args.out), seed=args.seed, quick=args.quick)
    print((Path(args.out) / "summary.md").read_text())
    return 0 if summary else 1


def _rollout(args) -> int:
    import numpy as np

    from bearing_env import VectorBearingEnv
    from bearing_env.io import ensure_writable, write_json
    from bearing_env.rollout import rollout

    from .plots import formation_figure_panels
    from .runner import _env_kwargs, entries_from

    out = ensure_writable(args.out)  # an unwritable --out fails now, not after the episode
    if args.video and not args.video.lower().endswith((".mp4", ".gif")):
        raise ValueError(f"--video {args.video}: the file must end in .mp4 or .gif")
    env = VectorBearingEnv(args.scenario, **({} if args.horizon is None else {"horizon": args.horizon}))
    entry = entries_from([args.policy], trust=args.trust_checkpoint)[0]
    s = env.scenario
    print(f"{s.name}: n = {s.n} (leaders {s.n_l}, followers {s.n_f}), d = {s.d}, model {s.model.name}, "
          f"leaders {type(s.leader_motion).__name__}, control period {s.control_dt} s x {s.substeps} substeps, "
          f"horizon {s.horizon} s\nobservation {env.observation_space.shape} per follower, action "
          f"{env.action_space.shape} in [-{s.u_max:g}, {s.u_max:g}]")
    policy = entry.load()
    if entry.kind == "rl":  # the first checkpoint (of a folder: the lowest seed) that can act on this scenario
        usable = [(p, k) for p in (make() for make in entry.factories()) if (k := _env_kwargs(p, s)) is not None]
        if not usable:
            policy.obs_max_degree(s)  # raises, saying why
        policy, kwargs = usable[0]
        env = VectorBearingEnv(s, **kwargs)
    r = rollout(policy, env, seed=args.seed, progress=True)
    tag = entry.name.replace(":", "-").replace("/", "-")
    files = formation_figure_panels(r, s, out, f"{s.name}_{tag}_", f"{s.name}, {entry.name}")
    result = {"scenario": s.name, "policy": entry.name, "seed": args.seed, "ended": str(r.reason[0]),
              "final_position_error": r.position_error[-1, 0].tolist(),
              "final_velocity_error": r.velocity_error[-1, 0].tolist(),
              "control_effort": r.effort[0].tolist(), "figures": files}
    if args.video:
        from bearing_env.render import rollout_video

        print(f"rendering {args.video} ...", flush=True)
        result["video"] = str(rollout_video(entry.load(), env, args.video, seed=args.seed))  # resets env
    write_json(out / f"{s.name}_{tag}.json", result)
    print(json.dumps({k: result[k] for k in ("ended", "final_position_error", "final_velocity_error")}, indent=1))
    print(f"wrote {len(files)} figures and a JSON summary to {out}/")
    return 0 if np.all(np.isfinite(r.position_error)) else 1


def train_options(args) -> tuple[list[str], dict]:
    """The scenarios and ``agents.train.train`` keywords that ``bearing train`` ARGS ask for, with
    the defaults that depend on other options resolved (deepsets for ppo, a 0.05 s decision period
    for a memoryless policy, no own position for deepsets, VecNormalize for mlp only)."""
    from bearing_env.registry import SCENARIOS, list_scenarios
    from bearing_env.registry import suite as suite_items

    scenarios = args.scenario
    if args.suite or not scenarios:
        scenarios = [it.name for it in suite_items(args.suite or "default+2d+sampled", "train")]
    for name in scenarios:
        if SCENARIOS.get(name).split == "test":
            raise ValueError(f"{name!r} is a test scenario; train on the train split: "
                             f"{', '.join(list_scenarios('train'))}")
    policy = args.policy or ("deepsets" if args.algo == "ppo" else "mlp")
    deepsets = policy == "deepsets"
    memoryless = args.frame_stack == 1 and args.algo != "recurrent_ppo"
    decision = args.decision_period if args.decision_period is not None else (0.05 if memoryless else 0.0)
    options = dict(timesteps=args.timesteps, eval_every=args.eval_every, num_worlds=args.num_worlds,
                   horizon=args.horizon, frame_stack=args.frame_stack, normalize=not (args.no_normalize or deepsets),
                   action_scale=args.action_scale, reward=args.reward, reward_scale=args.reward_scale, name=args.name,
                   obs_max_degree=args.obs_max_degree, features=args.features or ("no_position" if deepsets else "all"),
                   policy=policy, base=args.base, decision_period=decision or None, gamma_horizon=args.gamma_horizon,
                   use_sde=args.sde, log_std_init=args.log_std_init, n_steps=args.n_steps, n_epochs=args.n_epochs,
                   learning_rate=args.learning_rate, curriculum=args.curriculum)
    return scenarios, options


def _train(args) -> int:
    try:
        from agents.train import train
    except ImportError as e:
        print(f"bearing train needs the rl extra (pip install -e '.[rl]'): {e}", file=sys.stderr)
        return 2
    from bearing_env.io import ensure_writable

    ensure_writable(args.out)
    args.scenario, options = train_options(args)
    where = args.scenario[0] if len(args.scenario) == 1 else f"{len(args.scenario)} scenarios ({', '.join(args.scenario)})"
    if args.grid and not args.seeds:
        args.seeds = str(args.seed)
    if args.seeds:
        from agents.sweep import parse_grid, parse_seeds, train_seeds

        seeds = parse_seeds(args.seeds)
        grid = parse_grid(args.grid, set(options) - {"timesteps", "eval_every", "name"})
        print(f"training {args.algo} on {where}, seeds {seeds}, {args.timesteps} steps each, "
              f"executor {args.executor} ...", flush=True)
        summary = train_seeds(seeds, args.out, executor=args.executor, address=args.address, algo=args.algo,
                              scenarios=args.scenario, progress=args.progress, grid=grid, **options)
        e = summary["objective"]
        print(f"selected checkpoints over {len(seeds)} seeds, validation log10 RMS position error: mean {e['mean']:.3f}, "
              f"std {e['std']:.3f}, range [{e['min']:.3f}, {e['max']:.3f}]; wrote {args.out}/seed_*/ and "
              f"{args.out}/seeds.json")
        for g in summary.get("grid", []):
            print(f"  {g['options']}: mean {g['objective']['mean']:.3f} (sd {g['objective']['std']:.3f})")
        return 0
    print(f"training {args.algo} on {where} for {args.timesteps} steps (seed {args.seed}); building the env, "
          "compiling its kernels (about a minute on a cold cache) and evaluating the untrained policy first ...",
          flush=True)
    res = train(args.algo, args.scenario, seed=args.seed, out=args.out, progress=args.progress, **options)
    f, b = res["final"], res["best"]
    print(f"trained {args.algo} for {args.timesteps} steps in {res['wall_time_s']:.0f} s; on validation seeds: final "
          f"model log10 RMS {f['objective']:.3f}, success {f['success_rate']:.2f}; selected (best.zip, at "
          f"{b['timesteps']} steps) {b['objective']:.3f}, success {b['success_rate']:.2f}; wrote {args.out}/")
    return 0


def _warmup(args) -> int:
    from .warmup import warmup

    print(f"warmup: done in {warmup(args.workers):.0f} s; later processes load the kernels from numba's cache")
    return 0


def _tune(args) -> int:
    from bearing_env.io import write_json

    from .tune import tune

    res = tune(args.entry, args.suite, trials=args.trials, seed=args.seed, seeds_per_scenario=args.seeds,
               workers=args.workers, progress=args.progress)
    out = Path(args.out) if args.out else Path(__file__).resolve().parent.parent / "baselines" / "tuned" / f"{args.entry}.json"
    write_json(out, res | {"command": "bearing " + " ".join(args.argv)})
    print(f"{args.entry}: objective {res['default_objective']:.3f} with its default gains -> {res['best_objective']:.3f} "
          f"with {res['gains']} ({args.trials} trials on {len(res['scenarios'])} train scenarios, "
          f"{res['wall_time_s']:.0f} s); wrote {out}")
    return 0


def _leaderboard(args) -> int:
    from .leaderboard import leaderboard

    cmd = "bearing " + " ".join(args.argv)
    res = leaderboard(args.suite, args.out, policies=args.policy, quick=args.quick, workers=args.workers,
                      command=cmd, imports=args.imports, trust=args.trust_checkpoint, progress=args.progress,
                      executor=args.executor, address=args.address)
    print(f"wrote leaderboard.md, leaderboard.json, episodes.csv/json and {len(res['files'])} plots to {args.out}/ "
          f"in {res['meta']['wall_time_s']:.0f} s")
    return 0


def _count(minimum: int):
    """argparse type: an integer >= minimum (named in the error)."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {value}")
        return value
    parse.__name__ = f"integer >= {minimum}"
    return parse


def _number(positive: bool = False, nonnegative: bool = False):
    """argparse type: a finite float (optionally > 0 or >= 0)."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be finite, got {text}")
        if positive and value <= 0:
            raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
        if nonnegative and value < 0:
            raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
        return value
    parse.__name__ = "positive number" if positive else "non-negative number" if nonnegative else "finite number"
    return parse


SEED, COUNT, WORKERS = _count(0), _count(1), _count(1)
POSITIVE, NONNEGATIVE, FINITE = _number(positive=True), _number(nonnegative=True), _number()


def _trust_arg(p) -> None:
    p.add_argument("--trust-checkpoint", action="store_true",
                   help="allow unpickling the --policy checkpoint (runs code from the file; off by default: "
                        "checkpoints are loaded as data and one that needs unpickling is refused)")


class _Help(argparse.RawDescriptionHelpFormatter):
    """Descriptions keep their line breaks; every option with a value shows its default."""

    def _get_help_string(self, action):
        text = action.help or ""
        quiet = action.default is None or action.default is False or action.default == [] \
            or action.default is argparse.SUPPRESS or isinstance(action, argparse._StoreFalseAction)
        if "%(default)" in text or quiet or not action.option_strings:
            return text
        return f"{text} (default: %(default)s)"


def _command(sub, name: str, summary: str, example: str, func):
    p = sub.add_parser(name, help=summary, description=f"{summary[0].upper()}{summary[1:]}.\n\nExample:\n  {example}",
                       formatter_class=_Help)
    p.set_defaults(func=func)
    return p


def _progress_arg(p) -> None:
    p.add_argument("--no-progress", dest="progress", action="store_false",
                   help="no progress bars (for logs); the one-line status messages stay")


def build_parser() -> argparse.ArgumentParser:
    from bearing_env import __version__

    ap = argparse.ArgumentParser(prog="bearing", formatter_class=_Help,
                                 description="Bearing-only formation control benchmark: scenarios, the paper's "
                                             "certificate, baselines, RL training, tuning and the leaderboard.\n\n"
                                             "Example:\n  bearing leaderboard --suite default --out results/leaderboard")
    ap.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    ap.add_argument("--import", dest="imports", action="append", default=[], metavar="MODULE",
                    help="import MODULE first (it may register scenarios and baselines); repeatable")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")

    sc = _command(sub, "scenarios", "list the registered scenarios (name, tags, size, rate) and baselines",
                  "bearing scenarios --tags test+3d", _scenarios)
    sc.add_argument("--tags", default="", help="only scenarios with these tags, joined by + (e.g. test+3d)")

    c = _command(sub, "certify", "Lemma 2 / Theorem 1 certificate of a scenario's initial state",
                 "bearing certify --scenario paper_case1 --mu 0.93", _certify)
    c.add_argument("--scenario", default="paper_case1", help="a registered scenario or a .json/.toml scenario file")
    c.add_argument("--mu", type=POSITIVE, default=0.93, help="the level mu of the sublevel set Omega_c, in (0, 2]")
    c.add_argument("--seed", type=SEED, default=0, help="seed of the initial state where it is random")
    c.add_argument("--k-p", type=NONNEGATIVE, default=None,
                   help=f"bearing gain k_p (default: the file's, else the paper's {PAPER_GAINS.k_p:g})")
    c.add_argument("--adaptation-gain", type=NONNEGATIVE, default=None,
                   help=f"Lambda = this times I (default: the file's, else the paper's {PAPER_GAINS.adaptation_gain:g})")
    c.add_argument("--beta", type=NONNEGATIVE, default=None,
                   help=f"beta (default: the file's, else the paper's {PAPER_GAINS.beta:g})")
    c.add_argument("--gamma", type=NONNEGATIVE, default=None,
                   help="gamma (default: 1 if the leaders accelerate, else 0, as the paper)")
    c.add_argument("--json", help="also write the certificate as JSON to this file")

    r = _command(sub, "reproduce", "the paper's Section IV: Fig. 1 and 2 panels and a summary (unclipped input)",
                 "bearing reproduce --out results/reproduce --quick", _reproduce)
    r.add_argument("--out", required=True, help="output folder for PNGs, summary.json, summary.md")
    r.add_argument("--seed", type=SEED, default=0, help="seed for Case 2's random starts")
    r.add_argument("--quick", action="store_true", help="10 s horizons instead of 100 s / 30 s")

    t = _command(sub, "train", "train an RL policy (PPO, SAC, RecurrentPPO) under the same observation",
                 "bearing train --suite default+2d+sampled --seeds 0-2 --out results/train/ppo-deepsets",
                 _train)
    t.add_argument("--algo", default="ppo", choices=["ppo", "sac", "recurrent_ppo"], help="SB3 algorithm")
    t.add_argument("--scenario", nargs="+", default=None, metavar="NAME",
                   help="registered scenarios not in a test split; several train one policy on all of them at once")
    t.add_argument("--suite", default=None, metavar="QUERY",
                   help="train on every train-split scenario of a suite query (default, without --scenario: "
                        "default+2d+sampled, the shipped 2-D entries' split)")
    t.add_argument("--timesteps", type=COUNT, default=1_500_000, help="environment steps, counted per follower row")
    t.add_argument("--seed", type=SEED, default=0, help="training seed (worlds, network initialisation)")
    t.add_argument("--seeds", default=None, metavar="0-4|1,5,9",
                   help="train one policy per seed into OUT/seed_<k>/ and summarise them in OUT/seeds.json")
    t.add_argument("--grid", action="append", default=None, metavar="KEY=V1,V2",
                   help="train every seed at every combination of these option values (repeatable; e.g. "
                        "learning_rate=3e-4,1e-4); with --executor ray each is a Ray Tune trial")
    t.add_argument("--executor", default="local", choices=["local", "ray"],
                   help="with --seeds: one after another, or as Ray Tune trials (needs the ray extra)")
    t.add_argument("--address", default=None, help="with --executor ray: the Ray cluster to join (default: a local Ray)")
    t.add_argument("--out", required=True, help="output folder for the checkpoint, config, curves, logs")
    t.add_argument("--num-worlds", type=COUNT, default=2,
                   help="batched worlds per scenario (rows = worlds x followers, over every scenario)")
    t.add_argument("--horizon", type=POSITIVE, default=None,
                   help="training episode length in seconds (default: each scenario's own, as its tests)")
    t.add_argument("--frame-stack", type=COUNT, default=1, help="stack this many observations (memory)")
    t.add_argument("--no-normalize", action="store_true",
                   help="disable VecNormalize of observations for --policy mlp (deepsets never uses it)")
    t.add_argument("--action-scale", type=POSITIVE, default=20.0,
                   help="force (N) per unit of policy action; for --base, the bound of the correction")
    t.add_argument("--reward", default="log", choices=["tracking", "bearing", "log"],
                   help="reward kind: exp(-w (err + 0.1 verr)), bearing, or log (decades of error removed, "
                        "10 m to 1 mm: the leaderboard's unit)")
    t.add_argument("--reward-scale", type=NONNEGATIVE, default=1.0,
                   help="w_position of the tracking reward; larger asks for more precision (velocity weight: 0.1 x)")
    t.add_argument("--policy", default=None, choices=["mlp", "deepsets"],
                   help="network: an MLP on the padded observation, or the permutation-invariant set encoder "
                        "(agents.features; the default for ppo, mlp for the others)")
    t.add_argument("--base", default=None, metavar="BASELINE",
                   help="train a residual on this registered baseline (u = u_base + gated, bounded correction)")
    t.add_argument("--decision-period", type=NONNEGATIVE, default=None, metavar="S",
                   help="hold each action this many seconds (action repeat; 0: decide every control period; "
                        "default 0.05 for a memoryless policy, 0 with --frame-stack or recurrent_ppo)")
    t.add_argument("--gamma-horizon", type=POSITIVE, default=2.0, metavar="S",
                   help="discount set per second: gamma = exp(-decision period / S) per decision")
    t.add_argument("--sde", action="store_true", help="state-dependent exploration (gSDE)")
    t.add_argument("--log-std-init", type=FINITE, default=None, help="initial log std of the Gaussian policy")
    t.add_argument("--n-steps", type=COUNT, default=128,
                   help="PPO / RecurrentPPO rollout length per row (batch: rows x n-steps / 4)")
    t.add_argument("--n-epochs", type=COUNT, default=5, help="PPO / RecurrentPPO epochs per rollout")
    t.add_argument("--learning-rate", type=POSITIVE, default=None, help="learning rate")
    t.add_argument("--curriculum", type=POSITIVE, default=None, metavar="X",
                   help="start radius curriculum: starts at X of their offset, growing to 1 over half the run")
    t.add_argument("--eval-every", type=COUNT, default=200_000,
                   help="evaluate on the validation seeds this often (the best evaluation is best.zip)")
    t.add_argument("--name", default=None, help="entry name on the leaderboard (default: from the algorithm)")
    t.add_argument("--features", default=None, choices=["all", "no_position"],
                   help="no_position: the policy ignores its own absolute position (default for deepsets, "
                        "which needs it; all for mlp)")
    t.add_argument("--obs-max-degree", type=SEED, default=7,
                   help="mlp: pad the observation to this many neighbour slots (to act on larger formations); "
                        "deepsets reads any number")
    _progress_arg(t)

    tu = _command(sub, "tune", "choose an entry's gains on a suite's train split (optuna TPE, fixed budget)",
                  "bearing tune --entry pd --suite default --trials 40", _tune)
    tu.add_argument("--entry", required=True, help="a registered baseline with a tuning space (pd, pid, smooth+projection, ...)")
    tu.add_argument("--suite", default="default", help="suite whose train split is searched")
    tu.add_argument("--trials", type=COUNT, default=40, help="budget: trials")
    tu.add_argument("--seeds", type=COUNT, default=5, help="train seeds per scenario in each trial")
    tu.add_argument("--seed", type=SEED, default=0, help="sampler seed")
    tu.add_argument("--workers", type=WORKERS, default=None, help="worker processes (default: one per core)")
    tu.add_argument("--out", default=None, help="gains file to write (default: baselines/tuned/ENTRY.json)")
    _progress_arg(tu)

    lb = _command(sub, "leaderboard", "evaluate every entry on a suite and rank them with CIs",
                  "bearing leaderboard --suite default --out results/leaderboard --policy my_model.zip", _leaderboard)
    lb.add_argument("--suite", default="default", help="a suite: a tag or tags joined by + (default, quick, smoke, 3d+default, ...)")
    lb.add_argument("--out", required=True, help="output folder (replaced whole when the run completes)")
    lb.add_argument("--policy", action="append", default=[],
                    help="extra entry: an RL checkpoint (.zip with its .json) or a module:factory controller; repeatable")
    lb.add_argument("--quick", action="store_true", help="the quick suite with 5 seeds per scenario")
    lb.add_argument("--workers", type=WORKERS, default=None,
                    help="worker processes, or Ray CPUs for a local Ray (default: one per core)")
    lb.add_argument("--executor", default="local", choices=["local", "ray"],
                    help="run the jobs in a local process pool or as Ray tasks (needs the ray extra)")
    lb.add_argument("--address", default=None,
                    help="with --executor ray: the cluster to join (ray.init's address, e.g. auto or ray://host:10001; "
                         "default: start a local Ray)")
    _trust_arg(lb)
    _progress_arg(lb)

    w = _command(sub, "warmup", "compile every kernel once for this machine (numba's on-disk cache; make does it "
                                "after installing)", "bearing warmup", _warmup)
    w.add_argument("--workers", type=WORKERS, default=None, help="processes (default: one per core, at most 2)")

    o = _command(sub, "rollout", "roll out one episode of a baseline, controller or checkpoint and plot it",
                 "bearing rollout --scenario paper_case2 --policy paper --out results/rollout", _rollout)
    o.add_argument("--scenario", default="paper_case1", help="a registered scenario")
    o.add_argument("--policy", default="smooth+projection",
                   help="a registered baseline (bearing scenarios lists them), module:factory or a checkpoint .zip")
    o.add_argument("--seed", type=SEED, default=0, help="seed of the start (and noise)")
    o.add_argument("--horizon", type=POSITIVE, default=None, help="episode length in seconds (default: the scenario's)")
    o.add_argument("--out", required=True, help="output folder")
    o.add_argument("--video", default=None, metavar="FILE",
                   help="also write the episode as a video: FILE.mp4 or FILE.gif (needs the video extra)")
    _trust_arg(o)
    return ap


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    args.argv = argv
    try:
        for m in args.imports:
            try:
                importlib.import_module(m)
            except ImportError as e:
                raise ValueError(f"--import {m}: {e}") from e
        return args.func(args)
    except ValueError as e:  # bad input: one clear line, no traceback
        print(f"bearing {args.command}: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # an unwritable or missing path
        print(f"bearing {args.command}: error: {e.strerror or e}: {e.filename or ''}".rstrip(": "), file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
