"""Training seeds (and option grids) as a sweep: one after another here, or as Ray Tune trials.

``train_seeds(seeds, out, executor="ray", **train_kwargs)`` trains one policy per seed into
``out/seed_<k>/`` (the files of :func:`agents.train.train`) and writes ``out/seeds.json`` with each
seed's validation numbers of its selected checkpoint (``best.zip``) and their spread. With ``executor="ray"`` every seed is a Ray Tune trial
of one CPU (``tune.grid_search`` over the seeds, on a local Ray or the cluster at ``address``);
each trial runs the same ``train`` call on one torch thread (a local sweep too), so a seed gives
the same checkpoint on either executor.

    bearing train --seeds 0-4 --executor ray --timesteps 200000 --out results/train/ppo
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from bearing_env.io import write_json

EXECUTORS = ("local", "ray")


def parse_seeds(text: str) -> list[int]:
    """'0-4' -> [0, 1, 2, 3, 4]; '1,5,9' -> [1, 5, 9]."""
    try:
        if "-" in text:
            lo, hi = (int(x) for x in text.split("-"))
            seeds = list(range(lo, hi + 1))
        else:
            seeds = [int(x) for x in text.split(",")]
    except ValueError:
        raise ValueError(f"--seeds must look like 0-4 or 1,5,9, got {text!r}") from None
    if not seeds or min(seeds) < 0 or len(set(seeds)) != len(seeds):
        raise ValueError(f"--seeds must name distinct non-negative seeds, got {text!r}")
    return seeds


def _one(seed: int, out: str, kwargs: dict) -> dict:
    import torch

    from .train import train

    torch.set_num_threads(1)  # as in a one-CPU Ray trial: the same float order, so the same checkpoint
    res = train(seed=seed, out=str(Path(out) / f"seed_{seed}"), **kwargs)
    # the selected checkpoint's (best.zip) validation numbers, and where it was taken
    return {**res["best"], "seed": seed, "wall_time_s": res["wall_time_s"]}


def _trial(config: dict) -> None:
    from ray import tune

    tune.report(_one(config["seed"], config["out"], config["kwargs"]))


def train_seeds(seeds, out, executor: str = "local", address: str | None = None, **kwargs) -> dict:
    """Train every seed (see the module docstring); returns what ``out/seeds.json`` holds."""
    if executor not in EXECUTORS:
        raise ValueError(f"unknown executor {executor!r}; use one of {EXECUTORS}")
    out = Path(out)
    kwargs = dict(kwargs, progress=False) if executor == "ray" else kwargs
    if executor == "local":
        rows = [_one(s, str(out), kwargs) for s in seeds]
    else:
        from bearing_env.integrations.ray import ray_session

        with ray_session(address):
            from ray import tune

            tuner = tune.Tuner(tune.with_resources(_trial, {"cpu": 1}),
                               param_space={"seed": tune.grid_search(list(seeds)), "out": str(out.resolve()),
                                            "kwargs": kwargs},
                               run_config=tune.RunConfig(storage_path=str((out / "ray_results").resolve()),
                                                         name="seeds", verbose=0))
            grid = tuner.fit()
            rows = sorted((r.metrics for r in grid if r.error is None), key=lambda m: m["seed"])
            failed = [r.error for r in grid if r.error is not None]
            if failed:
                raise RuntimeError(f"{len(failed)} training trial(s) failed: {failed[0]}")
    keys = ("seed", "objective", "final_position_error", "final_velocity_error", "success_rate", "failure_rate",
            "timesteps", "wall_time_s")
    rows = [{k: r[k] for k in keys} for r in rows]

    def spread(key):
        x = np.array([r[key] for r in rows])
        return {"mean": float(x.mean()), "std": float(x.std(ddof=1)) if len(x) > 1 else 0.0,
                "min": float(x.min()), "max": float(x.max())}

    summary = {"executor": executor, "seeds": rows, "objective": spread("objective"),
               "final_position_error": spread("final_position_error"), "success_rate": spread("success_rate")}
    write_json(out / "seeds.json", summary)
    return summary


__all__ = ["EXECUTORS", "parse_seeds", "train_seeds"]
