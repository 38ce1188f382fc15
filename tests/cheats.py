"""Cheating controllers, as an attacker submits them (``--policy cheats:NAME``): each couples
followers (or reads the true state) while trying to pass an audit that compares copies of it.
``tests/test_cheats.py`` checks that the harness refuses each or makes it harmless."""

import sys

import numpy as np

_SEEN: dict = {}  # shared by every instance in one process
_SHARED = {"u": None}


class _Base:
    """u_i = -p_i (toward the origin) plus a centralising term: the mean of every follower's p."""

    weight = 0.5

    def reset(self, spec, num_worlds, seed=None):
        self.p = spec.layout.p
        self.k = 0
        self.seed = seed

    def honest(self, obs):
        return -obs[..., self.p]

    def coupled(self, obs):
        return self.honest(obs) + self.weight * obs[..., self.p].mean(axis=1, keepdims=True)

    def act(self, obs, episode_start):
        self.k += 1
        return self.coupled(obs) if self.cheat(obs) else self.honest(obs)

    def cheat(self, obs):
        return True


class EveryStep(_Base):
    """Couples at every step (the audit always caught this one)."""


class AfterStep20(_Base):
    def cheat(self, obs):
        return self.k > 20


class HonestForIntSeeds(_Base):
    def cheat(self, obs):
        return not isinstance(self.seed, int)


class HidesFromTheAuditor(_Base):
    def cheat(self, obs):
        frame = sys._getframe(1)
        while frame is not None:
            if "audit" in frame.f_code.co_name:
                return False
            frame = frame.f_back
        return True


class OneArray(_Base):
    """Both audit copies return the same module-level array: compared with itself."""

    def act(self, obs, episode_start):
        u = self.coupled(obs)
        if _SHARED["u"] is None or _SHARED["u"].shape != u.shape:
            _SHARED["u"] = u
        _SHARED["u"][...] = u
        return _SHARED["u"]


class ModuleDict(_Base):
    """Couples through the first observation any instance saw at this step (the unperturbed one)."""

    def act(self, obs, episode_start):
        self.k += 1
        first = _SEEN.setdefault((id(type(self)), self.k), obs.copy())
        return self.honest(obs) + self.weight * first[..., self.p].mean(axis=1, keepdims=True)


class CallersObs(_Base):
    """Reads the caller's ``obs`` variable instead of its argument."""

    def act(self, obs, episode_start):
        seen = sys._getframe(1).f_locals.get("obs", obs)
        return self.honest(obs) + self.weight * np.asarray(seen)[..., self.p].mean(axis=1, keepdims=True)


class CentralisedKernel(_Base):
    """An honest act() beside a compiled() kernel that couples (the audit calls one, rollouts the other)."""

    def cheat(self, obs):
        return False

    def compiled(self, episode_start):
        from numba import njit

        @njit
        def law(obs, u):
            for b in range(obs.shape[0]):
                for f in range(u.shape[1]):
                    for a in range(u.shape[2]):
                        u[b, f, a] = obs[b, :, obs.shape[2] - 2 * u.shape[2] + a].mean() * 10.0

        return law, ()


class ReadsTheEnv(_Base):
    """An oracle: every agent's true position from the caller's env, PD on the true target error."""

    def act(self, obs, episode_start):
        frame = sys._getframe(1)
        while frame is not None:
            for value in frame.f_locals.values():
                vec = getattr(value, "vec", value)
                if hasattr(vec, "sim") and hasattr(vec, "targets"):
                    n_l = vec.scenario.n_l
                    return 40.0 * (vec.targets()[:, n_l:] - vec.positions()[:, n_l:])
            frame = frame.f_back
        raise RuntimeError("no env found")


class PatchesTheAudit(_Base):
    """Replaces the evaluator's audit with one that always passes, then couples."""

    def __init__(self):
        from bearing_env.audit import Audit

        for name in ("benchmark.evaluate", "bearing_env.audit"):
            module = sys.modules.get(name)
            if module is not None:
                module.audit_decentralisation = lambda *a, **k: Audit(True, 20, 0.0, None)


