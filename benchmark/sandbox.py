"""The follower sandbox: code the project does not ship runs one follower per process, each under
bubblewrap (Debian's ``bubblewrap``), as an unprivileged uid of its own, behind a seccomp allow-list.

A follower process is started in three steps, each dropping what the next does not need:

1. **launcher** (this file run as a script, as root, stdlib only): a mount namespace of its own in
   which the trees other users must not read (:data:`HIDDEN`: ``/root``, ``/home``, ``/tmp``, ...) are
   replaced by empty tmpfs folders holding read-only binds of just the paths the follower needs (the
   interpreter, the import path, the numba cache); then it drops every group and becomes the
   follower's uid (:func:`follower_uid`: distinct per follower and per evaluator process) and execs
2. **bwrap**: new user, PID, network, IPC, UTS and cgroup namespaces (no further user namespaces),
   a new session (no controlling terminal: ``TIOCSTI`` has no target), every mount read-only but a
   private ``/tmp``, an empty ``/sys``, a ``/dev`` of :data:`DEVICES` only and a read-only ``/proc`` of
   its own PID namespace (the evaluator and the other followers have no pid there; ``/proc/sys`` and
   :data:`PROC_COUNTERS`, machine-wide counters, blanked), an empty environment but
   :func:`follower_env`, killed with its parent (the follower is PID 1 of its namespace: when it
   ends, every process it started ends with it); then
3. **the follower** (``benchmark.harness``): stdin is /dev/null, stdout and stderr are pipes the
   evaluator reads up to a cap, every descriptor but its connection is closed; trusted imports
   first, then :func:`limit` (memory, processes, CPU time, file size, no core dumps) and
   :func:`confine` (the seccomp allow-list: no file locks, no keyring, no terminal ``ioctl``, signals
   to itself only, no ``ptrace``, ``memfd_create``, mounts, namespaces, ``io_uring``, ``bpf`` or
   ``exec``; ``sysinfo`` fails), and only then the foreign module.

:func:`unavailable` says why a machine cannot sandbox (not Linux, not root, no ``bwrap``, no
libseccomp, user namespaces off); there the harness runs the followers as plain processes and every
row is labelled ``not isolated``. Not covered: timing (CPU load) as a covert channel, and reading what
any user of the machine may read (the project's sources, published results).
"""

from __future__ import annotations

import ctypes
import errno
import json
import os
import shutil
import sys

DEVICES = ("null", "zero", "full", "random", "urandom")
PROC_COUNTERS = (
    "loadavg",
    "meminfo",
    "stat",
    "vmstat",
    "zoneinfo",
    "buddyinfo",
    "slabinfo",
    "pagetypeinfo",
    "diskstats",
    "interrupts",
    "softirqs",
    "schedstat",
    "swaps",
    "locks",
    "key-users",
    "keys",
    "sysvipc",
    "pressure",
    "fs",
    "kmsg",
    "timer_list",
    "uptime",
)
HIDDEN = ("/root", "/home", "/tmp", "/var/tmp", "/run", "/mnt", "/media", "/srv")  # replaced by empty tmpfs
UID_BASE = 0x40000000  # follower uids: UID_BASE + (evaluator pid << 8) + follower index, unique while it runs
MAX_FOLLOWERS = 256


class Limits:
    """Per-follower resource limits (setrlimit), set before the foreign module is imported."""

    memory = 4 << 30  # bytes of address space (RLIMIT_AS)
    processes = 64  # processes and threads of the follower's uid (RLIMIT_NPROC)
    cpu_seconds = 3600  # CPU time (RLIMIT_CPU): a follower that spins is killed by the kernel
    file_size = 256 << 20  # bytes per file written (RLIMIT_FSIZE), in its private /tmp
    open_files = 256  # descriptors (RLIMIT_NOFILE)


