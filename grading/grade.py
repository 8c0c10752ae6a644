"""Grade one submission against a plan: the unit of work a batch sends to its workers.

:func:`grade_submission` builds the submission (if it is C++), asks it every request of the plan in
one go, scores each case (:mod:`grading.scoring`) and renders the feedback page.  It never raises for
anything the submission does; the report it returns is plain JSON data (plus the page's HTML), with every
string neutralised (:func:`grading.neutral.report`): the pages, the gradebook, Gradescope's output and the
terminal are all made from it.  The submission is read once, here (:func:`grading.admission.walk`), and
graded from that snapshot.
"""

from __future__ import annotations

import time
from typing import Any

from pbm.errors import PbmError
from pbm.protocol import Result

from . import __version__ as GRADER_VERSION
from . import admission, cgroups, neutral, sandbox
from .admission import Snapshot
from .plan import Plan
from .scoring import grade_cases
from .submission import Submission, SubmissionEngine


def submission_fingerprint(path: str, plan: Plan, isolation: str = "namespaces", snapshot: Snapshot | None = None) -> str:
    """What a finished result depends on: the submission's files (its walk's digest: ``snapshot``, or a walk
    made here that keeps nothing), the rubric, the grader's version, the sandbox's revision and, when it was
    graded without namespaces, that (a later isolated run grades it again)."""
    snap = snapshot or admission.walk(path, plan.rubric.limits.run_limits().admission, keep=False)
    fp = f"{snap.digest[:32]}-{plan.digest[:16]}-{GRADER_VERSION}-{sandbox.REVISION}"
    return fp if isolation == "namespaces" else f"{fp}-isolation={isolation}"


def isolation_record(isolation: str) -> dict[str, Any]:
    """What every report says about the sandbox it was graded in."""
    return {"mode": isolation, "isolated": isolation == "namespaces", "note": sandbox.describe(isolation),
            "whole_sandbox": cgroups.status()}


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
    report: dict[str, Any] = {"id": sub_id, "path": neutral.name(display or path), "rubric": plan.rubric.title,
                              "fingerprint": None, "grader_version": GRADER_VERSION,
                              "isolation": isolation_record(isolation), "kind": None, "build": None, "error": None,
                              "left_out": [], "cases": []}
    engine = None
    try:
        snapshot = admission.walk(path, limits.admission)
        report["fingerprint"] = submission_fingerprint(path, plan, isolation, snapshot)
        report["left_out"] = snapshot.left_out_text()
        engine = SubmissionEngine(path, limits, build_cache, isolation=isolation, private=private, snapshot=snapshot)
    except PbmError as exc:
        report["error"] = str(exc)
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
            report["error"] = report["error"] or sub.start_error
        finally:
            sub.close()
    else:
        by_key = {}
    # every case graded, the likely causes named across each model's cases (grading.scoring.grade_cases)
    for graded in grade_cases(plan, by_key, PbmError(report["error"] or "not run")):
        graded = neutral.report(graded)
        outcome = by_key.get(graded["name"])
        if not graded["hidden"] and isinstance(outcome, Result) and outcome.trajectory:
            graded["_plot"] = outcome.trajectory  # for the page only, not stored
        report["cases"].append(graded)
    report["score"] = sum(c["score"] for c in report["cases"])
    report["max_score"] = sum(c["max_score"] for c in report["cases"])
    report["execution_time"] = time.perf_counter() - t0
    report.update(neutral.report({k: v for k, v in report.items() if k != "cases"}))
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
    return neutral.report({"id": sub_id, "path": neutral.name(path), "rubric": plan.rubric.title, "fingerprint": fp,
                           "grader_version": GRADER_VERSION, "isolation": isolation_record(isolation), "kind": None,
                           "build": None, "error": why, "left_out": [], "cases": cases, "score": 0.0,
                           "max_score": sum(c["max_score"] for c in cases), "execution_time": 0.0})
