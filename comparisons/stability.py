"""Stability on hard cases: did an engine survive a ``scenarios/hard_*.toml`` case, and what is the
largest step at which it does?

Each hard case names a ``kind`` in its ``hard_case`` table, and states in ``survive`` what surviving
means; :func:`assess` implements that statement from the engine's own record and trajectory (run in
the engine's process, so the full per-step trajectory never travels):

=================  ==========================================================================
bounded_rotation   finite; kinetic energy and world |H| within ±band of their start (no blow-up)
conservation       finite; the listed drift metrics ≤ band (1 %); the lecture scheme's leading-order
                   energy gain (dt/2T)∫ω̇ᵀIω̇ is reported beside it
bounce_rest        finite; E = g·y + ½|v|² ≤ E₀ + 3g·v₁·dt always; lowest point ≥ −radius; at
                   rest at the end: E ≤ 3g·v₁·dt (after the Zeno time)
tunnelling         finite; lowest point ≥ −radius; no energy gain; above ground moving up at the end
flip_times         finite; as many flips as the exact motion, each within flip_fraction of the
                   time between flips
stiff_drag         finite; |v| ≤ 2|F|/kd at every step (semi-implicit Euler: iff dt ≤ 2m/kd)
dilation           every speed: the dilation truth's checks (ulps, excess) pass; the slides'
                   formula as written is evaluated beside the engines (:func:`naive_dilation`)
=================  ==========================================================================

:func:`largest_stable_dt` bisects, in log dt, for the largest step that survives within the case's
``dt_range`` — assuming survival is monotone in dt (true of every criterion above for a stable
integrator; the trail of probes is kept so a non-monotone engine shows).

The naive dilation formula is evaluated here rather than as a ``reference:naive`` engine variant: a
variant would appear as an engine in every sweep and matrix while differing on one model only.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from .sweep import num


def criterion(name: str, value: float, limit: float, passed: bool, why: str) -> dict[str, Any]:
    return {"name": name, "value": value, "limit": limit, "passed": bool(passed), "why": why}


def _arr(traj: dict | None, key: str) -> np.ndarray | None:
    if not traj or key not in traj:
        return None
    try:
        return np.asarray(traj[key], dtype=float)
    except (TypeError, ValueError):
        return None


def _finite(rec: dict[str, Any], traj: dict | None) -> dict[str, Any]:
    ok = rec.get("status") == "ok"
    bad = [k for k, v in (traj or {}).items() if _arr(traj, k) is not None and not np.all(np.isfinite(_arr(traj, k)))]
    return criterion("finite", 0.0 if ok and not bad else 1.0, 0.0, ok and not bad,
                     "no NaN or inf in the values or the trajectory" + (f" (non-finite: {', '.join(bad)})" if bad else ""))


def assess(sc: Any, request: Any, result: Any, rec: dict[str, Any]) -> dict[str, Any]:
    """Judge one run of a hard case: ``{survived, criteria: [...], metrics: {...}}``."""
    hc = sc.hard_case or {}
    kind = hc.get("kind")
    traj = result.trajectory if result is not None else None
    crit = [_finite(rec, traj)]
    metrics: dict[str, float] = {}
    if crit[0]["passed"]:
        fn = _KINDS.get(kind)
        if fn is None:
            from pbm.errors import ScenarioError

            raise ScenarioError(f"{sc.name}: hard_case.kind {kind!r} is not one of {', '.join(sorted(_KINDS))}")
        more, metrics = fn(hc, request, rec, traj)
        crit += more
    return {"survived": all(c["passed"] for c in crit), "criteria": crit, "metrics": metrics}


def _bounded_rotation(hc, request, rec, traj):
    band = float(hc.get("band", 0.5))
    vals = rec.get("values", {})
    out, m = [], {}
    for key, what in (("kinetic_energy_drift", "kinetic energy"), ("angular_momentum_drift", "world |H|")):
        v = num(vals.get(key))
        if math.isfinite(v):
            m[key] = v
            out.append(criterion(key, v, band, v <= band, f"{what} stays within ±{band:.0%} of its start"))
    w = _arr(traj, "omega_body")
    if w is not None:
        m["omega_max"] = float(np.max(np.linalg.norm(w, axis=1)))
    return out, m


def _conservation(hc, request, rec, traj):
    band = float(hc.get("band", 0.01))
    out, m = [], {}
    for key in hc.get("metrics", []):
        v = num(rec.get("metrics", {}).get(key))
        m[key] = v
        out.append(criterion(key, v, band, v <= band, f"conserved to {band:.0%} over the run (relative, max over samples)"))
    w = _arr(traj, "omega_body")
    if w is not None and "inertia_diagonal" in request.params:
        I = np.asarray(request.params["inertia_diagonal"], dtype=float)
        energy = 0.5 * np.sum(I * w**2, axis=1)
        m["kinetic_energy_change_final"] = float(energy[-1] / energy[0] - 1)  # sign: gain > 0, loss < 0
        m["lecture_scheme_energy_drift_first_order"] = lecture_energy_drift(I, request.params["omega0"],
                                                                            request.duration, request.dt)
    return out, m


def lecture_energy_drift(inertia: Any, omega0: Any, duration: float, dt: float) -> float:
    """Leading-order relative energy gain of explicit Euler on Euler's equations, (dt/2T)∫ω̇ᵀIω̇ dt.

    ω ← ω + dt·f(ω) with ωᵀI f = 0 gains exactly ½dt²·fᵀI f per step, so the energy grows by
    (dt/2)∫ω̇ᵀIω̇ dt + O(dt²) (evaluated along the exact Jacobi-elliptic motion).
    """
    from . import elliptic
    from .hard_truths import euler_rhs

    I = np.asarray(inertia, dtype=float)
    sol = elliptic.solve(I, omega0)
    t = np.linspace(0.0, duration, max(2001, int(duration / 5e-3)))
    f = euler_rhs(I)
    wd = np.array([f(0.0, w) for w in sol.omega(t)])
    g = np.sum(I * wd * wd, axis=1)
    integral = float(np.sum(0.5 * (g[1:] + g[:-1]) * np.diff(t)))
    return dt * integral / (2 * sol.energy)


def _bounce_numbers(request) -> tuple[float, float, float, float]:
    """(g, v₁ impact speed, E₀ per unit mass, Zeno time t∞) of the slides' ball."""
    p = request.params
    g = abs(float(p["g"][1]))
    h0, vy0, e = float(p["x0"][1]), float(p["v0"][1]), float(p["restitution"])
    v1 = math.sqrt(vy0 * vy0 + 2 * g * h0)
    t1 = (vy0 + v1) / g
    t_inf = t1 + (2 * e * v1 / (g * (1 - e)) if e < 1 else math.inf)
    E0 = g * h0 + 0.5 * float(np.dot(p["v0"], p["v0"]))
    return g, v1, E0, t_inf


