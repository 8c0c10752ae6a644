"""MuJoCo cells: each asserts what theory predicts for that integrator, with the tolerance derived where
it is used.  Engine settings and the restitution mapping are described in ``adapters/mujoco_adapter.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

mujoco = pytest.importorskip("mujoco")

from adapters import mujoco_adapter as ma  # noqa: E402
from comparisons import elliptic, theory  # noqa: E402
from models.rigid_body_2d import rigid2d_closed  # noqa: E402
from pbm import scenario as catalog  # noqa: E402
from pbm.errors import PbmError  # noqa: E402
from pbm.registry import get as get_engine  # noqa: E402
from comparisons.run import run_case  # noqa: E402
from engine_support import check_cell  # noqa: E402

pytestmark = pytest.mark.engine

FIRST_ORDER = ["mujoco", "mujoco:implicit", "mujoco:implicitfast"]
ALL = [*FIRST_ORDER, "mujoco:rk4"]


def _run(scenario: str, engine: str, dt: float | None = None, duration: float | None = None,
         overrides: dict | None = None):
    """(request, result) straight from the adapter, without evaluating a truth."""
    req = catalog.get(scenario).request(dt=dt, duration=duration, overrides=overrides)
    return req, get_engine(engine).run(req)


# -- what MuJoCo can and cannot run ------------------------------------------------------------

#: the shapes MuJoCo refuses (docs/engines/mujoco.md), each with a word its reason must contain
REFUSED_SHAPES = {"rod": "no thin rod", "disc": "planar laminae", "ring": "planar laminae", "rectangle": "planar laminae"}


@pytest.mark.parametrize("scenario", sorted(catalog.catalog()))
def test_each_cell_runs_or_says_why(scenario):
    """tests/engine_support.py: refused in one line (the formula models by their spec's note, the shapes
    above), or it runs; every variant supports exactly what the plain engine does."""
    check_cell(get_engine("mujoco"), scenario, by_shape=REFUSED_SHAPES)
    sc = catalog.get(scenario)
    for label in ALL:
        impl = get_engine(label)
        assert impl.label == label
        assert (impl.supports(sc.model, scenario) is None) == (get_engine("mujoco").supports(sc.model, scenario)
                                                               is None), label


def test_version_and_settings_changed_from_defaults_are_recorded():
    _, res = _run("free_fall", "mujoco:rk4")
    assert res.engine == "mujoco:rk4" and res.engine_version == f"mujoco {mujoco.__version__}"
    assert res.config["option.timestep"].value == 1e-3 and res.config["option.timestep"].default == 0.002
    assert res.config["option.integrator"].value == "RK4"
    assert res.config["option.gravity"].value == [0.0, 0.0, -9.8]  # y-up (0, −9.8, 0) ↦ z-up
    assert res.config["flag.contact"].value == "disable"
    assert res.steps == 1000 and res.wall_s > 0
    _, euler2d = _run("hovercraft_straight", "mujoco", duration=0.1)
    assert euler2d.config["flag.eulerdamp"].value == "disable"
    _, implicit2d = _run("hovercraft_straight", "mujoco:implicit", duration=0.1)
    assert "flag.eulerdamp" not in implicit2d.config
    assert any("implicitly" in n for n in implicit2d.notes)


def test_two_fresh_runs_are_bitwise_equal():
    a = _run("hovercraft_turn", "mujoco", duration=1.0)[1]
    b = _run("hovercraft_turn", "mujoco", duration=1.0)[1]
    assert a.values == b.values


@pytest.mark.parametrize("scenario", ["bouncing_ball", "hovercraft_turn", "torque_free_tumbling"])
def test_warm_up_changes_no_number(scenario, monkeypatch):
    """The warm-up steps the run's own MjData, then mj_resetData and the initial state put it back: the
    timed run must be bitwise the run without a warm-up (contact warm starts included)."""
    warm = _run(scenario, "mujoco", duration=1.0)[1]
    monkeypatch.setattr(ma, "WARM_UP_STEPS", 0)
    cold = _run(scenario, "mujoco", duration=1.0)[1]
    assert warm.values == cold.values and warm.trajectory == cold.trajectory


def test_bad_schedule_is_a_one_line_input_error():
    bad = [{"start": 0.0, "end": 1.0, "engines": ["WARP_DRIVE"]}]
    with pytest.raises(PbmError, match="unknown hovercraft thruster 'WARP_DRIVE'"):
        run_case("hovercraft_straight", "mujoco", overrides={"schedule": bad}, duration=0.1)


def test_a_diverging_run_keeps_its_numbers_and_says_so(tmp_path, monkeypatch):
    """k·dt/m = 5 > 2: explicit drag multiplies the velocity error by 1 − 5 = −4 per step and the run
    diverges; with autoreset off MuJoCo keeps the diverged state (no silent restart from t = 0), its
    warnings become notes, and nothing is written to MUJOCO_LOG.TXT in the working directory."""
    monkeypatch.chdir(tmp_path)
    rec = run_case("hovercraft_straight", "mujoco", dt=0.05, duration=2.0, overrides={"kd": 100.0},
                   trajectories=False)
    assert any(n.startswith("MuJoCo warned: Nan, Inf or huge value") for n in rec["notes"]), rec["notes"]
    assert rec["status"] == "failed" or abs(rec["values"]["final_velocity"][1]) > 1e10
    assert rec["config"]["flag.autoreset"]["value"] == "disable"
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


# -- free fall: the signature of each integrator ----------------------------------------------

@pytest.mark.parametrize("engine", FIRST_ORDER)
@pytest.mark.parametrize("scenario", ["free_fall", "projectile"])
def test_first_order_free_fall_is_half_g_t_dt_below_the_parabola(engine, scenario):
    """Semi-implicit Euler on constant g: v_n = v₀ + g t_n exactly and x_n = x₀ + v₀t + ½gt² + ½g·t·dt
    (Σ_{k≤n} k = n(n+1)/2), i.e. ½|g|·t·dt *below* the parabola for g pointing down.  The implicit
    variants add −dt·∂f/∂v to the mass matrix, and ∂f/∂v = 0 here, so the same.  The bound is rounding
    only: 4ε per operation per step on the largest magnitude (comparisons.theory.roundoff)."""
    req, res = _run(scenario, engine)
    p, T, dt = req.params, req.duration, req.dt
    g = np.asarray(p["g"])
    exact = np.asarray(p["x0"]) + np.asarray(p["v0"]) * T + 0.5 * g * T * T
    err = np.asarray(res.values["final_position"]) - exact
    scale = float(np.abs(exact).max() + np.abs(np.asarray(p["v0"]) + g * T).max())
    assert np.all(np.abs(err - 0.5 * g * T * dt) <= theory.roundoff(req.steps, scale))
    assert err[1] < 0  # below the parabola
    v_exact = np.asarray(p["v0"]) + g * T
    v_err = np.asarray(res.values["final_velocity"]) - v_exact
    assert np.all(np.abs(v_err) <= theory.roundoff(req.steps, scale))


def test_rk4_is_exact_on_constant_acceleration():
    """RK4 integrates polynomials of degree ≤ 4 exactly and the parabola has degree 2: the error is
    rounding, ≤ 4ε·steps·scale (comparisons.theory.roundoff)."""
    for scenario in ("free_fall", "projectile"):
        rec = run_case(scenario, "mujoco:rk4")
        truth = rec["truth"]
        scale = float(np.abs(truth["final_position"]).max() + np.abs(truth["final_velocity"]).max())
        assert rec["metrics"]["position_error_max"] <= theory.roundoff(rec["steps"], scale)
        assert rec["metrics"]["velocity_error_max"] <= theory.roundoff(rec["steps"], scale)


def test_explosion_every_particle_is_the_slides_scheme():
    """n free bodies of the explosion: every particle ½|g|·T·dt below its own parabola (the record's
    check), and each equal to the reference's semi-implicit Euler to rounding."""
    rec = run_case("particle_explosion", "mujoco", overrides={"n": 50})
    assert rec["status"] == "ok" and rec["passed"]
    ref = run_case("particle_explosion", "reference:semi_implicit", overrides={"n": 50})  # the stepped scheme
    diff = np.abs(np.asarray(rec["values"]["final_positions"]) - np.asarray(ref["values"]["final_positions"]))
    assert diff.max() <= theory.roundoff(rec["steps"], 10.0)


