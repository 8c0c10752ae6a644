"""Known mistakes: the lecture's models with one classic error each, to name what a student got wrong.

Each :class:`Mistake` computes what a program with that error answers to a request (its values).  The
grader runs them once per case (in the plan); when a student's values match one to round-off and the
case lost points, the feedback says so: "your hovercraft matches the lecture's model with the drag
added instead of subtracted".  A mistake that gives the right answer for a case (the drag's sign when
nothing moves) is not reported for it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from pbm.protocol import Request
from reference_impl import dilation as dil
from reference_impl.rigid2d import SLIDES_ENGINES, engines_on_at
from reference_impl.stopwatch import replay

Values = dict[str, Any]


@dataclass(frozen=True)
class Mistake:
    name: str
    model: str
    message: str
    values: Callable[[Request], Values]


# -- particles with another integrator ----------------------------------------------------------------

def _explicit_particles(req: Request, bounce: bool = False) -> tuple[np.ndarray, np.ndarray, list, list]:
    """Explicit Euler (x with the old v) on the request's particles, optionally with the slides' bounce."""
    p = req.params
    if "initial_velocities" in p:
        v = np.array(p["initial_velocities"], dtype=float)
        x = np.tile(np.asarray(p["x0"], dtype=float), (len(v), 1))
    else:
        x, v = np.array([p["x0"]], dtype=float), np.array([p["v0"]], dtype=float)
    g, dt = np.asarray(p["g"], dtype=float), req.dt
    apexes, impacts = [], []
    top, prev_vy = x[0, 1], v[0, 1]
    for k in range(1, req.steps + 1):
        x = x + v * dt
        v = v + g * dt
        if bounce:
            hit = False
            if x[0, 1] < 0:
                x[0, 1] *= -p["restitution"]
                if v[0, 1] < 0:
                    v[0, 1] *= -p["restitution"]
                    hit = True
            if hit:
                impacts.append(k * dt)
            if prev_vy > 0 >= v[0, 1] and impacts:
                apexes.append(top)
            top = x[0, 1] if hit else max(top, x[0, 1])
            prev_vy = v[0, 1]
    return x, v, apexes, impacts


def _explicit_system(req: Request) -> Values:
    x, v, _, _ = _explicit_particles(req)
    return {"final_position": x.mean(axis=0).tolist(), "final_velocity": v.mean(axis=0).tolist(),
            "final_positions": x.tolist()}


def _explicit_bounce(req: Request) -> Values:
    x, v, apexes, impacts = _explicit_particles(req, bounce=True)
    n = req.params["n_apex"]
    return {"apex_heights": apexes[:n], "impact_times": impacts[:n]}


# -- the hovercraft with one thing wrong ------------------------------------------------------------------

def _hovercraft(req: Request, drag_v: float = -1.0, drag_w: float = -1.0, rotate: bool = True,
                torque_sign: float = 1.0) -> Values:
    p, dt = req.params, req.dt
    m, inertia, kd = p["mass"], p["inertia"], p["kd"]
    x, v = list(map(float, p["x0"])), list(map(float, p["v0"]))
    angle, omega = float(p["angle0"]), float(p["omega0"])
    for k in range(req.steps):
        on = engines_on_at(p["schedule"], k * dt)
        c, s = (math.cos(angle), math.sin(angle)) if rotate else (1.0, 0.0)
        fx = fy = 0.0
        torque = p["applied_torque"]
        for name, r, f in SLIDES_ENGINES:
            if name in on:
                fx += c * f[0] - s * f[1]
                fy += s * f[0] + c * f[1]
                torque += torque_sign * (r[0] * f[1] - r[1] * f[0])
        fx += drag_v * kd * v[0]
        fy += drag_v * kd * v[1]
        torque += drag_w * kd * omega
        v = [v[0] + dt / m * fx, v[1] + dt / m * fy]
        x = [x[0] + dt * v[0], x[1] + dt * v[1]]
        omega += dt / inertia * torque
        angle += dt * omega
    return {"final_position": [x[0], x[1], 0.0], "final_velocity": [v[0], v[1], 0.0], "final_angle": angle,
            "final_angular_velocity": omega}


# -- static models -------------------------------------------------------------------------------------

def _inertia(shape: str, fn: Callable[[dict], list[float]]) -> Callable[[Request], Values]:
    def values(req: Request) -> Values:
        if req.params["shape"] != shape:
            return {}
        return {"inertia_diagonal": fn(req.params)}
    return values


def _cyl_third(p: dict) -> list[float]:
    m, r, h = p["mass"], p["radius"], p["length"]
    return [m * r * r / 4 + m * h * h / 3] * 2 + [m * r * r / 2]


def _cyl_rod_only(p: dict) -> list[float]:
    m, r, h = p["mass"], p["radius"], p["length"]
    return [m * h * h / 12] * 2 + [m * r * r / 2]


def _stopwatch_counting_pauses(req: Request) -> Values:
    events = [ev for ev in req.params["events"] if ev["event"] not in ("pause", "resume")]
    return replay(events)


def _naive_dilation(req: Request) -> Values:
    p = req.params
    t = dil.dilated_interval_naive(p["interval"], p["v"])
    return {"dilated_interval": t, "dilation_excess": t - p["interval"]}


def _times_sqrt(req: Request) -> Values:
    p = req.params
    t = p["interval"] * math.sqrt(1 - (p["v"] / dil.C_M_S) ** 2)
    return {"dilated_interval": t, "dilation_excess": t - p["interval"]}


def _unweighted_com(req: Request) -> Values:
    return {"center_of_mass": np.mean(np.asarray(req.params["positions"], dtype=float), axis=0).tolist()}


def _torque_f_cross_r(req: Request) -> Values:
    p = req.params
    return {"torque": np.sum(np.cross(np.asarray(p["forces"], float), np.asarray(p["application_points"], float)),
                             axis=0).tolist()}


def _momentum_without_mass(req: Request) -> Values:
    p = req.params
    return {"angular_momentum": np.sum(np.cross(np.asarray(p["particle_positions"], float),
                                                np.asarray(p["particle_velocities"], float)), axis=0).tolist()}


MISTAKES: list[Mistake] = [
    Mistake("explicit_euler", "particle_system",
            "your particles match explicit Euler (x moved with the velocity from before the step); the lecture"
            " updates v first and then moves x with the new v", _explicit_system),
    Mistake("explicit_euler", "bouncing_ball",
            "your bounces match explicit Euler (x moved with the velocity from before the step); the lecture"
            " updates v first and then moves x with the new v", _explicit_bounce),
    Mistake("drag_sign", "rigid_body_2d",
            "your motion matches the lecture's hovercraft with the drag force added instead of subtracted:"
            " the drag is F = −k_d·v, it opposes the velocity",
            lambda r: _hovercraft(r, drag_v=+1.0)),
    Mistake("angular_drag_sign", "rigid_body_2d",
            "your rotation matches the lecture's hovercraft with the rotational drag added instead of"
            " subtracted: τ_drag = −k_d·ω", lambda r: _hovercraft(r, drag_w=+1.0)),
    Mistake("drag_signs", "rigid_body_2d",
            "your motion matches the hovercraft with both drags added instead of subtracted: F −= k_d·v and"
            " τ −= k_d·ω", lambda r: _hovercraft(r, drag_v=+1.0, drag_w=+1.0)),
    Mistake("no_drag", "rigid_body_2d", "your motion matches the hovercraft without drag: the slides subtract"
            " k_d·v from the force and k_d·ω from the torque", lambda r: _hovercraft(r, drag_v=0.0, drag_w=0.0)),
    Mistake("local_forces", "rigid_body_2d",
            "your motion matches the hovercraft with the engines' forces left in the local frame: turn each"
            " force into the world frame with R(Ω) before adding it", lambda r: _hovercraft(r, rotate=False)),
    Mistake("torque_sign", "rigid_body_2d",
            "your rotation matches the hovercraft with the torque's sign reversed: τ = (r × f)_z = r_x·f_y − r_y·f_x",
            lambda r: _hovercraft(r, torque_sign=-1.0)),
    Mistake("counts_paused_time", "stopwatch",
            "your StopWatch counts paused time: between pause() and resume() the running time must not"
            " advance (per-frame dt is 0 while paused, and the total excludes pauses)", _stopwatch_counting_pauses),
    Mistake("naive_dilation", "time_dilation",
            "your values match Δt/√(1 − v²/c²) evaluated as written: at v ≪ c, 1 − v²/c² rounds to 1 and"
            " Δt_e − Δt is lost (and near c the subtraction cancels); use s = √((c − v)(c + v))/c and"
            " Δt_e − Δt = Δt·β²/(s(1 + s))", _naive_dilation),
    Mistake("dilation_inverted", "time_dilation",
            "your values match Δt·√(1 − v²/c²): the moving clock's interval seen from the Earth is longer,"
            " divide by the square root", _times_sqrt),
    Mistake("cylinder_third", "inertia",
            "your cylinder uses 1/3·m·l² (a rod about its end); about the centre the slides give"
            " I_xx = I_yy = ¼·m·r² + 1/12·m·l²", _inertia("cylinder", _cyl_third)),
    Mistake("cylinder_rod", "inertia",
            "your cylinder's I_xx = I_yy lacks the ¼·m·r² term: the slides give ¼·m·r² + 1/12·m·l²",
            _inertia("cylinder", _cyl_rod_only)),
    Mistake("sphere_as_shell", "inertia", "your solid sphere uses 2/3·m·r², the spherical shell's moment;"
            " a solid sphere has 2/5·m·r²", _inertia("sphere", lambda p: [2 / 3 * p["mass"] * p["radius"] ** 2] * 3)),
    Mistake("shell_as_sphere", "inertia", "your spherical shell uses 2/5·m·r², the solid sphere's moment;"
            " a thin shell has 2/3·m·r²", _inertia("shell", lambda p: [2 / 5 * p["mass"] * p["radius"] ** 2] * 3)),
    Mistake("disc_as_ring", "inertia", "your disc uses m·r², the ring's moment; a uniform disc has ½·m·r²",
            _inertia("disc", lambda p: [0.0, 0.0, p["mass"] * p["radius"] ** 2])),
    Mistake("ring_as_disc", "inertia", "your ring uses ½·m·r², the disc's moment; a thin ring has m·r²",
            _inertia("ring", lambda p: [0.0, 0.0, p["mass"] * p["radius"] ** 2 / 2])),
    Mistake("rod_about_end", "inertia", "your rod uses 1/3·m·l², the moment about its end; about the centre it"
            " is 1/12·m·l²", _inertia("rod", lambda p: [p["mass"] * p["length"] ** 2 / 3] * 2 + [0.0])),
    Mistake("unweighted_com", "center_of_mass", "your centre of mass is the plain mean of the positions:"
            " weight each position by its mass, c = Σ mᵢcᵢ / Σ mᵢ", _unweighted_com),
    Mistake("torque_f_cross_r", "newton", "your torque is f × r: the slides define τ = r × f (the order"
            " matters, the sign flips)", _torque_f_cross_r),
    Mistake("momentum_without_mass", "newton", "your angular momentum is Σ r × v: it is H = Σ r × m·v",
            _momentum_without_mass),
]


def _close(got: Values, want: Values) -> bool:
    """Every key of ``want`` matches in ``got`` to 1e-9 relative, judged key by key (so a 1e-18 s
    dilation excess is not drowned by a 1 s interval), with an absolute allowance of 1e-12 of the key's
    largest value for round-off near zero."""
    for key, w in want.items():
        try:
            a, b = np.asarray(got[key], dtype=float), np.asarray(w, dtype=float)
        except (KeyError, TypeError, ValueError):
            return False
        if a.shape != b.shape:
            return False
        if not b.size:
            continue
        scale = float(np.max(np.abs(b)))
        if not np.all(np.abs(a - b) <= 1e-9 * np.maximum(np.abs(a), np.abs(b)) + 1e-12 * scale):
            return False
    return True


def predictions(request: Request, correct: Values) -> list[dict[str, Any]]:
    """The mistakes that make a visible difference on this request: [{name, message, values}]."""
    out = []
    for m in MISTAKES:
        if m.model != request.model:
            continue
        try:
            vals = m.values(request)
        except (ValueError, ZeroDivisionError, OverflowError):
            continue
        vals = {k: v for k, v in vals.items() if k in correct}
        if not vals or not all(np.all(np.isfinite(np.asarray(v, dtype=float))) for v in vals.values()):
            continue
        if _close(correct, vals):
            continue  # this mistake gives the right answer here: nothing to see
        out.append({"name": m.name, "message": m.message, "values": vals})
    return out


def match(values: Values, mistakes: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The first mistake whose values the student's match to round-off."""
    for m in mistakes:
        if _close(values, m["values"]):
            return m
    return None
