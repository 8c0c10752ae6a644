"""The six static models' specs (models/inertia.py, center_of_mass.py, newton.py, time_dilation.py,
light_clock.py, stopwatch.py).

1. Each spec is fit to register, and its catalog scenarios fit it (keys, units, ranges, contract).
2. Metrics, the hard-case kind, the report's naive-dilation rows (against mpmath and the reference's
   formula as written), the stopwatch truth's float replay (against the reference's) and the output
   contract are checked on their own terms.  (That each truth was ported bit for bit from the old
   comparisons.truths tables was shown while they existed, commit c53d4e2; with them gone, 3 checks
   every truth's values independently.)
3. Each truth is checked against an independent computation on random valid inputs (hypothesis).
(That each mistake operator shows on the default rubric and is named by itself alone is
tests/test_grading_operators.py's.)

Requests are built straight from the scenario files (tomllib), not through pbm.scenario.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

import mpmath
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from models import center_of_mass, inertia, light_clock, newton, stopwatch, time_dilation
from pbm.contract import check_output, check_values
from pbm.model import problems
from pbm.protocol import Request

SPECS = {m.SPEC.name: m.SPEC for m in (inertia, center_of_mass, newton, time_dilation, light_clock, stopwatch)}
SCENARIO_DIR = Path(__file__).resolve().parents[1] / "scenarios"
C = 299_792_458


def _scenario_files() -> dict[str, dict[str, Any]]:
    out = {}
    for path in sorted(SCENARIO_DIR.glob("*.toml")):
        with path.open("rb") as fh:
            data = tomllib.load(fh)
        if data.get("model") in SPECS:
            out[data["name"]] = data
    return out


SCENARIOS = _scenario_files()


def request_of(name: str, **overrides: Any) -> Request:
    sc = SCENARIOS[name]
    params = {k: v["value"] for k, v in sc["params"].items()}
    params.update(overrides)
    return Request(scenario=name, model=sc["model"], params=params)


def over_values(hc: dict[str, Any]) -> tuple[str | None, list[Any]]:
    """(parameter, values) a hard case runs over: ``over``/``values``, or the older ``speeds`` of v."""
    if hc.get("over"):
        return hc["over"], list(hc.get("values", []))
    if "speeds" in hc:
        return "v", list(hc["speeds"])
    return None, []


def requests_of(model: str) -> list[Request]:
    """Every catalog scenario of the model; for a hard case run over a parameter, one per value."""
    out = []
    for name, sc in SCENARIOS.items():
        if sc["model"] != model:
            continue
        out.append(request_of(name))
        key, xs = over_values(sc.get("hard_case") or {})
        out += [request_of(name, **{key: x}) for x in xs]
    return out


CASES = [pytest.param(m, r, id=f"{m}-{r.scenario}-{i}") for m in SPECS for i, r in enumerate(requests_of(m))]


def test_every_static_model_has_catalog_scenarios():
    assert {sc["model"] for sc in SCENARIOS.values()} == set(SPECS)


# -- 1. fit to register; the scenario files fit the spec ----------------------------------------------------

@pytest.mark.parametrize("model", sorted(SPECS))
def test_spec_has_no_problems(model):
    spec = SPECS[model]
    assert problems(spec) == []
    assert spec.primary is None and not spec.trajectory  # static: nothing to sweep, no trajectory


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_scenario_file_fits_its_spec(name):
    """Keys known and required ones present, units the spec's, ranges narrowed never widened, and a
    truth the spec registers."""
    sc = SCENARIOS[name]
    spec = SPECS[sc["model"]]
    assert sc["truth"] in spec.truths
    declared = sc["params"]
    assert set(declared) <= set(spec.params), set(declared) - set(spec.params)
    assert {k for k, p in spec.params.items() if p.required} <= set(declared)
    for key, d in declared.items():
        p = spec.params[key]
        assert d.get("unit", "") == p.unit, key
        if p.min is not None:
            assert "min" in d and (d["min"] > p.min or (d["min"] == p.min and (d.get("exclusive_min", False)
                                                                                 or not p.exclusive_min))), key
        if p.max is not None:
            assert "max" in d and (d["max"] < p.max or (d["max"] == p.max and (d.get("exclusive_max", False)
                                                                                 or not p.exclusive_max))), key
        if p.choices is not None:
            assert set(d["choices"]) <= set(p.choices), key
    spec.validate(request_of(name).params)


@pytest.mark.parametrize("model, req", CASES)
def test_truth_values_meet_the_output_contract(model, req):
    spec = SPECS[model]
    for truth in spec.truths:
        check_values(spec, req, spec.truth(truth, req).values, None)


def test_validate_names_what_is_wrong_together():
    with pytest.raises(ValueError, match="needs length"):
        SPECS["inertia"].validate({"shape": "cylinder", "mass": 1.0, "radius": 0.1})
    with pytest.raises(ValueError, match="3 edge lengths"):
        SPECS["inertia"].validate({"shape": "box", "mass": 1.0, "size": [1.0, 2.0]})
    with pytest.raises(ValueError, match="same point masses"):
        SPECS["center_of_mass"].validate({"positions": [[0.0, 0.0, 0.0]], "masses": [1.0, 2.0]})
    p = request_of("newton_second_law").params
    with pytest.raises(ValueError, match="application point"):
        SPECS["newton"].validate({**p, "application_points": p["application_points"][:2]})
    with pytest.raises(ValueError, match="events\\[1\\]"):
        SPECS["stopwatch"].validate({"events": [{"t": 0.0, "event": "start"}, {"t": 1.0, "event": "lap"}]})


# -- 2. metrics, hard cases, replay and contract on their own terms -----------------------------------------

def _same(a: Any, b: Any) -> bool:
    """Equal, bit for bit (NaN equal to NaN), through lists and dicts."""
    if isinstance(a, dict) or isinstance(b, dict):
        return (isinstance(a, dict) and isinstance(b, dict) and list(a) == list(b)
                and all(_same(a[k], b[k]) for k in a))
    if isinstance(a, (list, tuple, np.ndarray)) or isinstance(b, (list, tuple, np.ndarray)):
        a, b = list(a), list(b)
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    number = (int, float, np.integer, np.floating)
    if isinstance(a, number) and isinstance(b, number) and not isinstance(a, bool) and not isinstance(b, bool):
        a, b = float(a), float(b)
        if math.isnan(a) or math.isnan(b):
            return math.isnan(a) and math.isnan(b)
        return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)
    return type(a) is type(b) and a == b


@pytest.mark.parametrize("model, req", CASES)
def test_metrics_are_zero_on_the_truth_and_nan_without_the_output(model, req):
    """Every tolerance bounds a metric the model computes (rule 6); the truth's own values score 0; a
    missing or malformed output gives NaN, never a pass."""
    spec = SPECS[model]
    tr = spec.truth(next(iter(spec.truths)), req)
    assert set(tr.tolerances) <= {m.name for m in spec.metrics}
    metrics = spec.compute_metrics(req, tr.values, None, tr)
    assert list(metrics) == [m.name for m in spec.metrics]
    assert all(v == 0.0 for v in metrics.values()), metrics
    for m in spec.metrics:
        for key in m.value_keys:
            for broken in ({k: v for k, v in tr.values.items() if k != key}, {**tr.values, key: "oops"}):
                assert math.isnan(spec.compute_metrics(req, broken, None, tr)[m.name]), (m.name, key)


def test_metric_values_on_known_errors():
    spec = SPECS["time_dilation"]
    req = request_of("time_dilation")
    tr = spec.truth("dilation", req)
    want = tr.values["dilated_interval"]
    got = spec.compute_metrics(req, {"dilated_interval": math.nextafter(want, 2 * want),
                                     "dilation_excess": tr.values["dilation_excess"] * (1 + 1e-12)}, None, tr)
    assert got["dilation_ulps"] == 1.0 and got["dilation_rel_error"] == math.ulp(want) / want
    assert got["dilation_excess_rel_error"] == pytest.approx(1e-12, rel=1e-3)
    lc = SPECS["light_clock"]
    assert "dilation_excess_rel_error" not in [m.name for m in lc.metrics]  # its truth has no excess
    spec, req = SPECS["inertia"], request_of("inertia_box")
    tr = spec.truth("inertia_formula", req)
    off = list(tr.values["inertia_diagonal"])
    off[1] += 1e-3
    assert spec.compute_metrics(req, {"inertia_diagonal": off}, None, tr)["inertia_rel_error_max"] == \
        pytest.approx(1e-3 / max(tr.values["inertia_diagonal"]), rel=1e-9)
    spec, req = SPECS["stopwatch"], request_of("stopwatch")
    tr = spec.truth("stopwatch", req)
    late = {**tr.values, "elapsed_us": tr.values["elapsed_us"] + 2.5}
    assert spec.compute_metrics(req, late, None, tr) == {"frame_dt_error_max": 0.0, "total_elapsed_error_max": 0.0,
                                                         "elapsed_error": pytest.approx(2.5)}  # scored apart
    short = {**tr.values, "frame_dt_us": tr.values["frame_dt_us"][:-1]}
    assert math.isnan(spec.compute_metrics(req, short, None, tr)["frame_dt_error_max"])
    spec, req = SPECS["newton"], request_of("newton_second_law")
    tr = spec.truth("newton", req)
    bent = {**tr.values, "torque": [t + 0.25 for t in tr.values["torque"]]}
    errors = spec.compute_metrics(req, bent, None, tr)
    assert errors["torque_error"] == 0.25 and errors["net_force_error"] == 0.0  # each answer scored on its own
    spec, req = SPECS["center_of_mass"], request_of("center_of_mass")
    tr = spec.truth("center_of_mass", req)
    moved = {**tr.values, "center_of_mass": [c + d for c, d in zip(tr.values["center_of_mass"], (0.3, 0.4, 0.0))]}
    assert spec.compute_metrics(req, moved, None, tr)["com_error"] == pytest.approx(0.5)


def test_stopwatch_float_replay_is_the_reference_replay_on_random_scripts():
    """The spec's float replay is reference_impl.stopwatch.replay bit for bit, on any script."""
    from reference_impl.stopwatch import replay

    rng = np.random.default_rng(7)
    kinds = ["start", "stop", "pause", "resume", "frame", "frame"]
    for _ in range(300):
        ts = np.cumsum(rng.uniform(0, 0.05, rng.integers(0, 25))) + rng.uniform(0, 1e4)
        events = [{"t": float(t), "event": str(rng.choice(kinds))} for t in ts]
        assert _same(stopwatch.replay(events), replay(events))


