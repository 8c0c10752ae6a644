"""Newton's second law, torque and angular momentum (slides §1.1, §1.5): f_net = Σ fᵢ, a = f_net/m,
G = m v, τ = Σ rᵢ × fᵢ and H = Σ rᵢ × mᵢvᵢ.

Truth: exact rational arithmetic on the decimal inputs, rounded once to double.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import numpy as np

from pbm import mutation
from pbm.model import DocExample, Metric, ModelSpec, ParamSpec, Shape, Tolerance, Truth, TruthCheck
from pbm.protocol import Request

from .common import list_err, positive

VEC3 = (3,)


#: the unit roundoff of a double, 2^-53
U = 2.0**-53


def gamma(n: int) -> float:
    """Higham's γₙ = n·u / (1 − n·u): a computation of n roundings has relative error at most γₙ."""
    return n * U / (1 - n * U)


def newton_truth(req: Request) -> Truth:
    """Exact rational arithmetic for f_net, a, G, τ = Σ r × f and H = Σ r × m v, and the bound a double
    implementation meets (:func:`newton_tolerance`)."""
    p = req.params
    F = lambda x: Fraction(str(x))

    def cross_terms(r, f):
        """The two products of each component of r × f (their difference is the component)."""
        return [(r[1] * f[2], r[2] * f[1]), (r[2] * f[0], r[0] * f[2]), (r[0] * f[1], r[1] * f[0])]

    forces = [[F(c) for c in f] for f in p["forces"]]
    m = F(p["mass"])
    tq_terms = [cross_terms([F(c) for c in r], f) for r, f in zip(p["application_points"], forces)]
    h_terms = [cross_terms([F(c) for c in r], [F(mm) * F(c) for c in v])
               for r, mm, v in zip(p["particle_positions"], p["particle_masses"], p["particle_velocities"])]
    net = [sum(f[i] for f in forces) for i in range(3)]
    tq = [sum(t[i][0] - t[i][1] for t in tq_terms) for i in range(3)]
    H = [sum(t[i][0] - t[i][1] for t in h_terms) for i in range(3)]
    # Σ|terms| of each component, and how many roundings a double implementation makes on the way
    k_f, k_p = len(forces), len(h_terms)
    sizes = ([(sum(abs(f[i]) for f in forces), k_f + 1) for i in range(3)]  # Σ f: the inputs, the k − 1 sums
             + [(sum(abs(f[i]) for f in forces) / m, k_f + 3) for i in range(3)]  # / m: and m, the quotient
             + [(m * abs(F(c)), 3) for c in p["velocity"]]  # m·v: two inputs, one product
             + [(sum(abs(a) + abs(b) for a, b in (t[i] for t in tq_terms)), 2 * k_f + 2) for i in range(3)]
             + [(sum(abs(a) + abs(b) for a, b in (t[i] for t in h_terms)), 2 * k_p + 4) for i in range(3)])
    as_float = lambda xs: [float(x) for x in xs]
    values = {"net_force": as_float(net), "acceleration": as_float([x / m for x in net]),
              "linear_momentum": as_float([m * F(c) for c in p["velocity"]]),
              "torque": as_float(tq), "angular_momentum": as_float(H)}
    # each quantity scored on its own: its three components' sizes (in the order of ``values``)
    return Truth(values=values, tolerances={
        f"{key}_error": newton_tolerance([(float(s), n) for s, n in sizes[3 * i:3 * i + 3]])
        for i, key in enumerate(values)})


def newton_tolerance(sizes: list[tuple[float, int]]) -> Tolerance:
    """max over a quantity's components of 2·(γₙ + u)·Σ|terms| (in its unit: N, m/s², kg·m/s, N·m, kg·m²/s).

    Higham's bound for a sum of products computed in double in any order: |fl(Σ tᵢ) − Σ tᵢ| ≤ γₙ·Σ|tᵢ|,
    n the roundings on the longest path (each input's decimal-to-double conversion, the products, the sums);
    u for the truth's own rounding to double; twice that for an implementation that forms its products
    another way (m·(r × v) against r × (m·v)).
    """
    bound, s, n = max(((2 * (gamma(n) + U) * s, s, n) for s, n in sizes), default=(0.0, 1.0, 0))
    return Tolerance(bound, "sums and cross products in double: 2(γₙ + u)·Σ|terms| per component (Higham's bound,"
                            " any order of summation), the largest over the components",
                     ulps=2 * (gamma(n) + U) / np.finfo(float).eps, scale=max(s, np.finfo(float).tiny))


#: each answer's metric: (output, unit, symbol)
QUANTITIES = (("net_force", "N", "f_net"), ("acceleration", "m/s^2", "a"), ("linear_momentum", "kg*m/s", "G"),
              ("torque", "N*m", "τ"), ("angular_momentum", "kg*m^2/s", "H"))


def _error(key: str):
    return lambda i: list_err(i.values.get(key), i.truth.values[key])


