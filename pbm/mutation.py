"""Mistake operators: the reference computation with one realistic change, to name what a student got wrong.

A model's spec (:mod:`pbm.model`, its ``sites``) names the places of its reference computation where a
student can go wrong — a term of a sum, a constant factor, the operand order of a non-commutative
product, a step index, an interval bound, the order of an update, one formula of several — each with
what it is in the student's words and the slides' formula.  The reference asks, once before it loops,
what to do at each site (:func:`coef`, :func:`shift`, :func:`variant`); outside :func:`applied` the
answer is always the slides' (1.0, 0, None), and the arithmetic is unchanged bit for bit (x·1.0 = x).

An operator is one alternative at one site.  A **family** is the rule that says which alternatives fit
a kind of site, so an operator applies wherever its kind of site is:

=========  ==============================================================================================
kind       alternatives (the reference reads them with)
=========  ==============================================================================================
term       the term's sign reversed, the term left out, doubled, halved (:func:`coef`: −1, 0, 2, ½)
factor     a constant factor (½, ¼, 1/12) missing or doubled, or written p/q in integer arithmetic (C++'s
           1/2 = 0) (:func:`coef`: 1/f, 2, ⌊p/q⌋/f)
order      the operands of a non-commutative product swapped (:func:`variant`: ``"swapped"``)
index      a step, time or count one early or one late (:func:`shift`: −1, +1)
coupled    the components of a rotation, a cross product or a matrix product computed in place, each reading
           the ones already overwritten, or one component's second term with its sign reversed
           (:func:`variant`: ``"in_place"``, ``"sign_0"``…; :func:`rotate2`, :func:`cross3`)
choice     the site's own alternatives: an update made with the old value, in place, a formula for
           another shape, the unstable form, another frame, a bound included (:func:`variant`)
=========  ==============================================================================================

Besides the code's sites, rules make operators from the spec's declarations alone (:func:`operators`): a
**constant** a program might hard-code (``ModelSpec.constants``: the course's own values of
``constants_written``, g = −10, k_d = 0.3, e = 0.9, I = 1/k_d, and every value the visible scenarios give)
in place of the request's, kept in **single precision**, or two ``exchangeable`` parameters swapped; an
answer reported in **another unit** (µs as s or ms, rad as degrees, m as cm or mm), each quantity alone and
all of a unit at once; a static 3-vector with its **components in another order or one left at 0**, for each
formula on its own where a parameter chooses among them; and a series recorded **one step behind** the
others, spliced from the ``run.sample`` site's mutant; and the **programming slips** of :mod:`pbm.slips`
(a series appended by reference, a quantity never updated, a component copied from another, the loop one
step off, an angle read as degrees, a table out of order).  ``ModelSpec.more_operators`` adds what none of
these express.  Each operator carries one plain sentence with the slides' formula, in the student's terms, and a
second without the case's inputs for hidden cases.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Iterator
from contextvars import ContextVar
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

# -- sites: declared in a spec, asked by the reference ------------------------------------------------


@dataclass(frozen=True)
class Alternative:
    """One way of getting a site wrong: its key, how the sentence says it ("with … reversed"), and the
    value the reference reads (a coefficient, a shift, or the key itself for a choice)."""

    key: str
    phrase: str
    value: Any = None


@dataclass(frozen=True)
class Site:
    """A place in the reference computation where a realistic mistake happens (see the module doc)."""

    name: str
    kind: str  # "term", "factor", "order", "index", "coupled", "choice"
    what: str  # in the student's words: "the drag on v"
    formula: str  # the slides' formula: "F −= k_d·v"
    alternatives: tuple[Alternative, ...] = ()


TERM_ALTERNATIVES = {"sign": ("with the sign of {what} reversed", -1.0), "dropped": ("without {what}", 0.0),
                     "doubled": ("with {what} doubled", 2.0), "halved": ("with {what} halved", 0.5)}


def term(name: str, what: str, formula: str, ops: tuple[str, ...] = tuple(TERM_ALTERNATIVES)) -> Site:
    """A term of a sum: its sign reversed, left out, doubled or halved (``ops`` restricts the family)."""
    return Site(name, "term", what, formula,
                tuple(Alternative(k, TERM_ALTERNATIVES[k][0].format(what=what), TERM_ALTERNATIVES[k][1]) for k in ops))


def factor(name: str, what: str, formula: str, value: float) -> Site:
    """A constant factor ``value`` (½, 1/12) of a term: missing (the term × 1/value) or doubled (× 2), and a
    fraction p/q written in integer arithmetic (C++'s 1/2 is 0, 5/2 is 2: the term × ⌊p/q⌋/(p/q))."""
    alts = [Alternative("missing", f"without {what}", 1.0 / value)]
    if not math.isclose(1.0 / value, 2.0):
        alts.append(Alternative("doubled", f"with {what} doubled", 2.0))
    ratio = Fraction(value).limit_denominator(1000)
    if ratio.denominator > 1 and math.isclose(float(ratio), value):
        p, q = ratio.numerator, ratio.denominator
        alts.append(Alternative("integer", f"with {what} written {p}/{q} in integer arithmetic (in C++ {p}/{q} is"
                                f" {p // q}: write {p}.0/{q})", (p // q) / float(ratio)))
    return Site(name, "factor", what, formula, tuple(alts))


def order(name: str, what: str, formula: str) -> Site:
    """A non-commutative product (a cross product, a quaternion product, a rotation) with its operands swapped."""
    return Site(name, "order", what, formula,
                (Alternative("swapped", f"with the operands of {what} in the other order", "swapped"),))


def index(name: str, what: str, formula: str, early: str = "one step early", late: str = "one step late") -> Site:
    """A step index, a time or a count off by one either way."""
    return Site(name, "index", what, formula,
                (Alternative("early", f"with {what} {early}", -1), Alternative("late", f"with {what} {late}", 1)))


def coupled(name: str, what: str, formula: str, first: str = "x", rest: str = "y",
            components: tuple[str, ...] = ()) -> Site:
    """Components of one vector operation (a rotation, a cross product, a matrix product) computed one after
    another into the variables they are computed from, so ``rest`` reads ``first``'s new value; and, for each
    of ``components`` (each a difference or sum of two products), that component with the sign of its second
    term reversed (:func:`rotate2`, :func:`cross3` compute each way)."""
    alts = [Alternative("in_place", f"with {what} computed in place ({first} overwritten before {rest}"
                                    f" {'are' if ' and ' in rest else 'is'} computed from it: keep the old"
                                    " components until every new one is computed)", "in_place")]
    alts += [Alternative(f"sign_{c}", f"with the sign of the second term of the {c} component of {what} reversed",
                         f"sign_{i}") for i, c in enumerate(components)]
    return Site(name, "coupled", what, formula, tuple(alts))


def choice(name: str, what: str, formula: str, *alternatives: tuple[str, str]) -> Site:
    """A site with its own alternatives: (key, phrase) each ("explicit", "with x moved by the old v")."""
    return Site(name, "choice", what, formula, tuple(Alternative(k, p, k) for k, p in alternatives))


# -- the reference's side: what to do at a site ---------------------------------------------------------

_ACTIVE: ContextVar[tuple[str, Alternative] | None] = ContextVar("pbm_mutation", default=None)
_SEEN: ContextVar[set[str] | None] = ContextVar("pbm_mutation_seen", default=None)


def _at(site: str) -> Alternative | None:
    seen = _SEEN.get()
    if seen is not None:
        seen.add(site)
    active = _ACTIVE.get()
    return active[1] if active is not None and active[0] == site else None


def coef(site: str) -> float:
    """The coefficient of a term or factor site: 1.0 unless an operator changes it."""
    alt = _at(site)
    return 1.0 if alt is None else float(alt.value)


def shift(site: str) -> int:
    """The shift of an index site: 0 unless an operator moves it one step."""
    alt = _at(site)
    return 0 if alt is None else int(alt.value)


def variant(site: str) -> str | None:
    """The alternative of an order or choice site, or None for the slides' way."""
    alt = _at(site)
    return None if alt is None else str(alt.value)


def rotate2(site: str) -> Callable[[float, float, float, float], tuple[float, float]]:
    """(c, s, x, y) → R·(x, y) with R = [[c, −s], [s, c]]: the slides' rotation, or (a :func:`coupled` site's
    mistake) y computed from the x already rotated.  Asked once; call the function in the loop."""
    how = variant(site)
    if how == "in_place":
        def rotate(c: float, s: float, x: float, y: float) -> tuple[float, float]:
            x = c * x - s * y
            return x, s * x + c * y
        return rotate
    if how == "sign_0":
        return lambda c, s, x, y: (c * x + s * y, s * x + c * y)
    if how == "sign_1":
        return lambda c, s, x, y: (c * x - s * y, s * x - c * y)
    return lambda c, s, x, y: (c * x - s * y, s * x + c * y)


def cross3(site: str) -> Callable[[Any, Any], Any]:
    """(a, b) → a × b over rows (numpy arrays, … × 3): the slides' cross product, or (a :func:`coupled` site's
    mistake) computed into a, component by component, each reading the components of a already overwritten."""
    import numpy as np

    how = variant(site)
    if how is not None and how.startswith("sign_"):
        k = int(how[5:])

        def slipped(a: Any, b: Any) -> Any:
            a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
            out = np.cross(a, b)
            i, j = (k + 1) % 3, (k + 2) % 3
            out[..., k] = a[..., i] * b[..., j] + a[..., j] * b[..., i]
            return out
        return slipped
    if how != "in_place":
        return lambda a, b: np.cross(a, b)

    def cross(a: Any, b: Any) -> Any:
        a, b = np.array(a, dtype=float), np.asarray(b, dtype=float)
        a[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
        a[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
        a[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
        return a
    return cross


@contextlib.contextmanager
def applied(site: str, alternative: Alternative) -> Iterator[None]:
    """Run the reference with ``alternative`` at ``site`` (everything else as the slides have it)."""
    token = _ACTIVE.set((site, alternative))
    try:
        yield
    finally:
        _ACTIVE.reset(token)


@contextlib.contextmanager
def recording() -> Iterator[set[str]]:
    """The names of the sites the reference asks about while the block runs."""
    seen: set[str] = set()
    token = _SEEN.set(seen)
    try:
        yield seen
    finally:
        _SEEN.reset(token)


# -- operators --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Written:
    """A value a program might write in place of a request's parameter: the course's code's own constant
    (g = −10 m/s², k_d = 0.3) or one computed from other parameters (I = 1/k_d)."""

    param: str
    value: Any  # a number, a vector, or a function of the request's params
    text: str  # "g = −10 m/s²"
    where: str = ""  # whose value it is: "the course's C++ code" ("" for none)


@dataclass(frozen=True)
class Operator:
    """One mistake as grading uses it: how to make a mutant's answer, and what to tell the student.

    ``site`` and ``alternative`` for a change of the code; ``params`` (request params → changed params, or
    None where it changes nothing) for a constant; ``answer`` (request params, values, trajectory → the same
    answer reported otherwise, or None where it does not apply) for a unit or a convention.
    """

    key: str
    model: str
    sentence: str  # on a visible case
    hidden: str  # on a hidden case: nothing of its inputs
    site: str | None = None
    alternative: Alternative | None = None
    params: Callable[[dict[str, Any]], dict[str, Any] | None] | None = None
    answer: Callable[[dict[str, Any], dict[str, Any], dict[str, Any] | None], tuple[dict, dict | None] | None] | None = None
    #: (another operator's key, series keys): the right answer with those series taken from that operator's
    splice: tuple[str, tuple[str, ...]] | None = None
    #: the request answered in its place (a loop one step short: steps − 1), or None where it does not apply
    request: Callable[[Any], Any] | None = None
    #: "code", "constant", "precision", "unit", "order", "derived", "convention", "lag", and the programming
    #: slips of :mod:`pbm.slips`: "alias", "stale", "copy", "loop", "angle", "table"
    family: str = "code"


def _minus(text: str) -> str:
    return text.replace("-", "−")


def _number(x: Any) -> str:
    """A value as feedback writes it: −9.8 for (0, −9.8, 0) (a vector along one axis), else (x, y, z)."""
    if isinstance(x, (list, tuple)):
        nonzero = [c for c in x if c != 0]
        if len(nonzero) <= 1:
            return _number(nonzero[0] if nonzero else 0.0)
        return "(" + ", ".join(_number(c) for c in x) + ")"
    return _minus(f"{float(x):g}")


def code_operators(spec: Any) -> list[Operator]:
    """One operator per alternative of each of the spec's sites."""
    out = []
    for site in spec.sites:
        for alt in site.alternatives:
            text = f"your answers match the lecture's computation {alt.phrase} (the lecture: {site.formula})"
            out.append(Operator(f"{site.name}:{alt.key}", spec.name, text, text, site=site.name, alternative=alt))
    return out


def _replace(param: str, value: Any) -> Callable[[dict[str, Any]], dict[str, Any] | None]:
    def change(params: dict[str, Any]) -> dict[str, Any] | None:
        new = value(params) if callable(value) else value
        if param not in params or _same(params[param], new):
            return None
        return {**params, param: new}
    return change


def _same(a: Any, b: Any) -> bool:
    try:
        return bool(a == b) if not isinstance(a, (list, tuple)) else [float(x) for x in a] == [float(x) for x in b]
    except (TypeError, ValueError):
        return False


def _exchanged(a: str, b: str) -> Callable[[dict[str, Any]], dict[str, Any] | None]:
    def change(params: dict[str, Any]) -> dict[str, Any] | None:
        if _same(params[a], params[b]):
            return None
        return {**params, a: params[b], b: params[a]}
    return change


def _float32(param: str) -> Callable[[dict[str, Any]], dict[str, Any] | None]:
    import numpy as np

    def change(params: dict[str, Any]) -> dict[str, Any] | None:
        x = params.get(param)
        if isinstance(x, bool) or not isinstance(x, (int, float, list)):
            return None
        if isinstance(x, list):
            if not all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in x):
                return None
            new: Any = [float(np.float32(c)) for c in x]
            if new == [float(c) for c in x]:
                return None
        else:
            new = float(np.float32(x))
            if new == float(x):
                return None
        return {**params, param: new}
    return change


def _possessive(who: str) -> str:
    return who + ("'" if who.endswith("s") else "'s")


def constant_operators(spec: Any, published: dict[str, list[Any]]) -> list[Operator]:
    """A hard-coded constant (the course's values of ``spec.constants_written``, and each value the model's
    visible scenarios publish for those parameters) and a constant in single precision."""
    out = []
    seen: set[str] = set()
    for param, (symbol, unit) in spec.constants.items():
        u = f" {unit}" if unit else ""
        written = [w for w in spec.constants_written if w.param == param]
        values = [w.value for w in written if not callable(w.value)]
        written += [Written(param, v, f"{symbol} = {_number(v)}{u}", "the visible cases")
                    for v in published.get(param, []) if not any(_same(v, w) for w in values)]
        for w in written:
            key = f"constant:{param}={w.text}"
            if key in seen:
                continue
            seen.add(key)
            whose = f" ({_possessive(w.where)} value)" if w.where else ""
            text = (f"your answers match the lecture's computation with {w.text}{whose} in place of the request's"
                    f" {symbol}: read {param} from the request")
            hidden = (f"you used {w.text}{whose}; this case's {symbol} is different: read {param} from the request")
            out.append(Operator(key, spec.name, text, hidden, params=_replace(param, w.value), family="constant"))
        if param not in spec.course_floats and param not in ("x0", "v0"):
            text = (f"your answers match the lecture's computation with {symbol} rounded to single precision (a"
                    f" float {param}): a constant stored in single precision keeps 7 digits: use double")
            out.append(Operator(f"float32:{param}", spec.name, text, text, params=_float32(param), family="precision"))
    for a, b in spec.exchangeable:
        sa, sb = spec.constants.get(a, (a, ""))[0], spec.constants.get(b, (b, ""))[0]
        text = (f"your answers match the lecture's computation with {sa} and {sb} exchanged (the request's {a} used"
                f" as {b} and its {b} as {a})")
        out.append(Operator(f"exchanged:{a}:{b}", spec.name, text, text, params=_exchanged(a, b), family="constant"))
    return out


#: an output's unit → (the unit it is mistaken for, the factor that turns a right answer into that, words)
UNIT_CONFUSIONS: dict[str, tuple[tuple[str, float, str], ...]] = {
    "us": (("s", 1e-6, "seconds instead of microseconds (× 10⁻⁶)"),
           ("ms", 1e-3, "milliseconds instead of microseconds (× 10⁻³)")),
    "rad": (("deg", 180.0 / math.pi, "degrees instead of radians"),),
    "m": (("cm", 100.0, "centimetres instead of metres (× 100)"), ("mm", 1000.0, "millimetres instead of metres (× 1000)")),
    "rad/s": (("deg/s", 180.0 / math.pi, "degrees per second instead of radians per second"),),
}


def _scaled(keys: tuple[str, ...], tkeys: tuple[str, ...], by: float):
    import numpy as np

    def answer(_params: dict, values: dict[str, Any], trajectory: dict[str, Any] | None) -> tuple[dict, dict | None]:
        v = {k: (np.asarray(x, dtype=float) * by).tolist() if k in keys else x for k, x in values.items()}
        t = None if trajectory is None else {
            k: (np.asarray(x, dtype=float) * by).tolist() if k in tkeys else x for k, x in trajectory.items()}
        return v, t
    return answer


def _quantities(spec: Any) -> dict[str, tuple[tuple[str, ...], tuple[str, ...]]]:
    """quantity → (its value keys, its series keys): ``final_x`` and the series ``x`` are one quantity."""
    out: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {}
    for k in spec.values:
        q = k.removeprefix("final_")
        out[q] = (out.get(q, ((), ()))[0] + (k,), out.get(q, ((), ()))[1])
    for k in spec.trajectory:
        if k != "t":
            out[k] = (out.get(k, ((), ()))[0], out.get(k, ((), ()))[1] + (k,))
    return out


def unit_operators(spec: Any) -> list[Operator]:
    """An answer in a unit with a common confusion reported in the other unit: each quantity on its own, and
    all of that unit at once."""
    out = []
    for unit, confusions in UNIT_CONFUSIONS.items():
        groups = [(q, v, t) for q, (v, t) in _quantities(spec).items()
                  if all((spec.values.get(k) or spec.trajectory.get(k)).unit == unit for k in (*v, *t))]
        if len(groups) > 1:
            groups.append(("all", tuple(k for g in groups for k in g[1]), tuple(k for g in groups for k in g[2])))
        for q, keys, tkeys in groups:
            names = ", ".join(dict.fromkeys((*keys, *tkeys)))
            for other, by, words in confusions:
                text = f"your {names} are the right ones in {words}: the protocol asks them in {unit}"
                out.append(Operator(f"unit:{q}:{unit}->{other}", spec.name, text, text,
                                    answer=_scaled(keys, tkeys, by), family="unit"))
    return out


def _permuted(key: str, order: tuple[int | None, ...], scope: tuple[str, Any] | None):
    """The answer's ``key`` with its components taken in ``order`` (None: that component left at 0)."""
    def answer(params: dict, values: dict[str, Any], trajectory: dict[str, Any] | None) -> tuple[dict, dict | None] | None:
        if scope is not None and params.get(scope[0]) != scope[1]:
            return None
        v = values[key]
        return {**values, key: [0.0 if i is None else v[i] for i in order]}, trajectory
    return answer


def order_operators(spec: Any) -> list[Operator]:
    """A 3-vector answer of a model without time steps with its components in another order (axes mixed up),
    or with one of them left at 0 (a planar program); where a parameter chooses among formulas
    (``ParamSpec.choices``: the shape), for each choice on its own."""
    if spec.time_stepped:
        return []
    import itertools

    scopes: list[tuple[str, Any] | None] = [(k, c) for k, ps in spec.params.items() for c in (ps.choices or ())]
    out = []
    for key, shape in spec.values.items():
        if shape.dims != (3,):
            continue
        for scope in scopes or [None]:
            for order in itertools.permutations(range(3)):
                if order == (0, 1, 2):
                    continue
                written = ", ".join("xyz"[i] for i in order)
                whose = f"your {scope[1]}'s {key}" if scope else f"your {key}"
                text = f"{whose} has the right components in another order: ({written}) where the protocol asks (x, y, z)"
                tag = f"{scope[1]}:" if scope else ""
                out.append(Operator(f"order:{tag}{key}:{''.join(map(str, order))}", spec.name, text, text,
                                    answer=_permuted(key, order, scope), family="order"))
            for i in range(3):
                whose = f"your {scope[1]}'s {key}" if scope else f"your {key}"
                text = f"{whose} is right but for its {'xyz'[i]} component, left at 0"
                tag = f"{scope[1]}:" if scope else ""
                kept = tuple(None if j == i else j for j in range(3))
                out.append(Operator(f"dropped:{tag}{key}:{'xyz'[i]}", spec.name, text, text,
                                    answer=_permuted(key, kept, scope), family="order"))
    return out


def lag_operators(spec: Any) -> list[Operator]:
    """One series of a time-stepped answer recorded one step behind (before the step that updates it), the
    others right: the series spliced from the ``run.sample`` site's mutant, where the spec has that site."""
    if not any(site.name == "run.sample" for site in spec.sites) or len(spec.trajectory) <= 2:
        return []
    out = []
    for key in spec.trajectory:
        if key == "t":
            continue
        name = key.replace("_", " ")
        text = (f"your {name} samples are each one step behind (recorded before the step that updates them); the"
                " other quantities are right: record the state after each step")
        out.append(Operator(f"lagged:{key}", spec.name, text, text, splice=("run.sample:before_step", (key,)),
                            family="lag"))
    return out


def operators(spec: Any, published: dict[str, list[Any]] | None = None,
              tables: dict[str, tuple[str, ...]] | None = None) -> list[Operator]:
    """Every operator of a model: its code's sites, its constants, its outputs' units, the programming slips
    (:mod:`pbm.slips`; ``tables``: the per-index tables its requests carry, param → fields)."""
    from . import slips

    return [*code_operators(spec), *constant_operators(spec, published or {}), *unit_operators(spec),
            *order_operators(spec), *lag_operators(spec), *slips.operators(spec, tables or {}), *spec.more_operators]


