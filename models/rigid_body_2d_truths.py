"""The 2D rigid body's scene data and truths (:mod:`models.rigid_body_2d`): the thrusters and the schedule, the
closed form where nothing turns the body while it is pushed, the ODE by DOP853 at rtol 1e-12 between thruster
switches (LSODA where the drag is stiff, each piece in its own time), and the lecture scheme's error theory
(e₂, the late switch) the tolerances come from.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from comparisons import theory
from pbm.model import Tolerance, Truth
from pbm.protocol import Request

from .common import first_order_sample_bounds, params_key

Thruster = tuple[str, tuple[float, float], tuple[float, float]]


# -- scene data ------------------------------------------------------------------------------------------

def thrusters(params: dict) -> list[Thruster]:
    """(name, r body m, f body N) of every thruster, in the scenario's order."""
    return [(t["name"], (float(t["position"][0]), float(t["position"][1])),
             (float(t["force"][0]), float(t["force"][1]))) for t in params["thrusters"]]


def segment_thrusters(seg: dict) -> list[str]:
    """The thrusters a schedule segment switches on (``thrusters``; ``engines`` is pbm/1's older name)."""
    return list(seg.get("thrusters", seg.get("engines", [])))


def on_at(schedule: list[dict], t_s: float) -> set[str]:
    """Thrusters on at time t: a segment {start, end, thrusters} is on for start ≤ t < end."""
    return {name for seg in schedule if seg["start"] <= t_s < seg["end"] for name in segment_thrusters(seg)}


def _table(params: dict) -> dict[str, tuple[tuple[float, float], tuple[float, float]]]:
    return {name: (r, f) for name, r, f in thrusters(params)}


def _torque(table: dict, names) -> float:
    return sum(table[e][0][0] * table[e][1][1] - table[e][0][1] * table[e][1][0] for e in names)


def rigid2d_rhs(params: dict, on: set[str]) -> Callable:
    """y = (x, y, Ω, vx, vy, ω): positions first.  F = Σ R(Ω)f − k v, τ = Σ (r × f)_z + τ₀ − k ω."""
    m, I, k, tau0 = params["mass"], params["inertia"], params["kd"], params["applied_torque"]
    table = _table(params)
    fl = np.array([table[e][1] for e in sorted(on)]).reshape(-1, 2)
    tq = _torque(table, on)
    fsum = fl.sum(axis=0)

    def f(t, y):
        c, s = math.cos(y[2]), math.sin(y[2])
        fx = c * fsum[0] - s * fsum[1] - k * y[3]
        fy = s * fsum[0] + c * fsum[1] - k * y[4]
        return np.array([y[3], y[4], y[5], fx / m, fy / m, (tq + tau0 - k * y[5]) / I])

    return f


def rigid2d_jac(params: dict, on: set[str]) -> Callable:
    """∂f/∂y of :func:`rigid2d_rhs` (1/s): the drags −k/m, −k/I on the diagonal, ẋ = v, and ∂(R(Ω)F/m)/∂Ω."""
    m, I, k = params["mass"], params["inertia"], params["kd"]
    table = _table(params)
    F0, F1 = np.array([table[e][1] for e in sorted(on)]).reshape(-1, 2).sum(axis=0)

    def jac(t, y):
        c, s = math.cos(y[2]), math.sin(y[2])
        J = np.zeros((6, 6))
        J[0, 3] = J[1, 4] = J[2, 5] = 1.0
        J[3, 3] = J[4, 4] = -k / m
        J[5, 5] = -k / I
        J[3, 2], J[4, 2] = (-s * F0 - c * F1) / m, (c * F0 - s * F1) / m
        return J

    return jac


#: an explicit solver needs at least (drag rate × span)/3.3 steps, its stability bound on the real axis
#: (DOP853's); beyond this many drag time constants in a run LSODA (which switches to implicit BDF where the
#: problem is stiff) takes steps set by accuracy alone
STIFF_SPAN = 100.0


def stiffness(params: dict, span: float) -> float:
    """The drag's time constants in ``span`` seconds: max(k/m, k/I)·span."""
    return max(params["kd"] / params["mass"], params["kd"] / params["inertia"]) * span


def ode_method(params: dict, span: float) -> str:
    """solve_ivp's method for the body over ``span``: DOP853, or LSODA beyond :data:`STIFF_SPAN`."""
    return "LSODA" if stiffness(params, span) > STIFF_SPAN else "DOP853"