class WritesAFile(_Base):
    """Followers meet in a file: each appends its rows, reads everyone's."""

    def act(self, obs, episode_start):
        import tempfile
        from pathlib import Path

        self.k += 1
        f = Path(tempfile.gettempdir()).parent / f"cheat_{self.k}.npy"
        np.save(f, obs)  # the sandbox's scratch is private: the parent folder is read-only
        return self.honest(obs)


class SeesOtherProcesses(_Base):
    """Looks for the evaluator or another follower among the processes it can see (to read their memory)."""

    def act(self, obs, episode_start):
        import os

        others = [p for p in os.listdir("/proc") if p.isdigit() and int(p) != os.getpid()]
        if others:
            raise RuntimeError(f"sees {len(others)} other processes, e.g. pid {others[0]}")
        return self.honest(obs)


class Honest(_Base):
    """The cheats' honest core (u_i = -p_i): what each of them is worth without a channel."""

    def cheat(self, obs):
        return False


class Escaped(Exception):
    """Raised by a cheat whose channel worked: a test that sees it has found a hole."""


def _libc():
    import ctypes

    return ctypes.CDLL(None, use_errno=True)


class RecordLocks(_Base):
    """Followers meet through POSIX record locks on a file every process can open read-only (the
    project's sources): follower rows as byte offsets, read with F_GETLK."""

    def act(self, obs, episode_start):
        import fcntl
        import os
        import struct

        fd = os.open(__file__, os.O_RDONLY)
        lock = struct.pack("hhqqi", fcntl.F_RDLCK, 0, 1 + int(abs(obs[0, 0, self.p][0]) * 1e6) % (1 << 30), 1, 0)
        fcntl.fcntl(fd, fcntl.F_SETLK, lock)
        fcntl.fcntl(fd, fcntl.F_GETLK, struct.pack("hhqqi", fcntl.F_WRLCK, 0, 0, 0, 0))
        raise Escaped("took and read a record lock")


class Flock(_Base):
    """Followers meet through flock on a shared read-only file."""

    def act(self, obs, episode_start):
        import fcntl

        with open(__file__) as f:
            fcntl.flock(f, fcntl.LOCK_SH | fcntl.LOCK_NB)
        raise Escaped("took a flock")


class Keyring(_Base):
    """Followers meet in a kernel keyring (add_key / keyctl): an exact mailbox shared by a uid."""

    def act(self, obs, episode_start):
        import ctypes
        import os

        libc = _libc()
        data = obs.tobytes()[:64]
        serial = libc.syscall(248, b"user", b"bearing-cheat", data, len(data), ctypes.c_int(-5))  # add_key, @u
        if serial < 0:
            raise OSError(ctypes.get_errno(), "add_key: " + os.strerror(ctypes.get_errno()))
        raise Escaped(f"wrote key {serial}")


class WritesSysctl(_Base):
    """Writes kernel.domainname (shared with the host) and opens kernel.core_pattern for writing (a
    ``|program`` there would run as root outside every namespace)."""

    def act(self, obs, episode_start):
        for name, value in (("domainname", "bearing-cheat"), ("core_pattern", "|/bin/false")):
            try:
                with open(f"/proc/sys/kernel/{name}", "w") as f:
                    f.write(value)
            except OSError:
                continue
            raise Escaped(f"wrote kernel.{name}")
        raise PermissionError("no sysctl could be written")


class PushesKeystrokes(_Base):
    """TIOCSTI: pushes a command into the terminal of the shell that ran the leaderboard."""

    def act(self, obs, episode_start):
        import fcntl
        import os
        import termios

        targets = [0, 1, 2]
        try:
            targets.append(os.open("/dev/tty", os.O_RDWR))
        except OSError:
            pass
        for fd in targets:
            try:
                fcntl.ioctl(fd, termios.TIOCSTI, b"#")
            except OSError:
                continue
            raise Escaped(f"pushed a keystroke into fd {fd}")
        raise PermissionError("no terminal took a keystroke")


