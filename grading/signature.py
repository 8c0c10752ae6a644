"""What a trajectory's error says about the integrator that made it, and where it first goes wrong.

A first-order scheme's global error is dt·e₁(t) + O(dt²), with e₁ from the variational equation of
:func:`comparisons.theory.leading_error` and the scheme's local error coefficients
(:data:`comparisons.theory.SCHEMES`).  :func:`predictions` gives each scheme's dt·e₁ at a request's
sample times; :func:`analyse` compares a student's error with them (signed ratio, relative
residual) and with the error at dt/2 (the observed order), and names the best match:
"your free fall error has the sign and order of explicit Euler".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from comparisons import theory
from comparisons.truths import Truth, rigid2d_rhs
from pbm.protocol import Request
from reference_impl.rigid2d import engines_on_at

SCHEME_NAMES = {"semi_implicit_euler": "semi-implicit Euler", "explicit_euler": "explicit Euler",
                "position_first_euler": "position-first Euler"}

SCHEME_HINTS = {
    "explicit_euler": "you move x with the velocity from before the step; the lecture updates v first"
                      " (v ← v + a·dt) and then moves x with the new v (x ← x + v·dt)",
    "position_first_euler": "you move x with the old velocity and then update v from the new position;"
                            " the lecture updates v first and then moves x with the new v",
}

#: models whose trajectory error the signature can explain (series keys compared)
SERIES_KEYS = {
    "particle": ("position", "velocity"),
    "rigid_body_2d": ("position", "velocity", "angle", "angular_velocity"),
}

MATCH_RESIDUAL = 0.25  # relative residual below which an error "has the signature" of a scheme
TIE = 0.01  # schemes whose predictions differ by less than this (relative) are indistinguishable here


def predictions(request: Request) -> dict[str, dict[str, np.ndarray]]:
    """scheme → {series key → dt·e₁ at the sample times}, for the models in :data:`SERIES_KEYS`."""
    p, t, dt = request.params, request.sample_times(), request.dt
    out: dict[str, dict[str, np.ndarray]] = {}
    if request.model == "particle":
        # constant acceleration: ȧ = 0, so the variational equation gives e₁ = (c_x·g·t, 0) in closed
        # form (theory.leading_error agrees; the tests check it)
        g = np.asarray(p["g"], dtype=float)
        for scheme, (cx, _cv) in theory.SCHEMES.items():
            out[scheme] = {"position": cx * np.outer(t, g) * dt, "velocity": np.zeros((len(t), 3))}
    elif request.model == "rigid_body_2d":
        y0 = np.array([*p["x0"], p["angle0"], *p["v0"], p["omega0"]], dtype=float)
        cuts = sorted({c for seg in p["schedule"] for c in (seg["start"], seg["end"]) if 0 < c < t[-1]})
        rhs_by_engines: dict[frozenset, Any] = {}

        def f(tt: float, y: np.ndarray) -> np.ndarray:
            on = frozenset(engines_on_at(p["schedule"], tt))
            if on not in rhs_by_engines:
                rhs_by_engines[on] = rigid2d_rhs(p, set(on))
            return rhs_by_engines[on](tt, y)

        zeros = np.zeros((len(t), 1))
        for scheme, e in leading_errors(f, y0, t, n_pos=3, breakpoints=cuts).items():
            e = e * dt
            out[scheme] = {"position": np.hstack([e[:, :2], zeros]), "velocity": np.hstack([e[:, 3:5], zeros]),
                           "angle": e[:, 2], "angular_velocity": e[:, 5]}
    return out


def leading_errors(f, y0: np.ndarray, times: np.ndarray, n_pos: int,
                   breakpoints: list[float] | None = None) -> dict[str, np.ndarray]:
    """e₁(t) of every scheme in :data:`comparisons.theory.SCHEMES` in one integration.

    The same variational equation as :func:`comparisons.theory.leading_error` (one copy of e₁ per scheme
    riding on one solution y and one Jacobian per evaluation); the tests check it against that function.
    """
    from scipy.integrate import solve_ivp

    schemes = list(theory.SCHEMES)
    n, m = len(y0), len(schemes)
    coef = np.array([theory.SCHEMES[s] for s in schemes])

    def rhs(t, z):
        y = z[:n]
        fy = f(t, y)
        J = theory.jacobian(f, t, y)
        ydd = J @ fy
        out = [fy]
        for i in range(m):
            src = np.empty(n)
            src[:n_pos] = coef[i, 0] * fy[n_pos:]
            src[n_pos:] = coef[i, 1] * ydd[n_pos:]
            out.append(J @ z[n * (i + 1): n * (i + 2)] + src)
        return np.concatenate(out)

    edges = sorted({0.0, float(times[-1]), *[b for b in (breakpoints or []) if 0 < b < times[-1]]})
    z = np.concatenate([np.asarray(y0, float), np.zeros(n * m)])
    res = np.empty((len(times), n * m))
    for a, b in zip(edges[:-1], edges[1:]):
        inside = (times >= a) & (times <= b)
        sol = solve_ivp(rhs, (a, b), z, method="DOP853", rtol=1e-10, atol=1e-13, dense_output=True)
        if inside.any():
            res[inside] = sol.sol(times[inside]).T[:, n:]
        z = sol.y[:, -1]
    return {s: res[:, n * i: n * (i + 1)] for i, s in enumerate(schemes)}


def error_series(traj: dict[str, Any] | None, truth: Truth, keys: tuple[str, ...]) -> dict[str, np.ndarray] | None:
    """student − truth for each series key, or None if the trajectory lacks them."""
    if not traj:
        return None
    out = {}
    for k in keys:
        if k not in traj or k not in truth.series:
            return None
        a, b = np.asarray(traj[k], dtype=float), np.asarray(truth.series[k], dtype=float)
        if a.shape != b.shape:
            return None
        out[k] = a - b
    return out


def _flat(d: dict[str, np.ndarray], keys: tuple[str, ...]) -> np.ndarray:
    return np.concatenate([np.ravel(d[k]) for k in keys])


def _final(d: dict[str, np.ndarray], keys: tuple[str, ...]) -> np.ndarray:
    return np.concatenate([np.ravel(d[k][-1]) for k in keys])


@dataclass
class Signature:
    """The verdict on one trajectory's error."""

    best: str | None  # scheme key matched, or None
    ties: list[str]
    ratio: float  # signed projection of the error on the best scheme's prediction
    residual: float  # ‖E − P‖ / ‖P‖ for the best scheme
    order: float | None  # log2(|E(dt)| / |E(dt/2)|) at the final time
    exact: bool  # the error is at round-off level
    message: str

    def to_json(self) -> dict[str, Any]:
        return {"best": self.best, "ties": self.ties, "ratio": _num(self.ratio), "residual": _num(self.residual),
                "order": _num(self.order), "exact": self.exact, "message": self.message}


