"""Whole-sandbox limits: the memory and the number of processes of everything one sandbox runs, together.

``RLIMIT_AS`` and ``RLIMIT_NPROC`` are per process (and per uid): eight processes of 512 MiB each hold 4 GiB.
A control group counts a sandbox's processes together — their memory (with their kernel memory, and what
they keep in the sandbox's tmpfs), their number (threads included) — and the kernel enforces it: past
``memory``, its OOM killer kills inside the group; past ``pids``, ``fork`` fails.  Each sandbox start and
each build gets a group of its own (:class:`Group`); the program enters it between ``fork`` and ``exec``,
before it can start anything, and the group is removed when the start ends.

**Where the controllers are is found, not assumed** (:func:`controllers`, from ``/proc/self/mountinfo``
and ``/proc/self/cgroup``):

- a *cgroup v1* hierarchy that mounts ``memory`` or ``pids`` (hybrid systems mount them beside a v2 tree
  that holds other controllers): this grader's groups are made under its own group in that hierarchy;
- *cgroup v2* holding the controller: as root, under a subtree of its own at the top
  (``<mount>/pbm-grader``, with ``+memory +pids`` in every ``cgroup.subtree_control`` on the way); a grader
  that is not root only in its own group when that is delegated to it and writable (``systemd-run --user
  --scope -p Delegate=yes pbm grade …``) — it then moves itself into a leaf (``pbm-grader-PID``), as v2's
  no-internal-processes rule requires, and enables the controllers in its group;
- neither: the rlimits alone are in force (per process), and :func:`status` says why.

Each is probed once per process: a group is made, given its limit, and removed.
"""

from __future__ import annotations

import os
import secrets
from dataclasses import dataclass
from functools import cache

from .janitor import kill_all, remove

CONTROLLERS = ("memory", "pids")
#: bubblewrap's two processes and the runner: a sandbox's own tasks beyond the submission's
OWN_TASKS = 3


@dataclass(frozen=True)
class Controller:
    name: str  # "memory" or "pids"
    version: int  # 1 or 2
    base: str  # the folder this grader's groups are made in


def _read(path: str) -> str:
    try:
        with open(path, encoding="ascii", errors="replace") as f:
            return f.read()
    except OSError:
        return ""


def _write(path: str, value: str) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CLOEXEC)
    try:
        os.write(fd, value.encode())
    finally:
        os.close(fd)


def parse_mounts(mountinfo: str) -> list[tuple[str, str, set[str]]]:
    """(mount point, file system type, super options) of every cgroup file system in ``mountinfo``."""
    out = []
    for line in mountinfo.splitlines():
        left, _, right = line.partition(" - ")
        fields, rest = left.split(), right.split()
        if len(fields) >= 5 and len(rest) >= 3 and rest[0] in ("cgroup", "cgroup2"):
            point = fields[4].encode().decode("unicode_escape")  # \040 for a space
            out.append((point, rest[0], set(rest[2].split(","))))
    return out


def parse_own(cgroup: str) -> dict[str, str]:
    """This process's group per v1 controller (``{"memory": "/a/b"}``) and in v2 (key ``""``)."""
    out: dict[str, str] = {}
    for line in cgroup.splitlines():
        parts = line.split(":", 2)
        if len(parts) == 3:
            for name in parts[1].split(",") if parts[1] else [""]:
                out[name] = parts[2]
    return out


def locate(mounts: list[tuple[str, str, set[str]]], own: dict[str, str],
           v2_available: set[str]) -> tuple[dict[str, tuple[int, str, str]], dict[str, str]]:
    """Where each controller is: ``{name: (version, mount point, this process's group)}`` and, for those not
    found, why (a pure function of what the kernel says, for the tests)."""
    found: dict[str, tuple[int, str, str]] = {}
    why: dict[str, str] = {}
    v2 = next((point for point, fs, _ in mounts if fs == "cgroup2"), None)
    for name in CONTROLLERS:
        v1 = next((point for point, fs, opts in mounts if fs == "cgroup" and name in opts), None)
        if v1 is not None:
            found[name] = (1, v1, own.get(name, "/"))
        elif v2 is not None and name in v2_available:
            found[name] = (2, v2, own.get("", "/"))
        else:
            why[name] = (f"no {name} controller: cgroup v2 at {v2} holds only {', '.join(sorted(v2_available)) or 'none'}"
                         if v2 is not None else f"no {name} controller is mounted")
    return found, why


def _v2_base(mount: str, own: str) -> str:
    """The v2 folder this grader's groups go in, with ``memory`` and ``pids`` enabled below it (see the
    module docstring); OSError where it cannot be had."""
    enable = " ".join(f"+{c}" for c in CONTROLLERS)
    if os.geteuid() == 0:
        base = os.path.join(mount, "pbm-grader")
        os.makedirs(base, exist_ok=True)
        _write(os.path.join(mount, "cgroup.subtree_control"), enable)
        _write(os.path.join(base, "cgroup.subtree_control"), enable)
        return base
    group = os.path.join(mount, own.lstrip("/"))
    if not os.access(os.path.join(group, "cgroup.subtree_control"), os.W_OK):
        raise PermissionError(0, f"its group {own} is not delegated to uid {os.getuid()} (run it under"
                                 " systemd-run --user --scope -p Delegate=yes)")
    leaf = os.path.join(group, f"pbm-grader-{os.getpid()}")
    os.makedirs(leaf, exist_ok=True)
    _write(os.path.join(leaf, "cgroup.procs"), "0")  # v2: a group with children holds no processes itself
    _write(os.path.join(group, "cgroup.subtree_control"), enable)
    base = os.path.join(group, "pbm-sandboxes")
    os.makedirs(base, exist_ok=True)
    _write(os.path.join(base, "cgroup.subtree_control"), enable)
    return base