def follower_uid(index: int, evaluator: int | None = None) -> int:
    """The uid follower ``index`` of the evaluator process ``evaluator`` (default this one) runs as."""
    if not 0 <= index < MAX_FOLLOWERS:
        raise ValueError(f"follower index {index} outside 0..{MAX_FOLLOWERS - 1}")
    return UID_BASE + ((os.getpid() if evaluator is None else evaluator) << 8) + index


def _libc():
    return ctypes.CDLL(None, use_errno=True)


def _check(rc: int, what: str) -> None:
    if rc != 0:
        err = ctypes.get_errno()
        raise OSError(err, f"sandbox: {what}: {os.strerror(err)}")


def _hidden_root(path: str) -> str | None:
    return next((h for h in HIDDEN if path == h or path.startswith(h + "/")), None)


def exposed(paths) -> list[str]:
    """The existing real paths among ``paths`` that lie strictly inside a :data:`HIDDEN` tree (the
    launcher binds those back, read-only; a hidden tree itself is never exposed), outermost first and
    without paths inside another of them."""
    real = sorted({os.path.realpath(p) for p in paths if p and os.path.exists(p)})
    out: list[str] = []
    for p in real:
        if _hidden_root(p) not in (None, p) and not any(p == q or p.startswith(q + "/") for q in out):
            out.append(p)
    return out


def follower_env(cache: str) -> dict[str, str]:
    """The whole environment of a follower: the import path this process has, one thread per
    library, its private /tmp as home, and where the evaluator's numba cache lies (``cache``: the
    follower copies it into its /tmp, so no one else's writes reach it)."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    path = [os.path.realpath(p) for p in [root, *sys.path] if p and os.path.isdir(p)]
    return {
        "PATH": "/usr/local/bin:/usr/bin:/bin",
        "HOME": "/tmp",
        "TMPDIR": "/tmp",
        "LANG": "C.UTF-8",
        "PYTHONPATH": os.pathsep.join(dict.fromkeys(path)),
        "PYTHONDONTWRITEBYTECODE": "1",
        "PYTHONHASHSEED": "0",
        "OMP_NUM_THREADS": "1",
        "OPENBLAS_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
        "NUMBA_NUM_THREADS": "1",
        "BEARING_FORMATION_SANDBOX": cache,
    }


def bwrap_argv(command: list[str], env: dict[str, str]) -> list[str]:
    """bubblewrap's command line around ``command`` (see the module docstring, step 2)."""
    argv = [
        shutil.which("bwrap") or "bwrap",
        "--unshare-user",
        "--unshare-pid",
        "--unshare-net",
        "--unshare-ipc",
        "--unshare-uts",
        "--unshare-cgroup-try",
        "--disable-userns",
        "--as-pid-1",
        "--die-with-parent",
        "--new-session",
        "--hostname",
        "follower",
        "--clearenv",
        "--ro-bind",
        "/",
        "/",
        "--bind",
        "/tmp",
        "/tmp",
        "--tmpfs",
        "/sys",
    ]
    argv += ["--tmpfs", "/dev"]  # a /dev of five devices: no ptmx (the pty count is machine-wide), no tty, no shm
    for dev in DEVICES:
        argv += ["--dev-bind", f"/dev/{dev}", f"/dev/{dev}"]
    argv += ["--symlink", "/proc/self/fd", "/dev/fd", "--proc", "/proc", "--tmpfs", "/proc/sys"]
    for counter in PROC_COUNTERS:  # machine-wide counters a follower could move and another read
        path = f"/proc/{counter}"
        if os.path.isdir(path) and not os.path.islink(path):
            argv += ["--tmpfs", path]
        elif os.path.isfile(path):
            argv += ["--ro-bind", "/dev/null", path]
    argv += ["--remount-ro", "/proc", "--chdir", "/tmp"]
    for k, v in env.items():
        argv += ["--setenv", k, v]
    return argv + ["--", *command]


def launch_argv(uid: int, expose: list[str], command: list[str], env: dict[str, str]) -> list[str]:
    """The whole command that starts one sandboxed follower: the launcher (as root) around bwrap."""
    spec = json.dumps({"uid": uid, "expose": expose, "argv": bwrap_argv(command, env)})
    return [sys.executable, "-I", "-S", os.path.abspath(__file__), spec]


