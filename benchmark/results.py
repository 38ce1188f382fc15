"""A written leaderboard page as data: :func:`load` (the episodes, one row per episode and training run,
as a pandas DataFrame) and :func:`tables` (the aggregate's per-track, per-scenario, paired and verdict
tables). Reads ``episodes.json`` and ``leaderboard.json`` only; needs pandas (the ``data`` extra).

    import benchmark.results as results
    episodes = results.load("docs/leaderboard")
    episodes.groupby(["track", "entry"]).rms_position_error.median()
    results.tables("docs/leaderboard")["per_track"].loc[("sampled+prior-tuned", "generalisation")]
"""

from __future__ import annotations

import json
from pathlib import Path


def _pandas():
    try:
        import pandas
    except ImportError as e:
        raise ImportError("benchmark.results needs pandas: pip install -e '.[data]'") from e
    return pandas


def _read(folder, name: str):
    path = Path(folder) / name
    if not path.is_file():
        raise ValueError(f"{folder}: no {name} (a folder bearing leaderboard --out wrote)")
    return json.loads(path.read_text())


def load(folder):
    """The page's episodes (``episodes.json``): one row per episode (and training run of an RL entry),
    with entry, kind, track, scenario, seed, train_seed, every metric of ``bearing_env.scoring.METRICS``
    and the normalised score."""
    return _pandas().DataFrame(_read(folder, "episodes.json"))


def _estimates(cells: dict) -> list[dict]:
    """Flatten (estimate, low, high) triples into ``NAME``, ``NAME_low``, ``NAME_high`` columns."""
    rows = []
    for v in cells.values():
        row = {}
        for k, x in v.items():
            if isinstance(x, list) and len(x) == 3 and all(isinstance(y, (int, float)) for y in x):
                row |= {k: x[0], f"{k}_low": x[1], f"{k}_high": x[2]}
            elif not isinstance(x, (list, dict)):
                row[k] = x
        rows.append(row)
    return rows


def tables(folder) -> dict:
    """The page's aggregate (``leaderboard.json``) as DataFrames: ``per_track`` (indexed by entry and
    track) and ``per_scenario`` (entry, scenario), CIs as ``_low``/``_high`` columns; ``pairs`` (each
    entry against the next, per track); ``verdicts`` (per track and comparison, one row per view)."""
    pd = _pandas()
    board = _read(folder, "leaderboard.json")
    out = {
        "per_track": pd.DataFrame(_estimates(board["per_track"])).set_index(["entry", "track"]),
        "per_scenario": pd.DataFrame(_estimates(board["per_scenario"])).set_index(["entry", "scenario"]),
    }
    out["pairs"] = pd.DataFrame(
        [
            {
                "track": t,
                "entry": p["entry"],
                "next": p["next"],
                "ratio": p["ratio"][0],
                "ratio_low": p["ratio"][1],
                "ratio_high": p["ratio"][2],
                "p_better": p["p_better"],
                "tied": p["tied"],
            }
            for t, ps in board.get("pairs", {}).items()
            for p in ps
        ]
    )
    out["verdicts"] = pd.DataFrame(
        [
            {
                "track": t,
                "comparison": line["comparison"],
                "entry": line["entry"],
                "against": line["against"],
                "view": name,
                "estimate": v["estimate"],
                "low": v["ci"][0],
                "high": v["ci"][1],
                "favours": v["favours"],
                "reverses": name in line["reversed_by"],
            }
            for t, lines in board.get("verdicts", {}).items()
            for line in lines
            for name, v in line["views"].items()
        ],
        columns=["track", "comparison", "entry", "against", "view", "estimate", "low", "high", "favours", "reverses"],
    )
    return out


__all__ = ["load", "tables"]
