"""An RL hyperparameter search with a stated budget: ``bearing train --search TRIALS``.

The analytic entries' gains are chosen by optuna's TPE sampler on the train split (``bearing tune``,
trial 0 = the paper's gains). This gives an RL recipe the same kind of search: TPE (seed 0) over the
PPO options of :data:`SPACE`, trial 0 = the command's own options (the shipped recipe when run as
``make search``); each trial trains one seed on the command's train scenarios for ``timesteps``
steps into ``OUT/trial_K/`` and is scored by its selected checkpoint's validation objective (the
leaderboard's metric on ``VALIDATION_SEEDS`` of the train scenarios, never a test or training seed).

``OUT/search.json`` states the budget three ways, summed over trials: environment steps (follower
rows × decisions), world-episodes of full length (:func:`agents.budget.episodes_played`, the unit of
the analytic tuning's budget) and CPU minutes (the process's CPU time; each trial trains on one torch
thread), beside every trial's options and numbers and the best trial.

    bearing train --suite default+2d+sampled --search 8 --timesteps 1000000 --out results/search/d2

``python -m agents.search --ship RECORD ...`` (``make search``) copies each record to
``agents/searches/ENTRY-dD.json``, where the leaderboard's budget column reads it for the entry the
search trained (``--name``).
"""

from __future__ import annotations

import time
from pathlib import Path

from bearing_env.io import load_json, write_json

SHIPPED = Path(__file__).resolve().parent / "searches"

# option -> (kind, low, high) or ("choice", values): what TPE chooses; the rest of the command is fixed
SPACE = {
    "learning_rate": ("log", 1e-4, 1e-3),
    "n_epochs": ("int", 3, 10),
    "gamma_horizon": ("log", 0.5, 4.0),
    "log_std_init": ("float", -2.5, -0.5),
    "n_steps": ("choice", (64, 128, 256)),
}
DEFAULTS = {"learning_rate": 3e-4, "n_epochs": 5, "gamma_horizon": 2.0, "log_std_init": -1.0, "n_steps": 128}


def _suggest(trial, key: str):
    kind, *args = SPACE[key]
    if kind == "choice":
        return trial.suggest_categorical(key, list(args[0]))
    if kind == "int":
        return trial.suggest_int(key, *args)
    return trial.suggest_float(key, *args, log=kind == "log")


def search(trials: int, out, seed: int = 0, sampler_seed: int = 0, **train_kwargs) -> dict:
    """Run the search (module docstring); returns what ``OUT/search.json`` holds, written after
    every trial (an interrupted search keeps the trials it finished)."""
    import optuna

    from .budget import episodes_played
    from .sweep import _folder, _one

    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise ValueError(f"trials must be an integer >= 1, got {trials!r}")
    fixed = {k: v for k, v in train_kwargs.items() if k in SPACE and v is not None}
    for key, value in fixed.items():
        kind, *args = SPACE[key]
        if not (value in args[0] if kind == "choice" else args[0] <= value <= args[1]):
            raise ValueError(
                f"{key}={value} (trial 0, the command's own) is outside the search space "
                f"{args[0] if kind == 'choice' else tuple(args)}"
            )
    out = Path(out)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(direction="minimize", sampler=optuna.samplers.TPESampler(seed=sampler_seed))
    study.enqueue_trial({**DEFAULTS, **fixed})  # trial 0: the command's own recipe
    kwargs = {k: v for k, v in train_kwargs.items() if k not in SPACE}
    rows, t0 = [], time.perf_counter()
    for _ in range(trials):
        trial = study.ask()
        point = {k: _suggest(trial, k) for k in SPACE}
        cpu = time.process_time()
        res = _one(seed, str(out / f"trial_{trial.number}"), kwargs, point)
        cpu = time.process_time() - cpu
        config = load_json(
            out / f"trial_{trial.number}" / _folder(point) / f"seed_{seed}" / "model.json",
            what="trial checkpoint config",
        )
        steps = int(config["timesteps"])  # the last checkpoint's: every step the trial ran
        study.tell(trial, res["objective"])
        rows.append(
            {
                "trial": trial.number,
                "options": point,
                "objective": res["objective"],
                "success_rate": res["success_rate"],
                "failure_rate": res["failure_rate"],
                "selected_at": res["timesteps"],
                "env_steps": steps,
                "episodes": float(episodes_played(config)(steps)),
                "wall_time_s": res["wall_time_s"],
                "cpu_time_s": round(cpu, 1),
            }
        )
        write_json(out / "search.json", _record(rows, seed, sampler_seed, kwargs, time.perf_counter() - t0))
    return load_json(out / "search.json", what="search record")


def _record(rows: list[dict], seed: int, sampler_seed: int, kwargs: dict, wall: float) -> dict:
    import optuna

    best = min(rows, key=lambda r: r["objective"])
    return {
        "space": {k: list(v[1:]) if v[0] != "choice" else list(v[1]) for k, v in SPACE.items()},
        "kinds": {k: v[0] for k, v in SPACE.items()},
        "sampler": f"optuna {optuna.__version__} TPESampler(seed={sampler_seed}), trial 0 = the command's options",
        "seed": seed,
        "fixed": {k: v for k, v in kwargs.items() if k not in ("progress",)},
        "budget": {
            "trials": len(rows),
            "env_steps": sum(r["env_steps"] for r in rows),
            "episodes": round(sum(r["episodes"] for r in rows), 1),
            "cpu_minutes": round(sum(r["cpu_time_s"] for r in rows) / 60, 1),
        },
        "wall_time_s": round(wall, 1),
        "best": best,
        "trials": rows,
    }


def shipped(entry: str) -> list[dict]:
    """The shipped search records of an RL entry (``rl:NAME``), one per dimension searched."""
    return [load_json(f, what="search record") for f in sorted(SHIPPED.glob(f"{entry.removeprefix('rl:')}-d*.json"))]


def ship(records: list[Path], into: Path = SHIPPED) -> list[Path]:
    from bearing_env import make_scenario

    out = []
    for f in records:
        record = load_json(f, what="search record")
        dims = {make_scenario(n).d for n in record["fixed"]["scenarios"]}
        if len(dims) != 1 or not record["fixed"].get("name"):
            raise ValueError(f"{f}: a shipped search names its entry (--name) and trains in one dimension")
        record["d"] = dims.pop()
        out.append(into / f"{record['fixed']['name']}-d{record['d']}.json")
        write_json(out[-1], record)
    return out


__all__ = ["DEFAULTS", "SPACE", "search", "ship", "shipped"]


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(
        description="ship RL search records (OUT/search.json of bearing train --search) "
        "to agents/searches/ for the leaderboard's budget column"
    )
    ap.add_argument("--ship", nargs="+", type=Path, required=True, metavar="RECORD")
    for path in ship(ap.parse_args(argv).ship):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