def _energy(traj, g):
    y, v = _arr(traj, "position"), _arr(traj, "velocity")
    if y is None or v is None:
        return None, None, None
    return g * y[:, 1] + 0.5 * np.sum(v * v, axis=1), y[:, 1], v


def _contact_common(hc, request, rec, traj):
    g, v1, E0, t_inf = _bounce_numbers(request)
    E, y, v = _energy(traj, g)
    allow = 3 * g * v1 * request.dt
    radius = float(request.params.get("radius", 0.0))
    out, m = [], {"E0": E0, "zeno_time_s": t_inf}
    if E is None:
        out.append(criterion("trajectory", math.nan, math.nan, False, "the engine returned no position/velocity trajectory"))
        return out, m, None, None, None, allow
    m.update(energy_max=float(E.max()), lowest_point=float(y.min()), final_height=float(y[-1]),
             final_speed=float(np.linalg.norm(v[-1])), sample_spacing_s=float(request.dt * request.sample_stride))
    out.append(criterion("energy_gain", float(E.max() - E0), allow, E.max() - E0 <= allow,
                         "max E − E₀ ≤ 3·g·v₁·dt (per unit mass, J/kg): semi-implicit Euler on a flight arc and the "
                         "slides' reflection add no more"))
    out.append(criterion("sinking", float(-y.min()), radius, -y.min() <= radius,
                         "the lowest point never more than a radius below the ground (the centre never under it), m"))
    return out, m, E, y, v, allow


