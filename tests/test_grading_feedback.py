"""Feedback names the cause (issues 9 §4, 16): each flaw of tests/fixtures/flawed/ is named in its feedback —
the mistake operator whose mutant reproduces its answers on every case, a hard-coded constant by its value —,
loses points only where it shows, and a correct answer is never named; hidden cases say as much minus their
inputs; each sample is judged against its own time's bound; the page opens with what is wrong.

Where a flaw shows is derived here from the cases' parameters (the comments say why), independently of
the grader; losses are counted against the correct example's own report, case by case.
"""

from __future__ import annotations

import functools
import html
import json
import re

import numpy as np
import pytest
from test_grading_support import EXAMPLES, FLAWED, by_case, default_plan, graded

from grading import signature
from grading.feedback import render
from grading.gradescope import results_json
from grading.scoring import grade_cases
from grading.submission import SubmissionEngine
from models.rigid_body_2d import on_at
from pbm import registry
from pbm import scenario as catalog
from pbm.protocol import Result

TOL = 1e-9


def cases():
    return default_plan().cases


def of(model):
    return [c for c in cases() if c.model == model]


def turning(case) -> bool:
    """The correct body turns at some sample (ω ≠ 0)."""
    return bool(np.any(np.asarray(case.reference["trajectory"]["angular_velocity"]) != 0))


def turned_while_pushed(case) -> bool:
    """Some thruster fires while the correct body's angle is not 0 (R(Ω) ≠ 1): only then is r_local × f_world
    not r × f."""
    t = case.request.sample_times()
    ang = np.asarray(case.reference["trajectory"]["angle"])
    return any(a != 0 and on_at(case.request.params["schedule"], ti) for a, ti in zip(ang, t))


def segment_ends_early(case) -> bool:
    return any(seg["end"] < case.request.duration for seg in case.request.params["schedule"])


#: fixture → (the cases where its flaw shows, the operator that names it)
FLAWS = {
    # g = −10 in the particle step: no case of the particle models has g = −10
    "hardcoded_g": (lambda c: c.model in ("particle", "particle_system", "bouncing_ball"), "constant:g=g = −10 m/s²"),
    # k_d = 0.3: every rigid-body case but those whose kd is 0.3 (the hidden straight run)
    "hardcoded_kd": (lambda c: c.model == "rigid_body_2d" and c.request.params["kd"] != 0.3,
                     "constant:kd=k_d = 0.3 N·s/m"),
    # e = 0.9: only a bounce with another e (the hidden one)
    "hardcoded_e": (lambda c: c.model == "bouncing_ball" and c.request.params["restitution"] != 0.9,
                    "constant:restitution=e = 0.9"),
    # τ from 0: only where an applied torque is given
    "ignored_torque": (lambda c: c.model == "rigid_body_2d" and c.request.params["applied_torque"] != 0,
                       "hover.applied:dropped"),
    "cylinder_half": (lambda c: c.model == "inertia" and c.request.params["shape"] == "cylinder",
                      "inertia.cylinder:half"),
    # 1 − v/c is not 1 − v²/c² at any speed 0 < v < c
    "dilation_not_squared": (lambda c: c.model == "time_dilation" and 0 < c.request.params["v"],
                             "dilation.form:not_squared"),
    # every bounce has impacts
    "no_reflection": (lambda c: c.model == "bouncing_ball", "bounce.reflect:kept"),
    # e² = e only for e = 0 (a ball that stops at its first impact) and e = 1
    "restitution_twice": (lambda c: c.model == "bouncing_ball" and c.request.params["restitution"] not in (0, 1),
                          "bounce.rebound:twice"),
    "schedule_end_ignored": (lambda c: c.model == "rigid_body_2d" and segment_ends_early(c), "hover.schedule:no_end"),
    # without ω there is no drag on it to miss
    "no_angular_drag": (lambda c: c.model == "rigid_body_2d" and turning(c), "hover.drag_w:dropped"),
    "torque_of_world_force": (lambda c: c.model == "rigid_body_2d" and turned_while_pushed(c),
                              "hover.torque_frame:world"),
}


@functools.cache
def report_of(path: str):
    """The report with its page (html, without the plots) and Gradescope results of the submission at
    ``path`` (relative to the repository)."""
    plan = default_plan()
    rep = dict(graded(path))
    rep["html"] = render(rep, plan)
    return rep, results_json(rep, plan.rubric)


def correct():
    return graded("examples/python/solution.py")


