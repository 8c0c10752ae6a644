"""The verdict of an error-controlled run: the accuracy it was asked for, not the lecture scheme's bound.

A fixed-step run is judged by the lecture scheme's theoretical error at its dt (each truth's tolerances).
An error-controlled integrator (Drake's ``rk3``, ``implicit_euler``, ``radau3``) instead promises a local
error per step ≤ a, the requested accuracy, in a weighted norm that is absolute below 1 and relative above
(:mod:`adapters.drake_adapter`); its dt only spaces the samples and caps the step.  What that promise
implies for the error the harness measures, without knowing the dynamics:

    error ≤ a · N · max(1, S) · (1 + T / 1 s)

N the steps the integrator took, S the largest magnitude of the measured quantity in the truth, T the
simulated time.  Each step adds at most a·max(1, S) (to leading order: the controllers' estimates bound
the error of the solution they keep), and an error made at time t grows at most linearly over the T − t
that follow, a velocity error δv becoming a position error δv·(T − t) (weights of 1 s, as Drake's).  It
holds where the dynamics do not amplify errors (free flight, drag, rotation about a stable axis).  An
error above it means the dynamics amplified the local errors (an unstable axis: the intermediate-axis
flip), or the engine computes another model (a soft contact): the run did not deliver the requested
accuracy, and the finding says which of these the engine's notes point to, or that the cause is unknown.

The check is on the scenario's primary metric (:func:`comparisons.ladder.primary_metric`); the lecture
bounds stay in the record as ``lecture_checks`` (shown, not the verdict).  Static models have no steps,
and keep their checks.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pbm.model import JUDGED_UNTIL, Truth
from pbm.protocol import Request, Result

from .criteria import num

#: the time over which a velocity error becomes a position error of the same size, s (Drake's weights)
CHARACTERISTIC_TIME_S = 1.0


def quantity_scale(spec: Any, metric: str, truth: Truth) -> float:
    """The largest magnitude (row norm) of what ``metric`` measures in the truth: its series, else its values;
    every numeric truth value where the metric names neither."""
    m = spec.metric(metric)
    arrays = []
    if m.series and m.series in truth.series:
        arrays.append(truth.series[m.series])
    arrays += [truth.values[k] for k in m.value_keys if k in truth.values]
    if not arrays:
        arrays = list(truth.values.values())
    best = 0.0
    for a in arrays:
        try:
            x = np.asarray(a, dtype=float)
        except (TypeError, ValueError):
            continue
        if x.size:
            mag = np.abs(x) if x.ndim < 2 else np.linalg.norm(x, axis=-1)
            if np.isfinite(mag).any():
                best = max(best, float(np.nanmax(mag)))
    return best


def accuracy_bound(accuracy: float, steps: int, scale: float, duration: float) -> float:
    """a · N · max(1, S) · (1 + T / 1 s) (module docstring), in the metric's unit."""
    return accuracy * max(1, steps) * max(1.0, scale) * (1.0 + duration / CHARACTERISTIC_TIME_S)


def contract_check(spec: Any, metric: str, accuracy: float, request: Request, result: Result, truth: Truth,
                   value: float) -> dict[str, Any]:
    """The check of an error-controlled run: ``value`` of ``metric`` against :func:`accuracy_bound`."""
    steps = int(result.steps or request.steps or 1)
    scale = quantity_scale(spec, metric, truth)
    duration = float(request.duration or 0.0)
    bound = accuracy_bound(accuracy, steps, scale, duration)
    why = (f"asked for accuracy {accuracy:g} per step: {steps} steps taken × {accuracy:g} × max(1, {scale:.3g})"
           f" (the quantity's size) × (1 + {duration:g} s / 1 s) (an error grows at most linearly in time)"
           " = what the requested accuracy allows where the dynamics do not amplify errors")
    return {"metric": metric, "value": value, "bound": bound, "passed": bool(math.isfinite(value) and value <= bound),
            "why": why, "contract": "accuracy", "accuracy": accuracy, "steps_taken": steps}


def apply(rec: dict[str, Any], spec: Any, metric: str | None, accuracy: float, request: Request, result: Result,
          truth: Truth) -> dict[str, Any]:
    """Judge a completed record of an error-controlled run by its accuracy (module docstring)."""
    if rec.get("status") != "ok" or metric is None or request.steps is None:
        return rec
    value = num(rec.get("metrics", {}).get(metric))
    if JUDGED_UNTIL in truth.values:  # the truth's window is the lecture scheme's; the promise is the run's
        values = {**result.values, **spec.derived_values(request, result)}
        value = num(spec.compute_metrics(request, values, result.trajectory, truth.whole_run()).get(metric))
    check = contract_check(spec, metric, accuracy, request, result, truth, value)
    rec["lecture_checks"] = rec.get("checks", [])
    rec["checks"] = [check]
    rec["passed"] = check["passed"]
    rec["contract"] = {"kind": "accuracy", "requested": accuracy, "achieved": value, "metric": metric,
                       "bound": check["bound"], "steps_taken": check["steps_taken"], "passed": check["passed"]}
    return rec
