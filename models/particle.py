"""A point mass under constant gravity (slides §1.2 kinematics, §1.3 semi-implicit Euler).

Truth: the parabola s(t) = s₀ + v₀t + ½gt², v(t) = v₀ + gt.  The lecture's semi-implicit Euler
(v ← v + g·dt, then x ← x + v·dt) is exactly ½|g|·t·dt off it in position and exact in velocity.
"""

from __future__ import annotations

import numpy as np

from comparisons import theory
from pbm import mutation
from pbm.model import (
    DocExample,
    Metric,
    ModelSpec,
    ParamSpec,
    Plot,
    Scheme,
    Shape,
    Signature,
    Tolerance,
    Truth,
    TruthCheck,
)
from pbm.protocol import Request

from .common import (
    EULER_SITES,
    GRAVITY,
    GRAVITY_WRITTEN,
    KINEMATIC_SITES,
    RUN_SITES,
    SAMPLE_TIMES,
    SAMPLES_JUDGED_ONE_BY_ONE,
    START,
    START_WRITTEN,
    arr,
    final_error,
    positive,
    series_error,
)

VEC3 = (3,)


def parabola(x0, v0, g, t) -> tuple[np.ndarray, np.ndarray]:
    """(s(t), v(t)) at the times t (k × 3 each): s₀ + v₀t + ½gt², v₀ + gt (m, m/s)."""
    t = np.asarray(t, dtype=float)[:, None]
    return np.asarray(x0) + np.asarray(v0) * t + 0.5 * np.asarray(g) * t * t, np.asarray(v0) + np.asarray(g) * t


def parabola_truth(req: Request) -> Truth:
    """s(t) = s₀ + v₀t + ½gt², v(t) = v₀ + gt.  Semi-implicit Euler's error is exactly (½ g t dt, 0)."""
    p = req.params
    t = req.sample_times()
    x, v = parabola(p["x0"], p["v0"], p["g"], t)
    g = float(np.linalg.norm(p["g"]))
    T = req.duration
    scale = float(np.abs(x).max() + np.abs(v).max())
    rounding, per = theory.roundoff(req.steps, scale), max(scale, 1.0)  # its allowance: ulps of per
    method = 0.5 * g * T * req.dt * (1 + 1e-9)
    why = "semi-implicit Euler on constant acceleration is exactly ½|g|·t·dt off the parabola"
    # each sample's own bound: ½|g|·t·dt at its time t, and the rounding of the k steps taken so far
    so_far = np.array([theory.roundoff(k, scale) for k in req.sample_steps()])
    return Truth(
        values={"final_position": x[-1].tolist(), "final_velocity": v[-1].tolist()},
        series={"position": x, "velocity": v},
        sample_bounds={"position": 0.5 * g * t * req.dt * (1 + 1e-9) + so_far, "velocity": so_far},
        tolerances={
            "position_error_final": Tolerance.of_rounding(rounding, per, why, method=method),
            "position_error_max": Tolerance.of_rounding(rounding, per, why + "; largest at the final time",
                                                        method=method),
            "velocity_error_final": Tolerance.of_rounding(
                rounding, per, "the velocity update is exact for constant acceleration: rounding only"),
            "v2_relation_error_max": v2_relation_tolerance(req, x, v),
        })


def v2_relation_tolerance(req: Request, x: np.ndarray, v: np.ndarray) -> Tolerance:
    """The bound on max |D| along a trajectory, D = |v|² − |v₀|² − 2g·(x − x₀) (m²/s²): |g|²·T·dt plus rounding.

    D = 0 on the parabola, so the slides' kinematic closed form (§1.2) has D = 0.  Semi-implicit Euler
    (§1.3) has D = −|g|²·t·dt exactly: a step v' = v + g·h, x' = x + v'·h changes |v|² by 2h·g·v + h²|g|²
    and 2g·x by 2h·g·v + 2h²|g|², so D loses h²|g|² per step.  (Explicit Euler: +|g|²·t·dt.)  Rounding:
    the run's allowance δ = 4ε·steps·scale (comparisons.theory) on v and on x moves D by ≤ 2(|v| + |g|)·δ,
    and evaluating D costs a few ulps of |v|² + |g|·|x − x₀|.
    """
    g = np.asarray(req.params["g"], dtype=float)
    G, T = float(np.linalg.norm(g)), req.duration
    scale = float(np.abs(x).max() + np.abs(v).max())
    vmax = float(np.linalg.norm(v, axis=1).max())
    reach = float(np.linalg.norm(x - np.asarray(req.params["x0"], dtype=float), axis=1).max())
    rounding = 2 * (vmax + G) * theory.roundoff(req.steps, scale) + 16 * np.finfo(float).eps * (vmax**2 + G * reach)
    return Tolerance.of_rounding(
        rounding, vmax**2 + G * reach + (vmax + G) * max(scale, 1.0),
        "|v|² − |v₀|² − 2g·(x − x₀) is 0 on the parabola (the slides' kinematic closed form, §1.2) and"
        " exactly −|g|²·t·dt for semi-implicit Euler (§1.3: each step adds h²|g|² − 2h²|g|²),"
        " largest at the final time; plus rounding (2(|v| + |g|) × the run's rounding allowance)",
        method=G * G * T * req.dt * (1 + 1e-9))