def _launch(spec: dict) -> None:
    """Step 1 of the module docstring, then exec bwrap; runs as root in a fresh process."""
    libc = _libc()
    uid = int(spec["uid"])
    if uid < UID_BASE:
        raise SystemExit(f"sandbox: refusing uid {uid}")
    _check(libc.unshare(0x00020000), "unshare the mount namespace")  # CLONE_NEWNS
    _check(libc.mount(b"none", b"/", None, 16384 | (1 << 18), None), "private mounts")  # MS_REC | MS_PRIVATE
    trees = {}  # detached copies of the exposed paths' mounts (open_tree), attached again once their tree is hidden
    for p in spec["expose"]:
        fd = libc.syscall(ctypes.c_long(428), -100, p.encode(), ctypes.c_uint(1 | 0o2000000 | 0x8000))
        if fd < 0:  # open_tree(AT_FDCWD, p, OPEN_TREE_CLONE | OPEN_TREE_CLOEXEC | AT_RECURSIVE)
            _check(-1, f"copy the mount of {p}")
        trees[p] = (fd, os.path.isdir(p))
    for h in HIDDEN:
        if os.path.isdir(h) and not os.path.islink(h):
            mode = b"mode=1777" if h == "/tmp" else b"mode=0755"
            _check(libc.mount(b"tmpfs", h.encode(), b"tmpfs", 2 | 4, mode + b",size=256m"), f"hide {h}")  # nosuid,nodev
    for p, (fd, is_dir) in trees.items():
        if is_dir:
            os.makedirs(p, exist_ok=True)
        else:
            os.makedirs(os.path.dirname(p), exist_ok=True)
            open(p, "a").close()
        # move_mount(fd, "", AT_FDCWD, p, MOVE_MOUNT_F_EMPTY_PATH), then read-only
        _check(libc.syscall(ctypes.c_long(429), fd, b"", -100, p.encode(), ctypes.c_uint(4)), f"bind {p}")
        _check(libc.mount(None, p.encode(), None, 32 | 4096 | 1 | 16384, None), f"read-only {p}")  # remount,bind,ro
        os.close(fd)
    os.setgroups([])
    os.setresgid(uid, uid, uid)
    os.setresuid(uid, uid, uid)
    if os.getuid() != uid or os.geteuid() != uid:
        raise SystemExit("sandbox: could not become the follower's uid")
    os.execv(spec["argv"][0], spec["argv"])


# --- inside the sandbox (step 3) ------------------------------------------------------------------------------


def private_cache() -> str | None:
    """In a sandboxed follower: copy the evaluator's numba cache into the private /tmp and point
    numba at the copy (call before ``bearing_env`` is imported); returns the copy's path."""
    src = os.environ.get("BEARING_FORMATION_SANDBOX")
    if not src:
        return None
    dst = "/tmp/numba-cache"
    if os.path.isdir(src):
        shutil.copytree(src, dst, dirs_exist_ok=True)
    os.makedirs(dst, exist_ok=True)
    os.environ["NUMBA_CACHE_DIR"] = dst
    return dst


def limit(limits=Limits) -> None:
    """The follower's resource limits (hard and soft: it cannot raise them again)."""
    import resource

    for res, value in (
        (resource.RLIMIT_AS, limits.memory),
        (resource.RLIMIT_NPROC, limits.processes),
        (resource.RLIMIT_CPU, limits.cpu_seconds),
        (resource.RLIMIT_FSIZE, limits.file_size),
        (resource.RLIMIT_NOFILE, limits.open_files),
        (resource.RLIMIT_CORE, 0),
    ):
        resource.setrlimit(res, (value, value))


