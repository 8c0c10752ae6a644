"""Every analytic truth is itself checked against an independent computation."""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from comparisons import elliptic, theory
from comparisons.evaluate import compute_truth
from comparisons.run import run_case
from models import inertia, rigid_body_2d, rigid_body_3d
from pbm import registry
from pbm import scenario as catalog
from pbm.errors import ScenarioError
from reference_impl import inertia as reference_inertia


def euler_rhs(t, w, I):
    return np.array([(I[1] - I[2]) * w[1] * w[2] / I[0], (I[2] - I[0]) * w[2] * w[0] / I[1],
                     (I[0] - I[1]) * w[0] * w[1] / I[2]])


@pytest.mark.parametrize("I, w0", [
    ((0.8083, 0.6833, 0.1417), (4.0, 0.1, 0.1)),  # major axis
    ((0.8083, 0.6833, 0.1417), (0.01, 4.0, 0.01)),  # near the middle axis
    ((1.0, 2.0, 3.0), (0.1, 1.0, 0.2)),
    ((3.0, 1.0, 2.0), (-0.3, 0.5, -2.0)),  # unsorted axes, negative components
    ((1.0, 2.0, 3.0), (1.0, -0.2, -0.1)),  # circling the minor axis
])
def test_elliptic_solution_matches_a_tight_ode_solve_and_conserves(I, w0):
    I = np.array(I)
    sol = elliptic.solve(I, w0)
    t = np.linspace(0, 20, 201)
    ode = solve_ivp(euler_rhs, (0, 20), w0, args=(I,), method="DOP853", rtol=1e-12, atol=1e-12, t_eval=t)
    w = sol.omega(t)
    # DOP853 at rtol 1e-12 over 20 s: global error ~1e-10 relative; near the separatrix the
    # sensitivity grows like the flip's exponential rate, so allow 1e-7 of |ω|.
    assert np.abs(w - ode.y.T).max() <= 1e-7 * np.abs(w0).max()
    energy = 0.5 * np.sum(I * w**2, axis=1)
    momentum = np.sqrt(np.sum((I * w) ** 2, axis=1))
    assert np.abs(energy / sol.energy - 1).max() < 1e-12
    assert np.abs(momentum / sol.momentum - 1).max() < 1e-12


def test_flip_times_are_sign_changes_of_the_middle_axis():
    I = np.array([0.8083, 0.6833, 0.1417])
    sol = elliptic.solve(I, [0.01, 4.0, 0.01])
    flips = sol.flip_times(20.0)
    assert len(flips) >= 3
    for tf in flips:
        before, after = sol.omega([tf - 1e-3, tf + 1e-3])[:, 1]
        assert before * after < 0
    assert np.diff(flips) == pytest.approx(np.full(len(flips) - 1, sol.period() / 2), rel=1e-9)


def test_steady_spins_and_symmetric_bodies_are_refused():
    with pytest.raises(ValueError, match="steady spin"):
        elliptic.solve([1.0, 2.0, 3.0], [0.0, 1.0, 0.0])
    with pytest.raises(ValueError, match="distinct"):
        elliptic.solve([1.0, 1.0, 3.0], [0.1, 1.0, 0.0])


def test_the_separatrix_itself_is_the_hyperbolic_solution():
    """I = (1, 5, 9), ω₀ = (3, 1, 1): D_b = 1·(1 − 5)·9 + 9·(9 − 5)·1 = 0 exactly (m = 1), and ω_b = B tanh,
    ω_a, ω_c ∝ sech: the body creeps towards the middle axis and never reaches it.  Against DOP853 (4 s, rtol
    1e-12: the approach is stable in forward time), with the invariants exact."""
    I, w0 = np.array([1.0, 5.0, 9.0]), np.array([3.0, 1.0, 1.0])
    sol = elliptic.solve(I, w0)
    assert sol.kprime == 0 and sol.K == math.inf and len(sol.flip_times(4.0)) == 0
    t = np.linspace(0, 4, 41)
    ode = solve_ivp(euler_rhs, (0, 4), w0, args=(I,), method="DOP853", rtol=1e-12, atol=1e-14, t_eval=t).y.T
    np.testing.assert_allclose(sol.omega(t), ode, rtol=0, atol=1e-9)
    w = sol.omega(t)
    assert np.abs(np.sum(I * w * w, axis=1) / np.sum(I * w0 * w0) - 1).max() < 1e-13
    assert w[-1, 1] == pytest.approx(math.sqrt(float(-elliptic.excesses(I, w0)[2]) / (5 * 4)), rel=1e-3)


