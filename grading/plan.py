"""Everything about a rubric that does not depend on the submission, computed once per batch.

For each case: the request, the analytic truth (values, series, tolerances), the answer of every lecture
scheme of the model (its spec's ``schemes``; the reference implementation) at the same dt (for the fidelity
check), for trajectory cases each Euler variant's predicted error and a second request at dt/2 (for the
error signature), and the **mutants**: what the reference answers to the same request with one mistake
operator applied (:mod:`pbm.mutation`), for every operator of the model and every lecture scheme, where that
answer differs from the scheme's own.  Operators whose answers agree on every case of the rubric are one
class (the grader cannot tell them apart here and names them together).  The plan is plain picklable data,
sent to every worker.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from comparisons.evaluate import compute_truth
from pbm import mutation, registry
from pbm import scenario as catalog
from pbm.contract import ContractError, check_result
from pbm.errors import PbmError
from pbm.model import Truth
from pbm.protocol import Implementation, Request, to_jsonable

from . import compare
from .rubric import CaseSpec, Rubric


@dataclass
class PlannedCase:
    spec: CaseSpec
    model: str
    label: str  # "free fall", "hovercraft turn": how the feedback names it
    title: str
    checks: str
    request: Request
    truth: Truth
    reference: dict[str, Any]  # {"values": …, "trajectory": …} of the model's first lecture scheme at the same dt
    references: dict[str, dict[str, Any]] = field(default_factory=dict)  # every lecture scheme's, by name
    half_request: Request | None = None
    half_truth: Truth | None = None
    predictions: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    #: mutant key ("operator@scheme") → its answer, where it differs from that scheme's answer
    mutants: dict[str, dict[str, Any]] = field(default_factory=dict)
    public: dict[str, Any] = field(default_factory=dict)  # the scenario's published scalar and vector params

    @property
    def time_stepped(self) -> bool:
        return self.request.dt is not None

    @property
    def max_points(self) -> float:
        return self.spec.points + (self.spec.fidelity_points or 0.0)

    def answer_of(self, mutant: str) -> dict[str, Any]:
        """What ``mutant`` answers here: its own answer, or its scheme's where the mistake does not show."""
        if mutant in self.mutants:
            return self.mutants[mutant]
        return self.references[mutant.rpartition("@")[2]]


@dataclass(frozen=True)
class Cause:
    """A class of mutants the rubric cannot tell apart: what feedback says when a student's answers are theirs."""

    model: str
    mutants: tuple[str, ...]  # "operator@scheme", the first one stands for the class
    sentences: tuple[str, ...]  # each operator's, on a visible case
    hidden: tuple[str, ...]  # the same without the case's inputs

    @property
    def operators(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(m.rpartition("@")[0] for m in self.mutants))


@dataclass
class Plan:
    rubric: Rubric
    cases: list[PlannedCase]
    digest: str
    causes: dict[str, list[Cause]] = field(default_factory=dict)  # model → its mutant classes

    def requests(self) -> list[tuple[str, Request]]:
        """(case name or name + '@half', request) for everything a submission is asked."""
        out = [(c.spec.name, c.request) for c in self.cases]
        out += [(c.spec.name + "@half", c.half_request) for c in self.cases if c.half_request is not None]
        return out


def _answer(result: Any) -> dict[str, Any]:
    return {"values": to_jsonable(result.values), "trajectory": to_jsonable(result.trajectory)}


def _case(spec: CaseSpec, engines: dict[str, Implementation]) -> PlannedCase:
    sc = catalog.get(spec.scenario)
    model = sc.spec
    try:
        request = sc.request(dt=spec.dt, overrides=spec.set, duration=spec.duration)
    except PbmError as exc:
        raise PbmError(f"rubric case {spec.name}: {exc}") from None
    truth = compute_truth(sc.truth, request)
    references = {}
    for scheme in model.schemes:  # every scheme the slides present for the model, computed once per batch
        ref = _engine(engines, scheme.implementation).run(request)
        references[scheme.name] = _answer(ref)
        for param, rounded in single_precision_requests(request):
            references[f"{scheme.name}{FLOAT32}{param}"] = _answer(_engine(engines, scheme.implementation).run(rounded))
    reference = references[model.schemes[0].name]
    label = sc.name.replace("_", " ")
    case = PlannedCase(spec=spec, model=sc.model, label=label, title=spec.title or sc.title, checks=sc.checks,
                       request=request, truth=truth, reference=reference, references=references)
    case.public = _public(sc)
    wants_signature = spec.signature if spec.signature is not None else not spec.hidden
    if model.signature is not None and (wants_signature or spec.hidden):
        case.predictions = model.signature.predictions(request)  # a hidden case's signature: without the order
    if wants_signature and model.signature is not None:
        half = sc.request(dt=request.dt / 2, overrides=spec.set, duration=request.duration)
        case.half_request = half
        case.half_truth = compute_truth(sc.truth, half)
    return case


def _engine(engines: dict[str, Implementation], name: str) -> Implementation:
    if name not in engines:
        engines[name] = registry.get(name)
    return engines[name]


#: the key of a scheme's answer with a course float rounded: "semi_implicit_euler|float32:kd"
FLOAT32 = "|float32:"


def single_precision_requests(request: Request) -> list[tuple[str, Request]]:
    """(param, the request with it rounded to float32) for each of the model's ``course_floats`` whose
    value float32 does not hold exactly (where it does, the scheme's own answer is the same)."""
    out = []
    for param in registry.model(request.model).course_floats:
        x = request.params.get(param)
        if isinstance(x, (int, float)) and not isinstance(x, bool) and float(np.float32(x)) != float(x):
            out.append((param, replace(request, params={**request.params, param: float(np.float32(x))})))
    return out


