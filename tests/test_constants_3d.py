"""The 3D rigid body's constants read back from an answer's ω (models/rigid_body_3d_constants.py).

Torque-free ω shows the ratios kᵢ = (I_j − I_k)/Iᵢ of the box's moments, never their scale.  (1) The lecture's
scheme (the reference) is never told its ratios are wrong: on every catalog scenario and every rubric case at
their dt, and on random valid boxes, spins, steps and strides; nor are two other faithful integrators (the
components updated one after another, and RK4).  (2) Moments in another order (two edges swapped, the axes
permuted) and Euler's equations with the sign reversed are read back and named; a common factor on every
moment (m(b² + c²)/3 for /12) is not, and is not claimed.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import re

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from test_grading_support import default_plan

from grading import constants
from grading.scoring import grade_case
from models.rigid_body_3d_constants import GENERIC, SIGN, ratios, tolerance
from pbm import registry
from pbm import scenario as catalog
from pbm.errors import PbmError
from pbm.protocol import Request, Result

MODEL = "rigid_body_3d"
SPEC = registry.model(MODEL)
REF = registry.get("reference")
SCENARIOS = sorted(n for n, sc in catalog.catalog().items() if sc.model == MODEL)
PERMUTATIONS = [p for p in itertools.permutations(range(3)) if p != (0, 1, 2)]


def estimates(request: Request, trajectory) -> list:
    return SPEC.constants(request, {}, trajectory)


def differing(request: Request, trajectory) -> list:
    return [c for c in estimates(request, trajectory) if c.differs]


def with_moments(request: Request, moments) -> Request:
    """The request with other moments: what a program that computed them so answers."""
    params = {**request.params, "inertia_diagonal": [float(x) for x in moments]}
    return dataclasses.replace(request, params=params)


def stepped(request: Request, step) -> dict:
    """ω_body at the request's samples from ``step(ω, k, dt) -> ω`` (plain floats), with k the request's
    ratios: other integrators than the reference's."""
    k, dt = [float(x) for x in ratios(request.params["inertia_diagonal"])], request.dt
    w = tuple(float(x) for x in request.params["omega0"])
    samples, out = set(request.sample_steps()), [w]
    for n in range(1, request.steps + 1):
        w = step(w, k, dt)
        if n in samples:
            out.append(w)
    return {"omega_body": [list(x) for x in out]}


def gauss_seidel(w, k, h):
    """Euler's step with the components updated one after another, each from the newest ω."""
    w1, w2, w3 = w
    w1 = w1 + h * k[0] * w2 * w3
    w2 = w2 + h * k[1] * w3 * w1
    return w1, w2, w3 + h * k[2] * w1 * w2


def rk4(w, k, h):
    def f(v):
        return (k[0] * v[1] * v[2], k[1] * v[2] * v[0], k[2] * v[0] * v[1])

    def add(v, d, c):
        return tuple(a + c * b for a, b in zip(v, d))

    k1 = f(w)
    k2 = f(add(w, k1, h / 2))
    k3 = f(add(w, k2, h / 2))
    k4 = f(add(w, k3, h))
    return tuple(w[i] + h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]) for i in range(3))


def reversed_sign(w, k, h):
    """The lecture's step on Iω̇ = +ω × Iω: the cross product taken the other way round."""
    w1, w2, w3 = w
    return w1 - h * k[0] * w2 * w3, w2 - h * k[1] * w3 * w1, w3 - h * k[2] * w1 * w2


def rubric_cases():
    return [c for c in default_plan().cases if c.model == MODEL]


# -- (1) a faithful answer is never named ----------------------------------------------------------------

@pytest.mark.parametrize("name", SCENARIOS)
def test_the_reference_and_other_faithful_schemes_name_no_ratio_on_any_catalog_scenario(name):
    """At each scenario's own dt, duration and sample stride (1 to 100 steps between samples)."""
    request = catalog.get(name).request()
    answers = {"reference": REF.run(request).trajectory, "one component after another":
               stepped(request, gauss_seidel), "rk4": stepped(request, rk4)}
    for scheme, trajectory in answers.items():
        found = estimates(request, trajectory)
        if np.all(np.isfinite(np.asarray(trajectory["omega_body"], dtype=float))):
            assert len(found) == 3, (name, scheme)  # the estimates are made, not skipped
        else:
            assert found == [], (name, scheme)  # a diverged run (hard_large_step at dt = 1 s) tells nothing
        off = [(c.symbol, c.estimate, c.expected, c.tolerance) for c in found if c.differs]
        assert not off, (name, scheme, off)