@pytest.mark.parametrize("engine", ALL)
def test_explosion_runs_on_every_variant_at_1000_bodies(engine):
    """The arena MuJoCo gets (4 KiB per body) must hold each integrator's workspace at n = 1000: the
    implicit ones need 1.7 KiB per body for their velocity derivatives.  Ten steps suffice to use it."""
    rec = run_case("particle_explosion", engine, duration=0.01)
    assert rec["status"] == "ok" and rec["passed"], rec.get("reason")


# -- the hovercraft: first order, and RK4 fourth order ----------------------------------------

@pytest.mark.parametrize("engine", ALL)
@pytest.mark.parametrize("scenario", ["hovercraft_straight", "hovercraft_turn", "constant_torque_spin"])
def test_hovercraft_records_pass(scenario, engine):
    """The records' checks: bounds from the variational equation of semi-implicit Euler
    (comparisons.theory) ×1.25 for the O(dt²) remainder; RK4 is far inside them."""
    rec = run_case(scenario, engine, trajectories=False)
    assert rec["status"] == "ok"
    failed = [c for c in rec["checks"] if not c["passed"]]
    assert rec["passed"], failed


def test_euler_is_the_slides_scheme_to_rounding():
    """With drag as explicit joint damping (eulerdamp off) and the engines as body-frame motors, MuJoCo's
    Euler step is the slides' v ← v + dt(F − k v)/m, x ← x + dt v (and the same for ω, Ω), evaluated at
    the same state: it must equal the reference to rounding (4ε per operation per step)."""
    rec = run_case("hovercraft_turn", "mujoco")
    ref = run_case("hovercraft_turn", "reference")
    for key in ("position", "velocity", "angle", "angular_velocity"):
        a, b = np.asarray(rec["trajectory"][key]), np.asarray(ref["trajectory"][key])
        assert np.abs(a - b).max() <= theory.roundoff(rec["steps"], float(np.abs(b).max())), key


