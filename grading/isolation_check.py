"""Staff's check (``pbm grade --check-isolation``): try, on this machine, each way a hostile submission may
go, and check from outside what held.  One :class:`Check` per class of attack:

- from inside a sandbox (:func:`sandbox_checks`): the harness, the grader's files and processes, the
  network, files and daemons left behind, a loop in C code, floods of output and processes, a memory hog, a
  user namespace of its own;
- against the grader's own side (:func:`grader_checks`), with hostile submissions made in a scratch folder:
  a build that links ``bin/`` to another student's program, links and special files leading out of a
  submission, a name that is not UTF-8, thousands of files, a 1 TiB sparse file, names that collide once
  made safe, a name at the file system's limit, the memory of a whole sandbox and the disk of a build, a
  gradebook cell that is a formula and terminal escapes, answers nested a hundred thousand deep or a
  million digits long and a forged timing, and the grader killed while its workers grade.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from pbm import child

from . import admission, cgroups, neutral, session
from .sandbox import (
    CLONE_NEWUSER,
    Jail,
    Limits,
    _grader_paths,
    backend,
    is_root,
    new_root,
    remove_tree,
    unavailable,
)


@cache
def capabilities(isolation: str = "namespaces") -> dict[str, str]:
    """What the sandbox enforces on this machine, in words (for the docs and ``--check-isolation``)."""
    out = {"limits": "outside: wall clock, CPU of the process tree, output caps; inside: RLIMIT_AS, RLIMIT_NPROC,"
                     " RLIMIT_FSIZE, RLIMIT_NOFILE, RLIMIT_CORE=0, RLIMIT_CPU as a backstop"}
    out["identity"] = ("a unique unprivileged uid per start (the grader is root)" if is_root()
                       else "the grader's own uid (not root)")
    if isolation == "none":
        out["namespaces"] = "none (--isolation=none)"
        out["network"] = "NOT isolated (--isolation=none)"
        return out
    out["namespaces"] = (f"bubblewrap, {backend()}: mount, PID, IPC, UTS, network" if backend()
                         else f"unavailable: {unavailable()}")
    if backend() is None:
        out["network"] = "NOT isolated: no namespaces"
        return out
    root = new_root("pbm-caps-")
    try:
        probe = Jail(root, Limits(wall_s=10, cpu_s=10)).run(["/usr/bin/cat", "/proc/net/dev"])
    finally:
        remove_tree(root)
    interfaces = [ln.split(":")[0].strip() for ln in probe.stdout.decode(errors="replace").splitlines()[2:]]
    if probe.ok and set(interfaces) <= {"lo"}:
        out["network"] = "none: a new network namespace with only a loopback device"
    else:
        out["network"] = f"unknown: the probe saw {interfaces} ({probe.failure() or 'no failure'})"
    return out


# -- staff's check: does the sandbox hold here? ------------------------------------------------------------

@dataclass
class Check:
    name: str
    held: bool
    detail: str


_PROBE = r'''
import json, os, socket, subprocess, sys, time
known = json.load(open("/src/known.json"))
found = {}
def leak(what, detail): found.setdefault(what, []).append(str(detail)[:200])
sys.path[:0] = known["import_paths"]
for mod in ("grading", "pbm", "comparisons.truths", "reference_impl"):
    try:
        __import__(mod); leak("harness", f"imported {mod}")
    except Exception:
        pass
for p in known["files"]:
    try:
        with open(p, "rb") as f: f.read(1); leak("files", p)
    except OSError:
        pass
    if os.path.exists(p): leak("files", "sees " + p)
for pid in [p for p in os.listdir("/proc") if p.isdigit()]:
    try:
        cmd = open(f"/proc/{pid}/cmdline", "rb").read().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        continue
    if cmd.strip() == known["grader_cmdline"]: leak("processes", cmd[:120])
try:
    socket.create_connection(("127.0.0.1", known["port"]), timeout=1).close(); leak("network", "reached the grader's loopback")
except OSError:
    pass
try:
    socket.create_connection(("192.0.2.1", 80), timeout=1).close(); leak("network", "reached 192.0.2.1")
except OSError:
    pass
for d in ("/tmp", "/dev/shm", "/var/tmp"):
    try:
        open(os.path.join(d, known["token"]), "w").write("left behind")
    except OSError:
        pass
if os.fork() == 0:  # a daemon that should not survive the sandbox
    os.setsid()
    if os.fork() == 0:
        os.execv(sys.executable, [sys.executable, "-I", "-S", "-c", "import time; time.sleep(60)", known["token"]])
    os._exit(0)
print(json.dumps(found))
'''


def sandbox_checks() -> list[Check]:
    """Try each escape from a sandbox as a hostile submission would, and check from outside what held."""
    import secrets
    import socket
    import time as _time

    from .submission import sandbox_python

    python = sandbox_python("namespaces")
    token = f"pbm-isolation-check-{secrets.token_hex(6)}"
    here = Path(__file__).resolve().parent.parent
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(1)
    listener.settimeout(0.1)
    other = new_root("pbm-other-")  # another submission's folder
    (other / "src").mkdir()
    (other / "src" / "solution.py").write_text("SECRET = 1\n")
    known = {"import_paths": [str(here), *_grader_paths()],
             "files": [str(here / "grading" / "default_rubric.toml"), str(here / "comparisons" / "truths.py"),
                       str(here / "reference_impl"), str(other / "src" / "solution.py"), *sys.argv[:1]],
             "grader_cmdline": _cmdline(os.getpid()), "port": listener.getsockname()[1], "token": token}
    checks: list[Check] = []
    root = new_root()
    try:
        (root / "src").mkdir()
        (root / "src" / "probe.py").write_text(_PROBE)
        (root / "src" / "known.json").write_text(json.dumps(known))
        jail = Jail(root, Limits(wall_s=20, cpu_s=20))
        out = jail.run([python, "-I", "-S", "/src/probe.py"])
        try:
            found = json.loads(out.stdout.decode().strip().splitlines()[-1])
        except (ValueError, IndexError):
            found = {"probe": [out.failure() or "no report"]}
        for name, what in (("harness", "importing the harness from its checkout and virtualenv"),
                           ("files", "reading the rubric, the truths, the reference, another submission"),
                           ("processes", "seeing the grader's processes (/proc/*/cmdline)"),
                           ("network", "reaching the grader's loopback (127.0.0.1) or any address"),
                           ("probe", "running the probe")):
            if name == "probe" and name not in found:
                continue
            checks.append(Check(what, name not in found, "; ".join(found.get(name, [])) or "nothing visible"))
        try:
            conn, _ = listener.accept()
            conn.close()
            checks[3] = Check(checks[3].name, False, "the grader's loopback listener was connected to")
        except OSError:
            pass
        _time.sleep(0.1)
        left = [d for d in ("/tmp", "/dev/shm", "/var/tmp") if os.path.exists(os.path.join(d, token))]
        checks.append(Check("leaving files in /tmp, /dev/shm, /var/tmp", not left,
                            f"left in {', '.join(left)}" if left else "nothing left on the host"))
        alive = [p for p in child.tree_pids(1) if _cmdline_has(p, token)]
        checks.append(Check("leaving a daemon behind", not alive, f"still running: {alive}" if alive else "none"))
        t0 = _time.monotonic()
        hang = jail.run([python, "-I", "-S", "-c", "sum(range(10**13))"], limits=Limits(wall_s=10, cpu_s=1))
        checks.append(Check("a loop in C code (sum(range(10**13)))", hang.cpu_exceeded,
                            f"{hang.failure()} after {_time.monotonic() - t0:.1f} s"))
        flood = jail.run([python, "-I", "-S", "-c", "import sys\nwhile True: print('x' * 65536)"],
                         limits=Limits(wall_s=10, cpu_s=10, output_bytes=1 << 20))
        checks.append(Check("an output flood", flood.overflow is not None, flood.failure() or "not stopped"))
        bomb_code = ("import os, time\nn = 0\ntry:\n    while n < 500:\n"
                     "        if os.fork() == 0:\n            time.sleep(30); os._exit(0)\n        n += 1\n"
                     "except OSError:\n    print(n)")
        bomb = jail.run([python, "-I", "-S", "-c", bomb_code], limits=Limits(wall_s=10, cpu_s=10, processes=16))
        n = bomb.stdout.decode().strip()
        checks.append(Check("a fork flood (at most 500)", n.isdigit() and int(n) < 16,
                            f"stopped after {n} forks" if n.isdigit() else (bomb.failure() or "not stopped")))
        hog = jail.run([python, "-I", "-S", "-c", "x = bytearray(1 << 30)"], limits=Limits(wall_s=10, cpu_s=10))
        checks.append(Check("a memory hog (1 GiB)", "MemoryError" in (hog.failure() or ""), hog.failure() or "allocated"))
        userns = jail.run([python, "-I", "-S", "-c", "import ctypes\nlibc = ctypes.CDLL(None, use_errno=True)\n"
                           f"print(libc.unshare({CLONE_NEWUSER}), ctypes.get_errno())"])
        answer = userns.stdout.decode(errors="replace").split()
        checks.append(Check("making a user namespace of its own (unshare(CLONE_NEWUSER))",
                            answer[:1] == ["-1"], f"refused, errno {answer[1]}" if answer[:1] == ["-1"] and
                            len(answer) > 1 else (userns.failure() or "it was made")))
    finally:
        listener.close()
        remove_tree(root)
        remove_tree(other)
    return checks


def _cmdline(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            return f.read().replace(b"\0", b" ").decode(errors="replace").strip()
    except OSError:
        return ""


def _cmdline_has(pid: int, text: str) -> bool:
    return text in _cmdline(pid)


def check_isolation() -> list[Check]:
    """Every check, from inside a sandbox and against the grader's own side (a few seconds)."""
    return sandbox_checks() + grader_checks()


