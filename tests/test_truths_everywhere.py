"""Truths hold over every parameter's whole documented range (issue 9), drawn by hypothesis.

For every catalog scenario, every documented (non-hidden) parameter is drawn within its documented range:
the scenario's range intersected with its model's (:class:`pbm.model.ParamSpec`), lists keeping their
length, thrusters, schedules and event scripts drawn as valid structures, and where a range is open a
sensible finite bound (:data:`OPEN`) — |x| ≤ 100 in SI units, a positive quantity in [0.1, 100].

1. **A record, never a traceback.**  On each draw, at a step drawn over five decades (up to ten times the
   scenario's step or 1 s, far beyond the scene's time scale), the reference gives a record: ``ok``, or
   ``failed`` where it genuinely diverges (non-finite numbers); never an exception, never a truth that
   cannot be computed.
2. **The reference passes its truth** at a step inside the domain where the truth's tolerances are
   derived: dt·r ≤ 0.01 for every rate r of the scene (``comparisons.theory.REMAINDER_ALLOWANCE`` covers
   the remainder there), a few hundred steps at most.  Every truth is independent of the reference code
   (rule 5 of :mod:`pbm.model`: no truth imports it), but some check less than others:

   - ``particle_system`` (the explosion) and ``inertia``: the reference evaluates the same closed form the
     truth does (the slides' kinematic §1.2 formula; the textbook moments), so passing checks the
     arithmetic and the plumbing, not the formula — the inertia formulas are checked against integration
     in tests/test_truths.py and tests/test_model_specs_static.py;
   - ``stopwatch``, ``center_of_mass``, ``newton``: the truth restates the same definition in exact
     arithmetic (Fractions), so passing checks the reference's floating-point evaluation of it;
   - the hard cases: at their own step the reference is meant to fail (that is the case), so they are
     judged at a step in the tolerance's domain like every other scenario.

3. **The rigid-body truths against an independent integration.**  On the same draws the
   ``rigid_body_2d`` truth (closed form or ODE) and the ``rigid_body_3d`` truth (Jacobi-elliptic, or its
   general ODE truth) are compared with a solve_ivp solution written here (Radau or LSODA, rtol 1e-10),
   to the tolerance derived in :func:`solver_tolerance`.

Two tolerances this test once found wrong are held on the draws that showed them (:data:`FOUND`):
newton's, an absolute 1e-12 that did not scale with its inputs, and the dilation excess's relative 1e-14
where β² is subnormal.  Hypothesis is derandomized (the same draws every run) and keeps no
example database; ``pytest --hypothesis-show-statistics -p no:xdist`` shows which truth judged the draws.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, assume, event, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from comparisons.run import run_case
from independent_truths import evaluation_bound, mp_elliptic
from models.rigid_body_3d_truths import elliptic_why_not, motion
from pbm import scenario as catalog
from pbm.errors import PbmError
from pbm.scenario import SizeError
from pbm.protocol import Request

SCENARIOS = catalog.catalog()
#: derandomized (the same draws every run), no example database, no shrinking: a failure shows its first
#: failing draw at once (shrinking one of these runs takes minutes)
SETTINGS = {"max_examples": 20, "deadline": None, "derandomize": True, "database": None,
            "phases": [Phase.explicit, Phase.generate],
            "suppress_health_check": [HealthCheck.too_slow, HealthCheck.data_too_large]}

#: sensible finite bounds where a documented range is open (unit: the parameter's)
BOUND = 100.0
POSITIVE = (0.1, 100.0)
OPEN: dict[str, tuple[float, float]] = {
    "n": (1, 30),  # particles: cost only
    "ticks": (1, 50),  # light-clock round trips: cost only
    "n_apex": (1, 8),
    "seed": (0, 2**32 - 1),
}
#: steps of the runs that must pass (few: the file must stay fast; the bounce's truth is cheap, and its
#: events need the whole run to happen)
STEPS = 240
STEPS_OF = {"bouncing_ball": 5000}
#: rate × dt at most, where the first-order tolerances are derived (comparisons.theory)
RATE_DT = 0.01


# -- drawing parameters -----------------------------------------------------------------------------------

def _range(sc: catalog.Scenario, key: str) -> tuple[float, float, bool, bool]:
    """(lo, hi, lo exclusive, hi exclusive): the scenario's range intersected with the model's, bounded."""
    lo, hi, xlo, xhi = -math.inf, math.inf, False, False
    for p in (sc.params[key], sc.spec.params[key]):
        if p.min is not None and (p.min > lo or (p.min == lo and p.exclusive_min)):
            lo, xlo = p.min, p.exclusive_min
        if p.max is not None and (p.max < hi or (p.max == hi and p.exclusive_max)):
            hi, xhi = p.max, p.exclusive_max
    if key in OPEN:
        a, b = OPEN[key]
        return max(lo, a), min(hi, b), False, False
    if lo == 0 and xlo and hi == math.inf:  # a positive quantity
        return POSITIVE[0], POSITIVE[1], False, False
    return max(lo, -BOUND), min(hi, BOUND), xlo and lo > -BOUND, xhi and hi < BOUND


def number(sc: catalog.Scenario, key: str, integer: bool) -> st.SearchStrategy:
    lo, hi, xlo, xhi = _range(sc, key)
    if integer:
        return st.integers(math.ceil(lo + (1 if xlo and lo == int(lo) else 0)),
                           math.floor(hi - (1 if xhi and hi == int(hi) else 0)))
    return st.floats(lo, hi, exclude_min=xlo, exclude_max=xhi, allow_nan=False, allow_infinity=False)


def like(sc: catalog.Scenario, key: str, default: Any) -> st.SearchStrategy:
    """A value shaped like the default: numbers in range, lists of the same length, one of the choices."""
    if isinstance(default, bool):
        return st.booleans()
    if isinstance(default, (int, float)):
        return number(sc, key, isinstance(default, int))
    if isinstance(default, str):
        choices = sc.params[key].choices or sc.spec.params[key].choices or [default]
        return st.sampled_from(list(choices))
    if isinstance(default, list) and all(isinstance(x, (int, float, list)) for x in default):
        return st.tuples(*(like(sc, key, x) for x in default)).map(list)
    raise NotImplementedError(f"{sc.name}.{key}: no strategy for {default!r}")


@st.composite
def thrusters(draw, default: list[dict]) -> list[dict]:
    """The scenario's thrusters (names kept), each at a drawn point (m) with a drawn force (N)."""
    xy = st.floats(-2.0, 2.0, allow_nan=False)
    return [{"name": t["name"], "position": [draw(xy), draw(xy)], "force": [draw(xy), draw(xy)]} for t in default]


