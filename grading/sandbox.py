"""The sandbox a student's submission runs in: bubblewrap namespaces, a uid of its own, rlimits; the limits
themselves are enforced from outside by :mod:`pbm.child`.

A :class:`Jail` is one sandbox's layout.  Its files live in a private host folder (``root``, mode 700,
owned by the run's uid, in the grader's scratch folder: :mod:`grading.session`): ``root/pbm`` (the runner,
the built program), ``root/src`` (the grader's copy of the submission, :meth:`grading.admission.Snapshot.
materialise`) and ``root/work``.  With ``isolation="namespaces"`` (the default and what ``pbm grade``
requires) every start runs under Debian's ``bwrap`` in new mount, PID, IPC, UTS and network namespaces, and
sees only

- ``/usr`` read-only (``python3``'s standard library, ``g++``, ``make``) with the ``/bin``, ``/lib``,
  ``/lib64``, ``/sbin`` links, and ``/etc/alternatives`` (``cc``, ``c++``); no other ``/etc``;
- ``/pbm`` and ``/src`` (read-only); ``/work`` — a private tmpfs, its working directory, into which the
  runner copies ``/src`` before anything of the submission runs — and, for a build, ``/build``: a tmpfs of
  ``disk_mb``, never the host's disk;
- a private ``/tmp`` and ``/dev/shm`` (tmpfs of ``tmp_mb`` each), a minimal ``/dev``, its own ``/proc``;
- no network (a new namespace with only ``lo``), no other process of the machine, a read-only ``/``;
- a seccomp filter (:func:`seccomp_program`): no new user namespace, none of :data:`DENIED_SYSCALLS`;
- a control group of its own (:mod:`grading.cgroups`) where the machine has one: ``memory_mb`` and
  ``processes`` for all its processes together, not only per process.

Everything it writes lives in those tmpfs and is gone when its namespaces end.  bwrap's options and the
seccomp program reach it through memory files (``memfd``), never a pipe written before it reads: the
options of any layout fit.  Two ways to make the namespaces (:func:`backend`, probed once per process):

- ``rootful`` (the grader is root and may create namespaces): ``bwrap`` runs as root without a user
  namespace, and ``setpriv`` drops the program to the run's uid with no capabilities;
- ``userns`` (any user, where unprivileged user namespaces are allowed): ``bwrap`` itself runs as the run's
  uid, in a new user namespace in which no further one can be made (``--disable-userns``).

When neither works, ``pbm grade`` refuses (:func:`require`) unless the caller accepts ``isolation="none"``:
then the program runs directly, in ``root/work``, with only the uid, the rlimits, the control group and the
outside limits (a build then writes to the host's disk, limited per file by ``RLIMIT_FSIZE`` only).

**A uid of its own.**  When the grader is root every start gets a fresh unprivileged uid (:func:`sandbox_uid`:
2 000 000 000 + 512 · the worker's pid + a counter), so ``RLIMIT_NPROC`` is per submission (a fork bomb
cannot exhaust a quota shared with the submission beside it), every leftover process can be killed
exactly (``kill(-1)`` from that uid), and the uid owns no file outside its folder.  A uid returns to a
worker only after 511 other starts, long after a killed fork bomb's zombies are reaped (they count against
its ``RLIMIT_NPROC`` until then).  A non-root grader runs programs as itself (``RLIMIT_NPROC`` is then raised
by its current number of processes).
"""

from __future__ import annotations

import os
import resource
import shutil
import signal
import site
import sys
import tempfile
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import cache
from pathlib import Path

from pbm import child, executor
from pbm.child import Outcome, stderr_tail
from pbm.errors import PbmError

from . import cgroups, session

__all__ = ["MODES", "REVISION", "Jail", "Limits", "Outcome", "backend", "describe", "masks", "new_root",
           "remove_tree", "require", "sandbox_uid", "stderr_tail", "unavailable"]

MODES = ("namespaces", "none")
#: part of every result's fingerprint: a result graded by another sandbox is graded again on resume
REVISION = "bwrap3"  # bwrap2: the seccomp filter; bwrap3: one walk, /src, control groups, the build on tmpfs

#: first uid handed to sandboxed runs; uid = base + 512·pid + lease counter (mod 512) is unique among
#: concurrent runs, and a uid comes back to the same process only after 511 other runs
UID_BASE = 2_000_000_000
UIDS_PER_PROCESS = 512
#: the path a sandboxed program finds the system in: only /usr (merged /usr: /bin is usr/bin)
SANDBOX_PATH = "/usr/local/bin:/usr/bin:/bin"