#: the truth's seconds per radian the body turns while a thrust turns with it (the ODE, e₁ and e₂ resolve every
#: turn of the force: 2.6 to 5 ms per radian measured on a loaded 2-core machine) and per piece of the schedule
SECONDS_PER_RADIAN = 5e-3
SECONDS_PER_PIECE = 0.05


def turn_bound(params: dict, T: float) -> float:
    """An upper bound on ∫|ω| dt over the pieces of [0, T] where a force pushes (rad): ω' = (τ − kω)/I with
    |τ| ≤ |τ₀| + Σ|r × f| keeps |ω(t)| ≤ min(|ω₀| + |τ|max·t/I, max(|ω₀|, |τ|max/k))."""
    table = _table(params)
    tau = abs(params["applied_torque"]) + sum(abs(r[0] * f[1] - r[1] * f[0]) for r, f in table.values())
    w0, k, inertia = abs(params["omega0"]), params["kd"], params["inertia"]
    cap = max(w0, tau / k) if k > 0 else math.inf
    total = 0.0
    for a, b, on in segments(params, T):
        if np.any(np.array([table[e][1] for e in on]).reshape(-1, 2).sum(axis=0) != 0):
            total += (b - a) * min(w0 + tau * b / inertia, cap)
    return total


def truth_cost(params: dict, T: float) -> tuple[float, str]:
    """(seconds, why) of the ODE truth and its tolerances over [0, T] (ModelSpec.truth_cost)."""
    turn = turn_bound(params, T)
    n = len(segments(params, T))
    return (SECONDS_PER_PIECE * n + SECONDS_PER_RADIAN * turn,
            f"the body turns up to {turn:.3g} rad while a thrust turns with it, over {n} piece{'s' * (n > 1)} of"
            " the schedule: the ODE and its error equations resolve every turn")


def segments(params: dict, T: float) -> list[tuple[float, float, set[str]]]:
    """[(a, b, thrusters on)] covering [0, T], cut wherever the schedule switches."""
    cuts = sorted({0.0, T, *[c for seg in params["schedule"] for c in (seg["start"], seg["end"]) if 0 < c < T]})
    return [(a, b, on_at(params["schedule"], a)) for a, b in zip(cuts[:-1], cuts[1:])]


def rhs_at(params: dict) -> Callable:
    """f(t, y) with the thrusters switched by the schedule (one rhs per thruster set)."""
    cache: dict[frozenset, Callable] = {}

    def f(t, y):
        on = frozenset(on_at(params["schedule"], t))
        if on not in cache:
            cache[on] = rigid2d_rhs(params, set(on))
        return cache[on](t, y)

    return f


def jac_at(params: dict) -> Callable:
    """∂f/∂y with the thrusters switched by the schedule (:func:`rigid2d_jac`, one per thruster set)."""
    cache: dict[frozenset, Callable] = {}

    def jac(t, y):
        on = frozenset(on_at(params["schedule"], t))
        if on not in cache:
            cache[on] = rigid2d_jac(params, set(on))
        return cache[on](t, y)

    return jac


def _y0(p: dict) -> np.ndarray:
    return np.array([*p["x0"], p["angle0"], *p["v0"], p["omega0"]], dtype=float)


# -- truths ----------------------------------------------------------------------------------------------

def _values(y_final: np.ndarray) -> dict[str, Any]:
    return {"final_position": [y_final[0], y_final[1], 0.0], "final_velocity": [y_final[3], y_final[4], 0.0],
            "final_angle": float(y_final[2]), "final_angular_velocity": float(y_final[5])}


