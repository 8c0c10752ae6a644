"""pbm.child: the one runner of child processes.  Each tiny stdlib program here breaks one rule (hangs in C
code, floods a stream, crashes, prints garbage, leaves a child behind) and must cost only its own run or
request, with a one-sentence reason, while the parent carries on."""

from __future__ import annotations

import os
import signal
import sys
import time

import pytest

from pbm import child

pytestmark = pytest.mark.skipif(sys.platform != "linux", reason="the process tree is read from /proc")

PY = sys.executable
# generous wall clocks: a loaded 2-core machine may need a second to start an interpreter
FAST = child.Limits(wall_s=10, cpu_s=1.0, stdout_bytes=100_000, stderr_bytes=100_000)

SERVER = r'''
import json, os, sys, time
print(json.dumps({"ready": True, "pid": os.getpid()}), flush=True)
for line in sys.stdin:
    req = json.loads(line)
    op = req.get("op")
    if op == "c_hang":
        sum(range(10 ** 13))  # one C call: no Python signal handler runs until it returns
    elif op == "sleep":
        time.sleep(60)
    elif op == "die":
        os._exit(7)
    elif op == "segv":
        import ctypes; ctypes.string_at(0)
    elif op == "garbage":
        print("hello, parent", flush=True)
        continue
    elif op == "stdout_flood":
        while True: sys.stdout.write("x" * 65536)
    elif op == "stderr_flood":
        while True: sys.stderr.write("y" * 65536)
    elif op == "quiet_exit":
        sys.exit(0)
    elif op == "two_lines":
        print(json.dumps({"first": True}), flush=True)
    elif op == "deep":
        print("[" * 100000 + "]" * 100000, flush=True)
        continue
    elif op == "long_number":
        print('{"x": ' + "7" * 10**6 + "}", flush=True)
        continue
    elif op == "forked_hog":
        if os.fork() == 0:
            os.setsid()
            os.execv(sys.executable, [sys.executable, "-c", "sum(range(10 ** 13))", req["marker"]])
    print(json.dumps({"echo": req, "pid": os.getpid()}), flush=True)
'''


def server(**kw) -> child.JsonLineChild:
    return child.JsonLineChild([PY, "-I", "-S", "-c", SERVER], FAST, hello=True, **kw)


def live_with(marker: str) -> list[int]:
    """Processes (not zombies) anywhere on the machine whose command line contains ``marker``."""
    found = []
    for name in os.listdir("/proc"):
        if name.isdigit() and int(name) != os.getpid():
            try:
                with open(f"/proc/{name}/cmdline", "rb") as f:
                    if marker.encode() in f.read() and alive(int(name)):
                        found.append(int(name))
            except OSError:
                continue
    return found


def alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


# -- one shot --------------------------------------------------------------------------------------------

def test_a_normal_run_gets_its_stdin_and_reports_its_cpu():
    out = child.run([PY, "-c", "import sys; x = sum(range(3 * 10**6)); print(sys.stdin.read()[::-1])"], b"abc", FAST)
    assert out.ok and out.stdout == b"cba\n" and out.returncode == 0
    assert out.failure() is None
    assert 0 < out.cpu_s < FAST.cpu_s and 0 < out.wall_s < FAST.wall_s


def test_a_loop_in_c_code_is_stopped_at_the_cpu_limit():
    out = child.run([PY, "-c", "sum(range(10**13))"], b"", FAST)
    assert out.cpu_exceeded and out.failure() == "exceeded the CPU time limit of 1 s (killed)"
    # the parent looks at the CPU at least every MAX_POLL_S (times the cores it may use) and confirms once;
    # 0.1 s more for a parent that is scheduled late on a loaded machine
    assert FAST.cpu_s <= out.cpu_s < FAST.cpu_s + 2 * child.MAX_POLL_S * os.cpu_count() + 0.1


def test_the_cpu_of_children_counts_too():
    code = ("import os\nfor _ in range(2):\n    if os.fork() == 0:\n        sum(range(10**13))\n"
            "import time; time.sleep(60)")
    out = child.run([PY, "-c", code], b"", FAST)
    assert out.cpu_exceeded, out.failure()


def test_the_wall_clock_kills_a_sleeper():
    t0 = time.monotonic()
    out = child.run([PY, "-c", "import time; time.sleep(60)"], b"", child.Limits(wall_s=0.5))
    assert out.timed_out and out.failure() == "timed out: no answer within the wall-clock limit of 0.5 s (killed)"
    assert time.monotonic() - t0 < 5


@pytest.mark.parametrize("stream", ["stdout", "stderr"])
def test_each_stream_is_capped_as_bytes_arrive(stream):
    out = child.run([PY, "-c", f"import sys\nwhile True: sys.{stream}.write('x' * 65536)"], b"", FAST)
    assert out.overflow == stream
    assert out.failure() == f"printed more than 97 KiB on {stream} (the output cap; killed)"
    assert len(out.stdout if stream == "stdout" else out.stderr) <= FAST.stdout_bytes