def named(case_record) -> str | None:
    m = case_record.get("mistake")
    if m is None or not m.get("identified"):
        return None
    return "+".join(m["operators"])


@pytest.mark.parametrize("fixture", sorted(FLAWS))
def test_each_flaw_loses_only_where_it_shows_and_is_named(fixture):
    shows, name = FLAWS[fixture]
    report = graded(f"tests/fixtures/flawed/{fixture}")
    ok = by_case(correct())
    expected = {c.spec.name for c in cases() if shows(c)}
    assert expected, fixture  # the default rubric has a case where the flaw shows
    lost = {c["name"] for c in report["cases"] if c["score"] < ok[c["name"]]["score"] - TOL}
    assert lost == expected, (sorted(lost), sorted(expected))
    for c in report["cases"]:
        if c["name"] not in expected:
            assert c["score"] == pytest.approx(ok[c["name"]]["score"], abs=TOL), c["name"]
            continue
        assert named(c) == name, (c["name"], c.get("mistake"))


def test_constants_are_named_by_the_value_used_and_hidden_ones_without_the_cases():
    cs = by_case(graded("tests/fixtures/flawed/hardcoded_g"))
    assert cs["free_fall"]["mistake"]["message"] == (
        "your answers match the lecture's computation with g = −10 m/s² (the course's C++ code's value) in place of"
        " the request's g: read g from the request")
    assert cs["free_fall_hidden"]["mistake"]["message"] == (
        "you used g = −10 m/s² (the course's C++ code's value); this case's g is different: read g from the request")
    kd = by_case(graded("tests/fixtures/flawed/hardcoded_kd"))
    assert "with k_d = 0.3 N·s/m (the course's C++ code's value)" in kd["hovercraft_straight"]["mistake"]["message"]
    e = by_case(graded("tests/fixtures/flawed/hardcoded_e"))["bouncing_ball_hidden"]
    assert e["mistake"]["message"] == ("you used e = 0.9 (the slides' CParticle::simulate's value); this case's e is"
                                       " different: read restitution from the request")
    assert "0.8" not in json.dumps(e["mistake"])


def test_the_courses_float_kd_is_the_lecture_scheme_and_is_named():
    """CHovercraft declares ``float k_d``: the course's own code, fed the request's kd, keeps it in single
    precision.  That is the lecture's scheme with a 7-digit constant (1e-8 relative, far below any scheme's
    O(dt) difference), so it loses nothing; the fidelity message says which constant and why."""
    report = graded("tests/fixtures/flawed/single_precision_kd")
    ok = by_case(correct())
    assert all(c["score"] == pytest.approx(ok[c["name"]]["score"], abs=TOL) for c in report["cases"])
    rounded = [c for c in of("rigid_body_2d") if float(np.float32(c.request.params["kd"])) != c.request.params["kd"]]
    assert rounded  # the default rubric has a kd that float32 does not hold
    for case in rounded:
        fid = by_case(report)[case.spec.name]["fidelity"]
        text = fid["message"] if not case.spec.hidden else fid.get("hidden_message", fid["message"])
        assert fid["passed"] and "kd in single precision" in text and "CHovercraft" in text, text


def test_a_single_precision_constant_the_course_keeps_in_double_still_differs():
    """Only the course's own floats are accepted: on a case whose kd float32 does not hold, the lecture's
    scheme with kd rounded passes fidelity, with the mass rounded it does not."""
    import dataclasses

    from grading.scoring import fidelity

    case = next(c for c in of("rigid_body_2d") if float(np.float32(c.request.params["kd"])) != c.request.params["kd"])
    m = case.request.params["mass"]
    m32 = 1.1 if float(np.float32(m)) == m else float(np.float32(m))  # some mass float32 does not hold
    assert "mass" not in registry.model("rigid_body_2d").course_floats
    for params, passes in (({**case.request.params, "kd": float(np.float32(case.request.params["kd"]))}, True),
                           ({**case.request.params, "mass": m32}, False)):
        res = registry.get("reference").run(dataclasses.replace(case.request, params=params))
        assert fidelity(case, res)["passed"] is passes, params


def test_the_signature_names_no_integrator_it_does_not_match():
    """A schedule with the wrong boundary is no integrator's error: the signature says so and names none (once
    it sent the student to position-first Euler)."""
    c = by_case(graded("tests/fixtures/flawed/schedule_end_ignored"))["hovercraft_turn"]
    assert "closest" not in c["signature"]["message"] and "position-first" in c["signature"]["message"]
    assert c["signature"]["message"].startswith("your hovercraft turn error is not the first-order error of")


