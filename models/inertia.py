"""Moments of inertia (slides §1.5): the principal moments of uniform solids and planar shapes about
their centre of mass, symmetry axis along z; a planar shape (lamina) lies in the x–y plane, so it has
in-plane moments too: I_xx = ∫y² dm, I_yy = ∫x² dm, I_xx + I_yy = I_zz.

Truth: the textbook closed forms, written out here independently of the reference.  Physics engines
compute these too (from a collision shape and a mass), so engines run this model.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pbm import mutation
from pbm.model import DocExample, Metric, ModelSpec, ParamSpec, Shape, Tolerance, Truth, TruthCheck
from pbm.protocol import Request

from .common import arr, positive

SHAPES = ("sphere", "shell", "cylinder", "box", "rod", "capsule", "disc", "ring", "rectangle")

#: shape → the dimension parameters it needs (size: its number of edges)
DIMENSIONS: dict[str, tuple[str, ...]] = {
    "sphere": ("radius",), "shell": ("radius",), "cylinder": ("radius", "length"), "box": ("size",),
    "rod": ("length",), "capsule": ("radius", "length"), "disc": ("radius",), "ring": ("radius",),
    "rectangle": ("size",),
}
SIZE_EDGES = {"box": 3, "rectangle": 2}


def inertia_closed_form(shape: str, m: float, p: dict) -> list[float]:
    """Textbook principal moments, written out independently of reference_impl.inertia."""
    if shape == "sphere":
        return [0.4 * m * p["radius"] ** 2] * 3
    if shape == "shell":
        return [m * p["radius"] ** 2 * 2 / 3] * 3
    if shape == "cylinder":
        r, h = p["radius"], p["length"]
        return [m * (3 * r * r + h * h) / 12] * 2 + [m * r * r / 2]
    if shape == "box":
        a, b, c = p["size"]
        return [m * (b * b + c * c) / 12, m * (a * a + c * c) / 12, m * (a * a + b * b) / 12]
    if shape == "rod":
        return [m * p["length"] ** 2 / 12] * 2 + [0.0]
    if shape == "capsule":
        r, h = p["radius"], p["length"]
        vc, vs = math.pi * r * r * h, 4 / 3 * math.pi * r**3
        mc, ms = m * vc / (vc + vs), m * vs / (vc + vs)
        hemi_cm = h / 2 + 3 * r / 8  # distance of each cap's centre of mass from the capsule centre
        ixx = mc * (3 * r * r + h * h) / 12 + ms * (83 / 320 * r * r + hemi_cm**2)
        return [ixx, ixx, mc * r * r / 2 + ms * 2 * r * r / 5]
    # laminae in the x–y plane: I_xx = ∫y² dm, I_yy = ∫x² dm, I_zz = I_xx + I_yy (perpendicular axes)
    if shape == "disc":
        return [m * p["radius"] ** 2 / 4] * 2 + [m * p["radius"] ** 2 / 2]
    if shape == "ring":
        return [m * p["radius"] ** 2 / 2] * 2 + [m * p["radius"] ** 2]
    if shape == "rectangle":
        a, b = p["size"]
        return [m * b * b / 12, m * a * a / 12, m * (a * a + b * b) / 12]
    raise ValueError(f"no closed form for shape {shape!r}")


def inertia_formula(req: Request) -> Truth:
    """The closed form of the request's shape, evaluated in double precision."""
    p = req.params
    return Truth(values={"inertia_diagonal": inertia_closed_form(p["shape"], p["mass"], p)},
                 tolerances={"inertia_rel_error_max": Tolerance.of_rounding(  # 1e-12: 4504 ulps of 1
                     1e-12, 1.0, "a closed form evaluated in double precision: a few ulps")})


def _rel_error_max(i) -> float:
    try:
        a, b = arr(i.values["inertia_diagonal"]), arr(i.truth.values["inertia_diagonal"])
        return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))
    except (KeyError, TypeError, ValueError):
        return float("nan")


# -- mistake operators: one shape's formula mixed up with another's (pbm.mutation) ------------------------

def _integer(fractions: str) -> tuple[str, str]:
    """The alternative of a formula whose fractions p/q < 1 (``fractions``), written first in integer
    arithmetic, are 0 (C++'s 2/5·m·r²)."""
    first = fractions.split(",")[0].split(" and ")[0]
    num, den = first.split("/")
    return ("integer", f"with {fractions} written as integer divisions (in C++ {first} is 0, and so is every term"
                       f" it multiplies: write {num}.0/{den})")