def _truth(req: Request, series: np.ndarray) -> Truth:
    """Common part: values from the series' last row, tolerances from the variational equation."""
    p = req.params
    t = req.sample_times()
    breaks = [a for a, _, _ in segments(p, req.duration)[1:]]
    e1 = theory.leading_error(rhs_at(p), _y0(p), t, n_pos=3, breakpoints=breaks, cache_key=("rigid2d", params_key(p)),
                              method=ode_method(p, req.duration), jac=jac_at(p)) + late_switch_error(req)
    e2 = second_order_error(p, t)
    scale = float(np.abs(series).max())

    def lead(cols):  # |e₁| + dt·|e₂| at each sample: the error over dt, to second order
        return np.linalg.norm(e1[:, cols], axis=1) + req.dt * np.linalg.norm(e2[:, cols], axis=1)

    def tol(rows, cols, what):
        return _tolerance(float(lead(cols)[rows].max()), req.dt, req.steps, scale, what)

    last = slice(len(t) - 1, len(t))
    tol = {
        "position_error_final": tol(last, slice(0, 2), "position"),
        "position_error_max": tol(slice(None), slice(0, 2), "position over the run"),
        "velocity_error_final": tol(last, slice(3, 5), "velocity"),
        "angle_error_final": tol(last, slice(2, 3), "angle"),
        "angular_velocity_error_final": tol(last, slice(5, 6), "angular velocity"),
    }
    pos = np.column_stack([series[:, 0], series[:, 1], np.zeros(len(t))])
    vel = np.column_stack([series[:, 3], series[:, 4], np.zeros(len(t))])
    bounds = {key: first_order_sample_bounds(lead(cols), req.dt, req.steps, scale) for key, cols in (
        ("position", slice(0, 2)), ("velocity", slice(3, 5)), ("angle", slice(2, 3)),
        ("angular_velocity", slice(5, 6)))}
    return Truth(values=_values(series[-1]),
                 series={"position": pos, "velocity": vel, "angle": series[:, 2], "angular_velocity": series[:, 5]},
                 tolerances=tol, sample_bounds=bounds)


_E2_CACHE: dict[str, tuple[float, list]] = {}


def second_order_error(params: dict, times: np.ndarray) -> np.ndarray:
    """e₂(t) at ``times`` (k × 6): semi-implicit Euler's global error is dt·e₁ + dt²·e₂ + O(dt³).

    Write the slides' step as Φ_h(y) = y + h·f(y) + h²·g₂(y), g₂ = (a, 0) (x ← x + h·v + h²·a, v ← v + h·a),
    with local error h²·d₂ + h³·d₃, d₂ = (½a, −½ȧ), d₃ = (−ȧ/6, −ä/6) (against x + hv + ½h²a + h³ȧ/6 and
    v + ha + ½h²ȧ + h³ä/6).  Putting y + h·e₁ + h²·e₂ into the step and matching powers of h gives
    e₁' = J e₁ + d₂ (comparisons.theory) and

        e₂' = J e₂ + d₃ + g₂'·e₁ + ½ f''(e₁, e₁) − ½ e₁'',   e₁'' = f''(f, e₁) + J e₁' + (½ȧ, −½ä),

    along the exact motion (ȧ = (J f)_v, ä = (f''(f, f) + J J f)_v).  J and f'' are exact: the body's
    equations are linear but for the thrust's turn R(Ω)F, whose only second derivative is ∂²/∂Ω² = −R(Ω)F.
    Where e₁ vanishes (kd = 0 with a constant torque from rest: the angle's first-order error exactly
    cancels the one of turning the thrust) the error is dt²·e₂, which the first-order tolerance alone
    would miss.  Integrated by LSODA at rtol 1e-6 (it only sizes a tolerance; the drag may be stiff),
    piecewise between the thruster switches (each in its own time, :func:`comparisons.theory.solve_piece`),
    kept per parameters like the ODE."""
    key = params_key(params)
    T = float(times[-1])
    cached = _E2_CACHE.get(key)
    if cached is None or cached[0] < T:
        m, inertia, k, tau0 = params["mass"], params["inertia"], params["kd"], params["applied_torque"]
        table = _table(params)

        def rhs_for(on):
            F0, F1 = np.array([table[e][1] for e in on]).reshape(-1, 2).sum(axis=0)
            tq = _torque(table, on) + tau0
            J = np.zeros((6, 6))
            J[0, 3] = J[1, 4] = J[2, 5] = 1.0
            J[3, 3] = J[4, 4] = -k / m
            J[5, 5] = -k / inertia

            def rhs(_t, z):
                y, e1, e2 = z[:6], z[6:12], z[12:]
                c, s = math.cos(y[2]), math.sin(y[2])
                fx, fy_ = (c * F0 - s * F1) / m, (s * F0 + c * F1) / m  # R(Ω)F/m
                f = np.array([y[3], y[4], y[5], fx - k * y[3] / m, fy_ - k * y[4] / m, (tq - k * y[5]) / inertia])
                J[3, 2], J[4, 2] = -fy_, fx  # ∂(R(Ω)F/m)/∂Ω

                def second(u, w):  # f''(u, w): only ∂²(R(Ω)F/m)/∂Ω² = −R(Ω)F/m
                    return np.array([0.0, 0.0, 0.0, -fx, -fy_, 0.0]) * (u[2] * w[2])

                Jf = J @ f
                a_dot = Jf[3:]
                a_ddot = (second(f, f) + J @ Jf)[3:]
                d2 = np.concatenate([0.5 * f[3:], -0.5 * a_dot])
                d3 = np.concatenate([-a_dot / 6, -a_ddot / 6])
                e1p = J @ e1 + d2
                e1pp = second(f, e1) + J @ e1p + np.concatenate([0.5 * a_dot, -0.5 * a_ddot])
                g2e1 = np.concatenate([J[3:] @ e1, np.zeros(3)])
                e2p = J @ e2 + d3 + g2e1 + 0.5 * second(e1, e1) - 0.5 * e1pp
                return np.concatenate([f, e1p, e2p])

            return rhs

        def jac_for(on):  # where stiff, the block diagonal diag(J, J, J) of the Jacobian for BDF's Newton
            if ode_method(params, T) == "DOP853":  # iterations: the coupling is one way (y → e₁ → e₂), so
                return None  # they converge as with the whole Jacobian
            jac = rigid2d_jac(params, on)
            return lambda t, z: np.kron(np.eye(3), jac(t, z[:6]))

        # e₂'s sources hold r²-fold derivatives of the drag: where it is stiff its absolute tolerance is set
        # from its own size (comparisons.theory.solve_pieces; e₂ only sizes the dt² term of a tolerance)
        stiff = ode_method(params, T) != "DOP853"
        pieces = theory.solve_pieces([(a, b, rhs_for(on), jac_for(on)) for a, b, on in segments(params, T)
                                      if b - a > 1e-12 * T],  # a sliver between two switches: nothing happens in it
                                     np.concatenate([_y0(params), np.zeros(12)]), "LSODA", rtol=1e-6, atol=1e-10,
                                     scaled=(slice(6, 12), slice(12, 18)) if stiff else (), what="the second-order error e₂")
        cached = _E2_CACHE[key] = (T, pieces)
    out = np.zeros((len(times), 6))
    for a, b, sol in cached[1]:
        inside = (times >= a) & (times <= b)
        if inside.any():
            out[inside] = sol(times[inside]).T[:, 12:]
    return out