def _num(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def analyse(label: str, model: str, err: dict[str, np.ndarray], preds: dict[str, dict[str, np.ndarray]],
            err_half: dict[str, np.ndarray] | None, roundoff: float) -> Signature:
    """Name the scheme whose predicted error the student's error ``err`` matches (see module doc)."""
    keys = SERIES_KEYS[model]
    E = _flat(err, keys)
    order = None
    if err_half is not None:
        a, b = np.linalg.norm(_final(err, keys)), np.linalg.norm(_final(err_half, keys))
        if a > roundoff and b > 0:
            order = math.log2(a / b)
    if np.linalg.norm(E, np.inf) <= roundoff:
        return Signature(None, [], 0.0, 0.0, order, True,
                         f"your {label} error is at round-off level: exact for this case, which is not what the"
                         " lecture's first-order semi-implicit Euler gives at this dt")
    fits = {}
    for scheme, pred in preds.items():
        P = _flat(pred, keys)
        pp = float(P @ P)
        if pp == 0:
            continue
        fits[scheme] = (float(E @ P) / pp, float(np.linalg.norm(E - P)) / math.sqrt(pp), P)
    order_txt = f", observed order {abs(order) if abs(order) < 0.005 else order:.2f} from dt and dt/2" \
        if order is not None else ""
    if not fits:
        return Signature(None, [], math.nan, math.nan, order, False,
                         f"your {label} error cannot be compared with the Euler variants here")
    best = min(fits, key=lambda s: fits[s][1])
    ratio, residual, Pb = fits[best]
    ties = [s for s in fits if s != best and np.linalg.norm(fits[s][2] - Pb) <= TIE * np.linalg.norm(Pb)]
    name = SCHEME_NAMES[best] + "".join(f" (or {SCHEME_NAMES[s]}, identical for this case)" for s in ties)
    if residual <= MATCH_RESIDUAL:
        if best == "semi_implicit_euler":
            msg = (f"your {label} error has the sign and size of semi-implicit Euler, the lecture's scheme"
                   f" ({ratio:.3f} × its predicted error{order_txt})")
        else:
            msg = (f"your {label} error has the sign and order of {name} ({ratio:.3f} × its predicted error"
                   f"{order_txt}), not the lecture's semi-implicit Euler: {SCHEME_HINTS[best]}")
        return Signature(best, ties, ratio, residual, order, False, msg)
    semi = fits.get("semi_implicit_euler")
    sign = ""
    if semi is not None and semi[0] < -0.5:
        sign = "; it has the opposite sign of semi-implicit Euler's"
    size = float(np.linalg.norm(E)) / float(np.linalg.norm(Pb))
    how = (f"your error is {size:.3g} × the size it predicts" if size > 2 or size < 0.5
           else f"{residual:.0%} off")
    msg = (f"your {label} error matches none of semi-implicit, explicit or position-first Euler"
           f" (closest: {SCHEME_NAMES[best]}; {how}{order_txt}){sign}")
    if order is not None and order < 0.5:
        msg += "; an error that does not shrink with dt points to a modelling mistake (a force, a sign, a" \
               " constant), not to the integrator"
    return Signature(None, [], ratio, residual, order, False, msg)


# -- where it first goes wrong ----------------------------------------------------------------------

#: series key → the tolerance (by metric name) that bounds its error, in order of preference
SERIES_BOUNDS = {
    "position": ("position_error_max", "position_error_final"),
    "velocity": ("velocity_error_max", "velocity_error_final"),
    "angle": ("angle_error_max", "angle_error_final"),
    "angular_velocity": ("angular_velocity_error_final",),
    "omega_body": ("omega_error_max",),
}
COMPONENTS = "xyzw"


def first_wrong_series(traj: dict[str, Any] | None, truth: Truth, t: np.ndarray) -> str | None:
    """'velocity goes wrong first: at t = … its y component is …' — the earliest sample where a series'
    error exceeds its bound (the scenario's tolerance for it), or None if none does."""
    if not traj:
        return None
    first: tuple[int, int, str] | None = None
    details: dict[str, str] = {}
    for order, (key, metrics) in enumerate(SERIES_BOUNDS.items()):
        tol = next((truth.tolerances[m] for m in metrics if m in truth.tolerances), None)
        if tol is None or key not in truth.series or key not in traj:
            continue
        try:
            a, b = np.asarray(traj[key], dtype=float), np.asarray(truth.series[key], dtype=float)
        except (TypeError, ValueError):
            continue
        if a.shape != b.shape:
            continue
        d = a - b
        norms = np.abs(d) if d.ndim == 1 else np.linalg.norm(d, axis=1)
        over = np.nonzero(norms > tol.bound)[0]
        if not len(over):
            continue
        i = int(over[0])
        if d.ndim == 1:
            comp, got, want = "", a[i], b[i]
        else:
            j = int(np.argmax(np.abs(d[i])))
            comp, got, want = f" {COMPONENTS[j]} component", a[i, j], b[i, j]
        details[key] = (f"{key.replace('_', ' ')} goes wrong first: at t = {t[i]:.4g} s its{comp} is {got:.6g},"
                        f" the truth {want:.6g} (error {norms[i]:.3g} > bound {tol.bound:.3g})")
        if first is None or (i, order) < first[:2]:
            first = (i, order, key)
    return details[first[2]] if first else None


#: metric → (value keys it covers, "abs" | "rel_max" | "rel" | "ulps")
VALUE_BOUNDS = {
    "inertia_rel_error_max": (("inertia_diagonal",), "rel_max"),
    "com_error": (("center_of_mass",), "abs"),
    "newton_error_max": (("net_force", "acceleration", "linear_momentum", "torque", "angular_momentum"), "abs"),
    "dilation_ulps": (("dilated_interval",), "ulps"),
    "dilation_excess_rel_error": (("dilation_excess",), "rel"),
    "stopwatch_error_max": (("frame_dt_us", "total_elapsed_us", "elapsed_us"), "abs"),
    "apex_height_error_max": (("apex_heights",), "abs"),
    "impact_time_error_max": (("impact_times",), "abs"),
    "position_error_max_particle": (("final_positions",), "abs_row"),
}


def first_wrong_value(values: dict[str, Any], truth: Truth) -> str | None:
    """The first value (in the model's order) whose error exceeds its check's bound, with its index."""
    for metric, (keys, mode) in VALUE_BOUNDS.items():
        tol = truth.tolerances.get(metric)
        if tol is None:
            continue
        for key in keys:
            if key not in truth.values:
                continue
            want = np.atleast_1d(np.asarray(truth.values[key], dtype=float))
            try:
                got = np.atleast_1d(np.asarray(values.get(key), dtype=float))
            except (TypeError, ValueError):
                return f"{key} is not a list of numbers"
            if mode == "abs_row":
                if got.shape != want.shape:
                    return f"{key} has shape {list(got.shape)}, expected {list(want.shape)}"
                err = np.linalg.norm(got - want, axis=1)
                bad = np.nonzero(err > tol.bound)[0]
                if len(bad):
                    i = int(bad[0])
                    return f"{key}[{i}] (particle {i}) is {got[i].round(6).tolist()}, the truth" \
                           f" {want[i].round(6).tolist()} (error {err[i]:.3g} m > {tol.bound:.3g} m)"
                continue
            if len(got) < len(want):
                return f"{key} has {len(got)} items, the truth has {len(want)}"
            for i, (g, w) in enumerate(zip(got, want)):
                limit = {"abs": tol.bound, "rel_max": tol.bound * float(np.max(np.abs(want))),
                         "rel": tol.bound * abs(w), "ulps": tol.bound * math.ulp(w)}[mode]
                if not abs(g - w) <= limit:
                    idx = f"[{i}]" if len(want) > 1 else ""
                    return f"{key}{idx} is {g:.17g}, the truth {w:.17g} (error {abs(g - w):.3g})"
    return None
