"""The model-generic checks of bounds and truths (tests/test_bounds.py runs them on every catalog scenario;
tests/test_new_model.py shows each rejecting a broken spec).

Every function returns what is wrong, one line each naming the spec's file: empty when all is well.

1. :func:`unbounded` — every metric is bounded by the scenario's truth or says why not
   (:attr:`pbm.model.Metric.informational`).
2. :func:`statement_problems` — each bound's statement is sound: its rounding allowance fits inside it and
   is rounding-sized (at most :data:`MAX_ULPS_PER_STEP` ulps of its scale per step), its reach in
   [:data:`MIN_REACH`, 1].
3. :func:`reach_problems` — no bound is vacuous: at the scenario's step the largest error of the model's
   lecture schemes (:attr:`pbm.model.ModelSpec.schemes`) uses at least ``reach`` of what the bound allows
   beyond rounding, ``error + rounding ≥ reach·(bound − rounding)``.  A bound loosened 100× fails this
   unless its reach is below 1/100 of what the scheme uses, and :data:`MIN_REACH` forbids that.
4. :func:`perturbation_problems` — a perturbed reference breaks every bound: the reference's own answer,
   every output number moved as an error growing from nothing at t = 0 to δ at the end would move it
   (:func:`perturbed`), fails each check for some δ ≤ :data:`MAX_PERTURBATION`.
5. :func:`truth_check_problems` — every truth names its independent check (:class:`pbm.model.TruthCheck`)
   and the named test exists.
"""

from __future__ import annotations

import ast
import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from comparisons.evaluate import evaluate
from pbm import registry
from pbm import scenario as catalog
from pbm.model import ModelSpec, Tolerance, Truth, source_of, unchecked
from pbm.protocol import Request, Result

#: a reach below this would let a bound be more than 100× what the lecture scheme's error uses
MIN_REACH = 0.01
#: a rounding allowance is at most this many roundings per step of its scale (the catalog's largest is 4504
#: ulps of 1 in one evaluation, the inertia's 1e-12; a run's 4 ε per step is 4): more is not rounding
MAX_ULPS_PER_STEP = 2**13
#: the largest relative perturbation of the reference's answer a bound must catch: 10 % of every number
MAX_PERTURBATION = 0.1
LADDER = [10.0**-k for k in range(14, 0, -1)]


def run_point(sc: catalog.Scenario) -> tuple[float | None, str]:
    """(dt, why) where a scenario's bounds are judged: its own step, or a hard case's stable end
    (``dt_range[0]``: at its own step the lecture scheme may blow up, which is what the case shows)."""
    hc = sc.hard_case or {}
    if "dt_range" in hc:
        return float(hc["dt_range"][0]), f"the stable end of its dt_range, {hc['dt_range'][0]} s"
    return None, "its own step"


def unbounded(spec: ModelSpec, truth_name: str, truth: Truth) -> list[str]:
    return [f"{source_of(spec)}: model {spec.name}: truth {truth_name} bounds no {m} and the metric gives no"
            f" informational reason" for m in unchecked(spec, truth)]


def statement_problems(spec: ModelSpec, metric: str, tol: Tolerance, steps: int | None) -> list[str]:
    where = f"{source_of(spec)}: model {spec.name}: the bound on {metric}"
    out = []
    if not (math.isfinite(tol.bound) and tol.bound >= 0 and tol.why.strip()):
        out.append(f"{where} is {tol.bound!r} with reason {tol.why!r}: a bound is finite, ≥ 0 and says why")
    if not MIN_REACH <= tol.reach <= 1:
        out.append(f"{where} states reach {tol.reach}: it must be in [{MIN_REACH}, 1]")
    if tol.ulps < 0 or tol.rounding > tol.bound * (1 + 1e-12):
        out.append(f"{where} ({tol.bound:.3g}) is smaller than its rounding allowance {tol.rounding:.3g}")
    if tol.ulps > MAX_ULPS_PER_STEP * max(1, steps or 1):
        out.append(f"{where} declares {tol.ulps:.3g} ulps of {tol.scale:.3g} as rounding, more than"
                   f" {MAX_ULPS_PER_STEP} per step: that is not rounding, and must be reached")
    return out


def reach_problems(spec: ModelSpec, metric: str, tol: Tolerance, errors: dict[str, float], dt: float | None,
                   point: str) -> list[str]:
    """``errors``: each lecture scheme's value of the metric (implementation → value)."""
    allowed = tol.bound - tol.rounding
    if allowed <= 1e-9 * tol.bound:
        return []  # all rounding: the scheme may be exact
    finite = [e for e in errors.values() if math.isfinite(e)]
    worst = max(finite, default=math.nan)
    need = tol.reach * allowed - tol.rounding
    if finite and worst >= need:
        return []
    at = f"dt = {dt:g} s" if dt else "its step"
    each = ", ".join(f"{k}: {v:.3g}" for k, v in errors.items())
    message = (f"{source_of(spec)}: model {spec.name}: the bound on {metric} ({tol.bound:.3g}) is vacuous at {at}"
               f" ({point}): the lecture schemes' largest error is {worst:.3g}, {worst / tol.bound:.3g} of it, less"
               f" than the reach {tol.reach} it states ({each}): tighten the bound, or state the reach the scheme"
               " has and why")
    return [message]