def test_exit_status_crash_and_missing_program_are_one_sentence():
    code = "import sys; print('first', file=sys.stderr); print('bad things', file=sys.stderr); sys.exit(3)"
    bad = child.run([PY, "-c", code], b"", FAST)
    assert bad.failure() == "exited with status 3: bad things"
    segv = child.run([PY, "-c", "import ctypes; ctypes.string_at(0)"], b"", FAST)
    assert segv.returncode == -signal.SIGSEGV
    assert segv.failure() == "crashed: killed by SIGSEGV (crash: invalid memory access)"
    missing = child.run(["/no/such/program"], b"", FAST)
    assert missing.start_error and missing.failure().startswith("could not start program: ")


def test_a_background_child_neither_holds_the_parent_nor_survives():
    t0 = time.monotonic()
    code = "import subprocess, sys\np = subprocess.Popen(['/bin/sleep', '30'])\nprint(p.pid, flush=True)"
    out = child.run([PY, "-c", code], b"", FAST)
    assert out.ok and time.monotonic() - t0 < 5
    pid = int(out.stdout)
    time.sleep(0.05)
    assert not alive(pid)


def test_hooks_wrap_and_prepare_the_child(tmp_path):
    marker = tmp_path / "preexec-ran"
    out = child.run(["-c", "import os; print(os.getcwd(), os.environ.get('ONLY'))"], b"", FAST,
                    wrapper=[PY], cwd=tmp_path, env={"ONLY": "this"},
                    preexec=lambda: open(marker, "w").close())
    assert out.ok and out.stdout.split() == [str(tmp_path).encode(), b"this"]
    assert marker.exists()
    seen = []

    def launch(argv):
        seen.append(argv)
        return child.Launch(argv=[PY, "-c", "import sys; sys.exit(128 + 11)"], after_exit=lambda: seen.append("exit"),
                            translate_status=lambda code: -(code - 128) if code > 128 else code)

    out = child.run(["ignored"], b"", FAST, launch=launch)
    assert seen == [["ignored"], "exit"]
    assert out.returncode == -signal.SIGSEGV  # a wrapper's 128 + n is the program's signal n


# -- persistent, one JSON line per request ---------------------------------------------------------------

def test_a_persistent_child_answers_in_turn_and_survives_every_failure():
    with server() as c:
        first = c.request({"op": "echo"})
        assert first.ok and first.started and first.value["echo"] == {"op": "echo"}
        assert c.hello["ready"] is True
        pid = first.value["pid"]
        steady = c.request({"op": "again"})
        assert steady.ok and not steady.started and steady.value["pid"] == pid  # the same child
        expected = {
            "c_hang": "exceeded the CPU time limit of 1 s (killed)",
            "die": "exited with status 7",
            "segv": "crashed: killed by SIGSEGV (crash: invalid memory access)",
            "garbage": "printed something that is not one JSON object per line: 'hello, parent'",
            "stdout_flood": "printed more than 97 KiB on stdout (the output cap; killed)",
            "stderr_flood": "printed more than 97 KiB on stderr (the output cap; killed)",
            "quiet_exit": "exited (status 0) without answering",
        }
        for op, why in expected.items():
            bad = c.request({"op": op})
            assert not bad.ok and bad.failure == why, op
            assert not alive(pid), op  # killed (or dead) with its group
            after = c.request({"op": "after " + op})
            assert after.ok and after.started, op  # a fresh child answers the next request
            pid = after.value["pid"]
        assert c.starts == 1 + len(expected)


def test_a_persistent_request_has_its_own_wall_clock():
    with server() as c:
        t0 = time.monotonic()
        r = c.request({"op": "sleep"}, child.Limits(wall_s=0.5, cpu_s=1))
        assert r.failure == "timed out: no answer within the wall-clock limit of 0.5 s (killed)"
        assert time.monotonic() - t0 < 3
        assert c.request({"op": "ok"}).ok


def test_cpu_spent_by_a_leftover_counts_against_the_next_request():
    """A request that leaves a busy child behind (in a session of its own) does not get that CPU for free."""
    marker = f"pbm-test-hog-{os.getpid()}"
    with server() as c:
        hog = c.request({"op": "forked_hog", "marker": marker})
        assert hog.ok
        time.sleep(0.2)
        nxt = c.request({"op": "sleep"}, child.Limits(wall_s=10, cpu_s=0.5))
        assert nxt.failure == "exceeded the CPU time limit of 0.5 s (killed)"
    # everything it started is gone with it, even what left its session (and so its process group)
    time.sleep(0.05)
    assert not live_with(marker)


