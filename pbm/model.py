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
   :meth:`~ModelSpec.truth` then uses the model's general truth; :meth:`~ModelSpec.truth_cost` predicts
   the time of a truth that is not a closed form.  A truth never imports the reference, and
   each names the independent computation it is checked against (:attr:`~ModelSpec.truth_checks`, a
   :class:`TruthCheck`: a closed form against a tight ODE solution or high-precision arithmetic, in a test).
6. Declare the metrics (:class:`Metric`, with units) and the primary one for sweeps
   (:attr:`~ModelSpec.primary`).  Every metric is bounded by the truth (a :class:`Tolerance`) or says why
   it is shown and not checked (:attr:`Metric.informational`).  A bound bites: the lecture scheme's own
   error at a scenario's step uses at least :attr:`Tolerance.reach` of it, except for the rounding
   allowance it declares (:attr:`Tolerance.ulps` of :attr:`Tolerance.scale`).  A model without metrics, a
   metric neither bounded nor informational, a tolerance on a metric the model does not compute, or a
   result missing an output is an error, never a pass.
7. Say how the report plots it (:attr:`~ModelSpec.plot`), which lecture schemes a faithful
   implementation may use (:attr:`~ModelSpec.schemes`; :attr:`~ModelSpec.course_floats` names the
   parameters the course's own classes keep in single precision; :attr:`~ModelSpec.latitude` how far a
   detail the slides leave open may move a fidelity key, :class:`Latitude`), which mistakes grading can name
   (the mistake operators, rule 10) and what the protocol document says about it (:attr:`~ModelSpec.doc`
   and :attr:`~ModelSpec.example`, both required).
8. Hard-case criteria that only make sense for this model go in :attr:`~ModelSpec.hard_cases`.
9. Name no other model: a model is added by its spec, its reference, a scenario and its test
   (docs/architecture.md, "Adding a model"; tests/test_new_model.py adds one from a template).
10. Mistake operators (:mod:`pbm.mutation`): :attr:`~ModelSpec.sites` names the places of the reference
    computation where a student goes wrong (each site the reference asks about is declared, each declared
    site is asked about); :attr:`~ModelSpec.constants` the parameters a program might hard-code, with
    :attr:`~ModelSpec.constants_written` the course's own values of them; :attr:`~ModelSpec.more_operators`
    mistakes no site expresses (a derived input computed otherwise, an answer in another convention).
11. Every output is graded by some case of the default rubric, or listed in :attr:`~ModelSpec.informational`
    with the reason it is not.

:func:`problems` checks a spec against these rules at registration; tests/test_bounds.py checks its bounds
and truths on every scenario of the catalog.

Units are SI throughout; every unit is spelled out in the spec.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Mapping
import dataclasses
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
    #: the value's shape where its count is free: ("n", 3) any number n ≥ 1 of 3-vectors, ("n",) of numbers;
    #: None: the shape of the scenario's value (a list keeps its length, a list of vectors their lengths too)
    shape: tuple[int | str, ...] | None = None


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


EPS = float(np.finfo(float).eps)  # 2⁻⁵², the unit in the last place of 1.0 in double precision

#: the least part of a bound the lecture scheme's own error uses at a scenario's step unless the bound says
#: otherwise: a bound derived as 1.25 × the scheme's leading error (+ rounding) is reached at 0.8 of it, an
#: exact one at 1; half leaves room for the O(dt) remainder and for the samples missing the worst time
REACH = 0.5


@dataclass(frozen=True)
class Tolerance:
    """A pass criterion ``metric ≤ bound``, why the bound is what it is, and what makes it bite.

    A bound is a rounding allowance — ``ulps`` units in the last place of ``scale`` (in the metric's unit:
    1 for a relative metric, ``1/EPS`` for a metric counted in ulps), :attr:`rounding` — plus what the
    lecture scheme's own error may be.  That second part must be used: at a scenario's step the scheme's
    error reaches at least ``reach`` of it, ``error + rounding ≥ reach·(bound − rounding)`` (:data:`REACH`
    unless the bound says otherwise and why).  A bound that is all rounding is exact but for rounding, and
    the scheme may be exact.  tests/test_bounds.py holds every bound of every model to this.
    """

    bound: float
    why: str
    ulps: float = 0.0
    scale: float = 1.0
    reach: float = REACH

    @property
    def rounding(self) -> float:
        """The rounding allowance inside the bound, ulps·ε·scale (the metric's unit)."""
        return self.ulps * EPS * self.scale

    @classmethod
    def of_rounding(cls, rounding: float, scale: float, why: str, method: float = 0.0,
                    reach: float = REACH) -> Tolerance:
        """``method + rounding``, with the rounding allowance stated as ulps of ``scale``."""
        scale = max(float(scale), np.finfo(float).tiny)
        return cls(method + rounding, why, ulps=rounding / (EPS * scale), scale=scale, reach=reach)


