"""Run an untrusted program (a student's submission) with limits, and say plainly how it ended.

Every run gets:

- its own subprocess in a new session (process group), killed as a group on timeout;
- a fresh working directory (the caller makes it with :func:`workspace`), a minimal environment;
- ``RLIMIT_CPU`` (soft = the CPU limit: SIGXCPU, hard one second later: SIGKILL), ``RLIMIT_AS``
  (memory), ``RLIMIT_NPROC`` (processes), ``RLIMIT_FSIZE`` (largest file), ``RLIMIT_NOFILE`` and
  ``RLIMIT_CORE = 0``;
- stdout read up to a cap (the program is killed when it prints more), stderr kept up to a cap;
- no network: a new, empty network namespace (``unshare(CLONE_NEWNET)``; as non-root
  ``CLONE_NEWUSER | CLONE_NEWNET``), where the kernel allows it (:func:`network_flags` probes once;
  from then on a run whose namespace cannot be made does not start);
- when the grader runs as root, a **unique unprivileged uid** for the run (:func:`sandbox_uid`).

Why a unique uid rather than ``nobody``: ``RLIMIT_NPROC`` counts the processes of a *user* and is
never enforced for root, so the child must change uid for the process limit to hold at all; with a
uid of its own (one per concurrent run) the limit is per submission — a fork bomb in one submission
cannot exhaust the quota of another graded beside it under a shared ``nobody`` — every leftover
process can be killed exactly (``kill(-1)`` from that uid), and the uid owns no file on the system,
so the submission cannot write the grader's outputs or anything else that is not world-writable.
As a non-root grader the child keeps the grader's uid: the limits still apply (``RLIMIT_NPROC`` then
counts all of that user's processes, so it is raised by their current number), the output directory
is never passed to it, but file permissions cannot protect the grader's files; :func:`capabilities`
reports what is in force.
"""

from __future__ import annotations

import ctypes
import errno
import os
import resource
import selectors
import shutil
import signal
import subprocess
import tempfile
import threading
import time
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

CLONE_NEWNET = 0x40000000
CLONE_NEWUSER = 0x10000000

#: first uid handed to sandboxed runs; uid = base + 512·pid + lease counter (mod 512) is unique among
#: concurrent runs, and a uid comes back to the same process only after 511 other runs, long after
#: a killed fork bomb's processes have been reaped (until then they count against its RLIMIT_NPROC)
UID_BASE = 2_000_000_000
UIDS_PER_PROCESS = 512

_libc = ctypes.CDLL(None, use_errno=True) if os.name == "posix" else None
_slot_lock = threading.Lock()
_slots: set[int] = set()
_next_slot = [0]
_probe_failure: list[str] = []


@dataclass(frozen=True)
class Limits:
    """Resource limits for one sandboxed run."""

    wall_s: float = 2.0  # wall-clock time, s
    cpu_s: float = 2.0  # CPU time, s
    memory_mb: int = 512  # address space, MiB
    processes: int = 32  # processes and threads of the sandbox's uid
    output_bytes: int = 8 << 20  # stdout cap
    stderr_bytes: int = 64 << 10  # stderr kept (the tail)
    file_bytes: int = 16 << 20  # largest file the program may write
    open_files: int = 256

    def scaled(self, n: int, startup_s: float = 1.0) -> "Limits":
        """The limits for a child answering ``n`` requests in a row (outer limits of a batch): time adds
        up; the output cap doubles (correct answers to a whole rubric are a few MiB at most)."""
        return Limits(wall_s=self.wall_s * n + startup_s, cpu_s=self.cpu_s * n + startup_s,
                      memory_mb=self.memory_mb, processes=self.processes,
                      output_bytes=self.output_bytes * 2, stderr_bytes=self.stderr_bytes,
                      file_bytes=self.file_bytes, open_files=self.open_files)