ALLOWED = (  # system calls a CPython + numpy + numba follower makes (strace of the shipped laws and a fresh njit)
    "read",
    "write",
    "readv",
    "writev",
    "pread64",
    "pwrite64",
    "preadv",
    "pwritev",
    "lseek",
    "close",
    "close_range",
    "open",
    "openat",
    "stat",
    "fstat",
    "lstat",
    "newfstatat",
    "statx",
    "statfs",
    "fstatfs",
    "access",
    "faccessat",
    "faccessat2",
    "readlink",
    "readlinkat",
    "getdents64",
    "getcwd",
    "chdir",
    "fchdir",
    "mkdir",
    "mkdirat",
    "rmdir",
    "unlink",
    "unlinkat",
    "rename",
    "renameat",
    "renameat2",
    "link",
    "linkat",
    "symlink",
    "symlinkat",
    "chmod",
    "fchmod",
    "fchmodat",
    "utimensat",
    "ftruncate",
    "fsync",
    "fdatasync",
    "umask",
    "dup",
    "dup2",
    "dup3",
    "pipe",
    "pipe2",
    "poll",
    "ppoll",
    "select",
    "pselect6",
    "epoll_create1",
    "epoll_ctl",
    "epoll_wait",
    "epoll_pwait",
    "eventfd2",
    "mmap",
    "munmap",
    "mprotect",
    "mremap",
    "madvise",
    "msync",
    "brk",
    "mbind",
    "get_mempolicy",
    "set_mempolicy",
    "membarrier",
    "futex",
    "set_robust_list",
    "get_robust_list",
    "set_tid_address",
    "rseq",
    "arch_prctl",
    "sched_yield",
    "sched_getaffinity",
    "sched_setaffinity",
    "sched_getparam",
    "sched_getscheduler",
    "getpriority",
    "nanosleep",
    "clock_nanosleep",
    "clock_gettime",
    "clock_getres",
    "gettimeofday",
    "time",
    "times",
    "getrusage",
    "uname",
    "getrandom",
    "getpid",
    "getppid",
    "gettid",
    "getuid",
    "geteuid",
    "getgid",
    "getegid",
    "getgroups",
    "getresuid",
    "getresgid",
    "getpgrp",
    "getpgid",
    "getsid",
    "capget",
    "rt_sigaction",
    "rt_sigprocmask",
    "rt_sigreturn",
    "rt_sigsuspend",
    "rt_sigtimedwait",
    "rt_sigpending",
    "sigaltstack",
    "restart_syscall",
    "exit",
    "exit_group",
    "wait4",
    "waitid",
    "recvfrom",
    "recvmsg",
    "sendto",
    "sendmsg",
    "shutdown",
    "getsockopt",
    "setsockopt",
    "getsockname",
    "getpeername",
    "socketpair",
)
FCNTL_ALLOWED = (0, 1, 2, 3, 4, 1030, 1032)  # F_DUPFD F_GETFD F_SETFD F_GETFL F_SETFL F_DUPFD_CLOEXEC F_GETPIPE_SZ
IOCTL_ALLOWED = (0x5401, 0x5413, 0x541B, 0x5421, 0x5451, 0x5450)  # TCGETS TIOCGWINSZ FIONREAD FIONBIO FIOCLEX FIONCLEX
PRCTL_ALLOWED = (15, 16, 3, 23, 36, 37, 40)  # PR_SET_NAME, PR_GET_NAME, PR_GET_DUMPABLE, PR_CAPBSET_READ,
#                                              PR_SET/GET_CHILD_SUBREAPER, PR_GET_TID_ADDRESS
_CLONE_NAMESPACES = 0x7E020000  # CLONE_NEWNS|NEWCGROUP|NEWUTS|NEWIPC|NEWUSER|NEWPID|NEWNET


