"""The 2D rigid body and the hovercraft (slides §1.5, §1.6, ``CHovercraft::simulate``).

State y = (x, y, Ω, vx, vy, ω).  Each step the thrusters that are on push with their body-frame forces
fᵢ at body-frame points rᵢ:  F = Σ R(Ω)fᵢ − k·v,  τ = Σ (rᵢ × fᵢ)_z + τ₀ − k·ω,  then semi-implicit Euler.
The thrusters (name, r, f) are scene data in the scenario file; a schedule switches them on for
start ≤ t < end.

Truths: a closed form where nothing turns the body while it is pushed (every thruster set constant over
the run, and either no thrust or no torque from any source with ω₀ = 0; any initial angle); elsewhere
the ODE solved by DOP853 at rtol 1e-12 between thruster switches.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from comparisons import theory
from comparisons.criteria import criterion, traj_array
from pbm import mutation
from pbm.model import (
    DocExample,
    Metric,
    ModelSpec,
    ParamSpec,
    Plot,
    Scheme,
    Shape,
    Signature,
    Tolerance,
    Truth,
    TruthCheck,
)
from pbm.protocol import Request

from .common import (
    RUN_SITES,
    SAMPLE_TIMES,
    SAMPLES_JUDGED_ONE_BY_ONE,
    final_error,
    first_order_sample_bounds,
    nonnegative,
    params_key,
    positive,
    series_err,
    series_error,
    vec_err,
)

VEC3 = (3,)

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
    e1 = theory.leading_error(rhs_at(p), _y0(p), t, n_pos=3, breakpoints=breaks,
                              cache_key=("rigid2d", params_key(p))) + late_switch_error(req)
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
    piecewise between the thruster switches, kept per parameters like the ODE."""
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

        z = np.concatenate([_y0(params), np.zeros(12)])
        pieces = []
        for a, b, on in segments(params, T):
            if b - a <= 1e-12 * T:  # a sliver between two switches: nothing happens in it
                continue
            sol = solve_ivp(rhs_for(on), (a, b), z, method="LSODA", rtol=1e-6, atol=1e-10, dense_output=True)
            pieces.append((a, b, sol.sol))
            z = sol.y[:, -1]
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
    f = rhs_at(params)

    def rhs(t, z):
        return np.concatenate([f(t, z[:6]), theory.jacobian(f, t, z[:6]) @ z[6:]])

    cuts = sorted({b, float(times[-1]), *[c for seg in params["schedule"] for c in (seg["start"], seg["end"])
                                          if b < c < times[-1]]})
    z = np.concatenate([y_b, delta])
    out = np.empty((len(times), 6))
    for a, e in itertools.pairwise(cuts):
        sol = solve_ivp(rhs, (a, e), z, method="DOP853", rtol=1e-9, atol=1e-12, dense_output=True)
        inside = (times >= a) & (times <= e)
        if inside.any():
            out[inside] = sol.sol(times[inside]).T[:, 6:]
        z = sol.y[:, -1]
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
    """The rigid body ODE solved piecewise between thruster switches with DOP853 at rtol 1e-12.

    The dense solution depends on the parameters only, so it is kept and reused for every dt."""
    key = (params_key(params), rtol)
    cached = _ODE_CACHE.get(key)
    if cached is None or cached[0] < t[-1]:
        y = _y0(params)
        pieces = []
        for a, b, on in segments(params, float(t[-1])):
            sol = solve_ivp(rigid2d_rhs(params, on), (a, b), y, method="DOP853", rtol=rtol, atol=rtol * 1e-2,
                            dense_output=True)
            pieces.append((a, b, sol.sol))
            y = sol.y[:, -1]
        cached = _ODE_CACHE[key] = (float(t[-1]), pieces)
    out = np.empty((len(t), 6))
    for a, b, sol in cached[1]:
        inside = (t >= a) & (t <= b)
        if inside.any():
            out[inside] = sol(t[inside]).T
    return out


def closed_form_truth(req: Request) -> Truth:
    return _truth(req, rigid2d_closed(req.params, req.sample_times()))


def ode_truth(req: Request) -> Truth:
    tr = _truth(req, rigid2d_ode(req.params, req.sample_times()))
    tr.notes.append("no closed form: DOP853 at rtol 1e-12, piecewise between engine switches"
                    " (checked against the closed form on hovercraft_straight in the tests)")
    return tr