@dataclass
class Outcome:
    """How a sandboxed run ended."""

    stdout: bytes
    stderr: bytes
    returncode: int | None  # negative: killed by that signal
    wall_s: float
    cpu_s: float = 0.0
    timed_out: bool = False
    output_overflow: bool = False
    limits: Limits = field(default_factory=Limits)

    @property
    def ok(self) -> bool:
        return self.returncode == 0 and not self.timed_out and not self.output_overflow

    def failure(self) -> str | None:
        """One sentence saying why the run failed, or None if it exited normally."""
        lim = self.limits
        if self.timed_out:
            return f"timed out: no answer within the wall-clock limit of {lim.wall_s:g} s (killed)"
        if self.output_overflow:
            return f"printed more than {lim.output_bytes // 1024} KiB on stdout (the output cap; killed)"
        rc = self.returncode
        if rc is None or rc == 0:
            return None
        if rc < 0:
            sig = -rc
            if sig in (signal.SIGXCPU, signal.SIGKILL) and self.cpu_s >= lim.cpu_s - 0.05:
                return f"exceeded the CPU time limit of {lim.cpu_s:g} s (killed by {signal.Signals(sig).name})"
            name = signal.Signals(sig).name if sig in signal.Signals._value2member_map_ else f"signal {sig}"
            hint = {signal.SIGSEGV: " (crash: invalid memory access)", signal.SIGABRT: " (aborted)",
                    signal.SIGFPE: " (arithmetic exception)", signal.SIGBUS: " (bus error)"}.get(sig, "")
            if sig == signal.SIGKILL:
                hint = " (killed: out of memory or another limit)"
            return f"crashed: killed by {name}{hint}"
        tail = stderr_tail(self.stderr)
        return f"exited with status {rc}" + (f": {tail}" if tail else "")


def stderr_tail(stderr: bytes, lines: int = 1) -> str:
    """The last non-empty line(s) of stderr, decoded leniently, at most 300 characters."""
    text = stderr.decode("utf-8", "replace").strip().splitlines()
    return " | ".join(text[-lines:])[-300:] if text else ""


# -- identity and capabilities ----------------------------------------------------------------------

def is_root() -> bool:
    return os.name == "posix" and os.geteuid() == 0


class _UidLease:
    """A uid reserved for one run (root only); released when the run's processes are gone."""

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

    def release(self) -> None:
        kill_uid(self.uid)
        with _slot_lock:
            _slots.discard(self.slot)


def sandbox_uid() -> _UidLease | None:
    """A fresh unprivileged uid for one run when the grader is root, else None."""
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


@cache
def network_flags() -> int | None:
    """The unshare flags that give a child an empty network namespace here, or None if the kernel refuses
    (probed once per process with a forked child)."""
    if _libc is None:
        return None
    flags = CLONE_NEWNET if is_root() else CLONE_NEWUSER | CLONE_NEWNET
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the probe child
        os._exit(0 if _libc.unshare(flags) == 0 else min(ctypes.get_errno(), 255) or 255)
    _, status = os.waitpid(pid, 0)
    code = os.waitstatus_to_exitcode(status)
    if code == 0:
        return flags
    _probe_failure.append(os.strerror(code) if code > 0 else f"signal {-code}")
    return None


@cache
def capabilities() -> dict[str, str]:
    """What the sandbox can enforce on this machine, in words (for the docs and the feedback page)."""
    out = {"limits": "RLIMIT_CPU, RLIMIT_AS, RLIMIT_NPROC, RLIMIT_FSIZE, RLIMIT_NOFILE, RLIMIT_CORE=0"}
    out["identity"] = ("a unique unprivileged uid per run (the grader is root)" if is_root()
                       else "the grader's own uid (not root: file permissions cannot protect its files)")
    probe = run(["/bin/cat", "/proc/net/dev"], Limits(wall_s=5, cpu_s=5), cwd=tempfile.gettempdir())
    interfaces = [ln.split(":")[0].strip() for ln in probe.stdout.decode(errors="replace").splitlines()[2:]]
    if network_flags() is None:
        out["network"] = f"NOT isolated: this kernel refuses new network namespaces ({', '.join(_probe_failure)})"
    elif probe.ok and set(interfaces) <= {"lo"}:
        out["network"] = "none: a new network namespace with only a loopback device"
    else:
        out["network"] = f"unknown: the probe saw {interfaces} ({probe.failure() or 'no failure'})"
    return out


# -- the run ----------------------------------------------------------------------------------------