def test_rigid2d_ode_truth_matches_the_closed_form():
    """The tight ODE solution (used where no closed form exists) against the closed form on the
    scenarios that have one: agreement to 1e-9 of the motion's size."""
    for name in ("hovercraft_straight", "constant_torque_spin"):
        req = catalog.get(name).request()
        t = req.sample_times()
        closed = rigid_body_2d.rigid2d_closed(req.params, t)
        ode = rigid_body_2d.rigid2d_ode(req.params, t)
        assert np.abs(closed - ode).max() <= 1e-9 * max(1.0, np.abs(closed).max())


def test_closed_form_refuses_a_turning_schedule():
    req = catalog.get("hovercraft_turn").request()
    with pytest.raises(ValueError, match="no closed form"):
        rigid_body_2d.rigid2d_closed(req.params, req.sample_times())


def test_closed_form_truth_falls_back_to_the_ode_where_its_assumptions_fail():
    """Asked for the closed form on a turning schedule, the model answers with its general truth (the
    tight ODE solution) and says so; where the assumptions hold, the closed form is used."""
    req = catalog.get("hovercraft_turn").request()
    assert rigid_body_2d.closed_form_why_not(req.params, req.duration) is not None
    tr = compute_truth("rigid2d_closed_form", req)
    assert "rigid2d_closed_form does not apply here" in tr.notes[0] and "rigid2d_ode instead" in tr.notes[0]
    ode = rigid_body_2d.rigid2d_ode(req.params, req.sample_times())
    np.testing.assert_array_equal(tr.series["angle"], ode[:, 2])
    straight = catalog.get("hovercraft_straight").request()
    assert rigid_body_2d.closed_form_why_not(straight.params, straight.duration) is None
    tr = compute_truth("rigid2d_closed_form", straight)
    closed = rigid_body_2d.rigid2d_closed(straight.params, straight.sample_times())
    np.testing.assert_array_equal(tr.series["angle"], closed[:, 2])
    assert not any("does not apply" in n for n in tr.notes)


@pytest.mark.parametrize("e, n_impacts, n_apexes", [(0.9, 5, 5), (0.0, 1, 0), (1.0, 4, 4)])
def test_bounce_truth_against_an_event_driven_simulation(e, n_impacts, n_apexes):
    """Integrate free flight with an impact event and v ← −e v, independently of the closed form; a ball
    leaving the ground with no speed (e = 0) stays there.  The truth lists the events a first-order contact
    has certainly recorded by the end of the 4 s run: with e = 1 the fifth impact (4.07 s) is past it."""
    req = catalog.get("bouncing_ball").request(overrides={"restitution": e})
    tr = compute_truth("bounce", req)
    g = 9.8
    y, v, t = 1.0, 0.0, 0.0
    apexes, impacts = [], []

    def hit(_t, s):
        return s[0]
    hit.terminal, hit.direction = True, -1
    for _ in range(req.params["n_apex"]):
        sol = solve_ivp(lambda _t, s: [s[1], -g], (t, t + 10), [y, v], events=hit, rtol=1e-12, atol=1e-14,
                        dense_output=True)
        t = float(sol.t_events[0][0])
        impacts.append(t)
        v = -e * float(sol.y_events[0][0][1])
        y = 0.0
        if v == 0:  # it stays on the ground: no apex, no other impact
            break
        apexes.append(v * v / (2 * g))
    assert (len(tr.values["impact_times"]), len(tr.values["apex_heights"])) == (n_impacts, n_apexes)
    np.testing.assert_allclose(tr.values["apex_heights"], apexes[:n_apexes], rtol=1e-10)
    np.testing.assert_allclose(tr.values["impact_times"], impacts[:n_impacts], rtol=1e-10)
    if e == 0.9:
        assert tr.values["apex_heights"][:3] == pytest.approx([0.81, 0.6561, 0.531441], rel=1e-12)


def test_a_ball_without_restitution_stops_at_its_first_impact():
    """e = 0 (issue 9): the reference records one impact at t₁ = √(2h₀/g) to a step and no apex, the truth
    lists the same, and the metrics are 0 — an empty list against an empty truth — not NaN."""
    rec = run_case("bouncing_ball", "reference", overrides={"restitution": 0.0}, trajectories=False)
    assert rec["status"] == "ok" and rec["passed"], rec["checks"]
    assert rec["values"]["apex_heights"] == [] and rec["truth"]["apex_heights"] == []
    assert rec["truth"]["impact_times"] == [pytest.approx(math.sqrt(2 / 9.8), rel=1e-15)]
    assert rec["values"]["impact_times"] == [pytest.approx(0.452)]  # the first step below the ground
    assert rec["metrics"]["apex_height_error_max"] == 0.0
    assert 0 < rec["metrics"]["impact_time_error_max"] <= 1e-3
    # a ball lying on the ground has no impact at all
    rest = run_case("bouncing_ball", "reference", overrides={"restitution": 0.0, "x0": [0.0, 0.0, 0.0]},
                    trajectories=False)
    assert rest["passed"] and rest["values"]["impact_times"] == [] == rest["truth"]["impact_times"]