# -- grading: the integrator's signature, and the hovercraft with one thing wrong -------------------------

def scheme_predictions(request: Request) -> dict[str, dict[str, np.ndarray]]:
    """scheme → {series key → dt·e₁ at the sample times} (comparisons.theory.leading_errors), each with the
    error every step-based scheme makes alike where a thruster switch falls between steps
    (:func:`late_switch_error`, as the truth's tolerance has it)."""
    p, t, dt = request.params, request.sample_times(), request.dt
    cuts = sorted({c for seg in p["schedule"] for c in (seg["start"], seg["end"]) if 0 < c < t[-1]})
    out = {}
    zeros = np.zeros((len(t), 1))
    late = late_switch_error(request)
    for scheme, e in theory.leading_errors(rhs_at(p), _y0(p), t, n_pos=3, breakpoints=cuts).items():
        e = (e + late) * dt
        out[scheme] = {"position": np.hstack([e[:, :2], zeros]), "velocity": np.hstack([e[:, 3:5], zeros]),
                       "angle": e[:, 2], "angular_velocity": e[:, 5]}
    return out


# -- grading: the mistake operators' sites of CHovercraft::simulate (pbm.mutation) --------------------------

SITES = (
    mutation.term("hover.drag_v", "the drag on v", "F −= k_d·v"),
    mutation.term("hover.drag_w", "the drag on ω", "τ −= k_d·ω"),
    mutation.term("hover.drag", "the drag (on v and on ω)", "F −= k_d·v and τ −= k_d·ω", ops=("sign", "dropped")),
    mutation.choice("hover.drag_law", "the drag law", "linear drag: F −= k_d·v and τ −= k_d·ω",
                    ("quadratic_v", "with a quadratic drag −k_d·|v|·v on v in place of the linear −k_d·v"),
                    ("quadratic", "with quadratic drags −k_d·|v|·v and −k_d·|ω|·ω in place of the linear ones")),
    mutation.choice("hover.rotate", "the thrusters' forces", "F = Σ R(Ω)·f, R(Ω) = [[cos Ω, −sin Ω], [sin Ω, cos Ω]]",
                    ("local", "with the thrusters' forces left in the body frame (not turned by R(Ω))"),
                    ("inverse", "with the thrusters' forces turned the other way, by R(−Ω)"),
                    ("degrees", "with the angle Ω converted as if it were in degrees (cos(Ω·π/180)): Ω is in"
                                " radians")),
    mutation.coupled("hover.rotation", "the rotation R(Ω)·f", "(f_x, f_y) ← (cos Ω·f_x − sin Ω·f_y,"
                     " sin Ω·f_x + cos Ω·f_y), both from the f before the turn", first="f_x", rest="f_y",
                     components=("x", "y")),
    mutation.order("hover.torque", "the cross product r × f", "τ = Σ (r × f)_z = Σ (r_x·f_y − r_y·f_x)"),
    mutation.choice("hover.torque_term", "the cross product r × f", "(r × f)_z = r_x·f_y − r_y·f_x",
                    ("sign", "with r_x·f_y + r_y·f_x (the sign of the second term reversed)")),
    mutation.choice("hover.torque_sign", "the thrusters' torques", "τ = Σ (r × f)_z, each with its sign (a thruster"
                    " on the left turns the craft the other way)", ("magnitude", ("with each torque taken as |r × f|"
                                                                                 " (its sign lost)"))),
    mutation.choice("hover.torque_frame", "the torque's frame", "τ = Σ (r × f)_z with r and f both in the body frame",
                    ("world", ("with each torque taken from the force already turned into the world frame"
                              " (r × R(Ω)·f)"))),
    mutation.term("hover.applied", "the applied torque", "τ = applied_torque + Σ (r × f)_z", ops=("sign", "dropped")),
    mutation.choice("hover.schedule", "the schedule's bounds", "a segment fires while start ≤ t < end",
                    ("end_included", "with a segment also firing at its end (start ≤ t ≤ end)"),
                    ("start_excluded", "with a segment firing for start < t ≤ end"),
                    ("no_end", "with every thruster left on after its segment's end")),
    mutation.index("hover.switch_time", "the time the thrusters are switched at", "at step k the thrusters on at"
                   " t = k·dt (the time before the step) fire"),
    mutation.choice("hover.update", "the update order", "v ← v + (dt/m)·F, x ← x + dt·v, ω ← ω + (dt/I)·τ,"
                    " Ω ← Ω + dt·ω, each position with the new velocity",
                    ("explicit", "with x and Ω moved by the velocities from before the step (explicit Euler)"),
                    ("explicit_x", "with x moved by the velocity from before the step"),
                    ("explicit_angle", "with Ω moved by the angular velocity from before the step"),
                    ("trapezoid", "with x and Ω moved by the mean of the velocities before and after the step"),
                    ("trapezoid_x", "with x moved by the mean of the velocities before and after the step"),
                    ("trapezoid_angle", ("with Ω moved by the mean of the angular velocities before and after the"
                                        " step")),
                    ("taylor", "with an extra ½·(F/m)·dt² in the position update (x ← x + v·dt + ½·a·dt²)"),
                    ("stale_v", "with v never updated (x moved by v₀ all along)"),
                    ("stale_omega", "with ω never updated (Ω turned by ω₀ all along)")),
    mutation.choice("hover.inertia", "the moment of inertia", "ω ← ω + (dt/I)·τ",
                    ("mass", "with the mass m in place of the moment of inertia I"),
                    ("dropped", "without dividing by I (ω ← ω + τ·dt)")),
    mutation.choice("hover.mass", "the mass", "v ← v + (dt/m)·F", ("dropped", "without dividing by m (v ← v + F·dt)")),
    *RUN_SITES,
)


