"""Programming slips as mistake operators: the common mistakes of a program, in any model, made from the spec.

:mod:`pbm.mutation` makes operators from the sites of the reference's code (the physics a student gets
wrong); these are the mistakes of the programming itself, which fit wherever the spec's outputs, parameters
or time steps do, so they are generated from the spec alone and need no site:

==========  ==================================================================================================
family      the mistake (what the mutant answers instead of the reference's answer)
==========  ==================================================================================================
alias       a series appended by reference: every sample is the final state (all of them, or all after the
            first, which was a copy), each series on its own and all at once; a per-item table (one row per
            particle) whose rows are all the last item's, alone or with its mean computed from it
stale       a quantity never updated from its initial value: its series and its final value stay at the start;
            a final value without a series reported as the request's initial value (x0, v0, initial_…) of its
            unit, or the mean of its items
copy        one component of a vector computed from another's data (copy-paste: z from y), each vector on its
            own, each ordered pair of components, and one component's for all three
loop        the loop taking steps − 1 or steps + 1 steps (the request answered with that many)
angle       an angle (rad, rad/s) read as if it were in degrees and converted (× π/180)
table       a per-index table in another order than the tables it goes with (reversed, or each entry paired
            with the next one's): a list of rows, or one vector field of a list of records (the thrusters'
            r against their f)
input       one input read where another of the same unit and shape belongs (copy-paste of a name: the
            particles' positions where the forces' points belong), each ordered pair
==========  ==================================================================================================

Each operator has its sentence in the student's terms with the slides' rule, and one without the case's
inputs (these name none, so the two are the same).  An operator that does not fit a request (nothing to
alias, an angle of 0, a table of one entry) answers None there and makes no mutant.
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import replace
from typing import Any

from .mutation import Operator, _quantities

SAMPLE_RULE = "the sample at step k is the state after the k-th step"


def _words(key: str) -> str:
    return key.replace("_", " ")


def _series(spec: Any) -> list[str]:
    return [k for k in spec.trajectory if k != "t"]


def _same_answer(new: tuple[dict, dict | None], values: dict, trajectory: dict | None) -> bool:
    return new[0] == values and new[1] == trajectory


def _alias(keys: tuple[str, ...], keep_first: bool):
    def answer(_params: dict, values: dict, trajectory: dict | None) -> tuple[dict, dict | None] | None:
        if not trajectory:
            return None
        t = dict(trajectory)
        for k in keys:
            rows = list(trajectory[k])
            if len(rows) < 2:
                return None
            t[k] = rows[:1] + [rows[-1]] * (len(rows) - 1) if keep_first else [rows[-1]] * len(rows)
        new = (values, t)
        return None if _same_answer(new, values, trajectory) else new
    return answer


def alias_operators(spec: Any) -> list[Operator]:
    """Every sample of a series the final state: the list holds one object, appended again each step."""
    series = _series(spec)
    groups = [(k, (k,)) for k in series] + ([("all", tuple(series))] if len(series) > 1 else [])
    out = []
    for name, keys in groups:
        what = "samples" if name == "all" else f"{_words(name)} samples"
        for keep_first, how in ((False, ""), (True, " after the first")):
            text = (f"every one of your {what}{how} is the final state, as if the list held one object"
                    " appended again at each step (an alias): append a copy of the state (Python: list(x) or"
                    f" x.copy(); C++: store the values, not a pointer or a reference) (the lecture: {SAMPLE_RULE})")
            tag = "after_first" if keep_first else "every"
            out.append(Operator(f"aliased:{name}:{tag}", spec.name, text, text, answer=_alias(keys, keep_first),
                                family="alias"))
    return out


def _rows_alias(key: str, means: tuple[str, ...]):
    def answer(_params: dict, values: dict, trajectory: dict | None) -> tuple[dict, dict | None] | None:
        rows = values.get(key)
        if not isinstance(rows, list) or len(rows) < 2:
            return None
        new = ({**values, key: [rows[-1]] * len(rows), **{m: rows[-1] for m in means}}, trajectory)
        return None if _same_answer(new, values, trajectory) else new
    return answer


def row_alias_operators(spec: Any) -> list[Operator]:
    """Every row of a per-item table (one row per particle) the last item's: one object appended for every
    item; alone, and with the table's mean (the value named as its key without the plural s) computed from it."""
    out = []
    for key, shape in spec.values.items():
        if len(shape.dims) != 2 or not isinstance(shape.dims[0], str):
            continue
        mean = key[:-1] if key.endswith("s") and key[:-1] in spec.values else None
        for means in ((), (mean,)) if mean and spec.values[mean].dims == shape.dims[1:] else ((),):
            also = f", and your {means[0]} is that row too" if means else ""
            text = (f"every row of your {key} is the last item's{also}, as if the list held one object appended"
                    " again for every item (an alias): append a copy for each item (Python: list(x); C++: store the"
                    " values, not a pointer or a reference)")
            out.append(Operator(f"aliased:{key}:rows{'+mean' if means else ''}", spec.name, text, text,
                                answer=_rows_alias(key, means), family="alias"))
    return out


