"""Grade one submission against a plan: the unit of work a batch sends to its workers.

:func:`grade_submission` builds the submission (if it is C++), asks it every request of the plan in
one go, scores each case (:mod:`grading.scoring`) and renders the feedback page.  It never raises for
anything the submission does; the report it returns is plain JSON data (plus the page's HTML).
"""

from __future__ import annotations

import time
from typing import Any

from pbm.errors import PbmError
from pbm.protocol import Result

from . import __version__ as GRADER_VERSION
from . import sandbox
from .plan import Plan
from .scoring import grade_cases
from .submission import Submission, SubmissionEngine, fingerprint, locate


def submission_fingerprint(path: str, plan: Plan, isolation: str = "namespaces") -> str:
    """What a finished result depends on: the submission's files, the rubric, the grader's version, the
    sandbox's revision and, when it was graded without namespaces, that (a later isolated run grades it
    again)."""
    fp = f"{fingerprint(locate(path))[:32]}-{plan.digest[:16]}-{GRADER_VERSION}-{sandbox.REVISION}"
    return fp if isolation == "namespaces" else f"{fp}-isolation={isolation}"


def isolation_record(isolation: str) -> dict[str, Any]:
    """What every report says about the sandbox it was graded in."""
    return {"mode": isolation, "isolated": isolation == "namespaces", "note": sandbox.describe(isolation)}


def grade_submission(path: str, sub_id: str, plan: Plan, html: bool = True,
                     build_cache: str | None = None, display: str | None = None, isolation: str = "namespaces",
                     private: tuple[str, ...] = ()) -> dict[str, Any]:
    """The report of one submission: cases, score, build log, timings (and ``html`` if asked).

    ``build_cache``: a folder (not writable by submissions) where successful C++ builds are kept by the
    hash of their sources and toolchain, so a resubmission or a regrade does not compile again.
    ``display``: how the report names the submission (default: ``path``).
    ``isolation``: ``"namespaces"`` (bubblewrap; a PbmError naming the remedy if this machine cannot) or
    ``"none"`` (accepted explicitly; the report says so).  ``private``: more of the grader's paths (the
    rubric, the output folder) that the sandbox must cover should they lie where it can see.
    """
    t0 = time.perf_counter()
    limits = plan.rubric.limits.run_limits()
    sandbox.require(isolation)
    report: dict[str, Any] = {"id": sub_id, "path": display or path, "rubric": plan.rubric.title,
                              "fingerprint": submission_fingerprint(path, plan, isolation),
                              "grader_version": GRADER_VERSION, "isolation": isolation_record(isolation),
                              "kind": None, "build": None, "error": None, "cases": []}
    try:
        engine = SubmissionEngine(path, limits, build_cache, isolation=isolation, private=private)
    except PbmError as exc:
        report["error"] = str(exc)
        engine = None
    if engine is not None:
        sub: Submission = engine.submission
        report["kind"] = sub.kind
        try:
            why = sub.prepare()
            if sub.kind == "make":
                report["build"] = {"ok": why is None, "message": why, "log": sub.build_log,
                                   "cached": sub.build_cached}
            if why:
                report["error"] = why
            keyed = plan.requests()
            results = engine.run_many([r for _, r in keyed])
            by_key: dict[str, Result | BaseException] = {k: r for (k, _), r in zip(keyed, results)}
        finally:
            sub.close()
    else:
        by_key = {}
    report["cases"] = grade_cases(plan, by_key, PbmError(report["error"] or "not run"))
    for graded in report["cases"]:
        outcome = by_key.get(graded["name"])
        if not graded["hidden"] and isinstance(outcome, Result) and outcome.trajectory:
            graded["_plot"] = outcome.trajectory  # for the page only, not stored
    report["score"] = sum(c["score"] for c in report["cases"])
    report["max_score"] = sum(c["max_score"] for c in report["cases"])
    report["execution_time"] = time.perf_counter() - t0
    if html:
        from .feedback import render

        report["html"] = render(report, plan)
    for c in report["cases"]:
        c.pop("_plot", None)
    return report


def failed_report(path: str, sub_id: str, plan: Plan, why: str, isolation: str = "namespaces") -> dict[str, Any]:
    """A zero-score report for a submission whose grading itself failed (the batch goes on)."""
    try:
        fp = submission_fingerprint(path, plan, isolation)
    except (PbmError, OSError):
        fp = None
    cases = []
    for case in plan.cases:
        cases.append({"name": case.spec.name, "model": case.model, "label": case.label, "title": case.title,
                      "hidden": case.spec.hidden, "status": "error", "message": why,
                      "accuracy": {"points": 0.0, "max": case.spec.points, "checks": []},
                      "fidelity": ({"points": 0.0, "max": case.spec.fidelity_points, "passed": False,
                                    "message": why} if case.time_stepped and case.spec.fidelity_points else None),
                      "score": 0.0, "max_score": case.max_points})
    return {"id": sub_id, "path": path, "rubric": plan.rubric.title, "fingerprint": fp,
            "grader_version": GRADER_VERSION, "isolation": isolation_record(isolation), "kind": None, "build": None,
            "error": why, "cases": cases, "score": 0.0, "max_score": sum(c["max_score"] for c in cases), "execution_time": 0.0}
