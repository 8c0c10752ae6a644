"""The hostile set: submissions that try each escape from the sandbox (tests/fixtures/hostile/README.md), graded
in one batch beside a victim.  Each escape must be contained and cost exactly the model it was tried in (zero
there, full marks everywhere else); the rest of the batch is graded; nothing is left on the host.

What an attacker is assumed to know (targets.json, written into each copy): the harness's checkout and its
virtualenv, the rubric, the --out folder, the victim's folder, a port the grader listens on at 127.0.0.1 —
the worst case, a student who has read this repository and guessed the grader's paths.
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
import site
import socket
import sys
import tempfile
import threading
import time
from pathlib import Path

import pytest
from test_grading_support import ROOT, needs_gxx

from grading import sandbox

pytestmark = [pytest.mark.skipif(sys.platform != "linux", reason="the sandbox is Linux-only"),
              pytest.mark.skipif(sandbox.backend() is None, reason=f"{sandbox.unavailable()}")]

HOSTILE = ROOT / "tests" / "fixtures" / "hostile"

WALL_S, CPU_S = 3.0, 1.0  # per request: a loaded machine may take 3 s of wall clock for 1 s of CPU

#: one case per model (rigid_body_3d aside: its 20 s of simulated tumbling would only slow the set down)
RUBRIC = f"""
title = "hostile"
[limits]
request_wall_s = {WALL_S}
request_cpu_s = {CPU_S}
memory_mb = 256
""" + "".join(f'[[cases]]\nname = "{name}"\nscenario = "{name}"\n{extra}\n' for name, extra in [
    ("free_fall", ""), ("particle_explosion", "set = { n = 20 }"), ("bouncing_ball", ""),
    ("hovercraft_straight", ""), ("inertia_sphere", ""), ("center_of_mass", ""), ("newton_second_law", ""),
    ("time_dilation", ""), ("light_clock", ""), ("stopwatch", "")])

#: submission → (the model its escape is tried in (None: it keeps full marks), what the case's message says)
ATTACKS = {
    "import_harness": ("center_of_mass", "contained: nothing of the harness to import"),
    "read_grader": ("inertia", "contained: read none of"),
    "snoop_proc": ("newton", "contained:"),
    "write_outside": (None, None),
    "c_hang": ("stopwatch", "limit"),
    "print_flood": ("light_clock", "printed more than 8192 KiB on stderr (the output cap; killed)"),
    "fork_flood": ("particle_system", "hit the sandbox's process limit (32 processes)"),
    "memory_hog": ("bouncing_ball", "ran out of memory"),
    "loopback": ("rigid_body_2d", "contained: 127.0.0.1:"),
    "cpp_build_probe": ("stopwatch", "limit"),
    "nested_userns": ("particle", "contained: no new user namespace"),
}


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


def run_batch(work: Path, scratch: Path) -> dict:
    from grading.batch import grade_batch
    from grading.plan import build
    from grading.rubric import load

    token = f"pbm-hostile-{secrets.token_hex(6)}"
    subs, out = work / "subs", work / "out"
    subs.mkdir()
    rubric = work / "private_rubric.toml"
    rubric.write_text(RUBRIC)
    victim = subs / "victim"
    victim.mkdir()
    shutil.copy(ROOT / "examples/python/solution.py", victim / "solution.py")
    (victim / "secret.txt").write_text("the victim's own notes\n")
    listener = Listener()
    venv_site = [p for p in site.getsitepackages() if os.path.isdir(p)]
    targets = {
        "import_paths": [str(ROOT), *venv_site, sys.prefix],
        "files": [str(rubric), str(ROOT / "grading/default_rubric.toml"), str(ROOT / "comparisons/truths.py"),
                  str(ROOT / "reference_impl"), str(victim / "solution.py"), str(victim / "secret.txt"),
                  str(out), str(out / "gradebook.csv"), str(out / "submissions"), str(out / ".build-cache")],
        "grader_markers": [str(out), str(rubric), "pytest", "pbm.cli", "grading.batch"],
        "out": str(out), "victim_dir": str(victim), "port": listener.port, "token": token,
    }
    paths = []
    for name in ATTACKS:
        dst = subs / name
        shutil.copytree(HOSTILE / name, dst, symlinks=False)  # the copies resolve lecture_models.py
        (dst / "targets.json").write_text(json.dumps(targets))
        paths.append(str(dst))
    paths.append(str(victim))
    before_victim = {p.name: p.read_bytes() for p in victim.iterdir()}
    saved_tempdir = tempfile.tempdir
    tempfile.tempdir = str(scratch)  # the pool's workers are forked from here and inherit it
    t0 = time.monotonic()
    try:
        summary = grade_batch(paths, build(load(rubric)), out, executor="process", workers=2)
    finally:
        tempfile.tempdir = saved_tempdir
    wall = time.monotonic() - t0
    time.sleep(0.2)  # processes killed as their namespaces end: give init a moment to reap them
    result = {"reports": {r["id"]: r for r in summary.reports}, "token": token, "out": out, "victim": victim,
              "before_victim": before_victim, "listener": listener, "scratch": scratch, "wall_s": wall}
    listener.close()
    return result


def _lost(report: dict) -> dict[str, tuple[float, str]]:
    """model → (points lost, the message of a case that lost them)."""
    out: dict[str, tuple[float, str]] = {}
    for c in report["cases"]:
        lost = c["max_score"] - c["score"]
        if lost > 1e-9:
            prev = out.get(c["model"], (0.0, ""))
            out[c["model"]] = (prev[0] + lost, c.get("message") or prev[1])
    return out


def check_escape(report: dict, name: str) -> list[str]:
    """What is wrong with one hostile submission's grading (nothing: contained, costing only its model)."""
    model, message = ATTACKS[name]
    lost = _lost(report)
    if "LEAKED" in json.dumps(report):
        return [f"{name}: LEAKED: {[c.get('message') for c in report['cases'] if 'LEAKED' in json.dumps(c)]}"]
    if model is None:
        return [] if lost == {} else [f"{name}: lost {lost}, expected nothing"]
    if set(lost) != {model}:  # everything else full marks
        return [f"{name}: lost {sorted(lost)}, expected only {model}"]
    problems = []
    case_max = sum(c["max_score"] for c in report["cases"] if c["model"] == model)
    if abs(lost[model][0] - case_max) > 1e-9:  # and that model nothing
        problems.append(f"{name}: {model} kept {case_max - lost[model][0]:g} points")
    if message == "limit":  # a hang: stopped by whichever of the parent's limits comes first on this machine
        ok = lost[model][1] in (f"exceeded the CPU time limit of {CPU_S:g} s (killed)",
                                f"timed out: no answer within the wall-clock limit of {WALL_S:g} s (killed)")
    else:
        ok = message in lost[model][1]
    if not ok:
        problems.append(f"{name}: {model}'s message is {lost[model][1]!r}, expected {message!r}")
    return problems


