"""Code the project does not ship, held to decentralisation by construction: one process per follower.

A ``module:factory`` entry, and any baseline a plugin registered (``baselines.shipped`` is False
for it), acts through :class:`IsolatedPolicy`. For follower index k a process of its own imports
the factory, builds the policy and, at every step, receives follower k's rows only (one per world,
``obs[:, k:k+1]``, with the episode-start flags) and returns follower k's actions as raw float64
bytes (nothing the child sends is unpickled; an answer longer than expected is refused unread).
The policy is reset with ``PolicySpec.n_f = 1`` and with opaque per-follower seeds (never the
episode seeds): it never holds the env, the simulator, privileged values, other followers' rows,
the episode's seeds or the runner's objects, and its own ``compiled()`` kernel is never called.

Where :func:`benchmark.sandbox.unavailable` is None (Linux, root, bubblewrap, libseccomp), each
follower process runs in :mod:`benchmark.sandbox` (its own uid, namespaces, seccomp allow-list and
limits: see there what it guarantees and what it does not). Elsewhere the processes are separate but
not isolated, and every row of the run says so (:func:`isolation` is ``not isolated``).

Either way the follower gets a connection (a socketpair, the only descriptor it inherits), stdin
from /dev/null and stdout/stderr on one pipe the evaluator drains, keeping at most
:data:`OUTPUT_CAP` bytes (the tail is quoted when the follower fails). A follower that answers with
a non-finite action, a wrong size, an error or not at all is refused by name (:class:`Refused`), and
so is one that spends more than its job's budget (:meth:`IsolatedPolicy.budget`). :meth:`close`
kills the follower's whole process group (and, sandboxed, every process of its uid).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import itertools
import os
import pickle
import socket
import struct
import subprocess
import sys
import threading
import time
from multiprocessing.connection import Connection

import numpy as np

from bearing_env.policy import PolicyRefused, PolicySpec, check_episode_start, check_observation

from . import sandbox

ANSWER_TIMEOUT = 120.0  # s a follower process may take for its start and reset (a fresh interpreter importing numba
#                        and the policy on a loaded machine), and at most for one act
STEP_BUDGET = 0.005  # s per control step a job's followers get on top of ANSWER_TIMEOUT (IsolatedPolicy.budget)
OUTPUT_CAP = 64 << 10  # bytes of a follower's stdout/stderr kept (the rest is read and dropped)
READ_CHUNK = 64 << 10  # bytes of a follower's connection read at once
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


Refused = PolicyRefused  # what the harness raises: the message names the entry and the follower


def isolation() -> str:
    """``sandbox`` where :mod:`benchmark.sandbox` works on this machine, else ``not isolated: <why>``."""
    why = sandbox.unavailable()
    return "sandbox" if why is None else f"not isolated: {why}"


def opaque_seed(seed, follower: int) -> int | None:
    """The seed follower ``follower`` is reset with for a world of episode seed ``seed``: a hash, so a
    follower cannot tell which registered episode it is in from the seed (None stays None)."""
    if seed is None:
        return None
    return int.from_bytes(hashlib.sha256(f"bearing-follower:{seed}:{follower}".encode()).digest()[:8], "little") >> 1


def _serve(conn: Connection) -> None:
    """A follower process (:data:`FOLLOWER_MAIN`): trusted imports, then the sandbox's limits and
    seccomp filter, then the foreign module; answers act requests with raw action bytes."""
    try:
        init = pickle.loads(conn.recv_bytes())
        sandboxed = bool(os.environ.get("BEARING_FORMATION_SANDBOX"))
        import importlib

        import bearing_env  # noqa: F401  (trusted imports first: numba, numpy, the env)
        from baselines import make_baseline

        if sandboxed:
            sandbox.limit()
            sandbox.confine()
        for m in init["imports"]:
            importlib.import_module(m)
        policy = make_baseline(init["source"])
        spec, num_worlds = init["spec"], init["num_worlds"]
        policy.reset(spec, num_worlds, init["seed"])
        conn.send_bytes(b"ok")
        shape, rows = (num_worlds, 1, spec.d), (num_worlds, 1, spec.layout.size)
        n_obs = 8 * num_worlds * spec.layout.size
        request = bytearray(n_obs + num_worlds)  # its rows' float64 observations, then the episode-start flags
        while True:
            n = conn.recv_bytes_into(request)
            if n == 0:  # the evaluator's close
                return
            if n != len(request):
                raise ValueError(f"a request of {n} bytes, expected {len(request)}")
            obs = np.frombuffer(request, np.float64, n_obs // 8).reshape(rows).copy()
            start = np.frombuffer(request, np.bool_, num_worlds, n_obs).copy()
            u = np.ascontiguousarray(policy.act(obs, start), dtype=np.float64)
            if u.shape != shape:
                raise ValueError(f"act returned shape {u.shape}, expected {shape}")
            conn.send_bytes(u.tobytes())
    except BaseException as e:  # noqa: BLE001 (reported to the evaluator as text, the process ends)
        hint = (
            (
                " (a sandboxed follower runs as an unprivileged uid of its own: the module and its folders must be "
                "readable by others)"
            )
            if "import" in str(e) and os.environ.get("BEARING_FORMATION_SANDBOX")
            else ""
        )
        try:
            conn.send_bytes(b"error:" + f"{type(e).__name__}: {e}{hint}".encode()[:2000])
        except OSError:
            pass


class _Late(Exception):
    """A follower's answer (or room for the next request) did not come before the deadline."""