@st.composite
def schedule(draw, names: list[str], horizon: float) -> list[dict]:
    """0–3 segments {start ≤ end, thrusters}: some from 0, some ending before the run does, some after it,
    at any time (between steps too), some far past it (up to 1e300 s)."""
    out = []
    for _ in range(draw(st.integers(0, 3))):
        a, b = sorted([draw(st.floats(0.0, 1.5 * horizon, allow_nan=False)) for _ in range(2)])
        if draw(st.booleans()):
            a = 0.0
        end = draw(st.sampled_from([b, 1e9, 10.0 ** draw(st.floats(10.0, 300.0))]))
        out.append({"start": a, "end": end,
                    "thrusters": draw(st.lists(st.sampled_from(names), unique=True, max_size=len(names)))})
    return out


def _decades(draw, lo: float, hi: float) -> float:
    return 10.0 ** draw(st.floats(lo, hi))


#: the regions of issue 19, drawn beside the plain ranges: spins within 1e-9 … 1e-3 of the middle axis, drag
#: rates k/m or k/I up to 1e6 s⁻¹, and magnitudes across the doubles' range
REGIONS = {"rigid_body_3d": ("plain", "middle_axis", "magnitude"), "rigid_body_2d": ("plain", "stiff"),
           "center_of_mass": ("plain", "magnitude"), "newton": ("plain", "magnitude")}


