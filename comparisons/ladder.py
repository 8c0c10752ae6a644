"""Work-precision ladders: run a scenario on an engine over a geometric ladder of steps, and read off
the observed order of convergence, the floating-point floor and the cost at a chosen error.

Ladder
    dtₖ = dt_max / 2ᵏ for k = 0, 1, … while dtₖ ≥ dt_min (default 1/30 s down to ≈ 1.6e-5 s, 12 points;
    ``--quick``: dt_max / 4ᵏ down to 1e-4 s, 5 points, ``ratio`` = 4).
    A point needing more than ``max_steps`` steps is *skipped for cost* and kept as such (never dropped);
    a point that fails (non-finite, crash, timeout) is kept as a failure at its dt, and the rest of the
    ladder is still attempted (after a timeout the finer, costlier points are marked not attempted).

Error
    One primary metric per lecture model (its spec's ``primary``; a scenario may name another), e.g. the maximum
    over the run of |x − x_true| (m); every other metric of the record is kept too.

Cost
    Wall seconds per simulated second, ``timing.wall_s / duration`` (adapters time only the stepping,
    so the error bookkeeping is outside the timed region): the minimum over ``repeats`` runs (each adapter
    warms up a throwaway copy of its scene before its timed run; ``warmup`` adds a whole untimed run before the
    ladder's first point).  Repeats stop early once the runs of a point have
    taken ``repeat_budget_s``, setup included: long runs, and runs whose scene takes long to build, are timed
    fewer times, and the point records how many.

Order
    :func:`comparisons.order.fit_order`: least squares of log e against log dt over the asymptotic points, with the range
    of dt where that holds.  The *floor* is where halving dt stops reducing the error by ≥ 1.5×
    (:data:`MIN_DROP`) for every remaining point; the asymptotic range is the longest run of consecutive
    halvings above the floor whose local slopes agree to within :data:`SLOPE_SPREAD` (finer wins ties).

Cost at an error
    :func:`comparisons.cost.cost_at_error`: log-log interpolation of cost against error along the ladder, between the
    last point above the target and the first at or below it.

Isolation
    Each point runs in a persistent child process (:mod:`comparisons.worker`, one per worker process for the
    installed engines, one per student submission), so an engine that segfaults or hangs loses one
    point, not the report; the child is restarted for the next point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from pbm import scenario as catalog
from pbm.errors import PbmError

from .cost import cost_at_error
from .criteria import num
from .order import fit_order
from .worker import runner_for


def primary_metric(sc: catalog.Scenario) -> tuple[str, str, float] | None:
    """(metric, unit, target error) of the sweeps of ``sc``: the scenario's ``primary_metric`` if it names
    one, else its model's primary; None for static models."""
    spec = sc.spec
    if spec.primary is None or not spec.time_stepped:
        return None
    name, target = spec.primary
    if sc.primary_metric:
        name = sc.primary_metric
    return name, spec.metric(name).unit, target


#: the run at a scenario's own dt is refused (recorded as skipped for size) beyond these, as `pbm run` does
SINGLE_RUN_LIMITS = {"max_steps": 10_000_000, "max_bytes": 2 << 30}