def test_the_bounce_truth_lists_only_what_a_step_resolves():
    """A hop shorter than the contact's uncertainty is not listed: dropped from 1 mm at dt = 1 ms with
    e = 0.5 the exact rebound speeds 0.070, 0.035, 0.018, … m/s fall below (k+2)·g·dt = 0.029, 0.039, … m/s
    from the second apex on, where the slides' discrete ball chatters on the ground instead; the reference
    still passes every listed apex."""
    ov = {"x0": [0.0, 1e-3, 0.0], "restitution": 0.5}
    rec = run_case("bouncing_ball", "reference", overrides=ov, trajectories=False)
    assert rec["passed"], rec["checks"]
    assert len(rec["truth"]["apex_heights"]) == 1 and len(rec["truth"]["impact_times"]) == 5


def test_dilation_truth_against_mpmath():
    for v in (1.0, 1e6, 0.8e8, 299792457.95):
        req = catalog.get("time_dilation").request(overrides={"v": v})
        tr = compute_truth("dilation", req)
        with mpmath.workdps(80):
            b = mpmath.mpf(v) / 299792458
            g = 1 / mpmath.sqrt(1 - b * b)
            assert tr.values["dilated_interval"] == float(g)
            assert tr.values["dilation_excess"] == pytest.approx(float(g - 1), rel=1e-15)


@pytest.mark.parametrize("shape, dims", [("sphere", {"radius": 0.5}), ("cylinder", {"radius": 0.3, "length": 1.2}),
                                         ("capsule", {"radius": 0.2, "length": 1.0})])
def test_axisymmetric_inertia_truths_against_mpmath_quadrature(shape, dims):
    """Slice the solid into discs of radius ρ(z): dm = ρ π ρ(z)² dz, dI_zz = ½ρ(z)² dm,
    dI_xx = (¼ρ(z)² + z²) dm — one-dimensional integrals done by mpmath at 30 digits."""
    m = 2.0
    r = dims["radius"]
    half = dims.get("length", 0) / 2

    def radius_at(z):
        if shape == "sphere":
            return mpmath.sqrt(max(r * r - z * z, 0))
        if shape == "cylinder":
            return mpmath.mpf(r)
        dz = max(abs(z) - half, 0)
        return mpmath.sqrt(max(r * r - dz * dz, 0))

    zmax = r if shape == "sphere" else half + (r if shape == "capsule" else 0)
    pts = [-zmax, -half, half, zmax] if shape == "capsule" else [-zmax, zmax]
    with mpmath.workdps(30):
        vol = mpmath.quad(lambda z: mpmath.pi * radius_at(z) ** 2, pts)
        izz = mpmath.quad(lambda z: mpmath.pi * radius_at(z) ** 4 / 2, pts) * m / vol
        ixx = mpmath.quad(lambda z: mpmath.pi * radius_at(z) ** 2 * (radius_at(z) ** 2 / 4 + z * z), pts) * m / vol
    p = {"shape": shape, "mass": m, **dims}
    got = inertia.inertia_closed_form(shape, m, p)
    np.testing.assert_allclose(got, [float(ixx), float(ixx), float(izz)], rtol=1e-13)


@pytest.mark.parametrize("shape, dims", [("disc", {"radius": 0.5}), ("ring", {"radius": 0.5}),
                                         ("rectangle", {"size": [0.6, 0.2]})])
def test_lamina_moments_against_numerical_integration(shape, dims):
    """A lamina in the x–y plane: I_xx = ∫y² dm, I_yy = ∫x² dm, I_zz = ∫(x² + y²) dm, integrated by mpmath
    at 30 digits over the disc (polar), the ring (its circle) and the rectangle (sides a along x, b along y):
    the truth, the reference's formula and its own quadrature all agree, with I_xx = I_yy = I_zz/2 for the
    round ones (perpendicular axes) and m·b²/12, m·a²/12 for the rectangle."""
    m = 2.0
    with mpmath.workdps(30):
        if shape == "rectangle":
            a, b = (mpmath.mpf(x) for x in dims["size"])
            sigma = m / (a * b)

            def moment(f):
                return mpmath.quad(lambda x, y: f(x, y) * sigma, [-a / 2, a / 2], [-b / 2, b / 2])
        elif shape == "disc":
            r = mpmath.mpf(dims["radius"])
            sigma = m / (mpmath.pi * r * r)

            def moment(f):
                return mpmath.quad(lambda q, phi: f(q * mpmath.cos(phi), q * mpmath.sin(phi)) * sigma * q,
                                   [0, r], [0, 2 * mpmath.pi])
        else:
            r = mpmath.mpf(dims["radius"])

            def moment(f):
                return mpmath.quad(lambda phi: f(r * mpmath.cos(phi), r * mpmath.sin(phi)) * m / (2 * mpmath.pi),
                                   [0, 2 * mpmath.pi])
        want = [float(moment(lambda x, y: y * y)), float(moment(lambda x, y: x * x)),
                float(moment(lambda x, y: x * x + y * y))]
    truth = inertia.inertia_closed_form(shape, m, {"shape": shape, "mass": m, **dims})
    np.testing.assert_allclose(truth, want, rtol=1e-14)
    np.testing.assert_allclose(reference_inertia.formula(shape, m, dims), want, rtol=1e-14)
    np.testing.assert_allclose(reference_inertia.numerical(shape, m, dims, n=16), want, rtol=1e-13)
    assert truth[0] > 0 and truth[1] > 0 and truth[0] + truth[1] == pytest.approx(truth[2], rel=1e-15)


