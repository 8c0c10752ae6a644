"""Inline SVG plots for the feedback page: the student's trajectory against the truth, and its error.

Drawn by :mod:`grading.svgplot` (SVG elements written directly: a page has one figure per visible case,
and matplotlib's drawing was most of the cost of grading a submission), with no external references: the
SVG is pasted into the page as is.  The quantity shown is the
one whose error is largest relative to its bound (what went wrong), else the model's main quantity.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pbm import registry

from .plan import PlannedCase
from .signature import sample_bound, series_bounds
from .svgplot import Line, Panel, figure

LABELS = {"position": "position {c} (m)", "velocity": "velocity {c} (m/s)", "angle": "angle Ω (rad)",
          "angular_velocity": "angular velocity ω (rad/s)", "omega_body": "ω body (rad/s)"}


def bound_for(case: PlannedCase, key: str) -> float | None:
    """The tolerance that bounds the error of series ``key`` in this case, if any."""
    for m in series_bounds(registry.model(case.model)).get(key, ()):
        if m in case.truth.tolerances:
            return float(case.truth.tolerances[m].bound)
    return None


def sample_bound_for(case: PlannedCase, key: str, n: int) -> np.ndarray | None:
    """The bound on series ``key``'s error at each of its ``n`` samples (the truth's per-sample bound, else
    its tolerance at every sample), if any."""
    return sample_bound(case.truth, key, series_bounds(registry.model(case.model)).get(key, ()), n)


def _arrays(case: PlannedCase, traj: dict[str, Any], key: str) -> tuple[np.ndarray, np.ndarray] | None:
    if key not in traj or key not in case.truth.series:
        return None
    try:
        got, want = np.asarray(traj[key], dtype=float), np.asarray(case.truth.series[key], dtype=float)
    except (TypeError, ValueError):
        return None
    return (got, want) if got.shape == want.shape else None


def choose_series(case: PlannedCase, traj: dict[str, Any] | None) -> tuple[str, int | None]:
    """(series key, component or None): the worst series relative to its bound if any exceeds it,
    else the model's main quantity (the angle of a turning body, the position component that moves most)."""
    spec = registry.model(case.model)
    plot = spec.plot
    worst, pick = 1.0, None
    for key in series_bounds(spec):
        pair = _arrays(case, traj or {}, key)
        b = sample_bound_for(case, key, len(pair[0])) if pair is not None else None
        if pair is None or b is None or not np.all(b > 0):
            continue
        d = pair[0] - pair[1]
        ratio = float(np.max((np.abs(d) if d.ndim == 1 else np.linalg.norm(d, axis=1)) / b))
        if ratio > worst:
            worst = ratio
            whole = d.ndim == 1 or (plot is not None and plot.all_components and key == plot.key)
            pick = (key, None if whole else int(np.argmax(np.max(np.abs(d), axis=0))))
    if pick is not None:
        return pick
    series = case.truth.series
    keys = [k for k in (plot.feedback if plot else ()) if k in series]
    for i, key in enumerate(keys):
        a = np.asarray(series[key], dtype=float)
        if i < len(keys) - 1 and np.ptp(a) <= 1e-9:
            continue  # it does not move: the next one says more
        if a.ndim == 1 or plot.all_components:
            return key, None
        return key, int(np.argmax(np.ptp(a, axis=0)))
    return next(iter(series), ""), None


def trajectory_svg(case: PlannedCase, traj: dict[str, Any]) -> str | None:
    """Two panels: the quantity over time (truth and student), and the student's error with its bound."""
    plot = registry.model(case.model).plot
    if not case.truth.series and traj and plot is not None and (plot.hlines or plot.vlines):
        return events_svg(case, traj)
    if not case.truth.series or not traj:
        return None
    key, comp = choose_series(case, traj)
    pair = _arrays(case, traj, key)
    if pair is None:
        return None
    got, want = pair
    bound = bound_for(case, key)
    t = case.request.sample_times()
    a = Panel(xlabel="t (s)", ylabel=LABELS.get(key, key).format(c="xyz"[comp] if comp is not None else ""))
    if got.ndim == 2 and comp is None:
        for j in range(got.shape[1]):
            a.lines.append(Line(want[:, j], t, color=f"C{j}", width=1.6, alpha=0.45))
            a.lines.append(Line(got[:, j], t, color=f"C{j}", width=1.0, style="--", label=f"yours, {'xyz'[j]}"))
    else:
        g = got[:, comp] if comp is not None else got
        w = want[:, comp] if comp is not None else want
        a.lines.append(Line(w, t, color="#555", width=2.2, alpha=0.5, label="truth"))
        a.lines.append(Line(g, t, color="C0", width=1.1, style="--", label="yours"))
    err = np.abs(got - want) if got.ndim == 1 else np.linalg.norm(got - want, axis=1)
    name = key.replace("_", " ")
    positive = err[1:] > 0  # the initial state is exact: leave it out of a log axis
    b = Panel(xlabel="t (s)", ylabel="error", log_y=bool(positive.any() and positive.all()))
    if b.log_y:
        b.lines.append(Line(err[1:], t[1:], color="C3", width=1.1, label=f"|yours − truth| ({name})"))
    else:
        b.lines.append(Line(err, t, color="C3", width=1.1, label=f"|yours − truth| ({name})"))
    per = getattr(case.truth, "sample_bounds", {}).get(key)
    if per is not None and len(per) == len(t):
        per = np.asarray(per, dtype=float)
        b.lines.append(Line(per[1:] if b.log_y else per, t[1:] if b.log_y else t, color="#1a7f37", width=1.0,
                            style=":", label="bound at each t"))
    elif bound:
        b.lines.append(Line(bound, color="#1a7f37", width=1.0, style=":", label=f"bound {bound:.2g}", at="h"))
    return figure([a, b], uid=case.spec.name)


def events_svg(case: PlannedCase, traj: dict[str, Any]) -> str | None:
    """The model's plotted quantity over time with the truth's events marked (for a truth without series:
    the ball's height with the true apex heights e^(2n)·h₀ and impact times)."""
    plot = registry.model(case.model).plot
    try:
        y = np.asarray(traj[plot.key], dtype=float)
        y = y[:, plot.index] if plot.index is not None else y
    except (KeyError, TypeError, ValueError, IndexError):
        return None
    t = case.request.sample_times()
    if y.ndim != 1 or len(y) != len(t):
        return None
    a = Panel(xlabel="t (s)", ylabel=plot.label)
    a.lines.append(Line(y, t, color="C0", width=1.1, label=f"yours: {plot.label}"))
    for i, h in enumerate(case.truth.values.get(plot.hlines, []) if plot.hlines else []):
        a.lines.append(Line(float(h), color="#1a7f37", width=0.8, style=":", at="h",
                            label=f"true {plot.hlines.replace('_', ' ')}" if i == 0 else None))
    for i, ti in enumerate(case.truth.values.get(plot.vlines, []) if plot.vlines else []):
        a.lines.append(Line(float(ti), color="#b42318", width=0.8, style=":", at="v",
                            label=f"true {plot.vlines.replace('_', ' ')}" if i == 0 else None))
    return figure([a], uid=case.spec.name)
