"""Run one scenario on one implementation and compare: the harness's unit of work.

:func:`run_job` is the single place where a scenario becomes a request, a request becomes a result and
a result becomes a record; ``pbm run`` (:func:`run_case`), the report's ladders and hard cases, and
engine isolation all call it.  Bad input raises :class:`~pbm.errors.PbmError`; a failure of the
implementation itself never does: the record's ``status`` is ``unsupported`` or ``failed`` with a
``reason``, so a batch keeps going.  Every result is held to its model's contract
(:mod:`pbm.contract`) before it is evaluated.

A job is a plain dict (it crosses process boundaries as JSON):

``scenario``, ``engine`` (a name, or an Implementation in this process), ``dt``, ``overrides``,
``duration`` — what to run; ``trajectory`` — ``"full"`` (the sampled trajectory in the record),
``"plot"`` (≤ 400 samples of it and of the truth's series) or None; ``measure`` — add ``phases``
(engine_s, truth_s, eval_s: wall s; engine_cpu_s: CPU s of the runs), ``timing_runs`` and ``cost`` (s
per simulated s, the minimum over ``repeats`` runs, repeated while the runs so far, setup included, took
less than ``repeat_budget_s``), after a ``warmup`` run if asked; ``assess`` — judge the hard case
(:mod:`comparisons.stability`); ``survival_only`` — judge it without the truth (bisection probes);
``truth_cache`` — a directory shared by workers (:mod:`comparisons.truth_cache`); ``accuracy`` —
the target accuracy of an error-controlled engine (set as its ``accuracy`` attribute before the run);
``limits`` — ``{max_steps, max_bytes, max_seconds}``: a larger run is refused before it starts
(:class:`~pbm.scenario.SizeError`, bad input), or with ``oversized: "skip"`` recorded as skipped;
``max_cpu_seconds`` (a report's budget): a run predicted to cost more CPU seconds is skipped for cost;
``progress`` — a bar with the estimated time left on stderr for a run predicted to take over 2 s.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import threading
import time
import traceback
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

from pbm import registry
from pbm import scenario as catalog
from pbm.contract import ContractError, check_result
from pbm.errors import PbmError, located
from pbm.model import Truth
from pbm.protocol import Implementation, Request, Result, Unsupported, to_jsonable
from pbm.scenario import SizeError, SizeLimits

from .evaluate import evaluate
from .truth_cache import cached_truth


def finite(x: Any) -> bool:
    """No NaN or inf anywhere in a (nested) value."""
    if isinstance(x, dict):
        return all(finite(v) for v in x.values())
    if isinstance(x, (list, tuple)):
        return all(finite(v) for v in x)
    if isinstance(x, (float, np.floating)):
        return math.isfinite(x)
    if isinstance(x, np.ndarray):
        return bool(np.all(np.isfinite(x)))
    return True


def record_for(sc: catalog.Scenario, request: Request, impl_label: str) -> dict[str, Any]:
    """The skeleton of a record, before anything has run."""
    declared = {k: v for k, v in request.params.items() if k in sc.params}
    return {
        "scenario": sc.name, "title": sc.title, "model": sc.model, "engine": impl_label,
        "engine_version": None, "dt": request.dt, "steps": request.steps, "duration": request.duration,
        "params": to_jsonable(declared), "status": "pending", "reason": None,
    }


def _result_fields(rec: dict[str, Any], result: Result) -> None:
    """The result's engine, version, settings, notes and timing into the record (its values and trajectory are
    converted to JSON only where the record keeps them: a trajectory is most of a result)."""
    res = dataclasses.replace(result, values={}, trajectory=None).to_json()
    rec.update(engine=result.engine, engine_version=result.engine_version, config=res["config"],
               notes=res["notes"], timing=res["timing"])


def contract_failure(sc: catalog.Scenario, request: Request, result: Result) -> str | None:
    """Why the result breaks its model's contract (non-finite values first), or None."""
    if not finite(result.values):
        return "non-finite values in the result"
    try:
        check_result(sc.spec, request, result)
    except ContractError as exc:
        return f"the result breaks the {sc.model} contract: {exc}"
    return None


