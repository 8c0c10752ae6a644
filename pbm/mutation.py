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
factor     a constant factor (½, ¼, 1/12) missing or doubled (:func:`coef`: 1/f, 2)
order      the operands of a non-commutative product swapped (:func:`variant`: ``"swapped"``)
index      a step, time or count one early or one late (:func:`shift`: −1, +1)
choice     the site's own alternatives: an update made with the old value, in place, a formula for
           another shape, the unstable form, another frame, a bound included (:func:`variant`)
=========  ==============================================================================================

Besides the code's sites, three rules make operators from the spec's declarations alone
(:func:`operators`): a **constant** a program might hard-code (``ModelSpec.constants_written``: the
course's own values, g = −10, k_d = 0.3, e = 0.9, and the visible scenarios' values) in place of the
request's; a constant kept in **single precision**; and an answer reported in **another unit** (µs as s,
rad as degrees), for every output in a unit with a common confusion.  Each operator carries one plain
sentence with the slides' formula, in the student's terms, and a second without the case's inputs for
hidden cases.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Iterator
from contextvars import ContextVar
from dataclasses import dataclass, field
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
    kind: str  # "term", "factor", "order", "index", "choice"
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
    """A constant factor ``value`` (½, 1/12) of a term: missing (the term × 1/value) or doubled (× 2)."""
    alts = [Alternative("missing", f"without {what}", 1.0 / value)]
    if not math.isclose(1.0 / value, 2.0):
        alts.append(Alternative("doubled", f"with {what} doubled", 2.0))
    return Site(name, "factor", what, formula, tuple(alts))


def order(name: str, what: str, formula: str) -> Site:
    """A non-commutative product (a cross product, a quaternion product, a rotation) with its operands swapped."""
    return Site(name, "order", what, formula,
                (Alternative("swapped", f"with the operands of {what} in the other order", "swapped"),))


def index(name: str, what: str, formula: str, early: str = "one step early", late: str = "one step late") -> Site:
    """A step index, a time or a count off by one either way."""
    return Site(name, "index", what, formula,
                (Alternative("early", f"with {what} {early}", -1), Alternative("late", f"with {what} {late}", 1)))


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
    None where it changes nothing) for a constant; ``answer`` (values, trajectory → the same reported
    otherwise) for a unit.
    """

    key: str
    model: str
    sentence: str  # on a visible case
    hidden: str  # on a hidden case: nothing of its inputs
    site: str | None = None
    alternative: Alternative | None = None
    params: Callable[[dict[str, Any]], dict[str, Any] | None] | None = None
    answer: Callable[[dict[str, Any], dict[str, Any] | None], tuple[dict, dict | None]] | None = None
    family: str = "code"  # "code", "constant", "precision", "unit"


def _minus(text: str) -> str:
    return text.replace("-", "−")


def _number(x: Any) -> str:
    """A value as feedback writes it: −9.8 for (0, −9.8, 0) (a vector along one axis), else (x, y, z)."""
    if isinstance(x, (list, tuple)):
        nonzero = [c for c in x if c != 0]
        if len(nonzero) == 1:
            return _number(nonzero[0])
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
        written += [Written(param, v, f"{symbol} = {_number(v)}{u}", "the visible cases")
                    for v in published.get(param, [])]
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
        if param not in spec.course_floats:
            text = (f"your answers match the lecture's computation with {symbol} rounded to single precision (a"
                    f" float {param}): a constant stored in single precision keeps 7 digits: use double")
            out.append(Operator(f"float32:{param}", spec.name, text, text, params=_float32(param), family="precision"))
    return out


#: an output's unit → (the unit it is mistaken for, the factor that turns a right answer into that, words)
UNIT_CONFUSIONS: dict[str, tuple[tuple[str, float, str], ...]] = {
    "us": (("s", 1e-6, "seconds instead of microseconds (× 10⁻⁶)"),
           ("ms", 1e-3, "milliseconds instead of microseconds (× 10⁻³)")),
    "rad": (("deg", 180.0 / math.pi, "degrees instead of radians"),),
    "rad/s": (("deg/s", 180.0 / math.pi, "degrees per second instead of radians per second"),),
}


def _scaled(keys: tuple[str, ...], tkeys: tuple[str, ...], by: float):
    import numpy as np

    def answer(values: dict[str, Any], trajectory: dict[str, Any] | None) -> tuple[dict, dict | None]:
        v = {k: (np.asarray(x, dtype=float) * by).tolist() if k in keys else x for k, x in values.items()}
        t = None if trajectory is None else {
            k: (np.asarray(x, dtype=float) * by).tolist() if k in tkeys else x for k, x in trajectory.items()}
        return v, t
    return answer


def unit_operators(spec: Any) -> list[Operator]:
    """Every output in a unit with a common confusion reported in the other unit, all of them at once."""
    out = []
    for unit, confusions in UNIT_CONFUSIONS.items():
        keys = tuple(k for k, s in spec.values.items() if s.unit == unit)
        tkeys = tuple(k for k, s in spec.trajectory.items() if s.unit == unit and k != "t")
        if not keys and not tkeys:
            continue
        names = ", ".join(k for k in (*keys, *tkeys))
        for other, by, words in confusions:
            text = f"your answers are the right ones in {words}: the protocol asks {names} in {unit}"
            out.append(Operator(f"unit:{unit}->{other}", spec.name, text, text, answer=_scaled(keys, tkeys, by),
                                family="unit"))
    return out


def operators(spec: Any, published: dict[str, list[Any]] | None = None) -> list[Operator]:
    """Every operator of a model: its code's sites, its constants, its outputs' units."""
    return [*code_operators(spec), *constant_operators(spec, published or {}), *unit_operators(spec)]


@dataclass
class Mutant:
    """What one operator's mutant answered to one request: values and trajectory, or why it gave none."""

    values: dict[str, Any] = field(default_factory=dict)
    trajectory: dict[str, Any] | None = None