# -- a correct answer is never named ---------------------------------------------------------------------

def test_the_lecture_schemes_answers_name_no_mistake():
    """Every scheme the slides present (and each with a course float rounded), at every case's dt, as a
    submission: full marks, and no likely cause anywhere."""
    plan = default_plan()
    for scheme in {name for c in cases() for name in c.references}:
        outcomes = {c.spec.name: Result("ref", "ref", c.references[scheme]["values"], c.references[scheme]["trajectory"])
                    for c in cases() if scheme in c.references}
        graded_cases = grade_cases(plan, outcomes, names=set(outcomes))
        assert all(g["mistake"] is None for g in graded_cases), scheme
        assert all(g["score"] == pytest.approx(g["max_score"]) for g in graded_cases), scheme


def test_a_faithful_scheme_other_than_the_lectures_is_not_called_a_constant():
    """Explicit Euler updates v exactly as semi-implicit Euler does: it is named as explicit Euler, never as a
    constant."""
    report = graded("tests/fixtures/flawed/explicit_euler")
    assert not [c["name"] for c in report["cases"] if c.get("mistake") and
                any(op.startswith(("constant:", "float32:")) for op in c["mistake"].get("operators", []))]


def test_the_correct_example_is_named_nowhere():
    """The example solution's own answers, graded across the cases: no likely cause on any case."""
    plan = default_plan()
    engine = SubmissionEngine(str(EXAMPLES / "python" / "solution.py"), plan.rubric.limits.run_limits())
    try:
        results = engine.run_many([c.request for c in plan.cases])
    finally:
        engine.submission.close()
    assert all(isinstance(r, Result) for r in results)
    graded_cases = grade_cases(plan, {c.spec.name: r for c, r in zip(plan.cases, results)}, names={
        c.spec.name for c in plan.cases})
    assert all(g["mistake"] is None for g in graded_cases)


# -- hidden cases: as specific, without their inputs -------------------------------------------------------

def _numbers(text: str) -> list[float]:
    """Every number written in ``text`` (the slides' section numbers, §1.5, are not numbers of a case)."""
    text = re.sub(r"§[\d.–]+", "", text)
    return [float(m.replace("−", "-")) for m in re.findall(r"[−-]?\d+(?:\.\d+)?(?:e[−-]?\d+)?", text)]


def _secrets(case) -> set[float]:
    """The hidden case's own inputs that are not published (not in the visible cases' settings, not in the
    scenario file): its non-integer numbers, its dt and duration."""
    public = set()
    for c in cases():
        if not c.spec.hidden:
            public |= set(_numbers(json.dumps(c.spec.set)))
    sc = catalog.get(case.spec.scenario)
    public |= set(_numbers(json.dumps(sc.request().params)))
    # the course's own constants a program might have written in (the spec's constants_written): public too
    public |= {x for w in registry.model(case.model).constants_written for x in _numbers(w.text)}
    if sc.time is not None:
        public |= {sc.time.dt, sc.time.duration}
    mine = set(_numbers(json.dumps(case.spec.set))) | {x for x in (case.spec.dt, case.spec.duration) if x}
    return {x for x in mine - public if x != round(x)}


def _hidden_texts(report, gradescope, name) -> list[str]:
    page = report["html"]
    li = html.unescape(re.search(rf"<li><strong>{name}</strong>.*?</li>", page, re.DOTALL).group(0))
    outs = [t["output"] for t in gradescope["tests"] if t["name"].startswith(f"{name}:")]
    return [li, *outs]


@pytest.mark.parametrize("fixture", sorted(FLAWS))
def test_hidden_feedback_names_the_cause_and_shows_none_of_the_hidden_inputs(fixture):
    report, gradescope = report_of(f"tests/fixtures/flawed/{fixture}")
    hidden = [c for c in cases() if c.spec.hidden]
    assert sum(len(_secrets(c)) for c in hidden) > 10
    for case in hidden:
        rec = by_case(report)[case.spec.name]
        texts = _hidden_texts(report, gradescope, case.spec.name)
        secret = _secrets(case)
        for text in texts:
            leaked = [x for x in _numbers(text) if any(abs(x - s) <= 1e-9 * abs(s) for s in secret)]
            assert not leaked, (case.spec.name, leaked, text)
        if rec["score"] < rec["max_score"] - TOL and rec["status"] == "ok":
            assert rec["mistake"] is not None  # the cause is named on hidden cases too …
            assert rec["mistake"]["message"] in texts[0]
            assert all(h in texts[0] for h in rec["hints"])  # … with what went wrong, where
            if rec["fidelity"] and not rec["fidelity"]["passed"]:
                assert "departs first" in texts[0]
            assert "not the lecture's scheme at this dt" not in texts[0]


