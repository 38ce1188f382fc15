"""``bearing train``: an RL policy under the same observation, one seed or several."""

from __future__ import annotations

import sys

from agents.algos import ALGOS
from agents.recipe import ABLATIONS, LOG_FORMATS, RUNS, fields
from agents.recipe import RECIPE as R
from bearing_env.vector import REWARD_KINDS

from .common import COUNT, DEGREE, FINITE, NONNEGATIVE, POSITIVE, SEED, command, progress_arg

# options handed to agents.train.resolve_options as they are
PASSED = (
    "algo",
    "policy",
    "frame_stack",
    "decision_period",
    "features",
    "timesteps",
    "eval_every",
    "num_worlds",
    "horizon",
    "action_scale",
    "action_bound",
    "reward",
    "reward_scale",
    "name",
    "obs_max_degree",
    "base",
    "gamma_horizon",
    "n_steps",
    "n_epochs",
    "learning_rate",
    "curriculum",
    "log_std_init",
    "integral",
    "fresh",
    "log",
)


def _bound(text: str):
    return text if text == "reach" else POSITIVE(text)


def add(sub) -> None:
    t = command(
        sub,
        "train",
        "train an RL policy (PPO, SAC, RecurrentPPO) under the same observation",
        "bearing train --suite default+2d+sampled --seeds 0-2 --out results/train/ppo-deepsets",
        run,
    )
    t.add_argument("--algo", default=R.algo, choices=list(ALGOS), help="SB3 algorithm (agents.algos.ALGOS)")
    t.add_argument(
        "--run",
        default=None,
        choices=[*RUNS, *ABLATIONS],
        metavar="RUN",
        help="a shipped entry's run (agents.recipe.RUNS: " + ", ".join(RUNS) + ") or an ablation's "
        "(agents.recipe.ABLATIONS: " + ", ".join(ABLATIONS) + "); options given beside it override "
        "its values",
    )
    t.add_argument(
        "--scenario",
        nargs="+",
        default=None,
        metavar="NAME",
        help="registered scenarios not in a test split; several train one policy on all of them at once",
    )
    t.add_argument(
        "--suite",
        default=R.suite,
        metavar="QUERY",
        help="train on every train-split scenario of a suite query (default, without --scenario: "
        "default+2d+sampled, the shipped 2-D entries' split)",
    )
    t.add_argument(
        "--formations",
        type=COUNT,
        default=R.formations,
        metavar="N",
        help="with --suite: train on the first N formations of each train distribution (default "
        "bearing_env.suite.FIT_FORMATIONS, 16), one world each",
    )
    t.add_argument(
        "--fresh-formations",
        dest="fresh",
        action="store_true",
        default=R.fresh,
        help="one world per formation, a new one every episode, drawn from the train distributions' "
        "members after the first --formations (those are held out: checkpoint selection runs on "
        "them); the curve also gives the formations it trains on (the generalisation gap)",
    )
    t.add_argument("--timesteps", type=COUNT, default=R.timesteps, help="environment steps, counted per follower row")
    t.add_argument("--seed", type=SEED, default=0, help="training seed (worlds, network initialisation)")
    t.add_argument(
        "--seeds",
        default=None,
        metavar="0-4|1,5,9",
        help="train one policy per seed into OUT/seed_<k>/ and summarise them in OUT/seeds.json",
    )
    t.add_argument(
        "--grid",
        action="append",
        default=None,
        metavar="KEY=V1,V2",
        help="train every seed at every combination of these option values (repeatable; e.g. "
        "learning_rate=3e-4,1e-4); with --executor ray each is a Ray Tune trial",
    )
    t.add_argument(
        "--search",
        type=COUNT,
        default=None,
        metavar="TRIALS",
        help="an optuna TPE search of this many trials over the PPO options of agents.search.SPACE "
        "(trial 0: this command's options), one --seed each, into OUT/trial_K/ and OUT/search.json "
        "with its budget in environment steps, episodes and CPU minutes",
    )
    t.add_argument(
        "--executor",
        default="local",
        choices=["local", "ray"],
        help="with --seeds: one after another, or as Ray Tune trials (needs the ray extra)",
    )
    t.add_argument(
        "--address", default=None, help="with --executor ray: the Ray cluster to join (default: a local Ray)"
    )
    t.add_argument("--out", required=True, help="output folder for the checkpoint, config, curves, logs")
    t.add_argument(
        "--num-worlds",
        type=COUNT,
        default=R.num_worlds,
        help="batched worlds per scenario (rows = worlds x followers, over every scenario)",
    )
    t.add_argument(
        "--horizon",
        type=POSITIVE,
        default=R.horizon,
        help="training episode length in seconds (default: each scenario's own, as its tests)",
    )
    t.add_argument("--frame-stack", type=COUNT, default=R.frame_stack, help="stack this many observations (memory)")
    t.add_argument(
        "--integral",
        nargs="?",
        const="plain",
        default=R.integral,
        choices=["plain", "gated"],
        help="deepsets: each follower also reads z_i, the integral of its summed bearing error over "
        "its own decisions (memory: a force held at the target, e.g. its weight, is learnable); "
        "gated: integrated near the target only (agents.features, eq. gated integral)",
    )
    t.add_argument(
        "--no-normalize",
        action="store_true",
        help="disable VecNormalize of observations for --policy mlp (deepsets never uses it)",
    )
    t.add_argument(
        "--action-scale",
        type=POSITIVE,
        default=R.action_scale,
        help="force (N) per unit of policy action; for --base, the bound of the correction",
    )
    t.add_argument(
        "--action-bound",
        type=_bound,
        default=R.action_bound,
        metavar="A|reach",
        help="the action space is [-A, A] per axis, so A x action-scale is the largest force; reach: "
        "u_max / action-scale over the training scenarios, the actuator's whole range (1 with --base)",
    )
    t.add_argument(
        "--reward",
        default=R.reward,
        choices=list(REWARD_KINDS),
        help="reward kind: exp(-w (err + 0.1 verr)), bearing, or log (decades of error removed, "
        "10 m to 1 mm: the leaderboard's unit)",
    )
    t.add_argument(
        "--reward-scale",
        type=NONNEGATIVE,
        default=R.reward_scale,
        help="w_position of the tracking reward; larger asks for more precision (velocity weight: 0.1 x)",
    )
    t.add_argument(
        "--policy",
        default=R.policy,
        choices=["mlp", "deepsets"],
        help="network: an MLP on the padded observation, or the permutation-invariant set encoder "
        "(agents.features; the default for ppo, mlp for the others)",
    )
    t.add_argument(
        "--base",
        default=R.base,
        metavar="BASELINE",
        help="train a residual on this registered baseline (u = u_base + gated, bounded correction)",
    )
    t.add_argument(
        "--decision-period",
        type=NONNEGATIVE,
        default=R.decision_period,
        metavar="S",
        help="hold each action this many seconds (action repeat; 0: decide every control period; "
        "default 0.05 for a memoryless policy, 0 with --frame-stack or recurrent_ppo)",
    )
    t.add_argument(
        "--gamma-horizon",
        type=POSITIVE,
        default=R.gamma_horizon,
        metavar="S",
        help="discount set per second: gamma = exp(-decision period / S) per decision",
    )
    t.add_argument("--sde", action="store_true", help="state-dependent exploration (gSDE)")
    t.add_argument("--log-std-init", type=FINITE, default=R.log_std_init, help="initial log std of the Gaussian policy")
    t.add_argument(
        "--n-steps",
        type=COUNT,
        default=R.n_steps,
        help="PPO / RecurrentPPO rollout length per row (batch: rows x n-steps / 4)",
    )
    t.add_argument("--n-epochs", type=COUNT, default=R.n_epochs, help="PPO / RecurrentPPO epochs per rollout")
    t.add_argument("--learning-rate", type=POSITIVE, default=R.learning_rate, help="learning rate")
    t.add_argument(
        "--curriculum",
        type=POSITIVE,
        default=R.curriculum,
        metavar="X",
        help="start radius curriculum: starts at X of their offset, growing to 1 over half the run",
    )
    t.add_argument(
        "--eval-every",
        type=COUNT,
        default=R.eval_every,
        help="evaluate on the validation seeds this often (the best evaluation is best.zip)",
    )
    t.add_argument("--name", default=R.name, help="entry name on the leaderboard (default: from the algorithm)")
    t.add_argument(
        "--features",
        default=R.features,
        choices=["all", "no_position"],
        help="no_position: the policy ignores its own absolute position (default for deepsets, "
        "which needs it; all for mlp)",
    )
    t.add_argument(
        "--obs-max-degree",
        type=DEGREE,
        default=R.obs_max_degree,
        help="mlp: pad the observation to this many neighbour slots (to act on larger formations); "
        "deepsets reads any number",
    )
    t.add_argument(
        "--log",
        nargs="+",
        choices=LOG_FORMATS,
        default=R.log,
        metavar="FORMAT",
        help=f"SB3's log of training metrics and validation into OUT/logs/ (progress.csv, ...): any of "
        f"{', '.join(LOG_FORMATS)} (wandb needs wandb and its login); default csv, and tensorboard when installed",
    )
    progress_arg(t)


