"""Scenarios from files (JSON or TOML): a file's path works wherever a scenario name does
(``make_scenario``, ``parallel_env``, ``bearing certify/rollout --scenario my_formation.toml``).

Keys: ``p_star`` (rows of coordinates, leaders first), ``n_l``, ``edges`` (pairs of indices), an
optional ``[model]`` table (``name``, ``theta``), an optional ``[leader_motion]`` table with
``kind`` = ``tanh_sine`` | ``constant_velocity`` | ``piecewise_acceleration`` and that motion's
fields, an optional ``[gains]`` table (fields of :class:`bearing_env.Gains`), and any other
:class:`bearing_env.Scenario` field (``control_dt``, ``init_radius``, ``p_f0``, ...). Example::

    n_l = 2
    p_star = [[0.0, 0.0], [2.0, 0.0], [1.0, 1.5]]
    edges = [[0, 2], [1, 2]]
    [leader_motion]
    kind = "constant_velocity"
    v = [0.1, 0.0]
    [gains]
    k_p = 30.0
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

from .core.leaders import ConstantVelocity, PiecewiseAcceleration, TanhSine
from .core.models import FollowerModel
from .io import read_bounded
from .paper import Gains
from .scenarios import Scenario

MOTIONS = {
    "tanh_sine": TanhSine,
    "constant_velocity": ConstantVelocity,
    "piecewise_acceleration": PiecewiseAcceleration,
}


def _table(data: dict, key: str, path: Path) -> dict | None:
    val = data.pop(key, None)
    if val is not None and not isinstance(val, dict):
        raise ValueError(f"{path}: {key!r} must be a table/object, got {type(val).__name__}")
    return val


def _build(cls, fields: dict, what: str, path: Path):
    valid = {f.name for f in dataclasses.fields(cls)}
    unknown = set(fields) - valid
    if unknown:
        raise ValueError(f"{path}: unknown {what} field(s) {sorted(unknown)}; valid: {sorted(valid)}")
    tuples = {
        k: (tuple(tuple(x) if isinstance(x, list) else x for x in v) if isinstance(v, list) else v)
        for k, v in fields.items()
    }
    try:
        return cls(**tuples)
    except TypeError as e:
        raise ValueError(f"{path}: {what}: {e}") from e


def load_scenario_file(path) -> tuple[Scenario, Gains | None]:
    """The Scenario a JSON or TOML file describes, and its gains table (None if it has none)."""
    path = Path(path)
    if not path.exists():
        raise ValueError(f"scenario file {path} does not exist")
    text = read_bounded(path, what="scenario file").decode(errors="replace")
    if path.suffix == ".json":
        try:
            data = json.loads(text)
        except (ValueError, RecursionError) as e:
            raise ValueError(f"{path}: not valid JSON ({type(e).__name__}: {e})") from None
    elif path.suffix == ".toml":
        import tomllib  # Python >= 3.11

        try:
            data = tomllib.loads(text)
        except (tomllib.TOMLDecodeError, RecursionError) as e:
            raise ValueError(f"{path}: not valid TOML ({type(e).__name__}: {e})") from None
    else:
        raise ValueError(f"scenario file {path}: use a .json or .toml file")
    if not isinstance(data, dict):
        raise ValueError(f"{path}: the top level must be a table/object")
    data.setdefault("name", path.stem)
    model = _table(data, "model", path)
    motion = _table(data, "leader_motion", path)
    gains = _table(data, "gains", path)
    if model is not None:
        data["model"] = _build(FollowerModel, model, "model", path)
    if motion is not None:
        kind = motion.pop("kind", None)
        if kind not in MOTIONS:
            raise ValueError(f"{path}: leader_motion.kind must be one of {sorted(MOTIONS)}, got {kind!r}")
        data["leader_motion"] = _build(MOTIONS[kind], motion, f"leader_motion ({kind})", path)
    missing = {"p_star", "n_l", "edges"} - set(data)
    if missing:
        raise ValueError(f"{path}: missing required key(s) {sorted(missing)}")
    scenario = _build(Scenario, data, "scenario", path)
    return scenario, (None if gains is None else _build(Gains, gains, "gains", path))
