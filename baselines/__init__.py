"""Scripted controllers: the paper's adaptive bearing-only law and its robust variants, bearing PD,
and the zero policy. Each implements ``bearing_env.policy.Policy`` from observations alone.

:data:`BASELINES` is the one list of them (name → factory with its default gains); the benchmark
and the CLI read it. A new baseline is a file here plus one :func:`register_baseline` line, which
declares everything the rest of the project reads: its tags, its tuning space (``space``: gain →
(low, high), log-uniform; ``bearing tune --all`` tunes every entry that has one and ships it as
``NAME-tuned``) and, through its class, its compiled kernel (``law``: ``bearing warmup`` compiles
each kernel once). A controller from elsewhere joins with :func:`register_baseline` or as
``module:factory`` (:func:`load_factory`).
"""

from __future__ import annotations

import functools
import importlib
import json
from pathlib import Path

from bearing_env.registry import Registry

from .adaptive import PRIOR_SPACE, SAMPLED_PRIOR_SPACE, SAMPLED_SPACE, SPACE, VARIANTS, AdaptiveBearingLaw
from .pd import BearingPD, ZeroPolicy
from .pid import PD_SPACE, PID_SPACE, BearingPID

__all__ = [
    "BASELINES",
    "TUNED_DIR",
    "VARIANTS",
    "AdaptiveBearingLaw",
    "BearingPD",
    "BearingPID",
    "ZeroPolicy",
    "load_factory",
    "make_baseline",
    "make_with_gains",
    "register_baseline",
    "shipped",
    "tunable",
    "tuned_dimensions",
    "tuned_gains",
    "tuned_path",
    "tuning_space",
]

BASELINES = Registry("baseline")
TUNED_DIR = Path(__file__).resolve().parent / "tuned"


def register_baseline(
    name: str, factory, *, tags=(), space: dict | None = None, doc: str | None = None, replace: bool = False
):
    """Add a controller factory (keyword arguments → a Policy) to :data:`BASELINES`; ``space``
    (gain → (low, high), log-uniform, or (0, low, high): off or log-uniform) makes it tunable by
    ``bearing tune``."""
    for gain, bounds in (space or {}).items():
        box = bounds[1:] if isinstance(bounds, tuple) and len(bounds) == 3 and bounds[0] == 0 else bounds
        if not (isinstance(box, tuple) and len(box) == 2 and 0 < box[0] < box[1]):
            raise ValueError(
                f"baseline {name!r}: space[{gain!r}] must be (low, high) or (0, low, high) with "
                "0 < low < high, "
                f"got {bounds!r}"
            )
    return BASELINES.register(
        name, factory, tags=tags, doc=doc, replace=replace, meta={"space": dict(space)} if space else None
    )


for _variant in VARIANTS:
    register_baseline(
        _variant,
        functools.partial(AdaptiveBearingLaw, _variant),
        tags=("adaptive",) + (("sampled",) if _variant == "sampled" else ()),
        space={"smooth+projection": SPACE, "sampled": SAMPLED_SPACE}.get(_variant),
        doc=f"the adaptive law, variant {_variant} (paper gains)",
    )
register_baseline(
    "smooth+projection+prior",
    functools.partial(AdaptiveBearingLaw, "smooth+projection", theta_hat0="nominal"),
    tags=("adaptive",),
    space=PRIOR_SPACE,
    doc="the adaptive law, smooth+projection, started at the nominal parameters",
)
register_baseline(
    "sampled+prior",
    functools.partial(AdaptiveBearingLaw, "sampled", theta_hat0="nominal"),
    tags=("adaptive", "sampled"),
    space=SAMPLED_PRIOR_SPACE,
    doc="the sampled-time adaptive law, started at the nominal parameters",
)
register_baseline(
    "pd",
    BearingPD,
    tags=("pd",),
    space=PD_SPACE,
    doc="bearing PD u = k_p Σ(g - g*) + k_v Σ ġ - k_w v (paper gains, k_w = 0)",
)
register_baseline(
    "pid", BearingPID, tags=("pid",), space=PID_SPACE, doc="bearing PID with a clamped integral (anti-windup)"
)
register_baseline(
    "pid-gated",
    functools.partial(BearingPID, gated=True),
    tags=("pid",),
    space=PID_SPACE,
    doc="bearing PID with the gated integral of the from-scratch RL policy (integrates near the target)",
)
register_baseline("zero", ZeroPolicy, tags=("reference",), doc="u = 0, the floor every entry must beat")


def tuning_space(entry: str) -> dict:
    """The gains ``bearing tune`` searches for ``entry`` (declared at its registration)."""
    space = BASELINES.get(entry).meta.get("space")
    if not space:
        raise ValueError(f"entry {entry!r} has no tuning space; tunable entries: {', '.join(tunable())}")
    return space


def tunable() -> list[str]:
    """Every registered baseline with a tuning space, in registration order."""
    return [r.name for r in BASELINES if r.meta.get("space")]


def tuned_path(entry: str) -> Path:
    """Where ``bearing tune`` writes ``entry``'s gains (from which ``ENTRY-tuned`` is registered)."""
    return TUNED_DIR / f"{entry}.json"