#: ‖J‖∞ of the hovercraft ODE (x, y, Ω, vx, vy, ω): rows v̇ have |∂(R(Ω)Σf)/∂Ω|/m ≤ 2 N/kg (two 1 N
#: engines at most) plus k/m = 0.5; the ω̇ row k/I = 0.5; the ẋ rows 1.  So ‖J‖∞ ≤ 2.5 s⁻¹.
HOVERCRAFT_J = 2.5


@pytest.mark.parametrize("engine", FIRST_ORDER)
def test_first_order_convergence_on_the_turn(engine):
    """Global error e(dt) = dt·e₁ (1 + ρ(dt)).  comparisons.theory allows |ρ| ≤ 0.25 at dt·‖J‖ = 0.01
    and ρ grows linearly with dt·‖J‖, so |ρ| ≤ 25·dt·‖J‖; the halving ratio e(dt)/e(dt/2) then lies in
    2(1 − ρ)/(1 + ρ) … 2(1 + ρ)/(1 − ρ) with ρ taken at the larger dt."""
    errs = {}
    for dt in (2e-3, 1e-3, 5e-4):
        rec = run_case("hovercraft_turn", engine, dt=dt, trajectories=False)
        errs[dt] = rec["metrics"]["position_error_final"]
    for coarse, fine in ((2e-3, 1e-3), (1e-3, 5e-4)):
        rho = 25 * coarse * HOVERCRAFT_J
        ratio = errs[coarse] / errs[fine]
        assert 2 * (1 - rho) / (1 + rho) <= ratio <= 2 * (1 + rho) / (1 - rho), (coarse, ratio)


def _rk4_linear_drag(params: dict, dt: float, steps: int) -> np.ndarray:
    """The classic RK4 recursion on the straight run y'' = (F − k y')/m, state (y, u):
    z' = A z + b, one step z ← z + (k₁ + 2k₂ + 2k₃ + k₄)·dt/6 — written out, independent of MuJoCo."""
    m, k = params["mass"], params["kd"]
    A = np.array([[0.0, 1.0], [0.0, -k / m]])
    b = np.array([0.0, 2.0 / m])  # both rear thrusters: 2 N along +y
    z = np.array([params["x0"][1], params["v0"][1]], dtype=float)
    for _ in range(steps):
        k1 = A @ z + b
        k2 = A @ (z + 0.5 * dt * k1) + b
        k3 = A @ (z + 0.5 * dt * k2) + b
        k4 = A @ (z + dt * k3) + b
        z = z + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return z


