"""A lecture model's home: everything the harness knows about one model, in one object.

Every part of the harness — scenario validation, the output contract, evaluation, sweeps, hard cases,
the report, grading and the protocol document — asks the model's :class:`ModelSpec` instead of keeping
a table of its own.  Specs are plugins, found like engines (:mod:`pbm.registry`, entry-point group
``pbm.models``); the lecture's models live one per module in the top-level ``models`` package.

Rules for writing a model
=========================

1. Subclass :class:`ModelSpec` in a module of its own and set :attr:`~ModelSpec.name` (an identifier;
   implementations answer it with ``run_<name>``), :attr:`~ModelSpec.title` and
   :attr:`~ModelSpec.lecture`.
2. Declare every parameter in :attr:`~ModelSpec.params` (:class:`ParamSpec`: unit, doc, range).  A
   scenario of the model gives their values; its file may narrow a range but never widen it.
3. Declare the outputs: :attr:`~ModelSpec.values` and, for time-stepped models,
   :attr:`~ModelSpec.trajectory` (key → :class:`Shape`).  The contract (:mod:`pbm.contract`) holds every
   implementation's result to them — the reference, the engines and students alike.
4. Inputs the harness makes for every implementation (random velocities from a seed, an inertia from a
   size) come from :meth:`~ModelSpec.derive`, never from an implementation.
5. Register each analytic truth in :attr:`~ModelSpec.truths` (name → function of the request returning a
   :class:`Truth` with values, series at the sample times and tolerances with their reasons).
   :meth:`~ModelSpec.why_not` says when a truth's assumptions do not hold for a request;
   :meth:`~ModelSpec.truth` then uses the model's general truth.  A truth never imports the reference.
6. Declare the metrics (:class:`Metric`, with units) and the primary one for sweeps
   (:attr:`~ModelSpec.primary`).  A model without metrics, a tolerance on a metric the model does not
   compute, or a result missing an output is an error, never a pass.
7. Say how the report plots it (:attr:`~ModelSpec.plot`), which lecture schemes a faithful
   implementation may use (:attr:`~ModelSpec.schemes`; :attr:`~ModelSpec.course_floats` names the
   parameters the course's own classes keep in single precision), which mistakes grading can name
   (the mistake operators below) and what the protocol document says about it (:attr:`~ModelSpec.doc`,
   :attr:`~ModelSpec.example`).
8. Hard-case criteria that only make sense for this model go in :attr:`~ModelSpec.hard_cases`.
9. Name no other model: a model is added by its spec, its reference, a scenario and its test.
10. Mistake operators (:mod:`pbm.mutation`): :attr:`~ModelSpec.sites` names the places of the reference
    computation where a student goes wrong (each site the reference asks about is declared, each declared
    site is asked about); :attr:`~ModelSpec.constants` the parameters a program might hard-code, with
    :attr:`~ModelSpec.constants_written` the course's own values of them; :attr:`~ModelSpec.more_operators`
    mistakes no site expresses (a derived input computed otherwise, an answer in another convention).
11. Every output is graded by some case of the default rubric, or listed in :attr:`~ModelSpec.informational`
    with the reason it is not.

Units are SI throughout; every unit is spelled out in the spec.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from .errors import UnknownNameError
from .mutation import Operator, Site, Written
from .protocol import Request, Result


@dataclass(frozen=True)
class ParamSpec:
    """A parameter of a model: its unit, what it is, and the values it may take."""

    unit: str  # SI unit, "1" for dimensionless, "" for non-numeric
    doc: str
    min: float | None = None
    max: float | None = None
    exclusive_min: bool = False
    exclusive_max: bool = False
    choices: tuple[str, ...] | None = None
    required: bool = True
    hidden: bool = False  # made by the harness (derive), not settable


@dataclass(frozen=True)
class Shape:
    """The shape of one output: ``()`` a number, ``(3,)`` a 3-vector, ``("k", 3)`` one row per sample.

    Symbolic sizes come from :meth:`ModelSpec.sizes`; a size written ``"<=name"`` allows a shorter list
    (a ball that stops bouncing has fewer apexes).
    """

    dims: tuple[int | str, ...]
    unit: str
    doc: str
    #: "quaternion": unit quaternions (w, x, y, z) in the last dimension, compared as rotations (q and −q agree)
    kind: str = ""


@dataclass(frozen=True)
class Tolerance:
    """A pass criterion ``metric ≤ bound``, and why the bound is what it is."""

    bound: float
    why: str


@dataclass
class Truth:
    """Exact values (the outputs' keys), exact series at the request's sample times, tolerances.

    ``sample_bounds`` (series key → one bound per sample time) bounds the lecture scheme's error at each
    sample where that error grows with t, so each sample is judged against its own time's bound (where a
    series first goes wrong); the scalar ``tolerances`` alone score.  ``lecture_tolerances`` bound what only the
    lecture's own scheme meets (the step at which it records each impact): grading scores them, as the
    protocol asks for that scheme; the report's engines, which use others, are not judged by them.
    """

    values: dict[str, Any]
    series: dict[str, np.ndarray] = field(default_factory=dict)
    tolerances: dict[str, Tolerance] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    sample_bounds: dict[str, np.ndarray] = field(default_factory=dict)
    lecture_tolerances: dict[str, Tolerance] = field(default_factory=dict)


@dataclass(frozen=True)
class MetricInput:
    """What a metric is computed from: the implementation's values (with those derived from its own
    trajectory), its trajectory, the truth and the request."""

    values: Mapping[str, Any]
    trajectory: Mapping[str, Any] | None
    truth: Truth
    request: Request


@dataclass(frozen=True)
class Metric:
    """One error measure of a model, in ``unit``.

    ``value_keys`` and ``mode`` tell grading which values the metric measures and how an entry is
    compared with its bound (``abs``, ``rel``, ``rel_max``, ``ulps``, ``abs_row``), so feedback can name
    the first wrong entry; ``series`` names the trajectory key whose samples it bounds.
    """

    name: str
    unit: str
    doc: str
    compute: Callable[[MetricInput], float]
    value_keys: tuple[str, ...] = ()
    mode: str = "abs"
    series: str | None = None


@dataclass(frozen=True)
class Plot:
    """How the report and the feedback plot a trajectory: one component of a key against t, or the
    x–y path of a position.

    The feedback page shows what went wrong, else the first of ``feedback`` that moves (the last one
    in any case), with every component (``all_components``) or the one that moves most.  ``hlines`` and
    ``vlines`` name truth values drawn as horizontal and vertical lines where the truth has no series
    (the bounce's apex heights and impact times).
    """

    key: str
    label: str
    index: int | None = None
    path: bool = False
    feedback: tuple[str, ...] = ()
    all_components: bool = False
    hlines: str | None = None
    vlines: str | None = None


@dataclass(frozen=True)
class Scheme:
    """A way of computing the model that the slides present, and which implementation computes it
    (the reference implementation or one of its variants)."""

    name: str
    label: str  # "the slides' semi-implicit Euler (§1.3)"
    implementation: str = "reference"


@dataclass(frozen=True)
class DocExample:
    """The worked example of the protocol document: a scenario at a tiny size."""

    scenario: str
    dt: float | None = None
    duration: float | None = None
    overrides: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Signature:
    """What grading needs to name the integrator behind a trajectory's error: the series compared and
    each scheme's predicted error dt·e₁ at the request's sample times (scheme → key → array)."""

    series: tuple[str, ...]
    predictions: Callable[[Request], dict[str, dict[str, np.ndarray]]]


TruthFn = Callable[[Request], Truth]
HardCaseFn = Callable[..., tuple[list[dict[str, Any]], dict[str, float]]]


class ModelSpec:
    """One lecture model (the module docstring gives the rules).  Class attributes declare; the
    methods have defaults that most models keep."""

    name: ClassVar[str]
    title: ClassVar[str]  # the report's section title
    lecture: ClassVar[str]  # "1.3"
    time_stepped: ClassVar[bool] = False  # requests carry dt and steps; results a trajectory if declared
    order: ClassVar[float] = 100.0  # position among the report's sections (the slides' order)
    params: ClassVar[dict[str, ParamSpec]] = {}
    values: ClassVar[dict[str, Shape]] = {}
    trajectory: ClassVar[dict[str, Shape]] = {}
    truths: ClassVar[dict[str, TruthFn]] = {}
    general_truth: ClassVar[str | None] = None  # used where another truth's assumptions fail
    metrics: ClassVar[tuple[Metric, ...]] = ()
    primary: ClassVar[tuple[str, float] | None] = None  # (metric, target error for cost at error)
    plot: ClassVar[Plot | None] = None
    schemes: ClassVar[tuple[Scheme, ...]] = (Scheme("reference", "the reference implementation"),)
    fidelity: ClassVar[tuple[tuple[str, ...], tuple[str, ...]]] = ((), ())  # value keys, series keys
    #: scalar parameters the course's own classes keep in single precision (param → where), e.g.
    #: CHovercraft's ``float k_d``: fidelity also accepts each lecture scheme with that parameter rounded to
    #: float32 (a 7-digit constant is not another scheme), and says so
    course_floats: ClassVar[dict[str, str]] = {}
    signature: ClassVar[Signature | None] = None
    # -- mistake operators (pbm.mutation; rule 10) ----------------------------------------------------------
    #: the places of the reference computation where a student goes wrong, each with the slides' formula
    sites: ClassVar[tuple[Site, ...]] = ()
    #: parameters a program might hard-code: param → (symbol, unit) as feedback writes them ("g", "m/s²")
    constants: ClassVar[dict[str, tuple[str, str]]] = {}
    #: the course's own values of those constants (g = −10 m/s² in its C++ code); the visible scenarios'
    #: values are candidates too, without being listed here
    constants_written: ClassVar[tuple[Written, ...]] = ()
    #: pairs of parameters a program might exchange (the mass and the moment of inertia)
    exchangeable: ClassVar[tuple[tuple[str, str], ...]] = ()
    #: mistakes no site expresses: a derived input computed otherwise, an answer in another convention
    more_operators: ClassVar[tuple[Operator, ...]] = ()
    #: outputs no check grades, each with the reason (rule 11)
    informational: ClassVar[dict[str, str]] = {}
    hard_cases: ClassVar[dict[str, HardCaseFn]] = {}
    engine_note: ClassVar[str | None] = None  # why a physics engine does not simulate it, if it does not
    doc: ClassVar[str] = ""  # the model's section of docs/protocol.md (Markdown)
    example: ClassVar[DocExample | None] = None
    cost_weight: ClassVar[float] = 1.0  # relative cost per step, for scheduling the report's tasks
    scenario_dir: ClassVar[Path | None] = None  # where a plugin keeps its scenario files

    # -- inputs ---------------------------------------------------------------------------------------
    def derive(self, params: dict[str, Any]) -> dict[str, Any]:
        """The request's parameters from the scenario's resolved ones (default: unchanged)."""
        return dict(params)

    def sizes(self, request: Request) -> dict[str, int]:
        """The concrete sizes behind the symbolic dimensions of the outputs (``k``: samples)."""
        return {"k": len(request.sample_steps())}

    def footprint(self, params: dict[str, Any], samples: int) -> int:
        """Bytes a request with ``params`` and ``samples`` reported states takes to make, run and judge,
        within a factor of two (default: a trajectory of the declared outputs held a few times over, as
        Python floats (32 bytes each) and numpy arrays; models whose inputs grow with a parameter say so)."""
        width = sum(max(1, math.prod(d for d in s.dims if isinstance(d, int))) for s in self.trajectory.values())
        return (1 << 16) + 4 * 40 * samples * width

    def validate(self, params: dict[str, Any]) -> None:
        """Raise ValueError for parameters that are each in range but wrong together (default: none)."""

    # -- truths ---------------------------------------------------------------------------------------
    def why_not(self, truth: str, request: Request) -> str | None:
        """None if ``truth``'s assumptions hold for ``request``, else why not (default: they hold)."""
        return None

    def truth(self, name: str, request: Request) -> Truth:
        """The truth ``name`` for ``request``, or the general truth where its assumptions fail."""
        if name not in self.truths:
            raise UnknownNameError(f"unknown truth {name!r} of model {self.name}"
                                   f" (truths: {', '.join(self.truths)})")
        why = self.why_not(name, request)
        if why is None:
            return self.truths[name](request)
        if self.general_truth is None or self.general_truth == name:
            raise ValueError(f"no truth of {self.name} applies: {why}")
        tr = self.truths[self.general_truth](request)
        tr.notes.insert(0, f"{name} does not apply here ({why}): {self.general_truth} instead")
        return tr

    # -- evaluation -----------------------------------------------------------------------------------
    def derived_values(self, request: Request, result: Result) -> dict[str, Any]:
        """Quantities computed from the implementation's own trajectory (default: none)."""
        return {}

    def compute_metrics(self, request: Request, values: Mapping[str, Any], trajectory: Mapping[str, Any] | None,
                        truth: Truth) -> dict[str, float]:
        """Every metric of the model; NaN where the implementation did not give what it needs."""
        inp = MetricInput(values, trajectory, truth, request)
        out = {}
        for m in self.metrics:
            try:
                out[m.name] = float(m.compute(inp))
            except (KeyError, TypeError, ValueError, IndexError):
                out[m.name] = math.nan
        return out

    def hard_case_extras(self, hard_case: dict[str, Any]) -> list[dict[str, Any]]:
        """Rows the report shows beside the engines on a hard case of this model, computed once when the
        report is built (e.g. the slides' formula as written); default none."""
        return []

    def metric(self, name: str) -> Metric | None:
        return next((m for m in self.metrics if m.name == name), None)

    def scheme(self, name: str) -> Scheme | None:
        return next((s for s in self.schemes if s.name == name), None)

    def __repr__(self) -> str:
        return f"<model {self.name}>"


def problems(spec: ModelSpec) -> list[str]:
    """What is wrong with a spec as declared (empty when it is fit to register)."""
    out = []
    name = getattr(spec, "name", None)
    if not isinstance(name, str) or not name.isidentifier():
        return [f"{type(spec).__name__}: name must be an identifier, got {name!r}"]
    for attr in ("title", "lecture"):
        if not isinstance(getattr(spec, attr, None), str):
            out.append(f"model {name}: {attr} is missing")
    if not spec.values:
        out.append(f"model {name} declares no outputs (values)")
    if not spec.metrics:
        out.append(f"model {name} declares no metrics: nothing could be checked")
    if not spec.truths:
        out.append(f"model {name} registers no truth")
    names = [m.name for m in spec.metrics]
    if len(set(names)) != len(names):
        out.append(f"model {name} declares a metric twice")
    if spec.primary is not None and spec.primary[0] not in names:
        out.append(f"model {name}: primary metric {spec.primary[0]!r} is not one of its metrics")
    if spec.general_truth is not None and spec.general_truth not in spec.truths:
        out.append(f"model {name}: general truth {spec.general_truth!r} is not registered")
    keys = set(spec.values) | set(spec.trajectory)
    for k in (*spec.fidelity[0], *spec.fidelity[1]):
        if k not in keys:
            out.append(f"model {name}: fidelity key {k!r} is not an output")
    for k in spec.course_floats:
        if k not in spec.params:
            out.append(f"model {name}: course_floats names {k!r}, which is not a parameter")
    sites = [s.name for s in spec.sites]
    if len(set(sites)) != len(sites):
        out.append(f"model {name} declares a site twice")
    for k in (*spec.constants, *(w.param for w in spec.constants_written), *(k for pair in spec.exchangeable for k in pair)):
        if k not in spec.params:
            out.append(f"model {name}: constant {k!r} is not a parameter")
    for k in spec.informational:
        if k not in keys:
            out.append(f"model {name}: informational names {k!r}, which is not an output")
    return out