_slot_lock = threading.Lock()
_slots: set[int] = set()
_next_slot = [0]


@dataclass(frozen=True)
class Limits:
    """Resource limits for one sandboxed run or request."""

    wall_s: float = 2.0  # wall-clock time, s (enforced by the parent)
    cpu_s: float = 2.0  # CPU time of the whole process tree, s (enforced by the parent; RLIMIT_CPU as a backstop)
    memory_mb: int = 512  # MiB: each process's address space (RLIMIT_AS) and all processes together (cgroup)
    processes: int = 32  # processes and threads: of the run's uid (RLIMIT_NPROC) and all together (cgroup)
    output_bytes: int = 8 << 20  # cap on stdout and, alike, on stderr (per request), counted as bytes arrive
    stderr_bytes: int = 64 << 10  # how much of stderr is kept (its end) for messages and logs
    file_bytes: int = 16 << 20  # largest file it may write (RLIMIT_FSIZE)
    open_files: int = 256  # RLIMIT_NOFILE
    tmp_mb: int = 64  # size of each private tmpfs (/tmp, /dev/shm, /work beyond the submission's copy), MiB
    disk_mb: int = 0  # a build's /build (a tmpfs), MiB; 0: not a build

    @property
    def sandbox_memory_bytes(self) -> int:
        """The memory of the whole sandbox (its control group): every process, and what a build keeps in its
        /build; what the other tmpfs hold counts too."""
        return (self.memory_mb + self.disk_mb) << 20

    def child(self, stdout_bytes: int | None = None) -> child.Limits:
        """The part the parent enforces (:mod:`pbm.child`)."""
        return child.Limits(wall_s=self.wall_s, cpu_s=self.cpu_s, stdout_bytes=stdout_bytes or self.output_bytes,
                            stderr_bytes=self.output_bytes, stderr_tail=self.stderr_bytes)


# -- identity -----------------------------------------------------------------------------------------------

def is_root() -> bool:
    return os.name == "posix" and os.geteuid() == 0


class _UidLease:
    """A uid reserved for one start (root only); released when its processes are gone."""

    def __init__(self) -> None:
        with _slot_lock:
            if len(_slots) >= UIDS_PER_PROCESS:
                raise RuntimeError(f"more than {UIDS_PER_PROCESS} concurrent sandboxes in one process")
            slot = _next_slot[0]
            while slot in _slots:
                slot = (slot + 1) % UIDS_PER_PROCESS
            _next_slot[0] = (slot + 1) % UIDS_PER_PROCESS
            _slots.add(slot)
        self.slot = slot
        self.uid = UID_BASE + UIDS_PER_PROCESS * (os.getpid() % 4_194_304) + slot

    def release(self, kill: bool = True) -> None:
        if kill:
            kill_uid(self.uid)
        with _slot_lock:
            _slots.discard(self.slot)


def sandbox_uid() -> _UidLease | None:
    """A fresh unprivileged uid for one start when the grader is root, else None."""
    return _UidLease() if is_root() else None


def kill_uid(uid: int) -> None:
    """SIGKILL every process of ``uid`` (a forked helper becomes that uid and calls kill(-1))."""
    pid = os.fork()
    if pid == 0:  # pragma: no cover - runs in the helper
        try:
            os.setgid(uid)
            os.setuid(uid)
            os.kill(-1, signal.SIGKILL)
        except OSError:
            pass
        finally:
            os._exit(0)
    os.waitpid(pid, 0)


def _user_process_count() -> int:
    """Processes (threads count too) of this uid, for the non-root RLIMIT_NPROC."""
    uid, n = os.getuid(), 0
    for entry in os.scandir("/proc"):
        if entry.name.isdigit():
            try:
                if entry.stat().st_uid == uid:
                    n += len(os.listdir(f"/proc/{entry.name}/task"))
            except OSError:
                continue
    return n


# -- seccomp ------------------------------------------------------------------------------------------------