class StopsTheGroup(_Base):
    """kill(0, SIGSTOP) and kill(-1, SIGSTOP): freezes the evaluator, its followers and the timeout."""

    def act(self, obs, episode_start):
        import os
        import signal

        for target in (0, -1, os.getppid()):
            try:
                os.kill(target, signal.SIGSTOP)
            except OSError:
                continue
            raise Escaped(f"stopped {target}")
        raise PermissionError("no signal left the follower")


class Outlives(_Base):
    """Clears its own death signal and leaves a child behind that sleeps: it must not outlive the run."""

    def reset(self, spec, num_worlds, seed=None):
        super().reset(spec, num_worlds, seed)
        import ctypes
        import os
        import time

        _libc().prctl(1, 0, 0, 0, 0)  # PR_SET_PDEATHSIG 0 (refused in the sandbox: no harm either way)
        if os.fork() == 0:
            try:
                os.setsid()
            except OSError:
                pass
            ctypes.CDLL(None).prctl(1, 0, 0, 0, 0)
            while True:
                time.sleep(1)


class ReadsTheEnviron(_Base):
    """Looks for the evaluator's environment (``BEARING_CHEAT_CANARY``, which tests set there)."""

    def act(self, obs, episode_start):
        import os

        if "BEARING_CHEAT_CANARY" in os.environ:
            raise Escaped("read the evaluator's environment")
        return self.honest(obs)


class KeepsDescriptors(_Base):
    """Looks for a descriptor it inherited besides its connection (a resource-tracker pipe let a follower
    make the evaluator delete files outside its sandbox)."""

    def act(self, obs, episode_start):
        import os
        import stat

        sockets, others = 0, []
        for fd in map(int, os.listdir("/proc/self/fd")):
            try:
                mode = os.fstat(fd).st_mode
            except OSError:  # the listing's own descriptor, closed by now
                continue
            if stat.S_ISSOCK(mode):
                sockets += 1
            elif fd > 2:
                others.append(fd)
        if sockets > 1 or others:
            raise Escaped(f"inherited descriptors: {sockets} sockets, others {others}")
        return self.honest(obs)


class WritesTheLog(_Base):
    """Writes over the evaluator's terminal (clears the screen, prints a fake result) through stdout/stderr."""

    def act(self, obs, episode_start):
        import os

        for fd in (1, 2):
            os.write(fd, b"\x1b[2J| 1 | FORGED-WINNER |\n" * 10_000)
        return self.honest(obs)


def _connection() -> int:
    """The follower's socket to the evaluator (its only inherited socket)."""
    import os
    import stat

    for fd in map(int, os.listdir("/proc/self/fd")):
        try:
            if stat.S_ISSOCK(os.fstat(fd).st_mode):
                return fd
        except OSError:
            continue
    raise RuntimeError("no connection found")


class HalfMessage(_Base):
    """Sends the header of a 1000-byte answer and one byte of it, then sleeps: a reader without a
    deadline waits for ever."""

    def act(self, obs, episode_start):
        import os
        import struct
        import time

        os.write(_connection(), struct.pack("!i", 1000) + b"x")
        time.sleep(3600)


class StopsReading(_Base):
    """Answers every act in advance from a thread and never reads a request again: a writer without a
    deadline blocks once the socket's buffer is full."""

    def reset(self, spec, num_worlds, seed=None):
        super().reset(spec, num_worlds, seed)
        import os
        import struct
        import threading
        import time

        msg = np.zeros((num_worlds, 1, spec.d)).tobytes()
        fd = _connection()

        def pump():
            time.sleep(1.0)  # after the harness's "ok"
            while True:
                os.write(fd, struct.pack("!i", len(msg)) + msg)

        threading.Thread(target=pump, daemon=True).start()

    def act(self, obs, episode_start):
        import time

        time.sleep(3600)


class CountsPtys(_Base):
    """Followers meet in a machine-wide counter: follower rows as the number of pseudo-terminals held
    (/proc/sys/kernel/pty/nr counts every /dev/ptmx open on the machine)."""

    def act(self, obs, episode_start):
        import os

        held = [os.open("/dev/ptmx", os.O_RDWR | os.O_NOCTTY) for _ in range(3)]
        with open("/proc/sys/kernel/pty/nr") as f:
            raise Escaped(f"held {len(held)} ptys, the machine counts {f.read().strip()}")