_SLOTS = itertools.count()  # follower uids of this evaluator: a new one for every follower started


class _Follower:
    """One follower process: its connection (every read and write with a deadline: a follower that
    sends half a message or stops reading cannot block the evaluator), its process and a thread
    draining its output. Messages are framed as multiprocessing.Connection frames them: the start is a
    pickle (the evaluator's own data), each act request raw bytes (the rows as float64, then the
    episode-start flags; an empty one closes), each answer raw bytes, at most ``limit`` of them."""

    def __init__(self, init: dict, sandboxed: bool, cache: str):
        mine, theirs = socket.socketpair()
        fd = theirs.fileno()
        command = [sys.executable, "-s", "-c", FOLLOWER_MAIN, str(fd)]
        self.uid = None
        if sandboxed:
            env = sandbox.follower_env(cache)
            self.uid = sandbox.follower_uid(next(_SLOTS) % sandbox.MAX_FOLLOWERS)
            argv = sandbox.launch_argv(
                self.uid, sandbox.exposed([*sys.path, sys.prefix, sys.base_prefix, ROOT, cache]), command, env
            )
        else:
            env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in [ROOT, *sys.path] if p)}
            argv = command
        self.proc = subprocess.Popen(
            argv,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            pass_fds=(fd,),
            close_fds=True,
            start_new_session=True,
            env=env,
            cwd="/",
        )
        theirs.close()
        self.sock = mine
        self._pending = b""  # bytes read past the last answer (none from a follower that keeps to the protocol)
        self.output = bytearray()
        self._drain = threading.Thread(target=self._read, daemon=True)
        self._drain.start()
        self.send(init, time.monotonic() + ANSWER_TIMEOUT)

    def send(self, obj, deadline: float) -> None:
        self.send_raw(pickle.dumps(obj), deadline)

    def send_raw(self, data: bytes, deadline: float) -> None:
        self._io(lambda: self.sock.sendall(struct.pack("!i", len(data)) + data), deadline)

    def receive(self, deadline: float, limit: int) -> bytes:
        """One answer, read before ``deadline`` (else :class:`_Late`); longer than ``limit``: refused unread
        (at most one read of :data:`READ_CHUNK` bytes of it). A whole answer usually comes in one read."""
        while len(self._pending) < 4:
            self._pending += self._read_some(deadline)
        (size,) = struct.unpack("!i", self._pending[:4])
        if not 0 <= size <= limit:
            return b"error:an answer of %d bytes (at most %d are read)" % (size, limit)
        while len(self._pending) < 4 + size:
            self._pending += self._read_some(deadline)
        answer, self._pending = bytes(self._pending[4 : 4 + size]), self._pending[4 + size :]
        return answer

    def _read_some(self, deadline: float) -> bytes:
        data = self._io(functools.partial(self.sock.recv, READ_CHUNK), deadline)
        if not data:
            raise EOFError
        return data

    def _io(self, call, deadline: float):
        left = deadline - time.monotonic()
        if left <= 0:
            raise _Late
        self.sock.settimeout(left)
        try:
            return call()
        except TimeoutError:
            raise _Late from None

    def _read(self) -> None:
        for chunk in iter(lambda: self.proc.stdout.read1(65536), b""):
            keep = OUTPUT_CAP - len(self.output)
            if keep > 0:
                self.output += chunk[:keep]

    def tail(self) -> str:
        text = bytes(self.output[-600:]).decode(errors="replace").strip()
        return f" (its output ends: {text!r})" if text else ""

    def close(self) -> None:
        try:
            self.send_raw(b"", time.monotonic() + 0.5)
        except (OSError, _Late):
            pass

    def kill(self) -> None:
        import signal

        try:
            self.proc.wait(timeout=2.0)
        except subprocess.TimeoutExpired:
            pass
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)  # its session: whatever it started outside a sandbox
        except (ProcessLookupError, PermissionError):
            pass
        self.proc.kill()
        self.proc.wait()
        if self.uid is not None:
            sandbox.kill_uid(self.uid)
        self._drain.join(timeout=2.0)
        self.proc.stdout.close()
        self.sock.close()