def test_hidden_fidelity_output_keeps_the_hidden_dt_out():
    _report, gradescope = report_of("examples/python/solution.py")
    for t in gradescope["tests"]:
        if t["name"].startswith(("free_fall_hidden", "bouncing_ball_hidden")) and "fidelity" in t["name"]:
            assert "0.0005" not in t["output"] and "5e-04" not in t["output"]
            assert "at this case's dt" in t["output"]


# -- each sample against its own time's bound --------------------------------------------------------------

def test_a_correct_trajectory_is_wrong_at_no_sample():
    """Every trajectory case, visible and hidden: the lecture scheme's own trajectory is within each sample's
    bound.  Judged against the final time's bound instead, the correct hovercraft turn 'goes wrong' at
    t = 0.39 s, where its ω error peaks above its final one."""
    for case in cases():
        if case.truth.series:
            spec = registry.model(case.model)
            assert signature.first_wrong(spec, case.reference["trajectory"], case.truth,
                                         case.request.sample_times()) is None, case.spec.name
    turn = next(c for c in cases() if c.spec.name == "hovercraft_turn")
    w = np.asarray(turn.reference["trajectory"]["angular_velocity"]) - turn.truth.series["angular_velocity"]
    final = turn.truth.tolerances["angular_velocity_error_final"].bound
    assert np.any(np.abs(w) > final)  # what the old judgement flagged


def _trajectory(fixture: str, case):
    engine = SubmissionEngine(str(FLAWED / fixture), default_plan().rubric.limits.run_limits())
    try:
        return engine.run(case.request).trajectory
    finally:
        engine.submission.close()


@pytest.mark.parametrize("fixture, case_name", [("no_angular_drag", "hovercraft_turn"),
                                                ("hardcoded_g", "free_fall"),
                                                ("torque_of_world_force", "hovercraft_turn")])
def test_a_flaws_first_wrong_time_is_where_its_error_first_passes_that_times_bound(fixture, case_name):
    case = next(c for c in cases() if c.spec.name == case_name)
    traj = _trajectory(fixture, case)
    t = case.request.sample_times()
    first = None  # (sample, −error/bound, key): the first sample where a series' error passes that sample's
    for key, bound in case.truth.sample_bounds.items():  # bound; of those there, the one furthest beyond
        d = np.asarray(traj[key], dtype=float) - case.truth.series[key]
        err = np.abs(d) if d.ndim == 1 else np.linalg.norm(d, axis=1)
        over = np.nonzero(err > bound)[0]
        if len(over):
            i = int(over[0])
            first = min(first or (i, 0.0, key), (i, -err[i] / bound[i], key))
        ok = np.asarray(case.reference["trajectory"][key], dtype=float) - case.truth.series[key]
        ok_err = np.abs(ok) if ok.ndim == 1 else np.linalg.norm(ok, axis=1)
        assert np.all(ok_err <= bound)  # a correct submission's samples are all within theirs
    assert first is not None
    rec = by_case(graded(f"tests/fixtures/flawed/{fixture}"))[case_name]
    i, _ratio, key = first
    step = case.request.sample_steps()[i]
    assert rec["first_wrong"].startswith(f"{key.replace('_', ' ')} goes wrong first: at step {step} (t = {t[i]:.4g} s) ")
    assert " its is " not in rec["first_wrong"]


def test_a_scalar_series_reads_it_is():
    rec = by_case(graded("tests/fixtures/flawed/ignored_torque"))["constant_torque_spin"]
    assert re.match(r"(angle|angular velocity) goes wrong first: at step \d+ \(t = [\d.]+ s\) it is ", rec["first_wrong"])