def complete_record(rec: dict[str, Any], sc: catalog.Scenario, request: Request, result: Result,
                    truth: Truth | None = None, trajectories: bool = True) -> dict[str, Any]:
    """Fill a record from an implementation's result: check its contract, evaluate it against the truth."""
    _result_fields(rec, result)
    why = contract_failure(sc, request, result)
    if why is not None:
        rec.update(status="failed", reason=why, values=to_jsonable(result.values))
        return rec
    rec.update(evaluate(sc.truth, request, result, truth))
    rec["status"] = "ok"
    if trajectories and result.trajectory:
        rec["trajectory"] = to_jsonable(result.trajectory)
    return rec


def survival_record(rec: dict[str, Any], sc: catalog.Scenario, request: Request, result: Result) -> dict[str, Any]:
    """A record with the engine's values (plus those derived from its own trajectory) and the hard-case
    verdict, without the truth: what a bisection probe needs, at a fraction of the cost."""
    from . import stability

    _result_fields(rec, result)
    rec["survival_only"] = True
    ok = finite(result.values)
    values = {**result.values, **(sc.spec.derived_values(request, result) if ok else {})}
    rec["values"] = to_jsonable(values)
    if ok:
        rec["status"] = "ok"
    else:
        rec.update(status="failed", reason="non-finite values in the result")
    rec["hard"] = stability.assess(sc, request, result, rec)
    return rec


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


_IMPLS: dict[str, Implementation] = {}


def implementation(engine: str | Implementation) -> Implementation:
    """The implementation called ``engine``, created once per process (engines keep compiled scenes)."""
    if not isinstance(engine, str):
        return engine
    if engine not in _IMPLS:
        _IMPLS[engine] = registry.get(engine)
    return _IMPLS[engine]


#: runs predicted to take longer than this show a progress bar (``progress`` jobs), s
PROGRESS_ABOVE_S = 2.0
#: runs of at most this many steps are not probed for their duration (they take well under a second)
PROBE_ABOVE_STEPS = 20_000