def tuned_dimensions(record: dict) -> dict[int, dict]:
    """A ``bearing tune`` record's searches by dimension (``{2: {...}, 3: {...}}``, each with its
    ``gains``, ``budget``, ``episodes``, ``plateau``, ``at_edge``)."""
    return {int(d): r for d, r in record["dimensions"].items()}


def _per_dimension(factory, gains: dict[int, dict], **kwargs):
    """The factory's policy with the gains tuned for each dimension; the scenario's are applied at
    reset (``baselines.base.CompiledPolicy.by_dimension``)."""
    policy = factory(**(gains[min(gains)] | kwargs))
    policy.by_dimension = {d: factory(**(g | kwargs)) for d, g in gains.items()}
    return policy


def tuned_gains(name: str) -> dict[str, dict] | None:
    """The gains per dimension (``{"2": {...}, "3": {...}}``) a ``NAME-tuned`` entry has now, else None
    (an entry with its default gains): what a residual trained on it records as ``base_gains``."""
    if not name.endswith("-tuned") or not tuned_path(name.removesuffix("-tuned")).is_file():
        return None
    record = json.loads(tuned_path(name.removesuffix("-tuned")).read_text())
    return {str(d): dict(r["gains"]) for d, r in tuned_dimensions(record).items()}


def make_with_gains(name: str, gains: dict[str, dict]):
    """``NAME-tuned`` with the given gains per dimension (a residual's recorded base: the gains it was
    trained on, whatever the tuned file holds now); each gain must be in the family's tuning space (one
    not given keeps the family's default). ``saturation_aware`` (a bool) may be given beside them: an
    adaptive base trained before the saturation-aware adaptation records False."""
    family = name.removesuffix("-tuned")
    if family == name or family not in BASELINES:
        raise ValueError(f"base_gains are for a NAME-tuned base, got {name!r}")
    space = tuning_space(family)
    by_d = {}
    for d, g in gains.items():
        g = dict(g) if isinstance(g, dict) else {None: None}
        option = {"saturation_aware": g.pop("saturation_aware")} if "saturation_aware" in g else {}
        if (
            str(d) not in ("2", "3")
            or not set(g) <= set(space)
            or not all(
                isinstance(v, (int, float))
                and not isinstance(v, bool)
                and 0 <= v < float("inf")
                and (v > 0 or len(space[k]) == 3)
                for k, v in g.items()
            )
            or not all(isinstance(v, bool) for v in option.values())
        ):
            raise ValueError(
                f"base_gains[{d!r}] for {name!r}: expected a positive finite value (or 0 where it may "
                f"be off) for each gain of {sorted(space)} it names (and saturation_aware a bool), "
                f"got {gains[d]!r}"
            )
        by_d[int(d)] = {k: float(v) for k, v in g.items()} | option
    return _per_dimension(BASELINES.get(family).factory, by_d)


def _register_tuned() -> None:
    """``NAME-tuned`` for every gains file ``bearing tune`` wrote into baselines/tuned/."""
    for f in sorted(TUNED_DIR.glob("*.json")):
        data = json.loads(f.read_text())
        base = BASELINES.get(data["entry"])
        gains = {d: r["gains"] for d, r in tuned_dimensions(data).items()}
        register_baseline(
            f"{data['entry']}-tuned",
            functools.partial(_per_dimension, base.factory, gains),
            tags=base.tags | {"tuned"},
            replace=True,
            doc=f"{data['entry']} with gains tuned per dimension on the {data['suite']} train split "
            f"({data['budget_rule']}): " + "; ".join(f"{d}-D {g}" for d, g in gains.items()),
        )


def load_factory(spec: str):
    """The callable named by ``module:attribute`` (e.g. ``mypkg.control:make_lqr``)."""
    module, sep, attr = spec.partition(":")
    if not sep or not module or not attr:
        raise ValueError(f"policy {spec!r}: expected module:factory (e.g. mypkg.control:make_lqr)")
    try:
        obj = importlib.import_module(module)
    except ImportError as e:
        raise ValueError(f"policy {spec!r}: cannot import {module!r} ({e})") from e
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise ValueError(f"policy {spec!r}: {module!r} has no attribute {attr!r}")
        obj = getattr(obj, part)
    if not callable(obj):
        raise ValueError(f"policy {spec!r}: {attr!r} is not callable")
    return obj


def make_baseline(name: str, **kwargs):
    """A controller by registered name (``bearing scenarios`` lists them) or ``module:factory``."""
    factory = load_factory(name) if ":" in name else BASELINES.get(name).factory
    policy = factory(**kwargs)
    if not (callable(getattr(policy, "reset", None)) and callable(getattr(policy, "act", None))):
        raise ValueError(
            f"policy {name!r}: the factory returned {type(policy).__name__}, which lacks "
            "reset(spec, num_worlds, seed) and act(obs, episode_start)"
        )
    return policy


_register_tuned()
_SHIPPED = {r.name: r.factory for r in BASELINES}  # what this package registered, factory by factory


def shipped(name: str) -> bool:
    """Whether ``name`` is a baseline this package ships (registered at its import with the factory it
    still has): its code is the project's. A plugin's baseline, or a shipped name re-registered by one,
    is foreign code, evaluated in ``benchmark.harness``."""
    return name in BASELINES and _SHIPPED.get(name) is BASELINES.get(name).factory
