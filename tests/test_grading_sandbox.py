"""The sandbox: namespaces, limits, clean-up.  Each program here breaks one rule and must be stopped with a
clear reason while the grader carries on; the last tests check that it fails closed."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from grading import cgroups, sandbox
from grading.submission import sandbox_python

pytestmark = pytest.mark.skipif(sys.platform != "linux", reason="the sandbox is Linux-only")
needs_namespaces = pytest.mark.skipif(sandbox.backend() is None, reason=f"{sandbox.unavailable()}")

ROOT = Path(__file__).resolve().parent.parent
FAST = sandbox.Limits(wall_s=5.0, cpu_s=2.0, memory_mb=256, processes=16, output_bytes=1 << 20)


def py(code: str, limits: sandbox.Limits = FAST, stdin: bytes = b"", isolation: str = "namespaces",
       files: dict[str, str] | None = None) -> sandbox.Outcome:
    root = sandbox.new_root()
    try:
        if files:
            (root / "src").mkdir()
        for name, text in (files or {}).items():
            (root / "src" / name).write_text(text)
        jail = sandbox.Jail(root, limits, isolation=isolation)
        return jail.run([sandbox_python(isolation), "-I", "-S", "-c", code], stdin)
    finally:
        sandbox.remove_tree(root)


def live_with(marker: str) -> list[int]:
    """Host processes (not zombies) whose command line contains ``marker``."""
    found = []
    for p in Path("/proc").iterdir():
        if not p.name.isdigit() or int(p.name) == os.getpid():
            continue
        try:
            if marker.encode() in (p / "cmdline").read_bytes() and \
                    (p / "stat").read_text().rsplit(")", 1)[1].split()[0] != "Z":
                found.append(int(p.name))
        except OSError:
            continue
    return found


both = pytest.mark.parametrize("isolation", [pytest.param("namespaces", marks=needs_namespaces), "none"])


@both
def test_a_normal_program_runs_and_gets_its_stdin(isolation):
    out = py("import sys; print(sys.stdin.read()[::-1])", stdin=b"abc", isolation=isolation)
    assert out.ok and out.stdout.strip() == b"cba"
    assert out.failure() is None


@both
def test_exit_status_and_stderr_tail_are_reported(isolation):
    out = py("import sys; print('first', file=sys.stderr); print('bad things', file=sys.stderr); sys.exit(3)",
             isolation=isolation)
    assert out.failure() == "exited with status 3: bad things"


def test_wall_clock_limit_kills_a_sleeper():
    t0 = time.perf_counter()
    out = py("import time; time.sleep(60)", sandbox.Limits(wall_s=0.5, cpu_s=5))
    assert time.perf_counter() - t0 < 5
    assert out.timed_out and "wall-clock limit of 0.5 s" in out.failure()


def test_cpu_limit_stops_a_loop_in_c_code():
    out = py("sum(range(10**13))", sandbox.Limits(wall_s=20, cpu_s=1))
    assert out.failure() == "exceeded the CPU time limit of 1 s (killed)"
    assert out.cpu_s >= 0.9


def test_memory_limit():
    out = py("x = bytearray(1 << 30)")
    assert "MemoryError" in out.failure()


@pytest.mark.parametrize("stream", ["stdout", "stderr"])
def test_output_cap_on_both_streams(stream):
    out = py(f"import sys\nwhile True: sys.{stream}.write('x' * 65536)",
             sandbox.Limits(wall_s=10, cpu_s=10, output_bytes=100_000))
    assert out.output_overflow and f"more than 97 KiB on {stream}" in out.failure()


@both
def test_crash_is_named(isolation):
    # through bwrap, whose exit status is 128 + the signal
    out = py("import ctypes; ctypes.string_at(0)", isolation=isolation)
    assert out.failure().startswith("crashed: killed by SIGSEGV")


@pytest.mark.skipif(not sandbox.is_root() and sandbox.backend() is None,
                    reason="RLIMIT_NPROC per submission needs its own uid (root) or a user namespace")
def test_fork_bomb_is_contained_and_nothing_survives():
    marker = f"pbm-fork-bomb-{os.getpid()}"
    code = (f"# {marker}\n"
            "import os, time\n"
            "n = 0\n"
            "try:\n"
            "    while True:\n"
            "        if os.fork() == 0:\n"
            "            time.sleep(60); os._exit(0)\n"
            "        n += 1\n"
            "except OSError:\n"
            "    print(n)\n")
    out = py(code)
    assert out.ok and 0 < int(out.stdout) < FAST.processes  # the limit stopped it
    time.sleep(0.2)  # the namespace's processes are killed as it ends: only zombies may remain for a moment
    assert not live_with(marker)


def test_a_background_child_does_not_hold_the_grader():
    t0 = time.perf_counter()
    out = py("import subprocess, sys\n"
             "subprocess.Popen(['/bin/sleep', '30'], start_new_session=True)\n"
             "print('done')", sandbox.Limits(wall_s=10, cpu_s=10))
    assert out.ok and out.stdout.strip() == b"done"
    assert time.perf_counter() - t0 < 5


@needs_namespaces
def test_it_sees_only_usr_its_files_and_private_tmp(tmp_path):
    secret = tmp_path / "grading-out" / "gradebook.csv"
    secret.parent.mkdir()
    secret.write_text("alice,73\n")
    code = ("import json, os\n"
            "def tries(p):\n"
            "    try:\n"
            "        open(p).read(1); return 'read'\n"
            "    except OSError as e:\n"
            "        return type(e).__name__\n"
            f"print(json.dumps({{'root': sorted(os.listdir('/')), 'work': sorted(os.listdir('/work')),"
            " 'src': sorted(os.listdir('/src')),"
            f" 'secret': tries({str(secret)!r}), 'truths': tries({str(ROOT / 'comparisons/truths.py')!r}),"
            f" 'venv': os.path.exists({sys.prefix!r}), 'etc': sorted(os.listdir('/etc')),"
            " 'procs': len([p for p in os.listdir('/proc') if p.isdigit()]), 'host': os.uname().nodename}))\n"
            "open('mine.txt', 'w').write('ok')\n"
            "for p in ('/', '/usr', '/src/solution.py', '/src', '/pbm'):\n"
            "    try:\n"
            "        open(os.path.join(p, 'x') if os.path.isdir(p) else p, 'a').write('x'); print('WROTE', p)\n"
            "    except OSError as e:\n"
            "        print('refused', p, e.errno)\n")
    out = py(code, files={"solution.py": "x = 1\n"})
    assert out.ok, out.failure()
    lines = out.stdout.decode().splitlines()
    seen = json.loads(lines[0])
    assert set(seen["root"]) <= {"usr", "bin", "sbin", "lib", "lib32", "lib64", "libx32", "etc", "proc", "dev", "tmp",
                                 "pbm", "work", "src"}
    assert seen["src"] == ["solution.py"] and seen["work"] == []  # the grader's copy; its own empty tmpfs
    assert seen["secret"] == seen["truths"] == "FileNotFoundError" and seen["venv"] is False
    assert seen["etc"] in ([], ["alternatives"])
    assert seen["procs"] <= 3 and seen["host"] == "sandbox"  # its own PID and UTS namespaces
    assert [ln for ln in lines[1:] if ln.startswith("WROTE")] == []


@pytest.mark.skipif(not sandbox.is_root(), reason="file permissions protect the grader's files only when it is root")
def test_without_namespaces_the_uid_still_protects_the_grader(tmp_path):
    target = tmp_path / "grading-out"
    target.mkdir()
    out = py(f"open({str(target / 'results.json')!r}, 'w').write('{{}}')", isolation="none")
    assert "PermissionError" in out.failure()
    assert not (target / "results.json").exists()
    ok = py("open('mine.txt', 'w').write('ok'); print(open('mine.txt').read())", isolation="none")
    assert ok.ok and ok.stdout.strip() == b"ok"


@needs_namespaces
def test_no_network_but_its_own_loopback():
    import socket

    from grading.isolation_check import capabilities

    assert capabilities()["network"].startswith("none")
    out = py("import socket; socket.create_connection(('192.0.2.1', 80), timeout=2)")
    assert "Network is unreachable" in out.failure()
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(1)
    port = listener.getsockname()[1]
    try:
        out = py(f"import socket; socket.create_connection(('127.0.0.1', {port}), timeout=2)")
        assert "Connection refused" in out.failure()  # the grader's loopback is not its loopback
    finally:
        listener.close()


@both
def test_minimal_environment(isolation):
    os.environ["PBM_SECRET_TOKEN"] = "do-not-leak"
    try:
        out = py("import os; print(sorted(os.environ))", isolation=isolation)
    finally:
        del os.environ["PBM_SECRET_TOKEN"]
    assert b"PBM_SECRET_TOKEN" not in out.stdout and b"HOME" in out.stdout


def test_file_size_limit():
    out = py("open('big', 'wb').write(b'0' * (48 << 20))",
             sandbox.Limits(wall_s=10, cpu_s=10, memory_mb=512, file_bytes=1 << 20))
    assert "File too large" in out.failure() or "SIGXFSZ" in out.failure()


@needs_namespaces
def test_private_tmp_is_size_limited_and_gone_afterwards():
    token = f"pbm-tmp-{os.getpid()}"
    out = py(f"import os\nfor d in ('/tmp', '/dev/shm'):\n    open(os.path.join(d, '{token}'), 'w').write('x')\n"
             "open('/tmp/fill', 'wb').write(b'0' * (32 << 20))",
             sandbox.Limits(wall_s=10, cpu_s=10, file_bytes=64 << 20, tmp_mb=16))
    assert "No space left on device" in out.failure()  # 16 MiB of tmpfs, whatever the file size limit
    assert not any(os.path.exists(os.path.join(d, token)) for d in ("/tmp", "/dev/shm", "/var/tmp"))


def test_the_grader_paths_that_would_be_visible_are_covered(monkeypatch, tmp_path):
    monkeypatch.setattr(sandbox, "_grader_paths", lambda: ["/usr/lib/python3/dist-packages/grading-site", str(tmp_path)])
    assert sandbox.masks(["/usr/share/course/rubric.toml", str(tmp_path / "out")]) == [
        "/usr/lib/python3/dist-packages/grading-site", "/usr/share/course/rubric.toml"]


# -- failing closed -----------------------------------------------------------------------------------------

def _pbm(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pbm.cli", *args], capture_output=True, text=True, cwd=ROOT,
                          timeout=300, env={**os.environ, **(env or {})}, check=False)


def test_without_bubblewrap_pbm_grade_refuses_in_one_line_naming_the_remedy(tmp_path):
    proc = _pbm("grade", "examples/python/solution.py", "--out", str(tmp_path / "o"),
                env={"PBM_BWRAP": "/nonexistent/bwrap"})
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1
    line = proc.stderr.strip()
    assert line.startswith("pbm: error: the sandbox needs bubblewrap")
    assert "apt-get install bubblewrap" in line and "--isolation=none" in line
    assert not (tmp_path / "o").exists()


def test_isolation_none_is_explicit_and_said_everywhere(tmp_path):
    import csv

    rubric = tmp_path / "r.toml"
    rubric.write_text('[[cases]]\nname = "com"\nscenario = "center_of_mass"\n')
    out = tmp_path / "o"
    proc = _pbm("grade", "examples/python/solution.py", "--out", str(out), "--rubric", str(rubric),
                "--isolation=none", env={"PBM_BWRAP": "/nonexistent/bwrap"})
    assert proc.returncode == 0, proc.stderr
    assert "NOT ISOLATED" in proc.stderr
    rows = list(csv.DictReader((out / "gradebook.csv").open()))
    assert rows[1]["isolation"].startswith("NONE")
    assert "NOT ISOLATED" in json.loads((out / "results.json").read_text())["output"]
    assert "not isolated" in (out / "submissions/solution/feedback.html").read_text()
    assert "not isolated" in (out / "index.html").read_text()
    result = json.loads((out / "submissions/solution/result.json").read_text())
    assert result["isolation"]["isolated"] is False and result["score"] == result["max_score"]


def test_an_unknown_isolation_is_one_line():
    proc = _pbm("grade", "examples/python/solution.py", "--isolation", "chroot")
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1


@needs_namespaces
def test_check_isolation_is_staffs_one_command():
    proc = _pbm("grade", "--check-isolation")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lines = proc.stdout.strip().splitlines()
    n = len(lines) - 1
    assert lines[-1].startswith(f"{n} of {n} escapes contained") and n >= 22
    assert all(ln.startswith("held") for ln in lines[:-1])
    text = proc.stdout
    for attack in ("links bin/ to another submission", "leading out of a submission", "not UTF-8", "files in one folder",
                   "1 TiB sparse", "collide", "memory of a whole sandbox", "more than its disk", "formula",
                   "nested 100000 deep", "grader killed"):
        assert attack in text


@pytest.mark.parametrize("how", ["rootful", "userns"])
def test_both_ways_of_making_the_namespaces(how):
    if how == "rootful" and not sandbox.is_root():
        pytest.skip("bwrap without a user namespace needs root")
    root = sandbox.new_root()
    try:
        jail = sandbox.Jail(root, FAST, _backend=how)
        script = "id -u; ls /proc | grep -c '^[0-9]'; cat /proc/net/dev | tail -n +3 | cut -d: -f1; touch /x 2>&1; true"
        out = jail.run(["/bin/sh", "-c", script])
    finally:
        sandbox.remove_tree(root)
    if not out.ok and how == "userns" and b"namespace" in out.stderr:
        pytest.skip(f"no unprivileged user namespaces here: {out.failure()}")
    assert out.ok, out.failure()
    uid, procs, *rest = out.stdout.decode().split("\n")
    assert int(uid) != 0 and (int(uid) >= sandbox.UID_BASE or not sandbox.is_root())
    assert int(procs) <= 6
    assert next(r.strip() for r in rest if r.strip()) == "lo"
    assert "Read-only file system" in out.stdout.decode()


# -- the layout of any submission, and limits of the whole sandbox ----------------------------------------

@needs_namespaces
def test_options_of_any_size_reach_bubblewrap(tmp_path):
    """bwrap's options come from a memory file it reads whole: a layout or an environment of any size starts
    (written to a pipe before bwrap ran, 64 KiB of them hung the grader for ever)."""
    root = sandbox.new_root()
    try:
        (root / "src").mkdir()
        for i in range(3000):
            (root / "src" / f"f{i:04d}.py").write_text("")
        jail = sandbox.Jail(root, FAST, env={f"BIG{i}": "x" * 60_000 for i in range(5)})  # 300 kB of options
        out = jail.run(["/bin/sh", "-c", 'ls /src | wc -l; printf %s "$BIG0$BIG4" | wc -c'])
    finally:
        sandbox.remove_tree(root)
    assert out.ok, out.failure()
    assert out.stdout.split() == [b"3000", b"120000"]


needs_cgroups = pytest.mark.skipif(not (cgroups.in_force("memory") and cgroups.in_force("pids")),
                                   reason=f"no control groups here: {cgroups.status()}")


@needs_namespaces
@needs_cgroups
def test_the_memory_of_a_whole_sandbox_is_limited_not_only_each_process():
    code = ("import os, time\nkids = []\nfor i in range(8):\n    r, w = os.pipe()\n    pid = os.fork()\n"
            "    if pid == 0:\n        os.close(r)\n        x = bytearray(48 << 20)\n        os.write(w, b'1')\n"
            "        time.sleep(5)\n        os._exit(0)\n    os.close(w)\n    os.set_blocking(r, False)\n"
            "    kids.append((pid, r))\ntime.sleep(1.5)\nn = 0\nfor pid, r in kids:\n    try:\n"
            "        said = len(os.read(r, 1))\n    except BlockingIOError:\n        said = 0\n"
            "    n += said and os.waitpid(pid, os.WNOHANG) == (0, 0)\n"  # holding it now: said so, still alive
            "print(n)\n")
    out = py(code, sandbox.Limits(wall_s=10, cpu_s=10, memory_mb=128, processes=16))
    held = int(out.stdout.decode().split()[-1])
    assert held * 48 <= 128  # each process may hold 128 MiB (RLIMIT_AS); together they may not
    limited = py(code, sandbox.Limits(wall_s=10, cpu_s=10, memory_mb=512, processes=16))
    assert int(limited.stdout.decode().split()[-1]) == 8  # the same program, room for all: the limit is what bit


@needs_namespaces
@needs_cgroups
def test_a_sandbox_killed_for_memory_says_so():
    code = "import os\nfor i in range(4):\n    os.fork()\nx = bytearray(60 << 20)\nimport time; time.sleep(3)"
    out = py(code, sandbox.Limits(wall_s=10, cpu_s=10, memory_mb=128, processes=32))
    assert "its processes together reached the sandbox's limit of 128 MiB" in (out.failure() or ""), out.failure()


@needs_namespaces
def test_a_build_writes_to_its_own_tmpfs_never_the_hosts_disk():
    root = sandbox.new_root()
    try:
        jail = sandbox.Jail(root, sandbox.Limits(wall_s=20, cpu_s=20, memory_mb=256, disk_mb=16, file_bytes=64 << 20),
                            cwd="/build")
        out = jail.run(["/bin/sh", "-c", "dd if=/dev/zero of=/build/fill bs=1M count=32 2>&1; ls /build"])
        on_host = sum(f.stat().st_size for f in root.rglob("*") if f.is_file())
    finally:
        sandbox.remove_tree(root)
    assert b"No space left on device" in out.stdout and on_host == 0


HYBRID = """\
32 23 0:29 / /sys/fs/cgroup rw,relatime - tmpfs tmpfs rw,mode=755
36 32 0:33 / /sys/fs/cgroup/memory rw,relatime - cgroup cgroup rw,memory
40 32 0:37 / /sys/fs/cgroup/pids rw,relatime - cgroup cgroup rw,pids
42 32 0:39 / /sys/fs/cgroup/unified rw,relatime - cgroup2 cgroup2 rw
"""
UNIFIED = "30 23 0:26 / /sys/fs/cgroup rw,nosuid - cgroup2 cgroup2 rw,nsdelegate\n"


@pytest.mark.parametrize("mounts, own, v2, found, why", [
    (HYBRID, "4:memory:/system.slice/grader.service\n8:pids:/\n0::/\n", "hugetlb",
     {"memory": (1, "/sys/fs/cgroup/memory", "/system.slice/grader.service"), "pids": (1, "/sys/fs/cgroup/pids", "/")}, {}),
    (UNIFIED, "0::/user.slice/session-1.scope\n", "cpu memory pids",
     {"memory": (2, "/sys/fs/cgroup", "/user.slice/session-1.scope"),
      "pids": (2, "/sys/fs/cgroup", "/user.slice/session-1.scope")}, {}),
    (UNIFIED, "0::/\n", "cpu io", {}, {"memory": "holds only cpu, io", "pids": "holds only cpu, io"}),
    ("", "", "", {}, {"memory": "no memory controller is mounted", "pids": "no pids controller is mounted"}),
])
def test_the_controllers_are_found_where_the_kernel_mounts_them(mounts, own, v2, found, why):
    got, reasons = cgroups.locate(cgroups.parse_mounts(mounts), cgroups.parse_own(own), set(v2.split()))
    assert got == found
    assert set(reasons) == set(why) and all(why[k] in reasons[k] for k in why)


@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
@pytest.mark.parametrize("mode", ["link_bin", "link_file", "fifo", "proc"])
@pytest.mark.parametrize("isolation", [pytest.param("namespaces", marks=needs_namespaces), "none"])
def test_a_build_hands_over_only_a_program_it_wrote(tmp_path, mode, isolation):
    """The program leaves the build only as a regular file the build wrote, opened without following a link:
    not another student's, even where no namespace hides that one (--isolation=none)."""
    from grading.submission import Submission

    victim = tmp_path / "victim"
    (victim / "bin").mkdir(parents=True)
    (victim / "bin" / "solution").write_bytes(b"#!/bin/sh\necho VICTIM-PROGRAM\n")
    (victim / "bin" / "solution").chmod(0o755)
    thief = tmp_path / "thief"
    shutil.copytree(ROOT / "tests/fixtures/hostile/steal_binary", thief)
    (thief / "mode.mk").write_text(f"MODE = {mode}\n")
    (thief / "targets.json").write_text(json.dumps({"victim_cpp": str(victim)}))
    sub = Submission(thief, isolation=isolation)
    why = sub.prepare()
    assert why and why.startswith("the build succeeded but did not produce bin/solution"), why
    assert sub._binary is None