def test_rk4_is_the_classic_recursion_to_rounding():
    req, res = _run("hovercraft_straight", "mujoco:rk4", dt=0.1)
    y, u = _rk4_linear_drag(req.params, req.dt, req.steps)
    scale = abs(y) + abs(u)
    assert abs(res.values["final_position"][1] - y) <= theory.roundoff(req.steps, scale)
    assert abs(res.values["final_velocity"][1] - u) <= theory.roundoff(req.steps, scale)
    assert res.values["final_position"][0] == 0.0 and res.values["final_angle"] == 0.0


def test_rk4_fourth_order_on_the_straight_run():
    """RK4 on u' = (F − k u)/m multiplies u − F/k by R(z) = 1 + z + z²/2 + z³/6 + z⁴/24 per step,
    z = −λ dt, λ = k/m, against e^z: R(z) = e^z(1 − z⁵/120·(1 − 5z/6 + O(z²))), so the error after a
    fixed time is ∝ dt⁴(1 + (5/6)λ dt + O(dt²)) and halving dt divides it by 16(1 + (5/12)λ dt), up to
    an O((λ dt)²) remainder, allowed as 16(λ dt)² (coefficient ≤ 1).  The position inherits the same
    factor.  At dt = 1e-3 the error is at the rounding floor instead."""
    lam = 0.5  # k/m of the scenario
    errs = {dt: run_case("hovercraft_straight", "mujoco:rk4", dt=dt, trajectories=False)["metrics"]
            for dt in (0.2, 0.1, 0.05)}
    for coarse, fine in ((0.2, 0.1), (0.1, 0.05)):
        predicted = 16 * (1 + 5 / 12 * lam * coarse)
        for key in ("position_error_final", "velocity_error_final"):
            ratio = errs[coarse][key] / errs[fine][key]
            assert abs(ratio - predicted) <= 16 * (lam * coarse) ** 2, (coarse, key, ratio)
    floor = run_case("hovercraft_straight", "mujoco:rk4", trajectories=False)
    scale = float(np.abs(rigid2d_closed(catalog.get("hovercraft_straight").request().params,
                                        np.array([10.0]))).max())
    assert floor["metrics"]["position_error_final"] <= theory.roundoff(floor["steps"], scale)


# -- torque-free rotation: energy drift of the order the integrator implies -------------------

TORQUE_FREE_T = 5.0  # s: long enough for a flip in the tumbling case, short enough to stay fast


@pytest.fixture(scope="module")
def torque_free_theory():
    """Per scenario: (I, ω₀, ω(T) exact, the first-order energy-drift coefficient D).

    Explicit Euler on Euler's equations has global error dt·e₁(t) + O(dt²) in ω, e₁ from the variational
    equation (comparisons.theory, velocity_only); T = ½ωᵀIω changes by δT = (Iω)·δω, so the relative
    drift at T is dt·D with D = (Iω(T))·e₁(T)/T₀.  Backward (and linearly implicit) Euler has the
    opposite local error, +½ω̈ dt², so its drift is −dt·D.
    """
    out = {}
    for name in ("torque_free_stable", "torque_free_tumbling"):
        req = catalog.get(name).request(duration=TORQUE_FREE_T)
        inertia = np.asarray(req.params["inertia_diagonal"])
        w0 = np.asarray(req.params["omega0"], dtype=float)

        def f(_t, w, m=inertia):  # Euler's equations, principal moments m
            return np.array([(m[1] - m[2]) * w[1] * w[2] / m[0], (m[2] - m[0]) * w[2] * w[0] / m[1],
                             (m[0] - m[1]) * w[0] * w[1] / m[2]])

        t = np.array([0.0, TORQUE_FREE_T])
        e1 = theory.leading_error(f, w0, t, n_pos=0, velocity_only=True)
        wT = elliptic.solve(inertia, w0).omega(t)[-1]
        energy0 = 0.5 * float(np.sum(inertia * w0**2))
        out[name] = (inertia, w0, float((inertia * wT) @ e1[-1] / energy0))
    return out


def _energy_drift(inertia: np.ndarray, res) -> float:
    w = np.asarray(res.trajectory["omega_body"])
    energy = 0.5 * np.sum(inertia * w**2, axis=1)
    return float((energy[-1] - energy[0]) / energy[0])


