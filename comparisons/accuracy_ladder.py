"""Target-accuracy ladders: the work-precision ladder of an error-controlled engine variant.

An error-controlled integrator (Drake's ``rk3``, ``implicit_euler``, ``radau3``; an implementation declares
them in its class attribute ``ERROR_CONTROLLED``) chooses its own steps to keep each step's local error
below a target accuracy.  Halving dt then only changes where the state is sampled and the largest step
allowed, so the dt ladder of :mod:`comparisons.ladder` says little about it.  This ladder keeps the scenario's
dt and walks the target accuracy instead; each run is one point of the work-precision plot, at its
achieved error and its cost.

Ladder
    The given targets, loosest first (default :data:`DEFAULT_TARGETS`, 1e-2 … 1e-10; :data:`QUICK_TARGETS`
    for ``--quick``).  Every job is ``{"scenario", "engine", "measure": True, "repeats", "repeat_budget_s",
    "accuracy": a, "dt": the scenario's dt (or the ``dt`` given)}``, run by
    :func:`comparisons.worker.runner_for` (isolated in a child process by default).  A point predicted to take
    longer than ``point_budget_s`` CPU seconds is skipped for cost: its run is predicted as the previous
    point's setup plus its stepping times (a_prev/a)^(1/2), the fastest growth of steps among these
    controllers (estimate order 2: implicit Euler; :func:`comparisons.ladder.predicted_run_s`);
    after a timeout the tighter, costlier targets are marked not attempted.  A tighter target is *not needed*
    once the error is ten times below the target error of the cost comparison and has fallen with the accuracy
    over the last two targets: the cost at the target is bracketed and α has three points.  Every target
    appears in ``points`` with its status.

Point
    ``accuracy`` (the target), ``dt`` (the request's dt: sample spacing and largest step), ``error`` (the
    scenario's primary metric, :func:`comparisons.ladder.primary_metric`), ``cost`` (wall s of stepping per
    simulated s, the minimum over the repeats), ``steps`` (the steps the integrator really took, the
    result's ``timing.steps``), ``request_steps`` (duration / dt), ``status``, ``reason``, and the rest of
    :func:`comparisons.ladder.point_summary` (all metrics, ``passed``, ``timing_runs``, ``phases``).

Fit
    ``fit`` is None: there is no dt to fit against.  ``accuracy_fit`` is :func:`comparisons.order.fit_order`
    of the error against the *target accuracy*, keys renamed (``exponent`` α in error ≈ C·accuracyᵅ,
    ``accuracy_lo``/``accuracy_hi`` the fitted range, ``floor_accuracy``/``floor_error`` where the error stops
    falling).  A per-step controller with an error estimate of order q keeps h ∝ a^(1/q), so a propagated
    method of order p has α = p/q: 1 for RK3 and Radau3, ½ for implicit Euler.  The error counts as still
    falling while halving the target divides it by ≥ 2^(1/4) (:data:`MIN_DROP`: a slope of ¼, half the
    smallest α expected); fit_order's own 1.5 per halving would call implicit Euler's √a a floor.

Cost at the target error
    :func:`comparisons.cost.cost_at_error` along the targets (log-log interpolation of cost against error,
    loosest target first); its result carries ``accuracy`` (the interpolated target) and ``dt`` (the
    scenario's), ``kind`` ``interpolated`` or ``upper_bound``.

``default``
    The full record at the scenario's dt and the engine's default accuracy (its class's
    ``DEFAULT_ACCURACY``, else 1e-6), with a downsampled trajectory, like :func:`run_ladder`'s; where that
    accuracy is one of the targets, it is the same run as that point (run once, with the trajectory).
"""

from __future__ import annotations

import math
from typing import Any

from pbm import registry
from pbm import scenario as catalog

from .cost import cost_at_error
from .criteria import num
from .ladder import point_summary, predicted_run_s, primary_metric
from .order import fit_order
from .worker import runner_for

#: targets of the full report, loosest first
DEFAULT_TARGETS = (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)
#: targets of ``--quick``
QUICK_TARGETS = (1e-3, 1e-6, 1e-9)
#: error drop per halving of the target that still counts as falling: slope ¼ (module docstring)
MIN_DROP = 2.0 ** 0.25
#: a tighter target is not needed once the error is this many times below the cost comparison's target error …
NEEDED_MARGIN = 10.0
#: … and has fallen with the accuracy over this many consecutive targets (three points for the exponent)
NEEDED_FALLS = 2
#: the accuracy used for an engine that declares no DEFAULT_ACCURACY
FALLBACK_ACCURACY = 1e-6


