"""Solid shapes as indicator functions with a midpoint quadrature, for the numerical integrals
m = ∫ρ dV, c = ∫x dm / m and I = ∫ r² dm.  Each shape is centred at the origin with its symmetry
axis along z (cylinder, capsule) or its edges along x, y, z (box); lengths in metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class Shape:
    """Base: a region of space given by :meth:`contains`, bounded by :attr:`half_extents` (m)."""

    def half_extents(self) -> NDArray[np.float64]:
        raise NotImplementedError

    def contains(self, p: NDArray[np.float64]) -> NDArray[np.bool_]:
        raise NotImplementedError

    def quadrature(self, n: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Midpoints of an n×n×n grid over the bounding box that fall inside, and their cell volume (m³)."""
        h = self.half_extents()
        axes = [(np.arange(n) + 0.5) / n * 2 * hi - hi for hi in h]
        g = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        inside = self.contains(g)
        cell = float(np.prod(2 * h / n))
        pts = g[inside]
        return pts, np.full(len(pts), cell)


@dataclass(frozen=True)
class Sphere(Shape):
    radius: float

    def half_extents(self):
        return np.full(3, self.radius)

    def contains(self, p):
        return np.einsum("ij,ij->i", p, p) <= self.radius**2


@dataclass(frozen=True)
class SphericalShell(Shape):
    """A hollow sphere of outer radius ``radius`` and wall ``thickness`` (thin-shell limit as it → 0)."""

    radius: float
    thickness: float

    def half_extents(self):
        return np.full(3, self.radius)

    def contains(self, p):
        r2 = np.einsum("ij,ij->i", p, p)
        return (r2 <= self.radius**2) & (r2 >= (self.radius - self.thickness) ** 2)


@dataclass(frozen=True)
class Cylinder(Shape):
    """Solid cylinder of radius r and length l along z."""

    radius: float
    length: float

    def half_extents(self):
        return np.array([self.radius, self.radius, self.length / 2])

    def contains(self, p):
        return (p[:, 0] ** 2 + p[:, 1] ** 2 <= self.radius**2) & (np.abs(p[:, 2]) <= self.length / 2)


@dataclass(frozen=True)
class Box(Shape):
    """Solid box of edge lengths (a, b, c) along (x, y, z)."""

    size: tuple[float, float, float]

    def half_extents(self):
        return np.asarray(self.size, dtype=float) / 2

    def contains(self, p):
        return np.all(np.abs(p) <= self.half_extents(), axis=1)

    def quadrature(self, n):
        # A box fills its bounding box: the midpoint rule is exact for polynomials of degree 1
        # and O(h²) for r², with no boundary error.
        return super().quadrature(n)


@dataclass(frozen=True)
class Capsule(Shape):
    """Cylinder of radius r and length l (between the cap centres) along z, with hemispherical caps."""

    radius: float
    length: float

    def half_extents(self):
        return np.array([self.radius, self.radius, self.length / 2 + self.radius])

    def contains(self, p):
        z = np.clip(p[:, 2], -self.length / 2, self.length / 2)
        d = p.copy()
        d[:, 2] -= z
        return np.einsum("ij,ij->i", d, d) <= self.radius**2