def recipe(args):
    """The TrainConfig these arguments ask for: ``--run``'s (else the recipe) with every option given
    on the command line (a value other than the recipe's default) in its place."""
    base = {**RUNS, **ABLATIONS}[args.run] if getattr(args, "run", None) else R
    given = {k: getattr(args, k) for k in fields() if getattr(args, k) != getattr(R, k)}
    return base.replace(**{k: tuple(v) if isinstance(v, list) else v for k, v in given.items()})


def train_options(args) -> tuple[list[str], dict]:
    """The scenarios and ``agents.train.train`` keywords these arguments ask for."""
    from agents.train import resolve_options, training_scenarios
    from bearing_env.suite import FIT_FORMATIONS

    cfg = recipe(args)
    options = resolve_options(normalize=not cfg.no_normalize, use_sde=cfg.sde, **{k: getattr(cfg, k) for k in PASSED})
    return training_scenarios(args.scenario, cfg.suite, cfg.formations or FIT_FORMATIONS), options


def run(args) -> int:
    try:
        from agents.sweep import parse_grid, parse_seeds, train_seeds
        from agents.train import train
    except ImportError as e:
        print(f"bearing train needs the rl extra (pip install -e '.[rl]'): {e}", file=sys.stderr)
        return 2
    from bearing_env.io import ensure_writable

    ensure_writable(args.out)
    scenarios, options = train_options(args)
    cfg = recipe(args)
    algo = cfg.algo
    where = scenarios[0] if len(scenarios) == 1 else f"{len(scenarios)} scenarios ({', '.join(scenarios)})"
    if args.search is not None:
        if args.seeds or args.grid or args.executor != "local":
            print(
                "bearing train: --search trains one --seed per trial, locally: drop --seeds, --grid and --executor",
                file=sys.stderr,
            )
            return 2
        from agents.search import search

        print(f"searching {args.search} trials of {algo} on {where}, {cfg.timesteps} steps each ...", flush=True)
        try:
            record = search(
                args.search, args.out, seed=args.seed, algo=algo, scenarios=scenarios, progress=args.progress, **options
            )
        except ValueError as e:
            print(f"bearing train: {e}", file=sys.stderr)
            return 2
        b, budget = record["best"], record["budget"]
        print(
            f"best trial {b['trial']}: validation log10 RMS {b['objective']:.3f} with {b['options']}; budget "
            f"{budget['env_steps']} environment steps, {budget['episodes']:.0f} episodes, "
            f"{budget['cpu_minutes']} CPU minutes; wrote {args.out}/search.json"
        )
        return 0
    seeds_text = args.seeds or (str(args.seed) if args.grid else None)
    if seeds_text:
        seeds = parse_seeds(seeds_text)
        grid = parse_grid(args.grid, set(options) - {"timesteps", "eval_every", "name"})
        print(
            f"training {algo} on {where}, seeds {seeds}, {cfg.timesteps} steps each, executor {args.executor} ...",
            flush=True,
        )
        summary = train_seeds(
            seeds,
            args.out,
            executor=args.executor,
            address=args.address,
            algo=algo,
            scenarios=scenarios,
            progress=args.progress,
            grid=grid,
            **options,
        )
        e = summary["objective"]
        print(
            f"selected checkpoints over {len(seeds)} seeds, validation log10 RMS position error: "
            f"mean {e['mean']:.3f}, std {e['std']:.3f}, range [{e['min']:.3f}, {e['max']:.3f}]; "
            f"wrote {args.out}/seed_*/ and {args.out}/seeds.json"
        )
        for g in summary.get("grid", []):
            print(f"  {g['options']}: mean {g['objective']['mean']:.3f} (sd {g['objective']['std']:.3f})")
        return 0
    print(
        f"training {algo} on {where} for {cfg.timesteps} steps (seed {args.seed}); building the env, "
        "compiling its kernels (about a minute on a cold cache) and evaluating the untrained policy first ...",
        flush=True,
    )
    res = train(algo, scenarios, seed=args.seed, out=args.out, progress=args.progress, **options)
    f, b = res["final"], res["best"]
    print(
        f"trained {algo} for {res['timesteps']} steps in {res['wall_time_s']:.0f} s; on validation seeds: final "
        f"model log10 RMS {f['objective']:.3f}, success {f['success_rate']:.2f}; selected (best.zip, at "
        f"{b['timesteps']} steps) {b['objective']:.3f}, success {b['success_rate']:.2f}; wrote {args.out}/"
    )
    return 0