def _engine_class(engine: Any) -> Any:
    if not isinstance(engine, str):
        return type(engine)
    return registry.available()[engine.partition(":")[0]].load()


def is_error_controlled(engine: Any) -> bool:
    """Whether ``engine`` (a label such as ``drake:rk3``, or an Implementation) is a variant whose
    integrator controls its error (its class lists the variant in ``ERROR_CONTROLLED``).  False for an
    engine that cannot be loaded."""
    try:
        cls = _engine_class(engine)
    except Exception:  # noqa: BLE001 - not installed or broken: not on this ladder
        return False
    if isinstance(engine, str):
        variant = engine.partition(":")[2] or getattr(cls, "DEFAULT_VARIANT", None)
    else:
        variant = engine.variant or getattr(cls, "DEFAULT_VARIANT", None)
    return variant in set(getattr(cls, "ERROR_CONTROLLED", ()) or ())


def default_accuracy(engine: Any) -> float:
    """The engine's ``DEFAULT_ACCURACY`` (class attribute), else :data:`FALLBACK_ACCURACY`."""
    try:
        return float(getattr(_engine_class(engine), "DEFAULT_ACCURACY", FALLBACK_ACCURACY))
    except Exception:  # noqa: BLE001
        return FALLBACK_ACCURACY


def accuracy_fit(points: list[dict[str, Any]]) -> dict[str, Any]:
    """fit_order of error against target accuracy over the successful points, keys renamed (docstring)."""
    ok = [p for p in points if p.get("status") == "ok" and math.isfinite(num(p.get("error")))]
    raw = fit_order([p["accuracy"] for p in ok], [p["error"] for p in ok], min_drop=MIN_DROP)
    rename = {"order": "exponent", "order_stderr": "exponent_stderr", "dt_lo": "accuracy_lo",
              "dt_hi": "accuracy_hi", "floor_dt": "floor_accuracy"}
    out = {rename.get(k, k): v for k, v in raw.items()}
    out["of"] = "error against target accuracy: error ≈ constant·accuracy^exponent"
    return out


def run_accuracy_ladder(scenario: str, engine: Any, targets: Any = DEFAULT_TARGETS, truth_cache: str | None = None,
                        isolate: bool = True, timeout_s: float = 120.0, *, dt: float | None = None,
                        repeats: int = 3, repeat_budget_s: float = 0.2, point_budget_s: float = 2.0,
                        default: bool = True, warmup: bool = False) -> dict[str, Any]:
    """Run ``scenario`` on the error-controlled ``engine`` at each target accuracy (module docstring).

    ``engine`` is a registered label (``drake:rk3``; run in a child process when ``isolate``) or an
    Implementation (run here).  ``timeout_s`` bounds each point (all its repeats).  Returns ``{scenario,
    model, engine, kind: "accuracy", metric, unit, target, dt, points, fit: None, accuracy_fit,
    cost_at_target, default}``, ``target`` being the model's target *error* for the cost comparison.
    """
    sc = catalog.get(scenario) if isinstance(scenario, str) else scenario
    label = engine if isinstance(engine, str) else engine.label
    prim = primary_metric(sc)
    runner = runner_for(engine, isolate)
    step = dt if dt is not None else (sc.time.dt if sc.time is not None else None)
    common: dict[str, Any] = {"scenario": sc.name, "engine": engine, "measure": True, "truth_cache": truth_cache,
                              "repeats": repeats, "repeat_budget_s": repeat_budget_s, "dt": step}
    out: dict[str, Any] = {"scenario": sc.name, "model": sc.model, "engine": label, "kind": "accuracy",
                           "metric": None, "unit": None, "target": None, "dt": step, "points": [], "fit": None,
                           "accuracy_fit": None, "cost_at_target": None, "default": None}
    shared: dict[str, Any] = {}  # the ladder's run at the default accuracy, if it made one
    if prim is not None and sc.time is not None:
        metric, unit, target = prim
        out.update(metric=metric, unit=unit, target=target)
        out["points"] = _points(runner, common, sorted((float(a) for a in targets), reverse=True), metric,
                                timeout_s, point_budget_s, default_accuracy(engine) if default else None, shared,
                                target_error=target, warmup=warmup)
    if default:
        rec = shared.get("record") or runner.run({**common, "accuracy": default_accuracy(engine),
                                                  "trajectory": "plot", "warmup": warmup and not out["points"]},
                                                 timeout_s)
        rec.setdefault("engine", label)
        out["default"] = rec
    if prim is None or sc.time is None:
        return out
    out["accuracy_fit"] = accuracy_fit(out["points"])
    ok = [p for p in out["points"] if p["status"] == "ok" and math.isfinite(p["error"])]
    # cost_at_error walks from the largest "dt" down: give it the targets there, loosest first
    at = cost_at_error([{**p, "dt": p["accuracy"]} for p in ok], out["target"])
    if at is not None:
        at = {"cost": at["cost"], "kind": at["kind"], "accuracy": at["dt"], "dt": step}
    out["cost_at_target"] = at
    return out


