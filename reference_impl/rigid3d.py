"""A 3D rigid body for torque-free rotation (needed for the intermediate-axis cases).

Body frame with principal axes: I = diag(I₁, I₂, I₃) (kg·m²), angular velocity ω in the body frame
(rad/s), orientation R (body → world).  Euler's equations:  I α = τ − ω × I ω.

Semi-implicit Euler, as the slides apply it to rotation: ω ← ω + dt I⁻¹(τ − ω × Iω), then
R ← R · exp([ω dt]×) with the new ω.  The exponential (Rodrigues' formula) keeps R orthonormal to
round-off, so no re-orthonormalisation is needed; a tiny drift is removed every 1000 steps anyway.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def skew(w: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def expm_so3(w: NDArray[np.float64]) -> NDArray[np.float64]:
    """exp([w]×) by Rodrigues' formula."""
    th = float(np.linalg.norm(w))
    K = skew(w)
    if th < 1e-8:
        return np.eye(3) + K + 0.5 * K @ K
    return np.eye(3) + (np.sin(th) / th) * K + ((1 - np.cos(th)) / th**2) * K @ K


def quaternion_from_matrix(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """(w, x, y, z) with w ≥ 0."""
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(R).as_quat()
    q = np.array([w, x, y, z])
    return q if q[0] >= 0 else -q


class RigidBody3D:
    def __init__(self, inertia_diag_kg_m2: ArrayLike, omega_body_rad_s: ArrayLike,
                 orientation: ArrayLike | None = None) -> None:
        self.I = np.asarray(inertia_diag_kg_m2, dtype=float).reshape(3)
        if np.any(self.I <= 0):
            raise ValueError(f"principal moments must be positive (kg·m²), got {self.I}")
        self.w = np.asarray(omega_body_rad_s, dtype=float).reshape(3).copy()
        self.R = np.eye(3) if orientation is None else np.asarray(orientation, dtype=float).copy()
        self._steps = 0

    def step(self, dt: float, torque_body_n_m: ArrayLike = (0.0, 0.0, 0.0)) -> None:
        I, w = self.I, self.w
        alpha = (np.asarray(torque_body_n_m, dtype=float) - np.cross(w, I * w)) / I
        self.w = w + dt * alpha
        self.R = self.R @ expm_so3(self.w * dt)
        self._steps += 1
        if self._steps % 1000 == 0:
            u, _, vt = np.linalg.svd(self.R)
            self.R = u @ vt

    def kinetic_energy(self) -> float:
        """T = ½ ωᵀ I ω, J."""
        return 0.5 * float(np.sum(self.I * self.w**2))

    def angular_momentum_world(self) -> NDArray[np.float64]:
        """H = R I ω, kg·m²/s (constant without torque)."""
        return self.R @ (self.I * self.w)
