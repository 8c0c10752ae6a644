"""Moments of inertia (slides §1.5): I = ∫ r² dm, the inertia tensor, and parallel-axis composition.

Closed forms (mass m in kg, lengths in m, results in kg·m², about the centre of mass, axes as in
:mod:`reference_impl.shapes`):

=================  ==============================================  ======================
shape              I_xx = I_yy                                     I_zz
=================  ==============================================  ======================
solid sphere       2/5 m r²                                        2/5 m r²
spherical shell    2/3 m r²                                        2/3 m r²
solid cylinder     1/4 m r² + 1/12 m l²   (the slides)             1/2 m r²
box a×b×c          I_xx = m(b²+c²)/12, I_yy = m(a²+c²)/12          m(a²+b²)/12
thin rod (along z) 1/12 m l²                                       0
capsule            m_c(r²/4 + l²/12) + m_s(2/5 r² + l²/4 + 3lr/8)  m_c r²/2 + 2/5 m_s r²
2D disc            1/4 m r²                                        1/2 m r²
2D ring (thin)     1/2 m r²                                        m r²
2D rectangle a×b   I_xx = m b²/12, I_yy = m a²/12                  m(a² + b²)/12
=================  ==============================================  ======================

For the capsule m_c and m_s are the masses of the cylinder and of the two caps (a sphere) at
uniform density; each cap's centre of mass sits 3r/8 from its flat face.

The laminae (disc, ring, rectangle) lie in the x–y plane, z = 0 for all their mass, so
I_xx = ∫ y² dm, I_yy = ∫ x² dm and I_zz = ∫ (x² + y²) dm = I_xx + I_yy (the perpendicular-axis
theorem): for the round ones I_xx = I_yy = I_zz/2 by symmetry, for the rectangle of sides a along x and
b along y I_xx = m b²/12 and I_yy = m a²/12.  (The slides give solids only; a lamina is the limit
l → 0 of their cylinder, ¼ m r² + 1/12 m l² → ¼ m r², and of the box, c → 0.)
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pbm import mutation

from .shapes import Box, Capsule, Cylinder, Shape, Sphere

# -- closed forms (principal moments, kg·m²) ---------------------------------------------------


def solid_sphere(m: float, r: float) -> NDArray[np.float64]:
    return np.full(3, 2 / 5 * m * r**2)


def spherical_shell(m: float, r: float) -> NDArray[np.float64]:
    return np.full(3, 2 / 3 * m * r**2)


def solid_cylinder(m: float, r: float, length: float) -> NDArray[np.float64]:
    ixx = m * r**2 / 4 + m * length**2 / 12
    return np.array([ixx, ixx, m * r**2 / 2])


def box(m: float, a: float, b: float, c: float) -> NDArray[np.float64]:
    return m / 12 * np.array([b**2 + c**2, a**2 + c**2, a**2 + b**2])


def thin_rod(m: float, length: float) -> NDArray[np.float64]:
    i = m * length**2 / 12
    return np.array([i, i, 0.0])


def capsule_masses(m: float, r: float, length: float, caps: int = 2) -> tuple[float, float]:
    """(cylinder mass, caps mass) of a uniform capsule of total mass m, kg: its two hemispherical caps make
    one sphere (``caps``: how many hemispheres the volume counts)."""
    v_cyl = math.pi * r**2 * length
    v_sph = caps * 2 / 3 * math.pi * r**3
    return m * v_cyl / (v_cyl + v_sph), m * v_sph / (v_cyl + v_sph)


def capsule(m: float, r: float, length: float, caps: int = 2) -> NDArray[np.float64]:
    mc, ms = capsule_masses(m, r, length, caps)
    ixx = mc * (r**2 / 4 + length**2 / 12) + ms * (2 / 5 * r**2 + length**2 / 4 + 3 * length * r / 8)
    return np.array([ixx, ixx, mc * r**2 / 2 + 2 / 5 * ms * r**2])


def disc_2d(m: float, r: float) -> float:
    """I_zz of a uniform disc (about its normal), kg·m²."""
    return m * r**2 / 2


def ring_2d(m: float, r: float) -> float:
    """I_zz of a thin ring (about its normal), kg·m²."""
    return m * r**2


def rectangle_2d(m: float, a: float, b: float) -> float:
    """I_zz of a uniform rectangle a×b (about its normal), kg·m²."""
    return m * (a**2 + b**2) / 12


def disc(m: float, r: float) -> NDArray[np.float64]:
    """Principal moments of a uniform disc in the x–y plane: (¼ m r², ¼ m r², ½ m r²)."""
    return np.array([m * r**2 / 4, m * r**2 / 4, disc_2d(m, r)])


def ring(m: float, r: float) -> NDArray[np.float64]:
    """Principal moments of a thin ring in the x–y plane: (½ m r², ½ m r², m r²)."""
    return np.array([m * r**2 / 2, m * r**2 / 2, ring_2d(m, r)])


def rectangle(m: float, a: float, b: float) -> NDArray[np.float64]:
    """Principal moments of a uniform rectangle, sides a along x and b along y, in the x–y plane:
    (m b²/12, m a²/12, m(a² + b²)/12)."""
    return np.array([m * b**2 / 12, m * a**2 / 12, rectangle_2d(m, a, b)])


def formula(shape: str, mass: float, dims: dict[str, float]) -> NDArray[np.float64]:
    """Principal moments (I_xx, I_yy, I_zz) in kg·m² of a named shape (a lamina lies in the x–y plane)."""
    d = dims
    other = mutation.variant(f"inertia.{shape}")  # another formula (mistake operators: pbm.mutation)
    if other is not None:
        return OTHER_FORMULAS[shape][other](mass, d)
    match shape:
        case "sphere":
            return solid_sphere(mass, d["radius"])
        case "shell":
            return spherical_shell(mass, d["radius"])
        case "cylinder":
            return solid_cylinder(mass, d["radius"], d["length"])
        case "box":
            return box(mass, *d["size"])
        case "rod":
            return thin_rod(mass, d["length"])
        case "capsule":
            return capsule(mass, d["radius"], d["length"])
        case "disc":
            return disc(mass, d["radius"])
        case "ring":
            return ring(mass, d["radius"])
        case "rectangle":
            return rectangle(mass, *d["size"])
    raise ValueError(f"unknown shape {shape!r}")


def _in_plane_zero(moments: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.array([0.0, 0.0, moments[2]])


def _capsule_no_offset(m: float, r: float, length: float) -> NDArray[np.float64]:
    """The caps' moments about their own centre, without the parallel-axis term."""
    mc, ms = capsule_masses(m, r, length)
    ixx = mc * (r**2 / 4 + length**2 / 12) + ms * (2 / 5 * r**2)
    return np.array([ixx, ixx, mc * r**2 / 2 + 2 / 5 * ms * r**2])


