"""Drake cells: each asserts what theory predicts for that variant, with the tolerance derived where it is
used.  The scenes, settings and contact mapping are described in ``adapters/drake_adapter.py`` and
``docs/engines/drake.md``.

Every test but the first takes the ``drake`` fixture, which skips when pydrake is not installed
(``pytest.importorskip``) and shares one engine instance per variant across the module.  The
error-controlled variants get their target accuracy set on the instance before each run, as the harness
does (``comparisons.run.run_job``).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from adapters import drake_adapter as da
from comparisons import theory
from comparisons.run import run_case
from engine_support import check_cell
from pbm import scenario as catalog
from pbm.registry import get as get_engine

pytestmark = pytest.mark.engine

VARIANTS = ["discrete", "semi_explicit_euler", "rk3", "implicit_euler", "radau3"]
FIXED = ["discrete", "semi_explicit_euler"]
#: the shapes Drake refuses (docs/engines/drake.md), each with a word its reason must contain
REFUSED_SHAPES = {"ring": "no thin-ring"}
#: the laminae, which Drake builds from its UnitInertia factories with a zero extent
LAMINAE = sorted(n for n, sc in catalog.catalog().items()
                 if "shape" in sc.params and sc.params["shape"].value in ("disc", "rectangle"))


@pytest.fixture(scope="module")
def drake():
    pytest.importorskip("pydrake")
    return {v: da.DrakeEngine(v) for v in VARIANTS}


def _engine(drake, variant: str, accuracy: float | None = None):
    eng = drake[variant]
    eng.accuracy = accuracy
    return eng


def _run(drake, scenario: str, variant: str, accuracy: float | None = None, **kw):
    """(request, result) straight from the adapter, without evaluating a truth."""
    req = catalog.get(scenario).request(**kw)
    return req, _engine(drake, variant, accuracy).run(req)


def _rec(drake, scenario: str, variant: str, accuracy: float | None = None, **kw) -> dict:
    rec = run_case(scenario, _engine(drake, variant, accuracy), **kw)
    assert rec["status"] == "ok", rec.get("reason")
    return rec


# -- what Drake can and cannot run -----------------------------------------------------------

def test_without_drake_every_cell_says_so(monkeypatch):
    """Runs with or without Drake: when pydrake cannot be imported, every cell is unsupported with the
    install hint, and nothing crashes."""
    monkeypatch.setattr(da, "INSTALLED", False)
    eng = da.DrakeEngine("rk3")
    assert eng.supports("particle", "free_fall") == da.NOT_INSTALLED
    rec = run_case("free_fall", eng)
    assert rec["status"] == "unsupported" and "pip install" in rec["reason"]


@pytest.mark.parametrize("scenario", sorted(catalog.catalog()))
def test_each_cell_runs_or_says_why(drake, scenario):
    """tests/engine_support.py: refused in one line (the formula models by their spec's note, the shapes
    above), or it runs; every variant supports exactly what the discrete plant does."""
    check_cell(drake["discrete"], scenario, by_shape=REFUSED_SHAPES)
    sc = catalog.get(scenario)
    for variant, eng in drake.items():
        assert eng.label == f"drake:{variant}"
        assert (eng.supports(sc.model, scenario) is None) == (drake["discrete"].supports(sc.model, scenario)
                                                              is None), variant


def test_version_and_settings_changed_from_defaults_are_recorded(drake):
    _, res = _run(drake, "free_fall", "rk3", accuracy=1e-7)
    assert res.engine == "drake:rk3" and res.engine_version.startswith("drake 1.")
    cfg = res.config
    assert cfg["plant.time_step"].value == 0.0 and cfg["plant.time_step"].default == 1e-3
    assert cfg["simulator.integration_scheme"].value == "runge_kutta3"
    assert cfg["integrator.target_accuracy"].value == 1e-7 and cfg["integrator.max_step_size"].value == 1e-3
    assert cfg["gravity"].value == [0.0, -9.8, 0.0] and cfg["gravity"].default == [0.0, 0.0, -9.81]
    _, fixed = _run(drake, "free_fall", "semi_explicit_euler")
    assert fixed.config["integrator.fixed_step_mode"].value is True and fixed.steps == 1000
    _, disc = _run(drake, "free_fall", "discrete")
    assert disc.config["plant.time_step"].value == 1e-3 and "simulator.integration_scheme" not in disc.config
    assert disc.steps == 1000  # one plant update per dt
    _, default = _run(drake, "free_fall", "rk3")  # no accuracy set: the adapter's default, and says so
    assert default.config["integrator.target_accuracy"].value == da.DEFAULT_ACCURACY
    _, ball = _run(drake, "bouncing_ball", "rk3", duration=0.1)
    assert ball.config["plant.contact_model"].value == "point"
    assert ball.config["proximity.friction"].value == [0.0, 0.0]
    assert any("penetration_allowance" in n and "stiction_tolerance" in n for n in ball.notes)


@pytest.mark.parametrize("variant", ["semi_explicit_euler", "rk3"])
def test_two_fresh_runs_are_bitwise_equal(drake, variant):
    a = _run(drake, "hovercraft_turn", variant, duration=1.0)[1]
    b = _run(drake, "hovercraft_turn", variant, duration=1.0)[1]
    assert a.values == b.values and a.trajectory == b.trajectory and a.steps == b.steps


# -- free fall: the signature of each scheme ---------------------------------------------------

def _parabola_error(req, res):
    p, T = req.params, req.duration
    g = np.asarray(p["g"])
    exact = np.asarray(p["x0"]) + np.asarray(p["v0"]) * T + 0.5 * g * T * T
    v_exact = np.asarray(p["v0"]) + g * T
    scale = float(np.abs(exact).max() + np.abs(v_exact).max())
    return (np.asarray(res.values["final_position"]) - exact, np.asarray(res.values["final_velocity"]) - v_exact,
            scale)


@pytest.mark.parametrize("variant", FIXED)
@pytest.mark.parametrize("scenario", ["free_fall", "projectile"])
def test_fixed_step_free_fall_is_half_g_t_dt_below_the_parabola(drake, variant, scenario):
    """Semi-explicit Euler (and the discrete plant's free motion, v ← v + dt·g, q ← q + dt·v_new) on
    constant g: vₙ = v₀ + g tₙ exactly and xₙ = x₀ + v₀t + ½gt² + ½g·t·dt (Σ_{k≤n} k = n(n+1)/2), i.e.
    ½|g|·t·dt below the parabola: −4.900e-3 m for free fall at dt = 1e-3 after 1 s.  Bound: rounding only,
    4ε per operation per step (comparisons.theory.roundoff)."""
    req, res = _run(drake, scenario, variant)
    err, v_err, scale = _parabola_error(req, res)
    g = np.asarray(req.params["g"])
    assert np.all(np.abs(err - 0.5 * g * req.duration * req.dt) <= theory.roundoff(req.steps, scale))
    assert err[1] < 0
    assert np.all(np.abs(v_err) <= theory.roundoff(req.steps, scale))
    if scenario == "free_fall":
        assert abs(err[1] - (-4.9e-3)) <= theory.roundoff(req.steps, scale)
    assert res.steps == req.steps


@pytest.mark.parametrize("variant", ["rk3", "radau3"])
@pytest.mark.parametrize("accuracy", [1e-4, 1e-8])
def test_third_order_schemes_are_exact_on_the_parabola(drake, variant, accuracy):
    """RK3 and two-stage Radau IIA are exact on polynomials of degree ≤ 2, and so are their embedded
    second-order error estimators: the estimate is rounding, the steps stay at the maximum (dt), and the
    error is rounding, ≤ 4ε per operation per step whatever the target (the issue's probe: 2e-14 at 1e-8)."""
    req, res = _run(drake, "free_fall", variant, accuracy=accuracy)
    err, v_err, scale = _parabola_error(req, res)
    bound = theory.roundoff(res.steps, scale)
    assert np.abs(err).max() <= bound and np.abs(v_err).max() <= bound
    # at most one extra step per AdvanceTo boundary (the samples) and the shorter first step
    assert req.steps <= res.steps <= req.steps + len(req.sample_steps()) + 1


@pytest.mark.parametrize("accuracy", [1e-4, 1e-5, 1e-6])
def test_implicit_euler_free_fall_error_is_the_sum_of_its_controlled_local_errors(drake, accuracy):
    """Implicit Euler with step doubling (Drake's default) propagates two half steps; on constant g the
    velocity is exact and each step of size h puts the position ¼|g|h² below the parabola — exactly the
    difference to the full step, which is the error estimate (velocity estimate 0, positions absolute).
    So the global error E = ¼|g|·Σhᵢ² adds up without propagation, every accepted step has ¼|g|hᵢ² ≤ a,
    and with N steps over T (Σhᵢ = T, Cauchy–Schwarz Σhᵢ² ≥ T²/N):

        ¼|g|T²/N ≤ |E| ≤ min(N·a, ½T√(a|g|)),   N ≥ T·√(|g|/(4a)).

    The issue's probe (dt = 1e-3, target 1e-8) gave −1.4e-4 with 17 392 steps; here 1e-4 … 1e-6."""
    req, res = _run(drake, "free_fall", "implicit_euler", accuracy=accuracy)
    err, v_err, scale = _parabola_error(req, res)
    g, T, N = 9.8, req.duration, res.steps
    eps = theory.roundoff(N, scale)
    E = -err[1]
    assert err[1] < 0  # below the parabola, like the slides' scheme
    assert 0.25 * g * T * T / N - eps <= E <= min(N * accuracy, 0.5 * T * math.sqrt(accuracy * g)) + eps
    assert N >= T * math.sqrt(g / (4 * accuracy))
    assert np.abs(v_err).max() <= eps and abs(err[0]) <= eps and abs(err[2]) <= eps


@pytest.mark.parametrize("variant", FIXED)
def test_explosion_every_particle_is_the_slides_scheme(drake, variant):
    """50 free bodies of the explosion: the record's check (every particle ½|g|·T·dt below its own parabola)
    and each particle equal to the reference's semi-implicit Euler to rounding."""
    few = {"n": 50}
    rec = _rec(drake, "particle_explosion", variant, overrides=few)
    assert rec["passed"], rec["checks"]
    ref = run_case("particle_explosion", get_engine("reference:semi_implicit"), overrides=few)
    diff = np.abs(np.asarray(rec["values"]["final_positions"]) - np.asarray(ref["values"]["final_positions"]))
    assert diff.max() <= theory.roundoff(rec["steps"], 10.0)


@pytest.mark.parametrize("variant, runs", [("discrete", False), ("implicit_euler", False), ("radau3", False),
                                           ("semi_explicit_euler", True), ("rk3", True)])
def test_explosion_at_1000_bodies_runs_or_says_why(drake, variant, runs):
    """The lecture's 1000 particles: the explicit continuous variants run them (ten steps suffice to show it);
    the discrete plant and the implicit integrators, whose step cost grows superlinearly with the bodies,
    refuse with the measured reason instead of running for minutes."""
    rec = run_case("particle_explosion", _engine(drake, variant), duration=0.01)
    if runs:
        assert rec["status"] == "ok" and rec["passed"], rec.get("reason")
    else:
        assert rec["status"] == "unsupported" and "1000 particles" in rec["reason"], rec.get("reason")


# -- error control: achieved error against the target ------------------------------------------

#: hovercraft_turn with dt = 0.06 s (100 samples): a largest step that does not bind below target 1e-5,
#: so the controller chooses every step (at the scenario's 1e-3 s the cap binds down to 1e-9)
CONTROL_DT = 0.06
#: Drake's controller (IntegratorBase::CalcAdjustedStepSize): proposes 0.9·h·(a/err)^(1/q), accepts a step
#: only with err ≤ a, and keeps the current step unless the proposal is ≥ 1.2× larger.  So in steady state
#: every step lies in [0.9/1.2, 1]·hₐ, hₐ the step whose estimate equals a: within a factor 4/3.
STEP_BAND = 1.2 / 0.9


def _control_run(drake, variant, accuracy, scenario="hovercraft_turn", dt=CONTROL_DT):
    rec = _rec(drake, scenario, variant, accuracy=accuracy, dt=dt, trajectories=False)
    req = catalog.get(scenario).request(dt=dt)
    boundaries = len(req.sample_steps()) - 1 + 2  # AdvanceTo at each sample and at the two thruster switches
    return rec["metrics"]["position_error_max"], rec["timing"]["steps"], boundaries


@pytest.mark.parametrize("variant, p, q, a_hi, a_lo", [
    ("rk3", 3, 3, 1e-6, 1e-9),
    ("implicit_euler", 1, 2, 1e-4, 1e-7),
])
def test_error_follows_the_target_as_the_controller_implies(drake, variant, p, q, a_hi, a_lo):
    """A per-step controller holding an order-q error estimate at the target a takes steps hₐ ∝ a^(1/q); a
    propagated order-p method then has global error ∝ h^p ∝ a^(p/q) and needs steps ∝ a^(−1/q):

    - RK3 (third order propagated, second-order companion: q = 3): error ∝ a, steps ∝ a^(−1/3);
    - implicit Euler (first order, step doubling: q = 2): error ∝ √a, steps ∝ a^(−1/2).

    Each run's steps lie within STEP_BAND of hₐ (the controller's hysteresis), so between two targets
    the error ratio is within STEP_BAND^(2p) of (a_hi/a_lo)^(p/q) and the step ratio within STEP_BAND² of
    (a_hi/a_lo)^(1/q), after taking off up to one step cut short at each AdvanceTo boundary.  The error
    also falls at every decade in between.  Over three decades the two laws are 10× apart, so each
    integrator's band excludes the other's law."""
    targets = [a_hi / 10**k for k in range(round(math.log10(a_hi / a_lo)) + 1)]
    runs = [_control_run(drake, variant, a) for a in targets]
    errors = [e for e, _, _ in runs]
    assert all(e1 > e2 for e1, e2 in itertools.pairwise(errors)), errors
    span = a_hi / a_lo
    ratio = errors[0] / errors[-1]
    law = span ** (p / q)
    assert law / STEP_BAND ** (2 * p) <= ratio <= law * STEP_BAND ** (2 * p), (ratio, law)
    (_, n_hi, b), (_, n_lo, _) = runs[0], runs[-1]
    steps_law = span ** (1 / q)
    assert steps_law / STEP_BAND**2 <= (n_lo - b) / n_hi and n_lo / (n_hi - b) <= steps_law * STEP_BAND**2, \
        (n_hi, n_lo, steps_law)


def test_steps_are_the_integrators_own(drake):
    """Result.steps is what the integrator took (get_num_steps_taken), not duration/dt: at a tight target
    the controller takes many more than the request's 100 steps, and the note says how many."""
    req, res = _run(drake, "hovercraft_turn", "rk3", accuracy=1e-9, dt=CONTROL_DT)
    assert req.steps == 100 and res.steps > 10 * req.steps
    assert f"{res.steps} steps" in res.notes[0]


@pytest.mark.xfail(strict=True, reason="finding: Radau3's achieved error does not fall monotonically with the"
                   " target below 1e-7 (hovercraft_straight at dt = 0.1: 9.1e-8 at 1e-7, 1.1e-7 at 1e-8; torque-free"
                   " 3.7e-5 at 1e-6, 2.2e-5 at 1e-7) while its steps grow as a^(-1/3); RK3 and implicit Euler"
                   " follow their laws on the same scenes")
def test_radau3_error_falls_with_the_target(drake):
    errors = [_control_run(drake, "radau3", a, scenario="hovercraft_straight", dt=0.1)[0]
              for a in (1e-6, 1e-7, 1e-8, 1e-9)]
    assert all(e1 > e2 for e1, e2 in itertools.pairwise(errors)), errors


# -- the bounce: Drake's Hunt–Crossley contact ---------------------------------------------------

BOUNCE = {"n_apex": 3}
BOUNCE_T = 2.5  # s: the third apex is at ≈ 2.3 s


def _hunt_crossley_apexes(drake, req) -> list[float]:
    """The apex heights Drake's point contact implies: each bounce's restitution from the Hunt–Crossley
    law with the adapter's k and d at that bounce's impact speed (scipy's solution of the contact ODE)."""
    cp = drake["rk3"].contact_parameters(req)
    speed, out = cp["v1"], []
    for _ in range(int(req.params["n_apex"])):
        speed *= da.hunt_crossley_restitution(cp["d"], speed, cp["omega"], cp["g"])
        out.append(speed * speed / (2 * cp["g"]))
    return out


def test_first_bounce_has_the_requested_restitution(drake):
    """d is solved so that the first bounce's restitution is e (to brentq's 1e-13)."""
    req = catalog.get("bouncing_ball").request()
    cp = drake["rk3"].contact_parameters(req)
    e = da.hunt_crossley_restitution(cp["d"], cp["v1"], cp["omega"], cp["g"])
    assert abs(e - req.params["restitution"]) <= 1e-9


def test_error_controlled_bounce_is_the_hunt_crossley_law(drake):
    """RK3 at 1e-8: the apexes equal the Hunt–Crossley prediction.  They are read at the k·dt grid, so each
    is up to g·dt²/8 below the true apex (½g(dt/2)²); the integration error is bounded by the controlled
    local errors, N·a (a flight carries a position error over unamplified)."""
    req, res = _run(drake, "bouncing_ball", "rk3", accuracy=1e-8, duration=BOUNCE_T, overrides=BOUNCE)
    pred = _hunt_crossley_apexes(drake, req)
    g, dt = 9.8, req.dt
    slack = res.steps * 1e-8
    for got, want in zip(res.values["apex_heights"], pred, strict=True):
        assert want - g * dt * dt / 8 - slack <= got <= want + slack, (got, want)


def test_semi_explicit_euler_bounce_is_first_order_close_to_the_law(drake):
    """Semi-explicit Euler at dt against the same prediction, within the bounce truth's first-order
    contact bound 2k·v₁·dt after k bounces (models.bouncing_ball)."""
    req, res = _run(drake, "bouncing_ball", "semi_explicit_euler", duration=BOUNCE_T, overrides=BOUNCE)
    pred = _hunt_crossley_apexes(drake, req)
    v1 = math.sqrt(2 * 9.8 * req.params["x0"][1])
    for k, (got, want) in enumerate(zip(res.values["apex_heights"], pred, strict=True), start=1):
        assert abs(got - want) <= 2 * k * v1 * req.dt, (k, got, want)


@pytest.mark.xfail(strict=True, reason="finding: Drake's compliant point contact is Hunt–Crossley, whose restitution"
                   " rises as impacts slow (0.900, 0.909, 0.916, 0.922, 0.927 for the five bounces at dt = 1e-3,"
                   " d set for the first): apexes +1.9, +5.5, +10.8, +17.6 % above e^(2n)·h0 from the second on,"
                   " beyond the truth's 2k·v1·dt")
@pytest.mark.parametrize("variant", ["semi_explicit_euler", "rk3"])
def test_continuous_bounce_apexes_meet_the_rigid_truth(drake, variant):
    rec = _rec(drake, "bouncing_ball", variant, trajectories=False)
    assert next(c for c in rec["checks"] if c["metric"] == "apex_height_error_max")["passed"]


@pytest.mark.xfail(strict=True, reason="finding: the discrete plant (SAP, lagged) integrates the contact spring"
                   " implicitly and loses energy in it: first apex 0.605 m at dt = 1e-3 (restitution 0.778, not"
                   " 0.9) and 0.738 m at 1e-4; the loss ln(e/e_eff) is 0.146 and 0.047, about (π/2)·ω·dt with"
                   " ω·dt = √(C·dt)")
def test_discrete_bounce_apexes_meet_the_rigid_truth(drake):
    rec = _rec(drake, "bouncing_ball", "discrete", trajectories=False)
    assert next(c for c in rec["checks"] if c["metric"] == "apex_height_error_max")["passed"]


# -- inertia from Drake's own API ----------------------------------------------------------------

@pytest.mark.parametrize("scenario", ["inertia_sphere", "inertia_shell", "inertia_box", "inertia_cylinder",
                                      "inertia_capsule", "inertia_rod"])
def test_inertia_from_drakes_spatial_inertia_factories(drake, scenario):
    """The record's check: the closed form to 1e-12 relative (a closed form in double precision)."""
    rec = _rec(drake, scenario, "discrete")
    assert rec["passed"], rec["checks"]
    assert "SpatialInertia." in rec["config"]["inertia"]["value"]


@pytest.mark.parametrize("scenario", LAMINAE)
def test_laminae_from_drakes_unit_inertia_factories_pass_the_truth(drake, scenario):
    """The disc and the rectangle are Drake's UnitInertia factories with a zero extent along z, m·G in Drake's
    SpatialInertia constructor: in-plane moments m·r²/4 (disc) and m·b²/12, m·a²/12 (rectangle), I_zz their
    sum; the record's check is the closed form to 1e-12 relative, and the moments are Drake's own."""
    from pydrake.multibody.tree import SpatialInertia, UnitInertia

    rec = _rec(drake, scenario, "discrete")
    assert rec["passed"], rec["checks"]
    p = catalog.get(scenario).request().params
    m, z = p["mass"], np.array([0.0, 0.0, 1.0])
    if p["shape"] == "disc":
        G, extent, call = UnitInertia.SolidCylinder(p["radius"], 0.0, z), "length", "SolidCylinder(r, 0, z)"
    else:
        G, extent, call = UnitInertia.SolidBox(*p["size"], 0.0), "depth", "SolidBox(a, b, 0)"
    cfg = rec["config"]
    assert f"UnitInertia.{call}" in cfg["inertia"]["value"] and cfg[f"inertia.{extent}"]["value"] == 0.0
    drakes = np.diag(SpatialInertia(m, np.zeros(3), G).CalcRotationalInertia().CopyToFullMatrix3())
    got = np.asarray(rec["values"]["inertia_diagonal"])
    assert np.array_equal(got, drakes)
    assert got[0] > 0 and got[1] > 0 and abs(got[0] + got[1] - got[2]) <= 4 * np.finfo(float).eps * got[2]


def test_drakes_with_mass_factories_reject_a_zero_extent(drake):
    """Why the laminae go through UnitInertia: SpatialInertia's …WithMass factories raise for a zero length
    or depth (the adapter's note says so; if Drake starts accepting it, this says the note is stale)."""
    from pydrake.multibody.tree import SpatialInertia

    with pytest.raises(RuntimeError, match="not positive and finite"):
        SpatialInertia.SolidCylinderWithMass(2.0, 0.5, 0.0, np.array([0.0, 0.0, 1.0]))
    with pytest.raises(RuntimeError, match="not positive and finite"):
        SpatialInertia.SolidBoxWithMass(2.0, 0.6, 0.2, 0.0)


def test_drakes_geometry_shapes_with_a_zero_extent_exit(drake):
    """Nor is the geometry path (CalcSpatialInertia of a Cylinder or Box) a second check for the laminae:
    pydrake.geometry's shapes raise SystemExit on a zero length or height, which ``except Exception`` does not
    catch (uncaught, it ends the process), so the adapter never builds them."""
    from pydrake.geometry import Box, Cylinder

    with pytest.raises(SystemExit, match="length > 0"):
        Cylinder(0.5, 0.0)
    with pytest.raises(SystemExit, match="height > 0"):
        Box(0.6, 0.2, 0.0)


@pytest.mark.parametrize("scenario", ["inertia_sphere", "inertia_box", "inertia_cylinder", "inertia_capsule"])
def test_inertia_agrees_with_drakes_geometry_path(drake, scenario):
    """A second Drake path, CalcSpatialInertia(geometry shape, density) with the density that gives the
    scenario's mass, agrees with the SpatialInertia factory to rounding (16ε relative: a few operations)."""
    from pydrake.geometry import Box, Capsule, Cylinder, Sphere
    from pydrake.multibody.tree import CalcSpatialInertia

    req = catalog.get(scenario).request()
    p = req.params
    shape = {"sphere": lambda: Sphere(p["radius"]), "box": lambda: Box(*p["size"]),
             "cylinder": lambda: Cylinder(p["radius"], p["length"]),
             "capsule": lambda: Capsule(p["radius"], p["length"])}[p["shape"]]()
    unit = CalcSpatialInertia(shape, 1.0)
    M = CalcSpatialInertia(shape, p["mass"] / unit.get_mass())
    got = np.diag(M.CalcRotationalInertia().CopyToFullMatrix3())
    want = np.asarray(drake["discrete"].run(req).values["inertia_diagonal"])
    assert np.abs(got - want).max() <= 16 * np.finfo(float).eps * np.abs(want).max()


# -- agreement across engines where the schemes match ---------------------------------------------

@pytest.mark.parametrize("scenario, keys", [
    ("hovercraft_turn", ("position", "velocity", "angle", "angular_velocity")),
    ("free_fall", ("position", "velocity")),
    ("torque_free_stable", ("omega_body",)),
])
def test_semi_explicit_euler_is_the_slides_scheme_to_rounding(drake, scenario, keys):
    """Semi-explicit Euler on the planar joint (drag as joint damping, evaluated at the step's start; the
    thrusters switched at the slides' steps) is the reference's recurrence: equal to rounding, 4ε per
    operation per step on the largest magnitude.  On the free body too (ω and quaternion updated with the
    new ω), the torque-free box included."""
    rec = _rec(drake, scenario, "semi_explicit_euler")
    ref = run_case(scenario, get_engine("reference:semi_implicit"))
    for key in keys:
        a, b = np.asarray(rec["trajectory"][key]), np.asarray(ref["trajectory"][key])
        assert np.abs(a - b).max() <= theory.roundoff(rec["steps"], float(np.abs(b).max())), key


def _backward_euler_drag(params: dict, dt: float, steps: int) -> tuple[float, float]:
    """The straight run with the drag implicit: v ← (m v + dt F)/(m + dt k), y ← y + dt v (F = 2 N)."""
    m, k = params["mass"], params["kd"]
    y, v = float(params["x0"][1]), float(params["v0"][1])
    for _ in range(steps):
        v = (m * v + dt * 2.0) / (m + dt * k)
        y += dt * v
    return y, v


def test_discrete_plant_drag_is_backward_euler(drake):
    """SAP treats joint damping implicitly: the discrete plant's straight run equals the backward-Euler-drag
    recurrence to rounding (MuJoCo's implicit integrators run the same recurrence)."""
    req, res = _run(drake, "hovercraft_straight", "discrete", dt=0.01)
    y, v = _backward_euler_drag(req.params, req.dt, req.steps)
    bound = theory.roundoff(req.steps, abs(y) + abs(v))
    assert abs(res.values["final_position"][1] - y) <= bound
    assert abs(res.values["final_velocity"][1] - v) <= bound


@pytest.mark.xfail(strict=True, reason="finding: the discrete plant's drag is implicit (joint damping in SAP), so"
                   " its hovercraft is not the slides' explicit-drag recurrence: 3.8e-2 m apart after 10 s at"
                   " dt = 0.01")
def test_discrete_plant_is_the_slides_scheme_on_the_hovercraft(drake):
    req, res = _run(drake, "hovercraft_straight", "discrete", dt=0.01)
    ref = get_engine("reference:semi_implicit").run(req)
    bound = theory.roundoff(req.steps, 100.0)
    assert abs(res.values["final_position"][1] - ref.values["final_position"][1]) <= bound


def test_semi_explicit_quaternion_norm_grows_as_predicted(drake):
    """Drake does not renormalize a free body's quaternion.  Semi-explicit Euler adds dt·½q⊗ω per step, an
    increment orthogonal to q (q·(q⊗ω) = |q|²·Re ω = 0 for a pure ω) of size ½|ω|dt·|q|, so
    |qₙ₊₁|² = |qₙ|²(1 + (|ω|dt/2)²) exactly.  A steady spin about a principal axis keeps ω constant (the
    gyroscopic term is exactly 0), so |q_N| = (1 + (|ω|dt/2)²)^(N/2), to rounding: 1.0100 after 5 s at
    4 rad/s, dt = 1e-3 (1.04 on torque_free_stable's 20 s)."""
    req, res = _run(drake, "torque_free_stable", "semi_explicit_euler", duration=5.0,
                    overrides={"omega0": [4.0, 0.0, 0.0]})
    w = 4.0
    predicted = 0.5 * req.steps * math.log1p((w * req.dt / 2) ** 2)
    got = math.log(res.trajectory["quaternion_norm"][-1])
    assert abs(got - predicted) <= theory.roundoff(req.steps, 1.0), (got, predicted)
    assert any("does not renormalize" in n for n in res.notes)