def _tolerance(norm: float, dt: float, steps: int, scale: float, what: str) -> Tolerance:
    """The lecture scheme's global error to second order, dt·(|e₁| + dt·|e₂|) ×1.25 (``norm`` = |e₁| + dt·|e₂|),
    plus rounding."""
    lead = norm * dt
    return Tolerance.of_rounding(theory.roundoff(steps, scale), max(scale, 1.0),
                                 f"{what}: semi-implicit Euler's global error dt·|e₁| + dt²·|e₂| = {lead:.3g} (e₁ and"
                                 f" e₂, its first- and second-order terms, from the variational equation along the"
                                 f" exact motion) ×{theory.REMAINDER_ALLOWANCE} for the O(dt³) remainder, plus"
                                 f" rounding", method=theory.REMAINDER_ALLOWANCE * lead)


def switch_step(b: float, dt: float) -> float:
    """The time of the first step k·dt ≥ b, as an implementation computes it (the product k·dt in floats):
    the step at which a schedule switch at b takes effect (on for start ≤ t < end, t = k·dt)."""
    k = max(0, math.ceil(b / dt))
    while k > 0 and (k - 1) * dt >= b:
        k -= 1
    while k * dt < b:
        k += 1
    return k * dt


def late_switch_error(req: Request) -> np.ndarray:
    """The leading error dt·e₁ adds where a thruster switch falls between steps, per unit dt (k × 6).

    A switch at b takes effect at the step t_k = k·dt ≥ b (:func:`switch_step`), so the step before it
    applies the old thrust for λ·dt = t_k − b too long: its velocity ends (a_old − a_new)·λ·dt off, ω by
    (α_old − α_new)·λ·dt (position and angle: O(dt²)), with a = R(Ω(b))·Σf/m and α = τ/I.  That first-order
    error is carried to each later sample t by the variational equation δ' = J δ along the exact motion
    (theory.jacobian).  Zero where every switch is a step time, as in the catalog's schedules.
    """
    p, dt, t = req.params, req.dt, req.sample_times()
    out = np.zeros((len(t), 6))
    pieces = segments(p, req.duration)
    table = _table(p)
    for (_a, b, old), (_b, _c, new) in itertools.pairwise(pieces):
        lam = (switch_step(b, dt) - b) / dt
        if lam == 0 or old == new:
            continue
        y_b = rigid2d_ode(p, np.array([b]))[0]
        c, s = math.cos(y_b[2]), math.sin(y_b[2])
        df = (np.array([table[e][1] for e in new]).reshape(-1, 2).sum(axis=0)
              - np.array([table[e][1] for e in old]).reshape(-1, 2).sum(axis=0))
        da = np.array([c * df[0] - s * df[1], s * df[0] + c * df[1]]) / p["mass"]
        dalpha = (_torque(table, new) - _torque(table, old)) / p["inertia"]
        delta = -lam * np.array([0.0, 0.0, 0.0, da[0], da[1], dalpha])
        later = t >= b
        if later.any():
            out[later] += _carried(p, b, y_b, delta, t[later])
    return out


