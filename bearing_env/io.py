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
import tempfile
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
            raise ValueError(f"--out {folder}: inside the package's own folder {name}/ (what is written there would "
                             "be read back as the package's); name a folder outside it")
    return Path(folder)


def ensure_writable(folder) -> Path:
    """Check ``folder`` (:func:`check_out`), create it and prove a file can be written there (an
    error now, not after the work)."""
    folder = check_out(folder)
    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryFile(dir=folder):
        pass
    return folder


SMALL_FILE = 1 << 20     # bytes: a config, a sidecar or a scenario file
LARGE_FILE = 1 << 28     # bytes: a checkpoint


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
MARKER = ".bearing-formation-output"  # {"written_by": "bearing-formation", "id": ...} in every staged run folder


def _marked(folder: Path) -> bool:
    """Whether ``folder`` carries this project's marker (a small regular file with the right contents)."""
    f = folder / MARKER
    if f.is_symlink():
        return False
    try:
        data = load_json(f, 4096, "marker")
    except ValueError:
        return False
    return isinstance(data, dict) and data.get("written_by") == "bearing-formation" and "id" in data


@contextmanager
def staged_dir(path: str | os.PathLike, legacy=(), protect: bool = True):
    """Yield a fresh folder beside ``path`` (marked with :data:`MARKER`); on success it replaces
    ``path`` whole, so a run's artefacts are consistent as a set (no mix of two runs). An existing
    ``path`` must be empty or carry the marker (or, for folders this project wrote before it had
    one, a file named in ``legacy``), so no user file is deleted. ``protect``: :func:`check_out` the
    path (the package's own writers, agents.ship, pass False). The parent folder is created and
    tested for writing before the caller's work starts."""
    path = check_out(path) if protect else Path(path)
    if path.exists() and not path.is_dir():
        raise ValueError(f"--out {path} exists and is not a folder")
    if path.is_dir() and any(path.iterdir()) and not _marked(path) and not any((path / f).is_file() for f in legacy):
        raise ValueError(f"--out {path} holds files this command did not write (no {MARKER} marker); "
                         "choose a new or empty folder")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.new.", dir=path.parent))
    try:
        os.chmod(tmp, 0o777 & ~_umask())
        write_json(tmp / MARKER, {"written_by": "bearing-formation", "id": uuid.uuid4().hex})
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


def machine() -> dict:
    """The CPU model (Linux: /proc/cpuinfo's model name, else ``platform.processor()``), core count and
    Python of this process: what a manifest records beside its files, for comparing runs across machines."""
    import platform

    cpu = platform.processor() or platform.machine()
    try:
        cpu = next(line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                   if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version()}


def write_manifest(folder, **about) -> dict:
    """``folder/manifest.json``: every file of the run with its SHA-256, plus ``about`` and :func:`machine`."""
    folder = Path(folder)
    files = {str(f.relative_to(folder)): hashlib.sha256(f.read_bytes()).hexdigest()
             for f in sorted(folder.rglob("*")) if f.is_file() and f.name not in (MANIFEST, MARKER)}
    manifest = {**about, "machine": machine(), "files": files}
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
