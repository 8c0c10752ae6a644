"""What a trajectory's error says about the integrator that made it, and where it first goes wrong.

A first-order scheme's global error is dt·e₁(t) + O(dt²), with e₁ from the variational equation of
:func:`comparisons.theory.leading_error` and the scheme's local error coefficients
(:data:`comparisons.theory.SCHEMES`).  Each model's spec gives every scheme's dt·e₁ at a request's sample
times (:attr:`pbm.model.ModelSpec.signature`); :func:`analyse` compares a student's error with them (signed ratio, relative
residual) and with the error at dt/2 (the observed order), and says which it has:
"your free fall error has the sign and order of explicit Euler's predicted error".  It is a measurement of
the error, never the likely cause: that is named only by a mutant that reproduces the answers
(:mod:`grading.diagnosis`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from pbm.model import ModelSpec, Truth

SCHEME_NAMES = {"semi_implicit_euler": "semi-implicit Euler", "explicit_euler": "explicit Euler",
                "position_first_euler": "position-first Euler"}

MATCH_RESIDUAL = 0.25  # relative residual below which an error "has the signature" of a scheme
TIE = 0.01  # schemes whose predictions differ by less than this (relative) are indistinguishable here


def error_series(traj: dict[str, Any] | None, truth: Truth, keys: tuple[str, ...]) -> dict[str, np.ndarray] | None:
    """student − truth for each series key, or None if the trajectory lacks them."""
    if not traj:
        return None
    out = {}
    for k in keys:
        if k not in traj or k not in truth.series:
            return None
        a, b = np.asarray(traj[k], dtype=float), np.asarray(truth.series[k], dtype=float)
        if a.shape != b.shape:
            return None
        out[k] = a - b
    return out


def _flat(d: dict[str, np.ndarray], keys: tuple[str, ...]) -> np.ndarray:
    return np.concatenate([np.ravel(d[k]) for k in keys])


def _final(d: dict[str, np.ndarray], keys: tuple[str, ...]) -> np.ndarray:
    return np.concatenate([np.ravel(d[k][-1]) for k in keys])


@dataclass
class Signature:
    """The verdict on one trajectory's error."""

    best: str | None  # scheme key matched, or None
    ties: list[str]
    ratio: float  # signed projection of the error on the best scheme's prediction
    residual: float  # ‖E − P‖ / ‖P‖ for the best scheme
    order: float | None  # log2(|E(dt)| / |E(dt/2)|) at the final time
    exact: bool  # the error is at round-off level
    message: str

    def to_json(self) -> dict[str, Any]:
        return {"best": self.best, "ties": self.ties, "ratio": _num(self.ratio), "residual": _num(self.residual),
                "order": _num(self.order), "exact": self.exact, "message": self.message}


