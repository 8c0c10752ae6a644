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
from test_grading_support import by_case, default_plan, graded

from comparisons.evaluate import evaluate
from grading.scoring import credit
from pbm import scenario as catalog
from pbm.protocol import Result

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
        lying = y <= 0 and vy == 0  # on the ground at rest (e = 0): its flips are not impacts
        y, vy = y + vy * dt, vy + g * dt
        hit = False
        if y < 0:
            y = -e * y
            if vy < 0:
                vy, hit = -e * vy, not lying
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
            # and the lecture scheme's own check, graded beside the truth's: its impact steps
            credits += [credit(float(rec["metrics"][m]), tol.bound, multiple) for m, tol in case.truth.lecture_tolerances.items()]
            expected[name] = (case.spec.points * (1 - np.mean(credits)), case.spec.fidelity_points)
    assert_losses(report, expected)
    cases = by_case(report)
    for name in ("free_fall", "projectile"):
        assert "has the sign and size of the error explicit Euler" in cases[name]["signature"]["message"]
        assert cases[name]["signature"]["ratio"] == pytest.approx(1.0, abs=0.02)
    for name in expected:  # the mutant with x moved by the old v reproduces every case of each model
        assert cases[name]["mistake"]["operators"] == ["euler.update:explicit"], name
        assert "velocity from before the step (explicit Euler)" in cases[name]["mistake"]["message"]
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
        assert c["mistake"]["operators"] == ["inertia.cylinder:third"]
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
        assert cases[name]["mistake"]["operators"] == ["hover.drag_v:sign"]
        assert "with the sign of the drag on v reversed" in cases[name]["mistake"]["message"]
    assert cases["hovercraft_turn"]["first_wrong"].startswith("velocity goes wrong first")
    # the error is no Euler variant's: the signature says so and names none (the cause is the mutant's)
    assert "is not the first-order error of" in cases["hovercraft_turn"]["signature"]["message"]
    assert "closest" not in cases["hovercraft_turn"]["signature"]["message"]


# -- a stopwatch that counts paused time -------------------------------------------------------------

def test_stopwatch_counting_paused_time_loses_the_cases_with_pauses():
    report = graded("tests/fixtures/flawed/stopwatch_paused")
    expected = {n: everything(c) for n, c in cases_of(model="stopwatch").items()
                if any(ev["event"] == "pause" for ev in c.request.params["events"])}
    assert len(expected) == 3 and len(cases_of(model="stopwatch")) == 4  # one case has no pause: kept
    assert_losses(report, expected)
    for name in expected:
        assert by_case(report)[name]["mistake"]["operators"] == ["watch.pause:ignored"]


def test_the_other_frame_dt_convention_loses_only_frame_dt_and_is_named():
    """dt as the elapsed time since the previous frame puts the slice before a pause in the paused frame
    (17 ms instead of 0) and the rest of a stopped run in the frame after the stop: wrong where the script
    pauses or stops between frames, by ≥ 1 ms ≫ 10 × the 1e-3 µs bound, so its one check of three scores 0;
    the elapsed times are the course's and keep their two thirds."""
    from models.stopwatch import replay

    report = graded("tests/fixtures/flawed/stopwatch_slice")
    expected = {}
    for name, c in cases_of(model="stopwatch").items():
        events = c.request.params["events"]
        course = replay(events)
        if _running_time_differences(events, course["total_elapsed_us"]) != course["frame_dt_us"]:
            expected[name] = (c.spec.points / 3, 0.0)
    assert expected  # the default rubric's scripts pause or stop between frames
    assert_losses(report, expected)
    for name in expected:
        case = by_case(report)[name]
        assert case["mistake"]["operators"] == ["watch.frame:running"]
        assert [ln["metric"] for ln in case["accuracy"]["checks"] if ln["credit"] < 1] == ["frame_dt_error_max"]


def _running_time_differences(events, totals):
    """The other convention, written here from its definition: each frame's dt is the running (elapsed) time
    since the previous frame, measured afresh from each start."""
    dts, prev = [], 0.0
    for ev in events:
        if ev["event"] == "start":
            prev = 0.0
        elif ev["event"] == "frame":
            dts.append(totals[len(dts)] - prev)
            prev = totals[len(dts) - 1]
    return dts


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
        assert by_case(report)[name]["mistake"]["operators"] == ["dilation.form:naive"]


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


# -- issue 16's fresh submissions: written in a student's style, without the operators' code ----------------

