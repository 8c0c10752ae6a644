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
from pbm.protocol import Result, Unsupported

from . import constants, diagnosis, signature
from .plan import FLOAT32, PlannedCase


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
    for c in rec.get("checks", []):
        v, b = _as_float(c["value"]), _as_float(c["bound"]) * factor
        why = c["why"] if factor == 1.0 else f"{c['why']}; × {factor:g} (the rubric's tolerance_factor)"
        lines.append({"metric": c["metric"], "value": v if math.isfinite(v) else None, "bound": b,
                      "credit": credit(v, b, multiple), "why": why})
    if rec.get("status") != "ok" or not lines:
        return 0.0, lines, rec
    share = case.spec.points / len(lines)
    return sum(share * ln["credit"] for ln in lines), lines, rec


def _first_difference(key: str, a: np.ndarray, b: np.ndarray, bound: float,
                      t: np.ndarray | None) -> tuple[str, str] | None:
    """('position y at t = 0.001 s differs by 4.9e-06', 'position y') — the first sample (or entry)
    beyond ``bound``, and what it is without its time and size (for a hidden case)."""
    d = np.abs(a - b)
    name = key.replace("_", " ")
    if t is None:  # a value: a number, a vector, or a list of rows
        flat = np.atleast_1d(d)
        if flat.ndim == 1:
            over = np.nonzero(flat > bound)[0]
            if not len(over):
                return None
            i = int(over[0])
            comp = f" {signature.COMPONENTS[i]}" if 1 < len(flat) <= 4 and key.startswith("final") else (
                f"[{i}]" if len(flat) > 1 else "")
            return f"{name}{comp} differs by {flat[i]:.3g}", f"{name}{comp}"
        rows = flat.max(axis=1)
        over = np.nonzero(rows > bound)[0]
        if not len(over):
            return None
        i = int(over[0])
        comp = signature.COMPONENTS[int(np.argmax(flat[i]))]
        return f"{name}[{i}] {comp} differs by {rows[i]:.3g}", f"{name}[{i}] {comp}"
    rows = d if d.ndim == 1 else d.max(axis=1)
    over = np.nonzero(rows > bound)[0]
    if not len(over):
        return None
    i = int(over[0])
    comp = "" if d.ndim == 1 else f" {signature.COMPONENTS[int(np.argmax(d[i]))]}"
    return f"{name}{comp} at t = {t[i]:.4g} s differs by {rows[i]:.3g}", f"{name}{comp}"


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
            "hidden_message": hidden}


def _compare(case: PlannedCase, result: Result, ref: dict[str, Any]) -> dict[str, Any]:
    """{diff, bound, where}: the largest difference from one scheme's answer, the round-off bound, and the
    first sample (or entry) beyond it, None when there is none."""
    vkeys, tkeys = registry.model(case.model).fidelity
    pairs: list[tuple[str, Any, Any, bool]] = [(k, (result.trajectory or {}).get(k), (ref["trajectory"] or {})[k], True)
                                               for k in tkeys]
    pairs += [(k, result.values.get(k), ref["values"][k], False) for k in vkeys]
    scale = max((float(np.max(np.abs(np.asarray(r, dtype=float)))) for _, _, r, _ in pairs if np.size(r)),
                default=1.0)
    bound = theory.roundoff(case.request.steps, scale)
    t = case.request.sample_times()
    worst, where = 0.0, None
    for key, got, want, is_series in pairs:
        a, b = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
        if a.shape != b.shape:
            n_got = len(got) if isinstance(got, list) else 0
            return {"diff": None, "bound": bound,
                    "where": f"{key} has {n_got} items where the scheme at this dt gives {len(b)}",
                    "what": f"{key.replace('_', ' ')} (another number of items)"}
        if not a.size:
            continue
        worst = max(worst, float(np.max(np.abs(a - b))))
        if where is None:
            where = _first_difference(key, a, b, bound, t if is_series else None)
    return {"diff": worst, "bound": bound, "where": where and where[0], "what": where and where[1]}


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
        "signature": None, "first_wrong": None, "mistake": None, "constants": [], "wall_s": None,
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
    lost = pts < spec.points - 1e-12 or not fid_ok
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
    if pts < spec.points - 1e-12:
        t = case.request.sample_times()
        out["first_wrong"] = (signature.first_wrong_series(model, outcome.trajectory, case.truth, t)
                              or signature.first_wrong_value(model, outcome.values, case.truth))
        hidden_first = signature.first_wrong_hidden(model, outcome.trajectory, case.truth, t)
    if lost:
        m = diagnosis.match(outcome.values, case.mistakes)
        if m is not None:
            out["mistake"] = {"name": m["name"], "message": m["message"]}
        else:  # a mistake's values use the request's constants: only without one can a constant be the cause
            found = constants.findings(case, outcome)
            out["constants"] = found
            out["mistake"] = constants.as_mistake(found)
        if out["mistake"] is not None and out["signature"] is not None:
            out["signature"]["message"] = signature.explained(case.label, out["signature"])
    if spec.hidden:
        out["hints"] = _hidden_hints(out, hidden_first)
    return _total(out)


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