def test_an_unrequested_line_restarts_the_child_before_the_next_request():
    with server() as c:
        two = c.request({"op": "two_lines"})
        assert two.ok and two.value == {"first": True}
        time.sleep(0.1)  # the second line is waiting in the pipe
        nxt = c.request({"op": "next"})
        assert nxt.ok and nxt.started and nxt.value["echo"] == {"op": "next"}


def test_a_hello_check_and_a_failed_start_are_reported_as_starts():
    bad = child.JsonLineChild([PY, "-c", "import json; print(json.dumps({'fatal': 'no run()'}))"], FAST,
                              hello=lambda msg: msg.get("fatal"))
    r = bad.request({"op": "x"})
    assert r.start_failed and r.failure == "no run()"
    missing = child.JsonLineChild(["/no/such/program"], FAST, hello=True)
    r = missing.request({})
    assert r.start_failed and r.failure.startswith("could not start program")
    silent = child.JsonLineChild([PY, "-c", "import time; time.sleep(60)"], FAST, hello=True,
                                 start_limits=child.Limits(wall_s=0.3))
    r = silent.request({})
    assert r.start_failed and r.failure == ("could not start: timed out: no answer within the wall-clock limit of"
                                            " 0.3 s (killed)")


def test_close_lets_a_child_exit_on_its_own_and_kills_a_stubborn_one():
    c = server()
    pid = c.request({"op": "x"}).value["pid"]
    c.close()
    assert not c.alive and not alive(pid)
    code = ("import json, os, signal, time\nsignal.signal(signal.SIGTERM, signal.SIG_IGN)\n"
            "print(json.dumps({'pid': os.getpid()}), flush=True)\ntime.sleep(60)")
    stubborn = child.JsonLineChild([PY, "-c", code], FAST, hello=True)
    stubborn.start()
    pid = stubborn.hello["pid"]
    t0 = time.monotonic()
    stubborn.close(grace_s=0.1)
    assert time.monotonic() - t0 < 2 and not alive(pid)


def test_the_module_imports_nothing_above_the_core():
    import ast
    import inspect

    tree = ast.parse(inspect.getsource(child))
    names = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    names |= {n.module.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
    assert not names & {"comparisons", "grading", "reference_impl", "adapters", "reports", "models"}
    assert names <= set(sys.stdlib_module_names) | {"pbm"}


def test_no_limit_means_a_very_long_one():
    """Callers write "no limit" as a huge wall clock (1e9 s) and no CPU limit: waiting must not overflow."""
    forever = child.Limits(wall_s=1e9, cpu_s=None)
    out = child.run([PY, "-c", "import time; time.sleep(1.2); print('late')"], b"", forever)
    assert out.ok and out.stdout == b"late\n"
    with child.JsonLineChild([PY, "-I", "-S", "-c", SERVER], forever, hello=True) as c:
        assert c.request({"op": "x"}).ok


def test_an_answer_beyond_reason_is_refused_with_a_reason_and_the_child_goes_on():
    """A line nested 100 000 deep or holding a million-digit number costs that request, with why; the child
    (it kept to the line protocol) answers the next one."""
    roomy = child.Limits(wall_s=10, cpu_s=5, stdout_bytes=4 << 20)
    with child.JsonLineChild([PY, "-I", "-S", "-c", SERVER], roomy, hello=True) as c:
        deep = c.request({"op": "deep"})
        assert deep.failure == "its answer was refused: it is nested more than 32 levels deep"
        long = c.request({"op": "long_number"})
        assert long.failure == "its answer was refused: it holds an integer of more than 300 digits"
        assert c.request({"op": "x"}).ok and c.starts == 1


def test_a_limit_the_launcher_enforced_is_the_reason_given():
    """``Launch.explain`` (a sandbox's control group, say) names the limit that stopped the run."""
    def launch(argv):
        return child.Launch(argv=argv, explain=lambda: "ran out of memory: the sandbox's limit (killed)")

    killed = child.run([PY, "-c", "import os, signal; os.kill(os.getpid(), signal.SIGKILL)"], b"", FAST, launch=launch)
    assert killed.failure() == "ran out of memory: the sandbox's limit (killed)"
    failed = child.run([PY, "-c", "raise SystemExit(3)"], b"", FAST, launch=launch)
    assert failed.failure() == "exited with status 3; ran out of memory: the sandbox's limit (killed)"
    fine = child.run([PY, "-c", "pass"], b"", FAST, launch=launch)
    assert fine.ok  # a limit that did not stop it is not a failure


def test_a_launch_hook_that_cannot_prepare_the_start_is_a_failed_start():
    def launch(argv):
        raise OSError(28, "No space left on device")

    out = child.run([PY, "-c", "pass"], b"", FAST, launch=launch)
    assert out.failure().startswith("could not start") and out.failure().endswith("No space left on device")
