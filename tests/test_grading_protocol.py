"""The pbm/1 response checks, the rubric's validation, the credit rule, and docs/protocol.md's examples."""

from __future__ import annotations

import math

import pytest
from test_grading_support import ROOT

from grading import protocol_doc
from grading.protocol import ResponseError, decode, parse_response
from grading.rubric import load
from grading.scoring import credit
from pbm import registry
from pbm import scenario as catalog
from pbm.errors import PbmError
from pbm.protocol import Unsupported


def free_fall_request():
    return catalog.get("free_fall").request(duration=0.003)


def good_response(req):
    k = len(req.sample_steps())
    return {"values": {"final_position": [0.0, 1.0, 0.0], "final_velocity": [0.0, 3.0, 0.0]},
            "trajectory": {"t": [0.0] * k, "position": [[0.0, 1.0, 0.0]] * k, "velocity": [[0.0, 3.0, 0.0]] * k}}


def test_a_valid_response_becomes_a_result():
    req = free_fall_request()
    res = parse_response(req, good_response(req))
    assert res.values["final_position"] == [0.0, 1.0, 0.0]
    assert len(res.trajectory["position"]) == len(req.sample_steps()) == 4


@pytest.mark.parametrize("mutate, message", [
    (lambda r: r["values"].pop("final_velocity"), "values.final_velocity is missing"),
    (lambda r: r["values"].__setitem__("final_position", [0.0, 1.0]), "values.final_position must be a list of 3"),
    (lambda r: r["values"].__setitem__("final_position", [0.0, math.nan, 0.0]),
     "values.final_position[1] is not a finite number"),
    (lambda r: r["trajectory"]["position"].pop(), "trajectory.position must be a 4 × 3"),
    (lambda r: r["trajectory"].pop("velocity"), "trajectory.velocity is missing"),
    (lambda r: r.pop("trajectory"), 'no "trajectory" object'),
    (lambda r: r["values"].__setitem__("final_velocity", "fast"), "values.final_velocity must be"),
    (lambda r: r["values"].__setitem__("final_velocity", [True, 0.0, 0.0]), "values.final_velocity must be"),
])
def test_protocol_violations_name_the_key(mutate, message):
    req = free_fall_request()
    resp = good_response(req)
    mutate(resp)
    with pytest.raises(ResponseError, match=message.replace("[", r"\[").replace("]", r"\]")):
        parse_response(req, resp)


def test_not_implemented_is_unsupported_and_other_errors_are_errors():
    req = free_fall_request()
    with pytest.raises(Unsupported, match="not implemented"):
        parse_response(req, {"error": "not implemented yet"})
    with pytest.raises(ResponseError, match="reported an error: division by zero"):
        parse_response(req, {"error": "division by zero"})
    with pytest.raises(ResponseError, match="must be a JSON object, got list"):
        parse_response(req, [1, 2])


def test_decode_rejects_garbage_and_accepts_nan_for_a_precise_message():
    with pytest.raises(ResponseError, match="not one JSON object.*hello"):
        decode(b"hello {")
    with pytest.raises(ResponseError, match="printed nothing"):
        decode(b"  \n")
    with pytest.raises(ResponseError, match="not UTF-8"):
        decode(b"\xff\xfe")
    req = free_fall_request()
    resp = decode(b'{"values": {"final_position": [NaN, 0, 0], "final_velocity": [0, 0, 0]}}')
    with pytest.raises(ResponseError, match=r"values.final_position\[0\] is not a finite number"):
        parse_response(req, resp)


def test_bounce_lists_may_be_shorter_than_n_apex_but_not_longer():
    req = catalog.get("bouncing_ball").request(duration=0.01)
    k = len(req.sample_steps())
    resp = {"values": {"apex_heights": [], "impact_times": [], "final_position": [0, 1, 0], "final_velocity": [0, 0, 0]},
            "trajectory": {"t": [0.0] * k, "position": [[0, 1, 0]] * k, "velocity": [[0, 0, 0]] * k}}
    parse_response(req, resp)
    resp["values"]["apex_heights"] = [0.5] * 6  # n_apex = 5
    with pytest.raises(ResponseError, match="at most 5"):
        parse_response(req, resp)


def test_credit_full_within_the_bound_linear_to_zero_at_the_multiple():
    assert credit(0.5, 1.0, 10) == 1.0
    assert credit(1.0, 1.0, 10) == 1.0
    assert credit(5.5, 1.0, 10) == pytest.approx(0.5)  # halfway between 1 and 10 bounds
    assert credit(10.0, 1.0, 10) == 0.0
    assert credit(50.0, 1.0, 10) == 0.0
    assert credit(math.nan, 1.0, 10) == 0.0
    assert credit(3.0, 2.0, 4) == pytest.approx((8 - 3) / 6)