def test_theory_predicts_free_fall_error_exactly():
    """The variational equation gives e₁ = (½ g t, 0) for constant gravity."""
    g = -9.8
    f = lambda t, y: np.array([y[1], g])
    t = np.linspace(0, 1, 11)
    e1 = theory.leading_error(f, np.array([1.0, 3.0]), t, n_pos=1)
    np.testing.assert_allclose(e1[:, 0], 0.5 * g * t, atol=1e-10)
    np.testing.assert_allclose(e1[:, 1], 0, atol=1e-10)
    ex = theory.leading_error(f, np.array([1.0, 3.0]), t, n_pos=1, scheme="explicit_euler")
    np.testing.assert_allclose(ex[:, 0], -0.5 * g * t, atol=1e-10)


@pytest.mark.parametrize("name, overrides", [
    ("hovercraft_turn", {}),
    # kd = 0 and a constant torque from rest: e₁ of the velocity vanishes (the angle's first-order error
    # cancels the one of turning the thrust), so the error is dt²·e₂ alone
    ("constant_torque_spin", {"kd": 0.0, "applied_torque": 0.0,
                              "schedule": [{"start": 0.0, "end": 1e9, "thrusters": ["LEFT_SIDE"]}]}),
])
def test_theory_predicts_the_reference_error_on_the_hovercraft_to_second_order(name, overrides):
    """error(dt) = dt·e₁ + dt²·e₂ + O(dt³): the remainder error − dt·e₁ over dt²·e₂ → 1, |ratio − 1|
    halving with dt, on every component where e₂ is not 0; the tolerance is (dt|e₁| + dt²|e₂|)×1.25."""
    from pbm import registry

    devs = []
    for dt in (1e-2, 5e-3, 2.5e-3):
        req = catalog.get(name).request(dt=dt, overrides=overrides)
        res = registry.get("reference").run(req)
        t = req.sample_times()
        y = np.column_stack([np.asarray(res.trajectory["position"])[:, :2], res.trajectory["angle"],
                             np.asarray(res.trajectory["velocity"])[:, :2], res.trajectory["angular_velocity"]])
        err = y - rigid_body_2d.rigid2d_ode(req.params, t)
        breaks = [a for a, _, _ in rigid_body_2d.segments(req.params, req.duration)[1:]]
        e1 = theory.leading_error(rigid_body_2d.rhs_at(req.params), rigid_body_2d._y0(req.params), t, n_pos=3,
                                  breakpoints=breaks)
        e2 = rigid_body_2d.second_order_error(req.params, t)
        moving = np.abs(e2[-1]) > 1e-9
        devs.append(np.abs((err[-1] - dt * e1[-1])[moving] / (dt * dt * e2[-1][moving]) - 1).max())
    assert devs[2] < 0.01 and devs[0] / devs[1] == pytest.approx(2, rel=0.3), devs
    assert devs[1] / devs[2] == pytest.approx(2, rel=0.3), devs
    rec = run_case(name, "reference", overrides=overrides, trajectories=False)
    assert rec["passed"], [c for c in rec["checks"] if not c["passed"]]


def test_center_of_mass_and_newton_truths_are_exact_rationals():
    tr = compute_truth("center_of_mass", catalog.get("center_of_mass").request())
    assert tr.values["center_of_mass"] == [0.6, 1.0, 1.2] and tr.values["total_mass"] == 10.0
    tr = compute_truth("newton", catalog.get("newton_second_law").request())
    assert tr.values["net_force"] == [0.5, 3.0, 2.0]
    # τ = (0,1,0)×(1,0,0) + (1,0,0)×(0,3,0) + (0,0,1)×(−0.5,0,2) = (0,0,−1) + (0,0,3) + (0,−0.5,0)
    assert tr.values["torque"] == [0.0, -0.5, 2.0]


