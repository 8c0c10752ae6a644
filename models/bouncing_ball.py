"""The particle bouncing on the ground y = 0 with restitution e (slides §1.3, ``CParticle::simulate``).

Truth: dropped from h₀ with upward speed v_y0, the ball hits at t₁ = (v_y0 + v₁)/g with speed
v₁ = √(v_y0² + 2gh₀); after the k-th impact it rises at eᵏv₁ to the apex (eᵏv₁)²/(2g), and the next
impact is 2eᵏv₁/g later.  With e = 0 it stops at its first impact (no apex after it, no other impact);
a ball lying on the ground (h₀ = 0, v_y0 = 0) has none.  Heights are of the ball's lowest point.
"""

from __future__ import annotations

import math

import numpy as np

from comparisons import theory
from comparisons.criteria import criterion, traj_array
from pbm.model import (
    Constant,
    DocExample,
    Metric,
    Mistake,
    ModelSpec,
    ParamSpec,
    Plot,
    Scheme,
    Shape,
    Tolerance,
    Truth,
    TruthCheck,
)
from pbm.protocol import Request

from .common import arr, explicit_euler_particles, list_err, positive

VEC3 = (3,)
#: the least part of the bounce's worst-case bounds the slides' scheme uses at a scenario's step (see bounce_truth)
BOUNCE_REACH = 0.05


def bounce_events(params: dict, n: int) -> tuple[list[float], list[tuple[float, float]]]:
    """The first ``n`` impact times and the first ``n`` apexes (time, height) of the exact motion.

    From height h₀ ≥ 0 with upward speed v_y0 the ball arrives with speed v₁ = √(v_y0² + 2gh₀) at
    t₁ = (v_y0 + v₁)/g (= 2h₀/(v₁ − v_y0) for v_y0 < 0, without cancellation).  After the k-th impact it
    leaves at eᵏv₁, peaks (eᵏv₁)²/(2g) higher eᵏv₁/g later and lands again 2eᵏv₁/g after the impact.  A
    ball that arrives with no speed (lying on the ground, v₁ = 0) has no impact; one that leaves with none
    (e = 0) stays on the ground: no apex after that impact, and no further impact.
    """
    g = -float(params["g"][1])  # > 0: validate() puts the ground below
    h0, vy0, e = float(params["x0"][1]), float(params["v0"][1]), float(params["restitution"])
    v1 = math.sqrt(vy0 * vy0 + 2 * g * h0)
    impacts: list[float] = []
    apexes: list[tuple[float, float]] = []
    if v1 == 0:
        return impacts, apexes
    t = (vy0 + v1) / g if vy0 >= 0 else 2 * h0 / (v1 - vy0)
    for k in range(1, n + 1):
        impacts.append(t)
        up = e**k * v1
        if up == 0:
            break
        apexes.append((t + up / g, up * up / (2 * g)))
        t += 2 * up / g
    return impacts, apexes