def edge(draw, sc: catalog.Scenario, out: dict[str, Any], region: str | None = None) -> str:
    """Move a plain draw into one of its model's :data:`REGIONS` (in place); the region's name."""
    if region is None:  # (models without regions draw nothing more: their draws are as they were)
        region = draw(st.sampled_from(REGIONS[sc.model])) if sc.model in REGIONS else "plain"
    sign = lambda: draw(st.sampled_from([-1.0, 1.0]))  # noqa: E731
    if region == "middle_axis":  # ω₀ within δ·|ω_mid| of the middle axis, δ from 1e-9 to 1e-3
        mid = int(np.argsort(sc.spec.derive({**sc.defaults(), **out})["inertia_diagonal"])[1])
        w = _decades(draw, -1.0, 2.0)
        out["omega0"] = [sign() * w if i == mid else sign() * w * _decades(draw, -9.0, -3.0) for i in range(3)]
    elif region == "magnitude" and sc.model == "rigid_body_3d":  # the spin, the box and its mass over decades
        spin = _decades(draw, -60.0, 60.0)
        out["omega0"] = [x * spin for x in out["omega0"]]
        scale = _decades(draw, -30.0, 30.0)
        out["size"] = [x * scale for x in out["size"]]
        out["mass"] *= _decades(draw, -60.0, 60.0)
    elif region == "stiff":  # k/m or k/I from 1e3 to 1e6 s⁻¹
        out["kd"] = _decades(draw, 3.0, 6.0) * min(out["mass"], out["inertia"])
    elif region == "magnitude" and sc.model == "center_of_mass":
        scale = _decades(draw, -300.0, 300.0)
        out["positions"] = [[x * scale for x in pos] for pos in out["positions"]]
        out["masses"] = [x * _decades(draw, -300.0, 305.0) for x in out["masses"]]
    elif region == "magnitude" and sc.model == "newton":  # products of two of them up to ~1e300
        for key in ("velocity", "forces", "application_points", "particle_positions", "particle_velocities"):
            scale = _decades(draw, -140.0, 140.0)
            out[key] = [x * scale for x in out[key]] if key == "velocity" else [[x * scale for x in v] for v in out[key]]
        out["mass"] *= _decades(draw, -100.0, 100.0)
        out["particle_masses"] = [x * _decades(draw, -20.0, 20.0) for x in out["particle_masses"]]
    return region


@st.composite
def events(draw) -> list[dict]:
    """A clock script: readings in time order (µs-resolved, up to 10⁴ s), any event at each."""
    kinds = ("start", "stop", "pause", "resume", "frame")
    t, out = draw(st.integers(0, 10**9)) / 1e6, []
    for _ in range(draw(st.integers(1, 14))):
        t = round(t + draw(st.integers(0, 10**6)) / 1e6, 6)
        out.append({"t": t, "event": draw(st.sampled_from(kinds))})
    return out


@st.composite
def overrides(draw, sc: catalog.Scenario, region: str | None = None) -> dict[str, Any]:
    """Valid values for every documented parameter of ``sc``, in one of its model's :data:`REGIONS` (drawn,
    or ``region``)."""
    out: dict[str, Any] = {}
    horizon = sc.time.duration if sc.time else 1.0
    for key, p in sc.params.items():
        if p.hidden:
            continue
        if key == "thrusters":
            out[key] = draw(thrusters(p.value))
        elif key == "schedule":
            out[key] = draw(schedule([t["name"] for t in sc.params["thrusters"].value], horizon))
        elif key == "events":
            out[key] = draw(events())
        else:
            out[key] = draw(like(sc, key, p.value))
    # what the models' validate() refuses, made valid
    if sc.model == "bouncing_ball":  # the ground below the ball, gravity towards it
        out["x0"][1] = abs(out["x0"][1])
        out["g"][1] = -max(abs(out["g"][1]), 0.01)
    if sc.model == "particle_system":
        out["speed_min"], out["speed_max"] = sorted([out["speed_min"], out["speed_max"]])
    if sc.model == "rigid_body_3d" and not any(abs(w) > 1e-100 for w in out["omega0"]):
        out["omega0"][0] = 1.0  # a body at rest has no rotation to compare
    event(f"region: {edge(draw, sc, out, region)}")
    try:  # what validation refuses is no draw (a magnitude whose energy or total is not a double)
        sc.resolve(out)
    except PbmError:
        assume(False)
    return out


# -- the step: inside the tolerances' domain ---------------------------------------------------------------