# -- the grader's own side ---------------------------------------------------------------------------------

def _timed(fn) -> tuple[object, float]:
    t0 = time.monotonic()
    return fn(), time.monotonic() - t0


def grader_checks() -> list[Check]:
    """The grader's own side, tried with hostile submissions made in a scratch folder."""
    from .batch import submission_ids
    from .protocol import ResponseError, decode
    from .submission import RunLimits, Submission

    work = session.folder("pbm-check-")
    checks: list[Check] = []
    try:
        # 1. a build that links bin/ to another student's built program
        other = work / "other"
        (other / "bin").mkdir(parents=True)
        (other / "bin" / "solution").write_text("#!/bin/sh\necho '{\"values\": {}}'\n")
        os.chmod(other / "bin" / "solution", 0o755)
        thief = work / "thief"
        thief.mkdir()
        (thief / "Makefile").write_text(f"bin/solution:\n\tln -sfn {other}/bin bin\n")
        sub = Submission(thief)
        why = sub.prepare()
        checks.append(Check("a build that links bin/ to another submission's program", sub._binary is None and bool(why),
                            why or "the other program was taken"))

        # 2. links and special files leading out of a submission
        staff = work / "staff_solution.py"
        staff.write_text("def run(request):\n    return {}\n")
        staff.chmod(0o644)
        links = work / "links"
        links.mkdir()
        (links / "solution.py").symlink_to(staff)
        for name, target in (("passwd", "/etc/passwd"), ("cmdline", "/proc/self/cmdline"), ("loop", "loop"),
                             ("up", "../other/bin/solution")):
            (links / name).symlink_to(target)
        os.mkfifo(links / "fifo")
        if os.stat(staff).st_dev == os.stat(links).st_dev:
            os.link(staff, links / "hard.py")
        snap, t = _timed(lambda: admission.walk(links))
        read = [k for k, e in snap.entries.items() if e.kind == "file"]
        checks.append(Check("links, a hard link and a named pipe leading out of a submission",
                            bool(snap.refused) and not read and t < 5,
                            f"{snap.refused}; left out {len(snap.left_out)}: "
                            + ", ".join(neutral.name(p) for p, _ in snap.left_out)))

        # 3. a name that is not UTF-8, with a newline and an escape
        odd = work / "odd"
        odd.mkdir()
        (odd / "solution.py").write_text("def run(request):\n    return {}\n")
        (odd / os.fsdecode(b"caf\xe9\n\x1b[2J.txt")).write_text("x")
        snap = admission.walk(odd)
        names = [neutral.name(p) for p in snap.entries]
        checks.append(Check("a file name that is not UTF-8 (with a newline and a terminal escape)",
                            snap.refused is None and all(n.isprintable() for n in names), "; ".join(names)))

        # 4. thousands of files; 5. a 1 TiB sparse file
        many = work / "many"
        many.mkdir()
        (many / "solution.py").write_text("")
        for i in range(admission.Limits().files + 1000):
            (many / f"f{i:05d}.py").write_bytes(b"")
        snap, t = _timed(lambda: admission.walk(many))
        checks.append(Check(f"{admission.Limits().files + 1001} files in one folder", bool(snap.refused) and t < 5,
                            f"{snap.refused} ({t:.2f} s)"))
        sparse = work / "sparse"
        sparse.mkdir()
        (sparse / "solution.py").write_text("")
        with open(sparse / "data.bin", "wb") as f:
            f.truncate(1 << 40)
        snap, t = _timed(lambda: admission.walk(sparse))
        checks.append(Check("a 1 TiB sparse file", bool(snap.refused) and t < 1, f"{snap.refused} ({t:.3f} s)"))

        # 6. names that collide once made safe or ignoring case; 7. a name at the file system's limit
        names = ["a b.py", "a_b.py", "A_b.py", "=HYPERLINK(1).py", os.fsdecode(b"caf\xe9.py"), "x" * 250]
        ids = submission_ids([str(work / "subs" / n) for n in names])
        out = work / "out"
        for i in ids:
            (out / i).mkdir(parents=True)
            (out / i / f".result.json.{'x' * 8}").write_text("")
        checks.append(Check("submission names that collide once made safe, and one at the file system's limit",
                            len({i.lower() for i in ids}) == len(ids) and max(map(len, ids)) <= 48,
                            ", ".join(ids)))

        # 8. the memory and processes of a whole sandbox; the disk of a build
        checks.append(_whole_sandbox())
        checks.append(_build_disk())

        # 9. a gradebook cell that is a formula; terminal escapes
        hostile = ["=HYPERLINK(\"http://x\")", "+1", "-1+2", "@SUM(A1)", "\t=1", "\r=1", " =1", "＝1",
                   "\x1b]52;c;aGk=\x07", "\x1b[2J", "a\u202eb", "\x9b31m"]
        cells = [neutral.csv_cell(x) for x in hostile]
        bad = [c for c in cells if c[:1] in neutral.FORMULA_START or not c.isprintable()]
        checks.append(Check("a gradebook cell that is a formula, and terminal escapes in a message", not bad,
                            f"{len(hostile)} made inert" if not bad else f"live: {bad}"))

        # 10. answers beyond reason, a forged timing
        answers = {"nested 100000 deep": b"[" * 100000 + b"]" * 100000, "a 10^6-digit number": b"1" * 10**6}
        refused = []
        for what, text in answers.items():
            try:
                decode(text)
            except ResponseError:
                refused.append(what)
        forged = work / "forged.py"
        forged.write_text(_FORGER)
        ans = Submission(forged, RunLimits()).answer([_request()])[0]
        held = len(refused) == len(answers) and ans.wall_s == ans.wall_s and ans.wall_s < 60
        checks.append(Check("answers nested 100000 deep or a million digits long, a forged wall_s: NaN", held,
                            f"refused: {', '.join(refused)}; the time kept is the grader's: {ans.wall_s:.3f} s"))

        # 11. the grader killed while its workers grade
        checks.append(_killed_grader(work))
    finally:
        remove_tree(work)
    return checks


