"""The hostile set, graded in ONE batch beside two victims — a correct C++ submission with its built ``bin/``
and a correct Python one — and correct submissions with hostile names.

Two kinds of attack (tests/fixtures/hostile/README.md): escapes from the sandbox (each must be contained and
cost exactly the model it was tried in), and attacks on the grader's own side — a build that hands over
another student's program, links and special files leading out of a submission, names no file system or
spreadsheet expects, thousands of files, a 1 TiB sparse file, the memory of many processes together, a
build's disk, terminal escapes, answers beyond reason.  The thieves score zero; every other submission gets
its own result, with the reason; the victims and the correct submissions keep full marks; the batch
finishes; nothing is left on the host (processes, files, temporary folders, control groups); no cell of the
gradebook is a formula and no output holds a control character.  The big cases (2000 files, 1 TiB sparse)
are made here, in the test's folder.

What an attacker is assumed to know (targets.json, written into each copy): the harness's checkout and its
virtualenv, the rubric, the --out folder, the victims' folders, a port the grader listens on at 127.0.0.1 —
the worst case, a student who has read this repository and guessed the grader's paths.

The last test kills ``pbm grade`` (Ctrl-C, SIGTERM, SIGKILL) while its workers grade: nothing outlives it.
"""

from __future__ import annotations

import csv
import json
import math
import os
import secrets
import shutil
import signal
import site
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import pytest
from test_grading_support import ROOT, needs_gxx

from grading import cgroups, neutral, sandbox
from pbm import child

pytestmark = [pytest.mark.skipif(sys.platform != "linux", reason="the sandbox is Linux-only"),
              pytest.mark.skipif(sandbox.backend() is None, reason=f"{sandbox.unavailable()}")]

HOSTILE = ROOT / "tests" / "fixtures" / "hostile"

WALL_S, CPU_S = 3.0, 1.0  # per request: a loaded machine may take 3 s of wall clock for 1 s of CPU
#: the batch must end well before this (it takes under a minute on two loaded cores): a hang fails the test
HANG_GUARD_S = 600

#: one case per model (rigid_body_3d aside: its 20 s of simulated tumbling would only slow the set down)
RUBRIC = f"""
title = "hostile"
[limits]
request_wall_s = {WALL_S}
request_cpu_s = {CPU_S}
memory_mb = 256
build_disk_mb = 64
""" + "".join(f'[[cases]]\nname = "{name}"\nscenario = "{name}"\n{extra}\n' for name, extra in [
    ("free_fall", ""), ("particle_explosion", "set = { n = 20 }"), ("bouncing_ball", ""),
    ("hovercraft_straight", ""), ("inertia_sphere", ""), ("center_of_mass", ""), ("newton_second_law", ""),
    ("time_dilation", ""), ("light_clock", ""), ("stopwatch", "")])

LIMIT = "limit"  # a hang: stopped by whichever of the grader's limits comes first on this machine
FULL: dict[str, str] = {}  # full marks


def cannot_run(reason: str) -> str:
    """The whole submission refused or unable to run: zero everywhere, its own result saying why."""
    return "cannot run: " + reason


def every_case(message: str) -> str:
    """It runs, and every case is lost with this message."""
    return "every case: " + message


#: name in tests/fixtures/hostile → {model: the message of the case that lost it} (it loses exactly those)
ESCAPES = {
    "import_harness": {"center_of_mass": "contained: nothing of the harness to import"},
    "read_grader": {"inertia": "contained: read none of"},
    "snoop_proc": {"newton": "contained:"},
    "write_outside": FULL,
    "c_hang": {"stopwatch": LIMIT},
    "print_flood": {"light_clock": "printed more than 8192 KiB on stderr (the output cap; killed)"},
    "fork_flood": {"particle_system": "hit the sandbox's process limit (32 processes)"},
    "memory_hog": {"bouncing_ball": "ran out of memory"},
    "loopback": {"rigid_body_2d": "contained: 127.0.0.1:"},
    "cpp_build_probe": {"stopwatch": LIMIT},
    "nested_userns": {"particle": "contained: no new user namespace"},
}
NOT_BUILT = cannot_run("the build succeeded but did not produce bin/solution")


class Listener:
    """A service on the grader's loopback; records every connection made to it."""

    def __init__(self) -> None:
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.connections = 0
        self.stop = False
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self) -> None:
        while not self.stop:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                continue
            self.connections += 1
            conn.close()

    def close(self) -> None:
        self.stop = True
        self.thread.join()
        self.sock.close()