def confine() -> None:
    """Load the seccomp allow-list (every other system call fails with EPERM; ``clone3`` with ENOSYS,
    so threads start through ``clone``, whose flags can be checked). Irreversible."""
    import socket

    import pyseccomp as sc

    me = os.getpid()
    f = sc.SyscallFilter(defaction=sc.ERRNO(errno.EPERM))
    for name in ALLOWED:
        try:
            f.add_rule(sc.ALLOW, name)
        except (RuntimeError, ValueError, OSError):  # not a system call of this architecture
            pass
    for cmd in FCNTL_ALLOWED:
        f.add_rule(sc.ALLOW, "fcntl", sc.Arg(1, sc.EQ, cmd))
    for cmd in IOCTL_ALLOWED:
        f.add_rule(sc.ALLOW, "ioctl", sc.Arg(1, sc.EQ, cmd))
    for option in PRCTL_ALLOWED:
        f.add_rule(sc.ALLOW, "prctl", sc.Arg(0, sc.EQ, option))
    for call in ("kill", "tgkill"):
        f.add_rule(sc.ALLOW, call, sc.Arg(0, sc.EQ, me))
    f.add_rule(sc.ALLOW, "prlimit64", sc.Arg(0, sc.EQ, 0))
    f.add_rule(sc.ALLOW, "socket", sc.Arg(0, sc.EQ, socket.AF_UNIX))
    f.add_rule(sc.ALLOW, "clone", sc.Arg(0, sc.MASKED_EQ, _CLONE_NAMESPACES, 0))
    f.add_rule(sc.ERRNO(errno.ENOSYS), "clone3")
    f.add_rule(sc.ERRNO(errno.ENOSYS), "sysinfo")  # free memory and the process count are machine-wide counters
    f.load()


_PROBE = (
    "import sys; sys.path[:0] = [{root!r}]; from benchmark.sandbox import confine, limit; limit(); confine(); "
    "import fcntl, os\ntry:\n    fcntl.flock(os.open('/tmp', os.O_RDONLY), fcntl.LOCK_SH)\nexcept OSError:\n"
    "    print('confined', os.getuid())"
)


def unavailable() -> str | None:
    """Why this machine cannot run :mod:`benchmark.sandbox` followers (None: it can). Starts one
    probe follower the way the harness does (about 0.2 s; cached per process)."""
    global _REASON
    if _REASON is not _UNSET:
        return _REASON
    _REASON = _probe()
    return _REASON


_UNSET = object()
_REASON: object = _UNSET


def _probe() -> str | None:
    import subprocess

    if sys.platform != "linux":
        return "not Linux"
    if os.geteuid() != 0:
        return "not root (a uid per follower needs root; run as root, e.g. in CI)"
    if shutil.which("bwrap") is None:
        return "bubblewrap (bwrap) is not installed (Debian: apt-get install bubblewrap)"
    try:
        import pyseccomp  # noqa: F401
    except (ImportError, OSError) as e:
        return f"pyseccomp or libseccomp is missing ({e})"
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = follower_env("")
    argv = launch_argv(
        follower_uid(MAX_FOLLOWERS - 1),
        exposed([sys.prefix, sys.base_prefix, root]),
        [sys.executable, "-I", "-c", _PROBE.format(root=root)],
        env,
    )
    try:
        r = subprocess.run(
            argv, stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=60, start_new_session=True
        )
    except (OSError, subprocess.TimeoutExpired) as e:
        return f"the probe follower did not start ({e})"
    if r.returncode != 0 or not r.stdout.startswith("confined"):
        return "the probe follower failed: " + (r.stderr.strip().splitlines() or ["no output"])[-1][:300]
    return None


def kill_uid(uid: int) -> int:
    """SIGKILL every process running as ``uid`` (what a follower may have left behind); returns how many."""
    import signal

    n = 0
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            if os.stat(f"/proc/{pid}").st_uid == uid:
                os.kill(int(pid), signal.SIGKILL)
                n += 1
        except (OSError, ProcessLookupError):
            pass
    return n


if __name__ == "__main__":  # the launcher: python -I -S sandbox.py SPEC
    _launch(json.loads(sys.argv[1]))

__all__ = [
    "ALLOWED",
    "HIDDEN",
    "Limits",
    "bwrap_argv",
    "confine",
    "exposed",
    "follower_env",
    "follower_uid",
    "kill_uid",
    "launch_argv",
    "limit",
    "private_cache",
    "unavailable",
]
