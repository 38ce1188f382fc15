"""The benchmark's version: :data:`SUITE_VERSION` names the episodes (starts, noise, dynamics, scenarios
and what scoring reads of them), a versioned contract. It is bumped whenever an episode changes, and a
test fails if episodes change without it (``tests/test_suite_version.py``: hashes of reference episodes
stored per version in ``tests/data/episodes.json``). Every leaderboard page and manifest records it
with the package version, the code version and the libraries that make the numbers (:func:`versions`).

History (the README's "Versions" keeps the same list):

1. The episodes of the first versioned release: the round-3 start generator and the libm-free
   elementary functions that make episodes bit-identical across x86-64 CPUs. (Earlier episodes changed
   without a version; results made before it are not comparable with it.)
"""

from __future__ import annotations

import platform
from importlib import metadata

SUITE_VERSION = 1
PACKAGE = "bearing-formation"
LIBRARIES = ("numpy", "scipy", "numba", "gymnasium", "pettingzoo", "torch", "stable-baselines3", "sb3-contrib")


def versions() -> dict:
    """The suite version, the package's and those of the installed libraries of :data:`LIBRARIES`
    (read from their metadata: nothing is imported)."""
    out = {"suite": SUITE_VERSION, "python": platform.python_version()}
    for name in (PACKAGE, *LIBRARIES):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
    return out


__all__ = ["LIBRARIES", "SUITE_VERSION", "versions"]
