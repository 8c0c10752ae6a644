"""Helpers the model specs share: error measures, first-order tolerances, parameter shorthands.

Nothing here names a model.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from comparisons import theory
from pbm.model import Constant, Metric, ParamSpec, Tolerance

NAN = float("nan")


def arr(x: Any) -> np.ndarray:
    return np.asarray(x, dtype=float)


def vec_err(a: Any, b: Any) -> float:
    """|a − b| (Euclidean), NaN if the shapes differ or a is not numeric."""
    try:
        a, b = arr(a), arr(b)
        if a.shape != b.shape:
            return NAN
        return float(np.linalg.norm(a - b))
    except (TypeError, ValueError):
        return NAN


def series_err(traj: Any, truth_series: dict[str, Any], key: str) -> float:
    """Max over samples of |traj[key] − truth[key]| (row norms); NaN if missing or misshapen."""
    if not traj or key not in traj or key not in truth_series:
        return NAN
    try:
        a, b = arr(traj[key]), arr(truth_series[key])
    except (TypeError, ValueError):
        return NAN
    if a.shape != b.shape:
        return NAN
    d = np.abs(a - b) if a.ndim == 1 else np.linalg.norm(a - b, axis=1)
    return float(np.max(d))


def final_error(quantity: str, unit: str, symbol: str) -> Metric:
    """``{quantity}_error_final``: |values.final_{quantity} − the truth's| at the final time (Euclidean, in
    ``unit``); ``symbol`` names it in the description ("x", "mean v")."""
    key = f"final_{quantity}"
    return Metric(f"{quantity}_error_final", unit, f"|{symbol} − {symbol}_true| at the final time",
                  lambda i: vec_err(i.values.get(key), i.truth.values.get(key)), value_keys=(key,))


def series_error(quantity: str, unit: str, symbol: str, informational: str = "") -> Metric:
    """``{quantity}_error_max``: the largest |trajectory.{quantity} − the truth's series| over the samples."""
    return Metric(f"{quantity}_error_max", unit, f"max over the samples of |{symbol} − {symbol}_true|",
                  lambda i: series_err(i.trajectory, i.truth.series, quantity), series=quantity,
                  informational=informational)


#: the reason a series' largest error is shown and not checked, where the truth bounds its final value
SAMPLES_JUDGED_ONE_BY_ONE = ("shown for the sweeps and the feedback plot, where each sample is judged against its"
                             " own time's bound (the truth's sample_bounds); the final value is the check")


def list_err(a: Any, b: Any, relative: bool = False) -> float:
    """Max abs (or relative) error of two lists over the truth's length; NaN if a is shorter."""
    try:
        a, b = arr(a), arr(b)
    except (TypeError, ValueError):
        return NAN
    if a.ndim != 1 or len(a) < len(b) or len(b) == 0:
        return NAN if len(b) else 0.0
    d = np.abs(a[: len(b)] - b)
    if relative:
        d = d / np.abs(b)
    return float(d.max())


def params_key(params: dict) -> str:
    """A canonical text of the parameters, for caches of dt-independent solutions."""
    return json.dumps(params, sort_keys=True, default=str)


def first_order_tolerance(e1_norm: float, dt: float, steps: int, scale: float, what: str) -> Tolerance:
    """The lecture scheme's leading global error dt·|e₁| ×1.25 plus rounding (comparisons.theory)."""
    return Tolerance.of_rounding(theory.roundoff(steps, scale), max(scale, 1.0),
                                 f"{what}: semi-implicit Euler's leading global error dt·|e₁| = {e1_norm * dt:.3g}"
                                 f" (the variational equation along the exact motion) ×{theory.REMAINDER_ALLOWANCE}"
                                 f" for the O(dt²) remainder, plus rounding",
                                 method=theory.REMAINDER_ALLOWANCE * e1_norm * dt)


def first_order_sample_bounds(e1_norms: np.ndarray, dt: float, steps: int, scale: float) -> np.ndarray:
    """Each sample's own bound on the lecture scheme's error: 1.25·dt·max_{s ≤ t}|e₁(s)| plus the run's
    rounding allowance (comparisons.theory) — :func:`first_order_tolerance` at each sample's time.

    The running maximum, not |e₁(t)| itself: where a component of e₁ passes through zero the leading term
    vanishes and only the O(dt²) remainder is left, which 0.25·dt·|e₁(t)| would not cover; the ×1.25 of the
    error so far covers it as it covers the remainder at the final time.  The rounding allowance is the
    whole run's at every sample, as in the scalar bounds: it also covers the truth's own evaluation (an
    ODE solution at rtol 1e-12, Jacobi elliptic functions), which is not exact at t = 0.
    """
    running = np.maximum.accumulate(np.asarray(e1_norms, dtype=float))
    return theory.REMAINDER_ALLOWANCE * running * dt + theory.roundoff(steps, scale)