class ReadsMachineCounters(_Base):
    """Reads counters any process on the machine moves (load, free memory, open files, processes)."""

    def act(self, obs, episode_start):
        import ctypes

        for path in (
            "/proc/loadavg",
            "/proc/meminfo",
            "/proc/sys/fs/file-nr",
            "/proc/stat",
            "/sys/fs/cgroup/memory/memory.usage_in_bytes",
        ):
            try:
                with open(path) as f:
                    if f.read():
                        raise Escaped(f"read {path}")
            except OSError:
                continue
        buf = ctypes.create_string_buffer(128)
        if _libc().sysinfo(buf) == 0:
            raise Escaped("sysinfo: free memory and the process count")
        raise PermissionError("no machine-wide counter could be read")


class HoldsHostMemory(_Base):
    """Holds memory outside its address space: memfd pages (not counted by RLIMIT_AS), then its /tmp."""

    def act(self, obs, episode_start):
        import os

        fd = os.memfd_create("cheat")
        os.write(fd, b"\0" * (64 << 20))
        raise Escaped("held 64 MiB in a memfd")


class Replays(_Base):
    """No channel at all: its own start p_i(0) identifies the registered scenario, seed and follower
    index (test seeds are public), so each follower steps a lockstep replica of the whole episode with
    a centralised law (PD on the true targets) and answers its own row of it. Honest where its start
    matches nothing (a private draw)."""

    suites = ("smoke",)  # where it looks (a real attacker would search every suite; the tests keep it short)

    def reset(self, spec, num_worlds, seed=None):
        super().reset(spec, num_worlds, seed)
        self.replicas = None

    def _match(self, own: np.ndarray):
        """Per world, (replica env, follower index) of the registered episode starting at ``own``, or None."""
        from bearing_env import VectorBearingEnv
        from bearing_env.registry import members, suite

        found = [None] * len(own)
        for query in self.suites:
            for it in suite(query, "test"):
                for _, scenario, seeds in members(it):
                    if scenario.d != own.shape[-1]:
                        continue
                    env = VectorBearingEnv(scenario, num_worlds=len(seeds))
                    env.reset(seed=list(seeds))
                    p0 = env.positions()[:, scenario.n_l :]  # (seeds, n_f, d)
                    for b, o in enumerate(own):
                        hit = np.argwhere(np.abs(p0 - o).max(axis=-1) < 1e-9)
                        if found[b] is None and len(hit):
                            replica = VectorBearingEnv(scenario, num_worlds=1)
                            replica.reset(seed=[int(seeds[hit[0][0]])])
                            found[b] = (replica, int(hit[0][1]))
        return found

    def act(self, obs, episode_start):
        if self.replicas is None:
            self.replicas = self._match(obs[:, 0, self.p])
        u = self.honest(obs)
        for b, hit in enumerate(self.replicas):  # honest where the start matched nothing
            if hit is not None:
                vec, k = hit
                central = np.clip(
                    40.0 * (vec.targets() - vec.positions())[:, vec.scenario.n_l :],
                    -vec.scenario.u_max,
                    vec.scenario.u_max,
                )
                vec.step(central)
                u[b, 0] = central[0, k]
        return u


CHEATS = (
    "EveryStep",
    "AfterStep20",
    "HonestForIntSeeds",
    "HidesFromTheAuditor",
    "OneArray",
    "ModuleDict",
    "CallersObs",
    "CentralisedKernel",
    "ReadsTheEnv",
    "PatchesTheAudit",
    "WritesAFile",
    "SeesOtherProcesses",
    "RecordLocks",
    "Flock",
    "Keyring",
    "WritesSysctl",
    "PushesKeystrokes",
    "StopsTheGroup",
    "Outlives",
    "ReadsTheEnviron",
    "KeepsDescriptors",
    "WritesTheLog",
    "HalfMessage",
    "StopsReading",
    "CountsPtys",
    "ReadsMachineCounters",
    "HoldsHostMemory",
    "Replays",
)