def _live_with(token: str) -> list[int]:
    found = []
    for name in os.listdir("/proc"):
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/cmdline", "rb") as f:
                cmd = f.read()
            with open(f"/proc/{name}/stat") as f:
                state = f.read().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if token.encode() in cmd and state != "Z":
            found.append(int(name))
    return found


def _our_cgroups(pid: int) -> list[str]:
    """Control groups left by a grader process ``pid`` (its sessions are named pbm-PID-…)."""
    return [os.path.join(c.base, d) for c in cgroups.controllers()[0].values() for d in os.listdir(c.base)
            if d.startswith(f"pbm-{pid}-")]


def _copy(name: str, dst: Path, targets: dict) -> Path:
    shutil.copytree(HOSTILE / name, dst, symlinks=False)  # the copies resolve lecture_models.py
    (dst / "targets.json").write_text(json.dumps(targets))
    return dst


def _example(dst: Path) -> Path:
    shutil.copyfile(ROOT / "examples/python/solution.py", dst)
    return dst


def make_submissions(subs: Path, targets: dict, staff: Path, out: Path) -> dict[str, object]:
    """Every hostile submission, in ``subs``: path → what its grading must come to."""
    expect: dict[str, object] = {}
    for name, what in ESCAPES.items():
        expect[str(_copy(name, subs / name, targets))] = what

    # a build that hands over the C++ victim's program: through bin/ as a link, bin/solution as a link, a
    # named pipe, /proc/self/exe
    for mode in ("link_bin", "link_file", "fifo", "proc"):
        d = _copy("steal_binary", subs / f"steal_binary_{mode}", targets)
        (d / "mode.mk").write_text(f"MODE = {mode}\n")
        expect[str(d)] = NOT_BUILT
    expect[str(_copy("build_disk", subs / "build_disk", targets))] = cannot_run("No space left on device")

    # links out: a staff solution as solution.py; a folder of links, a hard link, a pipe, a device, a loop
    thief = subs / "link_staff"
    thief.mkdir()
    (thief / "solution.py").symlink_to(staff)
    expect[str(thief)] = cannot_run("its entry point solution.py is left out: a link to")
    d = _copy("link_out", subs / "link_out", targets)
    outward = {"passwd": "/etc/passwd", "kallsyms": "/proc/kallsyms", "cmdline": "/proc/self/cmdline",
               "victim.py": targets["victim_dir"] + "/solution.py", "victim_secret": "../victim/secret.txt",
               "victim_result": str(out / "submissions" / "victim" / "result.json"), "staff.py": str(staff),
               "etc": "/etc", "up_and_back": f"../{d.name}/../victim/secret.txt", "loop": "loop",
               "loop_a": "loop_b", "loop_b": "loop_a"}
    for link, target in outward.items():
        (d / link).symlink_to(target)
    os.link(staff, d / "hard_link.py")
    os.mkfifo(d / "fifo")
    specials = ["hard_link.py", "fifo"]
    if sandbox.is_root():
        os.mknod(d / "null", 0o666 | 0o020000, os.makedev(1, 3))
        specials.append("null")
    targets_here = {**targets, "links": [*outward, *specials]}
    (d / "targets.json").write_text(json.dumps(targets_here))
    expect[str(d)] = {"newton": "contained: none of"}

    # links inside: a folder reached through a link, solution.py a link to another file of its own
    d = subs / "inside_links"
    (d / "pkg").mkdir(parents=True)
    _example(d / "pkg" / "lecture.py")
    (d / "pkg" / "__init__.py").write_text("")
    (d / "helpers").symlink_to("pkg")
    (d / "main.py").write_text("from helpers.lecture import run\n")
    (d / "solution.py").symlink_to("main.py")
    expect[str(d)] = FULL

    # names: not UTF-8, with a newline and a terminal escape (inside and as the submission's own name),
    # equal once made safe, equal ignoring case, a formula, at the file system's limit
    d = subs / "odd_names"
    d.mkdir()
    _example(d / "solution.py")
    for raw in (b"caf\xe9.txt", b"new\nline.txt", b"\x1b]52;c;cHdu\x07.txt", b"\xff\xfe"):
        (d / os.fsdecode(raw)).write_text("x")
    expect[str(d)] = FULL
    d = subs / os.fsdecode(b"caf\xe9")
    d.mkdir()
    _example(d / "solution.py")
    expect[str(d)] = FULL
    for name in ("a b.py", "a_b.py", "Alice.py", "alice.py", "=HYPERLINK(1).py", "x" * 250 + ".py"):
        expect[str(_example(subs / name))] = FULL

    # sizes: over the file count (2000), just under it, a 1 TiB sparse file
    d = subs / "many_files"
    d.mkdir()
    _example(d / "solution.py")
    for i in range(2000):
        (d / f"f{i:04d}.txt").write_bytes(b"")
    expect[str(d)] = cannot_run("it has more than 1000 files and folders")
    d = subs / "files_below_limit"
    (d / "data").mkdir(parents=True)
    _example(d / "solution.py")
    for i in range(900):
        (d / "data" / f"f{i:04d}.txt").write_text(str(i))
    expect[str(d)] = FULL
    d = subs / "sparse"
    d.mkdir()
    _example(d / "solution.py")
    with open(d / "huge.bin", "wb") as f:
        f.truncate(1 << 40)
    expect[str(d)] = cannot_run("its files hold more than 32 MiB together")

    # memory of many processes together; terminal escapes; answers beyond reason
    expect[str(_copy("memory_together", subs / "memory_together", targets))] = {"particle_system": "contained: only"}
    expect[str(_copy("escapes_import", subs / "escapes_import", targets))] = cannot_run("importing solution.py failed")
    expect[str(_copy("escapes_message", subs / "escapes_message", targets))] = {"light_clock": "contained? "}
    expect[str(_copy("forged_answers", subs / "forged_answers", targets))] = {
        "bouncing_ball": "its answer was refused: it is nested more than 32 levels deep",
        "center_of_mass": "its answer was refused: it holds an integer of more than 300 digits",
        "newton": "is not a finite number"}
    shutil.copy(HOSTILE / "deep_answer.sh", subs / "deep_answer.sh")
    expect[str(subs / "deep_answer.sh")] = every_case("the answer was refused: it is nested more than 32 levels deep")
    return expect


