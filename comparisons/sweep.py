"""Work-precision sweeps: run a scenario on an engine over a geometric ladder of steps, and read off
the observed order of convergence, the floating-point floor and the cost at a chosen error.

Ladder
    dtₖ = dt_max / 2ᵏ for k = 0, 1, … while dtₖ ≥ dt_min (default 1/30 s down to ≈ 1.6e-5 s, 12 points).
    A point needing more than ``max_steps`` steps is *skipped for cost* and kept as such (never dropped);
    a point that fails (non-finite, crash, timeout) is kept as a failure at its dt, and the rest of the
    ladder is still attempted (after a timeout the finer, costlier points are marked not attempted).

Error
    One primary metric per lecture model (:func:`primary_metric`, the one mapping), e.g. the maximum
    over the run of |x − x_true| (m); every other metric of the record is kept too.

Cost
    Wall seconds per simulated second, ``timing.wall_s / duration`` (adapters time only the stepping,
    so the error bookkeeping is outside the timed region): the minimum over ``repeats`` runs, after a
    warm-up run at the ladder's first (cheapest) point.  Repeats stop early once the runs of a point have
    taken ``repeat_budget_s``: long runs are timed fewer times, and the point records how many.

Order
    :func:`fit_order`: least squares of log e against log dt over the asymptotic points, with the range
    of dt where that holds.  The *floor* is where halving dt stops reducing the error by ≥ 1.5×
    (:data:`MIN_DROP`) for every remaining point; the asymptotic range is the longest run of consecutive
    halvings above the floor whose local slopes agree to within :data:`SLOPE_SPREAD` (finer wins ties).

Cost at an error
    :func:`cost_at_error`: log-log interpolation of cost against error along the ladder, between the
    last point above the target and the first at or below it.

Isolation
    Each point runs in a persistent child process (:class:`ChildRunner`, one per worker process for the
    installed engines, one per student submission), so an engine that segfaults or hangs loses one
    point, not the report; the child is restarted for the next point.
"""

from __future__ import annotations

import atexit
import hashlib
import json
import math
import os
import pickle
import select
import signal
import subprocess
import sys
import tempfile
import time
import traceback
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

#: halving dt must divide the error by at least this much for the error to count as still falling
MIN_DROP = 1.5
#: the largest spread (max − min) of local slopes inside the fitted asymptotic range
SLOPE_SPREAD = 0.6

#: (metric, unit, target error for "cost at error") per lecture model; scenarios may override below
PRIMARY_BY_MODEL: dict[str, tuple[str, str, float]] = {
    "particle": ("position_error_max", "m", 1e-3),
    "particle_system": ("position_error_max_particle", "m", 1e-3),
    "bouncing_ball": ("apex_height_error_max", "m", 1e-3),
    "rigid_body_2d": ("position_error_max", "m", 1e-3),
    "rigid_body_3d": ("omega_error_max", "rad/s", 1e-3),
}
PRIMARY_BY_SCENARIO: dict[str, tuple[str, str, float]] = {
    # no force acts on the centre of mass: the position is exactly 0 for every engine; the angle moves
    "constant_torque_spin": ("angle_error_max", "rad", 1e-3),
}


def primary_metric(scenario: str, model: str) -> tuple[str, str, float] | None:
    """(metric, unit, target error) used for sweeps of ``scenario``; None for static models."""
    return PRIMARY_BY_SCENARIO.get(scenario) or PRIMARY_BY_MODEL.get(model)


@dataclass(frozen=True)
class LadderConfig:
    """How a sweep is run.  ``quick()`` is the reduced ladder of ``pbm report --quick``."""

    dt_max: float = 1 / 30  # s
    dt_min: float = 1e-5  # s
    max_steps: int = 200_000  # points needing more steps are skipped for cost
    repeats: int = 5  # timed runs per point (minimum taken)
    repeat_budget_s: float = 0.5  # stop repeating a point once its runs took this long, s
    point_budget_s: float = 8.0  # skip a point whose predicted run (2× the previous one's) is longer, s
    default_budget_s: float | None = None  # skip the run at the scenario's dt if predicted longer (quick)
    point_timeout_s: float = 120.0  # one point (all its runs) in the child, s
    isolate: bool = True  # run points in a child process

    @classmethod
    def quick(cls) -> "LadderConfig":
        return cls(dt_min=1e-4, max_steps=20_000, repeats=1, repeat_budget_s=0.2, point_budget_s=1.0,
                   default_budget_s=8.0, point_timeout_s=60.0)

    def dts(self) -> list[float]:
        """dt_max, dt_max/2, … down to the last one ≥ dt_min (s)."""
        if not (self.dt_max > 0 and self.dt_min > 0 and self.dt_min <= self.dt_max):
            from pbm.errors import PbmError

            raise PbmError(f"the ladder needs 0 < dt_min ≤ dt_max, got dt_min = {self.dt_min:g} s,"
                           f" dt_max = {self.dt_max:g} s")
        n = int(math.floor(math.log2(self.dt_max / self.dt_min) + 1e-9)) + 1
        return [self.dt_max / 2**k for k in range(n)]