@pytest.mark.parametrize("model", sorted(SPECS))
def test_doc_is_one_protocol_section(model):
    """The model's ### section of docs/protocol.md §4 (moved here verbatim): its heading names the model,
    it ends with a newline and holds no other heading.  Where the document shows the section, it is
    this text, verbatim, up to the next heading."""
    doc = SPECS[model].doc
    lines = doc.splitlines()
    assert lines[0].startswith(f"### `{model}`") and doc.endswith("\n") and not doc.endswith("\n\n")
    assert not any(line.startswith("#") for line in lines[1:])
    text = (SCENARIO_DIR.parent / "docs" / "protocol.md").read_text(encoding="utf-8")
    start = text.find(lines[0] + "\n")
    if start < 0:
        pytest.skip("docs/protocol.md does not show the models' sections (they are generated from the specs)")
    assert text[start:start + len(doc)] == doc
    assert text[start + len(doc):].startswith("\n")


def test_stopwatch_sizes_count_the_frames():
    assert SPECS["stopwatch"].sizes(request_of("stopwatch")) == {"k": 0, "frames": 6}


def test_dilation_hard_case_criteria_are_the_records_checks():
    """Each check of the record is a criterion (as the old comparisons.stability._dilation made them), and
    its metrics are numbers (JSON's "nan" and a missing one as NaN)."""
    req = request_of("hard_dilation_extremes")
    rec = {"status": "ok", "checks": [
        {"metric": "dilation_ulps", "value": 0.0, "bound": 4, "passed": True, "why": "a few ulps"},
        {"metric": "dilation_excess_rel_error", "value": "nan", "bound": 1e-14, "passed": False, "why": "no"}],
        "metrics": {"dilation_ulps": 0.0, "dilation_excess_rel_error": "nan", "dilation_rel_error": None}}
    hc = SCENARIOS["hard_dilation_extremes"]["hard_case"]
    assert set(SPECS["time_dilation"].hard_cases) == {"dilation"}
    crit, metrics = SPECS["time_dilation"].hard_cases["dilation"](hc, req, rec, None)
    nan = float("nan")
    assert _same(crit, [{"name": "dilation_ulps", "value": 0.0, "limit": 4.0, "passed": True, "why": "a few ulps"},
                        {"name": "dilation_excess_rel_error", "value": nan, "limit": 1e-14, "passed": False,
                         "why": "no"}])
    assert _same(metrics, {"dilation_ulps": 0.0, "dilation_excess_rel_error": nan, "dilation_rel_error": nan})