#: shape → the formulas a program might use in its place (the mistake operators' ``inertia.<shape>`` sites);
#: "integer": each fraction written first in integer arithmetic, C++'s 2/5·m·r² = 0 (so every moment with a
#: fraction p/q < 1 is 0: the ring's m·r² alone is left)
OTHER_FORMULAS = {
    "cylinder": {"third": lambda m, d: np.array([m * d["radius"] ** 2 / 4 + m * d["length"] ** 2 / 3] * 2
                                                + [m * d["radius"] ** 2 / 2]),
                 "no_radius": lambda m, d: np.array([m * d["length"] ** 2 / 12] * 2 + [m * d["radius"] ** 2 / 2]),
                 "half": lambda m, d: np.full(3, m * d["radius"] ** 2 / 2),
                 "r_l_swapped": lambda m, d: np.array([m * d["length"] ** 2 / 4 + m * d["radius"] ** 2 / 12] * 2
                                                      + [m * d["radius"] ** 2 / 2]),
                 "integer": lambda m, d: np.zeros(3)},
    "sphere": {"shell": lambda m, d: spherical_shell(m, d["radius"]), "integer": lambda m, d: np.zeros(3)},
    "shell": {"solid": lambda m, d: solid_sphere(m, d["radius"]), "integer": lambda m, d: np.zeros(3)},
    "box": {"third": lambda m, d: box(m, *d["size"]) * 4,
            "first_edge": lambda m, d: m / 12 * np.array([d["size"][1] ** 2, d["size"][0] ** 2, d["size"][0] ** 2]),
            "second_edge": lambda m, d: m / 12 * np.array([d["size"][2] ** 2, d["size"][2] ** 2, d["size"][1] ** 2])},
    "rod": {"end": lambda m, d: np.array([m * d["length"] ** 2 / 3] * 2 + [0.0]),
            "all_axes": lambda m, d: np.full(3, m * d["length"] ** 2 / 12), "integer": lambda m, d: np.zeros(3)},
    "capsule": {"no_caps": lambda m, d: solid_cylinder(m, d["radius"], d["length"]),
                "no_offset": lambda m, d: _capsule_no_offset(m, d["radius"], d["length"]),
                "one_cap": lambda m, d: capsule(m, d["radius"], d["length"], caps=1)},
    "disc": {"ring": lambda m, d: ring(m, d["radius"]), "in_plane_zero": lambda m, d: _in_plane_zero(disc(m, d["radius"])),
             "integer": lambda m, d: np.zeros(3)},
    "ring": {"disc": lambda m, d: disc(m, d["radius"]), "in_plane_zero": lambda m, d: _in_plane_zero(ring(m, d["radius"])),
             "integer": lambda m, d: _in_plane_zero(ring(m, d["radius"]))},
    "rectangle": {"in_plane_zero": lambda m, d: _in_plane_zero(rectangle(m, *d["size"]))},
}


