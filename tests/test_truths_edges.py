"""The truths at the edges of what validation accepts (issue 19), each against an independent computation:
spins close to the middle axis (mpmath's Taylor integrator at 30 digits, mpmath's theta-function elliptic
functions at 50), the lecture scheme's own error and drift there, and stiff drag on the 2D body (the closed
form, the lecture scheme)."""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from independent_truths import EPS, evaluation_bound, mp_elliptic

from comparisons import elliptic, theory
from comparisons.evaluate import compute_truth
from comparisons.run import run_case
from models import rigid_body_2d, rigid_body_2d_truths, rigid_body_3d, rigid_body_3d_truths
from pbm import scenario as catalog

BOX = [10.0 * (0.4 * 0.4 + 0.9 * 0.9) / 12, 10.0 * (0.1 * 0.1 + 0.9 * 0.9) / 12, 10.0 * (0.1 * 0.1 + 0.4 * 0.4) / 12]


# -- near the middle axis --------------------------------------------------------------------------------------

def test_the_middle_axis_spin_against_a_26_digit_taylor_integration():
    """The issue's case: ω₀ = (1e-8, 4, 1e-8) on the scenario's box for 20 s.  mpmath's Taylor integrator at 26
    digits (tolerance 1e-22, far below H² − 2T·I_mid/H² = 3e-19; 1e-25 gives the same 17 digits) gives one flip, at
    6.625600 s, and ω(20) = (0.6585, −3.9203, −0.7557); the truth agrees within its evaluation bound (a few
    1e-14), where DOP853 in double flipped twice and ended at (−0.13, 4.00, 0.15)."""
    req = catalog.get("torque_free_tumbling").request(overrides={"omega0": [1e-8, 4.0, 1e-8]})
    tr = compute_truth("torque_free", req)
    assert not any("does not apply" in n for n in tr.notes), tr.notes
    with mpmath.workdps(26):
        I = [mpmath.mpf(x) for x in req.params["inertia_diagonal"]]

        def euler(_t, w):
            return [(I[1] - I[2]) * w[1] * w[2] / I[0], (I[2] - I[0]) * w[2] * w[0] / I[1],
                    (I[0] - I[1]) * w[0] * w[1] / I[2]]

        f = mpmath.odefun(euler, 0, [mpmath.mpf(x) for x in req.params["omega0"]], tol=mpmath.mpf(10) ** -22,
                          degree=30)
        w20 = np.array([float(x) for x in f(20)])
        flip = float(mpmath.findroot(lambda t: f(t)[1], 6.6))
    sol = elliptic.solve(req.params["inertia_diagonal"], req.params["omega0"])
    bound = evaluation_bound(sol, np.array([20.0]))
    assert np.abs(np.array(tr.values["final_angular_velocity"]) - w20).max() <= bound, bound
    assert tr.values["flip_times"] == [pytest.approx(flip, abs=1e-12)]
    assert w20 == pytest.approx([0.6585, -3.9203, -0.7557], abs=1e-4) and flip == pytest.approx(6.6256, abs=1e-4)


@pytest.mark.parametrize("delta", [1e-3, 1e-5, 1e-7, 1e-9, 1e-12, 1e-100, 1e-160])
def test_the_elliptic_solution_near_the_middle_axis_against_mpmath(delta):
    """ω₀ = (δ, 4, −δ/3): 1 − m ≈ 0.02·δ² (down to 1e-321, where a double m is exactly 1 and D_b underflows), 0 to 10 Landen
    steps; against the theta-function evaluation at 40 digits beyond the cancellation, over the scenario's 30 s, within the evaluation
    bound; the flips are where mpmath's middle component changes sign."""
    w0 = [delta, 4.0, -delta / 3]
    sol = elliptic.solve(BOX, w0)
    t = np.linspace(0.0, 30.0, 13)
    want = mp_elliptic(BOX, w0, t)
    assert np.abs(sol.omega(t) - want).max() <= evaluation_bound(sol, t)
    for tf in sol.flip_times(30.0):
        before, after = mp_elliptic(BOX, w0, [tf - 1e-6, tf + 1e-6])[:, 1]
        assert before * after < 0, tf