def _preexec(limits: Limits, uid: int | None, extra_nproc: int) -> None:  # pragma: no cover - in the child
    """Between fork and exec: namespaces, identity, then limits (the memory limit last)."""
    os.umask(0o077)
    if _libc is not None and network_flags() is not None:
        if _libc.unshare(network_flags()) != 0:
            # this machine can isolate the network (the probe did): never run without it
            err = ctypes.get_errno()
            raise OSError(err, f"could not create a network namespace ({os.strerror(err)})")
    cpu = max(1, int(limits.cpu_s + 0.999))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    resource.setrlimit(resource.RLIMIT_CPU, (cpu, cpu + 1))
    resource.setrlimit(resource.RLIMIT_FSIZE, (limits.file_bytes, limits.file_bytes))
    resource.setrlimit(resource.RLIMIT_NOFILE, (limits.open_files, limits.open_files))
    nproc = limits.processes + extra_nproc
    hard = resource.getrlimit(resource.RLIMIT_NPROC)[1]
    if hard != resource.RLIM_INFINITY:
        nproc = min(nproc, hard)
    resource.setrlimit(resource.RLIMIT_NPROC, (nproc, nproc))
    if uid is not None:
        os.setgroups([])
        os.setgid(uid)
        os.setuid(uid)
    mem = limits.memory_mb << 20
    resource.setrlimit(resource.RLIMIT_AS, (mem, mem))


def minimal_env(home: str | os.PathLike) -> dict[str, str]:
    return {"PATH": "/usr/local/bin:/usr/bin:/bin", "HOME": str(home), "LANG": "C.UTF-8", "LC_ALL": "C.UTF-8",
            "TMPDIR": str(home), "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}


def workspace(owner: _UidLease | None, prefix: str = "pbm-sub-") -> Path:
    """A fresh empty directory for one run, owned by the run's uid (mode 700)."""
    path = Path(tempfile.mkdtemp(prefix=prefix))
    if owner is not None:
        os.chown(path, owner.uid, owner.uid)
    return path


def empty(path: Path, owner: _UidLease | None) -> None:
    """Make ``path`` an empty directory owned by the run again (as fresh as a new one, cheaper)."""
    with os.scandir(path) as entries:
        for e in entries:
            if e.is_dir(follow_symlinks=False):
                shutil.rmtree(e.path, ignore_errors=True)
            else:
                try:
                    os.unlink(e.path)
                except OSError:
                    pass
    os.chmod(path, 0o700)
    if owner is not None:
        os.chown(path, owner.uid, owner.uid)


def give(path: Path, owner: _UidLease | None) -> None:
    """Hand a copied tree to the run's uid (so it can read and build in it)."""
    if owner is None:
        return
    for root, dirs, files in os.walk(path):
        os.chown(root, owner.uid, owner.uid)
        for name in files:
            os.chown(os.path.join(root, name), owner.uid, owner.uid, follow_symlinks=False)


def remove_tree(path: Path) -> None:
    shutil.rmtree(path, ignore_errors=True)


def run(argv: list[str], limits: Limits, cwd: str | os.PathLike, stdin: bytes = b"",
        owner: _UidLease | None = None, env: dict[str, str] | None = None, kill_leftovers: bool = True) -> Outcome:
    """Run ``argv`` in ``cwd`` under ``limits``; never raises for anything the program does.

    ``owner`` is the uid lease of this run (None: a fresh one when root, else the grader's uid).
    When it ends, its process group is killed, and with ``kill_leftovers`` every process of its uid
    (children that left the group); a caller running many requests under one lease may instead kill
    them once at the end (:meth:`_UidLease.release`).
    """
    lease = owner if owner is not None else sandbox_uid()
    uid = lease.uid if lease is not None else None
    extra = 0 if uid is not None else _user_process_count()
    env = env if env is not None else minimal_env(cwd)
    network_flags()  # probed here, in the parent, never between fork and exec
    t0 = time.perf_counter()
    try:
        proc = subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                cwd=cwd, env=env, close_fds=True, start_new_session=True,
                                preexec_fn=lambda: _preexec(limits, uid, extra))
    except (OSError, subprocess.SubprocessError) as exc:
        if lease is not None and owner is None:
            lease.release()
        why = "permission denied" if getattr(exc, "errno", None) == errno.EACCES else (
            getattr(exc, "strerror", None) or str(exc))
        return Outcome(b"", f"the sandbox could not start {os.path.basename(argv[0])}: {why}".encode(), 127, 0.0,
                       limits=limits)
    reaped: list = []
    try:
        out, err, timed_out, overflow = _communicate(proc, stdin, limits, t0, reaped)
        if not (timed_out or overflow):
            # its pipes are closed, but it may still be exiting (coreutils close stdout in an atexit
            # handler): let it finish within the deadline rather than kill it mid-exit
            timed_out = not _wait_exit(proc, reaped, t0 + limits.wall_s)
    finally:
        _kill_group(proc.pid)
        if uid is not None and (kill_leftovers or owner is None):
            kill_uid(uid)
    status, usage = reaped[0] if reaped else os.wait4(proc.pid, 0)[1:]
    proc.returncode = os.waitstatus_to_exitcode(status)
    if lease is not None and owner is None:
        lease.release()
    return Outcome(out, err, proc.returncode, time.perf_counter() - t0, usage.ru_utime + usage.ru_stime,
                   timed_out=timed_out, output_overflow=overflow, limits=limits)


