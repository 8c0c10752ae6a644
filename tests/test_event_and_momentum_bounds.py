"""Bounds that mean it (issue 16 §1, §4): the bounce's impact steps and the torque-free box's world angular
momentum.

- The lecture scheme's impact times, found exactly (models.bouncing_ball.lecture_impacts: the discrete flight
  in closed form, in rational arithmetic), are the reference's on any valid ball; an impact time one step off
  fails its check, which is less than a step wide (a check of the lecture's scheme: grading scores it, the
  report's engines are not judged by it).
- The world angular momentum's drift bound (models.rigid_body_3d_momentum) holds for the reference, its leading
  term is the reference's drift over dt as dt → 0, and the orientation turned on the wrong side breaks it.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from comparisons.evaluate import compute_truth, evaluate
from models.bouncing_ball import lecture_impacts
from models.rigid_body_3d_momentum import momentum_error
from pbm import mutation, registry
from pbm import scenario as catalog
from pbm.protocol import Result


@settings(max_examples=60, deadline=None, derandomize=True, database=None)
@given(h=st.floats(0.01, 3), vy=st.floats(-3, 3), e=st.floats(0, 1), g=st.floats(-20, -0.5),
       dt=st.sampled_from([1e-3, 3e-3, 1e-2]))
def test_the_exact_impact_steps_are_the_references(h, vy, e, g, dt):
    req = catalog.get("bouncing_ball").request(dt=dt, duration=3.0, overrides={
        "x0": [0.0, h, 0.0], "v0": [0.0, vy, 0.0], "restitution": e, "g": [0.0, g, 0.0], "n_apex": 6})
    times, ambiguous = lecture_impacts(req.params, dt, req.steps, 6)
    got = registry.get("reference").run(req).values["impact_times"]
    assert len(got) == len(times) or any(ambiguous)
    for k, (a, b) in enumerate(zip(got, times)):
        if any(ambiguous[: k + 1]):
            break
        assert abs(a - b) < 0.5 * dt, (k, a, b)


def _bounce_cases():
    return [(name, sc) for name, sc in catalog.catalog().items() if sc.model == "bouncing_ball" and not sc.hard_case]


@pytest.mark.parametrize("shift", [-1, 1])
def test_an_impact_time_one_step_off_fails_its_check(shift):
    for name, sc in _bounce_cases():
        req = sc.request()
        truth = compute_truth(sc.truth, req)
        ref = registry.get("reference").run(req)
        bound = truth.lecture_tolerances["impact_step_error_max"].bound  # graded, not applied to engines
        ok = evaluate(sc.truth, req, ref, truth)
        assert ok["passed"] and ok["metrics"]["impact_step_error_max"] <= bound, name
        moved = Result("x", "x", {**ref.values, "impact_times": [t + shift * req.dt for t in ref.values["impact_times"]]},
                       ref.trajectory)
        rec = evaluate(sc.truth, req, moved, truth)
        assert rec["metrics"]["impact_step_error_max"] > bound and bound < req.dt, name
        # the exact motion's check alone would not have caught it: its bound is n(n+1) steps wide
        cont = next(c for c in rec["checks"] if c["metric"] == "impact_time_error_max")
        assert cont["passed"] and cont["bound"] > 2 * req.dt


def _torque_free(dt: float, name: str = "torque_free_stable", duration: float = 2.0):
    sc = catalog.get(name)
    req = sc.request(dt=dt, duration=duration)
    return sc, req, compute_truth(sc.truth, req)


@pytest.mark.parametrize("name", ["torque_free_stable", "torque_free_tumbling"])
def test_the_reference_meets_the_angular_momentum_bound_and_its_leading_term(name):
    """The reference's drift within the bound at dt; and drift/dt → max|ψ × Iω + I·e|/|H| as dt → 0 (the
    bound's leading term, from the variational equations, is the reference's own first-order drift: the ratio
    at dt = 2.5e-4 within 5 % of 1, the remainder O(dt))."""
    ratios = []
    for dt in (1e-3, 2.5e-4):
        sc, req, truth = _torque_free(dt, name, duration=1.0)
        rec = evaluate(sc.truth, req, registry.get("reference").run(req), truth)
        drift = next(c for c in rec["checks"] if c["metric"] == "angular_momentum_drift")
        assert drift["passed"], drift
        I, w0 = np.asarray(req.params["inertia_diagonal"]), np.asarray(req.params["omega0"])
        lead = float(np.max(momentum_error(req, _motion(req)))) / np.linalg.norm(I * w0)
        ratios.append(drift["value"] / (dt * lead))
    assert ratios[1] == pytest.approx(1.0, abs=0.05), ratios


def _motion(req):
    from models.rigid_body_3d import motion

    spec = registry.model("rigid_body_3d")
    return motion(req, spec.why_not("torque_free", req) is not None)


def test_the_orientation_turned_on_the_wrong_side_breaks_the_bound():
    sc, req, truth = _torque_free(1e-3)
    alt = next(a for s in registry.model("rigid_body_3d").sites if s.name == "orient.product" for a in s.alternatives)
    with mutation.applied("orient.product", alt):
        wrong = registry.get("reference").run(req)
    rec = evaluate(sc.truth, req, wrong, truth)
    drift = next(c for c in rec["checks"] if c["metric"] == "angular_momentum_drift")
    assert drift["value"] > 100 * drift["bound"]
