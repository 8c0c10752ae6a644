"""The centre of mass of point masses (slides §1.1): c = Σ mᵢcᵢ / Σ mᵢ.

Truth: exact rational arithmetic on the decimal inputs, rounded once to double; the masses' sum must be a
double (total_mass is an output).
"""

from __future__ import annotations

from decimal import Decimal
from fractions import Fraction
from typing import Any

import numpy as np

from pbm import mutation
from pbm.model import DocExample, Metric, ModelSpec, ParamSpec, Shape, Tolerance, Truth, TruthCheck
from pbm.protocol import Request

from .common import positive, vec_err


def center_of_mass_truth(req: Request) -> Truth:
    """Exact rational arithmetic: c = Σ mᵢxᵢ / Σ mᵢ with Fractions from the decimal inputs."""
    p = req.params
    ms = [Fraction(str(m)) for m in p["masses"]]
    total = sum(ms)
    com = [float(sum(m * Fraction(str(x[i])) for m, x in zip(ms, p["positions"])) / total) for i in range(3)]
    scale = max(abs(float(c)) for pos in p["positions"] for c in pos)
    n = len(ms)
    # a weighted mean Σ wᵢxᵢ in double: each weight carries ≤ (n + 3) roundings, the sum n more, so the error is
    # at most (2n + 3)·u·max|xᵢ| ≤ 8 ε·n·max|xᵢ| (u = ε/2), relative to the positions' own size (a scale of 1 m
    # would let any answer pass for positions of 1e-300 m), plus the subnormal spacing of each term
    bound = 8 * np.finfo(float).eps * n * scale + 4 * n * np.nextafter(0.0, 1.0)
    return Truth(values={"center_of_mass": com, "total_mass": float(total)},
                 tolerances={"com_error": Tolerance.of_rounding(
                                 bound, scale, "a weighted mean in double precision: 8 ε·n·max|xᵢ|, a few ulps of the"
                                               " largest position per term"),
                             "total_mass_rel_error": Tolerance(2 * len(ms) * np.finfo(float).eps,
                                                               "a sum of n doubles: n roundings, and the truth's own",
                                                               ulps=2 * len(ms), scale=1.0)})


def _total_mass_error(i) -> float:
    got, want = float(i.values.get("total_mass", float("nan"))), float(i.truth.values["total_mass"])
    return abs(got - want) / want


class CenterOfMass(ModelSpec):
    name = "center_of_mass"
    title = "Mass and centre of mass (§1.1)"
    lecture = "1.1"
    order = 4
    params = {
        "positions": ParamSpec("m", "positions of the point masses", shape=("n", 3)),
        "masses": positive("kg", "the point masses", shape=("n",)),
    }
    values = {"center_of_mass": Shape((3,), "m", "c = Σ mᵢcᵢ / Σ mᵢ"), "total_mass": Shape((), "kg", "Σ mᵢ")}
    truths = {"center_of_mass": center_of_mass_truth}
    truth_checks = {"center_of_mass": TruthCheck(
        "tests/test_model_specs_static.py::test_center_of_mass_truth_against_numpy",
        "numpy's weighted mean of random point masses")}
    metrics = (
        Metric("com_error", "m", "|c − c_true|",
               lambda i: vec_err(i.values.get("center_of_mass"), i.truth.values["center_of_mass"]),
               value_keys=("center_of_mass",), mode="abs"),
        Metric("total_mass_rel_error", "1", "|m − m_true| / m_true", _total_mass_error, value_keys=("total_mass",),
               mode="rel"),
    )
    primary = None
    engine_note = "not a physics-engine model: the centre of mass is a weighted mean, Σcᵢmᵢ/Σmᵢ"
    # -- mistake operators (pbm.mutation) --
    sites = (
        mutation.choice("com.weights", "the weights", "c = Σ mᵢcᵢ / Σ mᵢ: each position weighted by its mass",
                        ("count", "with every position weighted 1 (the plain mean of the positions)")),
        mutation.choice("com.divide", "the divisor", "c = Σ mᵢcᵢ / Σ mᵢ",
                        ("count", "with Σ mᵢcᵢ divided by the number of masses instead of their total"),
                        ("none", "with Σ mᵢcᵢ not divided by Σ mᵢ (a total, not the centre)"),
                        ("per_component", "with the total Σ mᵢ summed inside the loop over the three coordinates, so"
                                          " counted three times (total_mass = 3·Σ mᵢ, c = Σ mᵢcᵢ / (3·Σ mᵢ)): sum"
                                          " the masses once, outside that loop")),
        mutation.choice("com.sum", "the sum Σ mᵢcᵢ", "c = Σ mᵢcᵢ / Σ mᵢ over every mass",
                        ("last", "with only the last mass's mᵢcᵢ (the sum overwritten instead of added to)")),
    )
    example = DocExample("center_of_mass", None, None)
    doc = """\
### `center_of_mass` (§1.1)

params: `positions` (list of 3-vectors, m), `masses` (kg). values: `center_of_mass` = Σ mᵢcᵢ / Σ mᵢ,
`total_mass` = Σ mᵢ.
"""

    def validate(self, params: dict[str, Any]) -> None:
        n, k = len(params["positions"]), len(params["masses"])
        if n != k or n == 0:
            raise ValueError(f"positions and masses must list the same point masses, at least one"
                             f" (got {n} positions and {k} masses)")
        bad = [i for i, x in enumerate(params["positions"]) if len(x) != 3]
        if bad:
            raise ValueError(f"positions[{bad[0]}] must be a 3-vector (m)")
        total = sum(Fraction(float(m)) for m in params["masses"])
        if total > Fraction(np.finfo(float).max):
            raise ValueError(f"the masses sum to {Decimal(total.numerator) / total.denominator:.4g} kg, beyond the"
                             f" largest double ({np.finfo(float).max:.4g}): total_mass = Σ mᵢ cannot be represented"
                             " (the centre of mass, a weighted mean, could)")


SPEC = CenterOfMass()