def test_the_rubric_cases_lecture_answers_name_no_ratio_and_grade_without_a_cause():
    cases = rubric_cases()
    assert {c.spec.hidden for c in cases} == {False, True}
    multiple = default_plan().rubric.scoring.partial_credit_multiple
    for case in cases:
        for name, ref in case.references.items():
            result = Result("ref", "ref", ref["values"], ref["trajectory"])
            found = constants.estimates(case, result)
            assert len(found) == 3 and not [c for c in found if c.differs], (case.spec.name, name, found)
        graded = grade_case(case, Result("ref", "ref", case.reference["values"], case.reference["trajectory"]),
                            None, multiple)
        assert graded["mistake"] is None and graded["constants"] == [], case.spec.name


@settings(max_examples=60, deadline=None, derandomize=True, database=None)
@given(mass=st.floats(-3, 3), edges=st.tuples(*[st.floats(-3, 2)] * 3),
       equal=st.sampled_from([None, (0, 1), (1, 2)]), spin=st.floats(-3, 1.5),
       direction=st.tuples(*[st.floats(-1, 1)] * 3), dt=st.floats(-4, -1.5), steps=st.floats(0.3, math.log10(6000)))
def test_random_boxes_spins_and_steps_name_no_ratio_of_a_faithful_scheme(mass, edges, equal, spin, direction,
                                                                          dt, steps):
    """mass and size anywhere in 10⁻³ … 10³ kg and 10⁻³ … 10² m (two edges equal: a symmetric body, a ratio 0),
    |ω₀| in 10⁻³ … 30 rad/s any way round, dt in 10⁻⁴ … 0.03 s, up to 6000 steps (a stride of up to 30)."""
    size = [10.0 ** e for e in edges]
    if equal is not None:
        size[equal[1]] = size[equal[0]]
    norm = math.sqrt(sum(d * d for d in direction))
    assume(norm > 1e-3)
    omega0 = [10.0 ** spin * d / norm for d in direction]
    h = 10.0 ** dt
    try:
        request = catalog.get("torque_free_tumbling").request(
            dt=h, duration=round(10.0 ** steps) * h,
            overrides={"mass": 10.0 ** mass, "size": size, "omega0": omega0})
    except (PbmError, ValueError):
        assume(False)
    for scheme, trajectory in (("reference", REF.run(request).trajectory),
                               ("one component after another", stepped(request, gauss_seidel)),
                               ("rk4", stepped(request, rk4))):
        off = [(c.symbol, c.estimate, c.expected, c.tolerance) for c in differing(request, trajectory)]
        assert not off, (scheme, request.params, request.dt, request.steps, off)


# -- (2) a real mistake is read back and named -----------------------------------------------------------

def _rubric_case(name: str):
    return next(c for c in rubric_cases() if c.spec.name == name)


@pytest.mark.parametrize("perm", PERMUTATIONS, ids=lambda p: "".join("123"[i] for i in p))
@pytest.mark.parametrize("name", ["torque_free_stable", "torque_free_tumbling", "hard_intermediate_axis"])
def test_moments_in_another_order_are_read_back_and_named(name, perm):
    """The reference run with the box's moments permuted (two edges swapped, or the axes in another order):
    its ratios are the permuted box's, within their bound, and the advice says which moments moved."""
    request = catalog.get(name).request(duration=2.0)
    moments = np.asarray(request.params["inertia_diagonal"])[list(perm)]
    trajectory = REF.run(with_moments(request, moments)).trajectory
    found = estimates(request, trajectory)
    assert len(found) == 3 and found[0].differs
    w = np.asarray(trajectory["omega_body"], dtype=float)
    tol = tolerance(w, request.sample_steps(), request.dt, moments)
    for c in found:
        i = int(c.name[1]) - 1
        assert abs(c.estimate - ratios(moments)[i]) <= tol[i]  # the permuted box's ratio: what the answer used
    moved = [i for i in range(3) if perm[i] != i]
    if len(moved) == 2:
        i, j = moved
        assert f"I{'₁₂₃'[i]} and I{'₁₂₃'[j]} exchanged" in found[0].advice
        assert f"edges {'abc'[i]} and {'abc'[j]} were swapped" in found[0].advice
    else:
        assert "in another order, (" + ", ".join(f"I{'₁₂₃'[p]}" for p in perm) + ")" in found[0].advice
    assert all(c.advice == f"as for {found[0].symbol}" for c in found[1:])


def test_euler_equations_with_the_sign_reversed_are_named():
    request = catalog.get("torque_free_tumbling").request(duration=2.0)
    found = estimates(request, stepped(request, reversed_sign))
    assert found and found[0].advice == SIGN
    for c in found:
        assert c.differs and c.estimate == pytest.approx(-c.expected, abs=c.tolerance)


