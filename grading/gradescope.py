"""Gradescope's ``results.json`` for one submission (the format its autograder harness reads).

Top level: ``score``, ``max_score``, ``execution_time``, ``output``, ``visibility``, ``tests``; each test:
``name``, ``score``, ``max_score``, ``status`` ("passed" | "failed"), ``output``, ``visibility``, ``tags``.
A time-stepped case gives two tests (accuracy, fidelity to the lecture's scheme); hidden cases carry
the rubric's ``hidden_visibility`` and an output without their parameters.
"""

from __future__ import annotations

from typing import Any

from .rubric import Rubric


def _r(x: float) -> float:
    return round(float(x), 4)


def _accuracy_output(c: dict[str, Any]) -> str:
    lines = [] if c["status"] == "ok" else [f"{c['status']}: {c['message']}"]
    if not c["hidden"]:
        lines.append(c["title"])
        for k in c["accuracy"]["checks"]:
            v = "—" if k["value"] is None else f"{k['value']:.4g}"
            lines.append(f"  {k['metric']} = {v} (bound {k['bound']:.4g}): {100 * k['credit']:.0f} % credit")
        if c.get("signature"):
            lines.append(f"error signature: {c['signature']['message']}")
        if c.get("first_wrong"):
            lines.append(f"first quantity that goes wrong: {c['first_wrong']}")
    else:  # a hidden case: what went wrong, without its inputs (the fidelity test says where it departs)
        lines += [h for h in c.get("hints", []) if h != (c.get("fidelity") or {}).get("hidden_message")]
    if c.get("mistake"):
        label = "likely cause" if c["mistake"].get("identified", True) else "cause"
        lines.append(f"{label}: {c['mistake']['message']}")
    return "\n".join(lines)


def results_json(report: dict[str, Any], rubric: Rubric) -> dict[str, Any]:
    """The Gradescope ``results.json`` object of one submission's report."""
    tests = []
    for c in report["cases"]:
        vis = rubric.scoring.hidden_visibility if c["hidden"] else rubric.scoring.visible_visibility
        acc = c["accuracy"]
        tests.append({"name": f"{c['name']}: accuracy", "score": _r(acc["points"]), "max_score": _r(acc["max"]),
                      "status": "passed" if acc["points"] >= acc["max"] - 1e-9 and c["status"] == "ok" else "failed",
                      "output": _accuracy_output(c), "visibility": vis, "tags": [c["model"]]})
        fid = c.get("fidelity")
        if fid:
            out = fid["message"] if not c["hidden"] else (
                fid.get("hidden_message", "not the lecture's semi-implicit Euler at this dt") if c["status"] == "ok"
                else fid["message"])
            tests.append({"name": f"{c['name']}: fidelity to the lecture's scheme", "score": _r(fid["points"]),
                          "max_score": _r(fid["max"]), "status": "passed" if fid["passed"] else "failed",
                          "output": out, "visibility": vis, "tags": [c["model"], "fidelity"]})
    summary = [f"Score {report['score']:.2f} / {report['max_score']:g} on “{report['rubric']}”."]
    iso = report.get("isolation") or {}
    if iso and not iso.get("isolated", True):
        summary.append(f"Graded without the sandbox's isolation: {iso.get('note', '--isolation=none')}")
    if report.get("error"):
        summary.append(f"Your submission could not run: {report['error']}")
    if report.get("left_out"):
        summary.append("Left out of your submission (the grader does not follow what leaves it):\n" +
                       "\n".join(f"  {e['path']}: {e['why']}" for e in report["left_out"]))
    if report.get("build") and not report["build"]["ok"]:
        summary.append("Build log (last lines):\n" + "\n".join(report["build"]["log"].splitlines()[-15:]))
    return {"score": _r(report["score"]), "max_score": _r(report["max_score"]),
            "execution_time": round(float(report.get("execution_time", 0.0)), 3), "output": "\n".join(summary),
            "visibility": "visible", "stdout_visibility": "hidden", "tests": tests}
