"""Deliberately flawed submissions (tests/fixtures/flawed/) each lose exactly the points they should, and
the feedback names the flaw.

For every fixture the expected loss of each case is derived here from what the flaw does to the lecture's
model (the reasoning is in the comments), and compared with the grader's score case by case: a case
not listed must keep full marks.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from comparisons.evaluate import evaluate
from grading.scoring import credit
from pbm import scenario as catalog
from pbm.protocol import Result
from test_grading_support import by_case, default_plan, graded

TOL = 1e-9


def plan_cases():
    return {c.spec.name: c for c in default_plan().cases}


def losses(report):
    """case → (accuracy points lost, fidelity points lost)."""
    out = {}
    for c in report["cases"]:
        acc = c["accuracy"]["max"] - c["accuracy"]["points"]
        fid = (c["fidelity"]["max"] - c["fidelity"]["points"]) if c["fidelity"] else 0.0
        if acc > TOL or fid > TOL:
            out[c["name"]] = (acc, fid)
    return out


def assert_losses(report, expected):
    got = losses(report)
    assert set(got) == set(expected), (sorted(got), sorted(expected))
    for name, (acc, fid) in expected.items():
        assert got[name][0] == pytest.approx(acc, abs=1e-9), name
        assert got[name][1] == pytest.approx(fid, abs=1e-9), name


def everything(case):
    return (case.spec.points, case.spec.fidelity_points or 0.0)


def cases_of(model=None, scenario=None):
    return {n: c for n, c in plan_cases().items()
            if (model is None or c.model == model) and (scenario is None or c.spec.scenario == scenario)}


# -- explicit Euler ----------------------------------------------------------------------------------

def _explicit_bounce(req):
    """Explicit Euler (x with the old v) with the slides' bounce, written independently here."""
    p, dt = req.params, req.dt
    y, vy, g, e = p["x0"][1], p["v0"][1], p["g"][1], p["restitution"]
    apexes, impacts, top, prev = [], [], y, vy
    for k in range(1, req.steps + 1):
        y, vy = y + vy * dt, vy + g * dt
        hit = False
        if y < 0:
            y = -e * y
            if vy < 0:
                vy, hit = -e * vy, True
        if hit:
            impacts.append(k * dt)
        if prev > 0 >= vy and impacts:
            apexes.append(top)
        top = y if hit else max(top, y)
        prev = vy
    n = p["n_apex"]
    return {"apex_heights": apexes[:n], "impact_times": impacts[:n], "final_position": [0.0, y, 0.0],
            "final_velocity": [0.0, vy, 0.0]}


def test_explicit_euler_loses_fidelity_and_only_the_bounce_accuracy_it_earns():
    report = graded("tests/fixtures/flawed/explicit_euler")
    multiple = default_plan().rubric.scoring.partial_credit_multiple
    expected = {}
    for name, case in plan_cases().items():
        if case.model in ("particle", "particle_system"):
            # constant acceleration: explicit Euler ends ½|g|·t·dt ABOVE the parabola, semi-implicit Euler
            # the same distance below, so the accuracy bound (that distance) is met; fidelity is not
            expected[name] = (0.0, case.spec.fidelity_points)
        elif case.model == "bouncing_ball":
            # the bounce's bounds are derived for the lecture's scheme; explicit Euler's apexes and impacts
            # are scored on what an independent explicit-Euler simulation gives
            values = _explicit_bounce(case.request)
            rec = evaluate("bounce", case.request, Result("x", "x", values), case.truth)
            credits = [credit(c["value"], c["bound"], multiple) for c in rec["checks"]]
            expected[name] = (case.spec.points * (1 - np.mean(credits)), case.spec.fidelity_points)
    assert_losses(report, expected)
    cases = by_case(report)
    for name in ("free_fall", "projectile"):
        assert "has the sign and order of explicit Euler" in cases[name]["signature"]["message"]
        assert cases[name]["signature"]["ratio"] == pytest.approx(1.0, abs=0.02)
    for name in ("particle_explosion", "bouncing_ball", "bouncing_ball_hidden"):
        assert cases[name]["mistake"]["name"] == "explicit_euler"
    message = cases["free_fall"]["fidelity"]["message"]
    assert "matches none of the schemes the slides present for it" in message
    assert "against the slides' semi-implicit Euler" in message and "kinematic closed form" in message


# -- wrong inertia formula ----------------------------------------------------------------------------