def _limit_files(c: Controller) -> tuple[str, ...]:
    if c.name == "memory":
        return ("memory.limit_in_bytes",) if c.version == 1 else ("memory.max",)
    return ("pids.max",)


@cache
def controllers() -> tuple[dict[str, Controller], dict[str, str]]:
    """The controllers this grader can use (probed: a group made, limited and removed) and why each other
    one cannot be used."""
    if not os.path.isfile("/proc/self/mountinfo"):
        return {}, {c: "no control groups (not Linux)" for c in CONTROLLERS}
    mounts = parse_mounts(_read("/proc/self/mountinfo"))
    own = parse_own(_read("/proc/self/cgroup"))
    v2 = next((point for point, fs, _ in mounts if fs == "cgroup2"), None)
    found, why = locate(mounts, own, set(_read(os.path.join(v2, "cgroup.controllers")).split()) if v2 else set())
    usable: dict[str, Controller] = {}
    for name, (version, mount, group) in found.items():
        try:
            base = os.path.join(mount, group.lstrip("/")) if version == 1 else _v2_base(mount, group)
            c = Controller(name, version, base)
            probe = os.path.join(base, f"pbm-probe-{os.getpid()}-{secrets.token_hex(3)}")
            os.mkdir(probe)
            try:
                _write(os.path.join(probe, _limit_files(c)[0]), str(64 << 20) if name == "memory" else "64")
            finally:
                os.rmdir(probe)
            usable[name] = c
        except OSError as exc:
            why[name] = f"cgroup v{version} {name} at {mount}: {exc.strerror or exc}"
    return usable, why


def status() -> dict[str, str]:
    """What limits the memory and the processes of a whole sandbox here, in words (``--check-isolation``)."""
    usable, why = controllers()
    out = {}
    for name in CONTROLLERS:
        c = usable.get(name)
        what = {"memory": "memory", "pids": "processes"}[name]
        out[name] = (f"whole sandbox: cgroup v{c.version} {name} ({c.base})" if c else
                     f"per process only ({'RLIMIT_AS' if name == 'memory' else 'RLIMIT_NPROC of its uid'}): the {what}"
                     f" of a whole sandbox is not limited here: {why.get(name)}")
    return out


def in_force(name: str) -> bool:
    return name in controllers()[0]


class Group:
    """One sandbox's groups (one per controller found), made under ``session`` (a name shared by this
    grader's processes), with the sandbox's limits: ``memory_bytes`` for all its processes together and
    ``tasks`` processes and threads."""

    _counter = 0

    def __init__(self, session: str, memory_bytes: int, tasks: int) -> None:
        Group._counter += 1
        self.memory_bytes, self.tasks = memory_bytes, tasks
        self.dirs: dict[str, tuple[Controller, str]] = {}
        self._procs: list[bytes] = []
        for name, c in controllers()[0].items():
            parent = os.path.join(c.base, session)
            d = os.path.join(parent, f"s{os.getpid()}-{Group._counter}")
            try:
                for attempt in range(3):  # the session's group goes when its last sandbox's does: make it again
                    if not os.path.isdir(parent):
                        os.makedirs(parent, exist_ok=True)
                        if c.version == 2:
                            _write(os.path.join(parent, "cgroup.subtree_control"),
                                   " ".join(f"+{x}" for x in CONTROLLERS))
                    try:
                        os.mkdir(d)
                        break
                    except FileNotFoundError:
                        if attempt == 2:
                            raise
                self.dirs[name] = (c, d)
                if name == "memory":
                    _write(os.path.join(d, _limit_files(c)[0]), str(memory_bytes))
                    swap = "memory.memsw.limit_in_bytes" if c.version == 1 else "memory.swap.max"
                    if os.path.exists(os.path.join(d, swap)):
                        _write(os.path.join(d, swap), str(memory_bytes) if c.version == 1 else "0")
                else:
                    _write(os.path.join(d, "pids.max"), str(tasks))
            except OSError:
                self.close()
                raise
            self._procs.append(os.fsencode(os.path.join(d, "cgroup.procs")))

    def enter(self) -> None:  # pragma: no cover - runs in the child between fork and exec
        """Move the calling process into every group (its children follow)."""
        for p in self._procs:
            fd = os.open(p, os.O_WRONLY)
            try:
                os.write(fd, b"0")
            finally:
                os.close(fd)

    def _events(self, name: str, file: str, key: str) -> int:
        entry = self.dirs.get(name)
        if entry is None:
            return 0
        for line in _read(os.path.join(entry[1], file)).splitlines():
            k, _, v = line.partition(" ")
            if k == key and v.strip().isdigit():
                return int(v)
        return 0

    def explain(self) -> str | None:
        """Why the sandbox's run was stopped by one of its group's limits, or None."""
        mem = self.dirs.get("memory")
        if mem is not None:
            file = "memory.oom_control" if mem[0].version == 1 else "memory.events"
            if self._events("memory", file, "oom_kill"):
                return (f"ran out of memory: its processes together reached the sandbox's limit of"
                        f" {self.memory_bytes >> 20} MiB (killed)")
        if self._events("pids", "pids.events", "max"):
            return (f"hit the sandbox's limit of {self.tasks - OWN_TASKS} processes and threads together"
                    " (a fork or thread was refused)")
        return None

    def kill(self) -> None:
        """SIGKILL every process in the groups (what left the process tree included)."""
        for _, d in self.dirs.values():
            kill_all(d)

    def close(self) -> None:
        """Kill what is left in the groups and remove them (and the session's, when it is left empty)."""
        for _, d in list(self.dirs.values()):
            remove(d)
            try:
                os.rmdir(os.path.dirname(d))
            except OSError:  # another sandbox of the session is running
                pass
        self.dirs.clear()
