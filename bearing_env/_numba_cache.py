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

numba names a kernel's cache files by the absolute path of its source folder; :func:`relocatable_cache`
names them by the path inside the checkout instead (numba already checks a file's contents, not its
time), so a moved or copied checkout with the same sources loads the kernels compiled before.

The folder is the first writable one of ``$XDG_CACHE_HOME`` (if absolute, as the XDG spec asks),
``~/.cache`` and a private folder in the system temporary folder; a read-only home or install
therefore still imports (with one warning naming where the cache went). numba loads pickled code
from its cache, so the shared temporary folder is used only through a folder of our own: created
with mode 0700, refused if it is a link or another user's, emptied if others could write into it
(someone else could have planted code there).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import stat
import tempfile
import warnings
from pathlib import Path

_PACKAGES = ("bearing_env", "baselines", "agents")


def _source_hash(packages=_PACKAGES, kernels_only: bool = True) -> str:
    """A hash of the packages' source files; ``kernels_only``: of the files that use numba (a file that
    defines no kernel cannot change compiled code, so editing it does not recompile everything)."""
    root = Path(__file__).resolve().parent.parent
    h = hashlib.sha256()
    for pkg in packages:
        for f in sorted((root / pkg).rglob("*.py")):
            data = f.read_bytes()
            if kernels_only and b"numba" not in data:
                continue
            h.update(f.relative_to(root).as_posix().encode())
            h.update(data)
    return h.hexdigest()[:16]


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            return True
    except OSError:
        return False


def private_folder(folder: Path) -> bool:
    """Make ``folder`` a private folder of this user (mode 0700) if it can be: created so if missing;
    owned by us and writable by no one else, its mode is narrowed; owned by us but writable by others
    (so what it holds may be anyone's), emptied first. False for a link or another user's folder."""
    try:
        folder.mkdir(mode=0o700, exist_ok=True)
        st = os.lstat(folder)
        if not stat.S_ISDIR(st.st_mode) or st.st_uid != os.getuid():
            return False
        if stat.S_IMODE(st.st_mode) & 0o022:
            shutil.rmtree(folder)
            folder.mkdir(mode=0o700)
        os.chmod(folder, 0o700)
    except OSError:
        return False
    return True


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
        try:
            fh = open(os.path.join(self._cache_path, ".lock"), "a")
        except OSError:  # a read-only cache (a user's NUMBA_CACHE_DIR): nothing writes it, load unlocked
            if mode == fcntl.LOCK_SH:
                return method(self, *args)
            raise
        with fh:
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
    if os.environ.get("BEARING_FORMATION_SANDBOX"):  # a sandboxed follower: its cache is a private copy, and
        return  # its seccomp filter refuses file locks
    if not hasattr(IndexDataCacheFile.save, "__wrapped__"):
        IndexDataCacheFile.save = _locked(IndexDataCacheFile.save, fcntl.LOCK_EX)
        IndexDataCacheFile.load = _locked(IndexDataCacheFile.load, fcntl.LOCK_SH)


_ROOT = Path(__file__).resolve().parent.parent


def relocatable_cache() -> None:
    """Put a locator first in numba's list (once) that files the kernels of this project's packages under
    their path inside the checkout (``bearing_env/core`` -> ``bearing_env_core``) in numba's CACHE_DIR."""
    try:
        from numba.core import caching, config
    except ImportError:  # another numba layout: numba's own locators
        return
    if any(getattr(c, "_bearing_formation", False) for c in caching.CacheImpl._locator_classes):
        return

    class CheckoutLocator(caching.UserProvidedCacheLocator):
        _bearing_formation = True

        def __init__(self, py_func, py_file):
            super().__init__(py_func, py_file)
            inside = Path(py_file).resolve().parent.relative_to(_ROOT)
            self._cache_path = os.path.join(config.CACHE_DIR, "_".join(inside.parts))

        @classmethod
        def from_function(cls, py_func, py_file):
            try:
                top = Path(py_file).resolve().relative_to(_ROOT).parts[0]
            except (ValueError, IndexError):
                return None  # not this project's file: numba's own locators
            if not config.CACHE_DIR or top not in _PACKAGES:
                return None
            return super().from_function(py_func, py_file)

    caching.CacheImpl._locator_classes.insert(0, CheckoutLocator)


def configure_numba_cache() -> None:
    serialise_cache_writes()
    relocatable_cache()
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    import numba

    sub = Path("bearing-formation") / "numba" / _source_hash()
    candidates = cache_candidates()
    for k, base in enumerate(candidates):
        shared = k == len(candidates) - 1  # in the system temporary folder: ours only if private
        folder = base / "numba" / sub.name if shared else base / sub
        if shared and not private_folder(base):
            raise RuntimeError(
                f"bearing_env: {candidates[0]} is not writable, and the fallback {base} is a link or "
                "another user's folder: refusing to load numba code from it; set NUMBA_CACHE_DIR to "
                "a folder of your own"
            )
        if _writable(folder):
            if k > 0:
                warnings.warn(
                    f"bearing_env: {candidates[0]} is not writable; numba's cache is in {folder}",
                    RuntimeWarning,
                    stacklevel=3,
                )
            numba.config.CACHE_DIR = str(folder)
            return
    raise RuntimeError(
        "bearing_env: no writable folder for numba's cache (tried "
        + ", ".join(str(c) for c in candidates)
        + "); set NUMBA_CACHE_DIR to one"
    )