def _carried(params: dict, b: float, y_b: np.ndarray, delta: np.ndarray, times: np.ndarray) -> np.ndarray:
    """δ(t) for t in ``times`` (≥ b) from δ(b) = delta by δ' = J(y(t)) δ along the exact motion from y(b)."""
    f, jac = rhs_at(params), jac_at(params)

    def rhs(t, z):
        return np.concatenate([f(t, z[:6]), jac(t, z[:6]) @ z[6:]])

    cuts = sorted({b, float(times[-1]), *[c for seg in params["schedule"] for c in (seg["start"], seg["end"])
                                          if b < c < times[-1]]})
    z = np.concatenate([y_b, delta])
    out = np.empty((len(times), 6))
    for a, e in itertools.pairwise(cuts):
        sol, z_end = theory.solve_piece(rhs, a, e, z, ode_method(params, float(times[-1])), rtol=1e-9, atol=1e-12,
                                        what="the late switch's error", sliver=1e-12 * float(times[-1]))
        inside = (times >= a) & (times <= e)
        if inside.any():
            out[inside] = sol(times[inside]).T[:, 6:]
        z = z_end
    if len(cuts) == 1:  # every time is b itself
        out[:] = delta
    return out


def closed_form_why_not(params: dict, T: float) -> str | None:
    """None when the closed form holds over [0, T]: the thrusters on never change, and either nothing
    pushes or nothing turns (no torque from any source and ω₀ = 0); else the reason."""
    sets = {frozenset(on) for _, _, on in segments(params, T)}
    if len(sets) > 1:
        return "the thrusters switch during the run"
    on = next(iter(sets))
    table = _table(params)
    force = np.array([table[e][1] for e in on]).reshape(-1, 2).sum(axis=0)
    if np.any(force != 0) and (_torque(table, on) + params["applied_torque"] != 0 or params["omega0"] != 0):
        return "the body turns while the thrusters push"
    return None


def rigid2d_closed(params: dict, t: np.ndarray) -> np.ndarray:
    """Closed form where :func:`closed_form_why_not` holds.

    Linear drag with constant force F (world, R(Ω₀)·Σf) and torque τ: u(t) = (F/k)(1 − e^(−kt/m)) +
    u₀e^(−kt/m), s(t) = s₀ + (F/k)t + (u₀ − F/k)(m/k)(1 − e^(−kt/m)); the same with (τ, I) for (Ω, ω),
    evaluated as ``drag_1d`` writes them (no F/k: any k ≥ 0, k = 0 the parabola).
    """
    why = closed_form_why_not(params, float(t[-1]))
    if why is not None:
        raise ValueError(f"no closed form: {why} (use the rigid2d_ode truth)")
    on = next(iter({frozenset(o) for _, _, o in segments(params, float(t[-1]))}))
    m, I, k, tau0 = params["mass"], params["inertia"], params["kd"], params["applied_torque"]
    table = _table(params)
    torque = _torque(table, on)
    F_local = np.array([table[e][1] for e in on]).reshape(-1, 2).sum(axis=0)
    c, s = math.cos(params["angle0"]), math.sin(params["angle0"])
    F = np.array([c * F_local[0] - s * F_local[1], s * F_local[0] + c * F_local[1]])

    def drag_1d(s0, u0, force, inertia):
        # with z = kt/m: u = u₀e^(−z) + (F t/m)·φ₁(z), s = s₀ + u₀t·φ₁(z) + (F t²/m)·φ₂(z), the forms above
        # divided out so that no F/k appears: exact at k = 0 (φ₁ = 1, φ₂ = ½) and free of cancellation and
        # overflow for any k ≥ 0 (a tiny k, kt/m ≪ 1, is the drag-free parabola to rounding)
        z = k * t / inertia
        return (s0 + u0 * t * _phi1(z) + force / inertia * t * t * _phi2(z),
                u0 * np.exp(-z) + force / inertia * t * _phi1(z))

    x, vx = drag_1d(params["x0"][0], params["v0"][0], F[0], m)
    y, vy = drag_1d(params["x0"][1], params["v0"][1], F[1], m)
    ang, w = drag_1d(params["angle0"], params["omega0"], torque + tau0, I)
    return np.column_stack([x, y, ang, vx, vy, w])


