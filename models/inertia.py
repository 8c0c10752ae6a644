"""Moments of inertia (slides §1.5): the principal moments of uniform solids and planar shapes about
their centre of mass, symmetry axis along z; a planar shape (lamina) lies in the x–y plane, so it has
in-plane moments too: I_xx = ∫y² dm, I_yy = ∫x² dm, I_xx + I_yy = I_zz.

Truth: the textbook closed forms, written out here independently of the reference.  Physics engines
compute these too (from a collision shape and a mass), so engines run this model.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from pbm.model import DocExample, Metric, Mistake, ModelSpec, ParamSpec, Shape, Tolerance, Truth, TruthCheck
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


# -- mistakes: one shape's formula mixed up with another's -----------------------------------------------

def _for_shape(shape: str, fn: Callable[[dict], list[float]]) -> Callable[[Request], dict[str, Any]]:
    """A mistake that only shows on ``shape`` (other shapes: no values, nothing to recognise)."""
    def values(req: Request) -> dict[str, Any]:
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
    mistakes = (
        Mistake("cylinder_third", "your cylinder uses 1/3·m·l² (a rod about its end); about the centre the slides"
                " give I_xx = I_yy = ¼·m·r² + 1/12·m·l²", _for_shape("cylinder", _cyl_third)),
        Mistake("cylinder_rod", "your cylinder's I_xx = I_yy lacks the ¼·m·r² term: the slides give"
                " ¼·m·r² + 1/12·m·l²", _for_shape("cylinder", _cyl_rod_only)),
        Mistake("cylinder_half", "your cylinder uses ½·m·r² about every axis: that is I_zz, about its symmetry"
                " axis; about x and y the slides give I_xx = I_yy = ¼·m·r² + 1/12·m·l²",
                _for_shape("cylinder", lambda p: [p["mass"] * p["radius"] ** 2 / 2] * 3)),
        Mistake("sphere_as_shell", "your solid sphere uses 2/3·m·r², the spherical shell's moment;"
                " a solid sphere has 2/5·m·r²",
                _for_shape("sphere", lambda p: [2 / 3 * p["mass"] * p["radius"] ** 2] * 3)),
        Mistake("shell_as_sphere", "your spherical shell uses 2/5·m·r², the solid sphere's moment;"
                " a thin shell has 2/3·m·r²",
                _for_shape("shell", lambda p: [2 / 5 * p["mass"] * p["radius"] ** 2] * 3)),
        Mistake("disc_as_ring", "your disc uses the ring's moments (m·r² about its axis, ½·m·r² in its plane); a"
                " uniform disc has ½·m·r² and ¼·m·r²",
                _for_shape("disc", lambda p: inertia_closed_form("ring", p["mass"], p))),
        Mistake("ring_as_disc", "your ring uses the disc's moments (½·m·r² about its axis, ¼·m·r² in its plane);"
                " a thin ring has m·r² and ½·m·r²",
                _for_shape("ring", lambda p: inertia_closed_form("disc", p["mass"], p))),
        *(Mistake(f"{shape}_in_plane_zero", f"your {shape}'s moments about the axes in its plane are 0: a lamina"
                  " in the x–y plane has I_xx = ∫y² dm and I_yy = ∫x² dm, which add up to I_zz (the perpendicular"
                  " axes theorem" + (": I_xx = I_yy = I_zz/2 for a disc or a ring)" if shape != "rectangle" else
                                     ": m·b²/12 and m·a²/12 for an a × b rectangle)"),
                  _for_shape(shape, lambda p, shape=shape: [0.0, 0.0, inertia_closed_form(shape, p["mass"], p)[2]]))
          for shape in ("disc", "ring", "rectangle")),
        Mistake("rod_about_end", "your rod uses 1/3·m·l², the moment about its end; about the centre it"
                " is 1/12·m·l²", _for_shape("rod", lambda p: [p["mass"] * p["length"] ** 2 / 3] * 2 + [0.0])),
    )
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
