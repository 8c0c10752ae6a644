"""Stability on hard cases: did an engine survive a ``scenarios/hard_*.toml`` case, and what is the
largest step at which it does?

Each hard case names a ``kind`` in its ``hard_case`` table, and states in ``survive`` what surviving
means.  :func:`assess` checks that the run is finite (no NaN or inf in the values or the trajectory) and
then applies the criteria of the kind, which its model's spec implements
(:attr:`pbm.model.ModelSpec.hard_cases`), from the engine's own record and trajectory (run in the
engine's process, so the full per-step trajectory never travels).  ``pbm list --models`` lists the kinds.

:func:`largest_stable_dt` bisects, in log dt, for the largest step that survives within the case's
``dt_range`` — assuming survival is monotone in dt (true of every criterion of the lecture's models for a
stable integrator; the trail of probes is kept so a non-monotone engine shows).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from pbm.errors import ScenarioError

from .accuracy_ladder import is_error_controlled
from .criteria import criterion, traj_array

#: why an error-controlled variant gets no bisection for the largest stable dt
NO_BISECTION = ("no largest stable dt: an error-controlled integrator chooses its own steps (dt only spaces"
                " the samples and caps the step), so the case is judged at its own dt only")


def _finite(rec: dict[str, Any], traj: dict | None) -> dict[str, Any]:
    ok = rec.get("status") == "ok"
    bad = [k for k in (traj or {}) if traj_array(traj, k) is not None and not np.all(np.isfinite(traj_array(traj, k)))]
    return criterion("finite", 0.0 if ok and not bad else 1.0, 0.0, ok and not bad,
                     "no NaN or inf in the values or the trajectory" + (f" (non-finite: {', '.join(bad)})" if bad else ""))


def assess(sc: Any, request: Any, result: Any, rec: dict[str, Any]) -> dict[str, Any]:
    """Judge one run of a hard case: ``{survived, criteria: [...], metrics: {...}}``."""
    hc = sc.hard_case or {}
    kind = hc.get("kind")
    traj = result.trajectory if result is not None else None
    crit = [_finite(rec, traj)]
    metrics: dict[str, float] = {}
    kinds = sc.spec.hard_cases
    if kind not in kinds:
        raise ScenarioError(f"{sc.name}: hard_case.kind {kind!r} is not one of the {sc.model} model's"
                            f" ({', '.join(sorted(kinds)) or 'none'})")
    if crit[0]["passed"]:
        more, metrics = kinds[kind](hc, request, rec, traj)
        crit += more
    return {"survived": all(c["passed"] for c in crit), "criteria": crit, "metrics": metrics}


# -- bisection for the largest stable dt ----------------------------------------------------------

def dt_grid(lo: float, hi: float, ratio: float) -> list[float]:
    """Geometric grid lo … hi with neighbours at most ``ratio`` apart, the same for every engine (so the
    truths of probes at the same dt are computed once and shared through the truth cache)."""
    n = max(1, math.ceil(math.log(hi / lo) / math.log(ratio) - 1e-9))
    return [lo * (hi / lo) ** (i / n) for i in range(n)] + [hi]


def largest_stable_dt(survives: Callable[[float], bool | None], lo: float, hi: float, ratio: float = 1.05,
                      max_probes: int = 14) -> dict[str, Any]:
    """Largest dt in [lo, hi] with ``survives(dt)`` true: binary search on :func:`dt_grid` (log-spaced, so
    bisection in log dt) down to neighbours ``ratio`` apart, or ``max_probes`` runs.

    Returns ``{dt, kind, bracket, probes}``: kind ``at_least`` (survives at hi: the answer is ≥ hi),
    ``below`` (fails already at lo: < lo), ``bracket`` (largest surviving probe, smallest failing one)
    or ``unknown`` (a probe could not run).  ``probes`` is the trail [(dt, survived)], in order.
    """
    probes: list[tuple[float, bool | None]] = []
    grid = dt_grid(lo, hi, ratio)

    def probe(dt: float) -> bool | None:
        s = survives(dt)
        probes.append((dt, s))
        return s

    s_hi = probe(hi)
    if s_hi is None:
        return {"dt": None, "kind": "unknown", "bracket": [None, None], "probes": probes}
    if s_hi:
        return {"dt": hi, "kind": "at_least", "bracket": [hi, None], "probes": probes}
    s_lo = probe(lo)
    if s_lo is None:
        return {"dt": None, "kind": "unknown", "bracket": [None, hi], "probes": probes}
    if not s_lo:
        return {"dt": lo, "kind": "below", "bracket": [None, lo], "probes": probes}
    a, b = 0, len(grid) - 1  # survives at grid[a], fails at grid[b]
    while b - a > 1 and len(probes) < max_probes:
        mid = (a + b) // 2
        s = probe(grid[mid])
        if s is None:
            return {"dt": grid[a], "kind": "unknown", "bracket": [grid[a], grid[b]], "probes": probes}
        a, b = (mid, b) if s else (a, mid)
    return {"dt": grid[a], "kind": "bracket", "bracket": [grid[a], grid[b]], "probes": probes}


# -- one hard case on one engine (a picklable task for pbm.executor.run_all) -------------------------

def _slim(rec: dict[str, Any]) -> dict[str, Any]:
    hard = rec.get("hard") or {"survived": False if rec.get("status") != "unsupported" else None,
                               "criteria": [], "metrics": {}}
    return {"dt": rec.get("dt"), "steps": rec.get("steps"), "status": rec.get("status"), "reason": rec.get("reason"),
            "engine_version": rec.get("engine_version"), "survived": hard["survived"], "criteria": hard["criteria"],
            "metrics": {**{k: v for k, v in rec.get("metrics", {}).items()}, **hard["metrics"]},
            "notes": rec.get("notes", []), "config": rec.get("config", {}), "phases": rec.get("phases", {}),
            "params": rec.get("params", {})}


def run_hard_case(scenario: str, engine: Any, bisect: dict[str, Any] | None, isolate: bool = True,
                  truth_cache: str | None = None, timeout_s: float = 120.0,
                  run_budget_s: float | None = None) -> dict[str, Any]:
    """Run a hard case at its own dt (or once per value of its ``over`` parameter) and, where it has a ``dt_range``, bisect.

    ``bisect``: None (no bisection) or ``{ratio, max_probes, max_steps}``; probes that would take more than
    ``max_steps`` steps are not run (the range's lower end is raised to duration / max_steps), and a case
    whose own run would is skipped for cost (its run says so; ``survived`` is None), as is a run predicted
    (by a shorter probe) to cost more than ``run_budget_s`` CPU seconds.  Returns ``{scenario, engine, kind,
    survive, survived, runs: [...], largest_stable_dt}``; ``survived`` is None where the engine cannot
    run the case.  An error-controlled engine variant (:func:`~comparisons.accuracy_ladder.is_error_controlled`)
    is not bisected: ``no_bisection`` says why, and ``largest_stable_dt`` stays None.
    """
    from pbm import scenario as catalog

    from .worker import runner_for

    sc = catalog.get(scenario)
    hc = sc.hard_case or {}
    runner = runner_for(engine, isolate)
    label = engine if isinstance(engine, str) else engine.label
    job = {"scenario": sc.name, "engine": engine, "truth_cache": truth_cache, "assess": True, "repeats": 1,
           "measure": True, **({"limits": {"max_cpu_seconds": run_budget_s}} if run_budget_s else {})}
    out: dict[str, Any] = {"scenario": sc.name, "engine": label, "kind": hc.get("kind"), "survive": hc.get("survive"),
                           "runs": [], "largest_stable_dt": None}
    if hc.get("over"):  # one run per value of a parameter
        for x in hc.get("values", []):
            rec = _slim(runner.run({**job, "dt": None, "overrides": {hc["over"]: x}}, timeout_s))
            rec[hc["over"]] = x
            out["runs"].append(rec)
    else:
        steps = round(sc.time.duration / sc.time.dt) if sc.time is not None else 0
        max_steps = (bisect or {}).get("max_steps")
        if max_steps and steps > max_steps:  # as a ladder point over max_steps: skipped for cost, and said so
            out["runs"].append({"dt": sc.time.dt, "steps": steps, "status": "skipped", "survived": None,
                                "reason": f"skipped for cost: {steps} steps, more than the {max_steps} this run"
                                          " allows a run (--max-steps)",
                                "criteria": [], "metrics": {}, "notes": [], "config": {}, "phases": {},
                                "params": {}})
        else:
            out["runs"].append(_slim(runner.run({**job, "dt": None}, timeout_s)))
    states = [r["survived"] for r in out["runs"]]
    out["survived"] = None if any(s is None for s in states) or not states else all(states)
    out["status"] = out["runs"][0]["status"] if out["runs"] else "unsupported"
    dt_range = hc.get("dt_range")
    if dt_range and bisect is not None and out["survived"] is not None and is_error_controlled(engine):
        out["no_bisection"] = NO_BISECTION
    elif dt_range and bisect is not None and out["survived"] is not None:
        nominal = {r["dt"]: r["survived"] for r in out["runs"] if r.get("dt")}
        lo, hi = float(dt_range[0]), float(dt_range[1])
        max_steps = bisect.get("max_steps")
        if max_steps and sc.time is not None:  # probes longer than the cap are not run: raise lo
            lo = min(hi, max(lo, sc.time.duration / float(max_steps)))

        def survives(dt: float) -> bool | None:
            for d, s in nominal.items():  # the run at the case's own dt counts as a probe
                if math.isclose(d, dt, rel_tol=1e-9):
                    return s
            r = _slim(runner.run({**job, "dt": dt, "survival_only": True}, timeout_s))
            out["runs"].append({**r, "probe": True})
            return r["survived"]

        out["largest_stable_dt"] = largest_stable_dt(survives, lo, hi, ratio=float(bisect.get("ratio", 1.05)),
                                                     max_probes=int(bisect.get("max_probes", 14)))
        out["largest_stable_dt"]["range"] = [lo, hi]
    return out


def hard_case_task(scenario: str, engine: str, bisect: dict[str, Any] | None, isolate: bool,
                   truth_cache: str | None, timeout_s: float, run_budget_s: float | None = None) -> dict[str, Any]:
    return run_hard_case(scenario, engine, bisect, isolate=isolate, truth_cache=truth_cache, timeout_s=timeout_s,
                         run_budget_s=run_budget_s)