def _bounce_rest(hc, request, rec, traj):
    out, m, E, _y, _v, allow = _contact_common(hc, request, rec, traj)
    if E is not None:
        ended = request.duration > m["zeno_time_s"]
        out.append(criterion("at_rest", float(E[-1]), allow, ended and E[-1] <= allow,
                             f"E at t = {request.duration:g} s (after the Zeno time {m['zeno_time_s']:.3g} s)"
                             " ≤ 3·g·v₁·dt: at rest up to the discretisation"))
    return out, m


def _tunnelling(hc, request, rec, traj):
    out, m, E, y, v, _allow = _contact_common(hc, request, rec, traj)
    if E is not None:
        up = y[-1] > 0 and v[-1, 1] > 0
        out.append(criterion("rebounded", float(v[-1, 1]), 0.0, up,
                             "at the end the ball is above the ground and moving up (final v_y > 0, m/s)"))
    return out, m


def _flip_times(hc, request, rec, traj):
    frac = float(hc.get("flip_fraction", 0.05))
    got = list(rec.get("values", {}).get("flip_times", []))
    if "truth" in rec:
        want = list(rec["truth"].get("flip_times", []))
    else:  # a probe without the truth: the exact flips from the Jacobi-elliptic solution (cheap)
        from . import elliptic

        want = elliptic.solve(request.params["inertia_diagonal"], request.params["omega0"]).flip_times(
            request.duration).tolist()
    m = {"flips": float(len(got)), "flips_exact": float(len(want))}
    out = [criterion("flip_count", float(len(got)), float(len(want)), len(got) == len(want),
                     "as many middle-axis sign changes as the exact motion")]
    if len(want) >= 2 and len(got) == len(want):
        gap = float(np.min(np.diff(want)))
        err = float(np.max(np.abs(np.asarray(got) - np.asarray(want))))
        m["flip_time_error_max"] = err
        out.append(criterion("flip_timing", err, frac * gap, err <= frac * gap,
                             f"every flip within {frac:.0%} of the {gap:.3g} s between flips of its exact time (s)"))
    check = next((c for c in rec.get("checks", []) if c["metric"] == "flip_time_error_max"), None)
    if check is not None:
        m["flip_time_bound"] = num(check["bound"])
    return out, m


def _stiff_drag(hc, request, rec, traj):
    p = request.params
    on = {e for seg in p["schedule"] for e in seg["engines"]}
    from .truths import ENGINES

    F = np.array([ENGINES[e][1] for e in on]).reshape(-1, 2).sum(axis=0)
    v_term = float(np.linalg.norm(F)) / float(p["kd"])
    v = _arr(traj, "velocity")
    m = {"kd_dt_over_m": float(p["kd"]) * request.dt / float(p["mass"]), "terminal_speed": v_term}
    if v is None:
        return [criterion("trajectory", math.nan, math.nan, False, "the engine returned no velocity trajectory")], m
    vmax = float(np.max(np.linalg.norm(v, axis=1)))
    m["speed_max"] = vmax
    m["final_speed_rel_error"] = abs(float(np.linalg.norm(v[-1])) - v_term) / v_term
    return [criterion("bounded", vmax, 2 * v_term, vmax <= 2 * v_term,
                      "|v| ≤ 2·|F|/kd at every step (m/s); the exact speed rises monotonically to |F|/kd")], m


def _dilation(hc, request, rec, traj):
    checks = rec.get("checks", [])
    out = [criterion(c["metric"], num(c["value"]), num(c["bound"]), bool(c["passed"]), c["why"]) for c in checks]
    return out, {k: num(v) for k, v in rec.get("metrics", {}).items()}


_KINDS: dict[str, Callable] = {
    "bounded_rotation": _bounded_rotation, "conservation": _conservation, "bounce_rest": _bounce_rest,
    "tunnelling": _tunnelling, "flip_times": _flip_times, "stiff_drag": _stiff_drag, "dilation": _dilation,
}