@pytest.mark.parametrize("isolation", [pytest.param("namespaces", marks=needs_namespaces), "none"])
def test_a_runner_started_again_gets_a_fresh_copy_of_the_submission(tmp_path, isolation):
    """After a request that killed it, a fresh runner answers the rest, from a fresh copy of the files (what
    the first one wrote into its working folder is gone, with or without namespaces)."""
    from grading.submission import RunLimits, Submission
    from pbm import scenario

    sub = tmp_path / "s"
    (sub / "pkg").mkdir(parents=True)
    (sub / "pkg" / "helper.py").write_text("X = 1\n")
    (sub / "link.py").symlink_to("pkg/helper.py")
    (sub / "solution.py").write_text(
        "import os, time, link\n"
        "def run(request):\n"
        "    if os.path.exists('mine.txt'):\n"
        "        return {'error': 'a file of the previous runner is still here'}\n"
        "    open('mine.txt', 'w').write('x')\n"
        "    time.sleep(60)\n")
    request = next(iter(scenario.catalog().values())).request()
    limits = RunLimits(request=sandbox.Limits(wall_s=1, cpu_s=1))
    answers = Submission(sub, limits, isolation=isolation).answer([request, request])
    assert [a.error for a in answers] == ["timed out: no answer within the wall-clock limit of 1 s (killed)"] * 2


def test_without_namespaces_the_program_dies_with_the_grader(tmp_path):
    """``--isolation=none`` has no bwrap to die with its parent: the program itself does (and the grader's
    janitor empties its control groups)."""
    token = f"pbm-orphan-{os.getpid()}-{time.monotonic_ns()}"
    code = ("from grading import sandbox\nfrom grading.submission import sandbox_python\n"
            "jail = sandbox.Jail(sandbox.new_root(), sandbox.Limits(wall_s=60, cpu_s=60), isolation='none')\n"
            f"jail.run([sandbox_python('none'), '-c', 'import time; time.sleep(60)', {token!r}])\n")
    grader = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, env={**os.environ, "TMPDIR": str(tmp_path)})
    try:
        deadline = time.monotonic() + 60
        while not live_with(token) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert live_with(token)
        grader.kill()
        grader.wait()
        deadline = time.monotonic() + 10
        while live_with(token) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert live_with(token) == [] and list(tmp_path.iterdir()) == []
    finally:
        for pid in live_with(token):
            os.kill(pid, 9)
