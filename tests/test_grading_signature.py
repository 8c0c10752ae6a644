"""The error signature names the integrator from the error alone; the feedback page shows what a student
can act on and nothing of the hidden cases' parameters."""

from __future__ import annotations

import json

import numpy as np
import pytest
from test_grading_support import FLAWED, default_plan

from comparisons import theory
from comparisons.evaluate import compute_truth as compute
from grading import signature
from grading.feedback import render
from grading.grade import grade_submission
from models.rigid_body_2d import on_at, rigid2d_rhs
from pbm import registry
from pbm import scenario as catalog

KEYS = ("position", "velocity")


def predictions(req):
    """Each Euler variant's predicted error for ``req``, from its model's spec."""
    return registry.model(req.model).signature.predictions(req)


def _simulate_particle(req, scheme):
    """Free fall with one of the Euler variants, written independently of the grader and the reference."""
    p, dt = req.params, req.dt
    x, v, g = np.array(p["x0"], float), np.array(p["v0"], float), np.array(p["g"], float)
    samples = set(req.sample_steps())
    xs, vs = [x.copy()], [v.copy()]
    for k in range(1, req.steps + 1):
        if scheme == "semi_implicit_euler":
            v = v + g * dt
            x = x + v * dt
        else:  # explicit: x with the old v (position-first is the same at constant acceleration)
            x = x + v * dt
            v = v + g * dt
        if k in samples:
            xs.append(x.copy())
            vs.append(v.copy())
    return {"position": np.array(xs), "velocity": np.array(vs)}


@pytest.mark.parametrize("scheme, name", [("semi_implicit_euler", "semi-implicit Euler"),
                                          ("explicit_euler", "explicit Euler")])
def test_the_signature_names_the_scheme_that_made_a_free_fall(scheme, name):
    sc = catalog.get("free_fall")
    req, half = sc.request(), sc.request(dt=sc.time.dt / 2)
    truth, truth_half = compute(sc.truth, req), compute(sc.truth, half)
    err = signature.error_series(_simulate_particle(req, scheme), truth, ("position", "velocity"))
    err_half = signature.error_series(_simulate_particle(half, scheme), truth_half, ("position", "velocity"))
    sig = signature.analyse("free fall", KEYS, err, predictions(req), err_half,
                            theory.roundoff(req.steps, 10.0))
    assert sig.best == scheme
    assert (f"has the sign and size of {name}" if scheme == "semi_implicit_euler"
            else f"has the sign and size of the error {name}") in sig.message
    assert sig.ratio == pytest.approx(1.0, abs=1e-6)  # constant acceleration: the leading term is exact
    assert sig.order == pytest.approx(1.0, abs=1e-6)
    if scheme == "explicit_euler":
        assert sig.ties == ["position_first_euler"]  # the same at constant acceleration


def test_an_exact_trajectory_is_called_exact_and_a_wrong_model_matches_nothing():
    sc = catalog.get("free_fall")
    req = sc.request()
    truth = compute(sc.truth, req)
    exact = {k: np.asarray(v) for k, v in truth.series.items()}
    sig = signature.analyse("free fall", KEYS, signature.error_series(exact, truth, KEYS),
                            predictions(req), None, theory.roundoff(req.steps, 10.0))
    assert sig.exact and "round-off level" in sig.message
    wrong = {"position": exact["position"] * 1.1, "velocity": exact["velocity"] * 1.1}  # 10 % too much of all
    sig = signature.analyse("free fall", KEYS, signature.error_series(wrong, truth, KEYS),
                            predictions(req), None, theory.roundoff(req.steps, 10.0))
    assert sig.best is None and "is not the first-order error of" in sig.message and "closest" not in sig.message


def test_the_predictions_are_theory_leading_error():
    """The grader's one-pass variants (closed form for particles, one ODE for all schemes for the
    hovercraft) agree with comparisons.theory.leading_error, scheme by scheme."""
    ff = catalog.get("free_fall").request()
    p = ff.params
    y0 = np.array([*p["x0"], *p["v0"]], float)
    g = np.array(p["g"], float)
    preds = predictions(ff)
    for scheme in theory.SCHEMES:
        e = theory.leading_error(lambda t, y: np.concatenate([y[3:], g]), y0, ff.sample_times(), 3,
                                 scheme=scheme) * ff.dt
        assert np.allclose(preds[scheme]["position"], e[:, :3], rtol=1e-8, atol=1e-15)
    turn = catalog.get("hovercraft_turn").request(duration=3.0)
    q = turn.params
    y0 = np.array([*q["x0"], q["angle0"], *q["v0"], q["omega0"]], float)
    preds = predictions(turn)
    for scheme in theory.SCHEMES:
        e = theory.leading_error(lambda t, y: rigid2d_rhs(q, on_at(q["schedule"], t))(t, y), y0,
                                 turn.sample_times(), 3, breakpoints=[2.0], scheme=scheme) * turn.dt
        assert np.allclose(preds[scheme]["angle"], e[:, 2], rtol=1e-6, atol=1e-12)
        assert np.allclose(preds[scheme]["position"][:, :2], e[:, :2], rtol=1e-6, atol=1e-12)


def test_first_wrong_names_the_quantity_and_the_time():
    sc = catalog.get("free_fall")
    req = sc.request()
    truth = compute(sc.truth, req)
    traj = {k: np.array(v, dtype=float) for k, v in truth.series.items()}
    traj["velocity"][100:, 1] += 1e-3  # the velocity is wrong from sample 100 on
    msg = signature.first_wrong_series(sc.spec, traj, truth, req.sample_times())
    t100 = req.sample_times()[100]
    assert msg.startswith(f"velocity goes wrong first: at t = {t100:.4g} s its y component")


def test_the_feedback_page_acts_and_keeps_hidden_parameters_hidden():
    plan = default_plan()
    report = grade_submission(str(FLAWED / "explicit_euler"), "explicit_euler", plan, html=True)
    page = report["html"]
    assert "has the sign and size of the error explicit Euler" in page
    assert "<svg" in page and "pbm run free_fall --engine" in page
    hidden = [c for c in plan.cases if c.spec.hidden]
    assert all(c.spec.name in page for c in hidden)
    # what a visible case shows (its inputs are on the page): every parameter of its request
    visible_settings = {(k, json.dumps(v)) for c in plan.cases if not c.spec.hidden for k, v in c.request.params.items()}
    secret = [(k, json.dumps(v)) for c in hidden for k, v in c.spec.set.items()
              if (k, json.dumps(v)) not in visible_settings]
    assert len(secret) > 10
    flat = page.replace(" ", "")
    for key, value in secret:
        assert f"{key}={value}".replace(" ", "") not in flat
    hidden_part = page[page.index("<h2>Hidden cases</h2>"):]
    assert "0.0005" not in hidden_part and "5e-04" not in hidden_part  # the hidden dt variants
    plain = render({**report, "cases": [{k: v for k, v in c.items() if k != "_plot"} for c in report["cases"]]}, plan)
    assert "<svg" not in plain  # the plots come from the trajectories, which reports do not keep