@dataclass(frozen=True)
class LadderConfig:
    """How a sweep is run.  ``quick()`` is the reduced ladder of ``pbm report --quick``."""

    dt_max: float = 1 / 30  # s
    dt_min: float = 1e-5  # s
    ratio: int = 2  # dtₖ₊₁ = dtₖ / ratio
    max_steps: int = 200_000  # points needing more steps are skipped for cost
    repeats: int = 3  # timed runs per point (minimum taken)
    repeat_budget_s: float = 0.2  # stop repeating a point once its runs (setup included) took this long, s
    point_budget_s: float = 2.0  # skip a point whose run is predicted to cost more CPU s (predicted_run_s)
    default_budget_s: float | None = 10.0  # skip the run at the scenario's dt if predicted to cost more CPU s
    point_timeout_s: float = 120.0  # one point (all its runs) in the child, s
    isolate: bool = True  # run points in a child process
    warmup: bool = False  # an untimed run before the ladder's first point (every engine's adapter already
    # builds and steps a throwaway copy of its scene before each timed run: adapters.common.warm_up)

    @classmethod
    def quick(cls) -> LadderConfig:
        """Every other rung of the full ladder (÷4 per point) down to 1e-4 s, one timed run per point."""
        return cls(dt_min=1e-4, ratio=4, max_steps=20_000, repeats=1, repeat_budget_s=0.2, point_budget_s=1.0,
                   default_budget_s=4.0, point_timeout_s=60.0)

    def dts(self) -> list[float]:
        """dt_max, dt_max/ratio, … down to the last one ≥ dt_min (s)."""
        if not (self.dt_max > 0 and self.dt_min > 0 and self.dt_min <= self.dt_max):
            raise PbmError(f"the ladder needs 0 < dt_min ≤ dt_max, got dt_min = {self.dt_min:g} s,"
                           f" dt_max = {self.dt_max:g} s")
        if not (isinstance(self.ratio, int) and self.ratio >= 2):
            raise PbmError(f"the ladder's ratio must be an integer ≥ 2, got {self.ratio!r}")
        n = int(math.floor(math.log(self.dt_max / self.dt_min, self.ratio) + 1e-9)) + 1
        return [self.dt_max / self.ratio**k for k in range(n)]


def point_summary(rec: dict[str, Any], metric: str | None) -> dict[str, Any]:
    """The part of a ladder point kept in results.json (all metrics, the primary error, the cost)."""
    return {
        "dt": rec.get("dt"), "steps": rec.get("steps"), "status": rec.get("status"), "reason": rec.get("reason"),
        "error": num(rec.get("metrics", {}).get(metric)) if metric and rec.get("status") == "ok" else math.nan,
        "cost": num(rec.get("cost")), "timing_runs": rec.get("timing_runs", []),
        "metrics": rec.get("metrics", {}), "passed": rec.get("passed"), "phases": rec.get("phases", {}),
    }


def run_ladder(scenario: str, engine: Any, config: LadderConfig, truth_cache: str | None = None,
               default_dt: bool = True) -> dict[str, Any]:
    """Sweep ``scenario`` on ``engine`` over the ladder; returns the ladder with its fit.

    Returns ``{scenario, engine, metric, unit, target, points: [...], fit, cost_at_target, default}``
    where ``default`` is the full record at the scenario's own dt (with a downsampled trajectory),
    and every ladder dt appears in ``points`` with its status (ok, failed, skipped, unsupported).
    """
    sc = catalog.get(scenario)
    label = engine if isinstance(engine, str) else engine.label
    prim = primary_metric(sc)
    runner = runner_for(engine, config.isolate)
    common = {"scenario": sc.name, "engine": engine if isinstance(engine, str) else None, "measure": True,
              "truth_cache": truth_cache, "repeats": config.repeats, "repeat_budget_s": config.repeat_budget_s}
    if not isinstance(engine, str):  # an Implementation object runs in this process
        common["engine"] = engine
    out: dict[str, Any] = {"scenario": sc.name, "model": sc.model, "engine": label, "metric": None, "unit": None,
                           "target": None, "points": [], "fit": None, "cost_at_target": None, "default": None}
    if prim is not None and sc.time is not None:
        metric, unit, target = prim
        out.update(metric=metric, unit=unit, target=target)
        out["points"] = _ladder_points(sc, runner, common, config, metric)
    if default_dt:  # after the ladder, whose first point warmed the engine up
        predicted = _predicted_default_s(sc, out["points"], config.warmup)
        if config.default_budget_s is not None and predicted > config.default_budget_s:
            request = sc.request()
            rec = {"scenario": sc.name, "engine": label, "dt": request.dt, "steps": request.steps,
                   "status": "skipped", "reason": f"skipped for cost in this run: predicted {predicted:.2g} CPU-s,"
                                                  f" more than the {config.default_budget_s:g} s it allows one run"}
        else:
            warm = config.warmup and not out["points"]
            rec = runner.run({**common, "dt": None, "trajectory": "plot", "warmup": warm,
                              "limits": SINGLE_RUN_LIMITS, "oversized": "skip"}, config.point_timeout_s)
        rec.setdefault("engine", label)
        out["default"] = rec
    if prim is None or sc.time is None:
        return out
    ok = [p for p in out["points"] if p["status"] == "ok" and math.isfinite(p["error"])]
    out["fit"] = fit_order([p["dt"] for p in ok], [p["error"] for p in ok])
    out["cost_at_target"] = cost_at_error(ok, out["target"])
    return out


