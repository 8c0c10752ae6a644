"""The particle explosion (slides §1.2): n particles leave one point with the slides' random
velocities, each a free fall.

The velocities are inputs the harness draws once from a seed (:meth:`ParticleSystem.derive`), so every
implementation — a student's C++ too — gets the same numbers.  Truth: every particle on its own parabola.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from comparisons import theory
from pbm import mutation
from pbm.model import (
    DocExample,
    Metric,
    ModelSpec,
    ParamSpec,
    Scheme,
    Shape,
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
    START,
    START_WRITTEN,
    arr,
    final_error,
    nonnegative,
)

VEC3 = (3,)


def explosion_velocities(n: int, seed: int, speed_min: float = 1.0, speed_max: float = 2.0,
                         lift_m_s: float = 2.0) -> NDArray[np.float64]:
    """Initial velocities (n, 3), m/s, of the slides' explosion (``CParticle::randomInit``).

    speed ~ U[1, 2), θ, φ ~ U[0, 2π);  v_y = speed·cos φ + 2,  v_x = speed·cos θ·sin φ,
    v_z = speed·sin θ·sin φ.  The slides draw ``rand() % 10000 / 10000`` and use π ≈ 3.141592; we draw
    continuous uniforms from a seeded numpy Generator (PCG64) and use π, so runs are reproducible.
    """
    if n < 1:
        raise ValueError(f"particle count must be >= 1, got {n}")
    rng = np.random.default_rng(seed)
    speed = rng.uniform(speed_min, speed_max, n)
    theta = rng.uniform(0.0, 2 * np.pi, n)
    phi = rng.uniform(0.0, 2 * np.pi, n)
    return np.stack([speed * np.cos(theta) * np.sin(phi),
                     speed * np.cos(phi) + lift_m_s,
                     speed * np.sin(theta) * np.sin(phi)], axis=1)


def explosion_truth(req: Request) -> Truth:
    """Each particle on its own parabola from x₀ with its own initial velocity."""
    p = req.params
    v0 = np.asarray(p["initial_velocities"], dtype=float)
    T = req.duration
    x = np.asarray(p["x0"]) + v0 * T + 0.5 * np.asarray(p["g"]) * T * T
    v = v0 + np.asarray(p["g"]) * T
    g = float(np.linalg.norm(p["g"]))
    scale = float(np.abs(x).max() + np.abs(v).max())
    return Truth(
        values={"final_position": x.mean(axis=0).tolist(), "final_velocity": v.mean(axis=0).tolist(),
                "final_positions": x.tolist()},
        tolerances={"position_error_max_particle": Tolerance.of_rounding(
            theory.roundoff(req.steps, scale), max(scale, 1.0),
            "every particle is a free fall: semi-implicit Euler is ½|g|·t·dt off its parabola",
            method=0.5 * g * T * req.dt * (1 + 1e-9))})


def _lift_twice(params: dict) -> dict | None:
    """The request with the lift added to every initial v_y a second time (a constant term counted twice)."""
    if not params.get("lift"):
        return None
    return {**params, "initial_velocities": [[v[0], v[1] + params["lift"], v[2]] for v in params["initial_velocities"]]}


#: why the cloud's mean is shown and not checked
MEAN_SHOWN = "the cloud's mean position, shown for reading: every particle's own position is the check"


def _worst_particle(i) -> float:
    d = np.linalg.norm(arr(i.values["final_positions"]) - arr(i.truth.values["final_positions"]), axis=1)
    return float(d.max())


class ParticleSystem(ModelSpec):
    name = "particle_system"
    title = "Many particles: the explosion (§1.2)"
    lecture = "1.2"
    order = 7
    time_stepped = True
    params = {
        "n": ParamSpec("1", "number of particles", min=1),
        "seed": ParamSpec("1", "seed of the initial velocities (numpy PCG64)", min=0),
        "x0": ParamSpec("m", "the point every particle starts from"),
        "g": ParamSpec("m/s^2", "gravitational acceleration"),
        "speed_min": nonnegative("m/s", "lower bound of the uniform speed"),
        "speed_max": nonnegative("m/s", "upper bound of the uniform speed"),
        "lift": ParamSpec("m/s", "upward velocity added to every particle (the slides' +2.0)"),
        "initial_velocities": ParamSpec("m/s", "n × 3, drawn by the harness from seed", required=False,
                                        hidden=True),
    }
    values = {"final_position": Shape(VEC3, "m", "mean position of the particles after the last step"),
              "final_velocity": Shape(VEC3, "m/s", "mean velocity after the last step"),
              "final_positions": Shape(("n", 3), "m", "every particle's position after the last step")}
    truths = {"explosion": explosion_truth}
    truth_checks = {"explosion": TruthCheck(
        "tests/test_truths_independent.py::test_explosion_against_exact_rationals",
        "every particle's parabola and the cloud's mean in exact rational arithmetic")}
    metrics = (
        replace(final_error("position", "m", "mean x"), informational=MEAN_SHOWN),
        replace(final_error("velocity", "m/s", "mean v"),
                informational="the cloud's mean velocity, shown for reading: the slides' schemes give each"
                              " particle v₀ + g·t exactly, and every particle's position is the check"),
        Metric("position_error_max_particle", "m", "max over particles of |xᵢ − xᵢ,true|", _worst_particle,
               value_keys=("final_positions",), mode="abs_row"),
    )
    primary = ("position_error_max_particle", 1e-3)
    # the slides' explosion is kinematic (§1.2, CParticle::simulate); stepping each particle (§1.3) is the
    # lecture's too
    schemes = (Scheme("kinematic", "the slides' kinematic closed form (§1.2, CParticle::simulate)"),
               Scheme("semi_implicit_euler", "the slides' semi-implicit Euler (§1.3)", "reference:semi_implicit"))
    fidelity = (("final_positions", "final_position", "final_velocity"), ())
    # -- mistake operators (pbm.mutation) --
    sites = (*EULER_SITES, *KINEMATIC_SITES,
             mutation.choice("system.mean", "the cloud's mean", "the mean position (1/n)·Σ xᵢ and velocity (1/n)·Σ vᵢ",
                             ("sum", "with the particles' positions and velocities summed instead of averaged"),
                             ("n_minus_1", "with the sums divided by n − 1 instead of n")),
             mutation.choice("system.positions", "the particles' positions", "each particle i has its own"
                             " position xᵢ, starting at x₀", ("shared", "with one position list shared by every"
                             " particle (x₀ appended by reference: [x0] * n), so each step moves it by every"
                             " particle's velocity: give each particle its own copy of x₀")),
             mutation.choice("system.velocities", "the particles' velocities", "particle i starts with its own"
                             " initial_velocities[i]", ("first", ("with every particle given the first particle's"
                                                                 " initial velocity"))))
    constants = {**GRAVITY, "x0": START["x0"]}
    more_operators = (mutation.Operator(
        "lift:twice", "particle_system", "your answers match the lecture's computation with the lift added again:"
        " initial_velocities already hold v_y = speed·cos φ + lift (the slides' +2.0): use them as they are",
        "your answers match the lecture's computation with the lift added again: initial_velocities already hold"
        " v_y = speed·cos φ + lift (the slides' +2.0): use them as they are", params=_lift_twice, family="derived"),)
    constants_written = (*GRAVITY_WRITTEN, START_WRITTEN[0])
    example = DocExample("particle_explosion", 1e-3, 2e-3, {"n": 2})
    doc = """\