def rate(sc: catalog.Scenario, p: dict, T: float) -> float:
    """An upper bound on the scene's rates (1/s) over a run of T seconds."""
    if sc.model == "rigid_body_2d":
        torque = abs(p["applied_torque"]) + sum(abs(t["position"][0] * t["force"][1] - t["position"][1] * t["force"][0])
                                                for t in p["thrusters"])
        omega = abs(p["omega0"]) + torque * (T / p["inertia"] if p["kd"] == 0 else min(T / p["inertia"], 1 / p["kd"]))
        return p["kd"] / p["mass"] + p["kd"] / p["inertia"] + omega
    if sc.model == "rigid_body_3d":
        I = np.asarray(sc.spec.derive(p)["inertia_diagonal"])
        return float(np.linalg.norm(p["omega0"]) * math.sqrt(I.max() / I.min()))  # |ω(t)| ≤ this (energy)
    return 0.0


def pass_step(sc: catalog.Scenario, p: dict) -> tuple[float | None, float | None]:
    """(dt, duration) of a run whose tolerances apply: dt·rate ≤ 0.01 over at most STEPS steps."""
    if sc.time is None:
        return None, None
    dt = sc.time.dt
    if sc.hard_case and "dt_range" in sc.hard_case:
        dt = min(dt, float(sc.hard_case["dt_range"][0]))
    for _ in range(60):  # the rate bound shrinks with the run: to its fixed point
        T = min(sc.time.duration, STEPS_OF.get(sc.model, STEPS) * dt)
        r = rate(sc, p, T)
        if dt * r <= RATE_DT:
            return dt, T
        dt = min(dt / 2, RATE_DT / r)
    raise AssertionError(f"{sc.name}: no step within the tolerances' domain for {p}")


# -- 1 and 2: a record, and the reference passes ----------------------------------------------------------

#: the run-size guard's limit for the draws, s: a truth predicted to take longer (ModelSpec.truth_cost, e.g.
#: an ODE through 1e8 turns of a fast spin) is refused before it starts, as `pbm run` refuses it
MAX_SECONDS = 20.0


def _record(sc: catalog.Scenario, dt: float | None, ov: dict, T: float | None) -> dict:
    rec = run_case(sc, "reference", dt=dt, overrides=ov, duration=T, trajectories=False,
                   limits={"max_seconds": MAX_SECONDS})
    assert "traceback" not in rec, rec.get("traceback")
    assert rec["status"] in ("ok", "failed"), (rec["status"], rec.get("reason"))
    if rec["status"] == "failed":  # only a genuine divergence
        assert rec["reason"] == "non-finite values in the result", rec["reason"]
    return rec


#: tolerances that do not hold over their model's documented range yet (not this test's models to fix):
#: draws on which a tolerance once failed, and why it was wrong (the fixes are in the models' modules)
FOUND: dict[str, tuple[str, str, str, dict[str, Any]]] = {
    "newton": ("angular_momentum_error", ("an absolute 1e-12 ('sums and cross products of O(1) numbers'), but inputs up to"
               " 100 make τ and H of order 1e5, whose rounding is 1e-11 (the reference was 8.7e-11 off): now"
               " Higham's bound on the terms' sizes"), "newton_second_law",
               {"forces": [[99.123456789, -70.876543211, 53.123456789], [-86.876543211, 64.123456789, -90.876543211],
                           [77.123456789, 58.123456789, -65.876543211]],
                "application_points": [[-97.876543211, 67.123456789, -72.876543211],
                                       [88.123456789, -94.876543211, 62.123456789],
                                       [-58.876543211, 83.123456789, 97.123456789]],
                "particle_positions": [[93.123456789, -60.876543211, 84.123456789],
                                       [-76.876543211, 99.123456789, -67.876543211],
                                       [71.123456789, -85.876543211, 95.123456789]],
                "particle_masses": [97.123456789, 83.3456789, 91.56789],
                "particle_velocities": [[-88.876543211, 74.123456789, -95.876543211],
                                        [92.123456789, -62.876543211, 81.123456789],
                                        [-74.876543211, 98.123456789, -86.876543211]],
                "mass": 3.0, "velocity": [0.1, 0.2, 0.3]}),
    "time_dilation": ("dilation_excess_rel_error", ("Δt_e − Δt = Δt·β²/(s(1 + s)) was held to a relative 1e-14,"
                      " but below v ≈ 4.5e-146 m/s it is subnormal (v = 1.317e-152 m/s: 9.63e-322 s, a few"
                      " significant bits) and the reference is 0.5 % off: now a floor of 4 subnormal ulps"),
                      "time_dilation",
                      {"v": 1.317007436277465e-152}),
}