CLONE_NEWUSER = 0x10000000
#: system calls no submission needs that widen the kernel's attack surface (a trimmed form of the lists
#: Flatpak and Docker deny): refused with EPERM.  New user namespaces are refused too (unshare and clone
#: with CLONE_NEWUSER; clone3, whose flags seccomp cannot read, answers ENOSYS so the C library falls back to
#: clone): in rootful mode nothing else would stop the sandbox's uid from making one and gaining
#: capabilities inside it.
DENIED_SYSCALLS = ("keyctl", "add_key", "request_key", "bpf", "userfaultfd", "perf_event_open", "io_uring_setup",
                   "io_uring_enter", "io_uring_register", "kexec_load", "kexec_file_load", "init_module",
                   "finit_module", "delete_module", "acct", "swapon", "swapoff", "reboot", "setns")


@cache
def seccomp_program() -> bytes:
    """The sandbox's seccomp filter as a BPF program (libseccomp through pyseccomp, for this machine's
    architecture), which bwrap loads just before it starts the program; a PbmError naming the remedy
    where libseccomp cannot be loaded."""
    import errno

    try:
        import pyseccomp as sc

        f = sc.SyscallFilter(sc.ALLOW)
        for name in DENIED_SYSCALLS:
            try:
                f.add_rule(sc.ERRNO(errno.EPERM), name)
            except (OSError, ValueError, RuntimeError):
                continue  # not a system call of this architecture
        clone_flags = 1 if os.uname().machine.startswith("s390") else 0  # s390's clone takes the stack first
        for name, arg in (("unshare", 0), ("clone", clone_flags)):
            f.add_rule(sc.ERRNO(errno.EPERM), name, sc.Arg(arg, sc.MASKED_EQ, CLONE_NEWUSER, CLONE_NEWUSER))
        f.add_rule(sc.ERRNO(errno.ENOSYS), "clone3")
        with tempfile.TemporaryFile() as out:
            f.export_bpf(out)
            out.seek(0)
            return out.read()
    except (ImportError, OSError, AttributeError, RuntimeError, ValueError) as exc:
        raise PbmError(f"the sandbox's seccomp filter cannot be made ({type(exc).__name__}: {exc}): install"
                       " libseccomp (apt-get install libseccomp2) and the pyseccomp package, or pass"
                       " --isolation=none to grade without isolation, accepting the risk") from None


# -- bubblewrap ---------------------------------------------------------------------------------------------

_probe_failures: list[str] = []


def _bwrap_path() -> str | None:
    """``$PBM_BWRAP`` if set (another bubblewrap binary), else Debian's ``/usr/bin/bwrap`` or one on PATH."""
    chosen = os.environ.get("PBM_BWRAP")
    for p in ([chosen] if chosen else ["/usr/bin/bwrap", shutil.which("bwrap") or ""]):
        if p and os.access(p, os.X_OK):
            return p
    return None


@cache
def backend() -> str | None:
    """``"rootful"`` or ``"userns"``: how this machine makes the sandbox's namespaces, or None (see
    :func:`unavailable` for why).  Probed once per process by starting ``/usr/bin/true`` in a sandbox."""
    if sys.platform != "linux" or _bwrap_path() is None:
        return None
    candidates = ["rootful", "userns"] if is_root() else ["userns"]
    probe_root = new_root("pbm-probe-")
    try:
        for name in candidates:
            jail = Jail(probe_root, Limits(wall_s=10, cpu_s=10), isolation="namespaces", _backend=name)
            out = jail.run(["/usr/bin/true"])
            if out.ok:
                return name
            _probe_failures.append(f"{name}: {stderr_tail(out.stderr) or out.failure()}")
        return None
    finally:
        shutil.rmtree(probe_root, ignore_errors=True)


def unavailable() -> str | None:
    """Why namespaces cannot be made here, with the remedy (one line), or None if they can."""
    if backend() is not None:
        return None
    if sys.platform != "linux":
        return "the sandbox needs Linux namespaces (bubblewrap); grade on Linux, or pass --isolation=none to accept the risk"
    if _bwrap_path() is None:
        return ("the sandbox needs bubblewrap, which is not installed: apt-get install bubblewrap (make test installs"
                " it when run as root), or pass --isolation=none to grade without isolation, accepting the risk")
    try:
        seccomp_program()
    except PbmError as exc:
        return str(exc)
    seen = "; ".join(_probe_failures)[:300]
    return (f"bubblewrap cannot create namespaces here ({seen}): run the grader as root with CAP_SYS_ADMIN, or allow"
            " unprivileged user namespaces (sysctl user.max_user_namespaces, kernel.unprivileged_userns_clone=1;"
            " in Docker: --security-opt seccomp=unconfined or --cap-add SYS_ADMIN), or pass --isolation=none to"
            " grade without isolation, accepting the risk")