def _naive_row_by_mpmath(interval_s: float, v: float) -> dict[str, Any]:
    """The report's row for the slides' formula as written, computed independently of the spec: the
    exact Δt_e and Δt_e − Δt from mpmath at 60 digits (γ − 1 by expm1/log1p, not the truth's route),
    rounded once to double, against the reference's formula as written; judged by the bounds of the
    dilation truth (the hard case's ``survive``: 4 ulps, relative 1e-14)."""
    from reference_impl.dilation import dilated_interval_naive

    def criterion(name, value, limit, passed, why):
        return {"name": name, "value": value, "limit": limit, "passed": bool(passed), "why": why}

    with mpmath.workdps(60):
        g, gm1 = _mp_gamma(v)
        want, want_excess = float(mpmath.mpf(interval_s) * g), float(mpmath.mpf(interval_s) * gm1)
    tol = SPECS["time_dilation"].truth("dilation", request_of("hard_dilation_extremes", v=v,
                                                               interval=interval_s)).tolerances
    assert (tol["dilation_ulps"].bound, tol["dilation_excess_rel_error"].bound) == (4, 1e-14)
    got = dilated_interval_naive(interval_s, v)
    excess = got - interval_s
    ulps = abs(got - want) / math.ulp(want)
    ex_rel = abs(excess - want_excess) / want_excess if want_excess else abs(excess)
    crit = [criterion("dilation_ulps", ulps, 4, ulps <= 4, tol["dilation_ulps"].why),
            criterion("dilation_excess_rel_error", ex_rel, 1e-14, ex_rel <= 1e-14,
                      "Δt_e − Δt computed as the difference of the naive Δt_e and Δt")]
    return {"label": time_dilation.NAIVE_LABEL, "v": v, "survived": all(c["passed"] for c in crit),
            "criteria": crit, "metrics": {"dilation_ulps": ulps, "dilation_excess_rel_error": ex_rel}}


