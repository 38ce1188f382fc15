"""Training seeds (and option grids) as a sweep: one after another here, or as Ray Tune trials.

``train_seeds(seeds, out, executor="ray", **train_kwargs)`` trains one policy per seed into
``out/seed_<k>/`` (the files of :func:`agents.train.train`) and writes ``out/seeds.json`` with each
seed's validation numbers of its selected checkpoint (``best.zip``) and their spread. With
``executor="ray"`` every seed is a Ray Tune trial of one CPU (``tune.grid_search`` over the seeds,
on a local Ray or the cluster at ``address``); each trial runs the same ``train`` call on one torch
thread (a local sweep too), so a seed gives the same checkpoint on either executor.

With ``grid`` (``--grid learning_rate=3e-4,1e-4 --grid log_std_init=-1,-2``) every seed is trained at
every point of the options' product, into ``out/KEY=V,.../seed_<k>/``; ``seeds.json`` then ranks the
points by their mean validation objective over seeds.

    bearing train --seeds 0-4 --executor ray --timesteps 200000 --out results/train/ppo
"""

from __future__ import annotations

import itertools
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


def parse_grid(items, allowed) -> dict[str, list]:
    """['learning_rate=3e-4,1e-4', 'use_sde=true,false'] -> {'learning_rate': [0.0003, 0.0001], ...}."""
    grid = {}
    for item in items or ():
        key, sep, values = item.partition("=")
        key = key.strip().replace("-", "_")
        if not sep or not values:
            raise ValueError(f"--grid {item!r}: expected KEY=V1,V2,...")
        if key not in allowed:
            raise ValueError(f"--grid {item!r}: unknown option {key!r}; grid over one of {sorted(allowed)}")
        if key in grid:
            raise ValueError(f"--grid {key!r} given twice")
        grid[key] = [_value(v.strip()) for v in values.split(",")]
    return grid


def _value(text: str):
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def _points(grid: dict) -> list[dict]:
    return [dict(zip(grid, combo)) for combo in itertools.product(*grid.values())]  # no grid: [{}]


def _folder(point: dict) -> str:
    return ",".join(f"{k}={v}" for k, v in point.items())


def _one(seed: int, out: str, kwargs: dict, point: dict | None = None) -> dict:
    import torch

    from .train import train

    torch.set_num_threads(1)  # as in a one-CPU Ray trial: the same float order, so the same checkpoint
    point = point or {}
    res = train(seed=seed, out=str(Path(out) / _folder(point) / f"seed_{seed}"), **{**kwargs, **point})
    # the selected checkpoint's (best.zip) validation numbers, and where it was taken
    return {**res["best"], "seed": seed, "options": point, "wall_time_s": res["wall_time_s"]}


def _trial(config: dict) -> None:
    from ray import tune

    tune.report(_one(config["seed"], config["out"], config["kwargs"], config["point"]))


def _spread(rows, key) -> dict:
    x = np.array([r[key] for r in rows])
    return {
        "mean": float(x.mean()),
        "std": float(x.std(ddof=1)) if len(x) > 1 else 0.0,
        "min": float(x.min()),
        "max": float(x.max()),
    }


def train_seeds(
    seeds, out, executor: str = "local", address: str | None = None, grid: dict | None = None, **kwargs
) -> dict:
    """Train every seed at every point of ``grid`` (option -> values; see the module docstring);
    returns what ``out/seeds.json`` holds."""
    if executor not in EXECUTORS:
        raise ValueError(f"unknown executor {executor!r}; use one of {EXECUTORS}")
    out = Path(out)
    points = _points(grid or {})
    kwargs = dict(kwargs, progress=False) if executor == "ray" else kwargs
    if executor == "local":
        rows = [_one(s, str(out), kwargs, p) for p in points for s in seeds]
    else:
        from bearing_env.integrations.ray import ray_session

        with ray_session(address):
            from ray import tune

            tuner = tune.Tuner(
                tune.with_resources(_trial, {"cpu": 1}),
                param_space={
                    "seed": tune.grid_search(list(seeds)),
                    "point": tune.grid_search(points),
                    "out": str(out.resolve()),
                    "kwargs": kwargs,
                },
                run_config=tune.RunConfig(storage_path=str((out / "ray_results").resolve()), name="seeds", verbose=0),
            )
            results = tuner.fit()
            failed = [r.error for r in results if r.error is not None]
            if failed:
                raise RuntimeError(f"{len(failed)} training trial(s) failed: {failed[0]}")
            order = {_folder(p): i for i, p in enumerate(points)}
            rows = sorted((r.metrics for r in results), key=lambda m: (order[_folder(m["options"])], m["seed"]))
    keys = (
        "seed",
        "options",
        "objective",
        "final_position_error",
        "final_velocity_error",
        "success_rate",
        "failure_rate",
        "timesteps",
        "wall_time_s",
    )
    rows = [{k: r[k] for k in keys} for r in rows]
    summary = {
        "executor": executor,
        "seeds": rows,
        "objective": _spread(rows, "objective"),
        "final_position_error": _spread(rows, "final_position_error"),
        "success_rate": _spread(rows, "success_rate"),
    }
    if grid:

        def objective_at(p):
            return _spread([r for r in rows if r["options"] == p], "objective")

        summary["grid"] = sorted(
            ({"options": p, "objective": objective_at(p)} for p in points), key=lambda g: g["objective"]["mean"]
        )
    write_json(out / "seeds.json", summary)
    return summary


__all__ = ["EXECUTORS", "parse_grid", "parse_seeds", "train_seeds"]
