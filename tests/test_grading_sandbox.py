"""The sandbox: limits, clean-up, isolation.  Each program here breaks one rule and must be stopped with a
clear reason while the grader carries on."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import pytest

from grading import sandbox
from grading.submission import sandbox_python

pytestmark = pytest.mark.skipif(sys.platform != "linux", reason="the sandbox is Linux-only")

FAST = sandbox.Limits(wall_s=2.0, cpu_s=2.0, memory_mb=256, processes=16, output_bytes=1 << 20)


def py(code: str, tmp: Path, limits: sandbox.Limits = FAST, stdin: bytes = b"") -> sandbox.Outcome:
    lease = sandbox.sandbox_uid()
    ws = sandbox.workspace(lease)
    try:
        return sandbox.run([sandbox_python(), "-I", "-S", "-c", code], limits, cwd=ws, stdin=stdin, owner=lease)
    finally:
        if lease is not None:
            lease.release()
        sandbox.remove_tree(ws)


def test_a_normal_program_runs_and_gets_its_stdin(tmp_path):
    out = py("import sys; print(sys.stdin.read()[::-1])", tmp_path, stdin=b"abc")
    assert out.ok and out.stdout.strip() == b"cba"
    assert out.failure() is None


def test_exit_status_and_stderr_tail_are_reported(tmp_path):
    out = py("import sys; print('first', file=sys.stderr); print('bad things', file=sys.stderr); sys.exit(3)",
             tmp_path)
    assert out.failure() == "exited with status 3: bad things"


def test_wall_clock_limit_kills_a_sleeper(tmp_path):
    t0 = time.perf_counter()
    out = py("import time; time.sleep(60)", tmp_path, sandbox.Limits(wall_s=0.5, cpu_s=5))
    assert time.perf_counter() - t0 < 5
    assert out.timed_out and "wall-clock limit of 0.5 s" in out.failure()


def test_cpu_limit_stops_a_busy_loop(tmp_path):
    out = py("while True: pass", tmp_path, sandbox.Limits(wall_s=20, cpu_s=1))
    assert "CPU time limit of 1 s" in out.failure()
    assert out.cpu_s >= 0.9


def test_memory_limit(tmp_path):
    out = py("x = bytearray(1 << 30)", tmp_path)
    assert "MemoryError" in out.failure()


def test_output_cap(tmp_path):
    out = py("import sys\nwhile True: sys.stdout.write('x' * 65536)", tmp_path,
             sandbox.Limits(wall_s=10, cpu_s=10, output_bytes=100_000))
    assert out.output_overflow and "more than 97 KiB" in out.failure()
    assert len(out.stdout) == 100_000


def test_crash_is_named(tmp_path):
    out = py("import ctypes; ctypes.string_at(0)", tmp_path)
    assert out.failure().startswith("crashed: killed by SIGSEGV")


@pytest.mark.skipif(not sandbox.is_root(), reason="RLIMIT_NPROC per submission needs the root grader's uid switch")
def test_fork_bomb_is_contained_and_cleaned_up(tmp_path):
    code = ("import os, time\n"
            "n = 0\n"
            "try:\n"
            "    while True:\n"
            "        if os.fork() == 0:\n"
            "            time.sleep(60); os._exit(0)\n"
            "        n += 1\n"
            "except OSError:\n"
            "    print(n)\n")
    lease = sandbox.sandbox_uid()
    ws = sandbox.workspace(lease)
    try:
        out = sandbox.run([sandbox_python(), "-I", "-S", "-c", code], FAST, cwd=ws, owner=lease)
        assert out.ok and 0 < int(out.stdout) < FAST.processes  # the limit stopped it
    finally:
        lease.release()  # kills every process of the uid
        sandbox.remove_tree(ws)
    # killed: only zombies may remain until init reaps them (they count against that uid's
    # RLIMIT_NPROC meanwhile, which is why a uid is not handed out again soon)
    assert not [p for p in Path("/proc").iterdir() if p.name.isdigit() and _live_with_uid(p, lease.uid)]


def _live_with_uid(proc: Path, uid: int) -> bool:
    try:
        return proc.stat().st_uid == uid and (proc / "stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_a_background_child_does_not_hold_the_grader(tmp_path):
    t0 = time.perf_counter()
    out = py("import subprocess, sys\n"
             "subprocess.Popen(['/bin/sleep', '30'], start_new_session=True)\n"
             "print('done')", tmp_path, sandbox.Limits(wall_s=10, cpu_s=10))
    assert out.ok and out.stdout.strip() == b"done"
    assert time.perf_counter() - t0 < 5


@pytest.mark.skipif(not sandbox.is_root(), reason="file permissions protect the grader's files only when it is root")
def test_the_submission_cannot_write_outside_its_folder(tmp_path):
    target = tmp_path / "grading-out"
    target.mkdir()
    out = py(f"open({str(target / 'results.json')!r}, 'w').write('{{}}')", tmp_path)
    assert "PermissionError" in out.failure()
    assert not (target / "results.json").exists()
    ok = py("open('mine.txt', 'w').write('ok'); print(open('mine.txt').read())", tmp_path)
    assert ok.ok and ok.stdout.strip() == b"ok"


def test_no_network_where_the_kernel_allows_it(tmp_path):
    if "none" not in sandbox.capabilities()["network"]:
        pytest.skip(sandbox.capabilities()["network"])
    out = py("import socket; socket.create_connection(('192.0.2.1', 80), timeout=2)", tmp_path)
    assert "Network is unreachable" in out.failure()


def test_minimal_environment(tmp_path):
    os.environ["PBM_SECRET_TOKEN"] = "do-not-leak"
    try:
        out = py("import os; print(sorted(os.environ))", tmp_path)
    finally:
        del os.environ["PBM_SECRET_TOKEN"]
    assert b"PBM_SECRET_TOKEN" not in out.stdout and b"HOME" in out.stdout


def test_file_size_limit(tmp_path):
    out = py("open('big', 'wb').write(b'0' * (64 << 20))", tmp_path,
             sandbox.Limits(wall_s=10, cpu_s=10, memory_mb=512, file_bytes=1 << 20))
    assert "File too large" in out.failure() or "SIGXFSZ" in out.failure()