def test_hard_case_extras_are_the_naive_rows():
    hc = SCENARIOS["hard_dilation_extremes"]["hard_case"]
    _, speeds = over_values(hc)
    assert len(speeds) == 5
    rows = SPECS["time_dilation"].hard_case_extras(hc)
    assert _same(rows, [_naive_row_by_mpmath(1.0, float(v)) for v in speeds])
    assert _same(rows, [SPECS["time_dilation"].naive_row(1.0, float(v)) for v in speeds])
    assert _same(SPECS["time_dilation"].hard_case_extras({"kind": "dilation", "speeds": speeds}), rows)
    # as tests/test_stability.py states it: the formula as written fails at both ends, not in the middle
    by_v = {r["v"]: r for r in rows}
    assert not by_v[1.0]["survived"] and by_v[1.0]["metrics"]["dilation_excess_rel_error"] == pytest.approx(1.0)
    assert not by_v[299792457.95]["survived"] and by_v[299792457.95]["metrics"]["dilation_ulps"] > 4
    assert by_v[29979245.8]["metrics"]["dilation_ulps"] <= 4
    bad = SPECS["time_dilation"].hard_case_extras({"kind": "dilation", "speeds": [float(C)]})
    assert bad[0]["survived"] is False and "speed v" in bad[0]["error"]  # shown as a row, as the report did
    assert SPECS["time_dilation"].hard_case_extras({"kind": "bounded_rotation"}) == []


# -- 3. each truth against an independent computation ------------------------------------------------------

dim = st.floats(min_value=0.01, max_value=10.0, allow_nan=False)
mass = st.floats(min_value=0.01, max_value=100.0, allow_nan=False)


def _gauss(f, pieces, n: int = 8) -> float:
    """∫ f over the consecutive pieces [a, b] by n-point Gauss–Legendre (exact for degree < 2n)."""
    x, w = np.polynomial.legendre.leggauss(n)
    total = 0.0
    for a, b in pieces:
        z = 0.5 * (b - a) * x + 0.5 * (a + b)
        total += 0.5 * (b - a) * float(np.sum(w * f(z)))
    return total