@pytest.mark.parametrize("scenario", ["torque_free_stable", "torque_free_tumbling"])
@pytest.mark.parametrize("engine, sign", [("mujoco", +1), ("mujoco:implicit", -1),
                                          ("mujoco:implicitfast", -1)])
def test_first_order_energy_drift_is_predicted_and_halves_with_dt(torque_free_theory, scenario, engine, sign):
    """Euler (explicit on ω) gains energy, the implicit variants lose it, each by dt·D within the
    ×1.25 remainder allowance of comparisons.theory, at dt = 1e-3 and 5e-4 (so the drift halves)."""
    inertia, _, D = torque_free_theory[scenario]
    for dt in (1e-3, 5e-4):
        _, res = _run(scenario, engine, dt=dt, duration=TORQUE_FREE_T)
        drift = _energy_drift(inertia, res)
        predicted = sign * D * dt
        allowed = (theory.REMAINDER_ALLOWANCE - 1) * abs(predicted)
        assert abs(drift - predicted) <= allowed, (dt, drift, predicted)


@pytest.mark.parametrize("scenario", ["torque_free_stable", "torque_free_tumbling"])
def test_rk4_conserves_energy_and_world_momentum(torque_free_theory, scenario):
    """A fourth-order method's error per unit time is O(ω(ω dt)⁴); over T the relative drift is
    ≤ (|ω|dt)⁴·|ω|T with an O(1) constant (1/120 for the linear test equation), plus rounding.
    Conserving H = R(q)·I·ω in the world frame also shows that qvel[3:6] is the body-frame ω."""
    inertia, w0, _ = torque_free_theory[scenario]
    req, res = _run(scenario, "mujoco:rk4", duration=TORQUE_FREE_T)
    w = float(np.linalg.norm(w0))
    bound = (w * req.dt) ** 4 * w * TORQUE_FREE_T + theory.roundoff(req.steps, 1.0)
    assert abs(_energy_drift(inertia, res)) <= bound
    from models.rigid_body_3d import rotation_invariants

    inv = rotation_invariants(res.trajectory, inertia)
    assert inv["angular_momentum_drift"] <= bound
    q = np.asarray(res.trajectory["quaternion"])
    # MuJoCo normalizes q every step (a norm and 4 divisions) and we take its norm again (4 squares, 3 sums,
    # a root): at most 16 roundings of ε/2 each, 8ε.
    assert np.abs(np.linalg.norm(q, axis=1) - 1).max() <= 8 * np.finfo(float).eps


@pytest.mark.parametrize("engine", ALL)
def test_torque_free_records_pass(engine):
    rec = run_case("torque_free_tumbling", engine, trajectories=False)
    assert rec["status"] == "ok" and rec["passed"], [c for c in rec["checks"] if not c["passed"]]


# -- inertia from geometry ---------------------------------------------------------------------

@pytest.mark.parametrize("scenario", ["inertia_sphere", "inertia_shell", "inertia_box", "inertia_cylinder",
                                      "inertia_capsule"])
def test_inertia_exact_for_primitives(scenario):
    """MuJoCo's primitive inertias are closed forms: a few ulps from the textbook (the truth's 1e-12)."""
    rec = run_case(scenario, "mujoco")
    assert rec["status"] == "ok" and rec["passed"], rec["metrics"]
    assert any("body_iquat" in n for n in rec["notes"])


# -- the bouncing ball: restitution through solref --------------------------------------------

def _clamped_oscillator_restitution(zeta: float) -> float:
    """Independent check of the closed form: integrate r̈ = max(0, −r − 2ζṙ) (ω = 1) from r = 0,
    ṙ = −1 with scipy until r = 0 again; the speed then is e."""
    def f(_t, y):
        return [y[1], max(0.0, -y[0] - 2 * zeta * y[1])]

    def back(_t, y):
        return y[0]

    back.terminal, back.direction = True, 1
    sol = solve_ivp(f, (0, 200), [0.0, -1.0], events=back, rtol=1e-11, atol=1e-13, max_step=0.01)
    return float(sol.y_events[0][0][1])


@pytest.mark.parametrize("zeta", [0.0342652, 0.3, 0.9, 1.5, 4.0])
def test_unilateral_restitution_closed_form(zeta):
    assert ma.unilateral_restitution(zeta) == pytest.approx(_clamped_oscillator_restitution(zeta), abs=1e-8)