def test_stopwatch_truth_follows_the_course_cstopwatch():
    """The issue's numbers for the catalog script: 0 while paused and after the stop; the 17 ms before the
    pause arrive with the first frame after the resume (37 ms); the elapsed time excludes the 0.95 s pause."""
    tr = compute_truth("stopwatch", catalog.get("stopwatch").request())
    assert tr.values["frame_dt_us"] == [16e3, 17e3, 0.0, 37e3, 20e3, 0.0]  # exact
    assert tr.values["total_elapsed_us"] == [16e3, 33e3, 50e3, 70e3, 90e3, 150e3]
    assert tr.values["elapsed_us"] == 150e3


def test_unknown_truth_is_a_clear_error():
    from pbm.errors import UnknownNameError

    with pytest.raises(UnknownNameError, match="unknown truth 'oracle'"):
        compute_truth("oracle", catalog.get("free_fall").request())


# (the reference passes every scenario at its default step: tests/test_bounds.py, with its bounds' reach)


# -- issue 9: truths over the documented ranges ------------------------------------------------------------

def test_the_v2_relation_metric_is_each_schemes_own_defect():
    """D = |v|² − |v₀|² − 2g·(x − x₀) along the trajectory (the slides' v₂² = v₁² + 2g·(s₂ − s₁)): exactly
    −|g|²·t·dt for semi-implicit Euler, so its max is |g|²·T·dt = 9.8²·1.2·1e-3 on the projectile, and 0 to
    rounding for the kinematic closed form; both pass.  The parabola under g = −10 (a hard-coded course
    constant) breaks it by 2|Δg·(x − x₀)| = 0.72 m²/s², six times the bound, and fails."""
    rec = run_case("projectile", "reference", trajectories=False)
    assert rec["passed"]
    check = next(c for c in rec["checks"] if c["metric"] == "v2_relation_error_max")
    assert rec["metrics"]["v2_relation_error_max"] == pytest.approx(9.8**2 * 1.2 * 1e-3, rel=1e-9)
    assert check["bound"] == pytest.approx(9.8**2 * 1.2 * 1e-3, rel=1e-8) and "−|g|²·t·dt" in check["why"]
    kin = run_case("projectile", "reference:kinematic", trajectories=False)
    assert kin["passed"] and kin["metrics"]["v2_relation_error_max"] < 1e-12
    req = catalog.get("projectile").request()
    spec = catalog.get("projectile").spec
    t = req.sample_times()[:, None]
    g10 = np.array([0.0, -10.0, 0.0])  # a hard-coded course constant
    traj = {"t": t[:, 0], "position": np.array(req.params["v0"]) * t + 0.5 * g10 * t * t,
            "velocity": np.array(req.params["v0"]) + g10 * t}
    truth = spec.truth("parabola", req)
    d = spec.compute_metrics(req, {}, traj, truth)["v2_relation_error_max"]
    assert d == pytest.approx(0.72, rel=1e-9) and d > 6 * truth.tolerances["v2_relation_error_max"].bound


def test_a_diverging_reference_gives_non_finite_numbers_not_an_exception():
    """hard_large_step at dt = 1 s: |ω dt|² overflows in the orientation update (sin(inf) raised 'math domain
    error'); now the run goes on with inf/NaN, the record is failed for non-finite values, the case did not
    survive, and the bisection still finds the largest stable step."""
    from comparisons.run import run_job
    from comparisons.stability import run_hard_case

    rec = run_job({"scenario": "hard_large_step", "engine": "reference", "assess": True})
    assert rec["status"] == "failed" and rec["reason"] == "non-finite values in the result"
    assert "traceback" not in rec and rec["hard"]["survived"] is False
    assert rec["hard"]["criteria"][0]["name"] == "finite" and not rec["hard"]["criteria"][0]["passed"]
    out = run_hard_case("hard_large_step", "reference", {"ratio": 1.5}, isolate=False)
    assert out["largest_stable_dt"]["kind"] == "bracket"


def test_hovercraft_truths_away_from_the_defaults():
    """The issue's numbers: with an applied torque the body turns, so the ODE is the truth and the body ends
    at (−5.0122, 5.7880); thrust on for 5 of 10 s ends at y = 19.40; turned by Ω₀ = 0.3 the straight line
    is the same line rotated (the closed form still applies); the reference passes each."""
    turn = run_case("hovercraft_straight", "reference", overrides={"applied_torque": 0.5}, trajectories=False)
    assert turn["passed"] and "rigid2d_ode instead" in turn["truth_notes"][0]
    assert turn["truth"]["final_position"][:2] == pytest.approx([-5.0122, 5.7880], abs=1e-4)
    half = [{"start": 0.0, "end": 5.0, "thrusters": ["LEFT_THRUST", "RIGHT_THRUST"]}]
    short = run_case("hovercraft_straight", "reference", overrides={"schedule": half}, trajectories=False)
    assert short["passed"] and short["truth"]["final_position"][1] == pytest.approx(19.40, abs=5e-3)
    straight = run_case("hovercraft_straight", "reference", trajectories=False)
    rotated = run_case("hovercraft_straight", "reference", overrides={"angle0": 0.3}, trajectories=False)
    assert rotated["passed"] and not rotated["truth_notes"]
    c, s = math.cos(0.3), math.sin(0.3)
    x, y = straight["truth"]["final_position"][:2]
    assert rotated["truth"]["final_position"][:2] == pytest.approx([c * x - s * y, s * x + c * y], rel=1e-12)