def predict_seconds(impl: Implementation, request: Request, clock: Any = time.perf_counter) -> float | None:
    """Seconds a run should take on ``clock`` (wall by default; ``time.process_time`` for CPU seconds): a
    probe of the same request with fewer steps (200 to 5000), its setup as it is plus its stepping (the
    result's timed ``wall_s`` against the probe's whole wall time) scaled by steps; None for short or static
    runs."""
    if request.steps is None or request.steps <= PROBE_ABOVE_STEPS:
        return None
    n = max(200, min(5000, request.steps // 50))
    probe = dataclasses.replace(request, steps=n, sample_stride=max(1, n // 50))
    t0, w0 = clock(), time.perf_counter()
    result = impl.run(probe)
    spent, wall = clock() - t0, time.perf_counter() - w0
    stepping = min(1.0, max(0.0, float(result.wall_s) / wall)) if wall > 0 and result.wall_s else 1.0
    return spent * (1.0 - stepping) + spent * stepping * request.steps / n


@contextmanager
def progress_bar(predicted_s: float | None, label: str) -> Iterator[None]:
    """A bar on stderr advancing with the clock against the predicted time (its ETA is the prediction's)."""
    if predicted_s is None or predicted_s <= PROGRESS_ABOVE_S:
        yield
        return
    from tqdm import tqdm

    done = threading.Event()
    bar = tqdm(total=round(predicted_s, 1), desc=label, unit="s", file=sys.stderr, dynamic_ncols=True,
               bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.0f}/{total:.0f} s predicted, ETA {remaining}")

    def tick() -> None:
        t0 = time.perf_counter()
        while not done.wait(0.25):
            bar.n = min(time.perf_counter() - t0, 0.99 * bar.total)
            bar.refresh()

    thread = threading.Thread(target=tick, daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()
        bar.close()


def _sized_request(sc: catalog.Scenario, job: dict[str, Any]) -> Request:
    lim = job.get("limits") or {}
    limits = SizeLimits(**{k: v for k, v in lim.items() if k in ("max_steps", "max_bytes") and v is not None}) \
        if lim else None
    return sc.request(dt=job.get("dt"), overrides=job.get("overrides") or None, duration=job.get("duration"),
                      limits=limits)


def _truth_used(sc: catalog.Scenario, request: Request) -> str:
    """The truth computed for the scenario's (its general truth where its assumptions fail)."""
    try:
        return sc.spec.truth_used(sc.truth, request)
    except Exception:  # noqa: BLE001 - naming it must not fail where the truth did
        return sc.truth


def _requested_accuracy(impl: Implementation, job: dict[str, Any]) -> float | None:
    """The target accuracy a run of an error-controlled variant had (the job's, else the engine's default);
    None for every other implementation."""
    from .accuracy_ladder import default_accuracy, is_error_controlled

    if not is_error_controlled(impl):
        return None
    return float(job["accuracy"]) if job.get("accuracy") is not None else default_accuracy(impl)


def run_job(job: dict[str, Any]) -> dict[str, Any]:
    """Run one job (the module docstring) and return its JSON-ready record; a measured job's ``phases``
    also get ``cpu_s``, the CPU seconds of this process over the whole job (wall phases swell on a busy
    machine, CPU seconds much less)."""
    c0 = time.process_time()
    rec = _run_job(job)
    if isinstance(rec.get("phases"), dict):
        rec["phases"]["cpu_s"] = time.process_time() - c0
    return rec


def _run_job(job: dict[str, Any]) -> dict[str, Any]:
    sc = catalog.get(job["scenario"]) if isinstance(job["scenario"], str) else job["scenario"]
    impl = implementation(job.get("engine") or "reference")
    if job.get("accuracy") is not None:  # an error-controlled engine's target for this run
        impl.accuracy = float(job["accuracy"])
    elif isinstance(job.get("engine"), str) and getattr(impl, "accuracy", None) is not None:
        impl.accuracy = None  # a named engine is kept between jobs: back to its default, not the last job's
    try:
        request = _sized_request(sc, job)
    except SizeError as exc:
        if job.get("oversized") != "skip":
            raise
        return {"scenario": sc.name, "title": sc.title, "model": sc.model, "engine": impl.label, "dt": job.get("dt"),
                "status": "skipped", "reason": f"skipped for size: {exc}"}
    rec = record_for(sc, request, impl.label)
    measure = bool(job.get("measure"))
    phases = {"engine_s": 0.0, "engine_cpu_s": 0.0, "truth_s": 0.0, "eval_s": 0.0}
    if measure:
        rec["phases"] = phases
    why = impl.supports(sc.model, sc.name)
    if why is not None:
        rec.update(status="unsupported", reason=why)
        return rec

    whole: list[float] = []  # wall s of each run, setup included (the repeat budget counts these)

    def run_once() -> Result:
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            return impl.run(request)
        finally:
            whole.append(time.perf_counter() - t0)
            phases["engine_s"] += whole[-1]
            phases["engine_cpu_s"] += time.process_time() - c0

    max_s = (job.get("limits") or {}).get("max_seconds")
    # the truth's cost is predicted from the request alone (ModelSpec.truth_cost): refused before anything runs
    truth_s, truth_why = (0.0, "") if job.get("survival_only") else sc.spec.truth_cost(sc.truth, request)
    if max_s is not None and truth_s > max_s:
        exc = SizeError("seconds", truth_s, max_s, f"the truth {sc.truth} of {sc.name} is predicted to take"
                                                   f" {truth_s:.3g} s ({truth_why}), more than the limit of {max_s:g} s;"
                                                   " a shorter --duration takes less")
        if job.get("oversized") != "skip":
            raise exc
        rec.update(status="skipped", reason=f"skipped for size: {exc}")
        return rec
    try:
        predicted = None
        if job.get("progress") or max_s is not None:
            predicted = predict_seconds(impl, request)
        if max_s is not None and predicted is not None and predicted + truth_s > max_s:
            exc = SizeError("seconds", predicted + truth_s, max_s,
                            f"{sc.name} on {impl.label} is predicted to take {predicted + truth_s:.3g} s"
                            + (f" ({predicted:.3g} s the run, {truth_s:.3g} s its truth)" if truth_s else "")
                            + f", more than the limit of {max_s:g} s")
            if job.get("oversized") != "skip":
                raise exc
            rec.update(status="skipped", reason=f"skipped for size: {exc}")
            return rec
        max_cpu = (job.get("limits") or {}).get("max_cpu_seconds")
        cpu = predict_seconds(impl, request, time.process_time) if max_cpu is not None else None
        if cpu is not None and cpu > max_cpu:  # a budget of the report's: skipped for cost, and said so
            rec.update(status="skipped", reason=f"skipped for cost: one run predicted at {cpu:.2g} CPU-s, more"
                                                f" than the {max_cpu:g} s this run allows a run")
            return rec
        if job.get("warmup"):
            run_once()
            whole.clear()
        with progress_bar(predicted if job.get("progress") else None, f"{sc.name} on {impl.label}"):
            result = run_once()
    except Unsupported as exc:
        rec.update(status="unsupported", reason=str(exc))
        return rec
    except PbmError:
        raise
    except Exception as exc:  # noqa: BLE001 - an engine's own failure is a finding, not a crash of the harness
        rec.update(status="failed", reason=located(exc),
                   traceback=traceback.format_exc(limit=4))
        return rec
    if job.get("survival_only"):
        t0 = time.perf_counter()
        rec = survival_record(rec, sc, request, result)
        phases["eval_s"] = time.perf_counter() - t0
        if measure:
            rec["timing_runs"], rec["phases"] = [float(result.wall_s)], phases
        return rec
    t0 = time.perf_counter()
    try:
        truth = cached_truth(sc.truth, request, job.get("truth_cache"))
    except PbmError:
        raise
    except Exception as exc:  # noqa: BLE001 - a truth that cannot be computed is reported, not raised
        # the harness's failure, not the implementation's: its answer is kept, the truth that ran is named
        _result_fields(rec, result)
        rec.update(status="error", values=to_jsonable(result.values),
                   reason=f"the truth {_truth_used(sc, request)} failed: {located(exc)}",
                   traceback=traceback.format_exc(limit=4))
        return rec
    phases["truth_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    mode = job.get("trajectory")
    rec = complete_record(rec, sc, request, result, truth=truth, trajectories=mode == "full")
    if mode == "plot" and result.trajectory:
        rec["trajectory"] = downsample(to_jsonable(result.trajectory))
        series = {"t": request.sample_times().tolist(), **{k: np.asarray(v).tolist() for k, v in truth.series.items()}}
        rec["truth_trajectory"] = downsample(to_jsonable(series))
    if job.get("assess"):
        from . import stability

        rec["hard"] = stability.assess(sc, request, result, rec)
    accuracy = _requested_accuracy(impl, job)
    if accuracy is not None:  # an error-controlled run is judged by the accuracy it was asked for
        from . import accuracy_contract
        from .ladder import primary_metric

        prim = primary_metric(sc)
        rec = accuracy_contract.apply(rec, sc.spec, prim[0] if prim else None, accuracy, request, result, truth)
    phases["eval_s"] = time.perf_counter() - t0
    if not measure:
        return rec
    walls = [float(result.wall_s)]
    if rec["status"] == "ok" and request.duration:
        budget = float(job.get("repeat_budget_s", 1.0))
        while len(walls) < int(job.get("repeats", 1)) and sum(whole) < budget:
            try:
                walls.append(float(run_once().wall_s))
            except Exception:
                break
        rec["cost"] = min(walls) / request.duration if min(walls) > 0 else math.nan
    rec["timing_runs"] = walls
    rec["phases"] = phases
    return rec


def run_case(scenario: str | catalog.Scenario, engine: str | Implementation = "reference", dt: float | None = None,
             overrides: dict[str, Any] | None = None, duration: float | None = None,
             trajectories: bool = True, limits: dict[str, Any] | None = None,
             progress: bool = False) -> dict[str, Any]:
    """Run ``scenario`` on ``engine`` and return a JSON-ready record (``pbm run``); ``limits`` and
    ``progress`` as in a job (the module docstring)."""
    impl = registry.get(engine) if isinstance(engine, str) else engine
    return run_job({"scenario": scenario, "engine": impl, "dt": dt, "overrides": overrides, "duration": duration,
                    "trajectory": "full" if trajectories else None, "limits": limits, "progress": progress})