SITES = (
    mutation.choice("inertia.cylinder", "the cylinder's moments", "I_xx = I_yy = ¼·m·r² + 1/12·m·l², I_zz = ½·m·r²",
                    ("third", "with 1/3·m·l² (a rod about its end) in place of 1/12·m·l²"),
                    ("no_radius", "without the ¼·m·r² of I_xx = I_yy"),
                    ("half", "with ½·m·r² (I_zz, about the symmetry axis) about every axis"),
                    ("r_l_swapped", "with r and l exchanged in I_xx = I_yy (¼·m·l² + 1/12·m·r²)"),
                    _integer("1/4, 1/12 and 1/2")),
    mutation.choice("inertia.sphere", "the solid sphere's moment", "I = 2/5·m·r²",
                    ("shell", "with the spherical shell's 2/3·m·r²"), _integer("2/5")),
    mutation.choice("inertia.shell", "the spherical shell's moment", "I = 2/3·m·r²",
                    ("solid", "with the solid sphere's 2/5·m·r²"), _integer("2/3")),
    mutation.choice("inertia.box", "the box's moments", "I_xx = m(b² + c²)/12, I_yy = m(a² + c²)/12,"
                    " I_zz = m(a² + b²)/12 for edges a, b, c along x, y, z",
                    ("third", "with m(b² + c²)/3 (about an edge) in place of /12"),
                    ("first_edge", "with one of the two edges of each moment left out (I_xx = m·b²/12, I_yy = m·a²/12,"
                                   " I_zz = m·a²/12)"),
                    ("second_edge", "with one of the two edges of each moment left out (I_xx = m·c²/12, I_yy ="
                                    " m·c²/12, I_zz = m·b²/12)")),
    mutation.choice("inertia.rod", "the rod's moment", "I = 1/12·m·l² about its centre",
                    ("end", "with 1/3·m·l², the moment about its end"),
                    ("all_axes", "with 1/12·m·l² about its own axis too (a thin rod has 0 there)"), _integer("1/12")),
    mutation.choice("inertia.capsule", "the capsule's moments", "I_xx = m_c(r²/4 + l²/12) + m_s(2/5·r² + l²/4 +"
                    " 3l·r/8), I_zz = m_c·r²/2 + 2/5·m_s·r² (cylinder and caps, the caps moved by the parallel-axis"
                    " theorem)", ("no_caps", "without the caps (the cylinder's moments with the whole mass)"),
                    ("no_offset", "with the caps' moments about their own centre (no parallel-axis term)"),
                    ("one_cap", "with the caps' volume of one hemisphere, ⅔·π·r³, where the two caps make a sphere,"
                                " 4/3·π·r³ (one of the two caps left out of the mass split m_c : m_s)")),
    mutation.choice("inertia.disc", "the disc's moments", "I_zz = ½·m·r², I_xx = I_yy = ¼·m·r²",
                    ("ring", "with the thin ring's moments (m·r², ½·m·r²)"),
                    ("in_plane_zero", ("with the moments about the axes in its plane 0 (they are I_zz/2: the"
                                      " perpendicular-axis theorem)")), _integer("1/2 and 1/4")),
    mutation.choice("inertia.ring", "the ring's moments", "I_zz = m·r², I_xx = I_yy = ½·m·r²",
                    ("disc", "with the disc's moments (½·m·r², ¼·m·r²)"),
                    ("in_plane_zero", ("with the moments about the axes in its plane 0 (they are I_zz/2: the"
                                      " perpendicular-axis theorem)")), _integer("1/2")),
    mutation.choice("inertia.rectangle", "the rectangle's moments", "I_xx = m·b²/12, I_yy = m·a²/12,"
                    " I_zz = m(a² + b²)/12 for sides a along x, b along y",
                    ("in_plane_zero", "with the moments about the axes in its plane 0 (I_xx = ∫y² dm, I_yy = ∫x² dm)")),
)


def _unsquared(param: str, shape: str):
    """The ``shape``'s length ``param`` in place of its square root: where its formula has r², the program
    wrote r (the other shapes' formulas are a program's other lines: left right)."""
    def change(p: dict) -> dict | None:
        if p["shape"] != shape or param not in p:
            return None
        x = p[param]
        return {**p, param: [math.sqrt(c) for c in x] if isinstance(x, list) else math.sqrt(x)}
    return change


