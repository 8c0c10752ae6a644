"""The mutants of a plan: what the reference answers with each mistake operator applied (:mod:`pbm.mutation`),
case by case, and the classes of operators the rubric cannot tell apart.

Computed once per batch (:func:`compute`, called by :func:`grading.plan.build`): for every operator of a model,
every case of that model and every lecture scheme, the mutant's answer where it differs from the scheme's,
kept in a case's :class:`Mutants` (one float64 buffer, which a forked pool's workers share); operators whose
answers agree to round-off (:mod:`grading.compare`) on every case are one :class:`Cause`.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from pbm import mutation, registry
from pbm import scenario as catalog
from pbm.contract import ContractError, check_result
from pbm.protocol import Implementation, Request, to_jsonable

from . import compare


def answer_json(result: Any) -> dict[str, Any]:
    """An implementation's result as the plan keeps it: its values and trajectory as JSON data."""
    return {"values": to_jsonable(result.values), "trajectory": to_jsonable(result.trajectory)}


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


def _equal(a: Any, b: Any) -> bool:
    try:
        return bool(np.array_equal(np.asarray(a, dtype=float), np.asarray(b, dtype=float)))
    except (TypeError, ValueError):
        return a == b


class Mutants:
    """A case's mutant answers (mutant key → {"values", "trajectory"}), their numbers packed into one float64
    buffer: the plan goes to every worker with every submission, and one array pickles as its bytes where a
    thousand answers of lists (or of small arrays) pickle object by object, tens of times slower."""

    def __init__(self) -> None:
        self._chunks: list[np.ndarray] = []
        self._data = np.zeros(0)
        self._layout: dict[str, tuple] = {}  # key → ((section, name, offset, shape) | (section, name, None, value))
        self._size = 0
        self._cache: dict[str, dict[str, Any]] = {}
        self.token = (os.getpid(), id(self))
        _SHARED[self.token] = self  # before any pool forks its workers (see _reduce_for_pool)

    def add(self, key: str, answer: dict[str, Any], like: dict[str, Any]) -> None:
        """Keep ``answer`` under ``key``: only its entries that are not exactly those of ``like`` (the scheme's
        own answer, which fills the rest back in: :meth:`PlannedCase.answer_of`)."""
        entries = []
        for section in ("values", "trajectory"):
            same = like.get(section) or {}
            for name, x in (answer[section] or {}).items():
                if name in same and _equal(x, same[name]):
                    continue
                try:
                    a = np.asarray(x, dtype=float)
                except (TypeError, ValueError):
                    a = None
                if a is None or a.ndim == 0 and not isinstance(x, (int, float)):
                    entries.append((section, name, None, x))
                    continue
                entries.append((section, name, self._size, a.shape))
                self._chunks.append(a.ravel())
                self._size += a.size
            if answer[section] is None:
                entries.append((section, None, None, None))
        self._layout[key] = tuple(entries)

    def _packed(self) -> np.ndarray:
        if self._chunks:
            self._data = np.concatenate([self._data, *self._chunks])
            self._chunks = []
        return self._data

    def __contains__(self, key: str) -> bool:
        return key in self._layout

    def __iter__(self):
        return iter(self._layout)

    def __len__(self) -> int:
        return len(self._layout)

    def __getitem__(self, key: str) -> dict[str, Any]:
        if key not in self._cache:
            data = self._packed()
            out: dict[str, Any] = {"values": {}, "trajectory": {}}
            for section, name, offset, shape in self._layout[key]:
                if name is None:
                    out[section] = None
                elif offset is None:
                    out[section][name] = shape
                else:
                    n = int(np.prod(shape)) if shape else 1
                    a = data[offset:offset + n].reshape(shape)
                    out[section][name] = float(a) if shape == () else a
            self._cache[key] = out
        return self._cache[key]

    def get(self, key: str, default: Any = None) -> Any:
        return self[key] if key in self else default

    def __getstate__(self) -> dict[str, Any]:
        return {"data": self._packed(), "layout": self._layout}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self._chunks, self._data, self._layout = [], state["data"], state["layout"]
        self._size, self._cache, self.token = len(self._data), {}, None


# A local process pool forks its workers after the plan is built (grading.batch): they already hold every
# Mutants made before the fork in their copy of this process's memory, so the pool's pickler sends a token
# instead of the numbers (the plan goes with every submission).  Any other pickling (a spawned or forkserver
# pool, Dask, a Mutants this process did not make) sends them.
_SHARED: dict[tuple[int, int], Mutants] = {}


def _shared(token: tuple[int, int]) -> Mutants:
    return _SHARED[token]


def _reduce_for_pool(m: Mutants) -> tuple:
    import multiprocessing

    forked = multiprocessing.get_start_method(allow_none=True) in (None, "fork")
    if forked and m.token is not None and m.token[0] == os.getpid():
        return _shared, (m.token,)
    return Mutants.__new__, (Mutants,), m.__getstate__()


def _register_with_pool_pickler() -> None:
    from multiprocessing.reduction import ForkingPickler

    ForkingPickler.register(Mutants, _reduce_for_pool)


_register_with_pool_pickler()


def _small(v: Any) -> bool:
    if isinstance(v, bool):
        return False
    if isinstance(v, (int, float)):
        return True
    return isinstance(v, list) and len(v) <= 4 and all(isinstance(x, (int, float)) for x in v)


def public(sc: catalog.Scenario) -> dict[str, Any]:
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
        for k, v in public(sc).items():
            if v not in out.setdefault(k, []):
                out[k].append(v)
    return out