# -- numerical I = ∫ r² dm ----------------------------------------------------------------------


def tensor_from_points(points_m: ArrayLike, masses_kg: ArrayLike) -> NDArray[np.float64]:
    """Inertia tensor Σ mᵢ (|rᵢ|² E − rᵢ rᵢᵀ) about the origin, kg·m²."""
    r = np.asarray(points_m, dtype=float)
    m = np.asarray(masses_kg, dtype=float)
    r2 = np.einsum("ij,ij->i", r, r)
    return np.eye(3) * np.sum(m * r2) - np.einsum("i,ij,ik->jk", m, r, r)


def numerical_tensor(shape: Shape, mass: float, n: int = 64) -> NDArray[np.float64]:
    """I = ∫ (r² E − r rᵀ) dm over a solid shape of uniform density and total mass ``mass``.

    Midpoint rule on an n³ grid; the grid's own mass is used for the density, so the result is
    the exact tensor of the voxelised body (error O(1/n) at a curved surface, O(1/n²) for a box).
    """
    pts, w = shape.quadrature(n)
    return tensor_from_points(pts, w * (mass / w.sum()))


def _gauss_legendre(n: int, a: float, b: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    x, w = np.polynomial.legendre.leggauss(n)
    return (b - a) / 2 * x + (a + b) / 2, (b - a) / 2 * w


def numerical_shell_tensor(mass: float, radius: float, n: int = 16) -> NDArray[np.float64]:
    """Thin spherical shell: I = ∫ (r² E − r rᵀ) dm over the surface, Gauss–Legendre in cos θ, uniform in φ.

    Exact (to round-off) once n ≥ 2, since the integrand is a polynomial of degree 2 in cos θ.
    """
    u, wu = _gauss_legendre(n, -1.0, 1.0)
    phi = (np.arange(2 * n) + 0.5) * (2 * np.pi / (2 * n))
    U, P = np.meshgrid(u, phi, indexing="ij")
    s = np.sqrt(1 - U**2)
    pts = radius * np.stack([s * np.cos(P), s * np.sin(P), U], axis=-1).reshape(-1, 3)
    w = (wu[:, None] * np.full_like(P, 2 * np.pi / (2 * n))).reshape(-1)
    return tensor_from_points(pts, w * (mass / w.sum()))


def numerical_rod_tensor(mass: float, length: float, n: int = 16) -> NDArray[np.float64]:
    """Thin rod along z: I = ∫ z² dm, Gauss–Legendre (exact for n ≥ 2)."""
    z, w = _gauss_legendre(n, -length / 2, length / 2)
    pts = np.stack([np.zeros_like(z), np.zeros_like(z), z], axis=-1)
    return tensor_from_points(pts, w * (mass / w.sum()))


def numerical_planar(shape: str, mass: float, dims: dict[str, float], n: int = 64) -> NDArray[np.float64]:
    """(I_xx, I_yy, I_zz) = (∫ y² dm, ∫ x² dm, ∫ (x² + y²) dm) of a lamina in the x–y plane (disc, ring,
    rectangle), by Gauss–Legendre product rules (the ring: n equally spaced points on its circle)."""
    if shape == "rectangle":
        a, b = dims["size"]
        x, wx = _gauss_legendre(n, -a / 2, a / 2)
        y, wy = _gauss_legendre(n, -b / 2, b / 2)
        X, Y = np.meshgrid(x, y, indexing="ij")
        W = np.outer(wx, wy)
    elif shape == "disc":
        rr, wr = _gauss_legendre(n, 0.0, dims["radius"])
        phi = (np.arange(n) + 0.5) * 2 * np.pi / n
        R, P = np.meshgrid(rr, phi, indexing="ij")
        X, Y = R * np.cos(P), R * np.sin(P)
        W = np.outer(wr * rr, np.full(n, 2 * np.pi / n))
    elif shape == "ring":  # a thin ring: every element of mass sits at distance r
        phi = (np.arange(n) + 0.5) * 2 * np.pi / n
        X, Y, W = dims["radius"] * np.cos(phi), dims["radius"] * np.sin(phi), np.full(n, 1.0 / n)
    else:
        raise ValueError(f"unknown planar shape {shape!r}")
    w = W * (mass / W.sum())
    ixx, iyy = float(np.sum(w * Y**2)), float(np.sum(w * X**2))
    return np.array([ixx, iyy, ixx + iyy])


SOLIDS = {
    "sphere": lambda d: Sphere(d["radius"]),
    "cylinder": lambda d: Cylinder(d["radius"], d["length"]),
    "box": lambda d: Box(tuple(d["size"])),
    "capsule": lambda d: Capsule(d["radius"], d["length"]),
}


def numerical(shape: str, mass: float, dims: dict[str, float], n: int = 64) -> NDArray[np.float64]:
    """Principal moments (kg·m²) of a named shape by numerical integration of I = ∫ r² dm."""
    if shape in SOLIDS:
        return np.diag(numerical_tensor(SOLIDS[shape](dims), mass, n)).copy()
    if shape == "shell":
        return np.diag(numerical_shell_tensor(mass, dims["radius"]))
    if shape == "rod":
        return np.diag(numerical_rod_tensor(mass, dims["length"]))
    if shape in ("disc", "ring", "rectangle"):
        return numerical_planar(shape, mass, dims, n)
    raise ValueError(f"unknown shape {shape!r}")


# -- composition --------------------------------------------------------------------------------


def parallel_axis(i_cm: ArrayLike, mass: float, offset_m: ArrayLike) -> NDArray[np.float64]:
    """Tensor about a point displaced by ``offset_m`` from the centre of mass: I + m(|d|²E − d dᵀ)."""
    i = np.asarray(i_cm, dtype=float)
    i = np.diag(i) if i.ndim == 1 else i
    d = np.asarray(offset_m, dtype=float)
    return i + mass * (np.dot(d, d) * np.eye(3) - np.outer(d, d))


def compound(parts: list[tuple[float, ArrayLike, ArrayLike]]) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    """Combine (mass kg, centre m, tensor-or-diagonal about own centre kg·m²) parts.

    Returns (total mass, centre of mass, tensor about the centre of mass).
    """
    m = np.array([p[0] for p in parts], dtype=float)
    c = np.array([p[1] for p in parts], dtype=float)
    com = (m[:, None] * c).sum(axis=0) / m.sum()
    tensor = sum(parallel_axis(p[2], p[0], np.asarray(p[1], dtype=float) - com) for p in parts)
    return float(m.sum()), com, np.asarray(tensor)