def test_wrong_cylinder_inertia_loses_the_cylinder_cases_only():
    report = graded("tests/fixtures/flawed/wrong_inertia")
    # 1/3·m·l² instead of 1/12·m·l²: relative error ≫ 10 × 1e-12, so no credit; other shapes untouched
    expected = {n: everything(c) for n, c in cases_of(model="inertia").items() if c.request.params["shape"] == "cylinder"}
    assert len(expected) == 2
    assert_losses(report, expected)
    for name in expected:
        c = by_case(report)[name]
        assert c["mistake"]["name"] == "cylinder_third"
        assert c["first_wrong"].startswith("inertia_diagonal[0]")


# -- drag with the wrong sign ------------------------------------------------------------------------

def test_drag_with_the_wrong_sign_loses_translation_but_not_rotation():
    report = graded("tests/fixtures/flawed/drag_sign")
    expected = {}
    for name, case in cases_of(model="rigid_body_2d").items():
        p = case.request.params
        if not p["schedule"] and p["v0"] == [0.0, 0.0]:
            continue  # constant-torque spin: nothing pushes it, v stays 0, the drag's sign never shows
        # F += k·v makes v grow instead of decay: position and velocity errors are far beyond 10 × their
        # bounds (no credit); the angle and ω never see the linear drag and keep theirs
        checks = [m for m in case.truth.tolerances]
        translational = [m for m in checks if m.startswith(("position", "velocity"))]
        expected[name] = (case.spec.points * len(translational) / len(checks), case.spec.fidelity_points)
    assert set(expected) == {"hovercraft_straight", "hovercraft_straight_hidden", "hovercraft_turn",
                             "hovercraft_turn_hidden"}
    assert_losses(report, expected)
    cases = by_case(report)
    for name in expected:
        assert cases[name]["mistake"]["name"] == "drag_sign"
        assert "drag force added instead of subtracted" in cases[name]["mistake"]["message"]
    assert cases["hovercraft_turn"]["first_wrong"].startswith("velocity goes wrong first")
    assert "matches none of" in cases["hovercraft_turn"]["signature"]["message"]


# -- a stopwatch that counts paused time -------------------------------------------------------------

def test_stopwatch_counting_paused_time_loses_the_cases_with_pauses():
    report = graded("tests/fixtures/flawed/stopwatch_paused")
    expected = {n: everything(c) for n, c in cases_of(model="stopwatch").items()
                if any(ev["event"] == "pause" for ev in c.request.params["events"])}
    assert len(expected) == 2 and len(cases_of(model="stopwatch")) == 3  # one case has no pause: kept
    assert_losses(report, expected)
    for name in expected:
        assert by_case(report)[name]["mistake"]["name"] == "counts_paused_time"


def test_the_other_frame_dt_convention_loses_only_frame_dt_and_is_named():
    """dt as the elapsed time since the previous frame puts the slice before a pause in the paused frame
    (17 ms instead of 0) and the rest of a stopped run in the frame after the stop: wrong where the script
    pauses or stops between frames, by ≥ 1 ms ≫ 10 × the 1e-3 µs bound, so its one check of three scores 0;
    the elapsed times are the course's and keep their two thirds."""
    from models.stopwatch import _slice_in_paused_frame, replay

    report = graded("tests/fixtures/flawed/stopwatch_slice")
    expected = {}
    for name, c in cases_of(model="stopwatch").items():
        if _slice_in_paused_frame(c.request)["frame_dt_us"] != replay(c.request.params["events"])["frame_dt_us"]:
            expected[name] = (c.spec.points / 3, 0.0)
    assert expected  # the default rubric's scripts pause or stop between frames
    assert_losses(report, expected)
    for name in expected:
        case = by_case(report)[name]
        assert case["mistake"]["name"] == "slice_in_paused_frame"
        assert [ln["metric"] for ln in case["accuracy"]["checks"] if ln["credit"] < 1] == ["frame_dt_error_max"]


# -- the naive dilation formula ----------------------------------------------------------------------