def _stale(series_key: str, value_keys: tuple[str, ...]):
    def answer(_params: dict, values: dict, trajectory: dict | None) -> tuple[dict, dict | None] | None:
        if not trajectory or not trajectory.get(series_key):
            return None
        first = trajectory[series_key][0]
        new = ({**values, **{k: first for k in value_keys}}, {**trajectory, series_key: [first] * len(trajectory[series_key])})
        return None if _same_answer(new, values, trajectory) else new
    return answer


def stale_operators(spec: Any) -> list[Operator]:
    """A quantity reported at its initial value all along: the update writes another variable (or a copy)."""
    out = []
    for q, (vkeys, tkeys) in _quantities(spec).items():
        if len(tkeys) != 1:
            continue
        names = ", ".join((*vkeys, *tkeys))
        text = (f"your {names} stay at their initial value: the {_words(q)} is never updated (the update writes"
                f" another variable, or a copy of it), though the steps move it (the lecture: {SAMPLE_RULE})")
        out.append(Operator(f"stale:{q}", spec.name, text, text, answer=_stale(tkeys[0], vkeys), family="stale"))
    return out


def _copied(keys: tuple[str, ...], src: int, dst: tuple[int, ...]):
    def row(x: Any) -> Any:
        if isinstance(x, (list, tuple)) and x and isinstance(x[0], (list, tuple)):
            return [row(r) for r in x]
        y = list(x)
        for d in dst:
            y[d] = y[src]
        return y

    def answer(_params: dict, values: dict, trajectory: dict | None) -> tuple[dict, dict | None] | None:
        v = {k: row(x) if k in keys else x for k, x in values.items()}
        t = None if trajectory is None else {k: row(x) if k in keys else x for k, x in trajectory.items()}
        new = (v, t)
        return None if _same_answer(new, values, trajectory) else new
    return answer


def copy_operators(spec: Any) -> list[Operator]:
    """One component of a 3-vector quantity (its final value and its series together) computed from another
    component's data: the line of y copied for z with one letter left unchanged."""
    out = []
    for q, (vkeys, tkeys) in _quantities(spec).items():
        keys = tuple(k for k in (*vkeys, *tkeys) if ({**spec.values, **spec.trajectory}[k].dims[-1:] == (3,)))
        if not keys:
            continue
        for src, dst in itertools.permutations(range(3), 2):
            a, b = "xyz"[src], "xyz"[dst]
            text = (f"your {', '.join(keys)} {'are' if len(keys) > 1 else 'is'} right but for the {b} component,"
                    f" which is the {a} component's"
                    f" value: the {b} line computes from {a}'s data (copied from the {a} line with a letter left"
                    " unchanged)")
            out.append(Operator(f"copied:{q}:{a}->{b}", spec.name, text, text, answer=_copied(keys, src, (dst,)),
                                family="copy"))
        # one component's line for all three, where a series shows it: in a static answer one number can equal
        # another by another mistake (a ring's I_zz taken as the disc's ½·m·r² equals its I_xx), and the cause
        # named would be false
        for src in range(3) if spec.time_stepped and tkeys else ():
            a, rest = "xyz"[src], tuple(i for i in range(3) if i != src)
            text = (f"your {', '.join(keys)} {'have' if len(keys) > 1 else 'has'} every component equal to the {a}"
                    f" component's value: the other lines compute from {a}'s data (the {a} line copied for"
                    " them, each with a letter left unchanged)")
            out.append(Operator(f"copied:{q}:{a}->all", spec.name, text, text, answer=_copied(keys, src, rest),
                                family="copy"))
    return out