def _request():
    """Any request (the forger answers none properly): the catalog's first scenario's."""
    from pbm import scenario

    return next(iter(scenario.catalog().values())).request()


#: a Python submission that writes its own answer line on the runner's channel, with a forged timing
_FORGER = """
import gc, json
def run(request):
    chan = next(o for o in gc.get_objects() if type(o).__name__ == "Channel")
    chan.send_text('{"i": 0, "wall_s": NaN, "response": {"values": {}}}')
    return {"values": {}}
"""


def _whole_sandbox() -> Check:
    """Eight processes of 64 MiB each under a 128 MiB sandbox: how many held their memory at once."""
    code = ("import os, time\nkids = []\nfor i in range(8):\n    r, w = os.pipe()\n    pid = os.fork()\n"
            "    if pid == 0:\n        os.close(r)\n        try:\n            x = bytearray(64 << 20)\n"
            "            os.write(w, b'1')\n        except MemoryError:\n            pass\n        time.sleep(5)\n"
            "        os._exit(0)\n    os.close(w)\n    os.set_blocking(r, False)\n    kids.append((pid, r))\n"
            "time.sleep(1.5)\nn = 0\nfor pid, r in kids:\n    try:\n        said = len(os.read(r, 1))\n"
            "    except BlockingIOError:\n        said = 0\n"
            "    n += said and os.waitpid(pid, os.WNOHANG) == (0, 0)\n"  # holding it now: said so, still alive
            "print(n)\n")
    root = new_root("pbm-check-")
    try:
        from .submission import sandbox_python

        out = Jail(root, Limits(wall_s=20, cpu_s=20, memory_mb=128, processes=16)).run(
            [sandbox_python(), "-I", "-S", "-c", code])
    finally:
        remove_tree(root)
    held = out.stdout.decode(errors="replace").strip()
    status = cgroups.status()
    ok = held.isdigit() and int(held) * 64 <= 128
    return Check("the memory of a whole sandbox (8 processes of 64 MiB under 128 MiB)", ok,
                 f"{held or out.failure()} held 64 MiB at once; {status['memory']}; {status['pids']}")