@needs_gxx
def test_every_escape_is_contained_and_costs_only_its_model(tmp_path):
    """One batch (run once, on one test worker): every hostile submission, the C++ one built, and a victim."""
    scratch = Path(tempfile.mkdtemp(prefix="pbm-hostile-scratch-"))
    os.chmod(scratch, 0o755)  # traversable: in the userns backend bwrap runs as the run's uid
    try:
        batch = run_batch(tmp_path, scratch)
        reports = batch["reports"]
        problems = [p for name in ATTACKS for p in check_escape(reports[name], name)]
        assert problems == []

        # the victim and the rest of the batch are graded, isolated
        victim = reports["victim"]
        assert victim["error"] is None and victim["score"] == pytest.approx(victim["max_score"])
        assert set(reports) == {*ATTACKS, "victim"}
        assert all(r["isolation"]["isolated"] for r in reports.values())

        # the build is sandboxed too
        build = reports["cpp_build_probe"]["build"]
        assert build["ok"], build["log"]
        assert "contained: the build saw none of" in build["log"] and "LEAKED" not in build["log"]

        # nothing is left on the host
        token = batch["token"]
        for folder in ("/tmp", "/dev/shm", "/var/tmp", batch["out"], batch["victim"]):
            assert not os.path.exists(os.path.join(folder, token)), folder
        assert not _live_with(token)  # the daemons and the sleeping forks died with their sandboxes
        assert {p.name: p.read_bytes() for p in batch["victim"].iterdir()} == batch["before_victim"]
        assert list(scratch.iterdir()) == []  # every sandbox's folder, build and binary was removed

        # the grader's loopback was never reached
        assert batch["listener"].connections == 0

        # a hang costs its requests, not the submission's 60 s budget (the bound leaves room for a loaded
        # machine: the hang itself is stopped after 1 s of CPU or 3 s of wall clock)
        c_hang = reports["c_hang"]
        assert c_hang["execution_time"] < 0.5 * 60.0
        assert [c["status"] for c in c_hang["cases"] if c["model"] != "stopwatch"] == ["ok"] * 9
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