def test_a_common_factor_on_the_moments_does_not_show_and_is_not_claimed():
    """m(b² + c²)/3 instead of /12 (or a wrong mass) scales every moment: Euler's equations, and so ω, are the
    same; the ratios read back are the request's (its energy and momentum are the harness's, from the request)."""
    for name in ("torque_free_stable", "torque_free_tumbling"):
        request = catalog.get(name).request(duration=2.0)
        scaled = 4 * np.asarray(request.params["inertia_diagonal"])
        assert not differing(request, REF.run(with_moments(request, scaled)).trajectory), name


def test_other_moments_without_a_pattern_get_the_formula():
    request = catalog.get("torque_free_tumbling").request(duration=2.0)
    i1, i2, i3 = request.params["inertia_diagonal"]
    found = estimates(request, REF.run(with_moments(request, [i1, 1.3 * i2, i3])).trajectory)
    assert found[0].differs and found[0].advice == GENERIC
    assert "I₁ = m(b² + c²)/12, I₂ = m(a² + c²)/12, I₃ = m(a² + b²)/12" in GENERIC


# -- a submission's answer, graded ------------------------------------------------------------------------

def _swapped_edges_answer(case) -> Result:
    """What a program answers that builds the box from size = (a, c, b): the reference run with those moments."""
    p = case.request.params
    a, b, c = p["size"]
    wrong = SPEC.derive({"mass": p["mass"], "size": [a, c, b], "omega0": p["omega0"]})["inertia_diagonal"]
    assert wrong != p["inertia_diagonal"]
    ref = REF.run(with_moments(case.request, wrong))
    return Result("student", "student", ref.values, ref.trajectory)


def test_a_submission_with_two_edges_swapped_loses_points_and_is_told_which():
    multiple = default_plan().rubric.scoring.partial_credit_multiple
    case = _rubric_case("torque_free_stable")
    graded = grade_case(case, _swapped_edges_answer(case), None, multiple)
    assert graded["score"] < case.max_points - 1e-9
    assert graded["mistake"]["name"] == "constants"
    assert set(graded["mistake"]["constants"]) == {"k1", "k2", "k3"}
    message = graded["mistake"]["message"]
    assert message.startswith("your torque free stable matches (")
    assert "your moments are this box's with I₂ and I₃ exchanged, as if its edges b and c were swapped" in message
    for item in graded["constants"]:  # the visible case shows the estimate beside the request's value
        assert abs(item["estimate"] - item["expected"]) > item["tolerance"] > 0
        assert item["symbol"] in message
    # the reference's own answer to the same case: full marks, no cause, no constant
    ok = grade_case(case, Result("ref", "ref", case.reference["values"], case.reference["trajectory"]), None,
                    multiple)
    assert ok["score"] == pytest.approx(case.max_points) and ok["mistake"] is None and ok["constants"] == []


def test_on_a_hidden_case_the_ratio_is_named_without_its_value():
    multiple = default_plan().rubric.scoring.partial_credit_multiple
    case = _rubric_case("torque_free_tumbling_hidden")
    assert case.spec.hidden
    graded = grade_case(case, _swapped_edges_answer(case), None, multiple)
    message = graded["mistake"]["message"]
    assert message.startswith("your torque free tumbling's (")
    assert "is not this case's: your moments are this box's with I₂ and I₃ exchanged" in message
    assert all(set(item) == {"name", "symbol", "message"} for item in graded["constants"])
    # neither an estimate nor the request's ratio: the only numbers written are the formulas' integers
    assert not re.findall(r"\d[.,]\d", message), message


# -- answers that tell nothing ------------------------------------------------------------------------------

def test_an_answer_without_a_usable_omega_gives_no_estimate():
    request = catalog.get("torque_free_tumbling").request(duration=0.5)
    w = np.asarray(REF.run(request).trajectory["omega_body"], dtype=float)
    nan = w.copy()
    nan[3, 1] = math.nan
    for trajectory in (None, {}, {"omega_body": w[:-1].tolist()}, {"omega_body": w[:, :2].tolist()},
                       {"omega_body": nan.tolist()}, {"omega_body": "spin"}):
        assert estimates(request, trajectory) == [], trajectory
    still = with_moments(request, request.params["inertia_diagonal"])
    still = dataclasses.replace(still, params={**still.params, "omega0": [4.0, 0.0, 0.0]})
    assert estimates(still, REF.run(still).trajectory) == []  # a steady spin about an axis: q ≡ 0, no ratio shows
