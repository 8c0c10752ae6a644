"""The scenario catalog: every file validates, and every kind of bad input gives one clear error."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pbm import scenario as catalog
from pbm.errors import ScenarioError, UnknownNameError

REQUIRED = ["free_fall", "projectile", "particle_explosion", "bouncing_ball", "hovercraft_straight",
            "hovercraft_turn", "constant_torque_spin", "inertia_sphere", "inertia_shell", "inertia_cylinder",
            "inertia_box", "inertia_rod", "inertia_capsule", "center_of_mass", "time_dilation", "light_clock",
            "torque_free_stable", "torque_free_tumbling"]


def test_catalog_has_every_required_scenario():
    missing = set(REQUIRED) - set(catalog.catalog())
    assert not missing, f"missing scenarios: {sorted(missing)}"


@pytest.mark.parametrize("name", sorted(catalog.catalog()))
def test_every_scenario_builds_a_request_with_documented_parameters(name):
    sc = catalog.get(name)
    for key, p in sc.params.items():
        assert p.doc.strip(), f"{name}.{key} has no doc"
        assert isinstance(p.unit, str)
    req = sc.request()
    assert req.scenario == name and req.model == sc.model
    if sc.time:
        assert req.steps == round(sc.time.duration / sc.time.dt)
        assert req.sample_steps()[0] == 0 and req.sample_steps()[-1] == req.steps


def test_free_fall_is_the_slides_example():
    p = catalog.get("free_fall").defaults()
    assert p["x0"] == [0.0, 1.0, 0.0] and p["v0"] == [0.0, 3.0, 0.0] and p["g"] == [0.0, -9.8, 0.0]
    assert catalog.get("free_fall").time.duration == 1.0


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    return path


GOOD = """
name = "{name}"
title = "t"
model = "particle"
lecture = "1.2"
checks = "c"
truth = "parabola"
[time]
duration = 1.0
dt = 0.01
[params]
x0 = {{ value = [0.0, 1.0, 0.0], unit = "m", doc = "initial position" }}
v0 = {{ value = [0.0, 0.0, 0.0], unit = "m/s", doc = "initial velocity" }}
g = {{ value = [0.0, -9.8, 0.0], unit = "m/s^2", doc = "gravity" }}
mass = {{ value = 1.0, unit = "kg", doc = "mass", min = 0.0, exclusive_min = true }}
"""


def test_a_good_file_loads_and_runs(tmp_path):
    from comparisons.run import run_case

    path = write(tmp_path, "drop", GOOD.format(name="drop"))
    rec = run_case(str(path), "reference")
    assert rec["status"] == "ok" and rec["passed"]


@pytest.mark.parametrize("mutate, field", [
    (lambda s: s.replace('model = "particle"', 'model = "warp_drive"'), "model"),
    (lambda s: s.replace('duration = 1.0', 'duration = -1.0'), "time.duration"),
    (lambda s: s.replace('dt = 0.01', 'dt = "fast"'), "time.dt"),
    (lambda s: s.replace('title = "t"\n', ''), "title"),
    (lambda s: s.replace('checks = "c"', 'checks = "c"\ncolour = "red"'), "colour"),
    (lambda s: s.replace('value = 1.0, unit = "kg"', 'value = -1.0, unit = "kg"'), "params.mass"),
    (lambda s: s.replace('unit = "m", doc = "initial position"', 'unit = "km", doc = "initial position"'),
     "params.x0"),
    (lambda s: s.replace('checks = "c"', 'checks = "c"\nprimary_metric = "warp_error"'), "warp_error"),
    (lambda s: s.replace('truth = "parabola"', 'truth = "bounce"'), "truth"),
    (lambda s: s.replace('mass = {', 'spin = { value = 1.0 }\nmass = {'), "spin"),  # not the model's
])
def test_malformed_file_names_the_file_and_the_field(tmp_path, mutate, field):
    path = write(tmp_path, "bad", mutate(GOOD.format(name="bad")))
    with pytest.raises(ScenarioError) as exc:
        catalog.load_file(path)
    msg = str(exc.value)
    assert "bad.toml" in msg and field in msg and "\n" not in msg


def test_unit_and_doc_come_from_the_model_and_its_range_still_holds(tmp_path):
    """A parameter may leave out its unit and doc (the model's are used); a file may narrow the model's
    range but not widen it: the model's range holds on every value."""
    text = GOOD.format(name="terse").replace(', unit = "m", doc = "initial position"', '')
    text = text.replace('mass = { value = 1.0, unit = "kg", doc = "mass", min = 0.0, exclusive_min = true }',
                        'mass = { value = 1.0, min = -5.0 }')
    assert "initial position" not in text and 'unit = "kg"' not in text
    sc = catalog.load_file(write(tmp_path, "terse", text))
    spec = sc.spec
    assert (sc.params["x0"].unit, sc.params["x0"].doc) == (spec.params["x0"].unit, spec.params["x0"].doc)
    assert sc.params["mass"].unit == "kg"
    with pytest.raises(ScenarioError, match="must be > 0 kg"):
        sc.request(overrides={"mass": "-1"})
    narrow = GOOD.format(name="narrow").replace('min = 0.0, exclusive_min = true', 'min = 0.5, max = 2.0')
    sc = catalog.load_file(write(tmp_path, "narrow", narrow))
    with pytest.raises(ScenarioError, match="must be <= 2 kg"):
        sc.request(overrides={"mass": "3"})
    with pytest.raises(ScenarioError, match="must be >= 0.5 kg"):
        sc.request(overrides={"mass": "0.1"})


def test_negative_mass_in_a_file_is_rejected_with_the_range(tmp_path):
    path = write(tmp_path, "heavy", GOOD.format(name="heavy").replace('value = 1.0, unit = "kg"', 'value = -2.0, unit = "kg"'))
    with pytest.raises(ScenarioError, match=r"must be > 0 kg, got -2"):
        catalog.load_file(path)


def test_not_toml_and_wrong_name(tmp_path):
    with pytest.raises(ScenarioError, match="not valid TOML"):
        catalog.load_file(write(tmp_path, "broken", "name = [unclosed"))
    with pytest.raises(ScenarioError, match="does not match the file name"):
        catalog.load_file(write(tmp_path, "other", GOOD.format(name="drop")))


def test_unknown_scenario_suggests_a_close_name():
    with pytest.raises(UnknownNameError, match="did you mean free_fall"):
        catalog.get("free_fal")


@pytest.mark.parametrize("overrides, message", [
    ({"nope": "1"}, "has no parameter 'nope'"),
    ({"mass": "heavy"}, "cannot parse"),
    ({"mass": "-1"}, "must be > 0"),
    ({"x0": "[1, 2]"}, "must have 3 components"),
    ({"mass": "nan"}, "must be finite"),
    ({"mass": "inf"}, "must be finite"),
])
def test_bad_overrides(overrides, message):
    with pytest.raises((ScenarioError, UnknownNameError), match=message):
        catalog.get("free_fall").request(overrides=overrides)


@pytest.mark.parametrize("dt", [0, -1e-3, float("nan"), float("inf"), "abc"])
def test_bad_dt(dt):
    with pytest.raises(ScenarioError, match="dt must be"):
        catalog.get("free_fall").request(dt=dt)


def test_dt_on_a_static_scenario_is_an_error():
    with pytest.raises(ScenarioError, match="not time-stepped"):
        catalog.get("inertia_box").request(dt=1e-3)


def test_v_at_or_above_c_is_rejected():
    for v in ("299792458", "3e8"):
        with pytest.raises(ScenarioError, match="must be < 299792458 m/s"):
            catalog.get("time_dilation").request(overrides={"v": v})


@settings(deadline=None)  # no timing asked: a loaded machine must not fail it
@given(st.floats(min_value=1e-6, max_value=1e6, allow_nan=False))
def test_numeric_overrides_round_trip_through_their_string_form(x):
    req = catalog.get("free_fall").request(overrides={"mass": repr(x)})
    assert req.params["mass"] == x


def test_steps_and_final_time_follow_dt():
    req = catalog.get("free_fall").request(dt=0.3)  # 1 s / 0.3 s rounds to 3 steps
    assert req.steps == 3 and math.isclose(req.duration, 0.9)
