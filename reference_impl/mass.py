"""Mass and centre of mass (slides §1.1).

m = ∫ρ dV;  c = Σ cᵢ mᵢ / Σ mᵢ  (discrete);  c = ∫ x ρ dV / ∫ ρ dV  (continuous).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pbm import mutation

from .shapes import Shape


def center_of_mass(positions_m: ArrayLike, masses_kg: ArrayLike) -> NDArray[np.float64]:
    """c = Σ mᵢ xᵢ / Σ mᵢ, m.  ``positions_m`` is (n, d), ``masses_kg`` is (n,), all masses > 0.

    Computed as Σ sᵢxᵢ / Σ sᵢ with sᵢ = mᵢ·2⁻ᵉ, 2ᵉ the power of two just above the largest mass: scaling by a
    power of two is exact, so this is Σ mᵢxᵢ / Σ mᵢ bit for bit wherever that does not overflow, and where it
    would (masses of 1e308) no product or sum of masses does: sᵢ < 1, Σ sᵢ < n, each term at most |xᵢ|."""
    x = np.asarray(positions_m, dtype=float)
    m = np.asarray(masses_kg, dtype=float)
    if x.ndim != 2 or m.shape != (x.shape[0],):
        raise ValueError(f"positions must be (n, d) and masses (n,), got {x.shape} and {m.shape}")
    if np.any(m <= 0):
        raise ValueError("every mass must be positive (kg)")
    w = np.ones_like(m) if mutation.variant("com.weights") == "count" else m  # (mistake operators: pbm.mutation)
    divide = mutation.variant("com.divide")
    if mutation.variant("com.sum") == "last":
        return w[-1] * x[-1] / {None: w.sum(), "count": float(len(m)), "none": 1.0}[divide]
    if divide is None:  # Σ sᵢxᵢ/Σ sᵢ, the masses scaled by a power of two (the docstring)
        s = np.ldexp(w, -int(np.frexp(w.max())[1]))
        return (s[:, None] * x).sum(axis=0) / s.sum()
    if divide == "per_component":  # the total summed inside the loop over the d coordinates: d·Σ mᵢ
        return (w[:, None] * x).sum(axis=0) / (x.shape[1] * w.sum())
    return (w[:, None] * x).sum(axis=0) / {"count": float(len(m)), "none": 1.0}[divide]


def total_mass(masses_kg: ArrayLike, dims: int = 3) -> float:
    """m = Σ mᵢ, kg (``dims``: the coordinates a total summed inside their loop would count it for, the mistake
    operators' ``com.divide``)."""
    total = float(np.sum(masses_kg))
    return dims * total if mutation.variant("com.divide") == "per_component" else total


DensityFn = Callable[[NDArray[np.float64]], NDArray[np.float64]]


def mass_integral(shape: Shape, density: DensityFn | float, n: int = 64) -> float:
    """m = ∫ρ dV over ``shape`` (kg), by the midpoint rule on an n³ grid of its bounding box."""
    pts, w = shape.quadrature(n)
    rho = _density(density, pts)
    return float(np.sum(rho * w))


def center_of_mass_continuous(shape: Shape, density: DensityFn | float, n: int = 64) -> NDArray[np.float64]:
    """c = ∫ x ρ dV / ∫ ρ dV (m), midpoint rule on the shape's n³ grid (error O(h²) inside, O(h) at a
    curved boundary)."""
    pts, w = shape.quadrature(n)
    rho = _density(density, pts) * w
    return (rho[:, None] * pts).sum(axis=0) / rho.sum()


def _density(density: DensityFn | float, pts: NDArray[np.float64]) -> NDArray[np.float64]:
    if callable(density):
        return np.asarray(density(pts), dtype=float)
    return np.full(len(pts), float(density))