#: fixture → {model whose cases it loses: the operators that name it there, or () where none should: the
#: cause is then "not identified", the honest answer for a mistake no operator is}
FRESH = {
    "impact_one_step_early": {"bouncing_ball": ("bounce.impact_time:early",)},
    "quaternion_left": {"rigid_body_3d": ("orient.product:swapped",)},
    "euler_in_place": {"rigid_body_3d": ("euler.update:in_place",)},
    "thrusters_after_step": {"rigid_body_2d": ("hover.switch_time:late",)},
    "stopwatch_dt_seconds": {"stopwatch": ("unit:frame_dt_us:us->s",)},
    "light_clock_extra_tick": {"light_clock": ("clock.ticks:late",)},
    "box_cyclic": {"inertia": ("order:box:inertia_diagonal:120",)},
    "torque_about_centroid": {"newton": ("newton.torque_origin:centroid",)},
    # the bounce before the move records each impact a step late: the rubric cannot tell the two apart
    "collide_then_step": {"bouncing_ball": ("bounce.order:before_move",)},
    "mass_inertia_exchanged": {"rigid_body_2d": ("exchanged:mass:inertia",)},
    "rotate_sum_once": {},  # not flawed: R(Ω) is linear, turning the sum is turning each
    "angle_trapezoid": {"rigid_body_2d": ("hover.update:trapezoid_angle",)},
    "speed_of_light_3e8": {"time_dilation": ("time.c:rounded",), "light_clock": ("time.c:rounded",)},
    "net_force_last_only": {"newton": ("newton.forces:last",)},
    "explosion_one_velocity": {"particle_system": ("system.velocities:first",)},
    "velocity_sample_before_update": {"particle": ("lagged:velocity",)},
    "apex_in_cm": {"bouncing_ball": ("unit:apex_heights:m->cm",)},
    "euler_wrong_moment": {"rigid_body_3d": ("euler.inverse:021",)},
    "elapsed_summed_from_dts": {"stopwatch": ()},
    "ring_izz_as_disc": {"inertia": ()},
    "gamma_minus_one": {"time_dilation": ()},
    # the programming slips (pbm.slips) and coupled components computed in place (mutation.coupled)
    "cross_in_place": {"newton": ("newton.cross:in_place",), "rigid_body_3d": ("euler.gyro_product:in_place",)},
    "thrusters_r_reversed": {"rigid_body_2d": ("table:thrusters.position:reversed",)},
    "angle0_as_degrees": {"rigid_body_2d": ("degrees:angle0",)},
    "apex_never_reset": {"bouncing_ball": ("bounce.apex:not_reset",)},
    "elapsed_to_now_while_paused": {"stopwatch": ("watch.paused_elapsed:now",)},
    "quaternion_not_normalised": {"rigid_body_3d": ("orient.form:unnormalised",)},
    "cross_term_sign": {"newton": ("newton.cross:sign_y",), "rigid_body_3d": ("euler.gyro_product:sign_second",)},
}


@pytest.mark.parametrize("fixture", sorted(FRESH))
def test_fresh_flaws_are_caught_and_named_or_told_not_identified_never_misnamed(fixture):
    """Submissions written in a student's style, each one mistake, without the operators' code (issue 16): each
    loses points in the models its mistake is in and only there, and each lost case is named by the operators
    that are its mistake or says plainly that the cause was not identified: never another operator."""
    expected = FRESH[fixture]
    report = graded(f"tests/fixtures/flawed/{fixture}")
    lost = [c for c in report["cases"] if c["score"] < c["max_score"] - TOL]
    assert {c["model"] for c in lost} == set(expected)
    for c in lost:
        m, operators = c["mistake"], expected[c["model"]]
        if operators:
            assert m["identified"] and tuple(m["operators"]) == operators, (c["name"], m)
        else:
            assert not m["identified"] and m["message"].startswith("the cause was not identified"), (c["name"], m)
    if not expected:
        assert all(c["mistake"] is None for c in report["cases"])


def test_every_fixture_is_covered_here():
    from test_grading_support import FLAWED

    names = {p.name for p in FLAWED.iterdir()}
    named_in_feedback = {  # tests/test_grading_feedback.py: each is named, and loses only where it shows
        "hardcoded_g", "hardcoded_kd", "hardcoded_e", "single_precision_kd", "ignored_torque", "cylinder_half",
        "dilation_not_squared", "no_reflection", "restitution_twice", "schedule_end_ignored", "no_angular_drag",
        "torque_of_world_force"}
    assert names == {"explicit_euler", "wrong_inertia", "drag_sign", "stopwatch_paused", "stopwatch_slice",
                     "naive_dilation", "hang", "crash", "garbage.sh", "bad_output", "resource_abuse",
                     *named_in_feedback, *FRESH}


def test_scenario_models_are_what_the_expectations_assume():
    assert catalog.get("hovercraft_turn").model == "rigid_body_2d"
    assert math.isclose(default_plan().rubric.scoring.partial_credit_multiple, 10.0)