def _steps(by: int):
    def change(request: Any) -> Any:
        if request.steps is None or request.steps + by < 1:
            return None
        return replace(request, steps=request.steps + by)
    return change


def loop_operators(spec: Any) -> list[Operator]:
    """The stepping loop one step short or one step long (the time step dt right)."""
    if not spec.time_stepped:
        return []
    out = []
    for by, loop in ((-1, "steps − 1 steps (one short: a loop from 1 to steps − 1, or k < steps − 1)"),
                     (1, "steps + 1 steps (one too many: a loop from 0 to steps inclusive, k <= steps)")):
        text = (f"your answers match the lecture's computation with the loop taking {loop}: the request's steps"
                " are how many steps of dt to take (the final time is steps·dt)")
        out.append(Operator(f"loop:{'short' if by < 0 else 'long'}", spec.name, text, text, request=_steps(by),
                            family="loop"))
    return out


def _as_degrees(param: str):
    def change(params: dict) -> dict | None:
        x = params.get(param)
        if isinstance(x, bool):
            return None
        if isinstance(x, (int, float)):
            new: Any = math.radians(x)
        elif isinstance(x, list) and x and all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in x):
            new = [math.radians(c) for c in x]
        else:
            return None
        return None if new == x or not any(c != 0 for c in (new if isinstance(new, list) else [new])) else {
            **params, param: new}
    return change


def angle_operators(spec: Any) -> list[Operator]:
    """A parameter in radians (or rad/s) read as degrees and converted to radians (× π/180)."""
    out = []
    for param, ps in spec.params.items():
        if ps.unit not in ("rad", "rad/s") or ps.hidden:
            continue
        text = (f"your answers match the lecture's computation with {param} converted as if it were in degrees"
                f" (× π/180): the request gives it in {ps.unit}, use it as it is")
        out.append(Operator(f"degrees:{param}", spec.name, text, text, params=_as_degrees(param), family="angle"))
    return out


def _reordered(param: str, field: str | None, how: str):
    def perm(n: int) -> list[int]:
        return list(range(n))[::-1] if how == "reversed" else [(i + 1) % n for i in range(n)]

    def change(params: dict) -> dict | None:
        rows = params.get(param)
        if not isinstance(rows, list) or len(rows) < 2:
            return None
        order = perm(len(rows))
        if field is None:
            new = [rows[i] for i in order]
        else:
            if not all(isinstance(r, dict) and field in r for r in rows):
                return None
            new = [{**r, field: rows[i][field]} for r, i in zip(rows, order, strict=True)]
        return None if new == rows else {**params, param: new}
    return change


def table_operators(spec: Any, tables: dict[str, tuple[str, ...]]) -> list[Operator]:
    """A per-index table taken in another order than the ones it goes with (``tables``: param → () for a list
    of rows that pairs with another list of that length, or the vector fields of a list of records)."""
    out = []
    for param, fields in tables.items():
        for field in (fields or (None,)):
            plural = _words(field) + ("" if field.endswith("s") else "s") if field else ""
            what = f"the {_words(param)}' {plural}" if field else f"the {_words(param)}"
            others = "their other fields" if field else "the lists of the same length it goes with"
            for how, words in (("reversed", "in reverse order"),
                               ("shifted", "shifted by one entry (entry i taken from entry i + 1)")):
                text = (f"your answers match the lecture's computation with {what} {words}, out of step with"
                        f" {others}: entry i of every per-index list belongs to the same item i")
                key = f"table:{param}{'.' + field if field else ''}:{how}"
                out.append(Operator(key, spec.name, text, text, params=_reordered(param, field, how), family="table"))
    return out


