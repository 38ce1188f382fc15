"""An RL run's budget in world-episodes, from its checkpoint config alone (no torch): what the
leaderboard's budget column, the search records and the RL report count learning in."""

from __future__ import annotations

import functools
import json

import numpy as np

from bearing_env.registry import make_scenario


def episodes_played(config: dict):
    """Environment steps (follower rows) -> world-episodes of full length a run with this checkpoint
    config has played: every row decides once per step, and each world of part k plays one episode
    per H_k / Δ decisions (Δ: the decision period, else the control period). Episodes that end early
    (a collision, a divergence) are counted at full length, so this is a lower bound."""
    period = config.get("decision_period")
    overrides = json.dumps(config.get("overrides", {}), sort_keys=True)
    per_decision = sum(
        config["num_worlds"] * (period or dt) / horizon
        for dt, horizon in (_periods(n, overrides) for n in config["scenarios"])
    )
    return lambda steps: np.asarray(steps) / config["rows"] * per_decision


@functools.lru_cache(maxsize=None)
def _periods(name: str, overrides: str) -> tuple[float, float]:
    """(control period, horizon) of scenario ``name`` with JSON ``overrides``: the seeds of an entry train on
    the same formations, each a scenario to build (its leaders' δ_a a sup over the horizon), so once."""
    s = make_scenario(name, **json.loads(overrides))
    return s.control_dt, s.horizon


__all__ = ["episodes_played"]