def test_default_rubric_loads_and_is_consistent():
    rubric = load()
    assert rubric.max_score() == sum(c.points + c.fidelity_points for c in rubric.cases)
    stepped = {c.name for c in rubric.cases if catalog.get(c.scenario).time is not None}
    assert all(c.fidelity_points > 0 for c in rubric.cases if c.name in stepped)
    assert all(c.fidelity_points == 0 for c in rubric.cases if c.name not in stepped)
    assert any(c.hidden for c in rubric.cases) and any(not c.hidden for c in rubric.cases)
    models = {catalog.get(c.scenario).model for c in rubric.cases}
    assert models == {"particle", "particle_system", "bouncing_ball", "rigid_body_2d", "rigid_body_3d", "inertia",
                      "center_of_mass", "newton", "time_dilation", "light_clock", "stopwatch"}


@pytest.mark.parametrize("text, message", [
    ('[[cases]]\nname = "a"\nscenario = "free_fall"\ncolour = "red"\n', "cases.0.colour: unknown field"),
    ('[[cases]]\nname = "a"\nscenario = "nope"\n', "unknown scenario 'nope'"),
    ('[[cases]]\nname = "a"\nscenario = "free_fall"\nset = { wind = 1.0 }\n', "has no parameter 'wind'"),
    ('[[cases]]\nname = "a"\nscenario = "inertia_rod"\ndt = 0.1\n', "is not time-stepped"),
    ('[scoring]\npartial_credit_multiple = 0.5\n[[cases]]\nname = "a"\nscenario = "free_fall"\n',
     "scoring.partial_credit_multiple"),
    ('cases = [\n', "not valid TOML"),
])
def test_bad_rubrics_are_one_line_errors(tmp_path, text, message):
    from grading.plan import build

    f = tmp_path / "r.toml"
    f.write_text(text)
    with pytest.raises(PbmError, match=message) as err:
        build(load(f))
    assert "\n" not in str(err.value)


def test_missing_rubric_is_a_clear_error(tmp_path):
    with pytest.raises(PbmError, match="no such file"):
        load(tmp_path / "missing.toml")


def test_protocol_doc_examples_match_the_reference_implementation():
    """docs/protocol.md's worked examples are exactly what the harness sends and the reference answers."""
    doc = (ROOT / "docs" / "protocol.md").read_text(encoding="utf-8")
    assert {n for n, _ in protocol_doc.BLOCK.findall(doc)} == {"models", "examples"}
    for spec in registry.models().values():
        assert f"### {spec.name}\n\nRequest (stdin):" in doc, spec.name
    assert protocol_doc.render(doc) == doc, "run: python -m grading.protocol_doc --write docs/protocol.md"


def test_protocol_doc_lists_every_output_key():
    doc = (ROOT / "docs" / "protocol.md").read_text(encoding="utf-8")
    for model, spec in registry.models().items():
        assert f"### `{model}`" in doc
        for key in [*spec.values, *spec.trajectory]:
            assert f"`{key}`" in doc, (model, key)


def test_tolerance_factor_and_multiple_scale_the_credit(tmp_path):
    """A case's tolerance_factor multiplies its bounds, the lecture scheme's own (the impact steps) with the
    others: explicit Euler's bounce apexes and impact times (just outside the semi-implicit bounds) earn full
    credit once the bounds are quadrupled — its impacts, a few steps off the lecture's, still miss — and less
    with a smaller multiple."""
    from test_grading_support import FLAWED

    from grading.plan import build
    from grading.scoring import accuracy
    from grading.submission import SubmissionEngine

    f = tmp_path / "r.toml"
    base = '[[cases]]\nname = "b"\nscenario = "bouncing_ball"\nduration = 2.5\nset = { n_apex = 3 }\n'
    f.write_text(base)
    plain = build(load(f)).cases[0]
    f.write_text(base + "tolerance_factor = 4.0\n")
    loose = build(load(f)).cases[0]
    f.write_text(base + "partial_credit_multiple = 2.0\n")
    strict = build(load(f)).cases[0]
    res = SubmissionEngine(str(FLAWED / "explicit_euler")).run(plain.request)
    p_plain, lines, _ = accuracy(plain, res, 10.0)
    p_loose, loose_lines, _ = accuracy(loose, res, 10.0)
    p_strict, _, _ = accuracy(strict, res, 10.0)
    assert [ln["bound"] * 4 for ln in lines] == pytest.approx([ln["bound"] for ln in loose_lines])
    assert all("tolerance_factor" in ln["why"] for ln in loose_lines)
    assert p_plain < plain.spec.points  # explicit Euler misses the lecture's bound on an impact time
    assert p_plain < p_loose < plain.spec.points
    assert all(ln["credit"] == 1.0 for ln in loose_lines if ln["metric"] != "impact_step_error_max")
    assert p_strict < p_plain