def bounce_truth(req: Request) -> Truth:
    """Apex heights e^(2k)·v₁²/(2g) and impact times t₁, tₖ₊₁ = tₖ + 2eᵏv₁/g (:func:`bounce_events`), each
    listed where an implementation within the tolerance has certainly recorded it by the end of the run."""
    p, dt, T = req.params, req.dt, req.duration
    g = -float(p["g"][1])
    v1 = math.sqrt(float(p["v0"][1]) ** 2 + 2 * g * float(p["x0"][1]))
    impacts, apexes = bounce_events(p, int(p["n_apex"]))
    # A first-order contact finds the k-th impact up to k(k+1)·dt late (below) and the rebound speed after
    # it up to k·g·dt off.  So an event is listed only if even that late it falls within the run: the k-th
    # impact by k(k+1)·dt, the k-th apex by its impact's lateness, the rise's (≤ k·dt) and one step to see
    # vy turn, ≤ (k+1)(k+2)·dt; and an apex only if the ball rises for two steps at least even with its
    # rebound speed off by k·g·dt (eᵏv₁ > (k+2)·g·dt) — a shorter hop is a chatter at this dt, with no
    # step at which vy turns (the ball is back below the ground first).
    impacts = [t for k, t in enumerate(impacts, 1) if t + k * (k + 1) * dt <= T]
    listed = []
    for k, (t, h) in enumerate(apexes, 1):
        if t + (k + 1) * (k + 2) * dt > T or math.sqrt(2 * g * h) <= (k + 2) * g * dt:
            break
        listed.append(h)
    # Per bounce, the discrete impact is found up to one step late, arriving up to g·dt faster than v₁
    # (≤ (v₁ + g·dt)·dt in position) and the rebound speed is off by ≤ g·dt; each moves the next apex
    # by ≤ (v₁ + g·dt)·dt.  Over k bounces: 2k·(v₁ + g·dt)·dt.
    reach = v1 + g * dt
    # worst-case bounds: every impact found a full step late at the largest speed; the slides' scheme finds
    # an impact anywhere within its step and the errors of the bounces partly cancel, so it uses a tenth to
    # a quarter of them on the catalog's balls: BOUNCE_REACH
    tolerances = {
        "apex_height_error_max": Tolerance(
            2 * len(listed) * reach * dt,
            "≤ 2k·(v₁ + g·dt)·dt after k bounces: a first-order contact finds the impact up to one step late,"
            " arriving up to g·dt faster (≤ (v₁ + g·dt)·dt in position), and misses the rebound speed by"
            " ≤ g·dt (≤ (v₁ + g·dt)·dt in apex)", reach=BOUNCE_REACH),
        "impact_time_error_max": Tolerance(
            len(impacts) * (len(impacts) + 1) * dt,
            "≤ n(n+1)·dt at the n-th impact: each impact is found ≤ dt late, and the rebound speed"
            " error (≤ g·dt per bounce, compounding: ≤ k·g·dt after k bounces) lengthens flight k"
            " by ≤ 2k·dt; Σ (dt + 2k·dt) over k < n ≤ n(n+1)·dt", reach=BOUNCE_REACH),
    }
    if not listed:  # no apex to compare: a check of none would pass whatever the answer
        del tolerances["apex_height_error_max"]
    return Truth(values={"apex_heights": listed, "impact_times": impacts}, tolerances=tolerances)


def _explicit_bounce(req: Request) -> dict:
    _x, _v, apexes, impacts = explicit_euler_particles(req, bounce=True)
    n = req.params["n_apex"]
    return {"apex_heights": apexes[:n], "impact_times": impacts[:n]}


def slides_bounce(req: Request, reflect: bool = True, twice: bool = False, params: dict | None = None) -> dict:
    """The slides' semi-implicit Euler with ``CParticle::simulate``'s bounce (values only), as the protocol
    records apexes and impacts (the reference's rules, "lying on the ground" included); ``reflect=False`` leaves y below the ground at an impact (only vy is
    turned), ``twice`` scales the rebound by e a second time, ``params`` replace the request's."""
    p, dt = params or req.params, req.dt
    x, v = [float(c) for c in p["x0"]], [float(c) for c in p["v0"]]
    g, e = [float(c) for c in p["g"]], float(p["restitution"])
    apexes, impacts = [], []
    top, prev_vy = x[1], v[1]
    for k in range(1, req.steps + 1):
        lying = x[1] <= 0 and v[1] == 0  # the protocol's rule: a flip of a ball lying on the ground is no impact
        v = [v[0] + g[0] * dt, v[1] + g[1] * dt, v[2] + g[2] * dt]
        x = [x[0] + v[0] * dt, x[1] + v[1] * dt, x[2] + v[2] * dt]
        flipped = False
        if x[1] < 0:
            if reflect:
                x[1] = -e * x[1]
            if v[1] < 0:
                v[1] = -e * v[1]
                if twice:
                    v[1] = e * v[1]
                flipped = True
        if flipped and not lying:
            impacts.append(k * dt)
        if prev_vy > 0 >= v[1] and impacts:
            apexes.append(top)
        top = x[1] if flipped else max(top, x[1])
        prev_vy = v[1]
    n = p["n_apex"]
    return {"apex_heights": apexes[:n], "impact_times": impacts[:n], "final_position": x, "final_velocity": v}


def _single(name: str, index: int | None = None):
    """The slides' bounce with the request's ``name`` (component ``index``) in single precision."""
    def values(req: Request) -> dict:
        p = dict(req.params)
        if index is None:
            x = float(p[name])
            p[name] = float(np.float32(x))
            changed = p[name] != x
        else:
            vec = [float(c) for c in p[name]]
            changed = float(np.float32(vec[index])) != vec[index]
            vec[index] = float(np.float32(vec[index]))
            p[name] = vec
        return slides_bounce(req, params=p) if changed else {}
    return values