def _not_needed(points: list[dict[str, Any]], target_error: float | None) -> str | None:
    """Why no tighter target is needed, or None: the last measured error is :data:`NEEDED_MARGIN` below the
    target error of the cost comparison, and the error fell (by ≥ :data:`MIN_DROP` per halving of the target)
    over the last :data:`NEEDED_FALLS` targets, so the cost at the target and the exponent α have their points."""
    ok = [p for p in points if p.get("status") == "ok" and math.isfinite(num(p.get("error")))]
    if target_error is None or len(ok) < NEEDED_FALLS + 1 or not num(ok[-1]["error"]) <= target_error / NEEDED_MARGIN:
        return None
    for p, q in zip(ok[-NEEDED_FALLS - 1:-1], ok[-NEEDED_FALLS:]):
        halvings = math.log2(p["accuracy"] / q["accuracy"])
        if not (num(q["error"]) > 0 and (num(p["error"]) / num(q["error"])) ** (1 / halvings) >= MIN_DROP):
            return None
    return (f"not needed: the error is {NEEDED_MARGIN:g}× below the target error {target_error:g} and fell with the"
            f" accuracy over the last {NEEDED_FALLS} targets (the cost at the target and the exponent have their"
            " points)")


def _points(runner: Any, common: dict[str, Any], targets: list[float], metric: str, timeout_s: float,
            point_budget_s: float, default: float | None = None,
            shared: dict[str, Any] | None = None, target_error: float | None = None,
            warmup: bool = False) -> list[dict[str, Any]]:
    """Every target as a point: measured, failed, or skipped (for cost, after a timeout, or not needed:
    :func:`_not_needed`).  The point at the ``default`` accuracy is the default run itself (the same job with
    a plotted trajectory), kept in ``shared["record"]`` so it is not run twice."""
    points: list[dict[str, Any]] = []
    gave_up: str | None = None
    first = True
    last, prev = None, None  # the previous measured point's record, and its target
    for a in targets:
        skip = gave_up or _not_needed(points, target_error)
        if skip is None and last is not None:
            predicted = predicted_run_s(last[0], math.sqrt(prev / a), last[1])
            if predicted > point_budget_s:
                skip = (f"skipped for cost: one run predicted at {predicted:.2g} CPU-s (the previous target's"
                        " setup and its stepping × √(previous target / this one)), more than the"
                        f" {point_budget_s:g} s this run allows a point")
        if skip:
            points.append({"accuracy": a, "dt": common["dt"], "steps": None, "status": "skipped", "reason": skip,
                           "error": math.nan, "cost": math.nan})
            continue
        is_default = default is not None and math.isclose(a, default, rel_tol=1e-12)
        warm = first and warmup
        rec = runner.run({**common, "accuracy": a, "warmup": warm, **({"trajectory": "plot"} if is_default else {})},
                         timeout_s)
        if is_default and shared is not None:
            shared["record"] = rec
        if rec.get("status") == "ok":
            last, prev = (rec, warm), a
        first = False
        point = point_summary(rec, metric)
        point.update(accuracy=a, request_steps=rec.get("steps"), steps=(rec.get("timing") or {}).get("steps"))
        points.append(point)
        if rec.get("status") == "unsupported":
            break
        if str(rec.get("reason") or "").startswith("timed out"):
            gave_up = f"not attempted: target {a:g} timed out, a tighter target costs more"
    return points


def accuracy_ladder_task(scenario: str, engine: str, targets: list[float], truth_cache: str | None,
                         isolate: bool = True, timeout_s: float = 120.0,
                         options: dict[str, Any] | None = None) -> dict[str, Any]:
    """A picklable unit of work for :func:`pbm.executor.run_all`: one (scenario, engine) accuracy ladder."""
    return run_accuracy_ladder(scenario, engine, targets, truth_cache=truth_cache, isolate=isolate,
                               timeout_s=timeout_s, **(options or {}))
