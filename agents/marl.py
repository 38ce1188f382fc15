"""MAPPO and IPPO through BenchMARL's own runner, shipped as leaderboard entries (``make train-marl``).

    python -m agents.marl --algorithm mappo --seeds 0-4 --out results/marl/mappo
    python -m agents.marl --ship results/marl/mappo results/marl/ippo

(BenchMARL's progress bar is tqdm's: ``TQDM_DISABLE=1`` in the environment hides it, as ``make train-marl`` does.)

Both train one MLP actor shared by the followers (BenchMARL's ``share_policy_params``) on the
nominal track's train scenario (:data:`RECIPE` ``scenario``), deciding every control period,
from the bearing-only observation (:mod:`bearing_env.integrations.benchmarl`). MAPPO's critic reads
the full state (``"state"``, in training only); IPPO's reads the follower's own observation. Every
``eval_every`` frames the actor is read back as data, as the leaderboard reads it
(:func:`agents.foreign.torch_layers`, :class:`~agents.foreign.ForeignActor`: each follower's force from
its own row), and scored by :func:`agents.train.evaluate` on the validation seeds of the nominal
track's train split; the best-scoring actor is kept, as ``bearing train`` keeps ``best.zip``.

A run writes ``OUT/seed_K/``: ``actor.pt`` (the kept actor's weights only, in BenchMARL's
checkpoint layout ``loss_followers.actor_network_params...``), ``actor.json`` (name, activation,
action map, and the ``training`` record: algorithm, seed, frames, episodes, wall time, recipe,
versions, the kept evaluation) and ``learning_curve.csv``. ``--ship`` copies every seed's actor to
``agents/checkpoints/NAME/d2_seedK.pt`` (a folder of ``.pt`` files is one entry: ``rl:NAME``) and
the curves to ``docs/rl/``. Needs the ``rl`` and ``benchmarl`` extras.
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
from benchmarl.experiment.callback import Callback
from tqdm.auto import tqdm

from bearing_env import checks
from bearing_env.io import MANIFEST, load_json, staged_dir, write_json, write_manifest, write_text
from bearing_env.registry import make_scenario
from bearing_env.vector import DEFAULT_REWARD

ALGORITHMS = ("mappo", "ippo")
RECIPE = dict(
    scenario="case2_train",  # the nominal track's train split (case1_random_start: validation only)
    horizon=None,
    reward="log",
    frames=600_000,
    frames_per_batch=6_000,
    envs=30,
    minibatch=1_500,
    minibatch_iters=8,
    lr=3e-4,
    gamma=0.995,
    lmbda=0.95,
    cells=[64, 64],
    tanh=True,
    scale="biased_softplus_0.1",
    features="all",
    model="mlp",
)  # model set: agents.marl_model
VALIDATION = ("case2_train", "case1_random_start")  # the nominal train split, scored on VALIDATION_SEEDS
EVAL_EVERY = 60_000  # frames


def experiment(
    algorithm: str = "mappo",
    scenario: str = "case2",
    *,
    seed: int = 0,
    folder: str | None = None,
    horizon: float | None = 5.0,
    reward: str = DEFAULT_REWARD,
    frames: int | None = None,
    iterations: int | None = None,
    frames_per_batch: int = 2000,
    envs: int = 16,
    minibatch: int | None = None,
    minibatch_iters: int = 4,
    lr: float = 3e-4,
    gamma: float | None = None,
    lmbda: float | None = None,
    cells=None,
    scale: str | None = None,
    tanh: bool | None = None,
    features: str = "all",
    normalized: bool = False,
    checkpoint: bool = False,
    evaluation: bool = False,
    callbacks=(),
    model: str = "mlp",
):
    """A BenchMARL ``Experiment`` of ``algorithm`` (mappo, ippo, masac) on bearing task ``scenario``;
    BenchMARL's own defaults (``base_experiment.yaml``, the algorithm's and MlpConfig's YAML) except what
    is passed. ``frames`` or ``iterations`` bound the run; ``checkpoint``: BenchMARL's checkpoint at the
    end (``<folder>/<run>/checkpoints/checkpoint_<frames>.pt``); ``evaluation``: BenchMARL's evaluation once, at
    the end (its callbacks' ``on_evaluation_end``). ``model``: ``mlp`` (BenchMARL's MlpConfig for actor and
    critic) or ``set`` (the SB3 entries' set encoder, :class:`agents.marl_model.SetEncoderConfig`, for the
    actor and IPPO's critic; MAPPO's critic on the state stays an MLP; needs ``features="no_position"``).
    ``normalized``: the task's normalized=True spaces (its actors then say so: agents.foreign.describe)."""
    from benchmarl.algorithms import IppoConfig, MappoConfig, MasacConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig

    from bearing_env.integrations.benchmarl import BearingTask

    algorithms = {"mappo": MappoConfig, "ippo": IppoConfig, "masac": MasacConfig}
    if algorithm not in algorithms:
        raise ValueError(f"unknown algorithm {algorithm!r}; use one of {sorted(algorithms)}")
    if (frames is None) == (iterations is None):
        raise ValueError(f"give frames or iterations (one of them), got frames={frames!r}, iterations={iterations!r}")
    config = ExperimentConfig.get_from_yaml()
    config.max_n_iters, config.max_n_frames = iterations, frames
    config.on_policy_collected_frames_per_batch = config.off_policy_collected_frames_per_batch = frames_per_batch
    config.on_policy_n_envs_per_worker = config.off_policy_n_envs_per_worker = envs
    config.on_policy_minibatch_size = config.off_policy_train_batch_size = minibatch or frames_per_batch // 4
    config.on_policy_n_minibatch_iters, config.off_policy_n_optimizer_steps = minibatch_iters, 16
    config.off_policy_memory_size = 10 * frames_per_batch
    config.evaluation, config.render, config.loggers, config.create_json = evaluation, False, ["csv"], False
    config.evaluation_interval = frames if frames is not None else int(iterations or 0) * frames_per_batch
    if folder is not None:
        Path(folder).mkdir(parents=True, exist_ok=True)  # BenchMARL creates its run folder inside, not the parents
    config.checkpoint_at_end, config.save_folder = checkpoint, folder or tempfile.mkdtemp(prefix="benchmarl_")
    config.lr = lr
    if gamma is not None:
        config.gamma = gamma
    algo = algorithms[algorithm].get_from_yaml()
    for key, value in (("lmbda", lmbda), ("scale_mapping", scale), ("use_tanh_normal", tanh)):
        if value is not None and hasattr(algo, key):
            setattr(algo, key, value)
    if model not in ("mlp", "set"):
        raise ValueError(f"unknown model {model!r}; use 'mlp' or 'set'")
    models = [MlpConfig.get_from_yaml() for _ in range(2)]
    for m in models:
        m.num_cells = list(cells or m.num_cells)
    if model == "set":
        from .marl_model import SetEncoderConfig

        if features != "no_position":
            raise ValueError("the set encoder reads the observation without the own position: features='no_position'")
        models = [SetEncoderConfig(), SetEncoderConfig() if algorithm == "ippo" else models[1]]
    task = getattr(BearingTask, scenario.upper()).get_task(
        config={"horizon": horizon, "reward": reward, "features": features, "normalized": normalized}
    )
    return Experiment(
        task=task,
        algorithm_config=algo,
        model_config=models[0],
        critic_model_config=models[1],
        seed=seed,
        config=config,
        callbacks=list(callbacks),
    )


