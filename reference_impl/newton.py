"""Newton's second law and its rotational counterpart (slides §1.1, §1.5).

f_net = Σ fᵢ (N);  a = f_net / m (m/s²);  G = m v (kg·m/s);  dG/dt = Σ f.
τ = r × f (N·m);  H = Σ rᵢ × mᵢ vᵢ (kg·m²/s);  H = I ω;  Σ τ = I α  →  α = I⁻¹ Σ τ.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pbm import mutation


def net_force(forces_n: ArrayLike) -> NDArray[np.float64]:
    """f_net = Σ fᵢ, N.  ``forces_n`` is (n, 3)."""
    f = np.asarray(forces_n, dtype=float).reshape(-1, 3)
    how = mutation.variant("newton.forces")  # (the sum one force short, or only the last: pbm.mutation)
    if how == "last":
        return f[-1].copy()
    if how == "mean":
        return f.mean(axis=0)
    return (f[:-1] if how == "early" else f).sum(axis=0)


def acceleration(forces_n: ArrayLike, mass_kg: float) -> NDArray[np.float64]:
    """a = f_net / m, m/s²."""
    if not mass_kg > 0:
        raise ValueError(f"mass must be positive (kg), got {mass_kg}")
    if mutation.variant("newton.acceleration") == "times":  # (mistake operators: pbm.mutation)
        return net_force(forces_n) * mass_kg
    return net_force(forces_n) / mass_kg


def linear_momentum(mass_kg: float, velocity_m_s: ArrayLike) -> NDArray[np.float64]:
    """G = m v, kg·m/s."""
    if mutation.variant("newton.linear") == "dropped":
        return np.asarray(velocity_m_s, dtype=float)
    return mass_kg * np.asarray(velocity_m_s, dtype=float)


def torque(r_m: ArrayLike, f_n: ArrayLike) -> NDArray[np.float64]:
    """τ = r × f, N·m (rows of r and f are paired; returns the sum over pairs)."""
    r = np.asarray(r_m, dtype=float).reshape(-1, 3)
    f = np.asarray(f_n, dtype=float).reshape(-1, 3)
    if mutation.variant("newton.torque_origin") == "centroid":  # (mistake operators: pbm.mutation)
        r = r - r.mean(axis=0)
    cross = mutation.cross3("newton.cross")
    terms = cross(f, r) if mutation.variant("newton.torque") == "swapped" else cross(r, f)
    how = mutation.variant("newton.torque_sum")
    if how == "of_sums":
        return np.cross(r.sum(axis=0), f.sum(axis=0))
    return terms[-1].copy() if how == "last" else terms.sum(axis=0)


def angular_momentum(r_m: ArrayLike, masses_kg: ArrayLike, v_m_s: ArrayLike) -> NDArray[np.float64]:
    """H = Σ rᵢ × mᵢ vᵢ, kg·m²/s, about the origin."""
    r = np.asarray(r_m, dtype=float).reshape(-1, 3)
    v = np.asarray(v_m_s, dtype=float).reshape(-1, 3)
    m = np.asarray(masses_kg, dtype=float).reshape(-1)
    if mutation.variant("newton.momentum_origin") == "centre_of_mass":
        r = r - (m[:, None] * r).sum(axis=0) / m.sum()
    if mutation.variant("newton.momentum_mass") == "dropped":
        m = np.ones_like(m)
    cross = mutation.cross3("newton.cross")
    terms = cross(m[:, None] * v, r) if mutation.variant("newton.momentum") == "swapped" else cross(r, m[:, None] * v)
    return terms[-1].copy() if mutation.variant("newton.momentum_sum") == "last" else terms.sum(axis=0)


def angular_acceleration(inertia_kg_m2: ArrayLike, torque_n_m: ArrayLike) -> NDArray[np.float64]:
    """α = I⁻¹ Σ τ, rad/s² (``inertia`` a 3×3 tensor or its diagonal)."""
    i = np.asarray(inertia_kg_m2, dtype=float)
    i = np.diag(i) if i.ndim == 1 else i
    return np.linalg.solve(i, np.asarray(torque_n_m, dtype=float))