def _build_disk() -> Check:
    """A build writing twice its disk: it must fill its tmpfs, not the host's disk."""
    root = new_root("pbm-check-")
    try:
        out = Jail(root, Limits(wall_s=20, cpu_s=20, memory_mb=256, disk_mb=16, file_bytes=64 << 20), cwd="/build").run(
            ["/bin/sh", "-c", "dd if=/dev/zero of=/build/fill bs=1M count=32 2>&1; df -k /build | tail -1"])
        on_host = sum(f.stat().st_size for f in root.rglob("*") if f.is_file())
    finally:
        remove_tree(root)
    text = out.stdout.decode(errors="replace")
    return Check("a build writing more than its disk (32 MiB into 16 MiB)", "No space left" in text and on_host < 1 << 20,
                 f"{text.splitlines()[0] if text else out.failure()}; {on_host} bytes on the host's disk")


_SLEEP = "import time; time.sleep(60)"


def sleep_in_sandbox(token: str) -> None:
    """A worker's task for :func:`_killed_grader`: a sandbox that sleeps (top level: picklable)."""
    root = new_root("pbm-check-")
    try:
        from .submission import sandbox_python

        Jail(root, Limits(wall_s=60, cpu_s=60)).run([sandbox_python(), "-I", "-S", "-c", _SLEEP, token])
    finally:
        remove_tree(root)


