"""Code the project does not ship, held to decentralisation by construction: one process per follower.

A ``module:factory`` entry, and any baseline a plugin registered (``baselines.shipped`` is False
for it), acts through :class:`IsolatedPolicy`. For follower index k a process of its own imports
the factory, builds the policy and, at every step, receives follower k's rows only (one per world,
``obs[:, k:k+1]``, with the episode-start flags) and returns follower k's actions as raw float64
bytes (nothing the child sends is unpickled). The policy is reset with ``PolicySpec.n_f = 1``: it
never holds the env, the simulator, privileged values, other followers' rows or the runner's
objects, and its own ``compiled()`` kernel is never called.

Where the platform allows (Linux, as root), each follower process is also sandboxed before the
factory's module is imported (:func:`sandbox`): new mount, network, IPC and PID namespaces; every
mount read-only, with a private empty scratch folder (``TMPDIR``, ``HOME``) and ``/dev/shm``; no
capabilities, no new privileges, not dumpable, killed with its parent. Two follower processes then
share no writable file, socket, IPC object or signal target, and neither can read the other's memory
or the evaluator's. Not guaranteed: timing (CPU load) as a covert channel, and reading files the
machine already holds (read-only: the project's sources, earlier results). Elsewhere the processes
are separate but not sandboxed (:func:`isolation` says which), so cooperating processes could still meet
in a shared folder.
"""
from __future__ import annotations

import ctypes
import dataclasses
import functools
import multiprocessing
import os
import sys
import time

import numpy as np

from bearing_env.policy import PolicySpec, check_episode_start, check_observation

ANSWER_TIMEOUT = 120.0  # s a follower process may take for one reset or act before the entry is refused (its
#                        start, a fresh interpreter importing numba and the policy, always gets at least this)
_CLONE = {"ns": 0x00020000, "ipc": 0x08000000, "net": 0x40000000, "pid": 0x20000000}
_MS_RDONLY, _MS_REMOUNT, _MS_BIND, _MS_REC, _MS_PRIVATE = 1, 32, 4096, 16384, 1 << 18
_PR_SET_PDEATHSIG, _PR_SET_DUMPABLE, _PR_CAPBSET_DROP, _PR_SET_NO_NEW_PRIVS = 1, 4, 24, 38
SCRATCH = "/tmp/.bearing-formation-sandbox"  # an empty mount point; each sandbox mounts its own tmpfs on it


@functools.lru_cache(maxsize=1)
def can_sandbox() -> bool:
    """Whether :func:`sandbox` can run here: Linux, root, and the namespaces granted (a forked probe
    unshares them; root in a container without CAP_SYS_ADMIN is refused)."""
    if sys.platform != "linux" or os.geteuid() != 0:
        return False
    pid = os.fork()
    if pid == 0:  # the probe: one system call, then gone
        os._exit(0 if _libc().unshare(_CLONE["ns"] | _CLONE["ipc"] | _CLONE["net"] | _CLONE["pid"]) == 0 else 1)
    _, status = os.waitpid(pid, 0)
    return os.waitstatus_to_exitcode(status) == 0


def isolation() -> str:
    """``process+sandbox`` where :func:`can_sandbox`, else ``process``."""
    return "process+sandbox" if can_sandbox() else "process"


def _libc():
    return ctypes.CDLL(None, use_errno=True)


def _check(rc: int, what: str) -> None:
    if rc != 0:
        err = ctypes.get_errno()
        raise OSError(err, f"sandbox: {what}: {os.strerror(err)}")


def sandbox() -> None:
    """Enter the follower sandbox (see the module docstring). Call in a fresh process before any
    foreign code runs; it forks once (a new PID namespace holds only the caller's children) and
    returns in the child, which is PID 1 there; the original process waits and exits with it."""
    import signal

    libc = _libc()
    os.makedirs(SCRATCH, mode=0o755, exist_ok=True)
    _check(libc.unshare(_CLONE["ns"] | _CLONE["ipc"] | _CLONE["net"] | _CLONE["pid"]), "unshare")
    pid = os.fork()
    if pid:  # the outer process: nothing but waiting for the sandboxed one
        _, status = os.waitpid(pid, 0)
        os._exit(os.waitstatus_to_exitcode(status) & 0xFF)
    _check(libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0), "die with the parent")
    _check(libc.mount(b"none", b"/", None, _MS_REC | _MS_PRIVATE, None), "private mounts")
    with open("/proc/self/mountinfo") as f:
        points = [line.split()[4] for line in f]
    for point in sorted(set(points), key=len):  # every mount read-only; a failure is a writable mount: refuse
        flags = _MS_REMOUNT | _MS_BIND | _MS_RDONLY
        if libc.mount(None, point.encode(), None, flags, None) != 0 and os.path.isdir(point) \
                and os.access(point, os.W_OK) and not point.startswith(("/proc", "/sys")):
            _check(-1, f"read-only remount of {point}")
    # a proc of the new PID namespace: the evaluator and the other followers have no pid here
    _check(libc.mount(b"proc", b"/proc", b"proc", 2 | 4 | 8, None), "private /proc")  # nosuid, nodev, noexec
    for d in (SCRATCH, "/dev/shm"):
        if os.path.isdir(d):
            _check(libc.mount(b"tmpfs", d.encode(), b"tmpfs", 0, b"mode=1777,size=256m"), f"private {d}")
    os.environ["HOME"] = os.environ["TMPDIR"] = SCRATCH
    import tempfile

    import numba

    tempfile.tempdir = SCRATCH
    numba.config.CACHE_DIR = os.environ["NUMBA_CACHE_DIR"] = f"{SCRATCH}/numba"  # new functions cache here
    for cap in range(64):  # the bounding set, then the process's own capabilities
        if libc.prctl(_PR_CAPBSET_DROP, cap, 0, 0, 0) != 0:
            break
    _check(libc.prctl(_PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0), "no new privileges")
    _check(libc.prctl(_PR_SET_DUMPABLE, 0, 0, 0, 0), "not dumpable")

    class Header(ctypes.Structure):
        _fields_ = [("version", ctypes.c_uint32), ("pid", ctypes.c_int)]

    class Data(ctypes.Structure):
        _fields_ = [("effective", ctypes.c_uint32), ("permitted", ctypes.c_uint32), ("inheritable", ctypes.c_uint32)]

    data = (Data * 2)()
    _check(libc.capset(ctypes.byref(Header(0x20080522, 0)), data), "drop capabilities")


