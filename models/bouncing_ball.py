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
from pbm import mutation
from pbm.model import (
    DocExample,
    Metric,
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

from .common import EULER_SITES, GRAVITY_WRITTEN, RUN_SITES, SAMPLE_TIMES, START_WRITTEN, list_err, positive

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


def lecture_impacts(params: dict, dt: float, steps: int, n: int) -> tuple[list[float], list[bool]]:
    """The first ``n`` impact times (s) of the slides' semi-implicit Euler with ``CParticle::simulate``'s
    bounce, in exact rational arithmetic, and for each whether rounding could move it by a step.

    Between impacts the step is v ← v + g·dt, y ← y + v·dt, so j steps after a state (y₀, v₀) the height is
    y_j = y₀ + dt·(j·v₀ + g·dt·j(j+1)/2) exactly: the impact is the first j with y_j < 0 (the root of that
    quadratic, then checked exactly), recorded at its step's time k·dt; then y ← −e·y and vy ← −e·vy.  The
    inputs are taken as the doubles they are (exact binary fractions).  A double-precision run rounds each
    y_j by at most the run's rounding allowance δ = 4ε·steps·scale (comparisons.theory); where the y of the
    step before or of the impact step lies within δ of the ground, that impact may be recorded a step either
    side (``ambiguous``), and the later ones with it.  The lying-on-the-ground rule of the protocol (a ball
    at rest on y = 0 makes no impact) ends the list."""
    from fractions import Fraction as F

    g, e, h = F(float(params["g"][1])), F(float(params["restitution"])), F(float(dt))
    y, v = F(float(params["x0"][1])), F(float(params["v0"][1]))
    scale = max(abs(float(y)), 1.0) + float(params["v0"][1]) ** 2 / max(-float(g), 1e-300) + 1.0
    delta = theory.roundoff(steps, scale)
    times: list[float] = []
    ambiguous: list[bool] = []
    k = 0
    while len(times) < n:
        if y <= 0 and v == 0:
            break  # lying on the ground: no further impact
        def height(j: int, y: F = y, v: F = v) -> F:  # the closed form above
            return y + h * (j * v + g * h * j * (j + 1) / 2)

        a, b, c = float(g * h * h / 2), float(h * (v + g * h / 2)), float(y)  # y_j = a·j² + b·j + c
        disc = b * b - 4 * a * c
        j = max(1, math.floor((-b - math.sqrt(disc)) / (2 * a)) if disc > 0 and a < 0 else 1)
        while j > 1 and height(j - 1) < 0:
            j -= 1
        while height(j) >= 0:
            j += 1
        k += j
        if k > steps:
            break
        y_j, v_j = height(j), v + j * g * h
        ambiguous.append(abs(float(y_j)) <= delta or abs(float(height(j - 1))) <= delta
                         or (bool(ambiguous) and ambiguous[-1]))
        times.append(k * float(dt))
        y, v = -e * y_j, (-e * v_j if v_j < 0 else v_j)
        if v_j >= 0:
            break  # the slides turn vy only when falling: no impact recorded, the protocol's rule
    return times, ambiguous


def _impact_step_error(i) -> float:
    """max |tₙ − tₙ,lecture| over the lecture's impacts (NaN where fewer are reported); inf where more are reported
    than the lecture's scheme records in the run (an impact while the ball lies on the ground), unless the
    lecture's next impact falls at the step after the last, where rounding could move it into the run."""
    got, want = i.values.get("impact_times"), i.truth.values["lecture_impact_times"]
    if isinstance(got, list) and len(got) > len(want):
        r = i.request
        if len(lecture_impacts(r.params, r.dt, r.steps + 1, int(r.params["n_apex"]))[0]) == len(want):
            return math.inf
    return list_err(got, want)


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
    steps_times, ambiguous = lecture_impacts(p, dt, req.steps, int(p["n_apex"]))
    return Truth(values={"apex_heights": listed, "impact_times": impacts, "lecture_impact_times": steps_times},
                 tolerances=tolerances, lecture_tolerances={
                     "impact_step_error_max": Tolerance(
                         (1.5 if any(ambiguous) else 0.5) * dt,
                         "the lecture's scheme records each impact at the step after its discrete flight crosses"
                         " y = 0 (found exactly: between impacts y_j = y₀ + dt·(j·v₀ + g·dt·j(j+1)/2)), so an impact"
                         " time is that step's k·dt: any other step is ≥ dt off" + (
                             "; one step either side where rounding could move the crossing" if any(ambiguous)
                             else ""), reach=0.0)})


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
        Metric("impact_step_error_max", "s", "max over impacts of |tₙ − tₙ,lecture|: each impact at the step where"
               " the lecture's semi-implicit Euler with the slides' bounce records it, and none where it records"
               " none (a ball lying on the ground makes no impact)", _impact_step_error),
    )
    primary = ("apex_height_error_max", 1e-3)
    plot = Plot("position", "height of the lowest point (m)", index=1, hlines="apex_heights",
                vlines="impact_times")
    schemes = (Scheme("semi_implicit_euler", "the slides' semi-implicit Euler with CParticle::simulate's bounce"
                                             " (§1.3)"),)
    fidelity = (("apex_heights", "impact_times", "final_position", "final_velocity"), ("position", "velocity"))
    # -- mistake operators (pbm.mutation) --
    sites = (
        *EULER_SITES,
        mutation.choice("bounce.reflect", "the reflection of y", "if y < 0 then y ← −e·y",
                        ("kept", "without the reflection of y (the ball left below the ground)"),
                        ("no_e", "with y reflected without e (y ← −y)")),
        mutation.choice("bounce.rebound", "the rebound", "if vy < 0 then vy ← −e·vy (e once per impact)",
                        ("twice", "with the restitution applied twice at an impact (vy ← e²·|vy|)"),
                        ("no_e", "with the rebound without e (vy ← −vy)")),
        mutation.choice("bounce.rest", "an impact", "a flip of vy is an impact unless the ball was lying on the"
                        " ground when the step began (y ≤ 0 and vy = 0)",
                        ("counted", "with every flip counted as an impact, the ball lying on the ground too")),
        mutation.index("bounce.impact_time", "each impact time", "the impact found in step k is at t = k·dt (the"
                       " time after the step)"),
        mutation.choice("bounce.order", "the bounce's place in the step", "each step: move (v, then x), then the"
                        " bounce", ("before_move", ("with the bounce handled at the start of each step, before the"
                                                   " move (so each impact is found a step later)"))),
        mutation.choice("bounce.apex", "the apex height", "the apex is the highest y since the last impact",
                        ("turn", "with each apex taken as the height at the step where vy turns"),
                        ("not_reset", "with the highest y never reset at an impact (each apex the highest y"
                                      " since the start)")),
        *RUN_SITES,
    )
    constants = {"g": ("g", "m/s²"), "restitution": ("e", ""), "v0": ("v₀", "m/s")}
    constants_written = (*GRAVITY_WRITTEN, START_WRITTEN[1],
                         mutation.Written("restitution", 0.9, "e = 0.9", "the slides' CParticle::simulate"))
    informational = SAMPLE_TIMES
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
