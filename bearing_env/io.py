"""Atomic writes: every artefact is written whole or not at all (temporary file, then rename),
a run's folder is swapped in whole (:func:`staged_dir`), and files get the user's umask (a
temporary file is created 0600). An output folder is never the working folder, a folder that holds
it or the project, nor inside the package's own folders (:func:`check_out`); a folder is replaced
only if it is empty or carries the marker a run of this project left there (:data:`MARKER`)."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import stat
import sys
import tempfile
import time
import uuid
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


ROOT = Path(__file__).resolve().parent.parent
PACKAGE_FOLDERS = ("bearing_env", "baselines", "agents", "benchmark", "studies", "tests", ".git")


def check_out(folder) -> Path:
    """``folder`` as an output folder, or ValueError: not the working folder or one that holds it, not
    the project's folder or one that holds it, not inside the package's own folders (what is written
    there would be read back as the package's: a gains file, a checkpoint)."""
    p = Path(folder).resolve()
    cwd = Path.cwd().resolve()
    if p == cwd or p in cwd.parents:
        raise ValueError(f"--out {folder}: the working folder or a folder that holds it; name a folder of its own")
    if p == ROOT or p in ROOT.parents:
        raise ValueError(f"--out {folder}: the project's folder or a folder that holds it; name a folder of its own")
    for name in PACKAGE_FOLDERS:
        if p == ROOT / name or ROOT / name in p.parents:
            raise ValueError(
                f"--out {folder}: inside the package's own folder {name}/ (what is written there would "
                "be read back as the package's); name a folder outside it"
            )
    return Path(folder)


def ensure_writable(folder) -> Path:
    """Check ``folder`` (:func:`check_out`), create it and prove a file can be written there (an
    error now, not after the work)."""
    folder = check_out(folder)
    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryFile(dir=folder):
        pass
    return folder


SMALL_FILE = 1 << 20  # bytes: a config, a sidecar or a scenario file
LARGE_FILE = 1 << 28  # bytes: a checkpoint


def bounded_file(path, limit: int = SMALL_FILE, what: str = "file") -> Path:
    """``path`` if it is a regular file (after links) of at most ``limit`` bytes, else ValueError
    naming it: a FIFO would block its reader, a device (``/dev/zero``) never ends."""
    path = Path(path)
    try:
        st = os.stat(path)
    except OSError as e:
        raise ValueError(f"{what} {path}: {e.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise ValueError(f"{what} {path} is not a regular file")
    if st.st_size > limit:
        raise ValueError(f"{what} {path} has {st.st_size} bytes; at most {limit} are read")
    return path


def read_bounded(path, limit: int = SMALL_FILE, what: str = "file") -> bytes:
    """The bytes of ``path``, checked by :func:`bounded_file` first."""
    with open(bounded_file(path, limit, what), "rb") as f:
        data = f.read(limit + 1)
    if len(data) > limit:
        raise ValueError(f"{what} {path} grew past {limit} bytes while it was read")
    return data


def load_json(path, limit: int = SMALL_FILE, what: str = "JSON file"):
    """The JSON object at ``path`` (read with :func:`read_bounded`), or ValueError naming it, for
    invalid text and for nesting too deep to parse alike."""
    data = read_bounded(path, limit, what)
    try:
        return json.loads(data)
    except (ValueError, RecursionError) as e:
        raise ValueError(f"{what} {path} is not valid JSON ({type(e).__name__}: {e})") from None


def ensure_file_writable(path) -> Path:
    """Prove a file can be written beside ``path`` (where :func:`atomic_path` will write it), now."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryFile(dir=path.parent):
        pass
    return path


MANIFEST = "manifest.json"
MARKER = ".bearing-formation-output"  # {"written_by": "bearing-formation", "id": ..., "files": [...]}: a run folder


def _marker(folder: Path) -> dict | None:
    """The marker of ``folder`` (a small regular file with this project's contents), else None."""
    f = folder / MARKER
    if f.is_symlink():
        return None
    try:
        data = load_json(f, SMALL_FILE, "marker")
    except ValueError:
        return None
    ok = isinstance(data, dict) and data.get("written_by") == "bearing-formation" and "id" in data
    return data if ok else None


def _marked(folder: Path) -> bool:
    """Whether ``folder`` carries this project's marker."""
    return _marker(folder) is not None


def _entries(folder: Path) -> set[str]:
    """Every file, link and folder under ``folder`` (relative paths; links are not followed)."""
    found = set()
    for here, dirs, names in os.walk(folder, followlinks=False):
        rel = Path(here).relative_to(folder)
        found.update(str(rel / n) for n in dirs + names)
    return found


def foreign_content(folder: Path, legacy=()) -> str | None:
    """Why replacing ``folder`` would delete something this project did not write, or None when it may
    be replaced: it is absent or empty, or carries the marker (:data:`MARKER`) and nothing its run did
    not list there (a marker older than the list: the marker alone), or, for folders this project wrote
    before it had a marker, holds a file named in ``legacy``."""
    if not folder.exists() and not folder.is_symlink():
        return None
    if not folder.is_dir():
        return f"{folder} exists and is not a folder"
    if not any(folder.iterdir()):
        return None
    marker = _marker(folder)
    if marker is None:
        if any((folder / f).is_file() for f in legacy):
            return None
        return f"{folder} holds files this command did not write ({_some(_entries(folder))}; no {MARKER} marker)"
    listed = marker.get("files")
    if not isinstance(listed, list):
        return None
    extra = _entries(folder) - set(map(str, listed)) - {MARKER}
    if extra:
        return f"{folder} holds files this command did not write ({_some(extra)}: not listed in its {MARKER})"
    return None


def _some(names) -> str:
    names = sorted(names)
    return ", ".join(names[:3]) + (f" and {len(names) - 3} more" if len(names) > 3 else "")


def private_dir(path) -> Path:
    """``path`` created (with its parents) as a folder only its owner can read (0700): what a run writes
    while it runs (staging, shards) is not for other uids, such as the sandboxed follower processes."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        path.mkdir(mode=0o700)
    except FileExistsError:
        if not path.is_dir() or path.is_symlink():
            raise ValueError(f"{path} exists and is not a folder") from None
        os.chmod(path, 0o700)
    return path


def _aside(tmp: Path, path: Path, why: str) -> Path:
    """Rename the finished run ``tmp`` beside ``path`` under a new name (``path.new-<time>``), and say so."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    for k in range(1000):
        where = path.parent / (f"{path.name}.new-{stamp}" + (f"-{k}" if k else ""))
        if not where.exists() and not where.is_symlink():
            try:
                os.rename(tmp, where)  # onto nothing: a folder made there this instant fails the rename
            except OSError:
                continue
            break
    else:  # pragma: no cover - a thousand names taken in one second
        where = tmp
    print(f"warning: {why}, so it was left as it is; this run's results are in {where}", file=sys.stderr, flush=True)
    return where


def _swap(tmp: Path, path: Path, legacy) -> Path:
    """Put the finished run ``tmp`` at ``path`` if what is there now may be replaced (:func:`foreign_content`,
    checked again after it was moved away, so what appears meanwhile is never deleted), else beside it
    (:func:`_aside`). Returns where the results are."""
    why = foreign_content(path, legacy)
    if why is not None:
        return _aside(tmp, path, why)
    old = None
    if path.exists() or path.is_symlink():
        old = Path(tempfile.mkdtemp(prefix=f".{path.name}.old.", dir=path.parent))
        try:
            os.replace(path, old / path.name)
        except FileNotFoundError:  # gone meanwhile
            pass
        moved = old / path.name
        why = foreign_content(moved, legacy) if (moved.exists() or moved.is_symlink()) else None
        if why is not None:  # written to between the check and the move: put it back
            try:
                os.rename(moved, path)
                old.rmdir()
                why = why.replace(str(moved), str(path))
            except OSError:
                why = f"{path} changed during the run (now kept in {moved})"
            return _aside(tmp, path, why)
    try:
        os.rename(tmp, path)  # a folder that is not empty, or a file, made there meanwhile stops it
    except OSError:
        where = _aside(tmp, path, f"{path} appeared during the run")
    else:
        where = path
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return where


@contextmanager
def staged_dir(path: str | os.PathLike, legacy=(), protect: bool = True):
    """Yield a fresh folder beside ``path`` (marked with :data:`MARKER`; 0700 while the run writes it); on
    success it replaces ``path`` whole, so a run's artefacts are consistent as a set (no mix of two runs).
    ``path`` may be replaced only if it is absent, empty or carries the marker and no file the marker does
    not list (or, for folders this project wrote before it had one, a file named in ``legacy``): checked
    before the caller's work, and again at the swap, where anything else found there stays and the new
    results are kept beside it under a new name (``path.new-<time>``, said on stderr), so no user file is
    ever deleted. The marker lists every file of the run. ``protect``: :func:`check_out` the path (the
    package's own writers, agents.ship, pass False). The parent folder is created and tested for writing
    before the caller's work starts."""
    path = check_out(path) if protect else Path(path)
    why = foreign_content(path, legacy)
    if why is not None:
        raise ValueError(f"--out {why}; choose a new or empty folder")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.new.", dir=path.parent))  # mode 0700
    try:
        run = uuid.uuid4().hex
        write_json(tmp / MARKER, {"written_by": "bearing-formation", "id": run})
        yield tmp
        write_json(
            tmp / MARKER, {"written_by": "bearing-formation", "id": run, "files": sorted(_entries(tmp) - {MARKER})}
        )
        os.chmod(tmp, 0o777 & ~_umask())
        _swap(tmp, path, legacy)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def machine() -> dict:
    """The CPU model (Linux: /proc/cpuinfo's model name, else ``platform.processor()``), core count and
    Python of this process: what a manifest records beside its files, for comparing runs across machines."""
    import platform

    cpu = platform.processor() or platform.machine()
    try:
        cpu = next(
            line.split(":", 1)[1].strip()
            for line in Path("/proc/cpuinfo").read_text().splitlines()
            if line.startswith("model name")
        )
    except (OSError, StopIteration):
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version()}


def write_manifest(folder, **about) -> dict:
    """``folder/manifest.json``: every file of the run with its SHA-256, plus ``about``, :func:`machine`
    and the versions (bearing_env.version.versions: the suite, the package, the libraries)."""
    from .version import versions

    folder = Path(folder)
    files = {
        str(f.relative_to(folder)): hashlib.sha256(f.read_bytes()).hexdigest()
        for f in sorted(folder.rglob("*"))
        if f.is_file() and f.name not in (MANIFEST, MARKER)
    }
    manifest = {**about, "versions": versions(), "machine": machine(), "files": files}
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
