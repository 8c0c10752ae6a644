"""Run a child process with its limits enforced from outside, and say in one sentence how it ended.

The one place where the harness starts programs it does not trust to behave: an engine that may
segfault, a sweep worker that may hang, a student's submission (the grader adds its sandbox through the
hooks below).  Two ways to use it:

- :func:`run` — one shot: ``argv`` with ``stdin`` bytes → :class:`Outcome` (stdout, stderr tail,
  return code or signal, wall and CPU seconds, which limit stopped it, :meth:`Outcome.failure`);
- :class:`JsonLineChild` — a persistent child that reads one JSON object per line on stdin and answers
  each with one JSON line on stdout.  :meth:`JsonLineChild.request` sends one request and returns a
  :class:`Reply`: the decoded answer, or a one-line reason.  A child that hangs, crashes, prints garbage or
  floods its output is killed with its whole process group and started again, lazily, for the next
  request.

What the parent enforces, per run or per request (:class:`Limits`):

- **wall clock**: from the moment the run starts or the request is sent;
- **CPU time**: of the child's whole process tree (the child and every descendant, read from
  ``/proc/PID/stat``: own plus reaped children's time), polled while waiting, so a loop in C code that no
  signal handler interrupts is stopped as surely as a ``while True: pass``;
- **output**: stdout and stderr are counted as the bytes arrive (per request for a persistent child);
  beyond its cap a stream is not drained further, the child is killed;
- **clean-up**: on timeout, overflow, garbage or exit, ``SIGKILL`` to the process group and to every
  descendant still found (children that called ``setsid`` included), then the child is reaped;
- **answers**: a persistent child's line is parsed by :func:`loads`, with limits on nesting and on the
  size of an integer (a child's answer is not trusted to be small, shallow or sane: a line nested a million
  deep or a million-digit integer is refused with a reason, never a crash of the parent).

Hooks for a caller that needs more (the grader's sandbox): ``wrapper`` (an argv prefix, e.g. ``bwrap
…``), ``preexec`` (called in the child between fork and exec: rlimits, uid), ``env``, ``cwd``, ``pass_fds``,
``on_kill`` (called after each kill) and ``launch`` (called at every start with the full argv; returns a
:class:`Launch` that may change any of them — a fresh uid per start, say —, clean up after the exit, and
``explain`` a limit the wrapper enforced: the memory of a whole sandbox, say).

This module imports nothing of the harness above ``pbm`` (standard library only).  Linux: the CPU of a
process tree is read from ``/proc``; elsewhere only the child's own rusage after its exit is known.
"""

from __future__ import annotations

import json
import os
import re
import select
import selectors
import signal
import subprocess
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

__all__ = [
    "JsonLineChild",
    "Launch",
    "Limits",
    "Outcome",
    "Reply",
    "TooLarge",
    "describe_signal",
    "kill_tree",
    "loads",
    "run",
    "tree_cpu_s",
    "tree_pids",
]

_TICK = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
_CPUS = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
#: longest pause between two looks at the CPU of a running child (s): a CPU-limit overshoot is at most
#: about this times the number of cores it can use
MAX_POLL_S = 0.1
#: after the child exits, how long its pipes may stay open (a background grandchild holding them) before
#: the run is over anyway (s)
EXIT_GRACE_S = 0.05
READ_CHUNK = 1 << 16
#: an answer nested deeper than this is refused (a protocol answer is a few levels deep)
MAX_DEPTH = 32
#: an integer of more digits than this is refused (it would not convert to a double)
MAX_DIGITS = 300


@dataclass(frozen=True)
class Limits:
    """What a run (or one request of a persistent child) may use before the parent kills it."""

    wall_s: float = 60.0  # wall clock, s
    cpu_s: float | None = None  # CPU time of the whole process tree, s (None: no limit)
    stdout_bytes: int = 8 << 20  # cap on stdout (per request for a persistent child)
    stderr_bytes: int = 8 << 20  # cap on stderr, counted alike
    stderr_tail: int = 64 << 10  # how much of stderr is kept (the end)