def _slices(shape: str, r: float, length: float) -> tuple[float, float, float]:
    """(V, ∫ρ²(¼ρ² + z²)·π dz, ∫½ρ⁴·π dz) of an axisymmetric solid cut into discs of radius ρ(z); ρ² is a
    polynomial in z piece by piece, so Gauss–Legendre is exact."""
    half = length / 2
    if shape == "sphere":
        rho2, pieces = (lambda z: r * r - z * z), [(-r, r)]
    elif shape == "cylinder":
        rho2, pieces = (lambda z: np.full_like(z, r * r)), [(-half, half)]
    else:  # capsule
        rho2 = lambda z: r * r - np.maximum(np.abs(z) - half, 0.0) ** 2
        pieces = [(-half - r, -half), (-half, half), (half, half + r)]
    vol = _gauss(lambda z: np.pi * rho2(z), pieces)
    ixx = _gauss(lambda z: np.pi * rho2(z) * (rho2(z) / 4 + z * z), pieces)
    izz = _gauss(lambda z: np.pi * rho2(z) ** 2 / 2, pieces)
    return vol, ixx, izz


def _inertia_by_integration(shape: str, m: float, p: dict) -> list[float]:
    r, length, size = p.get("radius"), p.get("length"), p.get("size")
    if shape in ("sphere", "cylinder", "capsule"):
        vol, ixx, izz = _slices(shape, r, length or 0.0)
        return [m * ixx / vol, m * ixx / vol, m * izz / vol]
    if shape == "shell":  # dA = 2πR dz on a sphere (Archimedes); I_zz = ∫ (R² − z²) dA · m / 4πR²
        izz = _gauss(lambda z: (r * r - z * z) * 2 * np.pi * r, [(-r, r)]) * m / (4 * np.pi * r * r)
        return [izz] * 3
    if shape == "box":
        a, b, c = size
        mean_sq = [_gauss(lambda x: x * x, [(-s / 2, s / 2)]) / s for s in (a, b, c)]  # s²/12 each
        return [m * (mean_sq[1] + mean_sq[2]), m * (mean_sq[0] + mean_sq[2]), m * (mean_sq[0] + mean_sq[1])]
    if shape == "rod":  # thin: all mass on the z axis
        izz_line = _gauss(lambda z: z * z, [(-length / 2, length / 2)]) * m / length
        return [izz_line, izz_line, 0.0]
    # laminae in the x–y plane: I_xx = ∫y² dm and I_yy = ∫x² dm, each half the polar ∫ρ² dm for the round ones
    if shape == "disc":  # polar: ∫ ρ² · 2πρ dρ · m / πr²
        izz = _gauss(lambda q: q * q * 2 * np.pi * q, [(0, r)]) * m / (np.pi * r * r)
        return [izz / 2, izz / 2, izz]
    if shape == "ring":  # the limit of a thin annulus r(1 − ε) … r
        eps = 1e-7
        inner = r * (1 - eps)
        area = np.pi * (r * r - inner * inner)
        izz = _gauss(lambda q: q * q * 2 * np.pi * q, [(inner, r)]) * m / area
        return [izz / 2, izz / 2, izz]
    a, b = size  # rectangle
    mean_sq = [_gauss(lambda x: x * x, [(-s / 2, s / 2)]) / s for s in (a, b)]
    return [m * mean_sq[1], m * mean_sq[0], m * (mean_sq[0] + mean_sq[1])]


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(inertia.SHAPES), mass, dim, dim, st.lists(dim, min_size=3, max_size=3))
def test_inertia_truth_against_integration(shape, m, r, length, size):
    p = {"shape": shape, "mass": m, "radius": r, "length": length,
         "size": size if shape == "box" else size[:2]}
    p = {k: v for k, v in p.items() if k in ("shape", "mass") or k in inertia.DIMENSIONS[shape]}
    SPECS["inertia"].validate(p)
    tr = SPECS["inertia"].truth("inertia_formula", Request(scenario="random", model="inertia", params=p))
    got = np.asarray(tr.values["inertia_diagonal"])
    want = np.asarray(_inertia_by_integration(shape, m, p))
    rtol = 1e-6 if shape == "ring" else 1e-12  # the ring is a limit, O(ε) off
    assert np.max(np.abs(got - want)) <= rtol * np.max(np.abs(want)), (shape, got, want)