def actor_state(experiment, group: str = "followers") -> dict:
    """The actor's weights of ``experiment``'s loss for ``group``, in BenchMARL's checkpoint layout."""
    state = experiment.losses[group].state_dict()
    return {
        f"loss_{group}": {
            k: v.detach().clone()
            for k, v in state.items()
            if k.startswith("actor_network_params.") and hasattr(v, "detach")
        }
    }


def episodes(frames, scenario: str | None = None, horizon: float | None = None) -> float:
    """World-episodes of full length in ``frames`` world-steps of the recipe's scenario and horizon (None: the
    scenario's own); a lower bound: episodes that end early count as full."""
    s = make_scenario(scenario or RECIPE["scenario"])
    return float(frames) * s.control_dt / (horizon or RECIPE["horizon"] or s.horizon)


def actor_config(name: str) -> dict:
    """What the recipe's actor's weights cannot say (agents.foreign's JSON): its activation, its action map
    (TanhNormal's u_max tanh(loc), or the Gaussian's loc in newtons, clipped to ±u_max by the env) and features."""
    return {
        "name": name,
        "activation": "tanh",
        "action": "tanh_normal" if RECIPE["tanh"] else "identity",
        "features": RECIPE["features"],
        "observation": "raw",
    }


class Select(Callback):
    """A BenchMARL callback: every ``every`` frames, the actor scored on the validation seeds (:data:`VALIDATION`);
    the best one saved to ``out/actor.pt`` and its evaluation to ``record``; ``curve`` holds every score."""

    def __init__(self, name: str, out: Path, every: int, record: dict):
        super().__init__()
        self.name, self.out, self.every, self.record = name, out, every, record
        self.next_at, self.best, self.curve, self.t0 = 0, np.inf, [], time.perf_counter()

    def score(self, frames: int) -> None:
        import torch

        from agents.foreign import ForeignActor, torch_layers
        from agents.train import evaluate

        state = actor_state(self.experiment)
        if RECIPE["model"] == "set":
            import copy

            from agents.marl_model import SetActor, SetEncoder

            encoder = next(m for m in self.experiment.policy.modules() if isinstance(m, SetEncoder))
            actor = SetActor(copy.deepcopy(encoder), tanh=RECIPE["tanh"])
        else:
            actor = ForeignActor(torch_layers(state, self.name)[1], "benchmarl", actor_config(self.name))
        res = evaluate(actor, [make_scenario(s) for s in VALIDATION])
        res.update(
            frames=int(frames), episodes=round(episodes(frames), 1), wall_time_s=round(time.perf_counter() - self.t0, 1)
        )
        self.curve.append(res)
        tqdm.write(
            f"{self.name} seed {self.record['seed']}: {frames} frames, validation objective "
            f"{res['objective']:.3f}, success {res['success_rate']:.2f}, failure {res['failure_rate']:.2f}"
        )
        if res["objective"] < self.best:
            self.best = res["objective"]
            torch.save(state, self.out / "actor.pt")  # not via a temporary name: torch.save names its archive by it
            self.record.update(evaluation=res, frames_selected=int(frames))

    def on_setup(self):
        self.score(0)
        self.next_at = self.every

    def on_train_end(self, training_td, group):
        frames = self.experiment.total_frames
        if frames >= self.next_at:
            self.next_at += self.every
            self.score(frames)