@dataclass
class Truth:
    """Exact values (the outputs' keys), exact series at the request's sample times, tolerances.

    ``sample_bounds`` (series key → one bound per sample time) bounds the lecture scheme's error at each
    sample where that error grows with t, so each sample is judged against its own time's bound (where a
    series first goes wrong); the scalar ``tolerances`` alone score.  ``lecture_tolerances`` bound what only the
    lecture's own scheme meets (the step at which it records each impact): grading scores them, as the
    protocol asks for that scheme; the report's engines, which use others, are not judged by them.
    ``values[JUDGED_UNTIL]``, where a truth has it, is the time (s) up to which its tolerances' theory
    predicts the lecture scheme (a spin near the middle axis): its metrics judge the samples up to it, while
    an error-controlled run's accuracy contract, which promises the whole run, is judged on :meth:`whole_run`.
    """

    values: dict[str, Any]
    series: dict[str, np.ndarray] = field(default_factory=dict)
    tolerances: dict[str, Tolerance] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    sample_bounds: dict[str, np.ndarray] = field(default_factory=dict)
    lecture_tolerances: dict[str, Tolerance] = field(default_factory=dict)

    def whole_run(self) -> Truth:
        """This truth judging every sample (without :data:`JUDGED_UNTIL`)."""
        return dataclasses.replace(self, values={k: v for k, v in self.values.items() if k != JUDGED_UNTIL})


#: the key of a truth's values that ends the window its tolerances judge (:class:`Truth`), s
JUDGED_UNTIL = "judged_until"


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
    #: why a truth may leave this metric unbounded (shown in the record, never checked): "" means every
    #: truth of the model must bound it
    informational: str = ""


@dataclass(frozen=True)
class TruthCheck:
    """The independent computation a truth is checked against, and the test that does it.

    ``test`` is a pytest node ``path::function``, the path relative to the folder that holds the spec's
    module or one above it (``tests/test_truths.py::test_bounce_truth_against_an_event_driven_simulation``
    for ``models/bouncing_ball.py``).
    """

    test: str
    against: str  # "an event-driven integration of the flight, v ← −e·v at each impact"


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
class Latitude:
    """A detail of a scheme the slides leave open, and how far it may move an output beyond round-off: fidelity
    allows ``amount(request, steps)`` more on that output after ``steps`` steps (the request's sample steps, an
    array, for a series; its number of steps for a value)."""

    why: str  # "the form of the turn by the new ω (exact, or a normalised first-order step) is the student's"
    amount: Callable[[Request, Any], Any]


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
    doc: ClassVar[str]  # the model's section of docs/protocol.md (Markdown, a "### `name` — …" heading)
    example: ClassVar[DocExample]  # the protocol document's worked example
    time_stepped: ClassVar[bool] = False  # requests carry dt and steps; results a trajectory if declared
    order: ClassVar[float] = 100.0  # position among the report's sections (the slides' order)
    params: ClassVar[dict[str, ParamSpec]] = {}
    values: ClassVar[dict[str, Shape]] = {}
    trajectory: ClassVar[dict[str, Shape]] = {}
    truths: ClassVar[dict[str, TruthFn]] = {}
    truth_checks: ClassVar[dict[str, TruthCheck]] = {}  # truth → its independent check (rule 5)
    general_truth: ClassVar[str | None] = None  # used where another truth's assumptions fail
    metrics: ClassVar[tuple[Metric, ...]] = ()
    primary: ClassVar[tuple[str, float] | None] = None  # (metric, target error for cost at error)
    plot: ClassVar[Plot | None] = None
    schemes: ClassVar[tuple[Scheme, ...]] = (Scheme("reference", "the reference implementation"),)
    fidelity: ClassVar[tuple[tuple[str, ...], tuple[str, ...]]] = ((), ())  # value keys, series keys
    #: fidelity keys whose computation the slides leave partly open: key → how far that may move it
    latitude: ClassVar[dict[str, Latitude]] = {}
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
    def truth_cost(self, truth: str, request: Request) -> tuple[float, str]:
        """(seconds, why): how long computing ``truth`` (or the general truth it falls back to) for
        ``request`` should take, within a factor of a few, predicted from the request alone before anything
        is computed, and what drives it (default: (0, ""), a closed form).  A run whose truth is predicted
        to take longer than its limit is refused before it starts, with that reason."""
        return 0.0, ""

    def why_not(self, truth: str, request: Request) -> str | None:
        """None if ``truth``'s assumptions hold for ``request``, else why not (default: they hold)."""
        return None

    def truth_used(self, name: str, request: Request) -> str:
        """The name of the truth :meth:`truth` computes for ``name``: itself, or the general truth where
        ``name``'s assumptions fail (what a failure of it is reported as)."""
        if self.general_truth is not None and self.why_not(name, request) is not None:
            return self.general_truth
        return name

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