def _num(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def analyse(label: str, keys: tuple[str, ...], err: dict[str, np.ndarray], preds: dict[str, dict[str, np.ndarray]],
            err_half: dict[str, np.ndarray] | None, roundoff: float) -> Signature:
    """Name the scheme whose predicted error the student's error ``err`` (over the series ``keys``)
    matches (see module doc)."""
    E = _flat(err, keys)
    order = None
    if err_half is not None:
        a, b = np.linalg.norm(_final(err, keys)), np.linalg.norm(_final(err_half, keys))
        if a > roundoff and b > 0:
            order = math.log2(a / b)
    if np.linalg.norm(E, np.inf) <= roundoff:
        return Signature(None, [], 0.0, 0.0, order, True,
                         f"your {label} error is at round-off level: exact for this case — a closed form, not a"
                         " first-order step at this dt")
    fits = {}
    for scheme, pred in preds.items():
        P = _flat(pred, keys)
        pp = float(P @ P)
        if pp == 0:
            continue
        fits[scheme] = (float(E @ P) / pp, float(np.linalg.norm(E - P)) / math.sqrt(pp), P)
    order_txt = f", observed order {abs(order) if abs(order) < 0.005 else order:.2f} from dt and dt/2" \
        if order is not None else ""
    if not fits:
        return Signature(None, [], math.nan, math.nan, order, False,
                         f"your {label} error cannot be compared with the Euler variants here")
    best = min(fits, key=lambda s: fits[s][1])
    ratio, residual, Pb = fits[best]
    ties = [s for s in fits if s != best and np.linalg.norm(fits[s][2] - Pb) <= TIE * np.linalg.norm(Pb)]
    name = SCHEME_NAMES[best] + "".join(f" (or {SCHEME_NAMES[s]}, identical for this case)" for s in ties)
    if residual <= MATCH_RESIDUAL:
        if best == "semi_implicit_euler":
            msg = (f"your {label} error has the sign and size of semi-implicit Euler, the lecture's scheme"
                   f" ({ratio:.3f} × its predicted error{order_txt})")
        else:
            msg = (f"your {label} error has the sign and size of the error {name} predicts ({ratio:.3f} × it"
                   f"{order_txt}), not of the lecture's semi-implicit Euler's")
        return Signature(best, ties, ratio, residual, order, False, msg)
    semi = fits.get("semi_implicit_euler")
    sign, how = "", ""
    if semi is not None:
        size = float(np.linalg.norm(E)) / float(np.linalg.norm(semi[2]))
        how = f" (it is {size:.3g} × the size of semi-implicit Euler's predicted error{order_txt})"
        if semi[0] < -0.5:
            sign = "; it has the opposite sign of semi-implicit Euler's"
    msg = (f"your {label} error is not the first-order error of semi-implicit, explicit or position-first Euler"
           f"{how}{sign}")
    if order is not None and order < 0.5:
        msg += "; it does not shrink with dt"
    return Signature(None, [], ratio, residual, order, False, msg)


# -- where it first goes wrong ----------------------------------------------------------------------

def series_bounds(spec: ModelSpec) -> dict[str, tuple[str, ...]]:
    """trajectory key → the metrics whose tolerance bounds its error, in order of preference: those over
    the series, then those on its final value."""
    out = {}
    for key in spec.trajectory:
        names = [m.name for m in spec.metrics if m.series == key]
        names += [m.name for m in spec.metrics if m.series != key and f"final_{key}" in m.value_keys]
        if names:
            out[key] = tuple(names)
    return out


COMPONENTS = "xyzw"


def sample_bound(truth: Truth, key: str, metrics: tuple[str, ...], n: int) -> np.ndarray | None:
    """The bound on series ``key``'s error at each of its ``n`` samples: the truth's own per-sample bound
    where it gives one (:attr:`pbm.model.Truth.sample_bounds`), else the scenario's tolerance on the series
    (or on its final value) at every sample; None if neither."""
    per = getattr(truth, "sample_bounds", {}).get(key)
    if per is not None and len(per) == n:
        return np.asarray(per, dtype=float)
    tol = next((truth.tolerances[m] for m in metrics if m in truth.tolerances), None)
    return None if tol is None else np.full(n, float(tol.bound))


def first_wrong(spec: ModelSpec, traj: dict[str, Any] | None, truth: Truth, t: np.ndarray) -> dict[str, Any] | None:
    """The earliest sample where a series' error exceeds that sample's own bound (the lecture scheme's
    error at that time, :func:`sample_bound`): ``{key, index, t, samples, component, got, want, error,
    bound}``, or None if no sample does.  Of the series wrong at that sample, the one furthest beyond its bound
    (then the one the model lists first)."""
    if not traj:
        return None
    first: tuple[int, float, int, dict[str, Any]] | None = None
    for order, (key, metrics) in enumerate(series_bounds(spec).items()):
        if key not in truth.series or key not in traj:
            continue
        try:
            a, b = np.asarray(traj[key], dtype=float), np.asarray(truth.series[key], dtype=float)
        except (TypeError, ValueError):
            continue
        if a.shape != b.shape or not len(a):
            continue
        bound = sample_bound(truth, key, metrics, len(a))
        if bound is None:
            continue
        d = a - b
        norms = np.abs(d) if d.ndim == 1 else np.linalg.norm(d, axis=1)
        over = np.nonzero(~(norms <= bound))[0]  # NaN counts as wrong
        if not len(over):
            continue
        i = int(over[0])
        if d.ndim == 1:
            j, got, want = None, a[i], b[i]
        else:
            j = int(np.argmax(np.abs(d[i])))
            got, want = a[i, j], b[i, j]
        found = {"key": key, "index": i, "t": float(t[i]), "samples": len(a), "component": j,
                 "got": float(got), "want": float(want), "error": float(norms[i]), "bound": float(bound[i])}
        ratio = found["error"] / found["bound"] if found["bound"] > 0 else math.inf
        if first is None or (i, -ratio, order) < first[:3]:
            first = (i, -ratio, order, found)
    return first[3] if first else None


def _subject(found: dict[str, Any]) -> tuple[str, str]:
    """('velocity', 'its y component') or ('angle', 'it')."""
    j = found["component"]
    return found["key"].replace("_", " "), ("it" if j is None else f"its {COMPONENTS[j]} component")


def first_wrong_series(spec: ModelSpec, traj: dict[str, Any] | None, truth: Truth, t: np.ndarray,
                       steps: list[int] | None = None) -> str | None:
    """'velocity goes wrong first: at step 1200 (t = 1.2 s) its y component is …' — the earliest sample whose
    error exceeds that time's bound (:func:`first_wrong`), or None if none does."""
    found = first_wrong(spec, traj, truth, t)
    if found is None:
        return None
    name, subject = _subject(found)
    when = f"step {steps[found['index']]} (t = {found['t']:.4g} s)" if steps is not None else f"t = {found['t']:.4g} s"
    return (f"{name} goes wrong first: at {when} {subject} is {found['got']:.6g}, the truth"
            f" {found['want']:.6g} (error {found['error']:.3g} > bound {found['bound']:.3g} at that time)")


def first_wrong_hidden(spec: ModelSpec, traj: dict[str, Any] | None, truth: Truth, t: np.ndarray) -> str | None:
    """The same without the case's times and values (for a hidden case): 'velocity (its y component) goes
    wrong first, at sample 12 of 200: its error is 3.4 × the bound the lecture's method meets by then'."""
    found = first_wrong(spec, traj, truth, t)
    if found is None:
        return None
    name = found["key"].replace("_", " ")
    comp = "" if found["component"] is None else f" (its {COMPONENTS[found['component']]} component)"
    how = f"{found['error'] / found['bound']:.3g} × the bound" if found["bound"] > 0 else "beyond the bound"
    return (f"{name}{comp} goes wrong first, at sample {found['index']} of {found['samples'] - 1}: its error is"
            f" {how} the lecture's method meets by then")


def first_wrong_value(spec: ModelSpec, values: dict[str, Any], truth: Truth) -> str | None:
    """The first value (in the model's order) whose error exceeds its check's bound, with its index."""
    for metric in spec.metrics:
        tol = truth.tolerances.get(metric.name)
        if tol is None or metric.series is not None:
            continue
        mode = metric.mode
        for key in metric.value_keys:
            if key not in truth.values:
                continue
            want = np.atleast_1d(np.asarray(truth.values[key], dtype=float))
            try:
                got = np.atleast_1d(np.asarray(values.get(key), dtype=float))
            except (TypeError, ValueError):
                return f"{key} is not a list of numbers"
            if mode == "abs_row":
                if got.shape != want.shape:
                    return f"{key} has shape {list(got.shape)}, expected {list(want.shape)}"
                err = np.linalg.norm(got - want, axis=1)
                bad = np.nonzero(err > tol.bound)[0]
                if len(bad):
                    i = int(bad[0])
                    return f"{key}[{i}] (particle {i}) is {got[i].round(6).tolist()}, the truth" \
                           f" {want[i].round(6).tolist()} (error {err[i]:.3g} m > {tol.bound:.3g} m)"
                continue
            if len(got) < len(want):
                return f"{key} has {len(got)} items, the truth has {len(want)}"
            for i, (g, w) in enumerate(zip(got, want)):
                limit = {"abs": tol.bound, "rel_max": tol.bound * float(np.max(np.abs(want))),
                         "rel": tol.bound * abs(w), "ulps": tol.bound * math.ulp(w)}[mode]
                if not abs(g - w) <= limit:
                    idx = f"[{i}]" if len(want) > 1 else ""
                    return f"{key}{idx} is {g:.17g}, the truth {w:.17g} (error {abs(g - w):.3g})"
    return None