@pytest.mark.parametrize("kprime", [1e-160, 1e-30, 1e-8, 1e-3, 0.3, 0.49, 0.51, 0.999])
def test_jacobi_from_the_complementary_modulus_against_mpmath(kprime):
    """sn, cn, dn(u | 1 − k′²) from k′ by descending Landen steps (elliptic.jacobi) against mpmath's
    ellipfun with m = 1 − k′² kept to 60 digits of k′², on u across four quarter periods; |error| ≤ 8 ε·(|u| + K)
    + 8 ε per step (the argument's rounding and the steps')."""
    with mpmath.workdps(60 + int(-2 * math.log10(kprime))):  # m = 1 − k′² kept to 60 digits of k′²
        m1 = mpmath.mpf(kprime) ** 2
        K = float(mpmath.elliprf(0, m1, 1))
        us = np.linspace(-4 * K, 4 * K, 17) + 0.123
        got = np.array(elliptic.jacobi(us, float(1 - m1), kprime, K)).T
        want = np.array([[float(mpmath.ellipfun(k, mpmath.mpf(u), 1 - m1)) for k in ("sn", "cn", "dn")] for u in us])
    bound = 8 * EPS * (np.abs(us) + K)[:, None] + 8 * EPS * (elliptic.landen_steps(kprime) + 1)
    assert np.all(np.abs(got - want) <= bound), np.abs(got - want).max()


def _explicit_euler(inertia, w0, dt: float, T: float, every: int = 1):
    """The lecture's step ω ← ω + dt·I⁻¹(−ω × Iω), written here: ω at every ``every``-th step."""
    I = np.asarray(inertia, dtype=float)
    k = (I[[1, 2, 0]] - I[[2, 0, 1]]) / I
    w, out = np.array(w0, dtype=float), []
    for i in range(int(round(T / dt))):
        if i % every == 0:
            out.append(w)
        w = w + dt * k * w[[1, 2, 0]] * w[[2, 0, 1]]
    out.append(w)
    return np.array(out)


def test_e1_along_the_exact_motion_is_the_lecture_schemes_error():
    """ω₀ = (1e-4, 4, 1e-4): the lecture scheme's error at 20 s over dt is 46.1, 45.9 at dt = 1e-3, 5e-4 and
    tends to e₁(20 s) = 45.7 rad/s² carried along the exact motion — within 2 % at 5e-4 (the O(dt) remainder
    halving).  Carried along a path integrated alongside in double precision (the old way) it came out 96.9:
    a tolerance twice too loose."""
    req = catalog.get("torque_free_tumbling").request(overrides={"omega0": [1e-4, 4.0, 1e-4]})
    sol = elliptic.solve(req.params["inertia_diagonal"], req.params["omega0"])
    e1 = rigid_body_3d_truths.leading_error(req, sol, np.array([0.0, 20.0]), False)[-1]
    exact = sol.omega([20.0])[0]
    ratios = [np.linalg.norm(_explicit_euler(req.params["inertia_diagonal"], req.params["omega0"], dt, 20.0,
                                             every=10**9)[-1] - exact) / dt for dt in (1e-3, 5e-4)]
    assert ratios[1] == pytest.approx(np.linalg.norm(e1), rel=0.02)
    assert abs(ratios[1] - np.linalg.norm(e1)) < abs(ratios[0] - np.linalg.norm(e1))