def _numeric(x: Any) -> bool:
    """A number, or a non-empty list of numbers (nested)."""
    if isinstance(x, list):
        return bool(x) and all(_numeric(c) for c in x)
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def tables(model: str) -> dict[str, tuple[str, ...]]:
    """The per-index tables the model's catalog scenarios give (param → fields; :func:`pbm.slips.table_operators`):
    a list of two or more records, by its vector fields where it has two or more (the thrusters' position and
    force: a schedule's start and end are one record's bounds, not data per index); a list of two or more rows, or of numbers, with a partner of its length (a list of rows beside a
    list of numbers) in every scenario that gives it: the masses and the positions.  Three numbers are read as
    a vector, never as a table."""
    out: dict[str, tuple[str, ...]] = {}
    dropped: set[str] = set()
    for sc in catalog.catalog().values():
        if sc.model != model or sc.hard_case:
            continue
        params = sc.request().params
        lists = {k: v for k, v in params.items() if isinstance(v, list) and len(v) >= 2}
        for k, v in lists.items():
            if all(isinstance(r, dict) for r in v):
                fields = tuple(f for f in v[0] if all(isinstance(r.get(f), list) and _numeric(r[f]) for r in v))
                if len(fields) >= 2:
                    out[k] = fields
                continue
            rows = all(isinstance(r, list) for r in v)
            numbers = all(isinstance(r, (int, float)) and not isinstance(r, bool) for r in v)
            partners = [o for o, w in lists.items() if o != k and len(w) == len(v)
                        and (rows or all(isinstance(r, list) for r in w))]
            if not (rows or numbers) or not partners or (numbers and len(v) == 3):
                dropped.add(k)
            elif k not in out:
                out[k] = ()
    return {k: f for k, f in out.items() if k not in dropped}


def _mutant_answer(op: mutation.Operator, case: Any, scheme_impl: Implementation, scheme: str,
                   seen: set[str], ran: dict[str, Any]) -> dict[str, Any] | None:
    """What the scheme answers to the case's request with ``op`` applied, or None where ``op`` changes nothing
    here (its site is not on this scheme's path, its parameter is already that value) or the mutant gives no
    valid answer (a student making the same mistake gets no points for that case, and no comparison).
    ``ran`` holds the answers to the changed requests this scheme has answered for the case already (two
    operators that make one request — I = 1 kg·m² written in, or I left out — run it once)."""
    request = case.request
    ref = case.references[scheme]
    if op.splice is not None:
        key = f"{op.splice[0]}@{scheme}"
        if key not in case.mutants or not ref["trajectory"]:
            return None
        other = case.answer_of(key)
        return {"values": ref["values"], "trajectory": {**ref["trajectory"],
                                                       **{k: other["trajectory"][k] for k in op.splice[1]}}}
    if op.site is not None:
        if op.site not in seen:
            return None
        with mutation.applied(op.site, op.alternative):
            result = _run(scheme_impl, request)
    elif op.params is not None or op.request is not None:
        other = replace(request, params=op.params(request.params)) if op.params is not None else op.request(request)
        if other is None or other.params is None:
            return None
        if registry.model(request.model).trajectory and len(other.sample_steps()) != len(request.sample_steps()):
            return None  # another number of samples: no valid answer to this request (the contract's)
        key = json.dumps([other.params, other.steps], sort_keys=True, default=str)
        if key not in ran:
            ran[key] = _checked(request, _run(scheme_impl, other))
        return ran[key]
    else:
        changed = op.answer(request.params, ref["values"], ref["trajectory"])
        return None if changed is None else {"values": changed[0], "trajectory": changed[1]}
    return _checked(request, result)


def _checked(request: Request, result: Any) -> dict[str, Any] | None:
    """``result`` as the plan keeps it, labelled with the request's own sample times (informational: a
    student's loop one step short labels its samples so too), or None where it is no valid answer to
    ``request`` (a student making the same mistake gets no points for that case, and no comparison)."""
    if result is None:
        return None
    if result.trajectory and "t" in result.trajectory and len(result.trajectory["t"]) == len(request.sample_steps()):
        result.trajectory["t"] = request.sample_times().tolist()
    try:
        check_result(registry.model(request.model), request, result)
    except ContractError:
        return None
    return answer_json(result)


def _run(impl: Implementation, request: Request) -> Any:
    try:
        with np.errstate(all="ignore"):
            return impl.run(request)
    except (ValueError, ZeroDivisionError, OverflowError, ArithmeticError):
        return None


def compute(cases: list[Any], engine: Callable[[str], Implementation]) -> dict[str, list[Cause]]:
    """Every case's mutants (in place) and each model's classes of mutants (model → causes)."""
    causes: dict[str, list[Cause]] = {}
    by_model: dict[str, list[Any]] = {}
    for c in cases:
        by_model.setdefault(c.model, []).append(c)
    for model, mine in by_model.items():
        spec = registry.model(model)
        ops = mutation.operators(spec, published(model), tables(model))
        for case in mine:
            for scheme in spec.schemes:
                impl = engine(scheme.implementation)
                with mutation.recording() as seen:
                    impl.run(case.request)
                ran: dict[str, Any] = {}
                for op in ops:
                    answer = _mutant_answer(op, case, impl, scheme.name, seen, ran)
                    if answer is not None and not compare.same(case, answer, case.references[scheme.name]):
                        case.mutants.add(f"{op.key}@{scheme.name}", answer, case.references[scheme.name])
        causes[model] = _classes(mine, {op.key: op for op in ops})
    return causes


def _fingerprint(cases: list[Any], key: str) -> tuple:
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


def _classes(cases: list[Any], ops: dict[str, mutation.Operator]) -> list[Cause]:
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


