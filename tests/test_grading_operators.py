"""Diagnosis by mutation (issue 16), generated from the specs and the default rubric.

1. Self-consistency: for each mistake operator of each model (each class of operators the rubric cannot tell
   apart), a submission made of that operator's mutant loses points in that model only and is named by that
   class and no other, on every lost case; a correct submission loses nothing and is named nothing.
2. The operators' sites: every site the reference asks about is declared in its model's spec, every declared
   site is asked about by some rubric case, and every alternative of every site shows on some case (an
   operator the rubric never shows could never be named).  Outside ``mutation.applied`` the reference is the
   slides' (the hooks answer 1.0, 0, None).
3. Every answered quantity is graded: each output of each model, perturbed beyond round-off in the correct
   answer, costs points on some case of the default rubric, unless the spec lists it as informational.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from test_grading_support import default_plan

from grading.scoring import grade_cases
from pbm import mutation, registry
from pbm import scenario as catalog
from pbm.protocol import Result


def _result(answer: dict) -> Result:
    return Result("mutant", "mutant", answer["values"], answer["trajectory"])


def _outcomes(model: str | None = None, mutant: str | None = None, change=None) -> dict:
    """Every case's answer (of ``model`` only, where given): the lecture scheme's, or the ``mutant``'s (or
    ``change`` of it).  The other models' cases get the lecture scheme's answers, which lose nothing (the test
    of a correct submission), so they are left out."""
    out = {}
    for c in default_plan().cases:
        if model is not None and c.model != model:
            continue
        answer = c.answer_of(mutant) if (c.model == model and mutant) else c.reference
        if c.model == model and change is not None:
            answer = change(c, answer)
        out[c.spec.name] = _result(answer)
    return out


def _graded(outcomes: dict) -> list[dict]:
    return grade_cases(default_plan(), outcomes, names=set(outcomes))


def _lost(graded: list[dict]) -> list[dict]:
    return [g for g in graded if g["score"] < g["max_score"] - 1e-12]


def _classes() -> list[tuple[str, object]]:
    plan = default_plan()
    return [(model, cause) for model, causes in plan.causes.items() for cause in causes]


def test_a_correct_submission_loses_nothing_and_is_named_nothing():
    graded = grade_cases(default_plan(), _outcomes())
    assert not _lost(graded)
    assert all(g["mistake"] is None for g in graded)
    assert sum(g["score"] for g in graded) == pytest.approx(default_plan().rubric.max_score())


@pytest.mark.parametrize("model,cause", _classes(), ids=lambda x: x if isinstance(x, str) else "+".join(x.operators))
def test_each_operator_is_caught_and_named_by_itself_alone(model, cause):
    graded = _graded(_outcomes(model, cause.mutants[0]))
    lost = _lost(graded)
    assert lost, f"{cause.operators}: the default rubric does not catch it"
    for g in lost:
        assert g["mistake"] is not None and g["mistake"]["identified"], (g["name"], g["mistake"])
        assert tuple(g["mistake"]["operators"]) == cause.operators, g["name"]
        assert g["mistake"]["message"] in (" ".join(cause.sentences), " ".join(cause.hidden)) or len(cause.sentences) > 1


def test_hidden_cases_say_the_cause_without_their_inputs():
    """The words on a hidden case come from the operator's hidden sentence, which names no input of the case:
    a hard-coded constant is named by its own value ("you used g = −10 m/s²"), never by the hidden one."""
    plan = default_plan()
    g10 = next(c for c in plan.causes["particle"] if c.operators == ("constant:g=g = −10 m/s²",))
    graded = {g["name"]: g for g in _graded(_outcomes("particle", g10.mutants[0]))}
    hidden = [c for c in plan.cases if c.model == "particle" and c.spec.hidden]
    assert hidden
    for case in hidden:
        text = graded[case.spec.name]["mistake"]["message"]
        assert text.startswith("you used g = −10 m/s²") and "this case's g is different" in text
        g = case.request.params["g"][1]
        assert f"{g:g}".lstrip("-") not in text.replace("10", "")  # the hidden g is not told


def test_a_mix_of_two_mistakes_is_not_named_as_either():
    """Two operators at once reproduce neither alone on every case: the cause is "not identified", with
    what differs, and no single operator's sentence (no false advice)."""
    plan = default_plan()
    drag = next(c for c in plan.causes["rigid_body_2d"] if c.operators == ("hover.drag_v:sign",))
    torque = next(c for c in plan.causes["rigid_body_2d"] if c.operators == ("hover.applied:dropped",))

    def both(case, answer):
        if torque.mutants[0] in case.mutants:  # only the constant-torque spin shows the second one
            return case.answer_of(torque.mutants[0])
        return answer

    graded = _graded(_outcomes("rigid_body_2d", drag.mutants[0], both))
    lost = [g for g in _lost(graded) if g["model"] == "rigid_body_2d"]
    assert lost
    for g in lost:
        assert not g["mistake"]["identified"]
        assert g["mistake"]["message"].startswith("the cause was not identified")