def test_the_window_is_where_the_lecture_scheme_follows_the_exact_motion():
    """ω₀ = (1e-8, 4, 1e-8) at dt = 1e-3: H² − 2T·I_mid = 2.4e-18 while the lecture scheme's rounding through one
    flip moves it by ~1e-15 (predicted ≤ 1.3e-12): the scheme's D_b is off by more than a third at the next pass
    (13.69 s), and the truth judges up to 10.16 s.  The scheme (written here) stays within the first-order bound
    up to there; beyond the pass it flips 2 s early and ends 8 rad/s (all of |ω|) away, where the first-order
    bound has grown past 2|ω| and says nothing — so without the window the check could not fail."""
    req = catalog.get("torque_free_tumbling").request(overrides={"omega0": [1e-8, 4.0, 1e-8]})
    tr = compute_truth("torque_free", req)
    t_star = tr.values["judged_until"]
    assert t_star == pytest.approx(13.6866 - 0.5 * 21.7179 / abs(elliptic.solve(BOX, [1e-8, 4, 1e-8]).lam), rel=1e-4)
    I = np.array(req.params["inertia_diagonal"])
    w = _explicit_euler(I, req.params["omega0"], req.dt, req.duration, every=req.sample_stride)
    t = req.sample_times()
    err = np.linalg.norm(w - tr.series["omega_body"], axis=1)
    inside = t <= t_star
    assert np.all(err[inside] <= tr.sample_bounds["omega_body"][inside])
    assert err[-1] > 0.9 * 2 * 4.0 * 0.9
    sol = elliptic.solve(I, req.params["omega0"])
    e1 = rigid_body_3d_truths.leading_error(req, sol, t, False)
    assert 1.25 * req.dt * np.linalg.norm(e1[-1]) > 2 * np.abs(tr.series["omega_body"]).max()
    # the scheme's D_b at the pass is the rounding's, far from the exact one, and within the prediction
    b = 1
    d_b = lambda x: float(np.sum(I * (I - I[b]) * x * x))  # noqa: E731
    i_pass = int(np.searchsorted(t, 13.6866))
    assert abs(d_b(w[i_pass]) - d_b(w[0])) > abs(d_b(w[0])) / 3
    assert abs(d_b(w[i_pass]) - d_b(w[0])) <= 1.3e-12


def test_the_flip_tolerance_comes_from_the_flips_own_sensitivity():
    """hard_intermediate_axis with ω₀ = (1e-8, 4, 1e-8): exact flips at 6.6256 and 20.7476 s.  The flip inside
    the window gets dt|e₁(t_f)|/|ω̇_mid| ×1.25 + the samples' interpolation = 0.012 s (it was 9315 s); the
    lecture scheme's first flip is 0.0095 s late, within it, and its second (18.59 s, 2 s early: the pass after
    the first flip is rounding's) is outside the window and not judged."""
    rec = run_case("hard_intermediate_axis", "reference", overrides={"omega0": [1e-8, 4.0, 1e-8]},
                   trajectories=False)
    assert rec["truth"]["flip_times"] == [pytest.approx(6.6256, abs=1e-4), pytest.approx(20.7476, abs=1e-4)]
    check = next(c for c in rec["checks"] if c["metric"] == "flip_time_error_max")
    assert 0.005 < check["bound"] < 0.05 and check["passed"]
    assert rec["values"]["flip_times"][0] - 6.6256 == pytest.approx(check["value"], abs=1e-4)
    assert rec["values"]["flip_times"][1] < 19.0


def test_the_catalogs_own_spins_are_judged_as_far_as_first_order_reaches():
    """The catalog's torque-free scenarios at their own steps: the reference passes each; a run is cut only
    where a pass by the middle axis moves D_b by more than D_B_FRACTION, and says so (hard_long_horizon: 100 s
    at dt = 1e-3 moves it by 0.34 at 40.7 s and more later, so it is judged to 44.5 s, its energy and momentum
    over the 100 s left to its hard case); the flip scenarios are judged to their end (hard_intermediate_axis:
    21 % in 30 s).  Steps that turn the body by 0.1 rad or more are left to their hard cases."""
    names = [n for n, sc in catalog.catalog().items() if sc.spec is rigid_body_3d.SPEC]
    assert len(names) >= 3
    for name in names:
        sc = catalog.get(name)
        tr = compute_truth(sc.truth, sc.request())
        if "judged_until" in tr.values:
            assert sc.truth != "torque_free_flips" and any("judged up to" in n for n in tr.notes), (name, tr.notes)
        req = sc.request()
        if np.linalg.norm(req.params["omega0"]) * req.dt > 0.1:
            continue  # a step that turns the body by more than 0.1 rad is outside first-order theory (hard_large_step)
        rec = run_case(name, "reference", trajectories=False)
        assert rec["status"] == "ok" and rec["passed"], (name, rec.get("reason"), rec.get("checks"))



# -- stiff drag on the 2D body ---------------------------------------------------------------------------------

