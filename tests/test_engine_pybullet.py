"""PyBullet cells: each asserts what theory predicts for PyBullet's scheme, with the tolerance derived
where it is used.  The adapter and its settings are described in ``adapters/pybullet_adapter.py`` and
``docs/engines/pybullet.md``.

PyBullet's multibodies step semi-implicit Euler — velocities from the forces of the current state,
then positions (and the orientation) with the new velocity — the slides' scheme, so the records'
first-order bounds (comparisons.theory) apply as they stand.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import simpson

from comparisons import elliptic, theory
from models.rigid_body_3d import rotation_invariants
from pbm import scenario as catalog
from pbm.errors import PbmError
from pbm.registry import get as get_engine
from comparisons.run import run_case
from engine_support import check_cell

pa = pytest.importorskip("adapters.pybullet_adapter")
pb = pa.pb

pytestmark = pytest.mark.engine

#: the shapes PyBullet refuses (docs/engines/pybullet.md), each with a word its reason must contain
REFUSED_SHAPES = {"shell": "hollow", "disc": "planar laminae", "ring": "planar laminae",
                  "rectangle": "planar laminae", "rod": "zero-radius"}
G = 9.8  # m/s², the catalog's |g|


def _run(
    scenario: str, dt: float | None = None, duration: float | None = None, overrides: dict | None = None
):
    """(request, result) straight from the adapter, without evaluating a truth."""
    req = catalog.get(scenario).request(dt=dt, duration=duration, overrides=overrides)
    return req, get_engine("pybullet").run(req)


# -- what PyBullet can and cannot run -----------------------------------------------------------


@pytest.mark.parametrize("scenario", sorted(catalog.catalog()))
def test_each_cell_runs_or_says_why(scenario):
    """tests/engine_support.py: refused in one line (the formula models by their spec's note, the shapes
    above by their reason), or it runs."""
    check_cell(get_engine("pybullet"), scenario, by_shape=REFUSED_SHAPES)


def test_bad_schedule_is_a_one_line_input_error():
    bad = [{"start": 0.0, "end": 1.0, "engines": ["WARP_DRIVE"]}]
    with pytest.raises(PbmError, match="unknown hovercraft thruster 'WARP_DRIVE'"):
        run_case("hovercraft_straight", "pybullet", overrides={"schedule": bad}, duration=0.1)


def test_version_settings_and_timing_are_reported():
    req, res = _run("free_fall")
    from importlib.metadata import version

    assert res.engine_version == f"pybullet {version('pybullet')} (API {pb.getAPIVersion()})"
    assert res.config["timeStep"].value == 1e-3 and res.config["timeStep"].default == 1 / 240
    assert res.config["linearDamping"].value == 0.0 and res.config["linearDamping"].default == 0.04
    assert res.config["gravity"].value == [0.0, 0.0, -9.8]  # y-up (0, −9.8, 0) ↦ z-up
    assert res.steps == req.steps and res.wall_s > 0


def test_the_defaults_named_in_the_config_are_pybullets():
    """Measured, not assumed: dt 1/240 s, 50 solver iterations, and multibody damping strong enough to
    take 1 s of free fall far off the integrator's own ½|g|·t·dt = 4.9 mm (measured 39 mm)."""
    with pa.connected() as cid:
        params = pb.getPhysicsEngineParameters(physicsClientId=cid)
        assert params["fixedTimeStep"] == pytest.approx(1 / 240) and params["numSolverIterations"] == 50
        pb.setTimeStep(1e-3, physicsClientId=cid)
        pb.setGravity(0, 0, -9.8, physicsClientId=cid)
        body = pb.createMultiBody(
            baseMass=1.0, baseCollisionShapeIndex=-1, basePosition=[0, 0, 1], physicsClientId=cid
        )
        pb.resetBaseVelocity(body, linearVelocity=[0, 0, 3], physicsClientId=cid)
        for _ in range(1000):
            pb.stepSimulation(physicsClientId=cid)
        z = pb.getBasePositionAndOrientation(body, physicsClientId=cid)[0][2]
    assert abs(z - (1 + 3 - 4.9)) > 5 * 0.5 * G * 1.0 * 1e-3


def test_two_fresh_runs_are_bitwise_equal():
    a = _run("hovercraft_turn", duration=1.0)[1]
    b = _run("hovercraft_turn", duration=1.0)[1]
    assert a.values == b.values and a.trajectory == b.trajectory


