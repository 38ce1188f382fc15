"""Atomic writes: every artefact is written whole or not at all (temporary file, then rename),
a run's folder is swapped in whole (:func:`staged_dir`), and files get the user's umask (a
temporary file is created 0600)."""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path


def _umask() -> int:
    old = os.umask(0o022)
    os.umask(old)
    return old


@contextmanager
def atomic_path(path: str | os.PathLike):
    """Yield a temporary path beside ``path``; on success rename it over ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        if Path(tmp).exists():
            os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def ensure_writable(folder) -> Path:
    """Create ``folder`` and prove a file can be written there (an OSError now, not after the work)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryFile(dir=folder):
        pass
    return folder


MANIFEST = "manifest.json"


@contextmanager
def staged_dir(path: str | os.PathLike, owned=(MANIFEST,)):
    """Yield a fresh folder beside ``path``; on success it replaces ``path`` whole, so a run's
    artefacts are consistent as a set (no mix of two runs). An existing ``path`` must be empty
    or hold one of ``owned`` (a previous run's), so no user file is deleted. The parent folder is
    created and tested for writing before the caller's work starts."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ValueError(f"--out {path} exists and is not a folder")
    if path.is_dir() and any(path.iterdir()) and not any((path / f).exists() for f in owned):
        raise ValueError(f"--out {path} holds files this command did not write (no {owned[0]}); "
                         "choose a new or empty folder")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.new.", dir=path.parent))
    try:
        os.chmod(tmp, 0o777 & ~_umask())
        yield tmp
        old = None
        if path.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{path.name}.old.", dir=path.parent))
            os.replace(path, old / path.name)
        os.replace(tmp, path)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def write_manifest(folder, **about) -> dict:
    """``folder/manifest.json``: every file of the run with its SHA-256, plus ``about``."""
    folder = Path(folder)
    files = {str(f.relative_to(folder)): hashlib.sha256(f.read_bytes()).hexdigest()
             for f in sorted(folder.rglob("*")) if f.is_file() and f.name != MANIFEST}
    manifest = {**about, "files": files}
    write_json(folder / MANIFEST, manifest)
    return manifest


def write_text(path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def _builtin(o):
    """JSON fallback for numpy scalars and arrays."""
    if hasattr(o, "tolist"):
        return o.tolist()
    raise TypeError(f"Object of type {type(o).__name__} is not JSON serializable")


def write_json(path, obj) -> None:
    write_text(path, json.dumps(obj, indent=2, default=_builtin) + "\n")


def save_figure(fig, path, **kwargs) -> None:
    """fig.savefig through a temporary file (format taken from ``path``'s suffix)."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=Path(path).suffix.lstrip(".") or "png", **kwargs)