@pytest.mark.parametrize("inertia", [1e-2, 1e-3, 1e-4])
def test_stiff_drag_truths_against_the_closed_form(inertia):
    """constant_torque_spin with k_d = 100 N·m·s: k/I = 1e4 … 1e6 s⁻¹.  The general (ODE) truth, by LSODA in each
    piece's own time, agrees with the closed form ω = (τ/k)(1 − e^(−kt/I)) to 1e-9 of the motion; the
    tolerances' error equations are computed (no crash, no 1e5-step LSODA), and both truths say which solver
    ran."""
    req = catalog.get("constant_torque_spin").request(overrides={"inertia": inertia, "kd": 100.0}, duration=1.0)
    t = req.sample_times()
    closed = rigid_body_2d.rigid2d_closed(req.params, t)
    ode = rigid_body_2d.rigid2d_ode(req.params, t)
    assert np.abs(closed - ode).max() <= 1e-9 * max(1.0, np.abs(closed).max())
    for name in ("rigid2d_closed_form", "rigid2d_ode"):
        tr = compute_truth(name, req)
        assert all(math.isfinite(x.bound) for x in tr.tolerances.values())
        assert any("LSODA" in n for n in tr.notes), tr.notes


def test_the_stiff_error_equations_take_a_bounded_number_of_steps():
    """e₂'s sources hold (k/I)²-fold derivatives: with a fixed absolute tolerance of 1e-10 their rounding
    noise passed for error and LSODA took 2e5 steps for k/I = 1e5 (the 150 s of the issue); with the
    tolerance set from e₂'s own size (theory.solve_pieces) a few hundred."""
    req = catalog.get("constant_torque_spin").request(overrides={"inertia": 1e-3, "kd": 100.0}, duration=1.0)
    rigid_body_2d_truths._E2_CACHE.clear()
    rigid_body_2d.second_order_error(req.params, req.sample_times())
    steps = sum(len(piece.ts) for _, _, piece in rigid_body_2d_truths._E2_CACHE[rigid_body_2d_truths.params_key(req.params)][1])
    assert steps < 5000, steps


@pytest.mark.parametrize("overrides", [{"inertia": 0.01, "kd": 100.0}, {"mass": 0.01, "kd": 100.0}])
def test_the_issues_stiff_runs_give_a_record(overrides):
    """The issue's commands: hovercraft_turn with k/I or k/m = 1e4 for 3 s.  The truth is computed (it crashed
    with "ts must be strictly increasing": LSODA started late in absolute time repeats a time), and the lecture
    scheme at the scenario's 1 ms (dt·k/I = 10 > 2) diverges: failed, non-finite, as it should."""
    rec = run_case("hovercraft_turn", "reference", overrides=overrides, duration=3.0, trajectories=False)
    assert rec["status"] == "failed" and rec["reason"] == "non-finite values in the result"
    tr = compute_truth("rigid2d_ode", catalog.get("hovercraft_turn").request(overrides=overrides, duration=3.0))
    assert np.all(np.isfinite(tr.series["position"]))


def test_the_lecture_scheme_passes_the_stiff_truth_at_a_step_inside_its_domain():
    """k/I = 1e4 s⁻¹ with the thruster switched on at 5 ms, over 20 ms (200 time constants: LSODA's branch) at
    dt = 1e-6 s (dt·k/I = 0.01, where the tolerances hold): the reference passes every check."""
    ov = {"inertia": 0.01, "kd": 100.0, "schedule": [{"start": 0.005, "end": 1e300, "thrusters": ["RIGHT_THRUST"]}]}
    rec = run_case("constant_torque_spin", "reference", overrides=ov, dt=1e-6, duration=0.02, trajectories=False)
    assert rec["status"] == "ok" and rec["passed"], [c for c in rec["checks"] if not c["passed"]]
    assert any("LSODA" in n for n in rec["truth_notes"])