coord = st.floats(min_value=-100.0, max_value=100.0, allow_nan=False)
vec3 = st.lists(coord, min_size=3, max_size=3)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(vec3, mass), min_size=1, max_size=10))
def test_center_of_mass_truth_against_numpy(points):
    """numpy's weighted mean (what a correct program computes in doubles) meets the truth's own bound,
    and the total mass is the exact sum."""
    params = {"positions": [x for x, _ in points], "masses": [m for _, m in points]}
    spec = SPECS["center_of_mass"]
    req = Request(scenario="random", model="center_of_mass", params=params)
    tr = spec.truth("center_of_mass", req)
    x, w = np.asarray(params["positions"]), np.asarray(params["masses"])
    answer = {"center_of_mass": np.average(x, axis=0, weights=w).tolist(), "total_mass": float(w.sum())}
    err = spec.compute_metrics(req, answer, None, tr)["com_error"]
    assert err <= tr.tolerances["com_error"].bound
    assert tr.values["total_mass"] == pytest.approx(math.fsum(params["masses"]), rel=4 * np.finfo(float).eps)
    lo, hi = x.min(axis=0), x.max(axis=0)  # a mean with positive weights lies within the points' box
    com = np.asarray(tr.values["center_of_mass"])
    assert np.all(com >= lo) and np.all(com <= hi)


small = st.floats(min_value=-2.0, max_value=2.0, allow_nan=False)
svec = st.lists(small, min_size=3, max_size=3)


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_newton_truth_against_numpy(data):
    """numpy's sums and cross products (what a correct program computes in doubles) of O(1) inputs meet
    the truth's own bound; with one force, τ = r × f is perpendicular to r."""
    nf = data.draw(st.integers(1, 5))
    npart = data.draw(st.integers(1, 5))
    pm = st.floats(min_value=0.1, max_value=2.0, allow_nan=False)
    params = {"mass": data.draw(pm), "velocity": data.draw(svec),
              "forces": data.draw(st.lists(svec, min_size=nf, max_size=nf)),
              "application_points": data.draw(st.lists(svec, min_size=nf, max_size=nf)),
              "particle_positions": data.draw(st.lists(svec, min_size=npart, max_size=npart)),
              "particle_masses": data.draw(st.lists(pm, min_size=npart, max_size=npart)),
              "particle_velocities": data.draw(st.lists(svec, min_size=npart, max_size=npart))}
    spec = SPECS["newton"]
    spec.validate(params)
    req = Request(scenario="random", model="newton", params=params)
    tr = spec.truth("newton", req)
    f, r = np.asarray(params["forces"]), np.asarray(params["application_points"])
    xs, ms, vs = (np.asarray(params[k]) for k in ("particle_positions", "particle_masses", "particle_velocities"))
    answer = {"net_force": f.sum(axis=0), "acceleration": f.sum(axis=0) / params["mass"],
              "linear_momentum": params["mass"] * np.asarray(params["velocity"]),
              "torque": np.cross(r, f).sum(axis=0), "angular_momentum": np.cross(xs, ms[:, None] * vs).sum(axis=0)}
    answer = {k: v.tolist() for k, v in answer.items()}
    errors = spec.compute_metrics(req, answer, None, tr)
    for key in answer:
        assert errors[f"{key}_error"] <= tr.tolerances[f"{key}_error"].bound, key
    # τ = r × f is perpendicular to each r when there is one force
    if nf == 1:
        assert abs(np.dot(tr.values["torque"], r[0])) <= 1e-9 * (1 + np.abs(r).max() ** 2 * np.abs(f).max())


speed = st.floats(min_value=0.0, max_value=float(C), exclude_max=True, allow_nan=False)


def _mp_gamma(v: float) -> tuple[Any, Any]:
    """(γ, γ − 1) at 60 digits; γ − 1 as expm1(−½·log1p(−β²)), another route than the truth's."""
    b2 = (mpmath.mpf(v) / C) ** 2
    return 1 / mpmath.sqrt(1 - b2), mpmath.expm1(-mpmath.log1p(-b2) / 2)