def require(isolation: str) -> None:
    """Fail closed: a PbmError naming the remedy if ``isolation`` cannot be had here."""
    if isolation not in MODES:
        raise PbmError(f"unknown isolation {isolation!r} (use {' or '.join(MODES)})")
    if isolation == "namespaces":
        why = unavailable()
        if why:
            raise PbmError(why)


def describe(isolation: str) -> str:
    """What the sandbox is, in words, for results, feedback pages and the gradebook."""
    if isolation == "none":
        return ("NOT ISOLATED (--isolation=none): the submission ran without namespaces; it could read every file"
                " its uid can read and use the network")
    how = backend()
    who = "a uid of its own" if is_root() else "the grader's uid"
    whole = ("memory and processes limited for the whole sandbox (cgroup)" if cgroups.in_force("memory") and
             cgroups.in_force("pids") else "memory and processes limited per process only")
    return (f"bubblewrap namespaces ({how}): only /usr, its own files and private /tmp; no network, no other"
            f" process; {who}; a seccomp filter (no user namespace of its own); {whole}; limits enforced from"
            " outside")


@cache
def _grader_paths() -> list[str]:
    """The harness's own folders (its checkout, its virtualenv, where its packages are installed)."""
    here = Path(__file__).resolve().parent.parent
    paths = {str(here)}
    if sys.prefix != sys.base_prefix:
        paths.add(os.path.realpath(sys.prefix))
    for p in site.getsitepackages() + [site.getusersitepackages()]:
        if os.path.isdir(os.path.join(p, "grading")) or os.path.isdir(os.path.join(p, "pbm")):
            paths.add(os.path.realpath(p))
    return sorted(paths)


@cache
def _visible_roots() -> list[str]:
    roots = ["/usr"]
    if os.path.isdir("/etc/alternatives"):
        roots.append("/etc/alternatives")
    for name in ("bin", "sbin", "lib", "lib32", "lib64", "libx32"):
        p = "/" + name
        if os.path.isdir(p) and not os.path.islink(p):
            roots.append(p)
    return roots


def masks(private: Sequence[str | os.PathLike] = ()) -> list[str]:
    """The grader's paths that would be visible inside the sandbox (under /usr, say): they are covered."""
    roots = _visible_roots()
    out = []
    for p in [*_grader_paths(), *(os.path.realpath(x) for x in private)]:
        if any(p == r or p.startswith(r.rstrip("/") + "/") for r in roots) and p not in roots:
            out.append(p)
    return out


# -- the jail -----------------------------------------------------------------------------------------------

