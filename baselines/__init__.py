"""Scripted controllers: the paper's adaptive bearing-only law and its robust variants, bearing PD,
and the zero policy. Each implements ``bearing_env.policy.Policy`` from observations alone.

:data:`BASELINES` is the one list of them (name → factory with its default gains); the benchmark
runner and the CLI read it. A new baseline is a file here plus one ``BASELINES.register`` line; a
controller from elsewhere joins with :func:`register_baseline` or as ``module:factory``
(:func:`load_factory`).
"""
from __future__ import annotations

import functools
import importlib
import json
from pathlib import Path

from bearing_env.registry import Registry

from .adaptive import VARIANTS, AdaptiveBearingLaw
from .pd import BearingPD, ZeroPolicy
from .pid import BearingPID

__all__ = ["BASELINES", "VARIANTS", "AdaptiveBearingLaw", "BearingPD", "BearingPID", "ZeroPolicy", "load_factory",
           "make_baseline", "register_baseline"]

BASELINES = Registry("baseline")
for _variant in VARIANTS:
    BASELINES.register(_variant, functools.partial(AdaptiveBearingLaw, _variant),
                       tags=("adaptive",) + (("sampled",) if _variant == "sampled" else ()),
                       doc=f"the adaptive law, variant {_variant} (paper gains)")
BASELINES.register("smooth+projection+prior", functools.partial(AdaptiveBearingLaw, "smooth+projection",
                                                                theta_hat0="nominal"), tags=("adaptive",),
                   doc="the adaptive law, smooth+projection, started at the nominal parameters")
BASELINES.register("sampled+prior", functools.partial(AdaptiveBearingLaw, "sampled", theta_hat0="nominal"),
                   tags=("adaptive", "sampled"), doc="the sampled-time adaptive law, started at the nominal parameters")
BASELINES.register("pd", BearingPD, tags=("pd",), doc="bearing PD u = k_p Σ(g - g*) + k_v Σ ġ (paper gains)")
BASELINES.register("pid", BearingPID, tags=("pid",), doc="bearing PID with a clamped integral (anti-windup)")
BASELINES.register("zero", ZeroPolicy, tags=("reference",), doc="u = 0, the floor every entry must beat")


TUNED_DIR = Path(__file__).resolve().parent / "tuned"


def _register_tuned() -> None:
    """``NAME-tuned`` for every gains file ``bearing tune`` wrote into baselines/tuned/."""
    for f in sorted(TUNED_DIR.glob("*.json")):
        data = json.loads(f.read_text())
        base = BASELINES.get(data["entry"])
        BASELINES.register(f"{data['entry']}-tuned", functools.partial(base.factory, **data["gains"]),
                           tags=base.tags | {"tuned"}, replace=True,
                           doc=f"{data['entry']} with gains tuned on the {data['suite']} train split "
                               f"({data['budget']} trials): {data['gains']}")


def register_baseline(name: str, factory, *, tags=(), replace: bool = False):
    """Add a controller factory (keyword arguments → a Policy) to :data:`BASELINES`."""
    return BASELINES.register(name, factory, tags=tags, replace=replace)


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
        raise ValueError(f"policy {name!r}: the factory returned {type(policy).__name__}, which lacks "
                         "reset(spec, num_worlds, seed) and act(obs, episode_start)")
    return policy


_register_tuned()
