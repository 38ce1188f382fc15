"""Validation shared by every entry point: a bad value gets a ValueError naming it, never a silent
coercion (``int(2.9) == 2``, ``bool`` as an int, NaN weights)."""

from __future__ import annotations

import math
import os

import numpy as np

# Counts a run may ask for: past these the arrays alone exceed any machine this project targets,
# so the request is refused by name instead of failing in an allocation.
MAX_AGENTS = 1024  # agents per scenario (leaders and followers)
MAX_WORLDS = 1 << 20  # worlds in one batch
MAX_FRAME_STACK = 64  # observations an RL policy stacks


def integer(x, name: str, minimum: int | None = None, floats: bool = True, maximum: int | None = None) -> int:
    """x as an int, or ValueError if it is a bool, a non-integral float (any float unless
    ``floats``), not a number, below ``minimum`` or above ``maximum``."""
    kinds = (int, np.integer, float, np.floating) if floats else (int, np.integer)
    if isinstance(x, bool) or not isinstance(x, kinds) or not math.isfinite(x) or x != int(x):
        raise ValueError(f"{name} must be an integer, got {x!r}")
    if minimum is not None and x < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {x!r}")
    if maximum is not None and x > maximum:
        raise ValueError(f"{name} must be an integer <= {maximum} (the limit this project sets), got {x!r}")
    return int(x)


def real(x, name: str, positive: bool = False, nonnegative: bool = False) -> float:
    """x as a finite float (optionally > 0 or >= 0), or ValueError naming ``name``."""
    if isinstance(x, bool) or not isinstance(x, (int, np.integer, float, np.floating)) or not math.isfinite(x):
        raise ValueError(f"{name} must be a finite number, got {x!r}")
    if positive and x <= 0:
        raise ValueError(f"{name} must be positive, got {x!r}")
    if nonnegative and x < 0:
        raise ValueError(f"{name} must be >= 0, got {x!r}")
    return float(x)


SEED_MAX = 2**64 - 1  # seeds key a 64-bit counter-based generator (core.starts)


def seed(x, name: str = "seed") -> int | None:
    """A reset seed: None or an integer in [0, SEED_MAX] (not a float, not a bool)."""
    return None if x is None else integer(x, name, minimum=0, maximum=SEED_MAX)


def indices(x, name: str, size: int) -> np.ndarray:
    """Integer indices in 0..size-1 or a boolean mask of length ``size``, as int64 indices."""
    a = x if isinstance(x, np.ndarray) else np.asarray(x)
    if a.dtype == bool:
        if a.shape != (size,):
            raise ValueError(f"{name}: a boolean mask must have shape ({size},), got {a.shape}")
        return np.flatnonzero(a)
    a = a.ravel()
    if a.dtype != np.int64:
        if a.size and (a.dtype.kind not in "iu"):
            if a.dtype.kind != "f" or not np.all(np.isfinite(a)) or np.any(a != np.round(a)):
                raise ValueError(f"{name} must be integer indices or a boolean mask, got {x!r}")
        a = a.astype(np.int64)
    if a.size and (a.min() < 0 or a.max() >= size):
        raise ValueError(f"{name} must be in 0..{size - 1}, got {a.tolist()}")
    return a


def available_memory() -> int:
    """Bytes of memory available now (Linux: MemAvailable; elsewhere the physical total; where neither
    can be read, e.g. in a follower sandbox, unbounded), at most the process's address-space limit."""
    free = 0
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    free = int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    if free <= 0:
        try:
            free = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
        except (ValueError, OSError, AttributeError):
            free = 0
    free = free if free > 0 else 1 << 62
    try:
        import resource

        limit = resource.getrlimit(resource.RLIMIT_AS)[0]
        return min(free, limit) if limit > 0 else free
    except (ImportError, OSError, ValueError):  # no resource module (Windows)
        return free


def fits_in_memory(nbytes: float, what: str, share: float = 0.5) -> None:
    """ValueError, before allocating, when ``what`` needs more than ``share`` of the free memory."""
    free = available_memory()
    if nbytes > share * free:
        raise ValueError(
            f"{what} would need {nbytes / 2**30:.2f} GiB; {free / 2**30:.2f} GiB is available. "
            "Use a shorter horizon, a longer control period, fewer substeps or worlds, or a larger "
            "record_every."
        )


__all__ = [
    "MAX_AGENTS",
    "MAX_FRAME_STACK",
    "MAX_WORLDS",
    "available_memory",
    "fits_in_memory",
    "indices",
    "integer",
    "real",
    "seed",
]