@pytest.mark.parametrize("kd", [0.0, 1e-300, 1e-12, 1e-6])
def test_the_closed_form_has_no_cancellation_as_the_drag_vanishes(kd):
    """A tiny k_d is the drag-free parabola y = ½(F/m)t²: the closed form written with F/k overflowed (k =
    1e-300) or cancelled (k = 1e-12: 1e-4 relative); written with φ₁, φ₂ it agrees with the
    series y = (F/m)t²·(½ − z/6 + z²/24 − z³/120), z = kt/m, to rounding, and the reference passes."""
    req = catalog.get("hovercraft_straight").request(overrides={"kd": kd})
    t = req.sample_times()
    y = rigid_body_2d.rigid2d_closed(req.params, t)[:, 1]
    z = kd * t  # m = 1 kg, F = 2 N
    want = 2.0 * t * t * (0.5 - z / 6 + z * z / 24 - z**3 / 120)
    np.testing.assert_allclose(y, want, rtol=1e-14, atol=0)
    assert run_case("hovercraft_straight", "reference", overrides={"kd": kd}, trajectories=False)["passed"]


def test_a_switch_between_steps_is_in_the_tolerance():
    """A schedule switch at b between two steps takes effect at the next step k·dt ≥ b, so the step before
    it pushes λ·dt too long (λ = 0.5 here: b = 2.0005 s at dt = 1 ms).  That first-order error is exactly
    the tolerance's late-switch term: the reference's final velocity error, 1.06e-3 m/s, matches the bound
    over 1.25 to 2 % (the O(dt²) remainder), where the smooth variational equation alone allows only
    1.25 × 0.66e-3 m/s and the reference would fail."""
    sched = [{"start": 0.0, "end": 2.0005, "thrusters": ["LEFT_THRUST"]},
             {"start": 2.0005, "end": 1e9, "thrusters": ["LEFT_THRUST", "RIGHT_THRUST"]}]
    req = catalog.get("hovercraft_turn").request(overrides={"schedule": sched}, duration=3.0)
    assert rigid_body_2d.switch_step(2.0005, 1e-3) == pytest.approx(2.001)
    late = rigid_body_2d.late_switch_error(req)
    assert np.all(late[req.sample_times() < 2.0005] == 0) and np.abs(late[-1]).max() > 0
    rec = run_case("hovercraft_turn", "reference", overrides={"schedule": sched}, duration=3.0, trajectories=False)
    assert rec["passed"], [c for c in rec["checks"] if not c["passed"]]
    bound = next(c for c in rec["checks"] if c["metric"] == "velocity_error_final")["bound"]
    assert rec["metrics"]["velocity_error_final"] == pytest.approx(bound / theory.REMAINDER_ALLOWANCE, rel=0.02)
    smooth = theory.leading_error(rigid_body_2d.rhs_at(req.params), rigid_body_2d._y0(req.params),
                                  req.sample_times(), n_pos=3, breakpoints=[2.0005])
    lead = theory.REMAINDER_ALLOWANCE * 1e-3 * np.linalg.norm(smooth[-1, 3:5])
    assert rec["metrics"]["velocity_error_final"] > lead
    # on the step grid the term vanishes: the catalog's schedules are unchanged
    assert not rigid_body_2d.late_switch_error(catalog.get("hovercraft_turn").request()).any()


