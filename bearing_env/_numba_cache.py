"""Keep numba's on-disk cache honest.

numba's ``cache=True`` invalidates a cached kernel only when *its own* file changes; a kernel that
calls kernels from other files (env_step -> acceleration, the adaptive law -> regressor) keeps the
old machine code of its callees. We therefore cache under a folder named by a hash of every source
file that defines kernels, so any edit recompiles everything once. A user's NUMBA_CACHE_DIR wins.
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

_PACKAGES = ("bearing_env", "baselines")


def _source_hash() -> str:
    root = Path(__file__).resolve().parent.parent
    h = hashlib.sha256()
    for pkg in _PACKAGES:
        for f in sorted((root / pkg).rglob("*.py")):
            h.update(f.relative_to(root).as_posix().encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def configure_numba_cache() -> None:
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    import numba

    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "bearing-formation" / "numba"
    numba.config.CACHE_DIR = str(base / _source_hash())