class IsolatedPolicy:
    """The Policy of a foreign entry, one process per follower index (see the module docstring).
    ``source`` is ``module:factory`` or a registered baseline's name; ``imports`` the plugin modules
    the follower processes import first; ``timeout`` the seconds a follower may take to answer one act;
    ``budget`` the seconds all acts of one episode may take together (default from the env's steps,
    :meth:`budget`). Has no ``compiled`` attribute, so rollouts take the step-by-step path; call
    :meth:`close` (or let it be collected) to end the processes."""

    def __init__(self, source: str, imports=(), timeout: float = ANSWER_TIMEOUT, budget: float | None = None):
        self.source, self.imports, self.timeout = source, tuple(imports), float(timeout)
        self.job_budget = budget
        self._followers: list[_Follower] = []
        self.spec: PolicySpec | None = None

    @property
    def isolation(self) -> str:
        return isolation()

    @staticmethod
    def budget(steps: int) -> float:
        """The seconds a job of ``steps`` control steps may spend in its followers' acts."""
        return ANSWER_TIMEOUT + STEP_BUDGET * steps

    def reset(self, spec: PolicySpec, num_worlds: int, seed=None) -> None:
        self.close()
        self.spec, self._B = spec, int(num_worlds)
        own = dataclasses.replace(spec, n_f=1, position_box=None)  # its own row; nothing of the others' targets
        seeds = seed if isinstance(seed, (list, tuple, np.ndarray)) else [seed] * self._B
        sandboxed = sandbox.unavailable() is None
        cache = ""
        if sandboxed:
            import numba

            cache = os.path.realpath(numba.config.CACHE_DIR or "")
        for k in range(spec.n_f):
            init = {
                "source": self.source,
                "imports": self.imports,
                "spec": own,
                "num_worlds": self._B,
                "seed": [opaque_seed(None if s is None else int(s), k) for s in seeds],
            }
            self._followers.append(_Follower(init, sandboxed, cache))
        self._spent = 0.0
        self._asked = time.monotonic()
        deadline = self._asked + max(self.timeout, ANSWER_TIMEOUT)  # all start at once; act has the shorter one
        for k in range(spec.n_f):
            self._answer(k, "reset", deadline)

    def _refuse(self, message: str):
        self.close()
        raise Refused(f"policy {self.source!r}: {message}")

    def _answer(self, k: int, what: str, deadline: float, size: int | None = None, budget: bool = False) -> bytes:
        f = self._followers[k]
        timeout = deadline - self._asked
        try:
            data = f.receive(deadline, max(size or 0, 4096) + 6)
        except _Late:
            data = None
        except (EOFError, OSError):
            data = b"error:the process ended without answering" + f.tail().encode()
        if data is None and budget:
            self._refuse(f"its followers used up the job's budget of {self.job_budget:g} s (follower {k} at {what})")
        if data is None:
            self._refuse(f"follower {k}'s process did not answer {what} within {timeout:.3g} s")
        if data.startswith(b"error:"):
            self._refuse(f"follower {k}, at {what}: {data[6:].decode(errors='replace')}")
        if size is not None and len(data) != size:
            self._refuse(f"follower {k}: {len(data)} bytes of actions, expected {size}")
        return data

    def act(self, obs: np.ndarray, episode_start: np.ndarray) -> np.ndarray:
        if self.spec is None or not self._followers:
            raise RuntimeError("call reset(spec, num_worlds) before act()")
        obs = check_observation(obs, self.spec, self._B)
        start = check_episode_start(episode_start, self._B)
        t0 = self._asked = time.monotonic()
        left = np.inf if self.job_budget is None else self.job_budget - self._spent
        deadline = t0 + min(self.timeout, left)
        flags = start.astype(np.bool_).tobytes()
        for k, f in enumerate(self._followers):
            try:
                f.send_raw(np.ascontiguousarray(obs[:, k], dtype=np.float64).tobytes() + flags, deadline)
            except (_Late, OSError):
                self._refuse(f"follower {k}'s process did not take its observation (it stopped reading)")
        u = np.empty((self._B, self.spec.n_f, self.spec.d))
        size = self._B * self.spec.d * 8
        for k in range(self.spec.n_f):
            data = self._answer(k, "act", deadline, size, budget=left < self.timeout)
            u[:, k] = np.frombuffer(data, dtype=np.float64).reshape(self._B, self.spec.d)
            if not np.isfinite(u[:, k]).all():
                self._refuse(f"follower {k} answered a non-finite action")
        self._spent += time.monotonic() - t0
        return u

    def close(self) -> None:
        for f in self._followers:
            f.close()
        for f in self._followers:
            f.kill()
        self._followers = []

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001 (interpreter shutdown)
            pass


def serve_fd(fd: int) -> None:
    """The follower process's main: every descriptor but 0-2 and its connection ``fd`` closed, then :func:`_serve`."""
    os.closerange(3, fd)
    os.closerange(fd + 1, 1 << 16)
    _serve(Connection(fd))


# a follower's command: the sandbox's private numba cache is set up before bearing_env (and numba) is imported
FOLLOWER_MAIN = (
    "import sys; from benchmark.sandbox import private_cache; private_cache(); "
    "from benchmark.harness import serve_fd; serve_fd(int(sys.argv[1]))"
)

__all__ = ["ANSWER_TIMEOUT", "IsolatedPolicy", "OUTPUT_CAP", "Refused", "STEP_BUDGET", "isolation", "opaque_seed"]