def predicted_run_s(rec: dict[str, Any], scale: float, warmup: bool = False) -> float:
    """Seconds one run of a job like ``rec`` should take with ``scale`` times its steps: its setup plus
    ``scale`` × its stepping.  A record has the wall seconds of its whole runs (``phases.engine_s``, setup
    included; a ``warmup`` run among them) and of each run's timed stepping (``timing_runs``); their ratio
    splits its CPU seconds (``phases.engine_cpu_s``, steady on a busy machine where wall time swells) into
    setup and stepping.  Where setup dominates (a thousand bodies to build, a first run's imports), more steps
    cost little more.  0 when nothing was measured."""
    ph = rec.get("phases") or {}
    walls = [w for w in (rec.get("timing_runs") or []) if math.isfinite(num(w))]
    runs = max(1, len(walls) + (1 if warmup else 0))
    whole = num(ph.get("engine_s")) / runs
    cpu = num(ph.get("engine_cpu_s"))
    cpu = (cpu if math.isfinite(cpu) else num(ph.get("engine_s"))) / runs
    if not math.isfinite(cpu):
        return 0.0
    stepping = min(1.0, sum(walls) / len(walls) / whole) if walls and whole > 0 else 1.0
    return cpu * (1.0 - stepping) + cpu * stepping * scale


def _predicted_default_s(sc: Any, points: list[dict[str, Any]], warmup: bool = False) -> float:
    """Seconds one run at the scenario's own dt should take, scaled by steps from the finest measured
    point's run (:func:`predicted_run_s`); 0 when nothing was measured."""
    measured = [p for p in points if p.get("status") == "ok" and (p.get("phases") or {}).get("engine_s")]
    if sc.time is None or not measured:
        return 0.0
    last = measured[-1]
    steps = max(1, round(sc.time.duration / sc.time.dt))
    return predicted_run_s(last, max(1.0, steps / max(1, last.get("steps") or 1)), warmup and last is points[0])


def _ladder_points(sc: Any, runner: Any, common: dict[str, Any], config: LadderConfig,
                   metric: str) -> list[dict[str, Any]]:
    """Every dt of the ladder as a point: measured, failed, or skipped (for cost, or after a timeout).

    A point is skipped for cost when it needs more than ``max_steps`` steps, or when one run of it is
    predicted (:func:`predicted_run_s`: the previous point's setup and ``ratio`` × its stepping) to cost more
    than ``point_budget_s`` CPU seconds.
    """
    points: list[dict[str, Any]] = []
    gave_up: str | None = None
    first = True
    predicted = 0.0  # CPU s of one run of the next point, from the previous one's
    for dt in config.dts():
        steps = max(1, round(sc.time.duration / dt))
        skip = gave_up or (f"skipped for cost: {steps} steps, more than the {config.max_steps} this run allows"
                           " a point (--max-steps)"
                           if steps > config.max_steps else None)
        if skip is None and predicted > config.point_budget_s:
            skip = (f"skipped for cost: one run predicted at {predicted:.2g} CPU-s (the previous point's setup"
                    f" and {config.ratio}× its stepping), more than the {config.point_budget_s:g} s this run"
                    " allows a point")
        if skip:
            points.append({"dt": dt, "steps": steps, "status": "skipped", "reason": skip,
                           "error": math.nan, "cost": math.nan})
            continue
        warm = first and config.warmup
        rec = runner.run({**common, "dt": dt, "warmup": warm}, config.point_timeout_s)
        predicted = predicted_run_s(rec, config.ratio, warm)
        first = False
        points.append(point_summary(rec, metric))
        if rec.get("status") == "unsupported":
            break
        if str(rec.get("reason") or "").startswith("timed out"):
            gave_up = f"not attempted: dt = {dt:.4g} s timed out, a finer step costs more"
    return points


def ladder_task(scenario: str, engine: str, config: dict[str, Any], truth_cache: str | None) -> dict[str, Any]:
    """A picklable unit of work for :func:`pbm.executor.run_all`: one (scenario, engine) ladder."""
    return run_ladder(scenario, engine, LadderConfig(**config), truth_cache=truth_cache)
