"""Scripted controllers: the paper's adaptive bearing-only law and its robust variants, bearing PD,
and the zero policy. Each implements ``bearing_env.policy.Policy`` from observations alone."""
from .adaptive import VARIANTS, AdaptiveBearingLaw
from .pd import BearingPD, ZeroPolicy

__all__ = ["VARIANTS", "AdaptiveBearingLaw", "BearingPD", "ZeroPolicy", "make_baseline"]


def make_baseline(name: str, **kwargs):
    """A baseline by name: an adaptive variant (``paper``, ``smooth``, ...), ``pd`` or ``zero``."""
    if name in VARIANTS:
        return AdaptiveBearingLaw(name, **kwargs)
    if name == "pd":
        return BearingPD(**kwargs)
    if name == "zero":
        return ZeroPolicy()
    raise ValueError(f"unknown baseline {name!r}; known: {sorted(VARIANTS) + ['pd', 'zero']}")