def _wait_exit(proc: subprocess.Popen, reaped: list, deadline: float) -> bool:
    """Poll (1 ms, growing to 20 ms) until the main process exits or the deadline passes."""
    pause = 0.001
    while not _exited(proc, reaped):
        if time.perf_counter() >= deadline:
            return False
        time.sleep(pause)
        pause = min(pause * 2, 0.02)
    return True


def _kill_group(pgid: int) -> None:
    try:
        os.killpg(pgid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def _exited(proc: subprocess.Popen, reaped: list) -> bool:
    """Has the main process exited?  Reaps it with wait4 (keeping its status and CPU usage)."""
    if not reaped:
        pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid == 0:
            return False
        reaped.append((status, usage))
    return True


def _communicate(proc: subprocess.Popen, stdin: bytes, limits: Limits, t0: float,
                 reaped: list) -> tuple[bytes, bytes, bool, bool]:
    """Feed stdin, read stdout (capped) and stderr (tail) until exit, the deadline or the cap.

    Stops once the main process has exited and its pipes are drained or idle, so a background child
    that keeps a pipe open cannot hold the grader.
    """
    deadline = t0 + limits.wall_s
    sel = selectors.DefaultSelector()
    out, err = bytearray(), bytearray()
    view, sent = memoryview(stdin), 0
    for stream, kind in ((proc.stdout, "out"), (proc.stderr, "err")):
        os.set_blocking(stream.fileno(), False)
        sel.register(stream, selectors.EVENT_READ, kind)
    if stdin:
        os.set_blocking(proc.stdin.fileno(), False)
        sel.register(proc.stdin, selectors.EVENT_WRITE, "in")
    else:
        proc.stdin.close()
    timed_out = overflow = False
    exited_at: float | None = None
    try:
        while sel.get_map():
            now = time.perf_counter()
            if now >= deadline:
                timed_out = not _exited(proc, reaped)
                break
            if exited_at is None and _exited(proc, reaped):
                exited_at = now
            if exited_at is not None and now - exited_at > 0.05:
                break  # exited; whatever still holds the pipes is a leftover child
            wait = min(deadline - now, 0.05 if exited_at is not None else 0.25)
            for key, _ in sel.select(wait):
                if key.data == "in":
                    try:
                        n = os.write(key.fileobj.fileno(), view[sent:sent + 65536])
                    except (BrokenPipeError, OSError):
                        n = len(view) - sent
                    sent += n
                    if sent >= len(view):
                        sel.unregister(key.fileobj)
                        key.fileobj.close()
                    continue
                try:
                    chunk = os.read(key.fileobj.fileno(), 65536)
                except BlockingIOError:
                    continue
                if not chunk:
                    sel.unregister(key.fileobj)
                    continue
                if key.data == "out":
                    out += chunk
                    if len(out) > limits.output_bytes:
                        overflow = True
                        del out[limits.output_bytes:]
                        raise StopIteration
                else:
                    err += chunk
                    if len(err) > 2 * limits.stderr_bytes:
                        del err[: len(err) - limits.stderr_bytes]
    except StopIteration:
        pass
    finally:
        for key in list(sel.get_map().values()):
            key.fileobj.close()
        sel.close()
        for stream in (proc.stdin, proc.stdout, proc.stderr):
            if stream and not stream.closed:
                stream.close()
    return bytes(out), bytes(err[-limits.stderr_bytes:]), timed_out, overflow