def perturbed(result: Result, delta: float) -> Result:
    """The answer with every output number x moved as an error that grows from nothing at t = 0 would move
    it: x → x + δ·s·(|x| + max(|x|, 1)) with s = t/T along the trajectory and s = 1 for the values (the
    sample times kept; max|x| over the output, 1 in its SI unit where it is all zero)."""
    traj = result.trajectory or {}
    t = np.asarray(traj.get("t", []), dtype=float)
    growth = t / t[-1] if t.size and t[-1] > 0 else None

    def move(x: Any, along: bool) -> Any:
        try:
            a = np.asarray(x, dtype=float)
        except (TypeError, ValueError):
            return x
        if a.size == 0 or not np.all(np.isfinite(a)):
            return x
        s = 1.0
        if along and growth is not None and a.shape[:1] == growth.shape:
            s = growth.reshape((-1,) + (1,) * (a.ndim - 1))
        return (a + delta * s * (np.abs(a) + max(float(np.abs(a).max()), 1.0))).tolist()

    moved = None if result.trajectory is None else {k: (v if k == "t" else move(v, True)) for k, v in traj.items()}
    return dataclasses.replace(result, values={k: move(v, False) for k, v in result.values.items()}, trajectory=moved)


def perturbation_problems(spec: ModelSpec, truth_name: str, req: Request, result: Result, truth: Truth) -> list[str]:
    """Each check of ``truth`` fails, with a finite metric above its bound, for some δ ≤ MAX_PERTURBATION."""
    left = set(truth.tolerances)
    for delta in LADDER:
        if delta > MAX_PERTURBATION or not left:
            break
        for c in evaluate(truth_name, req, perturbed(result, delta), truth)["checks"]:
            v = c["value"]
            if c["metric"] in left and isinstance(v, (int, float)) and math.isfinite(v) and v > c["bound"]:
                left.discard(c["metric"])
    return [f"{source_of(spec)}: model {spec.name}: truth {truth_name} on {req.scenario}: {m} stays within its"
            f" bound when the reference's every output is moved by {MAX_PERTURBATION:.0%}: the metric does not"
            f" see the outputs, or the bound bites nothing" for m in sorted(left)]


def check_file_of(spec: ModelSpec, test: str) -> Path | None:
    """The file of a TruthCheck's ``path::function``, relative to the folder of the spec's module or one
    above it (None where none has it)."""
    rel = test.partition("::")[0]
    home = Path(source_of(spec)).resolve().parent
    for folder in [home, *home.parents][:4]:
        if (folder / rel).is_file():
            return folder / rel
    return None


def truth_check_problems(spec: ModelSpec) -> list[str]:
    where = f"{source_of(spec)}: model {spec.name}"
    out = []
    for truth in spec.truths:
        check = spec.truth_checks.get(truth)
        if check is None:
            out.append(f"{where}: truth {truth} names no independent check: add truth_checks ="
                       f' {{"{truth}": TruthCheck("tests/test_….py::test_…", "what it is compared with")}} and the'
                       f" test that compares it with a tight ODE solution or high-precision arithmetic")
            continue
        path, _, function = check.test.partition("::")
        found = check_file_of(spec, check.test)
        if not check.against.strip() or not function:
            out.append(f"{where}: truth {truth}'s check {check.test!r} names no function or no computation")
        elif found is None:
            out.append(f"{where}: truth {truth}'s check is in {path}, which does not exist: write it")
        else:
            tree = ast.parse(found.read_text(encoding="utf-8"))
            names = {n.name for n in tree.body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))}
            if function not in names:
                out.append(f"{where}: truth {truth}'s check {function} is not a test function of {path}: write it")
    return out


def scenario_problems(sc: catalog.Scenario) -> list[str]:
    """Checks 1–4 on one catalog scenario, at :func:`run_point`; the plain lecture scheme must also pass its
    truth there, unless the scenario is a hard case."""
    spec = sc.spec
    dt, point = run_point(sc)
    req = sc.request(dt=dt)
    truth = spec.truth(sc.truth, req)
    out = unbounded(spec, sc.truth, truth)
    if out:
        return out  # evaluate() refuses such a truth
    for metric, tol in truth.tolerances.items():
        out += statement_problems(spec, metric, tol, req.steps)
    results, records = {}, {}
    for scheme in spec.schemes:
        impl = registry.get(scheme.implementation)
        if impl.supports(sc.model, sc.name) is not None:
            out.append(f"{sc.name}: the lecture scheme {scheme.name} ({scheme.implementation}) does not run it:"
                       f" {impl.supports(sc.model, sc.name)}")
            continue
        results[scheme.implementation] = impl.run(req)
        records[scheme.implementation] = evaluate(sc.truth, req, results[scheme.implementation], truth)
    plain = spec.schemes[0].implementation
    if plain in records and sc.hard_case is None and not records[plain]["passed"]:
        failed = "; ".join(f"{c['metric']} {c['value']:.3g} > {c['bound']:.3g}"
                           for c in records[plain]["checks"] if not c["passed"])
        out.append(f"{sc.name}: {plain} fails its truth at {point}: {failed}")
    for metric, tol in truth.tolerances.items():
        errors = {impl: float(rec["metrics"][metric]) for impl, rec in records.items()}
        out += reach_problems(spec, metric, tol, errors, req.dt, point)
    if plain in results:
        out += perturbation_problems(spec, sc.truth, req, results[plain], truth)
    return out