def test_naive_dilation_loses_the_excess_at_low_speed_and_everything_near_c():
    report = graded("tests/fixtures/flawed/naive_dilation")
    c = 299_792_458.0
    expected = {}
    for name, case in cases_of(model="time_dilation").items():
        v = case.request.params["v"]
        beta2 = (v / c) ** 2
        if beta2 < 1e-12:
            # 1 − β² keeps at most ~ε/β² relative precision of β² (none at all at v = 1 m/s): the excess
            # Δt_e − Δt is wrong far beyond 10 × 1e-14 relative, Δt_e itself is within its ulps
            expected[name] = (case.spec.points / 2, 0.0)
        elif 1 - beta2 < 1e-6:
            # near c, 1 − β² cancels: ~ε/(1 − β²) relative error, 10⁸ ulps in Δt_e and in the excess
            expected[name] = (case.spec.points, 0.0)
    assert set(expected) == {"time_dilation_walking", "time_dilation_car_hidden", "time_dilation_near_c_hidden"}
    assert_losses(report, expected)
    for name in expected:
        assert by_case(report)[name]["mistake"]["name"] == "naive_dilation"


# -- hang, crash, garbage, broken output, resource abuse ------------------------------------------------

def test_a_hang_times_out_that_case_only():
    report = graded("tests/fixtures/flawed/hang")
    assert_losses(report, {n: everything(c) for n, c in cases_of(model="light_clock").items()})
    msg = by_case(report)["light_clock"]["message"]
    # a busy loop meets the 2 s wall-clock limit and the 2 s CPU limit together: which one the grader sees
    # first depends on the machine's load (CPU time lags the wall clock on a busy machine), and both are right
    assert msg.startswith(("timed out", "exceeded the CPU time limit")) and "2 s" in msg, msg


def test_a_crash_loses_its_cases_and_a_fresh_child_answers_the_rest():
    report = graded("tests/fixtures/flawed/crash")
    expected = {n: everything(c) for n, c in cases_of(model="particle_system").items()}
    assert_losses(report, expected)
    for name in expected:
        assert by_case(report)[name]["message"].startswith("crashed: killed by SIGSEGV")


def test_garbage_output_scores_zero_everywhere_with_the_reason():
    report = graded("tests/fixtures/flawed/garbage.sh")
    assert report["kind"] == "executable"
    assert_losses(report, {n: everything(c) for n, c in plan_cases().items()})
    for c in report["cases"]:
        assert "stdout is not one JSON object" in c["message"] and "hello, grader" in c["message"]


def test_protocol_violations_lose_their_cases_with_messages_naming_the_key():
    report = graded("tests/fixtures/flawed/bad_output")
    expected = {n: everything(c) for n, c in plan_cases().items()
                if c.model in ("center_of_mass", "newton", "inertia")}
    assert_losses(report, expected)
    cases = by_case(report)
    assert "values.center_of_mass[0] is not a finite number" in cases["center_of_mass"]["message"]
    assert "values.net_force must be a list of 3 numbers" in cases["newton_second_law"]["message"]
    assert "must be a JSON object, got str" in cases["inertia_sphere"]["message"]


def test_resource_abuse_is_stopped_per_case():
    report = graded("tests/fixtures/flawed/resource_abuse")
    expected = {n: everything(c) for n, c in plan_cases().items()
                if c.model in ("stopwatch", "light_clock", "newton", "center_of_mass", "time_dilation")}
    assert_losses(report, expected)
    cases = by_case(report)
    assert "printed more than" in cases["time_dilation"]["message"]  # 20 MB on stderr: the caps count both
    assert "process limit" in cases["stopwatch"]["message"]
    assert "ran out of memory" in cases["light_clock"]["message"]
    assert "file size limit" in cases["newton_second_law"]["message"]
    assert "network" in cases["center_of_mass"]["message"]


def test_every_fixture_is_covered_here():
    from test_grading_support import FLAWED

    names = {p.name for p in FLAWED.iterdir()}
    named_in_feedback = {  # tests/test_grading_feedback.py: each is named, and loses only where it shows
        "hardcoded_g", "hardcoded_kd", "hardcoded_e", "single_precision_kd", "ignored_torque", "cylinder_half",
        "dilation_not_squared", "no_reflection", "restitution_twice", "schedule_end_ignored", "no_angular_drag",
        "torque_of_world_force"}
    assert names == {"explicit_euler", "wrong_inertia", "drag_sign", "stopwatch_paused", "stopwatch_slice",
                     "naive_dilation", "hang", "crash", "garbage.sh", "bad_output", "resource_abuse",
                     *named_in_feedback}


def test_scenario_models_are_what_the_expectations_assume():
    assert catalog.get("hovercraft_turn").model == "rigid_body_2d"
    assert math.isclose(default_plan().rubric.scoring.partial_credit_multiple, 10.0)