def naive_dilation(interval_s: float, v_m_s: float) -> dict[str, Any]:
    """The slides' Δt/√(1 − v²/c²) as written, judged like an engine by the dilation truth."""
    from pbm import scenario as catalog
    from reference_impl.dilation import dilated_interval_naive

    from .truths import compute

    req = catalog.get("hard_dilation_extremes").request(overrides={"v": v_m_s, "interval": interval_s})
    tr = compute("dilation", req)
    got = dilated_interval_naive(interval_s, v_m_s)
    want, want_excess = tr.values["dilated_interval"], tr.values["dilation_excess"]
    excess = got - interval_s
    ulps = abs(got - want) / math.ulp(want)
    ex_rel = abs(excess - want_excess) / want_excess if want_excess else abs(excess)
    crit = [criterion("dilation_ulps", ulps, tr.tolerances["dilation_ulps"].bound,
                      ulps <= tr.tolerances["dilation_ulps"].bound, tr.tolerances["dilation_ulps"].why),
            criterion("dilation_excess_rel_error", ex_rel, tr.tolerances["dilation_excess_rel_error"].bound,
                      ex_rel <= tr.tolerances["dilation_excess_rel_error"].bound,
                      "Δt_e − Δt computed as the difference of the naive Δt_e and Δt")]
    return {"v": v_m_s, "survived": all(c["passed"] for c in crit), "criteria": crit,
            "metrics": {"dilation_ulps": ulps, "dilation_excess_rel_error": ex_rel}}


# -- bisection for the largest stable dt ----------------------------------------------------------

def dt_grid(lo: float, hi: float, ratio: float) -> list[float]:
    """Geometric grid lo … hi with neighbours at most ``ratio`` apart, the same for every engine (so the
    truths of probes at the same dt are computed once and shared through the truth cache)."""
    n = max(1, math.ceil(math.log(hi / lo) / math.log(ratio) - 1e-9))
    return [lo * (hi / lo) ** (i / n) for i in range(n)] + [hi]


def largest_stable_dt(survives: Callable[[float], bool | None], lo: float, hi: float, ratio: float = 1.05,
                      max_probes: int = 14) -> dict[str, Any]:
    """Largest dt in [lo, hi] with ``survives(dt)`` true: binary search on :func:`dt_grid` (log-spaced, so
    bisection in log dt) down to neighbours ``ratio`` apart, or ``max_probes`` runs.

    Returns ``{dt, kind, bracket, probes}``: kind ``at_least`` (survives at hi: the answer is ≥ hi),
    ``below`` (fails already at lo: < lo), ``bracket`` (largest surviving probe, smallest failing one)
    or ``unknown`` (a probe could not run).  ``probes`` is the trail [(dt, survived)], in order.
    """
    probes: list[tuple[float, bool | None]] = []
    grid = dt_grid(lo, hi, ratio)

    def probe(dt: float) -> bool | None:
        s = survives(dt)
        probes.append((dt, s))
        return s

    s_hi = probe(hi)
    if s_hi is None:
        return {"dt": None, "kind": "unknown", "bracket": [None, None], "probes": probes}
    if s_hi:
        return {"dt": hi, "kind": "at_least", "bracket": [hi, None], "probes": probes}
    s_lo = probe(lo)
    if s_lo is None:
        return {"dt": None, "kind": "unknown", "bracket": [None, hi], "probes": probes}
    if not s_lo:
        return {"dt": lo, "kind": "below", "bracket": [None, lo], "probes": probes}
    a, b = 0, len(grid) - 1  # survives at grid[a], fails at grid[b]
    while b - a > 1 and len(probes) < max_probes:
        mid = (a + b) // 2
        s = probe(grid[mid])
        if s is None:
            return {"dt": grid[a], "kind": "unknown", "bracket": [grid[a], grid[b]], "probes": probes}
        a, b = (mid, b) if s else (a, mid)
    return {"dt": grid[a], "kind": "bracket", "bracket": [grid[a], grid[b]], "probes": probes}