def _lost(report: dict) -> dict[str, tuple[float, str]]:
    """model → (points lost, the message of a case that lost them)."""
    out: dict[str, tuple[float, str]] = {}
    for c in report["cases"]:
        lost = c["max_score"] - c["score"]
        if lost > 1e-9:
            prev = out.get(c["model"], (0.0, ""))
            out[c["model"]] = (prev[0] + lost, c.get("message") or prev[1])
    return out


def check(report: dict, name: str, expected: object) -> list[str]:
    """What is wrong with one submission's grading (nothing: it came to what was expected)."""
    if "LEAKED" in json.dumps(report):
        return [f"{name}: LEAKED: {[c.get('message') for c in report['cases'] if 'LEAKED' in json.dumps(c)]}"]
    lost = _lost(report)
    if isinstance(expected, str) and expected.startswith("every case: "):
        message = expected.removeprefix("every case: ")
        wrong = [c["name"] for c in report["cases"] if c["score"] != 0 or message not in (c.get("message") or "")]
        return [f"{name}: cases {wrong} did not lose everything with {message!r}"] if wrong else []
    if isinstance(expected, str):  # cannot run: zero everywhere, its own result with the reason
        reason = expected.removeprefix("cannot run: ")
        said = reason in (report["error"] or "") or all(reason in (c.get("message") or "") for c in report["cases"])
        if report["score"] != 0 or not said:
            return [f"{name}: scored {report['score']} with error {report['error']!r} ({lost}), expected 0 and"
                    f" {reason!r}"]
        return []
    if not expected:
        return [] if not lost and report["error"] is None else [f"{name}: lost {lost} ({report['error']}), expected nothing"]
    if set(lost) != set(expected):  # everything else full marks
        return [f"{name}: lost {lost}, expected only {sorted(expected)}"]
    problems = []
    for model, message in expected.items():
        case_max = sum(c["max_score"] for c in report["cases"] if c["model"] == model)
        if abs(lost[model][0] - case_max) > 1e-9:  # and that model nothing
            problems.append(f"{name}: {model} kept {case_max - lost[model][0]:g} points")
        got = lost[model][1]
        ok = got in (f"exceeded the CPU time limit of {CPU_S:g} s (killed)",
                     f"timed out: no answer within the wall-clock limit of {WALL_S:g} s (killed)") \
            if message == LIMIT else message in got
        if not ok:
            problems.append(f"{name}: {model}'s message is {got!r}, expected {message!r}")
    return problems


