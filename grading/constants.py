"""The constants a submission used, read back from its own answer, and the words that name them.

Each model's spec estimates its constants from an answer (:meth:`pbm.model.ModelSpec.constants`: g from the
velocity's slope, k_d from the drag response, e from the rebound speeds, …), each beside the request's
value with a tolerance derived from the lecture scheme's error at that dt and from rounding.  Here they
are run on a submission's result and those that differ are put in words a student can act on:

    your free fall matches g = −10.00 m/s² (from the slope of your velocity); this case gives −9.8: read g
    from the request

On a hidden case the request's value, the estimate and anything computed from the case's inputs stay
out: the words name the constant and the cause, and say when the estimate is the value of the scenario's
published (visible) version — "it is the visible cases' e = 0.9" — which reveals nothing hidden.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pbm import registry
from pbm.model import Constant
from pbm.protocol import Result

from .plan import PlannedCase

#: what an estimate function of an answer may raise on a malformed answer (the answer is the student's)
_BAD_ANSWER = (KeyError, TypeError, ValueError, IndexError, ZeroDivisionError, OverflowError, FloatingPointError)


def estimates(case: PlannedCase, result: Result) -> list[Constant]:
    """Every constant the case's model reads from ``result`` (none where the answer does not allow it)."""
    spec = registry.model(case.model)
    try:
        with np.errstate(all="ignore"):
            return list(spec.constants(case.request, result.values, result.trajectory))
    except _BAD_ANSWER:
        return []


def _minus(text: str) -> str:
    return text.replace("-", "−")


def shown(estimate: float, expected: float) -> str:
    """The estimate with four significant digits, or as many more as it takes to differ from ``expected``
    (a float32 −9.8 shows as −9.8000002)."""
    for digits in range(4, 18):
        a, b = f"{estimate:#.{digits}g}", f"{expected:#.{digits}g}"
        if a != b:
            break
    return _minus(a.rstrip(".") if "e" not in a else a)


def _unit(c: Constant) -> str:
    return f" {c.unit}" if c.unit else ""


def _public_value(case: PlannedCase, c: Constant) -> float | None:
    """The constant's value in the scenario's published parameters, if the estimate is that value."""
    if c.param is None or c.param not in case.public:
        return None
    try:
        value = case.public[c.param]
        value = float(value[c.index] if c.index is not None else value)
    except (TypeError, ValueError, IndexError):
        return None
    if value == c.expected or not abs(c.estimate - value) <= c.tolerance:
        return None
    return value


def _given(c: Constant) -> str:
    """The case's value: a request parameter as written (−9.8), a value derived from several (a ratio of
    moments) to as many digits as it takes to differ from the estimate."""
    return _minus(repr(float(c.expected))) if c.param is not None else shown(c.expected, c.estimate)


def words(case: PlannedCase, c: Constant) -> str:
    """What feedback says about one constant that differs (:attr:`pbm.model.Constant.differs`)."""
    single = float(np.float32(c.expected))
    in_single = c.param is not None and single != c.expected and abs(c.estimate - single) <= c.tolerance
    if not case.spec.hidden:
        head = f"your {case.label} matches {c.symbol} = {shown(c.estimate, c.expected)}{_unit(c)} ({c.source})"
        if in_single:
            return (f"{head}: this case's {_given(c)} rounded to single precision: a constant"
                    " stored in single precision keeps 7 digits: use double")
        return f"{head}; this case gives {_given(c)}: {c.advice}"
    if in_single:
        return (f"your {case.label}'s {c.symbol} is this case's rounded to single precision: a constant stored in"
                " single precision keeps 7 digits: use double")
    public = _public_value(case, c)
    seen = (f": it is {c.symbol} = {_minus(repr(public))}{_unit(c)}, the value of the visible cases"
            if public is not None else "")
    return f"your {case.label}'s {c.symbol} is not this case's{seen}: {c.advice}"


def findings(case: PlannedCase, result: Result) -> list[dict[str, Any]]:
    """The constants that differ, each ``{name, symbol, message}`` (plus, on a visible case, the estimate,
    the request's value, the tolerance and why)."""
    out = []
    for c in estimates(case, result):
        if not c.differs:
            continue
        item: dict[str, Any] = {"name": c.name, "symbol": c.symbol, "message": words(case, c)}
        if not case.spec.hidden:
            item.update(estimate=c.estimate, expected=c.expected, tolerance=c.tolerance, why=c.why)
        out.append(item)
    return out


def as_mistake(found: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The findings as the case's likely cause (``{name, message}``), or None."""
    if not found:
        return None
    return {"name": "constants", "constants": [f["name"] for f in found],
            "message": "; ".join(f["message"] for f in found)}