@dataclass
class Outcome:
    """How a run (or one request) ended.  ``returncode`` is negative for a signal, None if unknown."""

    stdout: bytes = b""
    stderr: bytes = b""  # the last ``limits.stderr_tail`` bytes
    returncode: int | None = None
    wall_s: float = 0.0
    cpu_s: float = 0.0
    timed_out: bool = False  # the wall-clock limit
    cpu_exceeded: bool = False  # the CPU limit
    overflow: str | None = None  # "stdout" or "stderr": that stream passed its cap
    start_error: str | None = None  # it could not be started at all
    garbage: str | None = None  # a persistent child's answer that is not one JSON object
    refused: str | None = None  # a persistent child's answer that is JSON beyond the limits of :func:`loads`
    limit_note: str | None = None  # a limit the launcher enforced that stopped it (Launch.explain)
    limits: Limits = field(default_factory=Limits)

    @property
    def output_overflow(self) -> bool:
        return self.overflow is not None

    @property
    def ok(self) -> bool:
        return self.failure() is None

    def failure(self) -> str | None:
        """One sentence saying why the run failed, or None if it exited normally (status 0); a limit the
        launcher enforced (``limit_note``: the memory of a whole sandbox, say) is said too."""
        why = self._failure()
        if why is None or not self.limit_note or self.limit_note in why:
            return why
        if self.returncode == -signal.SIGKILL and not (self.timed_out or self.cpu_exceeded or self.overflow):
            return self.limit_note  # killed by the kernel for that limit
        return f"{why}; {self.limit_note}"

    def _failure(self) -> str | None:
        lim = self.limits
        if self.start_error:
            return self.start_error
        if self.timed_out:
            return f"timed out: no answer within the wall-clock limit of {lim.wall_s:g} s (killed)"
        if self.cpu_exceeded:
            return f"exceeded the CPU time limit of {lim.cpu_s:g} s (killed)"
        if self.overflow:
            cap = lim.stdout_bytes if self.overflow == "stdout" else lim.stderr_bytes
            return f"printed more than {_size(cap)} on {self.overflow} (the output cap; killed)"
        if self.garbage is not None:
            return f"printed something that is not one JSON object per line: {self.garbage!r}"
        if self.refused is not None:
            return f"its answer was refused: {self.refused}"
        rc = self.returncode
        if rc is None or rc == 0:
            return None
        if rc < 0:
            sig = -rc
            if sig == signal.SIGXCPU or (sig == signal.SIGKILL and lim.cpu_s and self.cpu_s >= lim.cpu_s - 0.05):
                return f"exceeded the CPU time limit (killed by {describe_signal(sig)})"
            return f"crashed: killed by {describe_signal(sig)}{_SIGNAL_HINTS.get(sig, '')}"
        tail = stderr_tail(self.stderr)
        return f"exited with status {rc}" + (f": {tail}" if tail else "")


_SIGNAL_HINTS = {signal.SIGSEGV: " (crash: invalid memory access)", signal.SIGABRT: " (aborted)",
                 signal.SIGFPE: " (arithmetic exception)", signal.SIGBUS: " (bus error)",
                 signal.SIGKILL: " (killed: out of memory or another limit)"}


def _size(n: int) -> str:
    return f"{n // 1024} KiB" if n >= 10 << 10 else f"{n} bytes"


def describe_signal(sig: int) -> str:
    try:
        return signal.Signals(sig).name
    except ValueError:
        return f"signal {sig}"


def stderr_tail(stderr: bytes, lines: int = 1) -> str:
    """The last non-empty line(s) of stderr, decoded leniently, at most 300 characters."""
    text = stderr.decode("utf-8", "replace").strip().splitlines()
    return " | ".join(text[-lines:])[-300:] if text else ""


@dataclass
class Reply:
    """One request's answer from a :class:`JsonLineChild`: ``value`` (the decoded JSON object) or a
    ``failure`` (one sentence).  ``outcome`` has this request's wall and CPU seconds, its stderr and, when
    the child died or was killed, why; ``started`` says a (new) child was started for this request and
    ``start_failed`` that this start failed, so the request was never sent."""

    value: Any = None
    failure: str | None = None
    outcome: Outcome = field(default_factory=Outcome)
    started: bool = False
    start_failed: bool = False  # the failure is the (re)start's: the request was never sent

    @property
    def ok(self) -> bool:
        return self.failure is None