### `particle_system` — the explosion (§1.2)

params: `x0` (every particle's start), `g`, `initial_velocities` (n × 3, m/s; drawn by the harness from
`seed` with the slides' distribution, so every language gets the same numbers), and `n`, `seed`,
`speed_min`, `speed_max`, `lift` (what they were drawn from; you do not need them).

Each particle follows the slides' closed form at the elapsed time t = k·dt (§1.2, `CParticle::simulate`):
`x = x0 + t·v0 + ½·t²·g`, `v = v0 + t·g`; stepping each particle by semi-implicit Euler (§1.3) is
accepted as the lecture's too. The final time is `steps·dt`.

values: `final_position` and `final_velocity` (the means over the particles), `final_positions` (n × 3,
in the order of `initial_velocities`).
"""

    def validate(self, params: dict) -> None:
        if params["speed_max"] < params["speed_min"]:
            raise ValueError(f"speed_max ({params['speed_max']:g} m/s) must be ≥ speed_min"
                             f" ({params['speed_min']:g} m/s)")

    def derive(self, params: dict) -> dict:
        out = dict(params)
        if "initial_velocities" not in out:
            out["initial_velocities"] = explosion_velocities(
                out["n"], out["seed"], out["speed_min"], out["speed_max"], out["lift"]).tolist()
        return out

    def footprint(self, params: dict, samples: int) -> int:
        """n × 3 velocities and positions, as numpy arrays and as lists of Python floats in the request, the
        result, the truth and the record: 1 kB per particle (measured: `pbm run particle_explosion` peaks
        0.97 kB per particle higher at n = 2e5 than at n = 1e3)."""
        return super().footprint(params, samples) + 1000 * int(params["n"])

    def sizes(self, request: Request) -> dict[str, int]:
        return {**super().sizes(request), "n": len(request.params["initial_velocities"])}


SPEC = ParticleSystem()