# -- hard cases: a ball coming to rest, a ball that must not tunnel ------------------------------------

def bounce_numbers(request: Request) -> tuple[float, float, float, float]:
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
    y, v = traj_array(traj, "position"), traj_array(traj, "velocity")
    if y is None or v is None:
        return None, None, None
    return g * y[:, 1] + 0.5 * np.sum(v * v, axis=1), y[:, 1], v


def _contact_common(hc, request, rec, traj):
    g, v1, E0, t_inf = bounce_numbers(request)
    E, y, v = _energy(traj, g)
    allow = 3 * g * v1 * request.dt
    radius = float(request.params.get("radius", 0.0))
    out, m = [], {"E0": E0, "zeno_time_s": t_inf}
    if E is None:
        out.append(criterion("trajectory", math.nan, math.nan, False,
                             "the engine returned no position/velocity trajectory"))
        return out, m, None, None, None, allow
    m.update(energy_max=float(E.max()), lowest_point=float(y.min()), final_height=float(y[-1]),
             final_speed=float(np.linalg.norm(v[-1])), sample_spacing_s=float(request.dt * request.sample_stride))
    out.append(criterion("energy_gain", float(E.max() - E0), allow, E.max() - E0 <= allow,
                         "max E − E₀ ≤ 3·g·v₁·dt (per unit mass, J/kg): semi-implicit Euler on a flight arc and the "
                         "slides' reflection add no more"))
    out.append(criterion("sinking", float(-y.min()), radius, -y.min() <= radius,
                         "the lowest point never more than a radius below the ground (the centre never under it), m"))
    return out, m, E, y, v, allow


def bounce_rest(hc, request, rec, traj):
    """finite; E = g·y + ½|v|² ≤ E₀ + 3g·v₁·dt always; lowest point ≥ −radius; at rest at the end:
    E ≤ 3g·v₁·dt (after the Zeno time)."""
    out, m, E, _y, _v, allow = _contact_common(hc, request, rec, traj)
    if E is not None:
        ended = request.duration > m["zeno_time_s"]
        out.append(criterion("at_rest", float(E[-1]), allow, ended and E[-1] <= allow,
                             f"E at t = {request.duration:g} s (after the Zeno time {m['zeno_time_s']:.3g} s)"
                             " ≤ 3·g·v₁·dt: at rest up to the discretisation"))
    return out, m


def tunnelling(hc, request, rec, traj):
    """finite; lowest point ≥ −radius; no energy gain; above ground moving up at the end."""
    out, m, E, y, v, _allow = _contact_common(hc, request, rec, traj)
    if E is not None:
        up = y[-1] > 0 and v[-1, 1] > 0
        out.append(criterion("rebounded", float(v[-1, 1]), 0.0, up,
                             "at the end the ball is above the ground and moving up (final v_y > 0, m/s)"))
    return out, m