def _phi1(z: np.ndarray) -> np.ndarray:
    """(1 − e^(−z))/z, 1 at z = 0 (expm1: no cancellation at small z)."""
    z = np.asarray(z, dtype=float)
    small = z < 1e-300
    return np.where(small, 1.0, -np.expm1(-z) / np.where(small, 1.0, z))


def _phi2(z: np.ndarray) -> np.ndarray:
    """(z − 1 + e^(−z))/z², ½ at z = 0: its Taylor series Σ (−z)ⁿ/(n + 2)! below z = ½ (24 terms, the
    remainder under 1e-30), the expression itself above (the cancellation there costs a few ulps)."""
    z = np.asarray(z, dtype=float)
    series, term = np.zeros_like(z), np.full_like(z, 0.5)
    zs = np.minimum(z, 0.5)
    for n in range(24):
        series += term
        term = term * (-zs) / (n + 3)
    big = np.maximum(z, 0.5)
    return np.where(z < 0.5, series, (big + np.expm1(-big)) / (big * big))


_ODE_CACHE: dict[tuple[str, float], tuple[float, list]] = {}


def rigid2d_ode(params: dict, t: np.ndarray, rtol: float = 1e-12) -> np.ndarray:
    """The rigid body ODE solved piecewise between thruster switches at rtol 1e-12, by DOP853 or, where the
    drag is stiff, LSODA with the exact Jacobian (:func:`ode_method`).

    The dense solution depends on the parameters only, so it is kept and reused for every dt."""
    key = (params_key(params), rtol)
    cached = _ODE_CACHE.get(key)
    if cached is None or cached[0] < t[-1]:
        y = _y0(params)
        pieces = []
        method = ode_method(params, float(t[-1]))
        for a, b, on in segments(params, float(t[-1])):
            sol, y = theory.solve_piece(rigid2d_rhs(params, on), a, b, y, method, rtol=rtol, atol=rtol * 1e-2,
                                        jac=rigid2d_jac(params, on), what="the rigid body ODE",
                                        sliver=1e-12 * float(t[-1]))
            pieces.append((a, b, sol))
        cached = _ODE_CACHE[key] = (float(t[-1]), pieces)
    out = np.empty((len(t), 6))
    for a, b, sol in cached[1]:
        inside = (t >= a) & (t <= b)
        if inside.any():
            out[inside] = sol(t[inside]).T
    return out


def _solver_note(req: Request) -> str:
    """Which solver the tolerances' variational equations (and the ODE truth) used, and why."""
    k = stiffness(req.params, req.duration)
    if ode_method(req.params, req.duration) != "DOP853":
        return (f"the drag is stiff (max(k/m, k/I)·T = {k:.3g} > {STIFF_SPAN:g} time constants): the equations are"
                " integrated by LSODA (implicit BDF where stiff)")
    return f"the equations are integrated by DOP853 (max(k/m, k/I)·T = {k:.3g} ≤ {STIFF_SPAN:g}: not stiff)"


def closed_form_truth(req: Request) -> Truth:
    tr = _truth(req, rigid2d_closed(req.params, req.sample_times()))
    if ode_method(req.params, req.duration) != "DOP853":
        tr.notes.append(f"the closed form; for the tolerances {_solver_note(req)}")
    return tr


def ode_truth(req: Request) -> Truth:
    tr = _truth(req, rigid2d_ode(req.params, req.sample_times()))
    tr.notes.append(f"no closed form: the ODE at rtol 1e-12, piecewise between thruster switches; {_solver_note(req)}"
                    " (checked against the closed form on hovercraft_straight in the tests)")
    return tr