MORE = tuple(mutation.Operator(
    f"unsquared:{shape}:{param}", "inertia", f"your {shape}'s moments match the slides' formula with {written} where"
    f" it has {written}² (the square left out)", f"your {shape}'s moments match the slides' formula with {written}"
    f" where it has {written}² (the square left out)", params=_unsquared(param, shape), family="derived")
    for shape, dims in DIMENSIONS.items() for param in dims
    for written in ({"radius": "r", "length": "l", "size": "each edge"}[param],))


class Inertia(ModelSpec):
    name = "inertia"
    title = "Moments of inertia (§1.5)"
    lecture = "1.5"
    order = 9
    params = {
        "shape": ParamSpec("", "shape (axes: symmetry axis along z)", choices=SHAPES),
        "mass": positive("kg", "mass"),
        "radius": positive("m", "radius (sphere, shell, cylinder, capsule: also of the caps, disc, ring)",
                           required=False),
        "length": positive("m", "length along z (cylinder, rod; capsule: of the cylindrical part)",
                           required=False),
        "size": positive("m", "edge lengths along x, y, z (box) or side lengths along x and y (rectangle)",
                         required=False),
    }
    values = {"inertia_diagonal": Shape((3,), "kg*m^2",
                                        "principal moments (I_xx, I_yy, I_zz); a lamina lies in the x–y plane")}
    truths = {"inertia_formula": inertia_formula}
    truth_checks = {"inertia_formula": TruthCheck(
        "tests/test_model_specs_static.py::test_inertia_truth_against_integration",
        "Gauss–Legendre integration of the mass distribution of each shape")}
    metrics = (
        Metric("inertia_rel_error_max", "1", "max over axes of |I − I_true| / max(I_true)", _rel_error_max,
               value_keys=("inertia_diagonal",), mode="rel_max"),
    )
    primary = None
    engine_note = None  # engines compute a shape's inertia: they run this model
    # -- mistake operators (pbm.mutation) --
    sites = SITES
    more_operators = MORE
    example = DocExample("inertia_cylinder", None, None)
    doc = """\
### `inertia` — moments of inertia (§1.5)

params: `shape`, `mass`, and `radius`, `length` or `size` as the shape needs. Axes: the symmetry axis
along z. Answer the principal moments `inertia_diagonal` = (I_xx, I_yy, I_zz) about the centre of mass:

| shape | I_xx = I_yy | I_zz |
|---|---|---|
| `sphere` (solid) | 2/5 m r² | 2/5 m r² |
| `shell` (thin spherical shell) | 2/3 m r² | 2/3 m r² |
| `cylinder` (solid, length l along z) | ¼ m r² + 1/12 m l² | ½ m r² |
| `box` (edges a, b, c = `size` along x, y, z) | I_xx = m(b² + c²)/12, I_yy = m(a² + c²)/12 | m(a² + b²)/12 |
| `rod` (thin, length l along z) | 1/12 m l² | 0 |
| `capsule` (cylinder of length l plus two hemispherical caps of radius r, uniform density) | m_c(r²/4 + l²/12) + m_s(83/320 r² + (l/2 + 3r/8)²) | m_c r²/2 + 2/5 m_s r² |
| `disc` (a lamina in the x–y plane) | ¼ m r² | ½ m r² |
| `ring` (a thin ring in the x–y plane) | ½ m r² | m r² |
| `rectangle` (a lamina in the x–y plane, sides a along x, b along y = `size`) | I_xx = m b²/12, I_yy = m a²/12 | m(a² + b²)/12 |

For the capsule, m_c and m_s are the masses of the cylinder and of the two caps together, in proportion
to their volumes π r² l and 4/3 π r³. A lamina has all its mass at z = 0, so I_xx = ∫ y² dm and
I_yy = ∫ x² dm, and I_zz = I_xx + I_yy (the perpendicular-axis theorem): the disc is the slides' cylinder
with l = 0, the rectangle the box with c = 0. An engine that models only rotation in the plane still
answers all three: the in-plane moments follow from I_zz and the shape (its adapter says how).
"""

    def validate(self, params: dict[str, Any]) -> None:
        shape = params["shape"]
        missing = [k for k in DIMENSIONS.get(shape, ()) if k not in params]
        if missing:
            raise ValueError(f"a {shape} needs {' and '.join(missing)} (m)")
        edges = SIZE_EDGES.get(shape)
        if edges is not None and len(params["size"]) != edges:
            raise ValueError(f"a {shape}'s size has {edges} edge lengths (m), got {len(params['size'])}")


SPEC = Inertia()
