"""Score one case of one submission: accuracy against the truth, fidelity against the lecture's scheme.

Accuracy uses the scenario's checks (``comparisons.evaluate``: metric ≤ bound, bounds derived in the
model's truth, ``models/``).  Each check earns an equal share of the case's points:
:func:`credit` is 1 within the bound, falls linearly to 0 at ``multiple`` × bound, and is 0 beyond,
for a non-finite metric, or when the submission gave no valid answer.

Fidelity (time-stepped cases) compares the submission with the model's lecture scheme (its spec's
``schemes``: the reference implementation, the slides' semi-implicit Euler) at the same dt.  The same
scheme evaluated in another language or another order of operations differs only by rounding, so the bound is the accumulated round-off
:func:`comparisons.theory.roundoff` (4 ε per step on the largest quantity); any other scheme differs
by O(dt) and fails.  This is what catches explicit Euler on free fall, whose error has the same size as
semi-implicit Euler's (with the opposite sign) and so passes the accuracy bound.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from comparisons import theory
from comparisons.run import complete_record, record_for
from pbm import registry
from pbm import scenario as catalog
from pbm.errors import PbmError
from pbm.protocol import Result, Unsupported

from . import compare, diagnosis, signature
from .plan import FLOAT32, Plan, PlannedCase


def credit(value: float, bound: float, multiple: float) -> float:
    """1 within ``bound``, linear down to 0 at ``multiple·bound``, 0 beyond or for NaN."""
    if value is None or not math.isfinite(value):
        return 0.0
    if value <= bound:
        return 1.0
    if bound <= 0 or value >= multiple * bound:
        return 0.0
    return (multiple * bound - value) / ((multiple - 1.0) * bound)


def _as_float(x: Any) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def accuracy(case: PlannedCase, result: Result, multiple: float) -> tuple[float, list[dict[str, Any]], dict]:
    """(points, check lines, record) for a valid result."""
    sc = catalog.get(case.spec.scenario)
    rec = complete_record(record_for(sc, case.request, result.engine), sc, case.request, result, truth=case.truth,
                          trajectories=False)
    lines = []
    factor = case.spec.tolerance_factor
    multiple = case.spec.partial_credit_multiple or multiple
    # the truth's checks, and those only the lecture's own scheme meets (graded here, not in the report)
    lecture = [{"metric": name, "value": (rec.get("metrics") or {}).get(name, math.nan), "bound": tol.bound,
                "why": tol.why} for name, tol in case.truth.lecture_tolerances.items()]
    for c in [*rec.get("checks", []), *lecture]:
        v, b = _as_float(c["value"]), _as_float(c["bound"]) * factor
        why = c["why"] if factor == 1.0 else f"{c['why']}; × {factor:g} (the rubric's tolerance_factor)"
        lines.append({"metric": c["metric"], "value": v if math.isfinite(v) else None, "bound": b,
                      "credit": credit(v, b, multiple), "why": why})
    if rec.get("status") != "ok" or not lines:
        return 0.0, lines, rec
    share = case.spec.points / len(lines)
    return sum(share * ln["credit"] for ln in lines), lines, rec


def fidelity(case: PlannedCase, result: Result) -> dict[str, Any]:
    """Compare with every lecture scheme of the model at the same dt (its spec's ``schemes``): passed when
    one matches to round-off, which is named; else the largest difference, the bound and where, per scheme."""
    schemes = registry.model(case.model).schemes
    refs = case.references or {schemes[0].name: case.reference}
    tried = [(scheme, _compare(case, result, refs[scheme.name])) for scheme in schemes if scheme.name in refs]
    dt = case.request.dt
    for scheme, cmp in tried:
        if cmp["where"] is None:
            return {"passed": True, "diff": cmp["diff"], "bound": cmp["bound"], "scheme": scheme.name,
                    "message": f"matches {scheme.label} (the {scheme.implementation} implementation at dt = {dt:g} s)"
                               f" to round-off: largest difference {cmp['diff']:.2g} (allowed {cmp['bound']:.2g})",
                    "hidden_message": f"matches {scheme.label} at this case's dt to round-off"}
    floats = registry.model(case.model).course_floats
    for key, ref in refs.items():  # the course's own single-precision constants: the same scheme
        name, _, param = key.partition(FLOAT32)
        scheme = next((s for s in schemes if s.name == name), None)
        if not param or scheme is None:
            continue
        cmp = _compare(case, result, ref)
        if cmp["where"] is None:
            note = (f"{param} in single precision, as {floats.get(param, 'the course declares it')}: a float keeps 7"
                    " digits of the request's value; a double keeps them all")
            return {"passed": True, "diff": cmp["diff"], "bound": cmp["bound"], "scheme": scheme.name,
                    "message": f"matches {scheme.label} with {note} (the {scheme.implementation} implementation at"
                               f" dt = {dt:g} s, {param} rounded to float32) to round-off: largest difference"
                               f" {cmp['diff']:.2g} (allowed {cmp['bound']:.2g})",
                    "hidden_message": f"matches {scheme.label} at this case's dt to round-off, with {note}"}
    scheme, cmp = tried[0]
    closest = min((c for _, c in tried), key=lambda c: len(c["keys"]))  # what differs from the nearest scheme
    if len(tried) == 1:
        message = (f"differs from {scheme.label} at the same dt = {dt:g} s (the {scheme.implementation}"
                   f" implementation): {cmp['where']} (allowed: round-off, {cmp['bound']:.2g})")
        hidden = f"differs from {scheme.label} at this case's dt beyond round-off: {cmp['what']} departs first"
    else:
        message = (f"matches none of the schemes the slides present for it at the same dt = {dt:g} s: "
                   + "; ".join(f"against {s.label}, {c['where']}" for s, c in tried)
                   + f" (allowed: round-off, {cmp['bound']:.2g})")
        hidden = ("matches none of the schemes the slides present for it at this case's dt: "
                  + "; ".join(f"against {s.label}, {c['what']} departs first" for s, c in tried))
    return {"passed": False, "diff": cmp["diff"], "bound": cmp["bound"], "scheme": None, "message": message,
            "hidden_message": hidden, "where": closest["where"], "step": closest["step"], "keys": closest["keys"]}


def _compare(case: PlannedCase, result: Result, ref: dict[str, Any]) -> dict[str, Any]:
    """{diff, bound, where, what, step, keys}: the submission's answer against one scheme's (grading.compare)."""
    return compare.difference(case, {"values": result.values, "trajectory": result.trajectory}, ref)


def _failure(case: PlannedCase, exc: BaseException) -> dict[str, Any]:
    status = "not implemented" if isinstance(exc, Unsupported) else "error"
    return {"status": status, "message": str(exc)}


def grade_case(case: PlannedCase, outcome: Result | BaseException, half: Result | BaseException | None,
               multiple: float) -> dict[str, Any]:
    """Everything the feedback and the gradebook need about one case (JSON-ready)."""
    spec = case.spec
    out: dict[str, Any] = {
        "name": spec.name, "model": case.model, "label": case.label, "title": case.title, "hidden": spec.hidden,
        "scenario": spec.scenario, "dt": case.request.dt, "duration": case.request.duration,
        "accuracy": {"points": 0.0, "max": spec.points, "checks": []},
        "fidelity": ({"points": 0.0, "max": spec.fidelity_points, "passed": False, "message": ""}
                     if case.time_stepped and spec.fidelity_points else None),
        "signature": None, "first_wrong": None, "differs": [], "mistake": None, "wall_s": None,
    }
    if isinstance(outcome, BaseException):
        out.update(_failure(case, outcome))
        if out["fidelity"] is not None:
            out["fidelity"]["message"] = "no valid answer to compare"
        return _total(out)
    out["status"], out["message"] = "ok", ""
    out["wall_s"] = outcome.wall_s
    pts, lines, rec = accuracy(case, outcome, multiple)
    out["accuracy"].update(points=pts, checks=lines)
    if rec.get("status") != "ok":
        out.update(status="error", message=rec.get("reason") or "the result could not be evaluated")
    fid_ok = True
    if out["fidelity"] is not None:
        fid = fidelity(case, outcome)
        fid_ok = fid["passed"]
        out["fidelity"].update(fid, points=spec.fidelity_points if fid["passed"] else 0.0)
    model = registry.model(case.model)
    if case.predictions and model.signature is not None:
        keys = model.signature.series
        err = signature.error_series(outcome.trajectory, case.truth, keys)
        err_half = None
        if isinstance(half, Result) and case.half_truth is not None:
            err_half = signature.error_series(half.trajectory, case.half_truth, keys)
        if err is not None:
            scale = max(float(np.max(np.abs(np.asarray(s, dtype=float)))) for s in case.truth.series.values())
            sig = signature.analyse(case.label, keys, err, case.predictions, err_half,
                                    theory.roundoff(case.request.steps, scale))
            out["signature"] = sig.to_json()
    hidden_first = None
    if pts < spec.points - 1e-12 or not fid_ok:
        t = case.request.sample_times()
        out["first_wrong"] = (signature.first_wrong_series(model, outcome.trajectory, case.truth, t,
                                                           case.request.sample_steps())
                              or signature.first_wrong_value(model, outcome.values, case.truth))
        hidden_first = signature.first_wrong_hidden(model, outcome.trajectory, case.truth, t)
        # what differs from the lecture's scheme (the first scheme; fidelity already compared every one)
        fid = out["fidelity"] or {}
        out["differs"] = fid.get("keys") or min((_compare(case, outcome, ref)["keys"] for ref in case.references.values()),
                                                key=len)
    if spec.hidden:
        out["hints"] = _hidden_hints(out, hidden_first)
    return _total(out)


def grade_cases(plan: Plan, outcomes: dict[str, Result | BaseException], missing: BaseException | None = None,
                names: set[str] | None = None) -> list[dict[str, Any]]:
    """Every case of the plan (or those in ``names``) graded from the submission's ``outcomes`` (case name, or
    name + '@half' → its result or why it has none), then each model's likely cause named across its cases
    (:func:`grading.diagnosis.name_causes`)."""
    multiple = plan.rubric.scoring.partial_credit_multiple
    missing = missing or PbmError("not run")
    graded = []
    for case in plan.cases:
        if names is not None and case.spec.name not in names:
            continue
        outcome = outcomes.get(case.spec.name, missing)
        half = outcomes.get(case.spec.name + "@half") if case.half_request is not None else None
        graded.append(grade_case(case, outcome, half, multiple))
    diagnosis.name_causes(plan, graded, outcomes)
    return graded


def _hidden_hints(out: dict[str, Any], first: str | None) -> list[str]:
    """What a hidden case tells its student beyond the score, with nothing of its inputs: the checks short
    of their bounds, where it leaves the lecture's schemes, the error signature, what goes wrong first.
    (The likely cause is the case's ``mistake``, already worded for a hidden case.)"""
    if out.get("status") != "ok":
        return []
    hints = []
    short = [f"{ln['metric']} ({100 * ln['credit']:.0f} % credit)" for ln in out["accuracy"]["checks"]
             if ln["credit"] < 1]
    if short:
        hints.append("checks short of their bounds: " + ", ".join(short))
    fid = out.get("fidelity")
    if fid and not fid["passed"]:
        hints.append(fid.get("hidden_message") or "not the lecture's scheme at this case's dt")
    if out.get("signature") and not out["signature"]["exact"]:
        hints.append(f"error signature: {out['signature']['message']}")
    if first:
        hints.append(first)
    return hints


def _total(out: dict[str, Any]) -> dict[str, Any]:
    fid = out["fidelity"]
    out["score"] = out["accuracy"]["points"] + (fid["points"] if fid else 0.0)
    out["max_score"] = out["accuracy"]["max"] + (fid["max"] if fid else 0.0)
    return out