# -- numbers out of JSON records -------------------------------------------------------------------

def num(x: Any) -> float:
    """A record's number as a float (JSON keeps NaN and inf as strings); NaN when absent."""
    if x is None:
        return math.nan
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


# -- one point: run, evaluate, time ------------------------------------------------------------------

_IMPLS: dict[str, Any] = {}


def _impl(engine: Any):
    from pbm import registry

    if not isinstance(engine, str):
        return engine
    if engine not in _IMPLS:
        _IMPLS[engine] = registry.get(engine)
    return _IMPLS[engine]


def cached_truth(truth_name: str, request: Any, cache_dir: str | None):
    """The truth for ``request``, computed once per machine when ``cache_dir`` is given (atomic pickles;
    a lock file per truth makes concurrent workers wait for the one computing it instead of repeating it)."""
    from comparisons.truths import compute

    if not cache_dir:
        return compute(truth_name, request)
    key = hashlib.sha256(json.dumps([truth_name, request.to_json()], sort_keys=True, default=str)
                         .encode()).hexdigest()[:32]
    path = Path(cache_dir) / f"{key}.pkl"
    try:
        with open(path, "rb") as fh:
            return pickle.load(fh)
    except (OSError, pickle.UnpicklingError, EOFError):
        pass
    Path(cache_dir).mkdir(parents=True, exist_ok=True)
    lock = path.with_suffix(".lock")
    try:  # one process computes each truth; the others wait for its file (up to 60 s, then compute)
        os.close(os.open(lock, os.O_CREAT | os.O_EXCL))
    except FileExistsError:
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            time.sleep(0.02)
            try:
                with open(path, "rb") as fh:
                    return pickle.load(fh)
            except (OSError, pickle.UnpicklingError, EOFError):
                if not lock.exists():
                    break  # the other process failed: compute it here
    try:
        tr = compute(truth_name, request)
        fd, tmp = tempfile.mkstemp(dir=cache_dir, suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            pickle.dump(tr, fh)
        os.replace(tmp, path)
    finally:
        lock.unlink(missing_ok=True)
    return tr


def downsample(traj: dict[str, Any] | None, n: int = 400) -> dict[str, Any] | None:
    """Every key of a sampled trajectory at ≤ n evenly strided samples (the last one kept)."""
    if not traj or "t" not in traj:
        return None
    k = len(traj["t"])
    idx = sorted(set(np.linspace(0, k - 1, min(n, k)).round().astype(int).tolist()))
    out = {}
    for key, val in traj.items():
        try:
            out[key] = [val[i] for i in idx]
        except (TypeError, IndexError):
            pass
    return out


def measure_point(job: dict[str, Any]) -> dict[str, Any]:
    """Run one (scenario, engine, dt) and return its record with timings.

    ``job``: scenario, engine, dt, overrides, duration, repeats, repeat_budget_s, warmup (bool),
    keep_trajectory (bool: keep a downsampled trajectory and the truth's series, for plots),
    assess (bool: judge the hard case from the full trajectory, see comparisons.stability),
    survival_only (bool: judge the hard case without the truth or the metrics: bisection probes),
    truth_cache (dir or None).  Bad input raises PbmError; an engine failure is a record.
    The record gains ``cost`` (s per simulated s), ``timing_runs`` (stepping wall s of each run)
    and ``phases`` (engine_s, truth_s, eval_s: where this process's time went).
    """
    from pbm import scenario as catalog
    from pbm.errors import PbmError
    from pbm.protocol import Unsupported, to_jsonable
    from pbm.runner import complete_record, record_for

    sc = catalog.get(job["scenario"])
    impl = _impl(job["engine"])
    request = sc.request(dt=job.get("dt"), overrides=job.get("overrides") or None, duration=job.get("duration"))
    rec = record_for(sc, request, impl.label)
    phases = {"engine_s": 0.0, "truth_s": 0.0, "eval_s": 0.0}
    rec["phases"] = phases
    why = impl.supports(sc.model, sc.name)
    if why is not None:
        rec.update(status="unsupported", reason=why)
        return rec

    def run_once():
        t0 = time.perf_counter()
        try:
            return impl.run(request)
        finally:
            phases["engine_s"] += time.perf_counter() - t0

    try:
        if job.get("warmup"):
            run_once()
        result = run_once()
    except Unsupported as exc:
        rec.update(status="unsupported", reason=str(exc))
        return rec
    except PbmError:
        raise
    except Exception as exc:  # noqa: BLE001 - the engine's failure is a finding
        rec.update(status="failed", reason=f"{type(exc).__name__}: {exc}", traceback=traceback.format_exc(limit=4))
        return rec
    if job.get("survival_only"):  # a bisection probe: judged on the engine's own trajectory, no truth
        t0 = time.perf_counter()
        rec = _survival_record(rec, sc, request, result)
        phases["eval_s"] = time.perf_counter() - t0
        rec["timing_runs"], rec["phases"] = [float(result.wall_s)], phases
        return rec
    t0 = time.perf_counter()
    try:
        truth = cached_truth(sc.truth, request, job.get("truth_cache"))
    except PbmError:
        raise
    except Exception as exc:  # noqa: BLE001
        rec.update(status="error", reason=f"truth {sc.truth} failed: {type(exc).__name__}: {exc}")
        return rec
    phases["truth_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    rec = complete_record(rec, sc, request, result, truth=truth, trajectories=False)
    if job.get("keep_trajectory") and result.trajectory:
        rec["trajectory"] = downsample(to_jsonable(result.trajectory))
        t = np.asarray(request.sample_times())
        series = {"t": t.tolist(), **{k: np.asarray(v).tolist() for k, v in truth.series.items()}}
        rec["truth_trajectory"] = downsample(to_jsonable(series))
    if job.get("assess"):
        from comparisons import stability

        rec["hard"] = stability.assess(sc, request, result, rec)
    phases["eval_s"] = time.perf_counter() - t0
    walls = [float(result.wall_s)]
    if rec["status"] == "ok" and request.duration:
        budget = float(job.get("repeat_budget_s", 1.0))
        while len(walls) < int(job.get("repeats", 1)) and sum(walls) < budget:
            try:
                walls.append(float(run_once().wall_s))
            except Exception:  # noqa: BLE001 - a failing repeat does not undo the measured run
                break
        rec["cost"] = min(walls) / request.duration if min(walls) > 0 else math.nan
    rec["timing_runs"] = walls
    rec["phases"] = phases
    return rec


def _survival_record(rec: dict[str, Any], sc: Any, request: Any, result: Any) -> dict[str, Any]:
    """A record with the engine's values (plus those derived from its own trajectory) and the hard-case
    verdict, without the truth: what a bisection probe needs, at a fraction of the cost."""
    from comparisons import stability
    from comparisons.evaluate import derived_values
    from pbm.protocol import to_jsonable
    from pbm.runner import _finite

    res = result.to_json()
    rec.update(engine=result.engine, engine_version=result.engine_version, config=res["config"],
               notes=res["notes"], timing=res["timing"], survival_only=True)
    values = {**result.values, **(derived_values(request, result) if _finite(result.values) else {})}
    rec["values"] = to_jsonable(values)
    if not _finite(result.values):
        rec.update(status="failed", reason="non-finite values in the result")
    else:
        rec["status"] = "ok"
    rec["hard"] = stability.assess(sc, request, result, rec)
    return rec


# -- where points run: in this process, or in a persistent child per engine -------------------------

class InProcessRunner:
    """Runs points here (tests, trusted engines, Implementation objects that cannot be pickled)."""

    def run(self, job: dict[str, Any], timeout_s: float | None = None) -> dict[str, Any]:
        return measure_point(job)

    def close(self) -> None:
        pass


class ChildRunner:
    """A child ``python -m comparisons.sweep`` answering one JSON job per line on a private pipe.

    A child that dies (signal, exit) or runs past the timeout yields a failed record for that job and is
    restarted for the next one; its stderr goes to a temporary file whose last line names the cause.
    """

    def __init__(self, command: list[str] | None = None) -> None:
        self.command = command or [sys.executable, "-m", "comparisons.sweep"]
        self.proc: subprocess.Popen | None = None
        self.err = None

    def _start(self) -> None:
        self.err = tempfile.TemporaryFile(mode="w+")
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        self.proc = subprocess.Popen(self.command, stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=self.err, text=True, env=env)

    def _stderr_tail(self) -> str:
        try:
            self.err.seek(0)
            lines = [ln for ln in self.err.read().splitlines() if ln.strip()]
            return lines[-1] if lines else "no message"
        except (OSError, ValueError):
            return "no message"

    def close(self) -> None:
        if self.proc is not None:
            try:
                self.proc.stdin.close()
                self.proc.wait(timeout=2)
            except Exception:  # noqa: BLE001
                self.proc.kill()
                self.proc.wait()
        self.proc = None

    def _kill(self) -> None:
        if self.proc is not None:
            self.proc.kill()
            self.proc.wait()
        self.proc = None

    def run(self, job: dict[str, Any], timeout_s: float | None = None) -> dict[str, Any]:
        from pbm.errors import PbmError

        if self.proc is None or self.proc.poll() is not None:
            self._start()
        base = {"scenario": job["scenario"], "engine": job["engine"], "dt": job.get("dt"), "status": "failed",
                "params": job.get("overrides") or {}, "phases": {}}
        try:
            self.proc.stdin.write(json.dumps(job) + "\n")
            self.proc.stdin.flush()
        except BrokenPipeError:
            pass
        deadline = time.monotonic() + (timeout_s or 1e9)
        line = ""
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                self._kill()
                return {**base, "reason": f"timed out after {timeout_s:g} s"}
            ready, _, _ = select.select([self.proc.stdout], [], [], min(left, 1.0))
            if ready:
                line = self.proc.stdout.readline()
                break
        if not line:  # the child died
            code = self.proc.wait()
            tail = self._stderr_tail()
            self.proc = None
            if code < 0:
                return {**base, "reason": f"engine process killed by {signal.Signals(-code).name} (crash)"}
            return {**base, "reason": f"engine process exited with status {code}: {tail}"}
        try:
            msg = json.loads(line)
        except json.JSONDecodeError:
            self._kill()
            return {**base, "reason": f"engine process printed something other than a record: {line[:80]!r}"}
        if "pbm_error" in msg:
            raise PbmError(msg["pbm_error"])
        return msg


_RUNNERS: dict[str, ChildRunner] = {}


def runner_for(engine: Any, isolate: bool) -> InProcessRunner | ChildRunner:
    """The persistent child of this process for installed engines (one for all: each start costs ≈ 1 s of
    imports), or one per student submission; or an in-process runner."""
    if not isolate or not isinstance(engine, str):
        return InProcessRunner()
    base = engine if engine.startswith("student:") else "engines"
    if base not in _RUNNERS:
        _RUNNERS[base] = ChildRunner()
    return _RUNNERS[base]


@atexit.register
def close_runners() -> None:
    """Stop every child this process started (each also exits by itself when its stdin closes)."""
    for r in list(_RUNNERS.values()):
        r.close()
    _RUNNERS.clear()


def _child_main() -> None:
    """The child's loop: one job per stdin line, one record per line on the original stdout; anything an
    engine prints (C libraries write to fd 1) is moved to stderr."""
    from pbm.errors import PbmError
    from pbm.protocol import to_jsonable

    out = os.fdopen(os.dup(1), "w")
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    for line in sys.stdin:
        if not line.strip():
            continue
        job = json.loads(line)
        try:
            rec = measure_point(job)
        except PbmError as exc:
            rec = {"pbm_error": str(exc)}
        out.write(json.dumps(to_jsonable(rec)) + "\n")
        out.flush()


# -- a ladder -------------------------------------------------------------------------------------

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
    from pbm import scenario as catalog

    sc = catalog.get(scenario)
    label = engine if isinstance(engine, str) else engine.label
    prim = primary_metric(sc.name, sc.model)
    runner = runner_for(engine, config.isolate)
    common = {"scenario": sc.name, "engine": engine if isinstance(engine, str) else None,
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
        predicted = _predicted_default_s(sc, out["points"])
        if config.default_budget_s is not None and predicted > config.default_budget_s:
            request = sc.request()
            rec = {"scenario": sc.name, "engine": label, "dt": request.dt, "steps": request.steps,
                   "status": "skipped", "reason": f"skipped for cost in this run: predicted {predicted:.2g} s"
                                                  f" > default_budget_s = {config.default_budget_s:g} s (--quick)"}
        else:
            rec = runner.run({**common, "dt": None, "keep_trajectory": True, "warmup": not out["points"]},
                             config.point_timeout_s)
        rec.setdefault("engine", label)
        out["default"] = rec
    if prim is None or sc.time is None:
        return out
    ok = [p for p in out["points"] if p["status"] == "ok" and math.isfinite(p["error"])]
    out["fit"] = fit_order([p["dt"] for p in ok], [p["error"] for p in ok])
    out["cost_at_target"] = cost_at_error(ok, out["target"])
    return out


def _predicted_default_s(sc: Any, points: list[dict[str, Any]]) -> float:
    """Seconds one run at the scenario's own dt should take, scaled by steps from the finest measured
    point's run (setup included, so an overestimate when setup dominates); 0 when nothing was measured."""
    measured = [p for p in points if p.get("status") == "ok" and (p.get("phases") or {}).get("engine_s")]
    if sc.time is None or not measured:
        return 0.0
    last = measured[-1]
    runs = max(1, len(last.get("timing_runs") or [0]) + (1 if last is points[0] else 0))
    per_run = num(last["phases"]["engine_s"]) / runs
    steps = max(1, round(sc.time.duration / sc.time.dt))
    return per_run * max(1.0, steps / max(1, last.get("steps") or 1))


def _ladder_points(sc: Any, runner: Any, common: dict[str, Any], config: LadderConfig,
                   metric: str) -> list[dict[str, Any]]:
    """Every dt of the ladder as a point: measured, failed, or skipped (for cost, or after a timeout).

    A point is skipped for cost when it needs more than ``max_steps`` steps, or when one run of it is
    predicted (twice the previous point's run: twice the steps) to take longer than ``point_budget_s``.
    """
    points: list[dict[str, Any]] = []
    gave_up: str | None = None
    first = True
    per_run = 0.0  # wall s of one run of the previous point (setup included)
    for dt in config.dts():
        steps = max(1, round(sc.time.duration / dt))
        skip = gave_up or (f"skipped for cost: {steps} steps > max_steps = {config.max_steps}"
                           if steps > config.max_steps else None)
        if skip is None and 2 * per_run > config.point_budget_s:
            skip = (f"skipped for cost: one run predicted at {2 * per_run:.2g} s (twice the previous point's)"
                    f" > point_budget_s = {config.point_budget_s:g} s")
        if skip:
            points.append({"dt": dt, "steps": steps, "status": "skipped", "reason": skip,
                           "error": math.nan, "cost": math.nan})
            continue
        rec = runner.run({**common, "dt": dt, "warmup": first}, config.point_timeout_s)
        runs = len(rec.get("timing_runs") or [0]) + (1 if first else 0)
        per_run = num((rec.get("phases") or {}).get("engine_s")) / runs
        per_run = per_run if math.isfinite(per_run) else 0.0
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


# -- order, floor, cost at an error -------------------------------------------------------------------

@dataclass
class Fit:
    """The observed order of a ladder: e ≈ C·dtᵖ for dt in [dt_lo, dt_hi], and where the error stops."""

    order: float | None = None  # p, fitted slope of log e against log dt
    order_stderr: float | None = None  # standard error of p (None with two points)
    dt_lo: float | None = None  # s, finest dt of the fitted range
    dt_hi: float | None = None  # s, coarsest dt of the fitted range
    n_points: int = 0
    constant: float | None = None  # C, error units / sᵖ
    floor_dt: float | None = None  # s: from this dt down, the error no longer falls by ≥ MIN_DROP per halving
    floor_error: float | None = None  # the error at floor_dt
    best_error: float | None = None  # smallest error on the ladder
    local_slopes: list[float] = field(default_factory=list)
    note: str = ""

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def fit_order(dts: Iterable[float], errors: Iterable[float], min_drop: float = MIN_DROP,
              spread: float = SLOPE_SPREAD) -> dict[str, Any]:
    """Observed order of convergence with its range of validity and the floor (rules in the module doc).

    ``dts`` and ``errors`` are the ladder's successful points (any order); zero errors count as at the
    floor.  Returns :class:`Fit` as a dict.
    """
    pts = sorted(((float(d), float(e)) for d, e in zip(dts, errors) if math.isfinite(e) and e >= 0),
                 key=lambda p: -p[0])
    fit = Fit()
    if not pts:
        fit.note = "no successful point"
        return fit.to_json()
    d = np.array([p[0] for p in pts])
    e = np.array([p[1] for p in pts])
    fit.best_error = float(e.min())
    if len(pts) < 2:
        fit.note = "one successful point: no slope"
        return fit.to_json()
    n = len(pts)
    halvings = np.log2(d[:-1] / d[1:])
    with np.errstate(divide="ignore", invalid="ignore"):
        drop = np.where(e[1:] > 0, (e[:-1] / e[1:]) ** (1 / halvings), np.where(e[:-1] > 0, np.inf, 1.0))
        slopes = np.where((e[:-1] > 0) & (e[1:] > 0), np.log(e[:-1] / e[1:]) / np.log(d[:-1] / d[1:]), np.nan)
    fit.local_slopes = [float(s) for s in slopes]
    falling = drop >= min_drop
    j = n - 1  # the floor starts at the first point from which no later halving falls
    while j > 0 and not falling[j - 1]:
        j -= 1
    if j < n - 1:
        fit.floor_dt, fit.floor_error = float(d[j]), float(e[j])
    # candidate pairs above the floor that fall with a finite slope; the longest run of consistent slopes
    best: tuple[int, int] | None = None
    for a in range(j):
        if not (falling[a] and math.isfinite(slopes[a])):
            continue
        lo = hi = slopes[a]
        b = a
        while b + 1 < j and falling[b + 1] and math.isfinite(slopes[b + 1]):
            lo, hi = min(lo, slopes[b + 1]), max(hi, slopes[b + 1])
            if hi - lo > spread:
                break
            b += 1
        if best is None or (b - a) >= (best[1] - best[0]):
            best = (a, b)
    if best is None:
        fit.note = ("the error does not fall with dt on this ladder: at the floor from the largest step"
                    if j == 0 else "no halving reduces the error by ≥ 1.5×")
        return fit.to_json()
    a, b = best
    x, y = np.log(d[a:b + 2]), np.log(e[a:b + 2])
    if len(x) > 2:
        coef, cov = np.polyfit(x, y, 1, cov=True)
        fit.order_stderr = float(math.sqrt(cov[0, 0]))
    else:
        coef = np.polyfit(x, y, 1)
    fit.order, fit.constant = float(coef[0]), float(math.exp(coef[1]))
    fit.dt_hi, fit.dt_lo, fit.n_points = float(d[a]), float(d[b + 1]), int(b + 2 - a)
    if j == n - 1:
        fit.note = "no floor on this ladder: the error still falls at the finest step"
    return fit.to_json()


def cost_at_error(points: list[dict[str, Any]], target: float) -> dict[str, Any] | None:
    """Cost (s per simulated s) at error ``target``, by log-log interpolation along the ladder.

    Walks from the largest dt down: between the last point above the target and the first at or
    below it, log cost is linear in log error.  Returns ``{cost, kind, dt}`` with kind
    ``interpolated``, or ``upper_bound`` when the largest step already meets the target (its cost
    bounds the cost at the target from above); None when no point reaches the target.
    """
    pts = sorted((p for p in points if math.isfinite(num(p.get("error"))) and math.isfinite(num(p.get("cost")))
                  and num(p.get("cost")) > 0), key=lambda p: -p["dt"])
    if not pts or not target > 0:
        return None
    if pts[0]["error"] <= target:
        return {"cost": pts[0]["cost"], "kind": "upper_bound", "dt": pts[0]["dt"]}
    for p, q in zip(pts[:-1], pts[1:]):
        if p["error"] > target >= q["error"]:
            if q["error"] <= 0:
                return {"cost": q["cost"], "kind": "upper_bound", "dt": q["dt"]}
            f = (math.log(target) - math.log(p["error"])) / (math.log(q["error"]) - math.log(p["error"]))
            cost = math.exp(math.log(p["cost"]) + f * (math.log(q["cost"]) - math.log(p["cost"])))
            dt = math.exp(math.log(p["dt"]) + f * (math.log(q["dt"]) - math.log(p["dt"])))
            return {"cost": cost, "kind": "interpolated", "dt": dt}
    return None


def cheaper_ratio(a: dict[str, Any] | None, b: dict[str, Any] | None) -> tuple[float, str] | None:
    """How many times cheaper A is than B at the same error: (ratio, qualifier '' or '≥'), or None.

    A's cost is exact or an upper bound; a bound on A makes the ratio a lower bound.  If B's cost is
    only an upper bound the comparison says nothing, and None is returned.
    """
    if not a or not b or b["kind"] != "interpolated" or not a["cost"] > 0:
        return None
    return b["cost"] / a["cost"], ("" if a["kind"] == "interpolated" else "≥")


if __name__ == "__main__":
    _child_main()
