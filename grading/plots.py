"""Inline SVG plots for the feedback page: the student's trajectory against the truth, and its error.

matplotlib's object API (no pyplot state, safe in worker processes), ``svg.fonttype = 'none'`` so text
stays text, no external references: the SVG is pasted into the page as is.
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np

from .plan import PlannedCase

_RC = {"svg.fonttype": "none", "font.size": 8.5, "axes.formatter.use_mathtext": False, "axes.titlesize": 9, "axes.spines.top": False,
       "axes.spines.right": False, "svg.hashsalt": "pbm"}


def _main_series(case: PlannedCase) -> tuple[str, int | None, str]:
    """(series key, component or None, axis label) of the quantity worth showing for this model."""
    if case.model == "rigid_body_3d":
        return "omega_body", None, "ω body (rad/s)"
    if case.model == "rigid_body_2d" and np.ptp(np.asarray(case.truth.series["angle"])) > 1e-9:
        return "angle", None, "angle Ω (rad)"
    pos = np.asarray(case.truth.series["position"]) if "position" in case.truth.series else None
    if pos is not None:
        j = int(np.argmax(np.ptp(pos, axis=0)))
        return "position", j, f"position {'xyz'[j]} (m)"
    return next(iter(case.truth.series), ""), None, ""


def trajectory_svg(case: PlannedCase, traj: dict[str, Any], bound: float | None) -> str | None:
    """Two panels: the quantity over time (truth and student), and the student's error with its bound."""
    if case.model == "bouncing_ball":
        return bounce_svg(case, traj)
    if not case.truth.series or not traj:
        return None
    key, comp, ylabel = _main_series(case)
    if key not in traj:
        return None
    try:
        got = np.asarray(traj[key], dtype=float)
        want = np.asarray(case.truth.series[key], dtype=float)
    except (TypeError, ValueError):
        return None
    if got.shape != want.shape:
        return None
    import matplotlib
    from matplotlib.figure import Figure

    t = case.request.sample_times()
    with matplotlib.rc_context(_RC):
        fig = Figure(figsize=(7.2, 2.5), dpi=72)
        a, b = fig.subplots(1, 2)
        if got.ndim == 2 and comp is None:
            for j in range(got.shape[1]):
                a.plot(t, want[:, j], color=f"C{j}", lw=1.6, alpha=0.45)
                a.plot(t, got[:, j], color=f"C{j}", lw=1.0, ls="--", label=f"yours, {'xyz'[j]}")
            err = np.linalg.norm(got - want, axis=1)
        else:
            g = got[:, comp] if comp is not None else got
            w = want[:, comp] if comp is not None else want
            a.plot(t, w, color="#555", lw=2.2, alpha=0.5, label="truth")
            a.plot(t, g, color="C0", lw=1.1, ls="--", label="yours")
            err = np.abs(got - want) if got.ndim == 1 else np.linalg.norm(got - want, axis=1)
        a.set_xlabel("t (s)")
        a.set_ylabel(ylabel)
        a.legend(frameon=False, fontsize=7.5)
        b.plot(t, np.maximum(err, 1e-300), color="C3", lw=1.1, label=f"|yours − truth| ({key.replace('_', ' ')})")
        if bound:
            b.axhline(bound, color="#1a7f37", lw=1.0, ls=":", label=f"bound {bound:.2g}")
        if np.all(err[1:] > 0):
            from matplotlib.ticker import LogFormatter

            b.set_yscale("log")
            b.yaxis.set_major_formatter(LogFormatter(labelOnlyBase=True))  # plain text: no mathtext to typeset
            b.yaxis.set_minor_formatter(LogFormatter(labelOnlyBase=True))
        b.set_xlabel("t (s)")
        b.set_ylabel("error")
        b.legend(frameon=False, fontsize=7.5)
        fig.subplots_adjust(left=0.09, right=0.985, bottom=0.17, top=0.96, wspace=0.3)
        return _svg(fig)


def _svg(fig) -> str:
    buf = io.StringIO()
    fig.savefig(buf, format="svg")
    svg = buf.getvalue()
    return svg[svg.index("<svg"):]


def bounce_svg(case: PlannedCase, traj: dict[str, Any]) -> str | None:
    """The ball's height over time with the true apex heights e^(2n)·h₀ and impact times marked."""
    try:
        y = np.asarray(traj["position"], dtype=float)[:, 1]
    except (KeyError, TypeError, ValueError, IndexError):
        return None
    import matplotlib
    from matplotlib.figure import Figure

    t = case.request.sample_times()
    if len(y) != len(t):
        return None
    with matplotlib.rc_context(_RC):
        fig = Figure(figsize=(7.2, 2.5), dpi=72)
        a = fig.subplots(1, 1)
        a.plot(t, y, color="C0", lw=1.1, label="yours: height y")
        for i, h in enumerate(case.truth.values.get("apex_heights", [])):
            a.axhline(h, color="#1a7f37", lw=0.8, ls=":", label="true apex heights" if i == 0 else None)
        for i, ti in enumerate(case.truth.values.get("impact_times", [])):
            a.axvline(ti, color="#b42318", lw=0.8, ls=":", label="true impact times" if i == 0 else None)
        a.set_xlabel("t (s)")
        a.set_ylabel("height (m)")
        a.legend(frameon=False, fontsize=7.5, loc="upper right")
        fig.subplots_adjust(left=0.09, right=0.985, bottom=0.17, top=0.96, wspace=0.3)
        return _svg(fig)
