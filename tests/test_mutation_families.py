"""The operator families that need no hand-written operator (issue 16): the programming slips of
:mod:`pbm.slips`, generated from every spec, and the coupled components of :func:`pbm.mutation.coupled`.

Each family fits some model of the registry and shows on the default rubric (so it can be named); each
rule makes exactly the mistake it says, and makes no mutant where it does not fit.  The self-consistency of
every operator (named by itself alone, a correct answer named nothing) is tests/test_grading_operators.py's.
"""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest
from test_grading_support import default_plan

from grading.mutants import tables
from pbm import mutation, registry, slips
from pbm.protocol import Request

GENERATORS = [f for name, f in inspect.getmembers(slips, inspect.isfunction)
              if name.endswith("_operators") and f.__module__ == slips.__name__]


def _slips(generator) -> list[mutation.Operator]:
    out = []
    for model, spec in registry.models().items():
        args = (spec, tables(model)) if "tables" in inspect.signature(generator).parameters else (spec,)
        out += generator(*args)
    return out


@pytest.mark.parametrize("generator", GENERATORS, ids=lambda f: f.__name__)
def test_every_slip_family_fits_some_model_and_the_default_rubric_shows_it(generator):
    ops = _slips(generator)
    assert ops, f"{generator.__name__} fits no model of the registry"
    shown = {op for causes in default_plan().causes.values() for cause in causes for op in cause.operators}
    assert {op.key for op in ops} & shown, f"no case of the default rubric shows any of {generator.__name__}'s"
    for op in ops:
        assert op.sentence and op.hidden and op.family != "code", op.key


def test_every_coupled_site_is_a_vector_operation_the_rubric_shows():
    coupled = [(model, s) for model, spec in registry.models().items() for s in spec.sites if s.kind == "coupled"]
    assert coupled
    shown = {op for causes in default_plan().causes.values() for cause in causes for op in cause.operators}
    for model, site in coupled:
        assert f"{site.name}:in_place" in shown, (model, site.name)


def test_rotate2_in_place_reads_the_rotated_x():
    c, s = math.cos(0.7), math.sin(0.7)
    assert mutation.rotate2("x.turn")(c, s, 2.0, -1.0) == (c * 2.0 + s * 1.0, s * 2.0 - c * 1.0)
    with mutation.applied("x.turn", mutation.Alternative("in_place", "with …", "in_place")):
        x, y = mutation.rotate2("x.turn")(c, s, 2.0, -1.0)
    assert x == c * 2.0 + s * 1.0 and y == s * x - c * 1.0
    assert abs(y - (s * 2.0 - c * 1.0)) > 0.1  # the mistake moves y wherever the angle is not 0


def test_cross3_in_place_reads_the_components_already_overwritten():
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(5, 3)), rng.normal(size=(5, 3))
    a0 = a.copy()
    np.testing.assert_array_equal(mutation.cross3("x.cross")(a, b), np.cross(a, b))
    with mutation.applied("x.cross", mutation.Alternative("in_place", "with …", "in_place")):
        got = mutation.cross3("x.cross")(a, b)
    c0 = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    c1 = a[:, 2] * b[:, 0] - c0 * b[:, 2]
    c2 = c0 * b[:, 1] - c1 * b[:, 0]
    np.testing.assert_array_equal(got, np.stack([c0, c1, c2], axis=1))
    np.testing.assert_array_equal(got[:, 0], np.cross(a, b)[:, 0])  # the first component is still right
    assert np.all(np.abs(got[:, 1:] - np.cross(a, b)[:, 1:]) > 0)
    np.testing.assert_array_equal(a, a0)  # the operand itself is left alone


def test_a_fraction_in_integer_arithmetic_is_its_floor():
    half = mutation.factor("x.half", "the ½ of ½·g·t²", "s = ½·g·t²", 0.5)
    assert {a.key: a.value for a in half.alternatives}["integer"] == 0.0
    five_halves = {a.key: a.value for a in mutation.factor("x.f", "the 5/2", "…", 2.5).alternatives}
    assert five_halves["integer"] == pytest.approx(2 / 2.5)
    assert "integer" not in {a.key for a in mutation.factor("x.two", "the 2", "…", 2.0).alternatives}