def _kind(value: Any) -> tuple[int, ...] | None:
    """The nesting of a numeric request value: () a number, (3,) a 3-vector, (n, 3) n of them; None otherwise."""
    if isinstance(value, bool):
        return None
    if isinstance(value, (int, float)):
        return ()
    if isinstance(value, (list, tuple)) and value:
        inner = {_kind(x) for x in value}
        if len(inner) == 1 and None not in inner:
            return (len(value), *inner.pop())
    return None


def _read_for(target: str, source: str):
    """``target`` read from ``source``: the same kind of value, or, for lists of rows, the source's first rows
    (its i-th row read in a loop over the target's items), where it has as many."""
    def change(params: dict[str, Any]) -> dict[str, Any] | None:
        a, b = params.get(target), params.get(source)
        ka, kb = _kind(a), _kind(b)
        if ka is None or kb is None or len(ka) != len(kb) or ka[1:] != kb[1:] or (ka and kb[0] < ka[0]):
            return None
        new = b[:len(a)] if ka else b
        return None if new == a else {**params, target: new}
    return change


def input_operators(spec: Any) -> list[Operator]:
    """One input read where another belongs (copy-paste of a name: the particles' positions for the forces'
    points): every ordered pair of the model's settable parameters with the same unit, wherever a request gives
    both with the same shape (a list of rows read for a shorter one: its first rows, index by index)."""
    out = []
    keys = [k for k, p in spec.params.items() if not p.hidden and p.unit not in ("", "1") and not p.choices]
    for a, b in itertools.permutations(keys, 2):
        if spec.params[a].unit != spec.params[b].unit:
            continue
        text = (f"your answers match the lecture's computation with the request's {b} ({spec.params[b].doc}) read"
                f" where its {a} belongs ({spec.params[a].doc}): read {a} there")
        out.append(Operator(f"input:{a}<-{b}", spec.name, text, text, params=_read_for(a, b), family="input"))
    return out


#: a parameter that is an initial state (x0, v0, omega0, angle0, initial_velocities): the specs' naming
INITIAL = re.compile(r"^initial_|0$")


def _reported_as(key: str, param: str, mean: bool):
    """``key`` reported as the request's ``param``: the same value, or (``mean``) the mean of its items."""
    def answer(params: dict, values: dict, trajectory: dict | None) -> tuple[dict, dict | None] | None:
        x, v = params.get(param), values.get(key)
        kx, kv = _kind(x), _kind(v)
        if kx is None or kv is None:
            return None
        if not mean and kx == kv:
            new: Any = x
        elif mean and len(kx) == len(kv) + 1 and kx[1:] == kv and kx[0] > 1:
            new = [math.fsum(c) / len(x) for c in zip(*x)] if kv else math.fsum(x) / len(x)
        else:
            return None
        return None if new == v else ({**values, key: new}, trajectory)
    return answer


def stale_value_operators(spec: Any) -> list[Operator]:
    """A final value never updated from the initial state it starts from (an output without a series: the
    stale family's series cannot show it): reported as the request's initial value of the same unit, or the
    mean of its items (the explosion's mean velocity left at the mean of the initial velocities)."""
    out = []
    series = set(_series(spec))
    for key, shape in spec.values.items():
        if key.removeprefix("final_") in series or key in series or (shape.dims and isinstance(shape.dims[0], str)):
            continue  # a series shows it (the stale family), or a list over items or events is no initial state
        for param, p in spec.params.items():
            if p.unit != shape.unit or not INITIAL.search(param):
                continue
            for mean, how in ((False, ""), (True, " averaged over its items")):
                text = (f"your {key} is the request's {param} ({p.doc}){how} where the steps move it: it is never"
                        " updated from its initial value (the update writes another variable, or a copy of it)")
                out.append(Operator(f"stale:{key}={'mean:' if mean else ''}{param}", spec.name, text, text,
                                    answer=_reported_as(key, param, mean), family="stale"))
    return out


def operators(spec: Any, tables: dict[str, tuple[str, ...]]) -> list[Operator]:
    """Every programming slip that fits the model (the module doc)."""
    return [*alias_operators(spec), *row_alias_operators(spec), *stale_operators(spec), *copy_operators(spec), *loop_operators(spec),
            *angle_operators(spec), *table_operators(spec, tables), *input_operators(spec),
            *stale_value_operators(spec)]