def test_per_sample_bounds_at_the_final_time_are_the_scalar_bounds():
    """The per-sample bounds judge each sample and change no score: at the final sample they are the bounds
    over the run (free fall's ½|g|·T·dt, the hovercraft's 1.25·dt·max|e₁|), never below the final-value ones."""
    ff = next(c for c in cases() if c.spec.name == "free_fall")
    assert ff.truth.sample_bounds["position"][-1] == pytest.approx(
        ff.truth.tolerances["position_error_max"].bound, rel=1e-12)
    for name in ("hovercraft_turn", "constant_torque_spin"):
        tr = next(c for c in cases() if c.spec.name == name).truth
        assert tr.sample_bounds["position"][-1] == pytest.approx(tr.tolerances["position_error_max"].bound,
                                                                 rel=1e-12)
        assert tr.sample_bounds["velocity"][-1] >= tr.tolerances["velocity_error_final"].bound
        assert np.all(np.diff(tr.sample_bounds["angle"]) >= 0)  # the error so far only grows


def test_a_missing_package_is_told_the_standard_library_rule(tmp_path):
    """`import numpy` fails in the sandbox (no site-packages): the message says why, not only the error."""
    from grading.submission import SubmissionEngine
    from pbm import scenario as catalog

    sub = tmp_path / "solution.py"
    sub.write_text("import numpy as np\n\n\ndef run(request):\n    return {}\n")
    out = SubmissionEngine(str(sub)).run_many([catalog.get("free_fall").request()])[0]
    assert isinstance(out, Exception)
    message = str(out)
    assert "No module named 'numpy'" in message and "standard library only" in message and "\n" not in message


def test_the_courses_own_classes_fed_the_requests_parameters_get_full_marks():
    """Issue 9's bar: the course's classes as the brief describes them (tests/fixtures/course: the kinematic
    closed form at the accumulated elapsed time for free fall, the projectile and the explosion, CParticle's
    bounce, CHovercraft with its float k_d, CStopWatch), with the request's parameters, lose nothing; the
    feedback names the scheme each used."""
    report = graded("tests/fixtures/course")
    assert report["score"] == report["max_score"], [(c["name"], c["score"], c["max_score"]) for c in report["cases"]
                                                    if c["score"] < c["max_score"]]
    cs = by_case(report)
    for name in ("free_fall", "projectile"):
        assert cs[name]["fidelity"]["scheme"] == "kinematic" and "§1.2" in cs[name]["fidelity"]["message"]
    assert "CParticle::simulate" in cs["particle_explosion"]["fidelity"]["message"]
    floats = [c for c in of("rigid_body_2d") if float(np.float32(c.request.params["kd"])) != c.request.params["kd"]]
    assert floats and all("kd in single precision" in cs[c.spec.name]["fidelity"]["message"] for c in floats)


# -- the page: the answer first ---------------------------------------------------------------------------------

def _text(page: str) -> str:
    return html.unescape(re.sub(r"\s+", " ", re.sub(r"<[^>]+>", " ", page)))


def test_the_page_opens_with_what_is_wrong_where_and_the_likely_cause():
    report, _ = report_of("tests/fixtures/flawed/drag_sign")
    text = _text(report["html"])
    head = text[text.index("What is wrong"):text.index("By model")]
    assert "The 2D rigid body and the hovercraft" in head and "hovercraft_turn" in head
    assert "Likely cause: your answers match the lecture's computation with the sign of the drag on v reversed" in head
    assert "hovercraft_turn — inputs: mass = 1 kg" in head  # the visible case's inputs, right there
    assert head.index("What is wrong") < head.index("Likely cause")


def test_an_unexplained_loss_says_so_with_what_differs_and_where():
    report, _ = report_of("tests/fixtures/flawed/elapsed_summed_from_dts")  # a mistake no operator is
    text = _text(report["html"])
    head = text[text.index("What is wrong"):text.index("By model")]
    assert "Likely cause" not in head
    assert "Cause not identified." in head and "what differs from the lecture's scheme: total elapsed us" in head
    assert "stopwatch — inputs: events = [" in head


def test_a_correct_page_says_nothing_is_wrong_and_shows_each_cases_inputs():
    report, _ = report_of("examples/python/solution.py")
    text = _text(report["html"])
    assert "What is wrong nothing every case has full marks" in text
    assert "Likely cause" not in text and "Cause not identified" not in text
    # the stopwatch's script and the light clock's v, L and ticks are on the page
    assert "Inputs: events = [t: 10, event: start; t: 10.016, event: frame" in text
    assert "Inputs: v = 1.8e+08 m/s, mirror_distance = 1 m, ticks = 10" in text


def test_the_page_shows_no_internal_names():
    report, _ = report_of("tests/fixtures/flawed/hardcoded_kd")
    text = _text(report["html"])
    for name in ("comparisons.theory", "second_order_error", "e₂ from the next order"):
        assert name not in text