def train(
    algorithm: str,
    seed: int = 0,
    out="results/marl/run",
    frames: int = RECIPE["frames"],
    eval_every: int = EVAL_EVERY,
    name: str | None = None,
) -> dict:
    """One run of the shipped recipe (module docstring); returns its training record."""
    import torch

    if algorithm not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {algorithm!r}; use one of {list(ALGORITHMS)}")
    frames = checks.integer(frames, "frames", minimum=RECIPE["frames_per_batch"])
    eval_every = checks.integer(eval_every, "eval_every", minimum=1)
    name = name or algorithm
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    threads = torch.get_num_threads()
    torch.manual_seed(seed)
    torch.set_num_threads(1)
    torch.set_flush_denormal(True)  # saturated tanh units give denormal gradients, each ~100x slower on the CPU
    try:
        return _run(algorithm, seed, out, frames, eval_every, name)
    finally:  # the process's floating-point state as it was (flushing denormals is global to the thread)
        torch.set_flush_denormal(False)
        torch.set_num_threads(threads)


def _run(algorithm: str, seed: int, out: Path, frames: int, eval_every: int, name: str) -> dict:
    from agents.train import versions

    recipe = {k: v for k, v in RECIPE.items() if k != "frames"}
    record: dict = {
        "algorithm": algorithm,
        "library": "BenchMARL",
        "seed": int(seed),
        "recipe": recipe,
        "critic": "the full state (centralised, training only)"
        if algorithm == "mappo"
        else "the follower's own observation",
        "versions": versions(),
    }
    select = Select(name, out, eval_every, record)
    with tempfile.TemporaryDirectory(prefix="benchmarl_") as tmp:
        exp = experiment(
            algorithm,
            RECIPE["scenario"],
            seed=seed,
            folder=tmp,
            frames=frames,
            callbacks=[select],
            **{k: v for k, v in recipe.items() if k != "scenario"},
        )
        exp.run()
        record["frames"] = int(exp.total_frames)
    record.update(episodes=round(episodes(record["frames"]), 1), wall_time_s=round(time.perf_counter() - select.t0, 1))
    keys = list(select.curve[0])
    write_text(
        out / "learning_curve.csv",
        "\n".join([",".join(keys)] + [",".join(str(r[k]) for k in keys) for r in select.curve]) + "\n",
    )
    write_json(out / "actor.json", {**actor_config(name), "training": record})
    return record