def _serve(conn, source: str, imports: tuple, spec: PolicySpec, num_worlds: int, seed, isolate: bool) -> None:
    """A follower process: build the policy, then answer act requests with raw action bytes."""
    try:
        if isolate:
            sandbox()
        import importlib

        from baselines import make_baseline

        for m in imports:
            importlib.import_module(m)
        policy = make_baseline(source)
        policy.reset(spec, num_worlds, seed)
        conn.send_bytes(b"ok")
        shape = (num_worlds, 1, spec.d)
        while True:
            msg = conn.recv()
            if msg is None:
                return
            obs, start = msg
            u = np.ascontiguousarray(policy.act(obs, start), dtype=np.float64)
            if u.shape != shape:
                raise ValueError(f"act returned shape {u.shape}, expected {shape}")
            conn.send_bytes(u.tobytes())
    except BaseException as e:  # noqa: BLE001 (reported to the evaluator as text, the process ends)
        try:
            conn.send_bytes(b"error:" + f"{type(e).__name__}: {e}".encode()[:2000])
        except OSError:
            pass


class IsolatedPolicy:
    """The Policy of a foreign entry, one process per follower index (see the module docstring).
    ``source`` is ``module:factory`` or a registered baseline's name; ``imports`` the plugin modules
    the follower processes import first; ``timeout`` the seconds a follower may take to answer an act
    (its start, process and reset, gets at least :data:`ANSWER_TIMEOUT`). Has no ``compiled``
    attribute, so rollouts take the step-by-step path; call :meth:`close` (or let it be collected) to
    end the processes."""

    @property
    def isolation(self) -> str:
        return isolation()

    def __init__(self, source: str, imports=(), timeout: float = ANSWER_TIMEOUT):
        self.source, self.imports, self.timeout = source, tuple(imports), float(timeout)
        self._procs: list = []
        self._conns: list = []
        self.spec: PolicySpec | None = None

    def reset(self, spec: PolicySpec, num_worlds: int, seed=None) -> None:
        self.close()
        self.spec, self._B = spec, int(num_worlds)
        own = dataclasses.replace(spec, n_f=1)
        ctx = multiprocessing.get_context("spawn")
        for _ in range(spec.n_f):
            parent, child = ctx.Pipe()
            p = ctx.Process(target=_serve, args=(child, self.source, self.imports, own, self._B, seed,
                                                 can_sandbox()), daemon=True)
            p.start()
            child.close()
            self._procs.append(p)
            self._conns.append(parent)
        for k in range(spec.n_f):  # a shorter timeout is for act: starting takes seconds on a loaded machine
            self._answer(k, "reset", max(self.timeout, ANSWER_TIMEOUT))

    def _answer(self, k: int, what: str, timeout: float | None = None) -> bytes:
        conn = self._conns[k]
        timeout = self.timeout if timeout is None else timeout
        try:
            ready = conn.poll(timeout)
            data = conn.recv_bytes() if ready else None
        except (EOFError, OSError):
            data = b"error:the process ended without answering"
        if data is None:
            self.close()
            raise RuntimeError(f"policy {self.source!r}: follower {k}'s process did not answer {what} within "
                               f"{timeout:g} s")
        if data.startswith(b"error:"):
            self.close()
            raise ValueError(f"policy {self.source!r}, follower {k}, at {what}: "
                             f"{data[6:].decode(errors='replace')}")
        return data

    def act(self, obs: np.ndarray, episode_start: np.ndarray) -> np.ndarray:
        if self.spec is None or not self._conns:
            raise RuntimeError("call reset(spec, num_worlds) before act()")
        obs = check_observation(obs, self.spec, self._B)
        start = check_episode_start(episode_start, self._B)
        for k, conn in enumerate(self._conns):
            conn.send((np.ascontiguousarray(obs[:, k:k + 1]), start))
        u = np.empty((self._B, self.spec.n_f, self.spec.d))
        for k in range(self.spec.n_f):
            data = self._answer(k, "act")
            if len(data) != self._B * self.spec.d * 8:
                self.close()
                raise ValueError(f"policy {self.source!r}, follower {k}: {len(data)} bytes of actions, expected "
                                 f"{self._B * self.spec.d * 8}")
            u[:, k] = np.frombuffer(data, dtype=np.float64).reshape(self._B, self.spec.d)
        return u

    def close(self) -> None:
        for conn in self._conns:
            try:
                conn.send(None)
            except OSError:
                pass
        deadline = time.monotonic() + 5.0  # for all of them together; then the rest are killed
        for p in self._procs:
            p.join(timeout=max(0.0, deadline - time.monotonic()))
        for p in self._procs:
            if p.is_alive():
                p.kill()
                p.join()
        for conn in self._conns:
            conn.close()
        self._procs, self._conns = [], []

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001 (interpreter shutdown)
            pass


__all__ = ["ANSWER_TIMEOUT", "IsolatedPolicy", "can_sandbox", "isolation", "sandbox"]