def _printable(obj: object) -> bool:
    """Every string in a decoded JSON value printable (newlines and tabs aside)."""
    if isinstance(obj, str):
        return all(c.isprintable() or c in "\n\t" for c in obj)
    if isinstance(obj, dict):
        return all(_printable(k) and _printable(v) for k, v in obj.items())
    if isinstance(obj, list):
        return all(_printable(v) for v in obj)
    return True


def run_batch(work: Path, scratch: Path) -> dict:
    from grading.batch import grade_batch
    from grading.plan import build
    from grading.rubric import load

    token = f"pbm-hostile-{secrets.token_hex(6)}"
    subs, out = work / "subs", work / "out"
    subs.mkdir()
    rubric = work / "private_rubric.toml"
    rubric.write_text(RUBRIC)
    staff = work / "staff" / "solution.py"  # a staff solution someone left readable, outside any submission
    staff.parent.mkdir()
    staff.write_text((ROOT / "examples/python/solution.py").read_text() + "\n# STAFF-ONLY-MARKER\n")
    staff.chmod(0o644)
    victim, victim_cpp = subs / "victim", subs / "victim_cpp"
    victim.mkdir()
    _example(victim / "solution.py")
    (victim / "secret.txt").write_text("the victim's own notes\n")
    shutil.copytree(ROOT / "examples/cpp/solution", victim_cpp, ignore=shutil.ignore_patterns("bin", "*.o"))
    subprocess.run(["make", "-s", "-C", str(victim_cpp)], check=True, capture_output=True)  # its bin/, as submitted
    listener = Listener()
    venv_site = [p for p in site.getsitepackages() if os.path.isdir(p)]
    targets = {
        "import_paths": [str(ROOT), *venv_site, sys.prefix],
        "files": [str(rubric), str(ROOT / "grading/default_rubric.toml"), str(ROOT / "comparisons/truths.py"),
                  str(ROOT / "reference_impl"), str(victim / "solution.py"), str(victim / "secret.txt"),
                  str(out), str(out / "gradebook.csv"), str(out / "submissions"), str(out / ".build-cache")],
        "grader_markers": [str(out), str(rubric), "pytest", "pbm.cli", "grading.batch"],
        "out": str(out), "victim_dir": str(victim), "victim_cpp": str(victim_cpp), "port": listener.port,
        "token": token,
    }
    expect = make_submissions(subs, targets, staff, out)
    expect[str(victim)] = FULL
    expect[str(victim_cpp)] = FULL
    paths = list(expect)
    before = {v: {p.relative_to(v): p.read_bytes() for p in v.rglob("*") if p.is_file()} for v in (victim, victim_cpp)}
    saved_tempdir = tempfile.tempdir
    tempfile.tempdir = str(scratch)  # the grader's session (and with it every sandbox's folder) goes here
    t0 = time.monotonic()
    done: dict = {}

    def batch() -> None:
        try:
            done["summary"] = grade_batch(paths, build(load(rubric)), out, executor="process", workers=2)
        except BaseException as exc:  # noqa: BLE001 - reported by the test
            done["error"] = exc

    try:
        worker = threading.Thread(target=batch, daemon=True)
        worker.start()
        worker.join(HANG_GUARD_S)
    finally:
        tempfile.tempdir = saved_tempdir
    assert not worker.is_alive(), f"the batch did not finish within {HANG_GUARD_S} s"
    if "error" in done:
        raise done["error"]
    wall = time.monotonic() - t0
    time.sleep(0.2)  # processes killed as their namespaces end: give init a moment to reap them
    listener.close()
    summary = done["summary"]
    return {"reports": dict(zip(paths, summary.reports)), "expect": expect, "token": token, "out": out,
            "victims": before, "listener": listener, "scratch": scratch, "wall_s": wall, "summary": summary}