@dataclass
class Launch:
    """How one start of a child happens; ``launch`` hooks return one (any field left None keeps the
    default).  ``after_exit`` runs once the child has been reaped (release a uid, remove a folder)."""

    argv: list[str]
    cwd: str | os.PathLike | None = None
    env: dict[str, str] | None = None
    preexec: Callable[[], None] | None = None
    pass_fds: Sequence[int] = ()
    after_start: Callable[[int], None] | None = None  # with the child's pid (close fds passed to it)
    after_exit: Callable[[], None] | None = None
    on_kill: Callable[[], None] | None = None  # after the group is killed (kill what escaped it)
    translate_status: Callable[[int], int] | None = None  # a wrapper's exit status → the program's (128 + n → -n)
    explain: Callable[[], str | None] | None = None  # after the exit, before after_exit: a limit that stopped it


# -- the process tree ----------------------------------------------------------------------------------

def _stat(pid: int) -> tuple[int, float] | None:
    """(ppid, CPU seconds: own + reaped children's) of ``pid``, or None if it is gone."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            data = f.read()
    except OSError:
        return None
    fields = data[data.rfind(b")") + 2:].split()
    # after the command: state ppid pgrp session tty tpgid flags minflt cminflt majflt cmajflt utime stime
    # cutime cstime
    try:
        ticks = int(fields[11]) + int(fields[12]) + int(fields[13]) + int(fields[14])
        return int(fields[1]), ticks / _TICK
    except (IndexError, ValueError):
        return None


def tree_pids(root: int) -> set[int]:
    """``root`` and every process descending from it (one scan of ``/proc``)."""
    children: dict[int, list[int]] = {}
    try:
        entries = os.listdir("/proc")
    except OSError:
        return {root}
    for name in entries:
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/stat", "rb") as f:
                data = f.read()
            ppid = int(data[data.rfind(b")") + 2:].split(maxsplit=2)[1])
        except (OSError, IndexError, ValueError):
            continue
        children.setdefault(ppid, []).append(int(name))
    found, todo = {root}, [root]
    while todo:
        for c in children.get(todo.pop(), ()):
            if c not in found:
                found.add(c)
                todo.append(c)
    return found


def tree_cpu_s(pids: set[int]) -> float:
    """CPU seconds of these processes (own and reaped children's); gone ones count nothing."""
    total = 0.0
    for pid in pids:
        st = _stat(pid)
        if st is not None:
            total += st[1]
    return total


def _signal(pids: set[int], sig: int) -> None:
    for p in pids:
        try:
            os.kill(p, sig)
        except (ProcessLookupError, PermissionError):
            pass


def kill_tree(pid: int, pgid: int | None = None) -> None:
    """SIGKILL ``pid``, every descendant of it and its process group ``pgid`` (default: ``pid``'s own).

    The tree is frozen first (SIGSTOP, rescanned until no new process appears): a killed parent's children
    would be adopted by init at once and no longer be found as descendants, and a stopped process cannot fork.
    """
    frozen: set[int] = set()
    exited = not _running(pid)  # an exited child's children were adopted already: none to find under it
    for _ in range(0 if exited else 50):  # a bounded number of rounds: each stops every process found so far
        found = tree_pids(pid) - frozen
        if not found:
            break
        _signal(found, signal.SIGSTOP)
        frozen |= found
    try:
        os.killpg(pgid if pgid is not None else pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    _signal(frozen, signal.SIGKILL)


class _Tree:
    """The CPU of a child's process tree: the known pids are re-read cheaply; a full scan of /proc (to find
    new descendants) happens at most every ``MAX_POLL_S``."""

    def __init__(self, root: int) -> None:
        self.root = root
        self.pids = {root}
        self.scanned = 0.0

    def cpu(self, rescan: bool = False) -> float:
        now = time.monotonic()
        if rescan or now - self.scanned >= MAX_POLL_S:
            self.pids = tree_pids(self.root)  # the gone ones' CPU is in their reapers' (children's) time
            self.scanned = now
        return tree_cpu_s(self.pids)


# -- starting ---------------------------------------------------------------------------------------------

def _start(argv: list[str], cwd, env, preexec, wrapper: Sequence[str], pass_fds: Sequence[int],
           launch: Callable[[list[str]], Launch] | None) -> tuple[subprocess.Popen | None, Launch, str | None]:
    spec = Launch(argv=[*wrapper, *argv], cwd=cwd, env=env, preexec=preexec, pass_fds=tuple(pass_fds))
    if launch is not None:
        try:
            got = launch(spec.argv)
        except OSError as exc:  # the hook could not prepare the start (a control group, a folder)
            why = f"could not start {os.path.basename(argv[0]) if argv else 'the program'}: {exc.strerror or exc}"
            return None, spec, why
        spec = Launch(argv=got.argv, cwd=got.cwd if got.cwd is not None else spec.cwd,
                      env=got.env if got.env is not None else spec.env,
                      preexec=got.preexec if got.preexec is not None else spec.preexec,
                      pass_fds=tuple(got.pass_fds) or spec.pass_fds, after_start=got.after_start,
                      after_exit=got.after_exit, on_kill=got.on_kill, translate_status=got.translate_status,
                      explain=got.explain)
    try:
        proc = subprocess.Popen(spec.argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                cwd=spec.cwd, env=spec.env, close_fds=True, pass_fds=tuple(spec.pass_fds),
                                start_new_session=True, preexec_fn=spec.preexec)  # noqa: PLW1509 - the caller's hook
    except (OSError, subprocess.SubprocessError) as exc:
        if spec.after_start is not None:
            spec.after_start(-1)
        if spec.after_exit is not None:
            spec.after_exit()
        why = getattr(exc, "strerror", None) or str(exc)
        return None, spec, f"could not start {os.path.basename(argv[0]) if argv else 'the program'}: {why}"
    if spec.after_start is not None:
        spec.after_start(proc.pid)
    for stream in (proc.stdout, proc.stderr, proc.stdin):
        os.set_blocking(stream.fileno(), False)
    return proc, spec, None


def _reap(proc: subprocess.Popen, block: bool) -> tuple[int, float] | None:
    """(return code, CPU seconds from rusage) once the child has exited; None while it runs."""
    try:
        pid, status, usage = os.wait4(proc.pid, 0 if block else os.WNOHANG)
    except ChildProcessError:
        return (proc.returncode if proc.returncode is not None else -signal.SIGKILL), 0.0
    if pid == 0:
        return None
    proc.returncode = os.waitstatus_to_exitcode(status)
    return proc.returncode, usage.ru_utime + usage.ru_stime


class _Streams:
    """Drain stdout and stderr, counting bytes against their caps; feed stdin."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.proc = proc
        self.sel = selectors.DefaultSelector()
        self.sel.register(proc.stdout, selectors.EVENT_READ, "stdout")
        self.sel.register(proc.stderr, selectors.EVENT_READ, "stderr")
        self.open = {"stdout", "stderr"}
        self.pending = memoryview(b"")
        self.writing = False

    def send(self, data: bytes) -> None:
        self.pending = memoryview(data)
        if data and not self.writing and self.proc.stdin is not None and not self.proc.stdin.closed:
            self.sel.register(self.proc.stdin, selectors.EVENT_WRITE, "stdin")
            self.writing = True

    def close_stdin(self) -> None:
        if self.writing:
            self.sel.unregister(self.proc.stdin)
            self.writing = False
        if self.proc.stdin is not None and not self.proc.stdin.closed:
            try:
                self.proc.stdin.close()
            except OSError:
                pass

    def poll(self, timeout: float, on_data: Callable[[str, bytes], bool], close_after_send: bool) -> None:
        """Wait up to ``timeout`` for the pipes; ``on_data(stream, chunk)`` returns False to stop reading."""
        for key, _ in self.sel.select(max(timeout, 0.0)):
            name = key.data
            if name == "stdin":
                try:
                    n = os.write(key.fileobj.fileno(), self.pending[:READ_CHUNK])
                except BlockingIOError:
                    continue
                except OSError:  # it closed its stdin: what it did not read is lost, as with a pipe
                    n = len(self.pending)
                self.pending = self.pending[n:]
                if not self.pending:
                    self.sel.unregister(key.fileobj)
                    self.writing = False
                    if close_after_send:
                        self.close_stdin()
                continue
            try:
                chunk = os.read(key.fileobj.fileno(), READ_CHUNK)
            except BlockingIOError:
                continue
            except OSError:
                chunk = b""
            if not chunk:
                self.sel.unregister(key.fileobj)
                self.open.discard(name)
                continue
            if not on_data(name, chunk):
                return

    def close(self) -> None:
        self.sel.close()
        for stream in (self.proc.stdin, self.proc.stdout, self.proc.stderr):
            if stream is not None and not stream.closed:
                try:
                    stream.close()
                except OSError:
                    pass


def _wait_for(deadline: float, cpu_left: float | None) -> float:
    """How long to block in select before looking at the clock and the CPU again (at most a second: a
    "no limit" of 1e9 s must not overflow select's timeout)."""
    wait = min(deadline - time.monotonic(), 1.0)
    if cpu_left is not None:
        wait = min(wait, max(cpu_left / _CPUS, 0.005), MAX_POLL_S)
    return max(wait, 0.0)


def _over_cpu(tree: _Tree, base: float, limit: float | None) -> tuple[bool, float]:
    """Is the tree past its CPU limit?  A process being reaped may count twice for an instant, so a
    first reading over the limit is confirmed by a second, after a full scan."""
    if limit is None:
        return False, 0.0  # nothing to enforce: no need to read /proc while waiting
    used = tree.cpu() - base
    if used < limit:
        return False, used
    used = tree.cpu(rescan=True) - base
    return used >= limit, used


# -- one shot ---------------------------------------------------------------------------------------------

def run(argv: Sequence[str], stdin: bytes = b"", limits: Limits = Limits(), *, cwd: str | os.PathLike | None = None,
        env: dict[str, str] | None = None, preexec: Callable[[], None] | None = None, wrapper: Sequence[str] = (),
        pass_fds: Sequence[int] = (), launch: Callable[[list[str]], Launch] | None = None) -> Outcome:
    """Run ``argv`` (after ``wrapper``) to completion under ``limits``; never raises for what it does."""
    t0 = time.monotonic()
    proc, spec, err = _start(list(argv), cwd, env, preexec, wrapper, pass_fds, launch)
    if proc is None:
        return Outcome(stderr=(err or "").encode(), returncode=None, start_error=err, limits=limits)
    deadline = t0 + limits.wall_s
    tree = _Tree(proc.pid)
    out, err_buf = bytearray(), bytearray()
    counts = {"stdout": 0, "stderr": 0}
    caps = {"stdout": limits.stdout_bytes, "stderr": limits.stderr_bytes}
    state = {"overflow": None}

    def on_data(name: str, chunk: bytes) -> bool:
        counts[name] += len(chunk)
        if counts[name] > caps[name]:
            state["overflow"] = name
            chunk = chunk[: len(chunk) - (counts[name] - caps[name])]
        if name == "stdout":
            out.extend(chunk)
        else:
            err_buf.extend(chunk)
            if len(err_buf) > 2 * limits.stderr_tail:
                del err_buf[: len(err_buf) - limits.stderr_tail]
        return state["overflow"] is None

    streams = _Streams(proc)
    streams.send(stdin)
    if not stdin:
        streams.close_stdin()
    timed_out = cpu_exceeded = False
    exited_at: float | None = None
    cpu_used = 0.0
    try:
        while True:
            now = time.monotonic()
            if exited_at is None and not _reap_alive(proc):
                exited_at = now  # a zombie until reaped below, so its pid and group cannot be reused meanwhile
            if state["overflow"]:
                break
            if exited_at is not None and (not streams.open or now - exited_at > EXIT_GRACE_S):
                break  # exited; whatever still holds its pipes is a leftover, killed below
            if now >= deadline:
                timed_out = exited_at is None
                break
            if exited_at is None:
                over, cpu_used = _over_cpu(tree, 0.0, limits.cpu_s)
                if over:
                    cpu_exceeded = True
                    break
            if not streams.open:
                # both pipes closed, still running (exiting, or it closed them itself): wait for its exit
                time.sleep(min(_wait_for(deadline, None if limits.cpu_s is None else limits.cpu_s - cpu_used),
                               0.02))
                continue
            wait = _wait_for(deadline, None if limits.cpu_s is None else limits.cpu_s - cpu_used)
            if exited_at is not None:
                wait = min(wait, EXIT_GRACE_S)
            streams.poll(wait, on_data, close_after_send=True)
    finally:
        streams.close()
        kill_tree(proc.pid)
        if spec.on_kill is not None:
            spec.on_kill()
    reaped = _reap(proc, block=True)
    note = spec.explain() if spec.explain is not None else None
    if spec.after_exit is not None:
        spec.after_exit()
    rc, rusage_cpu = reaped
    if spec.translate_status is not None:
        rc = spec.translate_status(rc)
    return Outcome(stdout=bytes(out), stderr=bytes(err_buf[-limits.stderr_tail:]), returncode=rc,
                   wall_s=time.monotonic() - t0, cpu_s=max(rusage_cpu, cpu_used), timed_out=timed_out,
                   cpu_exceeded=cpu_exceeded, overflow=state["overflow"], limit_note=note, limits=limits)


# -- persistent, one JSON line per request --------------------------------------------------------------

class JsonLineChild:
    """A child answering one JSON object per line, restarted lazily after any failure.

    ``hello``: the child speaks first, one JSON line when it is ready (within ``start_limits``); that
    line is :attr:`hello`.  ``hello`` may be a function of that object returning None (ready) or why the
    child cannot serve (the start then fails with exactly that sentence).  ``limits`` is the default
    per-request limit; :meth:`request` may pass another.  Stray output between requests (a line nobody
    asked for) restarts the child before the next request.  The hooks are those of :func:`run`; ``on_kill``
    runs after every kill.

    Not thread-safe: one request at a time.
    """

    def __init__(self, argv: Sequence[str], limits: Limits = Limits(), *, start_limits: Limits | None = None,
                 hello: bool | Callable[[Any], str | None] = False, cwd: str | os.PathLike | None = None,
                 env: dict[str, str] | None = None, preexec: Callable[[], None] | None = None,
                 wrapper: Sequence[str] = (), pass_fds: Sequence[int] = (),
                 launch: Callable[[list[str]], Launch] | None = None,
                 on_kill: Callable[[], None] | None = None) -> None:
        self.argv = list(argv)
        self.limits = limits
        self.start_limits = start_limits or replace(limits, wall_s=max(limits.wall_s, 10.0), cpu_s=None)
        self.want_hello = hello
        self._hooks = (cwd, env, preexec, tuple(wrapper), tuple(pass_fds), launch)
        self._on_kill = on_kill
        self.proc: subprocess.Popen | None = None
        self.hello: Any = None
        self.starts = 0
        self._spec: Launch | None = None
        self._streams: _Streams | None = None
        self._tree: _Tree | None = None
        self._buf = bytearray()
        self._cpu_mark = 0.0
        self.last_note: str | None = None  # what Launch.explain said at the last kill

    @property
    def alive(self) -> bool:
        return self.proc is not None

    @property
    def pid(self) -> int | None:
        return self.proc.pid if self.proc is not None else None

    def __enter__(self) -> JsonLineChild:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- lifecycle --
    def start(self) -> Reply:
        """Start the child (if it is not running); with ``hello``, wait for its first line."""
        if self.proc is not None:
            return Reply(value=self.hello)
        cwd, env, preexec, wrapper, pass_fds, launch = self._hooks
        proc, spec, err = _start(self.argv, cwd, env, preexec, wrapper, pass_fds, launch)
        self.starts += 1
        if proc is None:
            return Reply(failure=err, outcome=Outcome(start_error=err, limits=self.start_limits), started=True,
                         start_failed=True)
        self.proc, self._spec = proc, spec
        self._streams = _Streams(proc)
        self._tree = _Tree(proc.pid)
        self._buf.clear()
        self._cpu_mark = 0.0
        if not self.want_hello:
            return Reply(started=True)
        reply = self._exchange(b"", self.start_limits)
        reply.started = True
        if reply.ok:
            self.hello = reply.value
            why = self.want_hello(reply.value) if callable(self.want_hello) else None
            if why is not None:
                self.kill()
                reply.failure, reply.start_failed = why, True
        else:
            reply.failure, reply.start_failed = f"could not start: {reply.failure}", True
        return reply

    def kill(self) -> None:
        """Kill the child and its whole tree now; the next request starts a fresh one."""
        self._kill_and_reap()

    def _kill_and_reap(self) -> int | None:
        """Kill the tree (the child is alive or a zombie: its pid is still its own), reap it: its status."""
        if self.proc is None:
            return None
        proc, spec, streams = self.proc, self._spec, self._streams
        self.proc = self._spec = self._streams = self._tree = None
        streams.close()
        kill_tree(proc.pid)
        if spec.on_kill is not None:
            spec.on_kill()
        if self._on_kill is not None:
            self._on_kill()
        rc = _reap(proc, block=True)[0]
        self.last_note = spec.explain() if spec.explain is not None else None
        if spec.after_exit is not None:
            spec.after_exit()
        return spec.translate_status(rc) if spec.translate_status is not None else rc

    def close(self, grace_s: float = 1.0) -> None:
        """Close its stdin, give it ``grace_s`` to exit on its own, then kill what is left."""
        if self.proc is None:
            return
        self._streams.close_stdin()
        deadline, pause = time.monotonic() + grace_s, 0.0005
        while _reap_alive(self.proc) and time.monotonic() < deadline:
            time.sleep(pause)
            pause = min(2 * pause, 0.01)
        self.kill()

    # -- requests --
    def request(self, obj: Any, limits: Limits | None = None) -> Reply:
        """Send ``obj`` as one JSON line and wait for the answer line (never raises for what the child does)."""
        lim = limits or self.limits
        started = False
        if self.proc is not None and (self._buf or self._stray_stdout() or not _reap_alive(self.proc)):
            self.kill()  # it printed something nobody asked for, or it exited between requests
        if self.proc is None:
            first = self.start()
            started = True
            if not first.ok:
                return first
        try:
            line = (json.dumps(obj, allow_nan=True) + "\n").encode()
        except (TypeError, ValueError) as exc:
            return Reply(failure=f"the request is not JSON data: {exc}", started=started)
        reply = self._exchange(line, lim)
        reply.started = started
        return reply

    def _stray_stdout(self) -> bool:
        """Is there output on stdout (or its end) before any request asked for it?"""
        try:
            ready = select.select([self.proc.stdout], [], [], 0)[0]
        except (OSError, ValueError):
            return True
        if not ready:
            return False
        try:
            chunk = os.read(self.proc.stdout.fileno(), READ_CHUNK)
        except BlockingIOError:
            return False
        except OSError:
            return True
        self._buf.extend(chunk)
        return True  # a stray line, or the end of its stdout

    def _exchange(self, line: bytes, lim: Limits) -> Reply:
        proc, streams, tree = self.proc, self._streams, self._tree
        t0 = time.monotonic()
        deadline = t0 + lim.wall_s
        counts = {"stdout": 0, "stderr": 0}
        caps = {"stdout": lim.stdout_bytes, "stderr": lim.stderr_bytes}
        err = bytearray()
        state: dict[str, Any] = {"overflow": None, "line": None}

        def on_data(name: str, chunk: bytes) -> bool:
            counts[name] += len(chunk)
            if counts[name] > caps[name]:
                state["overflow"] = name
                return False
            if name == "stderr":
                err.extend(chunk)
                if len(err) > 2 * lim.stderr_tail:
                    del err[: len(err) - lim.stderr_tail]
                return True
            self._buf.extend(chunk)
            nl = self._buf.find(b"\n")
            if nl >= 0:
                state["line"] = bytes(self._buf[:nl])
                del self._buf[: nl + 1]
                return False
            return True

        streams.send(line)
        outcome = Outcome(limits=lim)
        cpu_used = 0.0
        while state["line"] is None and state["overflow"] is None:
            now = time.monotonic()
            if now >= deadline:
                outcome.timed_out = True
                break
            over, cpu_used = _over_cpu(tree, self._cpu_mark, lim.cpu_s)
            if over:
                outcome.cpu_exceeded = True
                break
            if "stdout" not in streams.open:  # it died (or closed stdout): no answer will come
                break
            streams.poll(_wait_for(deadline, None if lim.cpu_s is None else lim.cpu_s - cpu_used), on_data,
                         close_after_send=False)
        outcome.wall_s = time.monotonic() - t0
        outcome.stderr = bytes(err[-lim.stderr_tail:])
        outcome.overflow = state["overflow"]
        if state["line"] is not None:
            mark = tree.cpu()
            outcome.cpu_s = max(mark - self._cpu_mark, 0.0)
            self._cpu_mark = mark
            text = state["line"]
            try:
                value = loads(text)
            except TooLarge as exc:
                outcome.refused = str(exc)
                return Reply(failure=outcome.failure(), outcome=outcome)
            except (json.JSONDecodeError, UnicodeDecodeError):
                value = None
            if isinstance(value, dict):
                outcome.stdout = text
                outcome.returncode = None
                return Reply(value=value, outcome=outcome)
            outcome.garbage = text[:80].decode("utf-8", "replace")
            self.kill()
            return Reply(failure=outcome.failure(), outcome=outcome)
        outcome.cpu_s = max(cpu_used, 0.0)
        if not (outcome.timed_out or outcome.cpu_exceeded or outcome.overflow):
            # stdout closed without a line: it is exiting; give it a moment to say how, with the same limits
            until = min(deadline, time.monotonic() + 1.0)
            while _reap_alive(proc) and time.monotonic() < until and state["overflow"] is None:
                streams.poll(0.01, on_data, close_after_send=False)
            outcome.stderr = bytes(err[-lim.stderr_tail:])
            if not _reap_alive(proc):
                outcome.returncode = self._kill_and_reap()  # what it left behind, then its own status
                outcome.limit_note = self.last_note
                if outcome.returncode == 0:
                    outcome.returncode = None
                    return Reply(failure="exited (status 0) without answering", outcome=outcome)
                return Reply(failure=outcome.failure(), outcome=outcome)
            outcome.garbage = "(closed its stdout without answering)"
        self.kill()
        outcome.limit_note = self.last_note
        return Reply(failure=outcome.failure(), outcome=outcome)


def _running(pid: int) -> bool:
    """Is ``pid`` a live process (not a zombie)?"""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            data = f.read()
    except OSError:
        return False
    return data[data.rfind(b")") + 2:][:1] not in (b"Z", b"X")


def _reap_alive(proc: subprocess.Popen) -> bool:
    """True while ``proc`` runs (does not reap it: peeks with waitid WNOWAIT)."""
    try:
        info = os.waitid(os.P_PID, proc.pid, os.WEXITED | os.WNOHANG | os.WNOWAIT)
    except ChildProcessError:
        return False
    return info is None


# -- answers, parsed with limits ---------------------------------------------------------------------------

class TooLarge(ValueError):
    """JSON beyond :func:`loads`' limits (nesting, the size of an integer); the message says which."""


_NOT_BRACKETS = bytes(b for b in range(256) if b not in b"[]{}")
_PAIR = re.compile(rb"\[\]|\{\}")


def loads(text: bytes | str, max_depth: int = MAX_DEPTH, max_digits: int = MAX_DIGITS) -> Any:
    """``json.loads`` of a child's answer, refusing (:class:`TooLarge`) one nested more than ``max_depth``
    levels or holding an integer of more than ``max_digits`` digits (no double holds one: it would not
    convert to a float); NaN and Infinity parse to floats (a caller rejects them by key).

    Its cost over ``json.loads`` is in C: the integers' tokens are checked as they are parsed (floats, most
    of an answer, are not looked at), and the nesting is bounded from the brackets alone (every byte but
    ``[]{}`` deleted, then one level of pairs removed per round) — an upper bound, as brackets inside
    strings only add to it; only an answer that bound refuses is walked, to be sure."""
    raw = text.encode("utf-8", "surrogatepass") if isinstance(text, str) else bytes(text)

    def integer(token: str) -> int:
        if len(token) - token.startswith("-") > max_digits:
            raise TooLarge(f"it holds an integer of more than {max_digits} digits")
        return int(token)

    try:
        value = json.loads(raw, parse_int=integer)
    except RecursionError:  # deeper than the interpreter's own limit (about a thousand levels)
        raise TooLarge(f"it is nested more than {max_depth} levels deep") from None
    brackets = raw.translate(None, _NOT_BRACKETS)
    for _ in range(max_depth):
        if not brackets:
            return value
        brackets = _PAIR.sub(b"", brackets)  # one pass: "{[]}" loses only its "[]" this round
    if brackets and _depth(value, max_depth) > max_depth:
        raise TooLarge(f"it is nested more than {max_depth} levels deep")
    return value


def _depth(value: Any, limit: int) -> int:
    """How deep ``value`` nests (at most ``limit + 1``: the walk stops there), containers only."""
    todo, deepest = [(value, 1)] if type(value) in (list, dict) else [], 0
    while todo:
        node, depth = todo.pop()
        deepest = max(deepest, depth)
        if deepest > limit:
            break
        todo += [(x, depth + 1) for x in (node.values() if type(node) is dict else node) if type(x) in (list, dict)]
    return deepest
