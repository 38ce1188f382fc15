"""Keep numba's on-disk cache honest.

numba's ``cache=True`` invalidates a cached kernel only when *its own* file changes; a kernel that
calls kernels from other files (env_step -> acceleration, the adaptive law -> regressor) keeps the
old machine code of its callees. We therefore cache under a folder named by a hash of every source
file that defines kernels, so any edit recompiles everything once. A user's NUMBA_CACHE_DIR wins.

numba's cache is not safe for concurrent writers (numba issues 4807, 10128): two processes that
compile different signatures of one function at once can leave an index entry that points at the
other's machine code, and the next process to load it crashes. Saving an entry (index, then data)
therefore holds an exclusive lock on the cache folder, and loading one a shared lock
(:func:`serialise_cache_writes`; POSIX only, where ``fcntl`` exists).

The folder is the first writable one of ``$XDG_CACHE_HOME`` (if absolute, as the XDG spec asks),
``~/.cache`` and the system temporary folder; a read-only home or install therefore still imports
(with one warning naming where the cache went).
"""
from __future__ import annotations

import hashlib
import os
import tempfile
import warnings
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


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            return True
    except OSError:
        return False


def cache_candidates() -> list[Path]:
    """Where the cache may go, in order of preference."""
    out = []
    xdg = os.environ.get("XDG_CACHE_HOME", "")
    if os.path.isabs(xdg):
        out.append(Path(xdg))
    try:
        out.append(Path.home() / ".cache")
    except RuntimeError:  # no home directory
        pass
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    out.append(Path(tempfile.gettempdir()) / f"bearing-formation-{uid}")
    return out


def _locked(method, mode):
    import fcntl

    def wrapper(self, *args):
        with open(os.path.join(self._cache_path, ".lock"), "a") as fh:
            fcntl.flock(fh, mode)  # released when fh closes
            return method(self, *args)

    wrapper.__wrapped__ = method
    return wrapper


def serialise_cache_writes() -> None:
    """Make numba's IndexDataCacheFile.save exclusive and .load shared, per cache folder (once)."""
    try:
        import fcntl
        from numba.core.caching import IndexDataCacheFile
    except ImportError:  # no fcntl (Windows) or another numba layout: numba's own behaviour
        return
    if not hasattr(IndexDataCacheFile.save, "__wrapped__"):
        IndexDataCacheFile.save = _locked(IndexDataCacheFile.save, fcntl.LOCK_EX)
        IndexDataCacheFile.load = _locked(IndexDataCacheFile.load, fcntl.LOCK_SH)


def configure_numba_cache() -> None:
    serialise_cache_writes()
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    import numba

    sub = Path("bearing-formation") / "numba" / _source_hash()
    candidates = cache_candidates()
    for k, base in enumerate(candidates):
        folder = base / sub if k < len(candidates) - 1 else base / "numba" / sub.name
        if _writable(folder):
            if k > 0:
                warnings.warn(f"bearing_env: {candidates[0]} is not writable; numba's cache is in {folder}",
                              RuntimeWarning, stacklevel=3)
            numba.config.CACHE_DIR = str(folder)
            return
    raise RuntimeError("bearing_env: no writable folder for numba's cache (tried "
                       + ", ".join(str(c) for c in candidates) + "); set NUMBA_CACHE_DIR to one")