def v2_relation_error(i) -> float:
    """max over the samples of |v|² − |v₀|² − 2g·(x − x₀) (the slides' v₂² = v₁² + 2g·(s₂ − s₁), m²/s²),
    along the implementation's own trajectory, from the request's start."""
    p = i.request.params
    x, v = arr(i.trajectory["position"]), arr(i.trajectory["velocity"])
    if x.ndim != 2 or x.shape[1] != 3 or v.shape != x.shape:
        return float("nan")
    g, x0, v0 = arr(p["g"]), arr(p["x0"]), arr(p["v0"])
    d = np.einsum("ij,ij->i", v, v) - v0 @ v0 - 2 * (x - x0) @ g
    return float(np.max(np.abs(d)))


def scheme_predictions(req: Request) -> dict[str, dict[str, np.ndarray]]:
    """Each Euler variant's error dt·e₁ at the sample times: constant acceleration has ȧ = 0, so the
    variational equation gives e₁ = (c_x·g·t, 0) in closed form (theory.leading_error agrees; tested)."""
    t, dt = req.sample_times(), req.dt
    g = np.asarray(req.params["g"], dtype=float)
    return {scheme: {"position": cx * np.outer(t, g) * dt, "velocity": np.zeros((len(t), 3))}
            for scheme, (cx, _cv) in theory.SCHEMES.items()}


class Particle(ModelSpec):
    name = "particle"
    title = "A particle under gravity: kinematics and semi-implicit Euler (§1.2–1.3)"
    lecture = "1.2–1.3"
    order = 6
    time_stepped = True
    params = {
        "x0": ParamSpec("m", "initial position"),
        "v0": ParamSpec("m/s", "initial velocity"),
        "g": ParamSpec("m/s^2", "gravitational acceleration"),
        "mass": positive("kg", "mass of the particle (does not change the motion)"),
    }
    values = {"final_position": Shape(VEC3, "m", "position after the last step"),
              "final_velocity": Shape(VEC3, "m/s", "velocity after the last step")}
    trajectory = {"t": Shape(("k",), "s", "sample times"),
                  "position": Shape(("k", 3), "m", "position at each sample"),
                  "velocity": Shape(("k", 3), "m/s", "velocity at each sample")}
    truths = {"parabola": parabola_truth}
    truth_checks = {"parabola": TruthCheck(
        "tests/test_truths_independent.py::test_parabola_against_exact_rationals_and_an_ode_solution",
        "exact rational arithmetic of s₀ + v₀t + ½gt², and a DOP853 solution of x'' = g")}
    metrics = (
        final_error("position", "m", "x"),
        final_error("velocity", "m/s", "v"),
        series_error("position", "m", "x"),
        series_error("velocity", "m/s", "v", informational=SAMPLES_JUDGED_ONE_BY_ONE),
        Metric("v2_relation_error_max", "m^2/s^2", "max over the samples of | |v|² − |v₀|² − 2g·(x − x₀) |: the"
               " slides' v₂² = v₁² + 2g·(s₂ − s₁) along the implementation's own trajectory", v2_relation_error),
    )
    primary = ("position_error_max", 1e-3)
    plot = Plot("position", "y (m)", index=1, feedback=("position",))
    # the slides compute free fall both ways: stepped in §1.3, in closed form in §1.2 (CKinematicSimulator)
    schemes = (Scheme("semi_implicit_euler", "the slides' semi-implicit Euler (§1.3)"),
               Scheme("kinematic", "the slides' kinematic closed form (§1.2, CKinematicSimulator::doSimulation)",
                      "reference:kinematic"))
    fidelity = (("final_position", "final_velocity"), ("position", "velocity"))
    signature = Signature(("position", "velocity"), scheme_predictions)
    # -- mistake operators (pbm.mutation) --
    sites = EULER_SITES + KINEMATIC_SITES + RUN_SITES
    constants = {**GRAVITY, **START}
    more_operators = (mutation.Operator(
        "gravity_over_mass", "particle", "your answers match the lecture's computation with g divided by the mass: g"
        " is already the acceleration (v ← v + g·dt); the mass does not change the motion",
        "your answers match the lecture's computation with g divided by the mass: g is already the acceleration"
        " (v ← v + g·dt); the mass does not change the motion",
        params=lambda p: None if p["mass"] == 1 else {**p, "g": [c / p["mass"] for c in p["g"]]}, family="derived"),
        mutation.Operator(
            "gravity_times_mass", "particle", "your answers match the lecture's computation with g multiplied by the"
            " mass (the weight m·g used as the acceleration): a = F/m = g; the mass does not change the motion",
            "your answers match the lecture's computation with g multiplied by the mass (the weight m·g used as the"
            " acceleration): a = F/m = g; the mass does not change the motion",
            params=lambda p: None if p["mass"] == 1 else {**p, "g": [c * p["mass"] for c in p["g"]]},
            family="derived"),)
    constants_written = GRAVITY_WRITTEN + START_WRITTEN
    informational = SAMPLE_TIMES
    example = DocExample("free_fall", 1e-3, 3e-3)
    doc = """\
### `particle` — free fall and projectile (§1.2, §1.3)

params: `x0`, `v0` (3-vectors, m, m/s), `g` (3-vector, m/s²), `mass` (kg, does not change the motion).

Each step, the lecture's **semi-implicit Euler** (§1.3): first `v ← v + g·dt`, then `x ← x + v·dt` with
the **new** v. The slides' kinematic closed form at t = k·dt (§1.2, `x0 + t·v0 + ½·t²·g`) is accepted
too. (Updating x with the old v is explicit Euler: the grader recognises it from its error.)

values: `final_position`, `final_velocity` · trajectory: `t`, `position` (k × 3), `velocity` (k × 3).
"""


SPEC = Particle()
