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


# -- validation that matches the models (issue 19) ---------------------------------------------------------

def _declared_counts():
    """(scenario, symbol, the parameters counted by it) for every count a model declares free
    (ParamSpec.shape with a symbolic first size), on the first catalog scenario of that model."""
    seen, out = set(), []
    for name, sc in sorted(catalog.catalog().items()):
        groups: dict[str, list[str]] = {}
        for key, p in sc.spec.params.items():
            if p.shape and isinstance(p.shape[0], str) and key in sc.params and not p.hidden:
                groups.setdefault(p.shape[0], []).append(key)
        for symbol, keys in groups.items():
            if (sc.model, symbol) not in seen:
                seen.add((sc.model, symbol))
                out.append((name, symbol, tuple(keys)))
    return out


COUNTS = _declared_counts()


def test_the_models_declare_their_free_counts():
    """The point masses and Newton's forces and particles are counted freely (the models take any number)."""
    assert {(catalog.get(n).model, s) for n, s, _ in COUNTS} >= {("center_of_mass", "n"), ("newton", "forces"),
                                                               ("newton", "particles")}


@pytest.mark.parametrize("name, symbol, keys", COUNTS)
def test_a_free_count_can_change_and_the_reference_answers(name, symbol, keys):
    """One more and one fewer of everything a free count counts (the last entry repeated, or dropped) is a
    valid request the reference answers and passes; a mismatch between the lists is one line naming them."""
    from comparisons.run import run_case

    sc = catalog.get(name)
    for change in (lambda v: v + [v[-1]], lambda v: v[:-1] or v):
        ov = {k: change(list(sc.params[k].value)) for k in keys}
        rec = run_case(sc, "reference", overrides=ov, trajectories=False)
        assert rec["status"] == "ok" and rec["passed"], (ov, rec.get("reason"), rec.get("checks"))
    if len(keys) > 1:
        with pytest.raises(ScenarioError) as exc:
            sc.request(overrides={keys[0]: list(sc.params[keys[0]].value) + [sc.params[keys[0]].value[-1]]})
        assert "\n" not in str(exc.value) and keys[0] in str(exc.value)


@pytest.mark.parametrize("name, symbol, keys", COUNTS)
def test_each_entry_keeps_its_declared_length(name, symbol, keys):
    """An entry of a free count with the wrong length (a 2-vector force) is one line naming the entry."""
    sc = catalog.get(name)
    for key in keys:
        shape = sc.spec.params[key].shape
        if len(shape) < 2:
            continue
        value = [list(v) for v in sc.params[key].value]
        value[0] = value[0][:-1]
        with pytest.raises(ScenarioError) as exc:
            sc.request(overrides={key: value})
        assert f"{name}.{key}[0] must have {shape[1]} components" in str(exc.value) and "\n" not in str(exc.value)
        with pytest.raises(ScenarioError, match="at least one"):
            sc.request(overrides={key: []})


def _integer_params():
    return sorted({(name, key) for name, sc in catalog.catalog().items() for key, p in sc.params.items()
                   if isinstance(p.value, int) and not isinstance(p.value, bool) and not p.hidden
                   and sc.spec.params[key].max is None})


@pytest.mark.parametrize("name, key", _integer_params())
def test_integers_stay_integers_however_large(name, key):
    """2⁵³ + 1 (not a double) and 2⁶⁴ are integers: kept exactly, or refused for the run's size, never "must be
    an integer"; 3.5 is not one, 3.0 is 3."""
    from pbm.scenario import SizeError, SizeLimits

    sc = catalog.get(name)
    for big in (2**53 + 1, 2**64):
        try:
            req = sc.request(overrides={key: str(big)}, limits=SizeLimits())
        except SizeError:
            continue
        assert req.params[key] == big and isinstance(req.params[key], int)
    with pytest.raises(ScenarioError, match="must be an integer"):
        sc.request(overrides={key: "3.5"})
    assert sc.resolve({key: "3.0"})[key] == 3


def test_the_seed_is_used_exactly():
    """seed = 2⁵³ + 1 draws other velocities than 2⁵³ (the double both round to)."""
    sc = catalog.get("particle_explosion")
    a = sc.request(overrides={"seed": str(2**53 + 1), "n": "3"}).params["initial_velocities"]
    b = sc.request(overrides={"seed": str(2**53), "n": "3"}).params["initial_velocities"]
    assert a != b


def test_an_integer_beyond_the_doubles_for_a_real_parameter_is_one_line():
    with pytest.raises(ScenarioError, match="must be a finite number") as exc:
        catalog.get("free_fall").request(overrides={"mass": "1" + "0" * 400})
    assert "\n" not in str(exc.value)


def test_the_scenario_texts_state_their_numbers_right():
    """hard_large_step: dt = 1 s against the nutation period 4K/|λ| (written here with mpmath's K and the
    invariants, 50 digits): 1.693 s, so 0.59×; hard_tunnelling: the ball thrown down at 40 m/s from 1 m hits
    at t₁ = (√(v₀² + 2gh) − v₀)/g, leaves at 0.9·√(v₀² + 2gh) and at t = 1 s is 30.66 m up at 26.66 m/s."""
    import re

    import mpmath

    sc = catalog.get("hard_large_step")
    req = sc.request()
    with mpmath.workdps(50):
        I = sorted(mpmath.mpf(x) for x in req.params["inertia_diagonal"])
        w = [mpmath.mpf(x) for x in req.params["omega0"]]
        I_xyz = [mpmath.mpf(x) for x in req.params["inertia_diagonal"]]
        two_t = sum(i * x * x for i, x in zip(I_xyz, w))
        h2 = sum((i * x) ** 2 for i, x in zip(I_xyz, w))
        Ia, Ib, Ic = (I[0], I[1], I[2]) if h2 > two_t * I[1] else (I[2], I[1], I[0])
        m = (Ib - Ia) * (two_t * Ic - h2) / ((Ic - Ib) * (h2 - two_t * Ia))
        lam = mpmath.sqrt((Ic - Ib) * (h2 - two_t * Ia) / (Ia * Ib * Ic))
        period = float(4 * mpmath.ellipk(m) / lam)
    text = re.search(r"([\d.]+)× the ([\d.]+) s nutation period", sc.checks)
    assert float(text.group(2)) == pytest.approx(period, abs=5e-4)
    assert float(text.group(1)) == pytest.approx(sc.time.dt / period, abs=5e-3)
    tun = catalog.get("hard_tunnelling")
    p = tun.defaults()
    g, h, v0, e = -p["g"][1], p["x0"][1], -p["v0"][1], p["restitution"]
    v_hit = math.sqrt(v0 * v0 + 2 * g * h)
    t1 = (v_hit - v0) / g
    up = e * v_hit
    height, speed = up * (1 - t1) - 0.5 * g * (1 - t1) ** 2, up - g * (1 - t1)
    stated = re.search(r"exact ball is ([\d.]+) m up at ([\d.]+) m/s", tun.hard_case["survive"])
    assert float(stated.group(1)) == pytest.approx(height, abs=5e-3)
    assert float(stated.group(2)) == pytest.approx(speed, abs=5e-3)