def _small(v: Any) -> bool:
    if isinstance(v, bool):
        return False
    if isinstance(v, (int, float)):
        return True
    return isinstance(v, list) and len(v) <= 4 and all(isinstance(x, (int, float)) for x in v)


def _public(sc: catalog.Scenario) -> dict[str, Any]:
    """The scenario file's own numbers and short vectors (published with the harness): what feedback may
    name on a hidden case ("your e is the visible cases' 0.9")."""
    return {k: v for k, v in sc.request().params.items() if _small(v)}


def published(model: str) -> dict[str, list[Any]]:
    """param → the values the model's catalog scenarios (not its hard cases) give it, in catalog order: the
    values a program tried only on the visible cases might have written in (:func:`pbm.mutation.operators`)."""
    out: dict[str, list[Any]] = {}
    for sc in catalog.catalog().values():
        if sc.model != model or sc.hard_case:
            continue
        for k, v in _public(sc).items():
            if v not in out.setdefault(k, []):
                out[k].append(v)
    return out


# -- the mutants -------------------------------------------------------------------------------------------


def _mutant_answer(op: mutation.Operator, case: PlannedCase, scheme_impl: Implementation, scheme: str,
                   seen: set[str]) -> dict[str, Any] | None:
    """What the scheme answers to the case's request with ``op`` applied, or None where ``op`` changes nothing
    here (its site is not on this scheme's path, its parameter is already that value) or the mutant gives no
    valid answer (a student making the same mistake gets no points for that case, and no comparison)."""
    request = case.request
    ref = case.references[scheme]
    if op.splice is not None:
        other = case.mutants.get(f"{op.splice[0]}@{scheme}")
        if other is None or not ref["trajectory"]:
            return None
        return {"values": ref["values"], "trajectory": {**ref["trajectory"],
                                                       **{k: other["trajectory"][k] for k in op.splice[1]}}}
    if op.site is not None:
        if op.site not in seen:
            return None
        with mutation.applied(op.site, op.alternative):
            result = _run(scheme_impl, request)
    elif op.params is not None:
        params = op.params(request.params)
        if params is None:
            return None
        result = _run(scheme_impl, replace(request, params=params))
    else:
        changed = op.answer(request.params, ref["values"], ref["trajectory"])
        return None if changed is None else {"values": changed[0], "trajectory": changed[1]}
    if result is None:
        return None
    try:
        check_result(registry.model(request.model), request, result)
    except ContractError:
        return None
    return _answer(result)


def _run(impl: Implementation, request: Request) -> Any:
    try:
        with np.errstate(all="ignore"):
            return impl.run(request)
    except (ValueError, ZeroDivisionError, OverflowError, ArithmeticError):
        return None


def _mutants(cases: list[PlannedCase], engines: dict[str, Implementation]) -> dict[str, list[Cause]]:
    """Every case's mutants (in place) and each model's classes of mutants (model → causes)."""
    causes: dict[str, list[Cause]] = {}
    by_model: dict[str, list[PlannedCase]] = {}
    for c in cases:
        by_model.setdefault(c.model, []).append(c)
    for model, mine in by_model.items():
        spec = registry.model(model)
        ops = mutation.operators(spec, published(model))
        for case in mine:
            for scheme in spec.schemes:
                impl = _engine(engines, scheme.implementation)
                with mutation.recording() as seen:
                    impl.run(case.request)
                for op in ops:
                    answer = _mutant_answer(op, case, impl, scheme.name, seen)
                    if answer is not None and not compare.same(case, answer, case.references[scheme.name]):
                        case.mutants[f"{op.key}@{scheme.name}"] = answer
        causes[model] = _classes(mine, {op.key: op for op in ops})
    return causes


def _fingerprint(cases: list[PlannedCase], key: str) -> tuple:
    """The mutant's final values on every case, to 6 digits: two mutants are compared in full only where
    these agree (answers equal to round-off nearly always agree to 6 digits; where rounding splits them,
    both stay classes of their own, each named where it matches)."""
    out = []
    for c in cases:
        for v in c.answer_of(key)["values"].values():
            try:
                out.extend(float(f"{x:.6g}") for x in np.ravel(np.asarray(v, dtype=float)))
            except (TypeError, ValueError):
                out.append(str(v))
    return tuple(out)


def _classes(cases: list[PlannedCase], ops: dict[str, mutation.Operator]) -> list[Cause]:
    """The mutants that show on some case, grouped by identical answers (to round-off) on every case."""
    keys = list(dict.fromkeys(k for c in cases for k in c.mutants))
    groups: dict[tuple, list[list[str]]] = {}
    for key in keys:
        near = groups.setdefault(_fingerprint(cases, key), [])
        for group in near:
            if all(compare.same(c, c.answer_of(key), c.answer_of(group[0])) for c in cases):
                group.append(key)
                break
        else:
            near.append([key])
    out = []
    for group in (g for near in groups.values() for g in near):
        names = list(dict.fromkeys(k.rpartition("@")[0] for k in group))
        out.append(Cause(cases[0].model, tuple(group), tuple(ops[n].sentence for n in names),
                         tuple(ops[n].hidden for n in names)))
    return out


def build(rubric: Rubric) -> Plan:
    """The plan of ``rubric`` (bad cases are PbmErrors naming the case)."""
    engines: dict[str, Implementation] = {}
    cases = [_case(spec, engines) for spec in rubric.cases]
    return Plan(rubric=rubric, cases=cases, digest=rubric.digest(), causes=_mutants(cases, engines))
