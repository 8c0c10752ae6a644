"""Grading throughput: submissions per minute for a batch of copies of the example implementations.

Each copy is a separate submission (its own folder, sandbox, child processes, feedback page), graded with
the default rubric by ``grading.batch.grade_batch`` on local worker processes — the
same path as ``pbm grade --workers N``.  The plan (truths, reference runs) is computed once per batch and
timed separately.  Figures depend on the machine and on what else runs on it: compare them within one run.
"""

from __future__ import annotations

import os
import shutil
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
    print(f"{n} copies per kind, {workers} worker processes on {os.cpu_count()} cores"
          " (shared machine: figures are noisy)")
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