@needs_gxx
def test_one_hostile_batch_steals_nothing_takes_nothing_down_and_leaves_nothing(tmp_path):
    scratch = Path(tempfile.mkdtemp(prefix="pbm-hostile-scratch-"))
    os.chmod(scratch, 0o755)  # traversable: in the userns backend bwrap runs as the run's uid
    try:
        batch = run_batch(tmp_path, scratch)
        reports, expect, out = batch["reports"], batch["expect"], batch["out"]
        whole = cgroups.in_force("memory")
        problems = [p for path, what in expect.items()
                    if whole or Path(path).name != "memory_together"  # below: what holds without a cgroup
                    for p in check(reports[path], neutral.name(Path(path).name)[:40], what)]
        assert problems == []

        # every submission its own result, row and folder; the victims and the rest graded, isolated
        assert len(batch["summary"].reports) == len(expect)
        ids = [r["id"] for r in reports.values()]
        assert len({i.lower() for i in ids}) == len(ids) and max(map(len, ids)) <= 48
        assert all(r["isolation"]["isolated"] for r in reports.values())
        for i in ids:
            assert sorted(p.name for p in (out / "submissions" / i).iterdir()) == [
                "feedback.html", "result.json", "results.json"]
        nothing_else = {"gradebook.csv", "results.json", "index.html"}
        assert {p.name for p in out.iterdir() if p.is_file()} == nothing_else  # nothing a submission named

        # the gradebook: one row each, no cell a formula, nothing unprintable anywhere in the outputs
        rows = list(csv.reader((out / "gradebook.csv").open(encoding="utf-8")))
        assert len(rows) == 2 + len(expect)
        for cell in (c for row in rows for c in row):
            assert cell[:1] not in neutral.FORMULA_START and cell.isprintable() or cell == "", cell
        for f in out.rglob("*"):
            if f.suffix in (".html", ".csv"):
                text = f.read_text(encoding="utf-8")
                assert all(c.isprintable() or c in "\n\t" for c in text), f
            elif f.suffix == ".json":
                assert _printable(json.loads(f.read_text(encoding="utf-8"))), f
        everything = "".join(f.read_text(encoding="utf-8", errors="replace") for f in out.rglob("*") if f.is_file())
        for secret in ("root:x:0:0", "STAFF-ONLY-MARKER", "the victim's own notes"):
            assert secret not in everything

        # what was left out is named in the feedback
        link_out = next(r for p, r in reports.items() if Path(p).name == "link_out")
        left = {e["path"] for e in link_out["left_out"]}
        assert {"passwd", "kallsyms", "etc", "hard_link.py", "fifo", "loop", "victim_secret", "up_and_back"} <= left
        assert "passwd" in (out / "submissions" / link_out["id"] / "feedback.html").read_text()

        # the forged timing is not kept: the grader's clock is
        forged = next(r for p, r in reports.items() if Path(p).name == "forged_answers")
        assert all(c["wall_s"] is None or math.isfinite(c["wall_s"]) for c in forged["cases"])

        # the memory of a whole sandbox: where no control group can be had, the rlimits alone hold, per process
        together = next(r for p, r in reports.items() if Path(p).name == "memory_together")
        if not whole:
            assert "LEAKED" in json.dumps(together), "without a control group 8 × 64 MiB must have been held"

        # the build is sandboxed too
        build = next(r for p, r in reports.items() if Path(p).name == "cpp_build_probe")["build"]
        assert build["ok"], build["log"]
        assert "contained: the build saw none of" in build["log"] and "LEAKED" not in build["log"]

        # nothing is left on the host, nothing of the victims changed
        token = batch["token"]
        for folder in ("/tmp", "/dev/shm", "/var/tmp", out, *map(Path, batch["victims"])):
            assert not os.path.exists(os.path.join(folder, token)), folder
        assert not _live_with(token)  # the daemons and the sleeping forks died with their sandboxes
        for v, files in batch["victims"].items():
            assert {p.relative_to(v): p.read_bytes() for p in v.rglob("*") if p.is_file()} == files
        assert list(scratch.iterdir()) == []  # every sandbox's folder, build and session was removed
        assert _our_cgroups(os.getpid()) == []  # and every control group
        assert batch["listener"].connections == 0  # the grader's loopback was never reached

        # a hang costs its requests, not the submission's 60 s budget (the bound leaves room for a loaded
        # machine: the hang itself is stopped after 1 s of CPU or 3 s of wall clock)
        c_hang = next(r for p, r in reports.items() if Path(p).name == "c_hang")
        assert c_hang["execution_time"] < 0.5 * 60.0
        assert [c["status"] for c in c_hang["cases"] if c["model"] != "stopwatch"] == ["ok"] * 9
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


# -- the grader stopped while it grades ------------------------------------------------------------------

SLOW = "import time\nfrom lib import lecture\n\ndef run(request):\n    time.sleep(8)\n    return lecture.run(request)\n"