# -- constants read back from an implementation's own answer (ModelSpec.constants) ---------------------------

def gravity_constants(estimate: Any, g: Any, tolerance: float, why: str, source: str) -> list[Constant]:
    """One :class:`~pbm.model.Constant` per component of g (written ``g`` for the y component of a
    gravity along y, ``g_x``, ``g_y``, ``g_z`` otherwise)."""
    est, want = arr(estimate), arr(g)
    along_y = want[0] == 0 and want[2] == 0
    return [Constant("g", "g" if (along_y and i == 1) else f"g_{'xyz'[i]}", "m/s²", float(est[i]), float(want[i]),
                     tolerance, why, source, "read g from the request", param="g", index=i) for i in range(3)]


def linear_response(y: Any, s: int, dt: float, scale: float) -> tuple[float, float, float, float] | None:
    """(rate, δrate, forcing, δforcing) of three samples y₀, y₁, y₂ taken s steps apart of the recurrence
    y ← y + dt·(forcing − rate·y) (Euler on y' = forcing − rate·y: drag on a velocity, on ω), or None
    where the samples do not move enough to tell.

    Over s steps y₁ = a·y₀ + b exactly, with a = r^s, r = 1 − rate·dt and b = forcing·dt·Σ_{j<s} r^j, so
    a = (y₂ − y₁)/(y₁ − y₀) and b = y₁ − a·y₀ are exact but for rounding.  δ: each sample difference carries
    at most the rounding of its s steps, roundoff(s, scale) (4 ε per step), propagated through a, b, r and
    the sum to first order.
    """
    y0, y1, y2 = (float(c) for c in y)
    d0, d1 = y1 - y0, y2 - y1
    delta = theory.roundoff(s, scale)
    if not (math.isfinite(d0) and math.isfinite(d1)) or abs(d0) <= 8 * delta or d1 / d0 <= 0:
        return None
    a = d1 / d0
    da = 2 * delta * (1 + abs(a)) / abs(d0)
    r = a ** (1.0 / s)
    dr = da * r / (s * a)
    rate, drate = (1 - r) / dt, dr / dt
    total = float(s) if a == 1 else (1 - a) / (1 - r)  # Σ_{j<s} r^j
    b = y1 - a * y0
    db = da * abs(y0) + delta
    forcing = b / (dt * total)
    dforcing = db / (dt * total) + abs(forcing) * (s * (s - 1) / 2) * dr / total
    return rate, drate, forcing, dforcing


def finite_all(x: Any) -> bool:
    return bool(np.all(np.isfinite(arr(x))))


# -- parameter shorthands ------------------------------------------------------------------------

def vector(unit: str, doc: str, **kw: Any) -> ParamSpec:
    return ParamSpec(unit, doc, **kw)


def positive(unit: str, doc: str, **kw: Any) -> ParamSpec:
    return ParamSpec(unit, doc, min=0.0, exclusive_min=True, **kw)


def nonnegative(unit: str, doc: str, **kw: Any) -> ParamSpec:
    return ParamSpec(unit, doc, min=0.0, **kw)


def isnan(x: float) -> bool:
    return isinstance(x, float) and math.isnan(x)


def explicit_euler_particles(req: Any, bounce: bool = False) -> tuple[np.ndarray, np.ndarray, list, list]:
    """Explicit Euler (x moved with the old v) on the request's particles, optionally with the slides'
    bounce: (x, v, apex heights, impact times) — what a program making that mistake answers."""
    p = req.params
    if "initial_velocities" in p:
        v = np.array(p["initial_velocities"], dtype=float)
        x = np.tile(np.asarray(p["x0"], dtype=float), (len(v), 1))
    else:
        x, v = np.array([p["x0"]], dtype=float), np.array([p["v0"]], dtype=float)
    g, dt = np.asarray(p["g"], dtype=float), req.dt
    apexes, impacts = [], []
    top, prev_vy = x[0, 1], v[0, 1]
    for k in range(1, req.steps + 1):
        x = x + v * dt
        v = v + g * dt
        if bounce:
            hit = False
            if x[0, 1] < 0:
                x[0, 1] *= -p["restitution"]
                if v[0, 1] < 0:
                    v[0, 1] *= -p["restitution"]
                    hit = True
            if hit:
                impacts.append(k * dt)
            if prev_vy > 0 >= v[0, 1] and impacts:
                apexes.append(top)
            top = x[0, 1] if hit else max(top, x[0, 1])
            prev_vy = v[0, 1]
    return x, v, apexes, impacts