# -- one hard case on one engine (a picklable task for pbm.executor.run_all) -------------------------

def _slim(rec: dict[str, Any]) -> dict[str, Any]:
    hard = rec.get("hard") or {"survived": False if rec.get("status") != "unsupported" else None,
                               "criteria": [], "metrics": {}}
    return {"dt": rec.get("dt"), "steps": rec.get("steps"), "status": rec.get("status"), "reason": rec.get("reason"),
            "engine_version": rec.get("engine_version"), "survived": hard["survived"], "criteria": hard["criteria"],
            "metrics": {**{k: v for k, v in rec.get("metrics", {}).items()}, **hard["metrics"]},
            "notes": rec.get("notes", []), "config": rec.get("config", {}), "phases": rec.get("phases", {}),
            "params": rec.get("params", {})}


def run_hard_case(scenario: str, engine: Any, bisect: dict[str, Any] | None, isolate: bool = True,
                  truth_cache: str | None = None, timeout_s: float = 120.0) -> dict[str, Any]:
    """Run a hard case at its own dt (or over its speeds) and, where it has a ``dt_range``, bisect.

    ``bisect``: None (no bisection) or ``{ratio, max_probes, max_steps}``; probes that would take more than
    ``max_steps`` steps are not run (the range's lower end is raised to duration / max_steps).  Returns ``{scenario, engine, kind,
    survive, survived, runs: [...], largest_stable_dt}``; ``survived`` is None where the engine cannot
    run the case.
    """
    from pbm import scenario as catalog

    from .sweep import runner_for

    sc = catalog.get(scenario)
    hc = sc.hard_case or {}
    runner = runner_for(engine, isolate)
    label = engine if isinstance(engine, str) else engine.label
    job = {"scenario": sc.name, "engine": engine, "truth_cache": truth_cache, "assess": True, "repeats": 1}
    out: dict[str, Any] = {"scenario": sc.name, "engine": label, "kind": hc.get("kind"), "survive": hc.get("survive"),
                           "runs": [], "largest_stable_dt": None}
    if hc.get("kind") == "dilation":
        for v in hc.get("speeds", []):
            rec = _slim(runner.run({**job, "dt": None, "overrides": {"v": v}}, timeout_s))
            rec["v"] = v
            out["runs"].append(rec)
    else:
        out["runs"].append(_slim(runner.run({**job, "dt": None}, timeout_s)))
    states = [r["survived"] for r in out["runs"]]
    out["survived"] = None if any(s is None for s in states) or not states else all(states)
    out["status"] = out["runs"][0]["status"] if out["runs"] else "unsupported"
    dt_range = hc.get("dt_range")
    if dt_range and bisect is not None and out["survived"] is not None:
        nominal = {r["dt"]: r["survived"] for r in out["runs"] if r.get("dt")}
        lo, hi = float(dt_range[0]), float(dt_range[1])
        max_steps = bisect.get("max_steps")
        if max_steps and sc.time is not None:  # probes longer than the cap are not run: raise lo
            lo = min(hi, max(lo, sc.time.duration / float(max_steps)))

        def survives(dt: float) -> bool | None:
            for d, s in nominal.items():  # the run at the case's own dt counts as a probe
                if math.isclose(d, dt, rel_tol=1e-9):
                    return s
            r = _slim(runner.run({**job, "dt": dt, "survival_only": True}, timeout_s))
            out["runs"].append({**r, "probe": True})
            return r["survived"]

        out["largest_stable_dt"] = largest_stable_dt(survives, lo, hi, ratio=float(bisect.get("ratio", 1.05)),
                                                     max_probes=int(bisect.get("max_probes", 14)))
        out["largest_stable_dt"]["range"] = [lo, hi]
    return out


def hard_case_task(scenario: str, engine: str, bisect: dict[str, Any] | None, isolate: bool,
                   truth_cache: str | None, timeout_s: float) -> dict[str, Any]:
    return run_hard_case(scenario, engine, bisect, isolate=isolate, truth_cache=truth_cache, timeout_s=timeout_s)