def ship(runs: list[Path], checkpoints: Path | None = None, docs: Path | None = None) -> list[Path]:
    """Each run folder ``.../NAME`` (its ``seed_K/``) -> ``checkpoints/NAME/d2_seedK.pt`` + ``.json`` (the folder
    replaced whole) and ``docs/NAME-d2_seed_K_learning_curve.csv``."""
    from agents.ship import CHECKPOINTS, DOCS, gate

    checkpoints, docs = checkpoints or CHECKPOINTS, docs or DOCS
    actors = [a for run in map(Path, runs) for a in sorted(run.glob("seed_*/actor.pt"))]
    gate(
        [
            (a, load_json(a.with_suffix(".json"), what="actor config")["training"].get("frames_selected", 0))
            for a in actors
        ],
        checkpoints,
        replacing=tuple(Path(r).name for r in runs),
    )
    shipped = []
    for run in map(Path, runs):
        seeds = sorted(run.glob("seed_*/actor.pt"))
        if not seeds:
            raise ValueError(f"{run}: no seed_*/actor.pt under it (train it first: python -m agents.marl --out {run})")
        with staged_dir(checkpoints / run.name, legacy=(MANIFEST,), protect=False) as tmp:
            for actor in seeds:
                k = actor.parent.name.removeprefix("seed_")
                shutil.copyfile(actor, tmp / f"d2_seed{k}.pt")
                shutil.copyfile(actor.with_suffix(".json"), tmp / f"d2_seed{k}.json")
                docs.mkdir(parents=True, exist_ok=True)
                curve = docs / f"{run.name}-d2_seed_{k}_learning_curve.csv"
                shutil.copyfile(actor.parent / "learning_curve.csv", curve)
            write_manifest(tmp)
        shipped.append(checkpoints / run.name)
    return shipped


def _recipe_item(text: str) -> tuple[str, object]:
    key, sep, value = text.partition("=")
    if not sep or key not in RECIPE or key == "frames":
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected KEY=VALUE with KEY one of "
            f"{[k for k in RECIPE if k != 'frames']} (--frames sets the frames)"
        )
    try:
        parsed = json.loads(value)
    except json.JSONDecodeError:
        parsed = value  # a bare string: scale=biased_softplus_0.2
    want = float if key == "horizon" else type(RECIPE[key])  # horizon: None (the scenario's own) or seconds
    if type(parsed) is not want and not (want is float and isinstance(parsed, int)):
        raise argparse.ArgumentTypeError(f"{key}: expected a {want.__name__}, got {value!r}")
    return key, parsed


def main(argv=None) -> None:
    from agents.sweep import parse_seeds

    ap = argparse.ArgumentParser(prog="python -m agents.marl", description=__doc__.split("\n\n")[0])
    ap.add_argument("--algorithm", choices=ALGORITHMS, default="mappo")
    ap.add_argument("--seeds", type=parse_seeds, default=[0], help="training seeds, e.g. 0-4 (one run each, in turn)")
    ap.add_argument("--frames", type=int, default=RECIPE["frames"], help="world-steps per run (default: %(default)s)")
    ap.add_argument("--eval-every", type=int, default=EVAL_EVERY, help="frames between validation scores")
    ap.add_argument("--name", default=None, help="the entry's name (default: the algorithm)")
    ap.add_argument("--out", default=None, help="the runs' folder (default: results/marl/NAME); seed_K/ inside")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        type=_recipe_item,
        help=f"change a recipe value for this run (JSON value), e.g. lr=1e-3; keys: {', '.join(RECIPE)}",
    )
    ap.add_argument("--ship", nargs="+", metavar="RUN", help="ship these run folders instead of training")
    args = ap.parse_args(argv)
    RECIPE.update(dict(args.set))
    if args.ship:
        for path in ship([Path(p) for p in args.ship]):
            print(f"shipped {path}")
        return
    out = Path(args.out or f"results/marl/{args.name or args.algorithm}")
    for seed in args.seeds:
        rec = train(
            args.algorithm, seed, out / f"seed_{seed}", frames=args.frames, eval_every=args.eval_every, name=args.name
        )
        ev = rec["evaluation"]
        print(
            f"{args.algorithm} seed {seed}: {rec['frames']} frames in {rec['wall_time_s']:.0f} s; kept the actor at "
            f"{rec['frames_selected']} frames: validation objective {ev['objective']:.3f}, success "
            f"{ev['success_rate']:.2f}, failure {ev['failure_rate']:.2f}"
        )


__all__ = [
    "ALGORITHMS",
    "RECIPE",
    "Select",
    "VALIDATION",
    "actor_config",
    "actor_state",
    "episodes",
    "experiment",
    "ship",
    "train",
]

if __name__ == "__main__":
    main()