@pytest.mark.parametrize("e", [0.05, 0.5, 0.9, 0.99])
def test_damping_ratio_inverts_the_restitution(e):
    assert ma.unilateral_restitution(ma.damping_ratio_for(e)) == pytest.approx(e, rel=1e-12)


def test_linear_formula_overshoots_because_the_force_cannot_pull():
    z_lin = ma.linear_damping_ratio(0.9)
    assert z_lin == pytest.approx(0.0335184, abs=1e-7)
    assert ma.unilateral_restitution(z_lin) == pytest.approx(0.902026, abs=1e-6)
    assert ma.damping_ratio_for(0.9) == pytest.approx(0.0342652, abs=1e-7)


def test_restitution_zero_is_refused_with_the_reason():
    rec = run_case("bouncing_ball", "mujoco", overrides={"restitution": 0.0})
    assert rec["status"] == "unsupported" and "infinite damping" in rec["reason"]


def _contact_energy_error(dt: float, omega_dt: float, e: float, phase: float, v: float = 4.0) -> float:
    """One contact without gravity (flight exact): E_out/(e²E_in) − 1 for an entry at phase ``phase``
    of a step (the ball starts (10 + phase)·v·dt above the ground)."""
    zeta = ma.damping_ratio_for(e)
    omega = omega_dt / dt
    xml = (f'<mujoco><option timestep="{dt!r}" gravity="0 0 0"/><default><geom condim="1" solref='
           f'"{1 / (zeta * omega)!r} {zeta!r}" solimp="0.99 0.99 0.001"/></default><worldbody>'
           '<geom type="plane" size="0 0 1"/><body><freejoint/><geom type="sphere" size="0.05" mass="1"/>'
           "</body></worldbody></mujoco>")
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    data.qpos[2] = 0.05 + (10 + phase) * v * dt
    data.qvel[2] = -v
    for _ in range(10 * round(math.pi / omega_dt) + 40):
        mujoco.mj_step(model, data)
        if data.qvel[2] > 0 and data.qpos[2] > 0.05:
            break
    return (data.qvel[2] / v) ** 2 / e**2 - 1


@pytest.mark.parametrize("omega_dt", [0.03, 0.1, 0.3])
def test_one_contact_energy_error_is_within_the_discretisation_bound(omega_dt):
    """Per contact, relative to e²E: entry up to v·dt deep gains ≤ (ω dt)² of spring energy, and the
    damping acting a whole number of steps is off by ≤ ±2ζω·dt.  Gravity off isolates the contact."""
    e = 0.9
    bound = omega_dt**2 + 2 * ma.damping_ratio_for(e) * omega_dt
    errs = [_contact_energy_error(1e-3, omega_dt, e, ph) for ph in np.linspace(0.05, 0.95, 7)]
    assert max(abs(x) for x in errs) <= bound, errs


def apex_bounds(dt: float, params: dict, n: int) -> list[tuple[float, float]]:
    """(low, high) bounds on the relative error of the first n apex heights of MuJoCo Euler.

    With v₁ the first impact speed and v_j = e^j v₁ the j-th rebound speed (ω = √(C/dt), ζ the
    adapter's damping ratio), apex k's relative error is the sum of

    - flights (signed, exact to first order): semi-implicit Euler under constant g keeps
      ½v² + gy = E₀ − ½g²·dt·t along a flight of duration t, a relative −g·dt/v per half flight at
      speed v: F_k = g·dt·(1/v₁ + 2Σ_{j<k} 1/v_j + 1/v_k);
    - per contact j ≤ k: entry up to v_j·dt deep, +(ω dt)² at most; damping on a whole number of steps,
      ±2ζω·dt; the force vanishing at r* = −2ζv_j/ω, below the ground, with the last |r*| climbed under
      full gravity, −4ζg/(ωv_j) at most; the entry and exit heights within v_j·dt of the ground,
      +2g·dt/v_j at most in ½v² + gy.
    """
    g = abs(float(params["g"][1]))
    e = float(params["restitution"])
    v1 = math.sqrt(float(params["v0"][1]) ** 2 + 2 * g * float(params["x0"][1]))
    zeta = ma.damping_ratio_for(e)
    omega = math.sqrt(ma.CONTACT_STIFFNESS_C / dt)
    out = []
    for k in range(1, n + 1):
        vs = [e**j * v1 for j in range(1, k + 1)]
        flights = g * dt * (1 / v1 + 2 * sum(1 / v for v in vs[:-1]) + 1 / vs[-1])
        step = 2 * zeta * omega * dt + (omega * dt) ** 2
        low = -flights - sum(step + 4 * zeta * g / (omega * v) for v in vs)
        high = -flights + sum(step + 2 * g * dt / v for v in vs)
        out.append((low, high))
    return out