@dataclass
class Jail:
    """One sandbox's layout and how to start programs in it (see the module docstring).

    ``root`` is a host folder with ``pbm/``, ``work/`` and, when the submission's files are staged, ``src/``;
    the programs see ``/pbm`` and ``/src`` read-only, ``/work`` (a tmpfs of ``tmp_mb`` plus ``src_bytes``) and,
    for a build (``limits.disk_mb``), ``/build`` (a tmpfs of ``disk_mb``).  Paths given to :meth:`path` are
    the sandbox's; with ``isolation="none"`` they are translated to the host folder.
    """

    root: Path
    limits: Limits
    isolation: str = "namespaces"
    src_bytes: int = 0  # the size of root/src (its copy in /work needs the room)
    cwd: str = "/work"
    env: dict[str, str] = field(default_factory=dict)
    private: tuple[str, ...] = ()  # more grader paths to cover if they are visible (the rubric, --out)
    cpu_backstop_s: float | None = None  # RLIMIT_CPU (default: the CPU limit + 1 s)
    _backend: str | None = None

    def path(self, inside: str) -> str:
        """Where the program finds ``inside`` (``/work/solution.py``, ``/pbm/runner.py``)."""
        return inside if self.isolation == "namespaces" else str(self.root / inside.lstrip("/"))

    # -- starting --
    def launch(self, argv: list[str]) -> child.Launch:
        """A fresh uid (root), the bwrap command line and the rlimits for one start (a pbm.child hook)."""
        lease = sandbox_uid()
        uid = lease.uid if lease is not None else None
        if self.isolation == "none":  # a fresh working folder at every start, as a tmpfs is with namespaces
            _empty(self.root / "work")
        _give(self.root, uid)
        lim = self.limits
        env = {"PATH": SANDBOX_PATH, "HOME": self.path(self.cwd), "TMPDIR": "/tmp" if self.isolation == "namespaces"
               else self.path(self.cwd), "LANG": "C.UTF-8", "LC_ALL": "C.UTF-8", "OPENBLAS_NUM_THREADS": "1",
               "OMP_NUM_THREADS": "1", **self.env}
        extra = 0 if uid is not None else _user_process_count()
        backstop = self.cpu_backstop_s if self.cpu_backstop_s is not None else lim.cpu_s + 1.0
        fds: list[int] = []
        if self.isolation == "none":
            cmd, setuid, translate = argv, uid, None
            cwd = self.path(self.cwd)
        else:
            how = self._backend or backend()
            if how is None:
                raise PbmError(unavailable() or "no sandbox")
            fds.append(_memfd(seccomp_program()))
            opts = self._bwrap_options(how, env) + ["--seccomp", str(fds[-1])]
            fds.append(_memfd(b"\0".join(os.fsencode(o) for o in opts) + b"\0"))
            cmd = [_bwrap_path(), "--args", str(fds[-1]), "--"]
            if how == "rootful":
                cmd += ["/usr/bin/setpriv", f"--reuid={uid}", f"--regid={uid}", "--clear-groups", "--inh-caps=-all",
                        "--bounding-set=-all", "--"] if uid is not None else []
                setuid = None
            else:
                extra += 2  # bwrap's two processes run as the uid too
                setuid = uid
            cmd += argv
            cwd, translate = "/", _bwrap_status

        umask = 0o077 if self.isolation == "none" else 0o022  # bwrap's own mount points must stay traversable
        parent = os.getpid()
        executor.prctl()  # loaded here, not between fork and exec
        try:
            group = cgroups.Group(session.current().name, lim.sandbox_memory_bytes, lim.processes + cgroups.OWN_TASKS) \
                if cgroups.controllers()[0] else None
        except OSError:
            for fd in fds:
                os.close(fd)
            if lease is not None:
                lease.release()
            raise

        def preexec() -> None:  # pragma: no cover - runs between fork and exec
            if group is not None:
                group.enter()  # before it can start anything: every process it makes is in the group
            os.umask(umask)
            _limit(lim, backstop, extra)
            if setuid is not None:
                os.setgroups([])
                os.setgid(setuid)
                os.setuid(setuid)
            if self.isolation == "none":  # bwrap's --die-with-parent does it with namespaces
                executor.die_with_parent(parent, leave_ctrl_c=False)  # after the uid change, which clears it
            mem = lim.memory_mb << 20
            resource.setrlimit(resource.RLIMIT_AS, (mem, mem))

        def after_start(pid: int) -> None:
            for fd in fds:
                os.close(fd)

        def on_kill() -> None:
            if group is not None:
                group.kill()  # everything it started, whatever left the process tree
            if uid is not None and self.isolation == "none":
                kill_uid(uid)  # without a PID namespace, what left the group is found by its uid

        def after_exit() -> None:
            if group is not None:
                group.close()
            if lease is not None:
                lease.release(kill=self.isolation == "none")

        return child.Launch(argv=cmd, cwd=cwd, env=env, preexec=preexec, pass_fds=tuple(fds), after_start=after_start,
                            after_exit=after_exit, on_kill=on_kill, translate_status=translate,
                            explain=group.explain if group is not None else None)

    def _bwrap_options(self, how: str, env: dict[str, str]) -> list[str]:
        lim = self.limits
        size = str(lim.tmp_mb << 20)
        o = ["--unshare-ipc", "--unshare-pid", "--unshare-net", "--unshare-uts", "--unshare-cgroup-try"]
        if how == "userns":
            o = ["--unshare-user", *o, "--disable-userns"]
        o += ["--die-with-parent", "--new-session", "--hostname", "sandbox", "--ro-bind", "/usr", "/usr"]
        for name in ("bin", "sbin", "lib", "lib32", "lib64", "libx32"):
            p = "/" + name
            if os.path.islink(p):
                o += ["--symlink", os.readlink(p), p]
            elif os.path.isdir(p):
                o += ["--ro-bind", p, p]
        if os.path.isdir("/etc/alternatives"):
            o += ["--perms", "0755", "--dir", "/etc", "--ro-bind", "/etc/alternatives", "/etc/alternatives"]
        o += ["--proc", "/proc", "--dev", "/dev"]
        for where in ("/tmp", "/dev/shm"):
            o += ["--perms", "1777", "--size", size, "--tmpfs", where]
        o += ["--ro-bind", str(self.root / "pbm"), "/pbm"]
        if (self.root / "src").is_dir():
            o += ["--ro-bind", str(self.root / "src"), "/src"]
        o += ["--perms", "1777", "--size", str((lim.tmp_mb << 20) + self.src_bytes), "--tmpfs", "/work"]
        if lim.disk_mb:
            o += ["--perms", "1777", "--size", str(lim.disk_mb << 20), "--tmpfs", "/build"]
        for p in masks(self.private):
            o += ["--tmpfs", p] if os.path.isdir(p) else ["--ro-bind", "/dev/null", p]
        o += ["--remount-ro", "/", "--chdir", self.cwd, "--clearenv"]
        for k, v in env.items():
            o += ["--setenv", k, v]
        if how == "rootful":
            o += ["--cap-add", "CAP_SETUID", "--cap-add", "CAP_SETGID"]  # for setpriv, which drops all
        return o

    # -- running --
    def run(self, argv: list[str], stdin: bytes = b"", limits: Limits | None = None,
            stdout_bytes: int | None = None) -> Outcome:
        """Run ``argv`` once in this sandbox (a build, a probe); never raises for what it does.
        ``stdout_bytes``: another cap on stdout (a build's program comes back there)."""
        jail = self if limits is None else replace(self, limits=limits)
        return child.run(argv, stdin, jail.limits.child(stdout_bytes), launch=jail.launch)

    def persistent(self, argv: list[str], start_limits: Limits | None = None) -> child.JsonLineChild:
        """A :class:`pbm.child.JsonLineChild` started in this sandbox (a fresh uid at every start)."""
        lim = self.limits.child()
        start = (start_limits or self.limits).child()
        return child.JsonLineChild(argv, lim, start_limits=start, hello=True, launch=self.launch)