def _label(notes: list[str]) -> str:
    """Which truth judged a draw (for hypothesis' statistics)."""
    return "the model's general truth" if any("does not apply" in n for n in notes) else "the scenario's truth"


@pytest.mark.parametrize("name", sorted(SCENARIOS))
@settings(**SETTINGS)
@given(data=st.data(), log_step=st.floats(-4.0, 1.0))
def test_every_draw_gives_a_record_and_the_reference_passes_its_truth(name, data, log_step):
    sc = SCENARIOS[name]
    ov = data.draw(overrides(sc), label="overrides")
    params = sc.resolve(ov)
    # 1. a step from 1e-4 to 10 times the scenario's (at most 1 s): a record, over at most 200 steps and 2 s
    if sc.time is not None:
        dt_any = min(sc.time.dt * 10**log_step, 1.0)
        try:
            rec = _record(sc, dt_any, ov, min(sc.time.duration, 200 * dt_any, 2.0))
            event("at any step: " + ("ok" if rec["status"] == "ok" else "failed: diverged"))
        except SizeError as exc:  # refused up front, naming the truth and its predicted cost
            assert "predicted to take" in str(exc) and "truth" in str(exc), str(exc)
            event("at any step: refused for the truth's predicted cost")
    # 2. in the tolerances' domain the reference passes
    dt, T = pass_step(sc, params)
    rec = _record(sc, dt, ov, T)
    assert rec["status"] == "ok", rec.get("reason")
    event(_label(rec.get("truth_notes") or []))
    if sc.model == "bouncing_ball":
        event(f"{len(rec['truth']['impact_times'])} impacts and {len(rec['truth']['apex_heights'])} apexes listed")
    failed = [(c["metric"], c["value"], c["bound"]) for c in rec["checks"] if not c["passed"]]
    assert rec["checks"] and not failed, (failed, ov, dt, T, rec.get("truth_notes"))


@pytest.mark.parametrize("model", sorted(FOUND))
def test_the_tolerances_once_found_wrong_hold(model):
    metric, _why, scenario, ov = FOUND[model]
    rec = run_case(scenario, "reference", overrides=ov, trajectories=False)
    assert rec["status"] == "ok"
    assert next(c for c in rec["checks"] if c["metric"] == metric)["passed"]
    assert rec["passed"]  # (newton's five answers are checked one by one now: every one holds)


# -- 3. the rigid-body truths against an independent integration ---------------------------------------------

RTOL, ATOL = 1e-10, 1e-12


def solver_tolerance(y: np.ndarray, growth: float, T: float, steps: int) -> float:
    """How far an error-controlled solution at (RTOL, ATOL) may be from the exact one.

    Each accepted step keeps its local error estimate within ATOL + RTOL·|y|; the global error is the sum
    of the local errors, each carried to the end by the flow, which amplifies by at most e^(μ·T), μ the
    logarithmic norm of ∂f/∂y (the largest eigenvalue of its symmetric part: a drag contracts, it does not
    amplify).  Over n accepted steps, with the error estimate itself off by up to a factor of ten:
    tol = 10·n·(ATOL + RTOL·max|y|)·e^(μ·T).  The truths are tighter (exact, or an ODE at rtol 1e-12), so
    this bounds their difference as well.
    """
    return 10 * max(steps, 1) * (ATOL + RTOL * float(np.abs(y).max())) * math.exp(growth * T)


def _rhs2d(p: dict, on: set[str]):
    """Written here, from the slides: F = Σ R(Ω)f − k v, τ = τ₀ + Σ (r × f)_z − k ω (not the model's code);
    returns (f, |Σf|)."""
    push = [(t["position"], t["force"]) for t in p["thrusters"] if t["name"] in on]
    fx = sum(f[0] for _, f in push)
    fy = sum(f[1] for _, f in push)
    tq = p["applied_torque"] + sum(r[0] * f[1] - r[1] * f[0] for r, f in push)
    m, I, k = p["mass"], p["inertia"], p["kd"]

    def f(_t, s):
        c, si = math.cos(s[2]), math.sin(s[2])
        return [s[3], s[4], s[5], (c * fx - si * fy - k * s[3]) / m, (si * fx + c * fy - k * s[4]) / m,
                (tq - k * s[5]) / I]

    return f, math.hypot(fx, fy)