@pytest.mark.parametrize("dt", [1e-3, 1e-4])
def test_apex_heights_within_the_solref_bound(dt):
    rec = run_case("bouncing_ball", "mujoco", dt=dt, trajectories=False)
    got, want = np.asarray(rec["values"]["apex_heights"]), np.asarray(rec["truth"]["apex_heights"])
    assert len(got) == len(want) == 5
    rel = (got - want) / want
    bounds = apex_bounds(dt, catalog.get("bouncing_ball").request(dt=dt).params, len(want))
    for k, (r, (lo, hi)) in enumerate(zip(rel, bounds), start=1):
        assert lo <= r <= hi, (k, r, lo, hi)
    assert any(c["metric"] == "apex_height_error_max" and c["passed"] for c in rec["checks"])


@pytest.mark.parametrize("dt", [1e-3, 1e-4])
def test_impacts_are_late_by_the_contact_durations(dt):
    """Soft contact: each contact lasts t* (the adapter's contact_duration) and the velocity turns
    positive t_rev = atan2(s, ζ)/(ω s) after first touch, so the n-th recorded impact is at
    tₙ + (n − 1)t* + t_rev.  Allowed: 2n·dt for finding impacts on the step grid, one step
    per flight (a semi-implicit Euler flight from the ground lands one step early), and each earlier
    flight's T_j·½|δE/E| from the apex bound (flight time ∝ rebound speed)."""
    req = catalog.get("bouncing_ball").request(dt=dt)
    rec = run_case("bouncing_ball", "mujoco", dt=dt, trajectories=False)
    e, g = 0.9, 9.8
    v1 = math.sqrt(2 * g * 1.0)
    zeta, omega = ma.damping_ratio_for(e), math.sqrt(ma.CONTACT_STIFFNESS_C / dt)
    s = math.sqrt(1 - zeta * zeta)
    t_star, t_rev = ma.contact_duration(zeta, omega), math.atan2(s, zeta) / (omega * s)
    got, true = rec["values"]["impact_times"], rec["truth"]["impact_times"]
    bounds = apex_bounds(dt, req.params, len(true))
    for n, (t_got, t_true) in enumerate(zip(got, true), start=1):
        flights = sum(2 * e**j * v1 / g * 0.5 * max(abs(b) for b in bounds[j - 1]) for j in range(1, n))
        assert abs(t_got - (t_true + (n - 1) * t_star + t_rev)) <= 3 * n * dt + flights, n


@pytest.mark.xfail(strict=True, reason="finding: MuJoCo's soft contact lasts t* = 30.7 ms per bounce at"
                                       " dt = 1e-3 (ω = 100 rad/s), so impacts run late:"
                                       " impact_time_error_max = 0.138 s"
                                       " against the rigid-contact bound n(n+1)·dt = 0.030 s")
def test_impact_times_meet_the_rigid_contact_bound():
    rec = run_case("bouncing_ball", "mujoco", trajectories=False)
    assert all(c["passed"] for c in rec["checks"] if c["metric"] == "impact_time_error_max")


@pytest.mark.slow
@pytest.mark.parametrize("engine", ALL)
def test_every_cell_answers(engine):
    """Every catalog scenario on every variant answers: a record with status ok, or unsupported with the
    reason, or — for a run that diverges (the hard cases) — failed on non-finite values with MuJoCo's own
    warning in the notes (slow: ~120 cells)."""
    for name in catalog.catalog():
        rec = run_case(name, engine, trajectories=False)
        if rec["status"] == "failed":
            assert rec["reason"] == "non-finite values in the result", (name, rec["reason"])
            assert any(n.startswith("MuJoCo warned") for n in rec["notes"]), name
        else:
            assert rec["status"] in ("ok", "unsupported"), (name, rec.get("reason"))
            assert rec["status"] == "ok" or rec["reason"]