def test_cli_json_is_clean_of_the_banner():
    """PyBullet writes 'pybullet build time: …' on C-level stderr at import: silenced, so stdout is one
    JSON document and stderr is empty."""
    proc = subprocess.run(
        [sys.executable, "-m", "pbm.cli", "run", "free_fall", "--engine", "pybullet", "--json"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["status"] == "ok"
    assert "build time" not in proc.stderr and "build time" not in proc.stdout


# -- free fall: the slides' signature ----------------------------------------------------------


@pytest.mark.parametrize("scenario", ["free_fall", "projectile"])
def test_free_fall_is_half_g_t_dt_below_the_parabola(scenario):
    """Semi-implicit Euler on constant g: v_n = v₀ + g t_n exactly and x_n = x₀ + v₀t + ½gt² + ½g·t·dt
    (Σ_{k≤n} k = n(n+1)/2): ½|g|·t·dt *below* the parabola at every sample time, in the scenario's
    y-up axes after the z-up round trip.  The bound is rounding only (comparisons.theory.roundoff)."""
    req, res = _run(scenario)
    p, dt = req.params, req.dt
    g, x0, v0 = (np.asarray(p[k], dtype=float) for k in ("g", "x0", "v0"))
    t = req.sample_times()[:, None]
    exact_x, exact_v = x0 + v0 * t + 0.5 * g * t * t, v0 + g * t
    tol = theory.roundoff(req.steps, float(np.abs(exact_x).max() + np.abs(exact_v).max()))
    err = np.asarray(res.trajectory["position"]) - exact_x
    assert np.abs(err - 0.5 * g * t * dt).max() <= tol
    assert err[-1, 1] < 0
    assert np.abs(np.asarray(res.trajectory["velocity"]) - exact_v).max() <= tol


def test_free_fall_error_halves_with_dt():
    """The error is exactly ½|g|·T·dt, so e(dt)/e(dt/2) = 2 up to rounding δ on each:
    |ratio − 2| ≤ (δ_c + 2δ_f)/(e_f − δ_f)."""
    errs, tols = [], []
    for dt in (2e-3, 1e-3):
        rec = run_case("free_fall", "pybullet", dt=dt, trajectories=False)
        assert rec["passed"]
        errs.append(rec["metrics"]["position_error_final"])
        tols.append(theory.roundoff(rec["steps"], 10.0))
    assert abs(errs[0] / errs[1] - 2) <= (tols[0] + 2 * tols[1]) / (errs[1] - tols[1])


def test_explosion_every_particle_is_the_slides_scheme():
    """n bodies without collision shapes (collision filter 0, so no broadphase pairs): every particle
    ½|g|·T·dt below its own parabola (the record's check) and equal to the reference's semi-implicit
    Euler to rounding (4ε per operation per step on |x| + |v| ≤ 10)."""
    rec = run_case("particle_explosion", "pybullet", overrides={"n": 50})
    assert rec["status"] == "ok" and rec["passed"], rec["checks"]
    assert rec["config"]["collisionFilterGroupMask"]["value"] == [0, 0]
    ref = run_case("particle_explosion", "reference:semi_implicit", overrides={"n": 50})  # the stepped scheme
    diff = np.abs(np.asarray(rec["values"]["final_positions"]) - np.asarray(ref["values"]["final_positions"]))
    assert diff.max() <= theory.roundoff(rec["steps"], 10.0)


# -- the bouncing ball ------------------------------------------------------------------------


def _impact_bound(n: int, dt: float) -> float:
    """Impact-time error of PyBullet's contact after n impacts: ≤ n(n + 1)·dt.

    The contact is found in the step after the ball first penetrates (≤ 1 step late) and the rebound
    is registered a step later (≤ 1 more); the rebound speed is e·(approach + g·dt), so the excess speed
    δu_j = e(δu_{j−1} + g dt) ≤ j·g·dt after j bounces and flight j is ≤ 2j·dt long too.  Summing:
    Σ_{j<n} 2j·dt + 2n·dt = n(n + 1)·dt."""
    return n * (n + 1) * dt


@pytest.mark.parametrize("dt", [1e-3, 5e-4])
def test_bounce_follows_e(dt):
    """Apex n against e^(2n)·h₀ within 2n·v₁·dt (models.bouncing_ball.bounce_truth), apex by apex, and the
    record's apex check; impact times within PyBullet's own first-order bound (above).  Measured at
    dt = 1e-3: apexes high by 3.2, 5.7, 7.3, 8.6, 9.4 mm (the extra step of gravity before the
    rebound), halving at dt = 5e-4."""
    rec = run_case("bouncing_ball", "pybullet", dt=dt, trajectories=False)
    assert rec["status"] == "ok"
    assert all(c["passed"] for c in rec["checks"] if c["metric"] == "apex_height_error_max"), rec["checks"]
    p = catalog.get("bouncing_ball").request(dt=dt).params
    v1 = np.sqrt(2 * G * p["x0"][1])
    got, want = np.asarray(rec["values"]["apex_heights"]), np.asarray(rec["truth"]["apex_heights"])
    assert len(got) == p["n_apex"] == len(want)
    n = np.arange(1, len(want) + 1)
    assert np.all(np.abs(got - want) <= 2 * n * v1 * dt)
    t_got, t_want = np.asarray(rec["values"]["impact_times"]), np.asarray(rec["truth"]["impact_times"])
    assert np.all(np.abs(t_got - t_want) <= [_impact_bound(k, dt) for k in n])
    for key in pa.BOUNCE_PARAMETERS:
        assert key in rec["config"]


# PyBullet's impact times drift by ≈ n(n − 1)·dt (measured 19.8·dt at the 5th impact at dt = 1e-3, 20.6·dt
# at 5e-4): the rebound is e × the approach speed after one more step of gravity, so each flight is ≈ 2e·dt
# too long and the excess compounds.  That is within the truth's n(n+1)·dt bound (30·dt at n = 5), whose
# derivation allows for exactly this compounding.
def test_bounce_record_passes():
    rec = run_case("bouncing_ball", "pybullet", trajectories=False)
    assert rec["passed"], [c for c in rec["checks"] if not c["passed"]]


def _first_apex(**parameters: float) -> tuple[float, float]:
    """(first apex height, first rebound speed) of the adapter's bounce with the contact parameters."""
    req = catalog.get("bouncing_ball").request(duration=1.0)
    saved = dict(pa.BOUNCE_PARAMETERS)
    try:
        for key, value in parameters.items():
            pa.BOUNCE_PARAMETERS[key] = (value, *saved[key][1:])
        res = get_engine("pybullet").run(req)
    finally:
        pa.BOUNCE_PARAMETERS.clear()
        pa.BOUNCE_PARAMETERS.update(saved)
    vy = np.asarray(res.trajectory["velocity"])[:, 1]
    return res.values["apex_heights"][0], float(vy.max())


def test_each_contact_setting_is_needed():
    """Each setting in the config, put back to its default alone, takes the first apex off e²·h₀ = 0.81 m
    by more than the 2·v₁·dt = 8.9 mm the record allows (measured: contactBreakingThreshold 0.02 →
    rebound 2.85 m/s instead of 3.98, apex 0.417 m; contactERP 0.2 → apex 0.924 m)."""
    allowed = 2 * np.sqrt(2 * G) * 1e-3
    apex, _ = _first_apex()
    assert abs(apex - 0.81) <= allowed
    for key in ("contactBreakingThreshold", "contactERP"):
        apex, _ = _first_apex(**{key: pa.BOUNCE_PARAMETERS[key][1]})
        assert abs(apex - 0.81) > allowed, key


def test_restitution_threshold_stops_a_slow_bounce_at_its_default():
    """A ball dropped from 1.5 mm hits at √(2g·h) = 0.17 m/s, under the default restitution velocity
    threshold: with it the ball does not rebound at all; with 0 it rebounds at ≈ e × 0.17 m/s."""
    over = {"x0": [0.0, 0.0015, 0.0]}
    req = catalog.get("bouncing_ball").request(duration=0.1, overrides=over)
    res = get_engine("pybullet").run(req)
    assert max(np.asarray(res.trajectory["velocity"])[:, 1]) > 0.9 * 0.9 * np.sqrt(2 * G * 0.0015)
    saved = pa.BOUNCE_PARAMETERS["restitutionVelocityThreshold"]
    try:
        pa.BOUNCE_PARAMETERS["restitutionVelocityThreshold"] = (saved[1], *saved[1:])
        res = get_engine("pybullet").run(req)
    finally:
        pa.BOUNCE_PARAMETERS["restitutionVelocityThreshold"] = saved
    assert max(np.asarray(res.trajectory["velocity"])[:, 1]) <= 0.0


# -- inertia from geometry -----------------------------------------------------------------------


@pytest.mark.parametrize("scenario", ["inertia_sphere", "inertia_box", "inertia_cylinder"])
def test_primitive_inertia_is_exact(scenario):
    """Bullet's sphere (2/5 m r²), box (m(b² + c²)/12 …) and cylinder (¼mr² + 1/12 ml², ½mr²) are the
    closed forms evaluated in double precision: within the record's 1e-12 relative bound."""
    rec = run_case(scenario, "pybullet")
    assert rec["status"] == "ok" and rec["passed"], rec["checks"]


def test_capsule_inertia_is_its_bounding_box():
    """PyBullet's documented approximation: a capsule of radius r and cylinder length l gets the inertia of
    its bounding box 2r × 2r × (l + 2r): I_xx = m((2r)² + (l + 2r)²)/12, I_zz = m·2(2r)²/12.  Equal up
    to single-precision rounding (part of Bullet's path is float: ε₃₂ = 1.2e-7, a handful of operations,
    8ε₃₂ ≈ 1e-6 relative; measured 4e-8).  The record fails — the box is +21.4 %, +21.4 %, +39.2 % off the
    capsule's own moments for r = 0.2 m, l = 1 m: the real finding — and its notes give the engine's
    numbers and why."""
    rec = run_case("inertia_capsule", "pybullet")
    p = catalog.get("inertia_capsule").request().params
    m, r, length = p["mass"], p["radius"], p["length"]
    box = np.array([m * ((2 * r) ** 2 + (length + 2 * r) ** 2) / 12] * 2 + [m * 2 * (2 * r) ** 2 / 12])
    got = np.asarray(rec["values"]["inertia_diagonal"])
    assert np.all(np.abs(got - box) <= 8 * np.finfo(np.float32).eps * box)
    assert rec["status"] == "ok" and not rec["passed"]
    own = np.asarray(rec["truth"]["inertia_diagonal"])
    assert rec["metrics"]["inertia_rel_error_max"] == pytest.approx(
        np.abs(box - own).max() / own.max(), rel=1e-6
    )
    note = " ".join(rec["notes"])
    assert "bounding box" in note and f"{got[0]:.6g}" in note
    assert all(f"{x:+.1%}" in note for x in (got - own) / own)


# -- the 2D rigid body: the slides' scheme -------------------------------------------------------


@pytest.mark.parametrize("scenario", ["hovercraft_straight", "hovercraft_turn", "constant_torque_spin"])
def test_rigid_body_records_pass(scenario):
    """The records' checks: semi-implicit Euler's dt·|e₁| (variational equation) ×1.25 for the O(dt²)
    remainder; PyBullet steps that scheme, so it must pass."""
    rec = run_case(scenario, "pybullet", trajectories=False)
    assert rec["status"] == "ok" and rec["passed"], [c for c in rec["checks"] if not c["passed"]]


def test_rigid_body_is_the_slides_scheme_to_rounding():
    """Forces from the state before the step (engines via applyExternalForce in the body frame, drag and
    torque by the adapter), then v ← v + F/m dt, x ← x + v dt, ω ← ω + τ/I dt, Ω ← Ω + ω dt: PyBullet
    must equal the reference's hovercraft over the whole run to rounding (comparisons.theory.roundoff),
    after the y-up ↦ z-up mapping and the angle read back from the quaternion."""
    rec = run_case("hovercraft_turn", "pybullet")
    ref = run_case("hovercraft_turn", "reference")
    for key in ("position", "velocity", "angle", "angular_velocity"):
        a, b = np.asarray(rec["trajectory"][key]), np.asarray(ref["trajectory"][key])
        assert np.abs(a - b).max() <= theory.roundoff(rec["steps"], float(np.abs(b).max())), key


# -- the torque-free 3D body -------------------------------------------------------------------


@pytest.mark.parametrize("scenario", ["torque_free_stable", "torque_free_tumbling"])
def test_torque_free_records_pass(scenario):
    """ω against the Jacobi-elliptic solution within the first-order bound, and the energy drift within
    2|H|·|δω|/(2T) (models.rigid_body_3d.torque_free); the flip happens (tumbling)."""
    rec = run_case(scenario, "pybullet", trajectories=False)
    assert rec["status"] == "ok" and rec["passed"], rec["checks"]
    if scenario == "torque_free_tumbling":
        assert len(rec["values"]["flip_times"]) == len(rec["truth"]["flip_times"]) >= 3


def test_stable_spin_is_the_slides_scheme_to_rounding():
    """ω ← ω + dt·I⁻¹(Iω × ω), then the orientation by the new ω: PyBullet's base equals the reference's
    RigidBody3D on the stable spin to rounding (ω_body read back through Rᵀ, quaternions (w, x, y, z))."""
    rec = run_case("torque_free_stable", "pybullet")
    ref = run_case("torque_free_stable", "reference")
    for key in ("omega_body", "quaternion"):
        a, b = np.asarray(rec["trajectory"][key]), np.asarray(ref["trajectory"][key])
        assert np.abs(a - b).max() <= theory.roundoff(rec["steps"], float(np.abs(b).max())), key


def _leading_energy_drift(req) -> float:
    """D₁ with relative energy drift = D₁·dt + O(dt²) for explicit Euler on ω, from the exact solution.

    E(ω + dt·α) − E(ω) = dt·ωᵀIα + ½dt²·αᵀIα and ωᵀIα = ωᵀ(Iω × ω) = 0, so each step adds exactly
    ½dt²·αᵀIα ≥ 0; summed over the run, ΔE/E₀ = (dt/2E₀)∫₀ᵀ αᵀIα dt + O(dt²), α = I⁻¹(Iω × ω) on the
    Jacobi-elliptic ω(t) (Simpson on 200 001 points: quadrature error far below the O(dt²) term)."""
    I = np.asarray(req.params["inertia_diagonal"], dtype=float)
    sol = elliptic.solve(I, req.params["omega0"])
    t = np.linspace(0.0, req.duration, 200_001)
    w = sol.omega(t)
    alpha = np.cross(I * w, w) / I
    return 0.5 * simpson(np.sum(I * alpha * alpha, axis=1), x=t) / sol.energy


@pytest.mark.parametrize("scenario", ["torque_free_stable", "torque_free_tumbling"])
def test_energy_drift_is_first_order_and_the_theorys(scenario):
    """The energy never decreases (each step adds ½dt²·αᵀIα ≥ 0, above) and the drift is D₁·dt(1 + δ(dt))
    with D₁ from the exact solution and δ(dt) = c·dt + c′dt²: halving dt halves δ, δ(dt/2)/δ(dt) =
    ½(1 + c′dt/2c)/(1 + c′dt/c) ∈ [0.4, 0.6] while |c′dt/c| ≤ 0.25 (the theory's 25 % allowance for the
    next order).  Measured: δ = 1.9 %, 0.93 %, 0.46 % (tumbling), 15 %, 7.2 %, 3.5 % (stable) at dt = 1e-3,
    5e-4, 2.5e-4; the drift itself halves with dt.  The world angular momentum's drift halves too."""
    deltas, h_drift = [], []
    for dt in (1e-3, 5e-4, 2.5e-4):
        req, res = _run(scenario, dt=dt)
        I = np.asarray(req.params["inertia_diagonal"], dtype=float)
        w = np.asarray(res.trajectory["omega_body"])
        energy = 0.5 * np.sum(I * w * w, axis=1)
        assert np.all(np.diff(energy) >= -theory.roundoff(req.steps, float(energy[0])))
        inv = rotation_invariants(res.trajectory, I)
        assert inv["kinetic_energy_drift"] == pytest.approx((energy[-1] - energy[0]) / energy[0])
        deltas.append(inv["kinetic_energy_drift"] / (_leading_energy_drift(req) * dt) - 1)
        h_drift.append(inv["angular_momentum_drift"])
    for coarse, fine in zip(deltas[:-1], deltas[1:]):
        assert 0.4 <= fine / coarse <= 0.6, deltas
    ratios = [a / b for a, b in zip(h_drift[:-1], h_drift[1:])]
    assert 0.4 <= (ratios[1] - 2) / (ratios[0] - 2) <= 0.6, ratios
