"""Grading throughput: submissions per minute for a batch of copies of the example implementations, and the
sandbox's own cost against a bare run of the same programs.

Each copy is a separate submission (its own folder, sandbox, child processes, feedback page), graded with
the default rubric by ``grading.batch.grade_batch`` on local worker processes — the same path as
``pbm grade --workers N``, with its default isolation (bubblewrap namespaces).  The plan (truths, reference
runs) is computed once per batch and timed separately.

The sandbox's overhead is measured in the same run, each figure against a bare run of the same program
(no bwrap, no uid of its own, no rlimits): per start of the request runner (bwrap, the uid, the rlimits),
per request (one JSON line each way, a Python submission and an executable), and per ``make`` of the C++
example.  Medians of interleaved repetitions; the spread (min–max of the difference) says how much of it
is noise.  Figures depend on the machine and on what else runs on it: compare them within one run.
"""

from __future__ import annotations

import json
import os
import shutil
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

from pbm.executor import default_workers

ROOT = Path(__file__).resolve().parent.parent


def _copies(kind: str, n: int, where: Path, distinct: bool) -> list[str]:
    """n copies of an example; ``distinct`` makes every copy's sources differ (a comment), as a class's do."""
    src = ROOT / "examples" / ("python/solution.py" if kind == "python" else "cpp/solution")
    out = []
    for i in range(n):
        if kind == "python":
            dst = where / f"student{i:03d}.py"
            shutil.copyfile(src, dst)
            if distinct:
                dst.write_text(dst.read_text() + f"\n# student {i}\n")
        else:
            dst = where / f"student{i:03d}"
            shutil.copytree(src, dst, ignore=shutil.ignore_patterns("bin", "*.o"))
            if distinct:
                main = dst / "main.cpp"
                main.write_text(main.read_text() + f"\n// student {i}\n")
        out.append(str(dst))
    return out


# -- the sandbox against a bare run ------------------------------------------------------------------------

def _runner(root: Path, mode: str, sandboxed: bool):
    """A request runner (grading.child_runner) on a trivial submission, in the sandbox or bare."""
    from grading import sandbox
    from grading.submission import _hello, _runner_source, sandbox_python
    from pbm import child

    (root / "pbm" / "runner.py").write_bytes(_runner_source())
    lim = sandbox.Limits(wall_s=10, cpu_s=10)
    place = (lambda p: p) if sandboxed else (lambda p: str(root / p.lstrip("/")))
    config = {"memory_mb": lim.memory_mb, "processes": lim.processes, "file_mb": 16, "stdout_bytes": lim.output_bytes,
              "reap": sandboxed}
    if mode == "python":  # as the grader stages one: its copy in src, copied into the working folder at start
        (root / "src").mkdir()
        (root / "src" / "solution.py").write_text("def run(request):\n    return {'values': {'x': 1.0}}\n")
        target, config["src"] = "solution.py", place("/src")  # in its working folder
    else:
        (root / "pbm" / "solution").write_text("#!/bin/sh\ncat > /dev/null\necho '{\"values\": {\"x\": 1.0}}'\n")
        os.chmod(root / "pbm" / "solution", 0o555)
        target = place("/pbm/solution")
    argv = [sandbox_python("namespaces"), "-I", "-S", place("/pbm/runner.py"), mode, target, json.dumps(config)]
    if sandboxed:
        jail = sandbox.Jail(root, lim)
        return child.JsonLineChild(argv, lim.child(), hello=_hello, launch=jail.launch)
    return child.JsonLineChild(argv, lim.child(), hello=_hello, cwd=str(root / "work"))


def _start_and_requests(mode: str, sandboxed: bool, n: int) -> tuple[float, float]:
    """(seconds to start the runner and hear it, seconds per request) for one runner."""
    from grading import sandbox

    root = sandbox.new_root("pbm-bench-")
    try:
        runner = _runner(root, mode, sandboxed)
        t0 = time.perf_counter()
        hello = runner.start()
        t_start = time.perf_counter() - t0
        assert hello.ok, hello.failure
        req = {"model": "center_of_mass", "params": {}}
        t0 = time.perf_counter()
        for i in range(n):
            reply = runner.request({"i": i, "request": req})
            assert reply.ok, reply.failure
        per = (time.perf_counter() - t0) / n
        runner.close(grace_s=0.2)
        return t_start, per
    finally:
        sandbox.remove_tree(root)