# -- 2. the sites --------------------------------------------------------------------------------------------


@functools.cache
def _visited() -> dict[str, set[str]]:
    """model → the sites its lecture schemes ask about on the default rubric's cases."""
    out: dict[str, set[str]] = {}
    for case in default_plan().cases:
        spec = registry.model(case.model)
        for scheme in spec.schemes:
            with mutation.recording() as seen:
                registry.get(scheme.implementation).run(case.request)
            out.setdefault(case.model, set()).update(seen)
    return out


@pytest.mark.parametrize("model", sorted(registry.models()))
def test_every_site_asked_is_declared_and_every_declared_site_is_asked(model):
    spec = registry.model(model)
    declared = {s.name for s in spec.sites}
    visited = _visited().get(model, set())
    assert visited <= declared, f"{model}: the reference asks about undeclared sites {sorted(visited - declared)}"
    assert declared <= visited, f"{model}: declared sites no rubric case reaches {sorted(declared - visited)}"


@pytest.mark.parametrize("model", sorted(registry.models()))
def test_every_alternative_of_every_site_shows_on_the_default_rubric(model):
    shown = {op for cause in default_plan().causes.get(model, []) for op in cause.operators}
    spec = registry.model(model)
    missing = [f"{s.name}:{a.key}" for s in spec.sites for a in s.alternatives if f"{s.name}:{a.key}" not in shown]
    assert not missing, f"{model}: no case of the default rubric shows {missing}"


def test_outside_applied_the_hooks_answer_the_slides():
    assert mutation.coef("hover.drag_v") == 1.0 and mutation.shift("bounce.impact_time") == 0
    assert mutation.variant("euler.update") is None
    alt = mutation.Alternative("sign", "with the sign reversed", -1.0)
    with mutation.applied("hover.drag_v", alt):
        assert mutation.coef("hover.drag_v") == -1.0 and mutation.coef("hover.drag_w") == 1.0
    assert mutation.coef("hover.drag_v") == 1.0


def test_every_operator_has_a_sentence_with_the_slides_formula():
    """A code operator's sentence says what was changed ("with …") and quotes its site's formula; every
    operator has a sentence for hidden cases too."""
    for model, spec in registry.models().items():
        sites = {s.name: s for s in spec.sites}
        for site in spec.sites:
            assert site.formula and site.what, (model, site.name)
            for alt in site.alternatives:
                assert alt.phrase.startswith(("with", "without")), (model, site.name, alt.key)
        for op in mutation.operators(spec, {}):
            assert op.sentence and op.hidden, (model, op.key)
            if op.site is not None:
                assert sites[op.site].formula in op.sentence and op.alternative.phrase in op.sentence, op.key


# -- 3. every answered quantity is graded ----------------------------------------------------------------------


def _perturbed(key: str):
    """The correct answer with ``key`` moved far beyond round-off (1e-3 relative, 1e-6 absolute)."""
    def change(_case, answer):
        values, traj = dict(answer["values"]), dict(answer["trajectory"] or {})
        target = values if key in values else traj
        x = np.asarray(target[key], dtype=float)
        target[key] = (x * (1 + 1e-3) + 1e-6).tolist() if x.size else target[key]
        return {"values": values, "trajectory": traj or None}
    return change


def _fields() -> list[tuple[str, str]]:
    out = []
    plan_models = {c.model for c in default_plan().cases}
    for model in sorted(plan_models):
        spec = registry.model(model)
        for key in (*spec.values, *spec.trajectory):
            out.append((model, key))
    return out


@pytest.mark.parametrize("model,key", _fields())
def test_every_answered_quantity_is_graded_or_informational(model, key):
    spec = registry.model(model)
    lost = [g for g in _lost(_graded(_outcomes(model, None, _perturbed(key))))
            if g["model"] == model]
    if key in spec.informational:
        assert spec.informational[key], f"{model}.{key}: informational without a reason"
        return
    assert lost, f"{model}.{key}: no case of the default rubric grades it (or list it in informational, with why)"


def test_every_model_of_the_catalog_is_in_the_default_rubric_with_a_hidden_variant():
    plan = default_plan()
    models = {sc.model for sc in catalog.catalog().values()}
    for model in models:
        cases = [c for c in plan.cases if c.model == model]
        assert cases, model
        assert any(c.spec.hidden for c in cases), f"{model} has no hidden variant"


def test_the_operators_of_docs_grading_md_are_current():
    """docs/grading.md lists each model's operators and what the feedback says for each, and the default
    rubric's size, as the specs and the rubric give them (python -m grading.operators_doc --write …)."""
    from pathlib import Path

    from grading import operators_doc

    path = Path(__file__).resolve().parent.parent / "docs" / "grading.md"
    text = path.read_text(encoding="utf-8")
    assert {n for n, _ in operators_doc.BLOCK.findall(text)} == {"operators", "rubric-size"}
    assert operators_doc.render(text, default_plan()) == text, "run python -m grading.operators_doc --write docs/grading.md"