class Newton(ModelSpec):
    name = "newton"
    title = "Newton's second law, torque, momentum (§1.1, §1.5)"
    lecture = "1.1, 1.5"
    order = 5
    params = {
        "mass": positive("kg", "mass of the body"),
        "velocity": ParamSpec("m/s", "velocity of the body"),
        "forces": ParamSpec("N", "forces acting on the body", shape=("forces", 3)),
        "application_points": ParamSpec("m", "points where the forces act, relative to the centre of mass",
                                        shape=("forces", 3)),
        "particle_positions": ParamSpec("m", "positions of particles for H", shape=("particles", 3)),
        "particle_masses": positive("kg", "masses of those particles", shape=("particles",)),
        "particle_velocities": ParamSpec("m/s", "velocities of those particles", shape=("particles", 3)),
    }
    values = {"net_force": Shape(VEC3, "N", "f_net = Σ fᵢ"),
              "acceleration": Shape(VEC3, "m/s^2", "a = f_net / m"),
              "linear_momentum": Shape(VEC3, "kg*m/s", "G = m v"),
              "torque": Shape(VEC3, "N*m", "τ = Σ rᵢ × fᵢ"),
              "angular_momentum": Shape(VEC3, "kg*m^2/s", "H = Σ rᵢ × mᵢ vᵢ (particle_* inputs)")}
    truths = {"newton": newton_truth}
    truth_checks = {"newton": TruthCheck(
        "tests/test_model_specs_static.py::test_newton_truth_against_numpy",
        "numpy's sums and cross products on random forces and particles")}
    metrics = tuple(Metric(f"{key}_error", unit, f"max abs error over the components of {symbol}", _error(key),
                           value_keys=(key,), mode="abs") for key, unit, symbol in QUANTITIES)
    primary = None
    engine_note = "not a physics-engine model: f_net, a, G, τ and H are sums and cross products"
    # -- mistake operators (pbm.mutation) --
    sites = (
        mutation.choice("newton.forces", "the sum of the forces", "f_net = Σ fᵢ over every force",
                        ("early", "with the sum of the forces one force short (the last one left out)"),
                        ("last", "with only the last force (the sum overwritten instead of added to)"),
                        ("mean", "with the mean of the forces (Σ fᵢ / n) in place of their sum")),
        mutation.choice("newton.torque_sum", "the sum of the torques", "τ = Σ rᵢ × fᵢ over every force",
                        ("last", "with only the last force's torque (the sum overwritten instead of added to)"),
                        ("of_sums", "with (Σ rᵢ) × (Σ fᵢ) in place of Σ rᵢ × fᵢ")),
        mutation.choice("newton.momentum_sum", "the sum of the angular momenta", "H = Σ rᵢ × mᵢ·vᵢ over every"
                        " particle", ("last", ("with only the last particle's (the sum overwritten instead of added"
                                              " to)"))),
        mutation.choice("newton.acceleration", "the acceleration", "a = f_net / m",
                        ("times", "with f_net·m in place of f_net / m")),
        mutation.choice("newton.linear", "the linear momentum", "G = m·v", ("dropped", "without the mass (G = v)")),
        mutation.order("newton.torque", "the cross product r × f", "τ = Σ rᵢ × fᵢ (r is where the force acts)"),
        mutation.order("newton.momentum", "the cross product r × m·v", "H = Σ rᵢ × mᵢ·vᵢ"),
        # one cross product, as a program has one function for it: τ's and H's
        mutation.coupled("newton.cross", "the cross products r × f and r × m·v", "a × b = (a_y·b_z − a_z·b_y,"
                         " a_z·b_x − a_x·b_z, a_x·b_y − a_y·b_x), every component from the a given", first="a_x",
                         rest="a_y and a_z", components=("x", "y", "z")),
        mutation.choice("newton.torque_origin", "the moment arms of τ", "τ = Σ rᵢ × fᵢ with rᵢ the application points"
                        " as given (from the centre of mass)", ("centroid", ("with each rᵢ measured from the centre of"
                                                                            " the application points"))),
        mutation.choice("newton.momentum_origin", "the positions of H", "H = Σ rᵢ × mᵢ·vᵢ about the origin",
                        ("centre_of_mass", "with each rᵢ measured from the particles' centre of mass")),
        mutation.choice("newton.momentum_mass", "the masses of H", "H = Σ rᵢ × mᵢ·vᵢ",
                        ("dropped", "without the particles' masses (H = Σ rᵢ × vᵢ)")),
    )
    example = DocExample("newton_second_law", None, None)
    doc = """\
### `newton` — Newton's second law, torque, angular momentum (§1.1, §1.5)

params: `mass`, `velocity`, `forces` (list of 3-vectors), `application_points` (where each force acts,
relative to the centre of mass), `particle_positions`, `particle_masses`, `particle_velocities`.

values: `net_force` = Σ fᵢ, `acceleration` = net_force / mass, `linear_momentum` = mass · velocity,
`torque` = Σ rᵢ × fᵢ (rᵢ = `application_points`), `angular_momentum` = Σ rᵢ × mᵢvᵢ (the particles).
"""

    def validate(self, params: dict[str, Any]) -> None:
        nf, na = len(params["forces"]), len(params["application_points"])
        if nf != na:
            raise ValueError(f"every force needs its application point: {nf} forces, {na} application_points")
        counts = {k: len(params[k]) for k in ("particle_positions", "particle_masses", "particle_velocities")}
        if len(set(counts.values())) != 1:
            raise ValueError("particle_positions, particle_masses and particle_velocities must list the same"
                             f" particles (got {', '.join(f'{v} {k}' for k, v in counts.items())})")


SPEC = Newton()