@settings(max_examples=100, deadline=None)
@given(speed, st.floats(min_value=1e-6, max_value=1e6, allow_nan=False))
def test_dilation_truth_against_mpmath_at_60_digits(v, interval):
    tr = SPECS["time_dilation"].truth("dilation", Request(scenario="random", model="time_dilation",
                                                          params={"v": v, "interval": interval}))
    with mpmath.workdps(60):
        g, gm1 = _mp_gamma(v)
        assert tr.values["dilated_interval"] == float(mpmath.mpf(interval) * g)
        assert tr.values["dilation_excess"] == float(mpmath.mpf(interval) * gm1)


@settings(max_examples=60, deadline=None)
@given(speed, st.floats(min_value=1e-3, max_value=1e3, allow_nan=False), st.integers(1, 50))
def test_light_clock_truth_against_mpmath_geometry(v, length, ticks):
    """The slides' geometry H² = L² + (v·Δt_e/2)², c = 2H/Δt_e, solved for Δt_e at 60 digits."""
    params = {"v": v, "mirror_distance": length, "ticks": ticks}
    tr = SPECS["light_clock"].truth("light_clock", Request(scenario="random", model="light_clock", params=params))
    with mpmath.workdps(60):
        L, vv = mpmath.mpf(length), mpmath.mpf(v)
        period = 2 * L / mpmath.sqrt(C * C - vv * vv)  # (c·Δt_e/2)² = L² + (v·Δt_e/2)²
        assert tr.values["dilated_interval"] == float(period)
        assert tr.values["proper_interval"] == float(2 * L / C)
    assert tr.values["photon_speed_error"] == 0.0 and tr.values["mirror_miss"] == 0.0


def _brute_force_stopwatch(events: list[dict], ms: list[int]) -> dict[str, list[float] | float]:
    """Readings by counting whole milliseconds of running (started and not paused) between events: the
    elapsed time is the running ms since the last effective start; a frame's dt is the running ms since the
    last start or the last frame that found the watch running (0 when it is stopped or paused) — the
    CStopWatch rules counted, not shifted."""
    started = paused = False
    since_start = since_check = 0
    prev = None
    dts, totals = [], []
    for ev, t in zip(events, ms):
        if prev is not None and started and not paused:
            since_start += t - prev
            since_check += t - prev
        prev = t
        kind = ev["event"]
        if kind == "start" and not started:
            started, paused, since_start, since_check = True, False, 0, 0
        elif kind == "pause" and started and not paused:
            paused = True
        elif kind == "resume" and paused:
            paused = False
        elif kind == "stop" and started:
            started = paused = False
        elif kind == "frame":
            if started and not paused:
                dts.append(float(since_check * 1000))
                since_check = 0
            else:
                dts.append(0.0)
            totals.append(float(since_start * 1000))
    return {"frame_dt_us": dts, "total_elapsed_us": totals, "elapsed_us": float(since_start * 1000)}


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 60), st.sampled_from(["start", "stop", "pause", "resume", "frame",
                                                                "frame"])), max_size=14))
def test_stopwatch_truth_against_counting_ticks(script):
    """Clock readings 10 s + whole milliseconds; the truth is exact, so it equals the tick count (µs)."""
    ms, t = [], 0
    for gap, _ in script:
        t += gap
        ms.append(t)
    events = [{"t": round(10 + k / 1000, 3), "event": kind} for k, (_, kind) in zip(ms, script)]
    spec = SPECS["stopwatch"]
    req = Request(scenario="random", model="stopwatch", params={"events": events})
    spec.validate(req.params)
    tr = spec.truth("stopwatch", req)
    want = _brute_force_stopwatch(events, [10_000 + k for k in ms])  # the readings in whole ms
    assert tr.values["frame_dt_us"] == want["frame_dt_us"]
    assert tr.values["total_elapsed_us"] == want["total_elapsed_us"]
    assert tr.values["elapsed_us"] == want["elapsed_us"]
    # a correct double-precision StopWatch meets the truth's tolerance
    errs = spec.compute_metrics(req, stopwatch.replay(events), None, tr)
    assert all(errs[m] <= tr.tolerances[m].bound for m in errs), errs
    for key in ("frame_dt_us", "total_elapsed_us"):
        check_output(key, tr.values[key], spec.values[key], spec.sizes(req))