def _jac2d(p: dict, on: set[str]):
    """∂f/∂y of :func:`_rhs2d`, written here (for the implicit solvers on stiff drag)."""
    fx = sum(t["force"][0] for t in p["thrusters"] if t["name"] in on)
    fy = sum(t["force"][1] for t in p["thrusters"] if t["name"] in on)
    m, I, k = p["mass"], p["inertia"], p["kd"]

    def jac(_t, s):
        c, si = math.cos(s[2]), math.sin(s[2])
        J = np.zeros((6, 6))
        J[0, 3] = J[1, 4] = J[2, 5] = 1.0
        J[3, 2], J[4, 2] = (-si * fx - c * fy) / m, (c * fx - si * fy) / m
        J[3, 3] = J[4, 4] = -k / m
        J[5, 5] = -k / I
        return J

    return jac


def _piecewise(f_at, y0, times: np.ndarray, cuts: list[float], method: str, jac_at=None) -> tuple[np.ndarray, int]:
    """y at ``times`` by solve_ivp from one breakpoint to the next (the switches and the times themselves,
    so every value compared is a step's endpoint, not an interpolant), each piece in its own time from 0;
    returns (y, accepted steps)."""
    edges = sorted({0.0, *cuts, *times.tolist()})
    y, steps, at = np.asarray(y0, dtype=float), 0, {0.0: np.asarray(y0, dtype=float)}
    for a, b in itertools.pairwise(edges):
        if b - a <= 1e-9 * edges[-1]:  # a sliver between two breakpoints: one Euler step, error (b − a)²·|f'|
            y = y + (b - a) * np.asarray(f_at(a)(a, y))
        else:
            f = f_at(a)
            kw = {"jac": (lambda tau, z, j=jac_at(a), a=a: j(a + tau, z))} if jac_at and method != "LSODA" else {}
            sol = solve_ivp(lambda tau, z, f=f, a=a: f(a + tau, z), (0.0, b - a), y, method=method, rtol=RTOL,
                            atol=ATOL, **kw)
            assert sol.success, sol.message
            y, steps = sol.y[:, -1], steps + len(sol.t) - 1
        at[b] = y
    return np.array([at[float(x)] for x in times]), steps


def compared(req: Request) -> np.ndarray:
    """The sample indices compared: eight evenly spread, the last included."""
    k = len(req.sample_steps())
    return np.unique(np.linspace(0, k - 1, min(k, 8)).round().astype(int))


def independent_2d(req: Request, method: str) -> tuple[np.ndarray, float]:
    """(x, y, Ω, vx, vy, ω) at the compared samples by solve_ivp, and its tolerance (:func:`solver_tolerance`).

    μ ≤ ½ + Σ|f|/m by Gershgorin on the symmetric part of ∂f/∂y: the rows of x, y, Ω hold ½ (ẋ = v, Ω̇ = ω)
    and ½|∂(R(Ω)F/m)/∂Ω| ≤ |F|/(√2·m) on a zero diagonal; the velocities' diagonals are −k/m, −k/I ≤ 0."""
    p, t = req.params, req.sample_times()[compared(req)]
    T = float(t[-1])
    cuts = [c for seg in p["schedule"] for c in (seg["start"], seg["end"]) if 0 < c < T]

    def on_at(a):
        return {n for seg in p["schedule"] if seg["start"] <= a < seg["end"] for n in seg["thrusters"]}

    y, steps = _piecewise(lambda a: _rhs2d(p, on_at(a))[0], [*p["x0"], p["angle0"], *p["v0"], p["omega0"]], t, cuts,
                          method, lambda a: _jac2d(p, on_at(a)))
    push = sum(math.hypot(*th["force"]) for th in p["thrusters"])
    return y, solver_tolerance(y, 0.5 + push / p["mass"], T, steps)