def _wrapped(_params: dict, values: dict, trajectory: dict | None) -> tuple[dict, dict | None]:
    """The angle reported in (−π, π] (a program that wraps Ω)."""
    wrap = lambda a: float(math.remainder(a, 2 * math.pi))
    v = {**values, "final_angle": wrap(values["final_angle"])}
    t = None if trajectory is None else {**trajectory, "angle": [wrap(a) for a in trajectory["angle"]]}
    return v, t


MORE = (mutation.Operator("angle_wrapped", "rigid_body_2d", "your angles are the right ones kept in (−π, π]: the"
                          " protocol asks Ω itself, which turns past ±π (Ω ← Ω + dt·ω, unwrapped)",
                          "your angles are the right ones kept in (−π, π]: the protocol asks Ω itself, unwrapped",
                          answer=_wrapped, family="convention"),)

#: the constants a hovercraft program might hard-code, and the course's own values
CONSTANTS = {"kd": ("k_d", "N·s/m"), "mass": ("m", "kg"), "inertia": ("I", "kg·m²"), "x0": ("x₀", "m"),
             "v0": ("v₀", "m/s"), "angle0": ("Ω₀", "rad"), "omega0": ("ω₀", "rad/s")}
WRITTEN = (
    mutation.Written("kd", 0.3, "k_d = 0.3 N·s/m", "the course's C++ code"),
    mutation.Written("kd", 0.5, "k_d = 0.5 N·s/m", "the slides"),
    mutation.Written("mass", 1.0, "m = 1 kg", "the slides"),
    mutation.Written("inertia", 1.0, "I = 1 kg·m²", "the slides"),
    mutation.Written("inertia", lambda p: 1.0 / p["kd"] if p["kd"] else p["inertia"], "I = 1/k_d"),
    mutation.Written("x0", [0.0, 0.0], "x₀ = 0"), mutation.Written("v0", [0.0, 0.0], "v₀ = 0"),
    mutation.Written("angle0", 0.0, "Ω₀ = 0"), mutation.Written("omega0", 0.0, "ω₀ = 0"),
)


# -- hard case: stiff drag ---------------------------------------------------------------------------------

