"""Two answers to one request, compared to round-off: the fidelity check and the diagnosis both ask this.

A time-stepped model is compared on its ``fidelity`` keys (values and series, :attr:`pbm.model.ModelSpec.fidelity`)
against the accumulated round-off of the run, :func:`comparisons.theory.roundoff` (4 ε per step on the largest
quantity): the same scheme evaluated in another language or another order of operations stays within it, any
other scheme or any other mistake moves the answer by far more.  Quaternions (``Shape.kind == "quaternion"``)
are compared as rotations: q and −q are the same orientation.  A key with a :class:`pbm.model.Latitude` (a
detail the slides leave open, such as the form of a rotation step) is allowed that much more.  A model without time steps is compared on
every value, key by key, to 1e-9 relative (so a 1e-18 s dilation excess is not drowned by a 1 s interval),
with an allowance of 1e-12 of the key's largest value for round-off near zero, and of the absolute bound of
the key's own check where it has one (:func:`rounding_allowance`: that bound is the rounding of a double
evaluation, a light clock's accumulated miss, a sum's Higham bound).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from comparisons import theory
from pbm import registry

from . import signature

Answer = dict[str, Any]  # {"values": {...}, "trajectory": {...} | None}


def _aligned(got: np.ndarray, want: np.ndarray) -> np.ndarray:
    """``got``'s quaternions (rows of 4) with the sign that faces ``want``'s (q and −q are one rotation)."""
    if got.shape != want.shape or got.shape[-1:] != (4,):
        return got
    flip = np.sum(got * want, axis=-1, keepdims=True) < 0
    return np.where(flip, -got, got)


def _first_difference(key: str, a: np.ndarray, b: np.ndarray, bound: float | np.ndarray,
                      t: np.ndarray | None, steps: list[int] | None) -> tuple[str, str, int | None] | None:
    """('position y at step 1200 (t = 1.2 s) differs by 4.9e-06', 'position y', 1200) — the first sample
    (or entry) beyond ``bound`` (a number, or one per sample of a series), what it is without its time and size
    (for a hidden case), and its step."""
    d = np.abs(a - b)
    name = key.replace("_", " ")
    if t is None:  # a value: a number, a vector, or a list of rows
        flat = np.atleast_1d(d)
        if flat.ndim == 1:
            over = np.nonzero(~(flat <= bound))[0]
            if not len(over):
                return None
            i = int(over[0])
            comp = f" {signature.COMPONENTS[i]}" if 1 < len(flat) <= 4 and key.startswith("final") else (
                f"[{i}]" if len(flat) > 1 else "")
            return f"{name}{comp} differs by {flat[i]:.3g}", f"{name}{comp}", None
        rows = flat.max(axis=1)
        over = np.nonzero(~(rows <= bound))[0]
        if not len(over):
            return None
        i = int(over[0])
        comp = signature.COMPONENTS[int(np.argmax(flat[i]))]
        return f"{name}[{i}] {comp} differs by {rows[i]:.3g}", f"{name}[{i}] {comp}", None
    rows = d if d.ndim == 1 else d.max(axis=1)
    over = np.nonzero(~(rows <= bound))[0]
    if not len(over):
        return None
    i = int(over[0])
    comp = "" if d.ndim == 1 else f" {signature.COMPONENTS[int(np.argmax(d[i]))]}"
    step = steps[i] if steps is not None else None
    return (f"{name}{comp} at step {step} (t = {t[i]:.4g} s) differs by {rows[i]:.3g}", f"{name}{comp}", step)


def difference(case: Any, got: Answer, want: Answer) -> dict[str, Any]:
    """{diff, bound, where, what, step, keys}: the largest difference of ``got`` from ``want`` on the compared
    keys, the round-off bound, the first sample (or entry) beyond it (None when there is none; ``what`` the
    same without times and sizes, ``step`` its step), and every key that differs beyond the bound."""
    model = registry.model(case.model)
    request = case.request
    if request.dt is None:
        return _static_difference(model, case.truth, got, want)
    vkeys, tkeys = model.fidelity
    pairs: list[tuple[str, Any, Any, bool]] = [(k, (got.get("trajectory") or {}).get(k),
                                                (want.get("trajectory") or {}).get(k), True) for k in tkeys]
    pairs += [(k, (got.get("values") or {}).get(k), (want.get("values") or {}).get(k), False) for k in vkeys]
    scale = max((float(np.max(np.abs(np.asarray(r, dtype=float)))) for _, _, r, _ in pairs
                 if r is not None and np.size(r)), default=1.0)
    bound = theory.roundoff(request.steps, scale)
    t, steps = request.sample_times(), request.sample_steps()
    worst, where, keys = 0.0, None, []
    quaternions = {k for k, s in {**model.values, **model.trajectory}.items() if s.kind == "quaternion"}
    for key, g, w, is_series in pairs:
        allowed = bound + (model.latitude[key].amount(request, np.asarray(steps) if is_series else request.steps)
                           if key in model.latitude else 0.0)
        try:
            a, b = np.asarray(g, dtype=float), np.asarray(w, dtype=float)
        except (TypeError, ValueError):
            a, b = np.zeros(0), np.zeros(1)
        if a.shape != b.shape:
            n_got = len(g) if isinstance(g, list) else 0
            n_want = len(w) if isinstance(w, list) else 0
            return {"diff": None, "bound": bound, "step": None, "keys": [key],
                    "where": f"{key} has {n_got} items where the scheme at this dt gives {n_want}",
                    "what": f"{key.replace('_', ' ')} (another number of items)"}
        if not a.size:
            continue
        if key in quaternions:
            a = _aligned(a, b)
        d = float(np.max(np.abs(a - b)))
        first = _first_difference(key, a, b, allowed, t if is_series else None, steps if is_series else None)
        if first is not None:
            keys.append(key)
        worst = max(worst, d) if not np.isnan(d) else float("inf")
        where = where or first
    return {"diff": worst, "bound": bound, "where": where and where[0], "what": where and where[1],
            "step": where and where[2], "keys": keys}


def _close(a: np.ndarray, b: np.ndarray, allow: float) -> bool:
    scale = float(np.max(np.abs(b))) if b.size else 0.0
    return bool(np.all(np.abs(a - b) <= 1e-9 * np.maximum(np.abs(a), np.abs(b)) + 1e-12 * scale + allow))


def rounding_allowance(model: Any, truth: Any, key: str) -> float:
    """The absolute bound of the check on ``key`` alone (a metric in mode ``abs`` over it): that bound is the
    rounding of a double evaluation (Higham's bound of a sum, the accumulated legs of the light clock), so two
    faithful answers may differ by it; 0 where there is none."""
    bounds = [truth.tolerances[m.name].bound for m in model.metrics
              if m.mode == "abs" and key in m.value_keys and m.name in truth.tolerances]
    return max(bounds, default=0.0)


def _static_difference(model: Any, truth: Any, got: Answer, want: Answer) -> dict[str, Any]:
    keys, where = [], None
    for key in model.values:
        w = (want.get("values") or {}).get(key)
        if w is None:
            continue
        try:
            a, b = np.asarray((got.get("values") or {}).get(key), dtype=float), np.asarray(w, dtype=float)
        except (TypeError, ValueError):
            keys.append(key)
            continue
        if a.shape != b.shape or not _close(a, b, rounding_allowance(model, truth, key)):
            keys.append(key)
            where = where or f"{key.replace('_', ' ')} differs"
    return {"diff": None, "bound": None, "where": where, "what": where, "step": None, "keys": keys}


def same(case: Any, got: Answer, want: Answer) -> bool:
    """``got`` is ``want`` to round-off (the module doc says on what)."""
    return not difference(case, got, want)["keys"]
