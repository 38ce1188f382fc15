"""``bearing warmup``: every kernel compiled once into numba's on-disk cache."""

from __future__ import annotations

from .common import WORKERS, command


def add(sub) -> None:
    w = command(
        sub,
        "warmup",
        "compile every kernel once for this machine (numba's on-disk cache; make does it after installing)",
        "bearing warmup",
        run,
    )
    w.add_argument("--workers", type=WORKERS, default=None, help="processes (default: one per core, at most 2)")


def run(args) -> int:
    from ..warmup import warmup

    print(f"warmup: done in {warmup(args.workers):.0f} s; later processes load the kernels from numba's cache")
    return 0