def _op(ops, key):
    return next(op for op in ops if op.key == key)


def test_an_aliased_series_is_every_sample_the_last_and_fits_only_a_series_of_two_or_more():
    spec = registry.model("particle")
    ops = slips.alias_operators(spec)
    traj = {"t": [0.0, 0.1, 0.2], "position": [[0, 1, 0], [0, 2, 0], [0, 3, 0]], "velocity": [[1, 0, 0]] * 3}
    values = {"final_position": [0, 3, 0], "final_velocity": [1, 0, 0]}
    v, t = _op(ops, "aliased:position:every").answer({}, values, traj)
    assert t["position"] == [[0, 3, 0]] * 3 and t["velocity"] == traj["velocity"] and v == values
    _, t = _op(ops, "aliased:all:after_first").answer({}, values, traj)
    assert t["position"] == [[0, 1, 0], [0, 3, 0], [0, 3, 0]]
    assert _op(ops, "aliased:velocity:every").answer({}, values, traj) is None  # already constant: no mutant
    short = {k: x[:1] for k, x in traj.items()}
    assert _op(ops, "aliased:position:every").answer({}, values, short) is None


def test_a_stale_quantity_stays_at_its_first_sample_in_its_series_and_final_value():
    spec = registry.model("particle")
    traj = {"t": [0.0, 0.1], "position": [[0, 1, 0], [0, 2, 0]], "velocity": [[1, 0, 0], [1, -1, 0]]}
    values = {"final_position": [0, 2, 0], "final_velocity": [1, -1, 0]}
    v, t = _op(slips.stale_operators(spec), "stale:velocity").answer({}, values, traj)
    assert v == {"final_position": [0, 2, 0], "final_velocity": [1, 0, 0]}
    assert t["velocity"] == [[1, 0, 0]] * 2 and t["position"] == traj["position"]


def test_a_copied_component_takes_another_components_value_in_every_row():
    spec = registry.model("particle_system")
    ops = slips.copy_operators(spec)
    values = {"final_position": [1, 2, 3], "final_velocity": [4, 5, 6], "final_positions": [[1, 2, 3], [7, 8, 9]]}
    v, _ = _op(ops, "copied:position:y->z").answer({}, values, None)
    assert v["final_position"] == [1, 2, 2] and v["final_velocity"] == [4, 5, 6]
    v, _ = _op(ops, "copied:positions:x->y").answer({}, values, None)
    assert v["final_positions"] == [[1, 1, 3], [7, 7, 9]]
    assert not any(op.key.endswith("->all") for op in ops)  # no series: one number may equal another by chance
    moving = slips.copy_operators(registry.model("particle"))
    traj = {"t": [0, 1], "position": [[1, 2, 3], [4, 5, 6]], "velocity": [[0, 0, 0], [1, 1, 1]]}
    v, t = _op(moving, "copied:position:z->all").answer({}, {"final_position": [4, 5, 6]}, traj)
    assert v["final_position"] == [6, 6, 6] and t["position"] == [[3, 3, 3], [6, 6, 6]] and t["velocity"] == traj["velocity"]


def test_the_loop_one_step_short_or_long_answers_another_number_of_steps():
    spec = registry.model("particle")
    ops = slips.loop_operators(spec)
    req = Request("s", "particle", {}, dt=0.01, steps=10, sample_stride=1)
    assert _op(ops, "loop:short").request(req).steps == 9 and _op(ops, "loop:long").request(req).steps == 11
    one = Request("s", "particle", {}, dt=0.01, steps=1, sample_stride=1)
    assert _op(ops, "loop:short").request(one) is None
    assert not slips.loop_operators(registry.model("inertia"))  # no steps, no loop


def test_an_angle_read_as_degrees_is_converted_and_an_angle_of_zero_fits_nothing():
    spec = registry.model("rigid_body_2d")
    op = _op(slips.angle_operators(spec), "degrees:angle0")
    assert op.params({"angle0": 90.0})["angle0"] == pytest.approx(math.pi / 2)
    assert op.params({"angle0": 0.0}) is None
    vec = _op(slips.angle_operators(registry.model("rigid_body_3d")), "degrees:omega0")
    assert vec.params({"omega0": [180.0, 0.0, 0.0]})["omega0"] == pytest.approx([math.pi, 0.0, 0.0])


