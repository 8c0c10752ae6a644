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
from pbm import registry
from pbm import scenario as catalog
from pbm.errors import PbmError
from pbm.model import Truth
from pbm.protocol import Implementation, Request

from . import mutants
from .mutants import Cause, Mutants, answer_json, public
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
    mutants: Mutants = field(default_factory=lambda: Mutants())
    public: dict[str, Any] = field(default_factory=dict)  # the scenario's published scalar and vector params

    @property
    def time_stepped(self) -> bool:
        return self.request.dt is not None

    @property
    def max_points(self) -> float:
        return self.spec.points + (self.spec.fidelity_points or 0.0)

    def answer_of(self, mutant: str) -> dict[str, Any]:
        """What ``mutant`` answers here: its scheme's answer with the entries the mistake changes (all of it
        where the mistake does not show here)."""
        ref = self.references[mutant.rpartition("@")[2]]
        if mutant not in self.mutants:
            return ref
        own = self.mutants[mutant]
        traj = None if own["trajectory"] is None and ref["trajectory"] is None else {
            **(ref["trajectory"] or {}), **(own["trajectory"] or {})}
        return {"values": {**ref["values"], **own["values"]}, "trajectory": traj}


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
        references[scheme.name] = answer_json(ref)
        for param, rounded in single_precision_requests(request):
            references[f"{scheme.name}{FLOAT32}{param}"] = answer_json(_engine(engines, scheme.implementation).run(rounded))
    reference = references[model.schemes[0].name]
    label = sc.name.replace("_", " ")
    case = PlannedCase(spec=spec, model=sc.model, label=label, title=spec.title or sc.title, checks=sc.checks,
                       request=request, truth=truth, reference=reference, references=references)
    case.public = public(sc)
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


def build(rubric: Rubric) -> Plan:
    """The plan of ``rubric`` (bad cases are PbmErrors naming the case)."""
    engines: dict[str, Implementation] = {}
    cases = [_case(spec, engines) for spec in rubric.cases]
    return Plan(rubric=rubric, cases=cases, digest=rubric.digest(),
                causes=mutants.compute(cases, lambda name: _engine(engines, name)))