def source_of(obj: Any) -> str:
    """Where ``obj`` (a spec, its class or a function) is written: a path relative to the working folder
    where it lies below it, else absolute; ``"?"`` if unknown."""
    target = obj if isinstance(obj, type) or callable(obj) and not isinstance(obj, ModelSpec) else type(obj)
    try:
        path = Path(inspect.getsourcefile(target) or "?")
    except TypeError:
        return "?"
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def problems(spec: ModelSpec) -> list[str]:
    """What is wrong with a spec as declared (empty when it is fit to register): each a line that names
    the spec's file, what is wrong and what to add."""
    where = source_of(spec)
    name = getattr(spec, "name", None)
    if not isinstance(name, str) or not name.isidentifier():
        return [f"{where}: {type(spec).__name__}.name must be an identifier, got {name!r}: add name = \"my_model\""]
    out = []

    def bad(what: str) -> None:
        out.append(f"{where}: model {name}: {what}")

    for attr, hint in (("title", 'title = "the report\'s section title"'), ("lecture", 'lecture = "1.3"')):
        if not isinstance(getattr(spec, attr, None), str):
            bad(f"{attr} is missing: add {hint}")
    doc = getattr(spec, "doc", None)
    if not isinstance(doc, str) or not doc.startswith(f"### `{name}`"):
        bad(f"doc is missing or does not begin with its heading: add doc = \"\"\"### `{name}` — what it is"
            f" (§…)\\n\\nparams: …\\n\\nvalues: …\\n\"\"\", the model's section of docs/protocol.md")
    if not isinstance(getattr(spec, "example", None), DocExample):
        bad("example is missing: add example = DocExample(\"<one of its scenarios>\", dt, duration), the"
            " worked example of docs/protocol.md (a few steps)")
    if not spec.values:
        bad("declares no outputs: add values = {\"final_x\": Shape((), \"m\", \"x after the last step\")}")
    if not spec.metrics:
        bad("declares no metrics, so nothing could be checked: add metrics = (Metric(...),)")
    if not spec.truths:
        bad("registers no truth: add truths = {\"my_truth\": a function of the request returning a Truth}")
    names = [m.name for m in spec.metrics]
    if len(set(names)) != len(names):
        bad(f"declares a metric twice ({', '.join(sorted({n for n in names if names.count(n) > 1}))})")
    for m in spec.metrics:
        if not isinstance(m.informational, str):
            bad(f"metric {m.name}: informational must be the reason it is not checked (a string)")
    if spec.primary is not None and spec.primary[0] not in names:
        bad(f"primary metric {spec.primary[0]!r} is not one of its metrics ({', '.join(names)})")
    if spec.general_truth is not None and spec.general_truth not in spec.truths:
        bad(f"general truth {spec.general_truth!r} is not registered (truths: {', '.join(spec.truths)})")
    for t in spec.truth_checks:
        if t not in spec.truths:
            bad(f"truth_checks names {t!r}, which is not one of its truths ({', '.join(spec.truths)})")
    if not spec.time_stepped and (spec.trajectory or spec.primary is not None):
        bad("declares a trajectory or a primary metric but not time_stepped: add time_stepped = True")
    keys = set(spec.values) | set(spec.trajectory)
    for k in (*spec.fidelity[0], *spec.fidelity[1]):
        if k not in keys:
            bad(f"fidelity key {k!r} is not an output")
    for k in spec.latitude:
        if k not in (*spec.fidelity[0], *spec.fidelity[1]):
            bad(f"latitude names {k!r}, which is not a fidelity key")
    for k in spec.course_floats:
        if k not in spec.params:
            bad(f"course_floats names {k!r}, which is not a parameter")
    sites = [s.name for s in spec.sites]
    if len(set(sites)) != len(sites):
        bad("declares a site twice")
    for k in (*spec.constants, *(w.param for w in spec.constants_written), *(k for pair in spec.exchangeable for k in pair)):
        if k not in spec.params:
            bad(f"constant {k!r} is not a parameter")
    for k in spec.informational:
        if k not in keys:
            bad(f"informational names {k!r}, which is not an output")
    return out


def unchecked(spec: ModelSpec, truth: Truth) -> list[str]:
    """The spec's metrics that ``truth`` leaves unbounded without the metric saying why (rule 6); a bound of the
    lecture's own scheme (``Truth.lecture_tolerances``, graded) counts."""
    return [m.name for m in spec.metrics if m.name not in truth.tolerances and m.name not in truth.lecture_tolerances
            and not m.informational]
