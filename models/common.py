"""Helpers the model specs share: error measures, first-order tolerances, parameter shorthands.

Nothing here names a model.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from comparisons import theory
from pbm import mutation
from pbm.model import Metric, ParamSpec, Tolerance

NAN = float("nan")


def arr(x: Any) -> np.ndarray:
    return np.asarray(x, dtype=float)


def norms(d: np.ndarray, axis: int | None = None) -> np.ndarray:
    """Euclidean norms of ``d`` (along ``axis``) without under- or overflow: scaled by the largest |dᵢ| first
    (the squares of 1e-300 vanish, those of 1e200 overflow)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.max(np.abs(d), axis=axis, keepdims=True)
        safe = np.where(s > 0, s, 1.0)
        out = np.where(np.isinf(s), s, np.where(s > 0, s * np.sqrt(np.sum((d / safe) ** 2, axis=axis, keepdims=True)), s))
    return np.squeeze(out, axis=axis) if axis is not None else out.reshape(())


def vec_err(a: Any, b: Any) -> float:
    """|a − b| (Euclidean), NaN if the shapes differ or a is not numeric."""
    try:
        a, b = arr(a), arr(b)
        if a.shape != b.shape:
            return NAN
        return float(norms(a - b))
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
    d = np.abs(a - b) if a.ndim == 1 else norms(a - b, axis=1)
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


# -- mistake operators' sites the particle models share (pbm.mutation) --------------------------------------

#: semi-implicit Euler on a particle (reference_impl.particles): the update order and the gravity term
EULER_SITES = (
    mutation.choice("euler.update", "the update order", "v ← v + g·dt, then x ← x + v·dt with the new v",
                    ("explicit", "with x moved by the velocity from before the step (explicit Euler)"),
                    ("taylor", "with an extra ½·g·dt² in the position update (x ← x + v·dt + ½·g·dt², v the new"
                               " one)")),
    mutation.term("euler.gravity", "the g·dt of the velocity update", "v ← v + g·dt"),
)

#: the slides' kinematic closed form (§1.2): the ½ of ½gt² and the elapsed time
KINEMATIC_SITES = (
    mutation.factor("kinematic.half", "the ½ of ½·g·t²", "s(t) = s₀ + v₀·t + ½·g·t²", 0.5),
    mutation.index("kinematic.time", "the elapsed time t", "t = k·dt after k steps (the time after the step)",
                   early="one step behind (the time before the step)", late="one step ahead"),
)

#: every time-stepped reference's recording of its samples (reference_impl.engine.recorded_at)
RUN_SITES = (
    mutation.choice("run.sample", "the recorded samples", "the sample at step k is the state after the k-th step",
                    ("before_step", "with each sample recorded before its step (the state one step behind)")),
)

#: the trajectory's sample times: not graded (rule 11 of pbm.model)
SAMPLE_TIMES = {"t": "the sample times k·dt are the request's own; every series is compared at them"}

#: the constants of a particle under gravity a program might hard-code (the start too: the visible cases'),
#: and the course's own values (its C++ code)
GRAVITY = {"g": ("g", "m/s²")}
GRAVITY_WRITTEN = (mutation.Written("g", [0.0, -10.0, 0.0], "g = −10 m/s²", "the course's C++ code"),
                   mutation.Written("g", [0.0, -9.81, 0.0], "g = −9.81 m/s²", "the textbooks"))
START = {"x0": ("x₀", "m"), "v0": ("v₀", "m/s")}
START_WRITTEN = (mutation.Written("x0", [0.0, 0.0, 0.0], "x₀ = 0"), mutation.Written("v0", [0.0, 0.0, 0.0], "v₀ = 0"))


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