def stiff_drag(hc, request, rec, traj):
    """finite; |v| ≤ 2|F|/kd at every step (semi-implicit Euler: iff dt ≤ 2m/kd)."""
    p = request.params
    table = _table(p)
    on = {e for seg in p["schedule"] for e in segment_thrusters(seg)}
    F = np.array([table[e][1] for e in on]).reshape(-1, 2).sum(axis=0)
    v_term = float(np.linalg.norm(F)) / float(p["kd"])
    v = traj_array(traj, "velocity")
    m = {"kd_dt_over_m": float(p["kd"]) * request.dt / float(p["mass"]), "terminal_speed": v_term}
    if v is None:
        return [criterion("trajectory", math.nan, math.nan, False, "the engine returned no velocity trajectory")], m
    vmax = float(np.max(np.linalg.norm(v, axis=1)))
    m["speed_max"] = vmax
    m["final_speed_rel_error"] = abs(float(np.linalg.norm(v[-1])) - v_term) / v_term
    return [criterion("bounded", vmax, 2 * v_term, vmax <= 2 * v_term,
                      "|v| ≤ 2·|F|/kd at every step (m/s); the exact speed rises monotonically to |F|/kd")], m


class RigidBody2D(ModelSpec):
    name = "rigid_body_2d"
    title = "The 2D rigid body and the hovercraft (§1.6)"
    lecture = "1.5–1.6"
    order = 11
    time_stepped = True
    params = {
        "mass": positive("kg", "mass"),
        "inertia": positive("kg*m^2", "moment of inertia about z"),
        "kd": nonnegative("N*s/m", "linear drag coefficient on v (and N·m·s on ω)"),
        "x0": ParamSpec("m", "initial position"),
        "v0": ParamSpec("m/s", "initial velocity"),
        "angle0": ParamSpec("rad", "initial angle Ω"),
        "omega0": ParamSpec("rad/s", "initial angular velocity ω"),
        "applied_torque": ParamSpec("N*m", "constant extra torque"),
        "thrusters": ParamSpec("", "the thrusters: name, position r (m) and force f (N) in the body frame"),
        "schedule": ParamSpec("", "thruster schedule: segments {start, end (s), thrusters}, on for start ≤ t < end"),
    }
    values = {"final_position": Shape(VEC3, "m", "(x, y, 0) after the last step"),
              "final_velocity": Shape(VEC3, "m/s", "(vx, vy, 0) after the last step"),
              "final_angle": Shape((), "rad", "angle Ω after the last step"),
              "final_angular_velocity": Shape((), "rad/s", "angular velocity ω after the last step")}
    trajectory = {"t": Shape(("k",), "s", "sample times"),
                  "position": Shape(("k", 3), "m", "(x, y, 0) at each sample"),
                  "velocity": Shape(("k", 3), "m/s", "(vx, vy, 0) at each sample"),
                  "angle": Shape(("k",), "rad", "Ω at each sample"),
                  "angular_velocity": Shape(("k",), "rad/s", "ω at each sample")}
    truths = {"rigid2d_closed_form": closed_form_truth, "rigid2d_ode": ode_truth}
    truth_checks = {name: TruthCheck(
        "tests/test_truths_everywhere.py::test_rigid_body_truths_against_an_independent_integration",
        "a Radau or LSODA solution of the rigid-body ODE at rtol 1e-10, over draws of every documented parameter")
        for name in truths}
    general_truth = "rigid2d_ode"
    metrics = (
        final_error("position", "m", "x"),
        final_error("velocity", "m/s", "v"),
        series_error("position", "m", "x"),
        series_error("velocity", "m/s", "v", informational=SAMPLES_JUDGED_ONE_BY_ONE),
        Metric("angle_error_final", "rad", "|Ω − Ω_true| at the final time",
               lambda i: vec_err([i.values.get("final_angle", math.nan)], [i.truth.values["final_angle"]]),
               value_keys=("final_angle",)),
        Metric("angular_velocity_error_final", "rad/s", "|ω − ω_true| at the final time",
               lambda i: vec_err([i.values.get("final_angular_velocity", math.nan)],
                                 [i.truth.values["final_angular_velocity"]]),
               value_keys=("final_angular_velocity",), series="angular_velocity"),
        Metric("angle_error_max", "rad", "max over the samples of |Ω − Ω_true|",
               lambda i: series_err(i.trajectory, i.truth.series, "angle"), series="angle",
               informational=SAMPLES_JUDGED_ONE_BY_ONE),
    )
    primary = ("position_error_max", 1e-3)
    plot = Plot("position", "path", path=True, feedback=("angle", "position"))
    schemes = (Scheme("semi_implicit_euler", "the slides' semi-implicit Euler (CHovercraft::simulate, §1.6)"),)
    fidelity = (("final_position", "final_velocity", "final_angle", "final_angular_velocity"),
                ("position", "velocity", "angle", "angular_velocity"))
    course_floats = {"kd": "the course's CHovercraft declares k_d (float k_d)"}
    signature = Signature(("position", "velocity", "angle", "angular_velocity"), scheme_predictions)
    # -- mistake operators (pbm.mutation) --
    sites = SITES
    more_operators = MORE
    constants = CONSTANTS
    exchangeable = (("mass", "inertia"),)
    constants_written = WRITTEN
    informational = SAMPLE_TIMES
    hard_cases = {"stiff_drag": stiff_drag}
    example = DocExample("hovercraft_turn", 1e-3, 3e-3)
    doc = """\
### `rigid_body_2d` — the 2D rigid body and the hovercraft (§1.5, §1.6)

params: `mass` (kg), `inertia` (kg·m²), `kd` (drag, N·s/m on v and N·m·s on ω), `x0`, `v0` (2-vectors),
`angle0` (Ω, rad), `omega0` (ω, rad/s), `applied_torque` (a constant torque, N·m), `thrusters` (a list of
`{"name": …, "position": [x, y], "force": [x, y]}` in the hovercraft's local frame) and `schedule` (a list
of segments `{"start": s, "end": s, "thrusters": [names]}`; each segment also lists the same names under
`"engines"`, the key of earlier versions of this protocol).

The thrusters of every catalog scenario are the slides' (`Hovercraft.cpp`), in this order:

| thruster | r (where the force acts, m) | f (the force, N) |
|---|---|---|
| `LEFT_THRUST` | (−1, −1) | (0, 1) |
| `RIGHT_THRUST` | (1, −1) | (0, 1) |
| `RIGHT_SIDE` | (1, 1) | (−1, 0) |
| `FRONT_BRAKE` | (0, 1.5) | (0, −1) |
| `LEFT_SIDE` | (−1, 1) | (1, 0) |

At step k (k = 0 … steps − 1, time `t = k·dt`) a thruster is on if some segment has
`start ≤ t < end` and lists it. Then, exactly as `CHovercraft::simulate`:

1. `F = Σ R(Ω)·f` over the thrusters that are on, with `R(Ω) = [[cos Ω, −sin Ω], [sin Ω, cos Ω]]`;
2. `τ = applied_torque + Σ (r × f)_z = applied_torque + Σ (r_x f_y − r_y f_x)` (in the local frame);
3. drag: `F ← F − kd·v`, `τ ← τ − kd·ω`;
4. `v ← v + (dt/m)·F`, `x ← x + dt·v`, `ω ← ω + (dt/I)·τ`, `Ω ← Ω + dt·ω`.

values: `final_position`, `final_velocity` (as 3-vectors (x, y, 0)), `final_angle`,
`final_angular_velocity` · trajectory: `t`, `position`, `velocity` (k × 3, z = 0), `angle`,
`angular_velocity` (k numbers).
"""

    def derive(self, params: dict) -> dict:
        """Each schedule segment lists its thrusters under both ``thrusters`` and ``engines`` (pbm/1)."""
        out = dict(params)
        out["schedule"] = [{**seg, "thrusters": segment_thrusters(seg), "engines": segment_thrusters(seg)}
                           for seg in params["schedule"]]
        return out

    def validate(self, params: dict) -> None:
        names = [t.get("name") for t in params["thrusters"]]
        for t in params["thrusters"]:
            if not isinstance(t.get("name"), str) or len(t.get("position", [])) != 2 or len(t.get("force", [])) != 2:
                raise ValueError("each thruster needs a name, a 2-vector position (m) and a 2-vector force (N),"
                                 f" got {t!r}")
        for seg in params["schedule"]:
            if not {"start", "end"} <= set(seg):
                raise ValueError(f"each schedule segment needs start and end (s), got {seg!r}")
            for name in segment_thrusters(seg):
                if name not in names:
                    raise ValueError(f"unknown hovercraft thruster {name!r} (thrusters: {', '.join(names)})")

    def why_not(self, truth: str, request: Request) -> str | None:
        if truth == "rigid2d_closed_form":
            return closed_form_why_not(request.params, request.duration)
        return None


SPEC = RigidBody2D()