def _symmetric_top(I: np.ndarray, w0: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Torque-free ω(t) of a body with I₁ = I₂ (axis 3): ω₃ constant, (ω₁, ω₂) turning at
    Ω = (I₃ − I₁)ω₃/I₁ (Euler's equations in closed form)."""
    rate = (I[2] - I[0]) * w0[2] / I[0]
    c, s = np.cos(rate * t), np.sin(rate * t)
    return np.column_stack([w0[0] * c - w0[1] * s, w0[0] * s + w0[1] * c, np.full_like(t, w0[2])])


@pytest.mark.parametrize("size, omega0, why", [
    ([0.4, 0.4, 0.9], [1.0, 0.5, 4.0], "two principal moments are equal"),
    ([0.1, 0.4, 0.9], [4.0, 0.0, 0.0], "steady spin"),  # the elliptic amplitudes are 0
])
def test_the_torque_free_truth_falls_back_to_the_ode(size, omega0, why):
    """Where there is no Jacobi-elliptic solution (a symmetric box, a steady spin) the truth is the ODE; it
    matches the symmetric top's closed form and the steady spin exactly, and the reference passes it.  (Near
    the separatrix the elliptic solution now holds: tests/test_truths_edges.py.)"""
    ov = {"size": size, "omega0": omega0}
    req = catalog.get("torque_free_stable").request(overrides=ov, duration=2.0)
    tr = compute_truth("torque_free", req)
    assert why in tr.notes[0] and "torque_free_ode instead" in tr.notes[0]
    I, w0, t = np.array(req.params["inertia_diagonal"]), np.array(omega0), req.sample_times()
    if size[0] == size[1]:
        np.testing.assert_allclose(tr.series["omega_body"], _symmetric_top(I, w0, t), rtol=0, atol=1e-10)
    if omega0[1] == 0:
        np.testing.assert_array_equal(tr.series["omega_body"], np.tile(w0, (len(t), 1)))
    rec = run_case("torque_free_stable", "reference", overrides=ov, duration=2.0, trajectories=False)
    assert rec["passed"], [c for c in rec["checks"] if not c["passed"]]
    # the flip truth keeps its flip tolerance on the ODE's motion
    flips = compute_truth("torque_free_flips", catalog.get("hard_intermediate_axis").request(
        overrides={"size": [0.4, 0.4, 0.9], "omega0": [1.0, 0.5, 4.0]}, duration=5.0))
    assert "flip_time_error_max" in flips.tolerances and flips.values["flip_times"]


def test_the_elliptic_solution_is_accurate_near_a_steady_spin():
    """ω₀ = (4, 1e-6, 1e-6), near a steady spin about the major axis: H² − 2T·Iᵢ taken exactly, term by term
    (elliptic.excesses) keeps the small amplitudes to full precision, so the elliptic solution's small
    components match Radau at rtol 1e-13 to 1e-12 of themselves (written as the difference of H² and 2T·I_c
    in double they kept two digits, 0.5 % off), and the truth uses it."""
    I = np.array(rigid_body_3d.RigidBody3D().derive({"mass": 10.0, "size": [0.1, 0.4, 0.9]})["inertia_diagonal"])
    t = np.linspace(0, 2, 21)
    for w0 in ([4.0, 1e-6, 1e-6], [1e-6, 1e-6, 4.0]):
        ode = solve_ivp(euler_rhs, (0, 2), w0, args=(I,), method="Radau", rtol=1e-13, atol=1e-22, t_eval=t).y.T
        ell = elliptic.solve(I, w0).omega(t)
        assert np.all(np.abs(ell - ode).max(axis=0) <= 1e-12 * np.abs(ode).max(axis=0)), w0
        assert rigid_body_3d.elliptic_why_not(I, w0) is None
    w = np.array([4.0, 1e-6, 1e-6])  # axis 0 has the largest moment: 2T·I₀ − H² as a difference cancels
    two_t, h2 = float(np.sum(I * w * w)), float(np.sum((I * w) ** 2))
    d0 = float(elliptic.excesses(I, w)[0])
    assert abs((two_t * I[0] - h2) + d0) > 1e-3 * abs(d0)


@pytest.mark.parametrize("scenario, overrides, message", [
    ("bouncing_ball", {"x0": [0.0, -0.5, 0.0]}, "x0's height y must be ≥ 0 m"),
    ("bouncing_ball", {"g": [0.0, 9.8, 0.0]}, "g must pull towards the ground"),
    ("torque_free_stable", {"omega0": [0.0, 0.0, 0.0]}, "omega0 must set the box spinning"),
    ("torque_free_stable", {"omega0": [1e-160, 0.0, 0.0]}, "not a normal number"),
])
def test_values_no_truth_holds_for_are_refused_in_one_line(scenario, overrides, message):
    with pytest.raises(ScenarioError, match=message) as exc:
        catalog.get(scenario).request(overrides=overrides)
    assert "\n" not in str(exc.value)


def _newton_in_double(p: dict, rng: np.random.Generator) -> dict:
    """f_net, a, G, τ, H in double, each sum in a random order and H's products formed either way."""
    def total(terms):
        terms = list(terms)
        rng.shuffle(terms)
        out = 0.0
        for t in terms:
            out += t
        return out

    def cross(r, f):
        return [r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2], r[0] * f[1] - r[1] * f[0]]

    m = p["mass"]
    net = [total(f[i] for f in p["forces"]) for i in range(3)]
    taus = [cross(r, f) for r, f in zip(p["application_points"], p["forces"])]
    if rng.random() < 0.5:
        hs = [cross(r, [mm * c for c in v]) for r, mm, v in zip(p["particle_positions"], p["particle_masses"],
                                                                   p["particle_velocities"])]
    else:
        hs = [[mm * c for c in cross(r, v)] for r, mm, v in zip(p["particle_positions"], p["particle_masses"],
                                                                 p["particle_velocities"])]
    return {"net_force": net, "acceleration": [x / m for x in net], "linear_momentum": [m * c for c in p["velocity"]],
            "torque": [total(t[i] for t in taus) for i in range(3)],
            "angular_momentum": [total(h[i] for h in hs) for i in range(3)]}


def test_newton_bound_holds_for_double_arithmetic_in_any_order_and_is_tight():
    """Higham's bound against the computation it bounds: random inputs over [-100, 100] (nine decimals, as
    the scenario's), random summation orders, H's products formed both ways; the bound is never exceeded
    and double arithmetic comes within three decades of it (not a blanket allowance)."""
    rng = np.random.default_rng(7)
    defaults = catalog.get("newton_second_law").request().params
    k, n = len(defaults["forces"]), len(defaults["particle_masses"])  # the scenario's lists keep their length
    worst = 0.0
    for _ in range(300):
        vec = lambda: [round(float(x), 9) for x in rng.uniform(-100, 100, 3)]
        p = {"mass": round(float(rng.uniform(0.1, 100)), 9), "velocity": vec(), "forces": [vec() for _ in range(k)],
             "application_points": [vec() for _ in range(k)], "particle_positions": [vec() for _ in range(n)],
             "particle_masses": [round(float(rng.uniform(0.1, 100)), 9) for _ in range(n)],
             "particle_velocities": [vec() for _ in range(n)]}
        req = catalog.get("newton_second_law").request(overrides=p)
        tr = compute_truth("newton", req)
        got = _newton_in_double(p, rng)
        for key in tr.values:  # each answer against its own bound
            bound = tr.tolerances[f"{key}_error"].bound
            err = max(abs(g - w) for g, w in zip(got[key], tr.values[key]))
            assert err <= bound, (key, err, bound, p)
            worst = max(worst, err / bound)
    assert worst > 1e-3  # the bound is within three decades of what double arithmetic really does


def test_the_dilation_excess_floor_covers_subnormal_squares():
    """Below v ≈ 4.5e-146 m/s β² is subnormal: the excess computed in double (β² first, or v²/c²) stays
    within the tolerance on speeds down to where β² underflows to 0, and the floor adds nothing above."""
    from models.time_dilation import C_M_S

    for v in np.geomspace(1e-165, 1e-140, 400):
        for interval in (1e-3, 1.0, 7.5, 1e4):
            req = catalog.get("time_dilation").request(overrides={"v": float(v), "interval": interval})
            tr = compute_truth("dilation", req)
            want, bound = tr.values["dilation_excess"], tr.tolerances["dilation_excess_rel_error"].bound
            c = float(C_M_S)
            for b2 in ((v / c) ** 2, v * v / (c * c)):
                s = math.sqrt(1 - b2)
                got = interval * b2 / (s * (1 + s))
                err = abs(got - want) / want if want else abs(got)
                assert err <= bound, (v, interval, got, want, bound)
    req = catalog.get("time_dilation").request(overrides={"v": 1e5})
    assert compute_truth("dilation", req).tolerances["dilation_excess_rel_error"].bound == 1e-14


def test_the_scheme_predictions_carry_the_switch_between_steps():
    """The error signature's predictions (rigid_body_2d.scheme_predictions) include the late-switch error
    every step-based scheme makes alike: with a switch at 2.0005 s (between steps of 1 ms) the reference's
    actual velocity error is its semi-implicit prediction to the O(dt²) remainder (2 %), where the smooth
    prediction alone misses it by a third."""
    from comparisons.evaluate import compute_truth

    sched = [{"start": 0.0, "end": 2.0005, "thrusters": ["LEFT_THRUST"]},
             {"start": 2.0005, "end": 1e9, "thrusters": ["LEFT_THRUST", "RIGHT_THRUST"]}]
    sc = catalog.get("hovercraft_turn")
    req = sc.request(overrides={"schedule": sched}, duration=3.0)
    truth = compute_truth(sc.truth, req)
    got = np.asarray(registry.get("reference").run(req).trajectory["velocity"], dtype=float)
    err = got[-1, :2] - np.asarray(truth.series["velocity"], dtype=float)[-1, :2]
    pred = rigid_body_2d.scheme_predictions(req)["semi_implicit_euler"]["velocity"][-1, :2]
    assert np.linalg.norm(err - pred) <= 0.02 * np.linalg.norm(err)
    smooth = pred - 1e-3 * rigid_body_2d.late_switch_error(req)[-1, 3:5]
    assert np.linalg.norm(err - smooth) > 0.3 * np.linalg.norm(err)