def test_a_piece_is_solved_in_its_own_time():
    """theory.solve_piece: the dense solution of a piece [a, b] is a function of t (solved in t − a), its stage
    at b uses the piece's own right-hand side, and its times strictly increase."""
    def f(t, y):  # a switch at t = 2: the piece [1, 2] must never see the right-hand side of [2, …)
        return np.array([-1e4 * (y[0] - (1.0 if t < 2.0 else 5.0))])

    piece, y_end = theory.solve_piece(f, 1.0, 2.0, np.array([0.0]), "LSODA", rtol=1e-9, atol=1e-12)
    assert y_end[0] == pytest.approx(1.0, abs=1e-9) and np.all(np.diff(piece.ts) > 0)
    assert piece(np.array([1.0, 1.5, 2.0]))[0] == pytest.approx([0.0, 1.0, 1.0], abs=1e-9)


def test_the_world_momentum_is_judged_in_the_window_too():
    """ω₀ = (1e-8, 4, 1e-8): the world angular momentum's bound, like ω's, holds up to the judged time (10.16 s)
    and is taken there from the answer's own orientations.  The lecture scheme uses most of it; over the whole
    run its drift (0.007, its reported value) is past that bound, which the first-order theory does not reach."""
    rec = run_case("torque_free_tumbling", "reference", overrides={"omega0": [1e-8, 4.0, 1e-8]}, trajectories=False)
    assert rec["status"] == "ok" and rec["passed"], rec["checks"]
    check = next(c for c in rec["checks"] if c["metric"] == "angular_momentum_drift")
    assert check["why"].startswith("up to 10.156") and 0.5 * check["bound"] < check["value"] <= check["bound"]
    assert rec["values"]["angular_momentum_drift"] > check["bound"]


@settings(max_examples=150, deadline=None, derandomize=True, database=None)
@given(st.lists(st.floats(0.01, 100.0), min_size=3, max_size=3, unique=True),
       st.lists(st.floats(-6.0, 0.0), min_size=3, max_size=3), st.lists(st.sampled_from([-1.0, 1.0]), min_size=3,
                                                                           max_size=3), st.floats(-9.0, 1.0))
def test_the_elliptic_solution_starts_where_omega0_is_each_component_to_its_own_digits(inertia, logs, signs, tiny):
    """ω(0) = ω₀ component by component, each to 16 ε of itself plus 16 ε of its amplitude: the middle component
    (whose zeros are the flips) to its own digits however small.  A phase u₀ = 2K − w with w ~ 1e-12 held the
    middle component (and so the first flip's time) to ε·2K/w ≈ 1e-4 of itself before the phase was kept as −w."""
    assume(min(abs(a - b) for a in inertia for b in inertia if a != b) > 1e-3 * max(inertia))
    mid = int(np.argsort(inertia)[1])
    w0 = [s * 10.0 ** x for s, x in zip(signs, logs)]
    w0[mid] = signs[mid] * 10.0 ** tiny * max(abs(w) for w in w0)
    sol = elliptic.solve(inertia, w0)
    amp = np.zeros(3)
    amp[list(sol.order)] = np.abs(sol.amplitudes)
    got = sol.omega(np.array([0.0]))[0]
    assert np.all(np.abs(got - w0) <= 16 * EPS * (np.abs(w0) + amp * (np.arange(3) != mid))), (
        got, w0, amp)


def test_the_largest_spin_on_the_invariants_is_the_motions_at_any_magnitude():
    """largest_omega (the truth's cost, the turn's latitude) against the max of |ω| along a DOP853 solution over
    several periods, on random bodies; and scaled by 1e±100 in I and ω it scales with ω alone (no overflow)."""
    from scipy.integrate import solve_ivp

    rng = np.random.default_rng(19)
    for _ in range(6):
        I, w = rng.uniform(0.1, 3.0, 3), rng.normal(size=3)
        sol = solve_ivp(rigid_body_3d_truths.euler_rhs(I), (0.0, 100.0), w, rtol=1e-10, atol=1e-12, max_step=0.01)
        seen = float(np.linalg.norm(sol.y, axis=0).max())
        got = rigid_body_3d_truths.largest_omega(I, w)
        assert seen <= got * (1 + 1e-9) and got <= seen * (1 + 1e-6), (I, w, seen, got)
        for k in (1e100, 1e-100):
            assert rigid_body_3d_truths.largest_omega(I * k, w / k) == pytest.approx(got / k, rel=1e-12)