def _build(sandboxed: bool) -> float:
    """Seconds for one ``make`` of the C++ example: as the grader builds (the walk, the copy, the sandbox, the
    program back through the runner) or bare (make in a copy)."""
    from grading import sandbox
    from grading.submission import Submission

    example = ROOT / "examples" / "cpp" / "solution"
    if sandboxed:
        sub = Submission(example)
        t0 = time.perf_counter()
        assert sub.prepare() is None, sub.build_error
        return time.perf_counter() - t0
    root = sandbox.new_root("pbm-bench-build-")
    try:
        src = root / "build" / "src"
        shutil.copytree(example, src, ignore=shutil.ignore_patterns("bin", "*.o"))
        t0 = time.perf_counter()
        ok = subprocess.run(["make", "-s"], cwd=src, capture_output=True, check=False).returncode == 0
        assert ok and (src / "bin" / "solution").is_file()
        return time.perf_counter() - t0
    finally:
        sandbox.remove_tree(root)


def _ms(x: float) -> str:
    return f"{1000 * x:.2f}"


def sandbox_overhead(quick: bool) -> None:
    from grading import sandbox

    if sandbox.backend() is None:
        print(f"sandbox overhead: not measured ({sandbox.unavailable()})")
        return
    reps, n = (3, 100) if quick else (7, 400)
    rows = []
    for mode, label in (("python", "Python runner"), ("exec", "executable runner")):
        bare, boxed = [], []
        for _ in range(reps):  # interleaved, so a change in the machine's load hits both
            bare.append(_start_and_requests(mode, False, n))
            boxed.append(_start_and_requests(mode, True, n))
        for k, what in ((0, "per start"), (1, "per request")):
            b = statistics.median(x[k] for x in bare)
            s = statistics.median(x[k] for x in boxed)
            diffs = [y[k] - x[k] for x, y in zip(bare, boxed)]
            rows.append((f"{label}, {what}", s, b, min(diffs), max(diffs)))
    builds_bare, builds_boxed = [], []
    for _ in range(2 if quick else 5):
        builds_bare.append(_build(False))
        builds_boxed.append(_build(True))
    diffs = [y - x for x, y in zip(builds_bare, builds_boxed)]
    rows.append(("make of the C++ example", statistics.median(builds_boxed), statistics.median(builds_bare),
                 min(diffs), max(diffs)))
    print(f"\nsandbox overhead ({sandbox.describe('namespaces').split(':')[0]}), against a bare run of the same"
          f" program; medians of {reps} interleaved repetitions ({n} requests each), builds of {len(diffs)}:")
    print(f"{'':<34}{'sandboxed ms':>14}{'bare ms':>10}{'overhead ms':>13}{'spread ms':>18}")
    for label, s, b, lo, hi in rows:
        print(f"{label:<34}{_ms(s):>14}{_ms(b):>10}{_ms(s - b):>13}{_ms(lo) + ' .. ' + _ms(hi):>18}")
    print("per start: bwrap's namespaces and mounts, the run's uid and rlimits, the interpreter; a submission"
          " starts one runner (again only after a failure that killed it)")


# -- throughput --------------------------------------------------------------------------------------------

def bench(quick: bool) -> None:
    from grading.batch import grade_batch
    from grading.plan import build
    from grading.rubric import load

    n = 10 if quick else 50
    workers = min(2, default_workers())
    t0 = time.perf_counter()
    plan = build(load())
    t_plan = time.perf_counter() - t0
    print(f"default rubric: {len(plan.cases)} cases, {len(plan.requests())} requests per submission;"
          f" plan (truths, reference runs, predictions) {t_plan:.2f} s, once per batch")
    print(f"{n} copies per kind, {workers} worker processes on {os.cpu_count()} cores, load average"
          f" {os.getloadavg()[0]:.1f} before (a shared machine: figures are noisy)")
    print(f"{'submission':<22}{'copies':>8}{'wall s':>10}{'per minute':>12}{'s each (CPU of a worker)':>26}")
    runs = [("python", True, False, "Python (stdlib)"),
            ("cpp", True, False, "C++17, each built"),
            ("cpp", False, True, "C++17, build cache")]
    for kind, distinct, cache, label in runs:
        with tempfile.TemporaryDirectory(prefix="pbm-bench-") as tmp:
            tmpdir = Path(tmp)
            (tmpdir / "subs").mkdir()
            paths = _copies(kind, n, tmpdir / "subs", distinct)
            t0 = time.perf_counter()
            summary = grade_batch(paths, plan, tmpdir / "out", executor="process", workers=workers, regrade=True,
                                  build_cache=cache)
            wall = time.perf_counter() - t0
            full = sum(1 for r in summary.reports if abs(r["score"] - r["max_score"]) < 1e-9)
            each = sum(r["execution_time"] for r in summary.reports) / len(summary.reports)
            print(f"{label:<22}{n:>8}{wall:>10.1f}{60 * n / wall:>12.1f}{each:>26.2f}"
                  f"   full marks: {full}/{n}")
    print("each built: every copy's sources differ (as in a class), so every copy runs make; build cache:"
          " identical copies, one make, the rest reuse it (resubmissions, regrades)")
    print(f"load average {os.getloadavg()[0]:.1f} after")
    sandbox_overhead(quick)