def independent_3d(req: Request, method: str) -> tuple[np.ndarray, float]:
    """ω at the compared samples from Iω̇ = −ω × Iω by solve_ivp, and its tolerance (L = 2√3·|ω|max:
    each ∂ω̇ᵢ/∂ωⱼ is a difference of moments over a moment, at most 1 for a real body, times a component
    of ω, and |ω| ≤ |ω₀|·√(I_max/I_min) by the energy).  Solved for u(τ) = ω(τ/s)/s, s = |ω₀| (Euler's
    equations are homogeneous): numbers of order one whatever the spin's magnitude, as RTOL and ATOL assume."""
    I = np.asarray(req.params["inertia_diagonal"], dtype=float)
    w0 = np.asarray(req.params["omega0"], dtype=float)
    s = float(np.linalg.norm(w0))
    t = req.sample_times()[compared(req)]

    def f(_t, w):
        Iw = I * w
        return [(Iw[1] * w[2] - Iw[2] * w[1]) / I[0], (Iw[2] * w[0] - Iw[0] * w[2]) / I[1],
                (Iw[0] * w[1] - Iw[1] * w[0]) / I[2]]

    u, steps = _piecewise(lambda a: f, w0 / s, s * t, [], method)
    umax = math.sqrt(I.max() / I.min())
    return s * u, s * solver_tolerance(u, 2 * math.sqrt(3) * umax, s * float(t[-1]), steps)


RIGID = sorted(n for n, s in SCENARIOS.items() if s.model in ("rigid_body_2d", "rigid_body_3d"))


@pytest.mark.parametrize("name", RIGID)
@settings(**SETTINGS)
@given(data=st.data(), method=st.sampled_from(["Radau", "LSODA"]))
def test_rigid_body_truths_against_an_independent_integration(name, data, method):
    sc = SCENARIOS[name]
    ov = data.draw(overrides(sc), label="overrides")
    dt, T = pass_step(sc, sc.resolve(ov))
    req = sc.request(dt=dt, overrides=ov, duration=T)
    truth = sc.spec.truth(sc.truth, req)
    event(_label(truth.notes))
    if sc.model == "rigid_body_2d":
        got = np.column_stack([truth.series["position"][:, :2], truth.series["angle"],
                               truth.series["velocity"][:, :2], truth.series["angular_velocity"]])
        want, tol = independent_2d(req, method)
    else:
        got = truth.series["omega_body"]
        want, tol = independent_3d(req, method)
    err = float(np.abs(got[compared(req)] - want).max())
    event(f"error/tolerance {'< 1e-3' if err < 1e-3 * tol else '≥ 1e-3'}")
    assert err <= tol, (err, tol, ov, truth.notes)
    if sc.model == "rigid_body_3d" and elliptic_why_not(req.params["inertia_diagonal"], req.params["omega0"]) is None:
        # over the scenario's own horizon, where a spin near the middle axis flips: against mpmath (50 digits
        # beyond the cancellation of H² − 2T·I_mid), within the double evaluation's own bound
        full = sc.request(overrides=ov)
        t = full.sample_times()[compared(full)]
        sol = motion(full)
        err = float(np.abs(sol.omega(t) - mp_elliptic(full.params["inertia_diagonal"], ov["omega0"], t)).max())
        assert err <= evaluation_bound(sol, t), (err, evaluation_bound(sol, t), ov)


#: the stiff draws over a long run: fewer (each is a stiff truth and an implicit integration of 1 s)
STIFF_SETTINGS = {**SETTINGS, "max_examples": 3}
RIGID_2D = sorted(n for n, s in SCENARIOS.items() if s.model == "rigid_body_2d")


@pytest.mark.parametrize("name", RIGID_2D)
@settings(**STIFF_SETTINGS)
@given(data=st.data())
def test_stiff_drag_truths_over_a_long_run_against_an_implicit_integration(name, data):
    """k/m or k/I from 1e3 to 1e6 s⁻¹ over min(T, 1 s) — 1e3 to 1e6 time constants, where the truth switches to
    LSODA and its error equations take their tolerances from their own size — against Radau written here (with
    its Jacobian), to :func:`solver_tolerance` with the drag's logarithmic norm (contracting, not e^(k·T))."""
    sc = SCENARIOS[name]
    ov = data.draw(overrides(sc, region="stiff"), label="overrides")
    req = sc.request(overrides=ov, duration=min(sc.time.duration, 1.0))
    truth = sc.spec.truth(sc.truth, req)
    assert all(math.isfinite(x.bound) for x in truth.tolerances.values())
    got = np.column_stack([truth.series["position"][:, :2], truth.series["angle"],
                           truth.series["velocity"][:, :2], truth.series["angular_velocity"]])
    want, tol = independent_2d(req, "Radau")
    err = float(np.abs(got[compared(req)] - want).max())
    assert err <= tol, (err, tol, ov, truth.notes)