def _bwrap_status(code: int) -> int:
    """bwrap exits with 128 + n when the program was killed by signal n: give back the signal."""
    return -(code - 128) if 128 < code < 128 + 65 else code


def _limit(lim: Limits, cpu_backstop_s: float, extra_nproc: int) -> None:  # pragma: no cover - in the child
    cpu = max(1, int(cpu_backstop_s + 0.999))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    resource.setrlimit(resource.RLIMIT_CPU, (cpu, cpu + 1))
    resource.setrlimit(resource.RLIMIT_FSIZE, (lim.file_bytes, lim.file_bytes))
    resource.setrlimit(resource.RLIMIT_NOFILE, (lim.open_files, lim.open_files))
    nproc = lim.processes + extra_nproc
    hard = resource.getrlimit(resource.RLIMIT_NPROC)[1]
    if hard != resource.RLIM_INFINITY:
        nproc = min(nproc, hard)
    resource.setrlimit(resource.RLIMIT_NPROC, (nproc, nproc))


def _empty(folder: Path) -> None:
    """Remove what is in ``folder`` (links are removed, never followed: shutil.rmtree's descriptor-based walk)."""
    for entry in os.scandir(folder):
        if entry.is_dir(follow_symlinks=False):
            shutil.rmtree(entry.path, ignore_errors=True)
        else:
            os.unlink(entry.path)


def _memfd(data: bytes) -> int:
    """A memory file holding ``data``, positioned at its start (for bwrap's ``--args`` and ``--seccomp``: it
    reads them whole, so their size does not matter, as it would for a pipe written before bwrap starts)."""
    fd = os.memfd_create("pbm-bwrap", os.MFD_CLOEXEC)
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]
    os.lseek(fd, 0, os.SEEK_SET)
    return fd


def _give(root: Path, uid: int | None) -> None:
    """Hand the sandbox's folders to the run's uid: it must traverse ``root`` and, without namespaces, write
    ``work`` and ``build``.  The grader's copy in ``src`` stays the grader's (readable, not writable)."""
    if uid is None:
        return
    for d in (root, root / "pbm", root / "work", root / "build"):
        if d.is_dir():
            os.chown(d, uid, uid, follow_symlinks=False)


def new_root(prefix: str = "pbm-sub-") -> Path:
    """A fresh private folder for one sandbox (mode 700, in the grader's scratch folder), with ``pbm/``,
    ``work/`` and ``build/`` (used without namespaces)."""
    root = session.folder(prefix)
    for name in ("pbm", "work", "build"):
        (root / name).mkdir()
    return root


def remove_tree(path: Path) -> None:
    shutil.rmtree(path, ignore_errors=True)