class BouncingBall(ModelSpec):
    name = "bouncing_ball"
    title = "Collision with the ground: the bouncing particle (§1.3)"
    lecture = "1.3"
    order = 8
    time_stepped = True
    params = {
        "x0": ParamSpec("m", "initial position of the ball's lowest point (height above the ground in y)"),
        "v0": ParamSpec("m/s", "initial velocity"),
        "g": ParamSpec("m/s^2", "gravitational acceleration"),
        "restitution": ParamSpec("1", "coefficient of restitution e", min=0.0, max=1.0),
        "radius": positive("m", "ball radius for engines that need a shape (heights are of the lowest point)"),
        "n_apex": ParamSpec("1", "apex heights compared", min=1),
    }
    values = {"apex_heights": Shape(("<=apex",), "m", "heights of the first n_apex apexes after the drop"),
              "impact_times": Shape(("<=apex",), "s", "times of the first n_apex impacts"),
              "final_position": Shape(VEC3, "m", "position after the last step"),
              "final_velocity": Shape(VEC3, "m/s", "velocity after the last step")}
    trajectory = {"t": Shape(("k",), "s", "sample times"),
                  "position": Shape(("k", 3), "m", "position at each sample"),
                  "velocity": Shape(("k", 3), "m/s", "velocity at each sample")}
    truths = {"bounce": bounce_truth}
    truth_checks = {"bounce": TruthCheck(
        "tests/test_truths.py::test_bounce_truth_against_an_event_driven_simulation",
        "an event-driven integration of the flight, v ← −e·v at each impact")}
    # the final state is not compared: the truth's model differs between bounces
    metrics = (
        Metric("apex_height_error_max", "m", "max over apexes of |hₙ − e^(2n)h₀|",
               lambda i: list_err(i.values.get("apex_heights"), i.truth.values["apex_heights"]),
               value_keys=("apex_heights",),
               informational="bounded wherever the truth lists an apex; where the run shows none (the first"
                             " comes after its end, or e = 0) there is nothing to compare"),
        Metric("apex_height_rel_error_max", "1", "the same, relative to e^(2n)h₀",
               lambda i: list_err(i.values.get("apex_heights"), i.truth.values["apex_heights"], relative=True),
               informational="the apex error relative to each height, shown for reading: apex_height_error_max"
                             " is the check (a relative bound would grow without limit as the apexes shrink)"),
        Metric("impact_time_error_max", "s", "max over impacts of |tₙ − tₙ,true|",
               lambda i: list_err(i.values.get("impact_times"), i.truth.values["impact_times"]),
               value_keys=("impact_times",)),
    )
    primary = ("apex_height_error_max", 1e-3)
    plot = Plot("position", "height of the lowest point (m)", index=1, hlines="apex_heights",
                vlines="impact_times")
    schemes = (Scheme("semi_implicit_euler", "the slides' semi-implicit Euler with CParticle::simulate's bounce"
                                             " (§1.3)"),)
    fidelity = (("apex_heights", "impact_times", "final_position", "final_velocity"), ("position", "velocity"))
    mistakes = (
        Mistake("explicit_euler",
                "your bounces match explicit Euler (x moved with the velocity from before the step); the"
                " lecture updates v first and then moves x with the new v", _explicit_bounce),
        Mistake("no_reflection",
                "your bounces match the slides' bounce without its reflection of y: when y < 0, also set"
                " y ← −e·y (the ball is put back above the ground), not only vy ← −e·vy",
                lambda r: slides_bounce(r, reflect=False)),
        Mistake("restitution_twice",
                "your bounces rebound at e²·v: the restitution is applied twice at each impact; apply it once,"
                " vy ← −e·vy", lambda r: slides_bounce(r, twice=True)),
        Mistake("single_precision_restitution",
                "your bounces match the slides' with e rounded to single precision (a float restitution): a"
                " constant stored in single precision keeps 7 digits: use double", _single("restitution")),
        Mistake("single_precision_g",
                "your bounces match the slides' with g rounded to single precision (a float g): a constant"
                " stored in single precision keeps 7 digits: use double", _single("g", 1)),
    )
    hard_cases = {"bounce_rest": bounce_rest, "tunnelling": tunnelling}
    example = DocExample("bouncing_ball", 0.02, 0.3, {"x0": [0.0, 0.05, 0.0], "n_apex": 2})
    doc = """\
### `bouncing_ball` — the bounce on y = 0 (§1.3)

params: `x0`, `v0`, `g`, `restitution` (e), `n_apex`, `radius` (for engines that need a shape; heights are
of the ball's lowest point, which is what `x0` gives — ignore it).

Each step k = 1 … steps:

1. the particle step (semi-implicit Euler);
2. the slides' `CParticle::simulate`: if `y < 0` then `y ← −e·y` and, if `vy < 0`, `vy ← −e·vy` —
   that second flip is an **impact**, at time `k·dt`, unless the ball was lying on the ground when the
   step began (`y ≤ 0` and `vy = 0`: with e = 0 the ball stops at its first impact, and the flips that
   keep it on the ground afterwards are not impacts);
3. an **apex** is recorded when vy was `> 0` before this step and is `≤ 0` after it, once at least one
   impact has happened: the apex height is the largest `y` seen since the last impact (the height
   right after the impact step counts, the step of the apex itself does not).

values: `apex_heights`, `impact_times` (the first `n_apex` of each; fewer if the run ends first),
`final_position`, `final_velocity` · trajectory: `t`, `position`, `velocity`.
"""

    def sizes(self, request: Request) -> dict[str, int]:
        return {**super().sizes(request), "apex": int(request.params["n_apex"])}

    def constants(self, request: Request, values, trajectory) -> list[Constant]:
        """g from the velocity's slope between bounces, e from the rebound speeds (or the apex ratios).

        Between impacts vy gains g·dt every step exactly, in the slides' bounce whatever the Euler
        variant: over a sample interval of s steps the slope is g up to the rounding of its two ends,
        2·roundoff(s, scale)/(s·dt); the median over the intervals leaves out those with an impact.  At an
        impact at step k (the answer's own impact time) the slides set vy ← −e·vy after the step's
        gravity: from the samples a < k ≤ b around it, vy before = vy(a) + g(k − a)dt and after =
        vy(b) − g(b − k)dt, exact but for the same rounding (and g's), relative to the speed.  Without a
        trajectory, e² is the ratio of the first two apexes, each within the truth's bound 2(n+1)·v₁·dt.
        """
        p, dt = request.params, request.dt
        g_req, e_req = float(p["g"][1]), float(p["restitution"])
        _g, v1, _E0, _t = bounce_numbers(request)
        scale = max(float(p["x0"][1]) + float(p["v0"][1]) ** 2 / (2 * _g), v1, 1.0)
        steps = request.sample_steps()
        out: list[Constant] = []
        vel = arr((trajectory or {}).get("velocity", []))
        impacts = [float(t) for t in values.get("impact_times", []) or []]
        if vel.shape == (len(steps), 3) and len(steps) > 2:
            vy = vel[:, 1]
            slopes = [(vy[i + 1] - vy[i]) / ((b - a) * dt) for i, (a, b) in enumerate(zip(steps[:-1], steps[1:]))]
            g_est = float(np.median(slopes))
            stride = max(b - a for a, b in zip(steps[:-1], steps[1:]))
            tol_g = 2 * theory.roundoff(stride, scale) / dt
            out.append(Constant("g", "g", "m/s²", g_est, g_req, tol_g,
                                "vy gains g·dt per step exactly between impacts: 2·roundoff(s, scale)/(s·dt) for an"
                                " interval of s steps", "from the slope of your velocity between bounces",
                                "read g from the request", param="g", index=1))
            ks = [round(t / dt) for t in impacts if abs(t / dt - round(t / dt)) < 1e-6]
            est, tols = [], []
            for k in ks:
                i = next((i for i in range(len(steps) - 1) if steps[i] < k <= steps[i + 1]), None)
                if i is None or sum(steps[i] < j <= steps[i + 1] for j in ks) != 1:
                    continue
                a, b = steps[i], steps[i + 1]
                before, after = vy[i] + g_est * (k - a) * dt, vy[i + 1] - g_est * (b - k) * dt
                if not before < 0 <= after:
                    continue
                est.append(-after / before)
                tols.append((2 * theory.roundoff(b - a, scale) + tol_g * (b - a) * dt) * (1 + e_req) / -before)
            if est:
                out.append(Constant("restitution", "e", "", float(np.median(est)), e_req, max(tols),
                                    "the slides' vy ← −e·vy is exact but for the rounding of the samples around the"
                                    " impact and of g, relative to the impact speed",
                                    "from your rebound speeds", "read the restitution e from the request",
                                    param="restitution"))
                return out
        apex = [float(h) for h in values.get("apex_heights", []) or []]
        if len(apex) >= 2 and apex[0] > 0 and apex[1] >= 0:
            e2 = apex[1] / apex[0]
            bound0, bound1 = 2 * v1 * dt, 4 * v1 * dt
            tol = (bound1 + e2 * bound0) / apex[0] / (2 * max(e_req, 1e-12))
            out.append(Constant("restitution", "e", "", math.sqrt(e2), e_req, tol,
                                "e² = h₂/h₁, each apex within the truth's bound 2(n+1)·v₁·dt",
                                "from your apex ratios", "read the restitution e from the request",
                                param="restitution"))
        return out

    def validate(self, params: dict) -> None:
        """The ground y = 0 is below the ball and gravity pulls towards it."""
        for key in ("x0", "v0", "g"):
            if len(params[key]) != 3:
                raise ValueError(f"{key} must be a 3-vector, got {len(params[key])} components")
        if params["x0"][1] < 0:
            raise ValueError(f"x0's height y must be ≥ 0 m (the ball's lowest point above the ground y = 0),"
                             f" got {params['x0'][1]:g}")
        if not params["g"][1] < 0:
            raise ValueError(f"g must pull towards the ground: g_y < 0 m/s², got {params['g'][1]:g}")


SPEC = BouncingBall()
