"""Run one scenario on one implementation and compare: the harness's unit of work.

:func:`run_case` is the single place where a scenario becomes a request, a request becomes a result
and a result becomes a record; the CLI, the report and the grader all call it.
"""

from __future__ import annotations

import math
import traceback
from typing import Any

from comparisons.evaluate import evaluate
from comparisons.truths import Truth

from . import registry
from . import scenario as catalog
from .errors import PbmError
from .protocol import Implementation, Request, Result, Unsupported, to_jsonable


def _finite(x: Any) -> bool:
    if isinstance(x, dict):
        return all(_finite(v) for v in x.values())
    if isinstance(x, (list, tuple)):
        return all(_finite(v) for v in x)
    if isinstance(x, float):
        return math.isfinite(x)
    return True


def record_for(sc: catalog.Scenario, request: Request, impl_label: str) -> dict[str, Any]:
    """The skeleton of a record, before anything has run."""
    declared = {k: v for k, v in request.params.items() if k in sc.params}
    return {
        "scenario": sc.name, "title": sc.title, "model": sc.model, "engine": impl_label,
        "engine_version": None, "dt": request.dt, "steps": request.steps, "duration": request.duration,
        "params": to_jsonable(declared), "status": "pending", "reason": None,
    }


def complete_record(rec: dict[str, Any], sc: catalog.Scenario, request: Request, result: Result,
                    truth: Truth | None = None, trajectories: bool = True) -> dict[str, Any]:
    """Fill a record from an implementation's result: evaluate it against the truth."""
    res = result.to_json()
    rec.update(engine=result.engine, engine_version=result.engine_version, config=res["config"],
               notes=res["notes"], timing=res["timing"])
    if not _finite(result.values):
        rec.update(status="failed", reason="non-finite values in the result", values=res["values"])
        return rec
    rec.update(evaluate(sc.truth, request, result, truth))
    rec["status"] = "ok"
    if trajectories and result.trajectory:
        rec["trajectory"] = res["trajectory"]
    return rec


def run_case(scenario: str | catalog.Scenario, engine: str | Implementation = "reference", dt: float | None = None,
             overrides: dict[str, Any] | None = None, duration: float | None = None,
             trajectories: bool = True) -> dict[str, Any]:
    """Run ``scenario`` on ``engine`` and return a JSON-ready record.

    Bad input (unknown names, bad parameters, bad dt) raises :class:`~pbm.errors.PbmError`.  A failure
    of the implementation itself does not raise: the record's ``status`` is ``unsupported`` or
    ``failed`` with a ``reason``, so a batch keeps going.
    """
    sc = catalog.get(scenario) if isinstance(scenario, str) else scenario
    impl = registry.get(engine) if isinstance(engine, str) else engine
    request = sc.request(dt=dt, overrides=overrides, duration=duration)
    rec = record_for(sc, request, impl.label)
    why = impl.supports(sc.model, sc.name)
    if why is not None:
        rec.update(status="unsupported", reason=why)
        return rec
    try:
        result = impl.run(request)
    except Unsupported as exc:
        rec.update(status="unsupported", reason=str(exc))
        return rec
    except PbmError:
        raise
    except Exception as exc:  # an engine's own failure is a finding, not a crash of the harness
        rec.update(status="failed", reason=f"{type(exc).__name__}: {exc}",
                   traceback=traceback.format_exc(limit=4))
        return rec
    return complete_record(rec, sc, request, result, trajectories=trajectories)