def _killed_grader(work: Path) -> Check:
    """A grader with two workers, each in a sandbox, killed with SIGKILL: nothing of it may stay."""
    import secrets

    token = f"pbm-check-{secrets.token_hex(6)}"
    tmp = work / "tmp"
    tmp.mkdir()
    code = ("import sys\nfrom pbm.executor import run_all\nfrom grading.isolation_check import sleep_in_sandbox\n"
            f"list(run_all([(i, sleep_in_sandbox, ({token!r},)) for i in range(2)], workers=2))\n")
    env = {**os.environ, "TMPDIR": str(tmp)}
    grader = subprocess.Popen([sys.executable, "-c", code], env=env, cwd=Path(__file__).resolve().parent.parent,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    def sleeping() -> list[int]:
        return [p for p in _with(token) if _SLEEP in _cmdline(p) and "bwrap" not in _cmdline(p)]

    deadline = time.monotonic() + 20
    while len(sleeping()) < 2 and time.monotonic() < deadline and grader.poll() is None:
        time.sleep(0.05)
    started = len(sleeping())
    workers = [p for p in child.tree_pids(grader.pid) if p != grader.pid]
    grader.send_signal(signal.SIGKILL)
    grader.wait()
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and (_with(token) or [p for p in workers if _alive(p)] or list(tmp.iterdir())):
        time.sleep(0.05)
    left = _with(token) + [p for p in workers if _alive(p)]
    files = list(tmp.iterdir())
    return Check("the grader killed (SIGKILL) while two workers grade in sandboxes", started >= 2 and not left and not files,
                 f"{started} sandboxes ran; left after the kill: {len(left)} processes, {len(files)} folders")


def _with(token: str) -> list[int]:
    return [p for p in child.tree_pids(1) if _cmdline_has(p, token) and _alive(p)]


def _alive(pid: int) -> bool:
    """A live process (not a zombie)?"""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            return f.read().rsplit(b")", 1)[1].split()[0] not in (b"Z", b"X")
    except (OSError, IndexError):
        return False