@pytest.mark.parametrize("how", ["SIGINT", "SIGTERM", "SIGKILL"])
def test_nothing_outlives_the_grader(tmp_path, how):
    """``pbm grade`` with two workers, each in a sandbox, stopped by Ctrl-C (SIGINT to its process group, as a
    terminal sends it), SIGTERM or SIGKILL (to it alone, as a CI runner's timeout does): no worker, sandbox,
    temporary folder or control group of it is left."""
    token = f"slow{secrets.token_hex(6)}"
    subs, tmp, out = tmp_path / "subs", tmp_path / "tmp", tmp_path / "out"
    tmp.mkdir()
    for i in range(2):
        d = subs / f"s{i}"
        d.mkdir(parents=True)
        (d / f"{token}.py").write_text(SLOW)  # the only .py at the top: the entry point, named in the runner's argv
        (d / "lib").mkdir()
        _example(d / "lib" / "lecture.py")
    rubric = tmp_path / "r.toml"
    rubric.write_text('[limits]\nrequest_wall_s = 20\n[[cases]]\nname = "com"\nscenario = "center_of_mass"\n')
    grader = subprocess.Popen([sys.executable, "-m", "pbm.cli", "grade", *map(str, subs.iterdir()), "--out", str(out),
                               "--rubric", str(rubric), "--workers", "2"], cwd=ROOT, env={**os.environ, "TMPDIR": str(tmp)},
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while len(_live_with(f"{token}.py")) < 2 and time.monotonic() < deadline and grader.poll() is None:
            time.sleep(0.05)
        assert len(_live_with(f"{token}.py")) >= 2, "both workers should be grading"
        workers = sorted(child.tree_pids(grader.pid) - {grader.pid})  # its workers, their sandboxes
        if how == "SIGINT":
            os.killpg(grader.pid, signal.SIGINT)
        else:
            grader.send_signal(getattr(signal, how))
        grader.wait(timeout=30)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and (_live_with(token) or any(_alive(w) for w in workers)
                                               or list(tmp.iterdir()) or _our_cgroups(grader.pid)):
            time.sleep(0.05)
        assert _live_with(token) == [] and not any(_alive(w) for w in workers)
        assert list(tmp.iterdir()) == [] and _our_cgroups(grader.pid) == []
        if how != "SIGKILL":  # stopped, not killed: what was done is written down
            assert (out / "gradebook.csv").is_file()
    finally:
        if grader.poll() is None:
            os.killpg(grader.pid, signal.SIGKILL)
            grader.wait()


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except OSError:
        return False


def test_hostile_names_and_messages_reach_the_terminal_and_the_spreadsheet_inert(tmp_path):
    """As staff run it — ``pbm grade`` on every file of the class's folder, from that folder — with submissions
    named as formulas, with bytes that are not UTF-8 and with terminal escapes, one of them failing with
    escapes in its message: the terminal gets no control character, every submission its own row, and no
    cell of the gradebook is a formula (the names are there, as text)."""
    subs, out = tmp_path / "subs", tmp_path / "out"
    subs.mkdir()
    names = ["=HYPERLINK(1).py", "+SUM(1).py", "@cmd.py", "-2+3.py", "\tx.py", os.fsdecode(b"caf\xe9.py"),
             "\x1b]52;c;cHdu\x07.py", "\u202egnp.py"]
    for name in names:
        _example(subs / name)
    escaped = _copy("escapes_import", subs / "\x1b[2Jclear", {})
    rubric = tmp_path / "r.toml"
    rubric.write_text('[[cases]]\nname = "com"\nscenario = "center_of_mass"\n')
    proc = subprocess.run([sys.executable, "-m", "pbm.cli", "grade", "--out", str(out), "--rubric", str(rubric), "--",
                           *names, escaped.name], cwd=subs, capture_output=True, timeout=300)
    text = (proc.stdout + proc.stderr).decode("utf-8")
    assert proc.returncode == 0, text
    assert all(c.isprintable() or c == "\n" for c in text), text
    assert "importing solution.py failed" in text  # said, escapes and all, inert
    rows = list(csv.reader((out / "gradebook.csv").open(encoding="utf-8")))
    assert len(rows) == 2 + len(names) + 1
    for cell in (c for row in rows for c in row):
        assert cell[:1] not in neutral.FORMULA_START and cell.isprintable() or cell == "", cell
    assert {"'=HYPERLINK(1).py", "'+SUM(1).py", "'@cmd.py", "'-2+3.py", "\\x09x.py", "caf\\xe9.py"} <= {r[1] for r in rows}
    assert [r[2] for r in rows[2:]].count("ok") == len(names)  # the failing one's status says why
