"""The likely cause of lost points: the one mutant whose answers are the student's, on every case.

The plan holds, for every case, what each mutant of the model answers (:mod:`pbm.mutation`: the reference
with one realistic mistake), grouped into the classes the rubric can tell apart (:class:`grading.plan.Cause`).
A model that lost points is named a cause only when one class reproduces the student's answers within
round-off (:mod:`grading.compare`) on **every** case of that model the student answered — the visible and
the hidden ones, those with full marks included (a mistake that does not show on a case must leave its
answer right there).  Otherwise the feedback says plainly that the cause was not identified, and shows the
inputs (on a visible case), the first step where the answer leaves the lecture's scheme and the quantities
that differ.  A correct submission loses nothing and is named nothing.
"""

from __future__ import annotations

from typing import Any

from pbm.protocol import Result

from . import compare
from .plan import Cause, Plan, PlannedCase


def _answer(result: Result) -> dict[str, Any]:
    return {"values": result.values, "trajectory": result.trajectory}


def matching(cases: list[PlannedCase], answers: dict[str, dict[str, Any]], causes: list[Cause],
             first: frozenset[str] = frozenset()) -> list[Cause]:
    """The classes whose mutant reproduces every answered case (``answers``: case name → the student's).
    The cases named in ``first`` (those that lost points, where nearly every class already fails) are
    compared first, so a class that does not match costs one comparison or two, not one per case."""
    answered = sorted((c for c in cases if c.spec.name in answers), key=lambda c: c.spec.name not in first)
    as_scheme: dict[tuple[str, str], bool] = {}  # (case, scheme) → the student's answer is that scheme's

    def reproduces(case: PlannedCase, key: str) -> bool:
        if key in case.mutants:
            return compare.same(case, answers[case.spec.name], case.answer_of(key))
        # a mistake that does not show on this case answers the scheme's answer there: one comparison for all
        scheme = key.rpartition("@")[2]
        if (case.spec.name, scheme) not in as_scheme:
            as_scheme[case.spec.name, scheme] = compare.same(case, answers[case.spec.name], case.answer_of(key))
        return as_scheme[case.spec.name, scheme]

    return [cause for cause in causes if answered and all(reproduces(c, cause.mutants[0]) for c in answered)]


def _message(cause: list[Cause], hidden: bool) -> str:
    sentences = [s for c in cause for s in (c.hidden if hidden else c.sentences)]
    if len(sentences) == 1:
        return sentences[0]
    return ("your answers match each of these on every case (the rubric's cases cannot tell them apart): "
            + "; or ".join(sentences))


def not_identified(case: PlannedCase, graded: dict[str, Any], n_known: int) -> dict[str, Any]:
    """What feedback says when no mutant matches: that, the inputs (visible cases), where the answer leaves
    the lecture's scheme and which quantities differ."""
    fid = graded.get("fidelity") or {}
    differs = graded.get("differs") or []
    where = None if case.spec.hidden else (fid.get("where") or graded.get("first_wrong"))
    text = (f"the cause was not identified: your answers match none of the {n_known} mistakes the grader"
            f" reproduces for the {case.model.replace('_', ' ')} model on every case")
    if differs:
        text += "; what differs from the lecture's scheme: " + ", ".join(d.replace("_", " ") for d in differs)
    if where:
        text += f"; first: {where}"
    elif case.spec.hidden and fid.get("step") is not None:
        text += f"; it first departs at sample step {fid['step']} of {case.request.steps}"
    return {"name": None, "identified": False, "message": text}


def name_causes(plan: Plan, graded: list[dict[str, Any]], outcomes: dict[str, Any]) -> None:
    """Set each lost case's ``mistake`` (in place): the one class of mutants that reproduces the student's
    answers on every answered case of the model, or "not identified" with what differs."""
    by_name = {c.spec.name: c for c in plan.cases}
    models: dict[str, list[PlannedCase]] = {}
    for c in plan.cases:
        models.setdefault(c.model, []).append(c)
    for model, cases in models.items():
        mine = [g for g in graded if g["model"] == model]
        lost = [g for g in mine if g["score"] < g["max_score"] - 1e-12]
        if not lost:
            continue
        answers = {g["name"]: _answer(outcomes[g["name"]]) for g in mine
                   if g.get("status") == "ok" and isinstance(outcomes.get(g["name"]), Result)}
        causes = plan.causes.get(model, [])
        found = matching(cases, answers, causes, frozenset(g["name"] for g in lost)) if answers else []
        for g in lost:
            case = by_name[g["name"]]
            if g.get("status") != "ok":
                continue  # no answer to explain: the message says why (a crash, a timeout, a bad output)
            if found:
                g["mistake"] = {"name": "+".join(op for c in found for op in c.operators), "identified": True,
                                "operators": [op for c in found for op in c.operators],
                                "message": _message(found, case.spec.hidden)}
            else:
                g["mistake"] = not_identified(case, g, len(causes))