def test_a_table_out_of_order_moves_one_field_against_the_others():
    spec = registry.model("rigid_body_2d")
    ops = slips.table_operators(spec, {"thrusters": ("position", "force")})
    rows = [{"name": n, "position": [i, 0], "force": [0, i]} for i, n in enumerate("abc")]
    new = _op(ops, "table:thrusters.position:reversed").params({"thrusters": rows})["thrusters"]
    assert [r["name"] for r in new] == ["a", "b", "c"] and [r["force"] for r in new] == [[0, 0], [0, 1], [0, 2]]
    assert [r["position"] for r in new] == [[2, 0], [1, 0], [0, 0]]
    new = _op(ops, "table:thrusters.force:shifted").params({"thrusters": rows})["thrusters"]
    assert [r["force"] for r in new] == [[0, 1], [0, 2], [0, 0]]
    assert _op(ops, "table:thrusters.force:shifted").params({"thrusters": rows[:1]}) is None


def test_the_tables_are_found_in_the_catalog_and_a_vector_is_not_one():
    for model in registry.models():
        found = tables(model)
        for param in found:
            assert param in registry.model(model).params, (model, param)
    assert "thrusters" in tables("rigid_body_2d") and "x0" not in tables("rigid_body_2d")
    assert "x0" not in tables("particle_system") and "g" not in tables("newton")


def test_an_input_read_for_another_takes_its_rows_index_by_index_and_only_of_the_same_unit():
    """The particles' positions read where the forces' points belong: the first rows of the longer list (its
    i-th row read in a loop over the forces), never from a shorter list, never across units or kinds."""
    spec = registry.model("newton")
    ops = {op.key: op for op in slips.input_operators(spec)}
    op = ops["input:application_points<-particle_positions"]
    p = {"application_points": [[1.0, 0.0, 0.0]], "particle_positions": [[0.0, 2.0, 0.0], [5.0, 5.0, 5.0]]}
    assert op.params(p)["application_points"] == [[0.0, 2.0, 0.0]]
    back = ops["input:particle_positions<-application_points"]
    assert back.params(p) is None  # one row cannot stand for two
    assert op.params({**p, "particle_positions": [[1.0, 0.0, 0.0]]}) is None  # the same value: no mistake shows
    units = {spec.params[k].unit for k in ("application_points", "particle_positions")}
    assert units == {"m"} and not any(k.startswith("input:forces<-") and "points" in k for k in ops)
    assert all(spec.params[k.split(":")[1].split("<-")[0]].unit == spec.params[k.split("<-")[1]].unit for k in ops)


def test_a_final_value_never_updated_is_its_initial_state_or_the_mean_of_its_items():
    """The explosion's mean velocity left at the initial velocities' mean (positions right, velocities never
    stepped); a vector left at a vector initial state; nothing where the kinds differ or the value is right."""
    spec = registry.model("particle_system")
    ops = {op.key: op for op in slips.stale_value_operators(spec)}
    vel = ops["stale:final_velocity=mean:initial_velocities"].answer
    params = {"initial_velocities": [[1.0, 2.0, 0.0], [3.0, 0.0, 0.0]], "x0": [0.0, 1.0, 0.0]}
    values = {"final_velocity": [0.0, -8.0, 0.0], "final_position": [1.0, 1.0, 1.0]}
    assert vel(params, values, None)[0]["final_velocity"] == [2.0, 1.0, 0.0]
    assert vel(params, {**values, "final_velocity": [2.0, 1.0, 0.0]}, None) is None
    assert ops["stale:final_position=x0"].answer(params, values, None)[0]["final_position"] == [0.0, 1.0, 0.0]
    assert not any(k.startswith("stale:final_positions") for k in ops)  # one row per particle: no initial state
    assert ops["stale:final_velocity=initial_velocities"].answer(params, values, None) is None  # rows: only their mean
    assert all(slips.INITIAL.search(k.split("=")[1].removeprefix("mean:")) for k in ops)
