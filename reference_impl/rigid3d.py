"""A 3D rigid body for torque-free rotation (needed for the intermediate-axis cases).

Body frame with principal axes: I = diag(I₁, I₂, I₃) (kg·m²), angular velocity ω in the body frame
(rad/s), orientation R (body → world).  Euler's equations:  I α = τ − ω × I ω.

Semi-implicit Euler, as the slides apply it to rotation: ω ← ω + dt I⁻¹(τ − ω × Iω), then
R ← R · exp([ω dt]×) with the new ω.  The exponential (Rodrigues' formula) keeps R orthonormal to
round-off, so no re-orthonormalisation is needed; a tiny drift is removed every 1000 steps anyway.

A run that diverges (at a step far beyond the scene's time scale, ω grows until |ω dt|² overflows) goes
on with non-finite numbers, ω and R become inf or NaN, and is never an exception: the harness then
records "non-finite values" and the hard case "did not survive".
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pbm import mutation


def quaternion_from_matrix(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """(w, x, y, z) with w ≥ 0; all NaN for a non-finite R (a diverged run)."""
    from scipy.spatial.transform import Rotation

    if not np.all(np.isfinite(R)):
        return np.full(4, np.nan)
    x, y, z, w = Rotation.from_matrix(R).as_quat()
    q = np.array([w, x, y, z])
    return q if q[0] >= 0 else -q


def quaternions_from_matrices(Rs: NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`quaternion_from_matrix` of each of the matrices ``Rs`` (k × 3 × 3), in one call (k × 4)."""
    from scipy.spatial.transform import Rotation

    out = np.full((len(Rs), 4), np.nan)
    ok = np.all(np.isfinite(Rs.reshape(len(Rs), -1)), axis=1)
    if ok.any():
        xyzw = Rotation.from_matrix(Rs[ok]).as_quat()
        q = np.column_stack([xyzw[:, 3], xyzw[:, :3]])
        out[ok] = np.where(q[:, :1] >= 0, q, -q)
    return out


class RigidBody3D:
    """ω and R as plain floats in the stepping loop: 3-vectors are too small for numpy to pay off
    (each numpy call costs about a microsecond), so one step is ~40 float operations in Python."""

    def __init__(self, inertia_diag_kg_m2: ArrayLike, omega_body_rad_s: ArrayLike,
                 orientation: ArrayLike | None = None) -> None:
        I = np.asarray(inertia_diag_kg_m2, dtype=float).reshape(3)
        if np.any(I <= 0):
            raise ValueError(f"principal moments must be positive (kg·m²), got {I}")
        self.I = I
        self._w = [float(x) for x in np.asarray(omega_body_rad_s, dtype=float).reshape(3)]
        R = np.eye(3) if orientation is None else np.asarray(orientation, dtype=float)
        self._R = [float(x) for x in R.reshape(9)]
        self._steps = 0
        # the mistake operators' sites (pbm.mutation), read once: the gyroscopic term's coefficient (its
        # operands swapped reverse it), I⁻¹ left out, ω updated in place, R turned on the other side, by the
        # old ω, or by another angle.  Unchanged they are exact: c·(I₃ − I₂) with c = 1.0, x / I₁, dt·1.0.
        I1, I2, I3 = (float(v) for v in I)
        gyro = mutation.coef("euler.gyro_term") * (-1.0 if mutation.variant("euler.gyro") == "swapped" else 1.0)
        self._d = (gyro * (I3 - I2), gyro * (I1 - I3), gyro * (I2 - I1))
        inverse = mutation.variant("euler.inverse")  # None, "dropped", "times"
        divisors = {None: (I1, I2, I3), "dropped": (1.0, 1.0, 1.0), "times": (1 / I1, 1 / I2, 1 / I3)}
        self._div = divisors[inverse] if inverse in divisors else tuple((I1, I2, I3)[int(i)] for i in inverse)
        self._in_place = mutation.variant("euler.update") == "in_place"
        # ω × Iω computed component by component with one mistake (in place, a term's sign), or None
        self._gyro_cross = mutation.cross3("euler.gyro_product") if mutation.variant("euler.gyro_product") else None
        self._world = mutation.variant("orient.product") == "swapped"
        self._old_w = mutation.variant("orient.velocity") == "old"
        self._angle = mutation.coef("orient.angle")
        self._R_in_place = mutation.variant("orient.matrix") == "in_place"
        #: (a mistake operator) the orientation kept as a quaternion stepped q ← q + ½·q ⊗ (0, ω)·dt and never
        #: normalised: what the body reports then (w, x, y, z), None for the slides' turn
        self.q_reported: list[float] | None = [1.0, 0.0, 0.0, 0.0] if (
            mutation.variant("orient.form") == "unnormalised" and orientation is None) else None

    @property
    def w(self) -> NDArray[np.float64]:
        """Angular velocity in the body frame, rad/s."""
        return np.array(self._w)

    @property
    def R(self) -> NDArray[np.float64]:
        """Orientation, body → world."""
        return np.array(self._R).reshape(3, 3)

    def step(self, dt: float, torque_body_n_m: ArrayLike = (0.0, 0.0, 0.0)) -> None:
        d1, d2, d3 = self._d  # I₃ − I₂, I₁ − I₃, I₂ − I₁ (Python floats: an overflow gives inf, silently)
        I1, I2, I3 = self._div
        w1, w2, w3 = old = self._w
        t1, t2, t3 = torque_body_n_m
        # α = I⁻¹(τ − ω × Iω), then ω ← ω + α dt
        if self._gyro_cross is not None:  # (ω × Iω component by component, with one mistake: pbm.mutation)
            g1, g2, g3 = self._gyro_cross(np.array(old), self.I * np.array(old)).tolist()
            w1, w2, w3 = (w1 + dt * (t1 - g1) / I1, w2 + dt * (t2 - g2) / I2, w3 + dt * (t3 - g3) / I3)
        elif self._in_place:
            w1 = w1 + dt * (t1 - d1 * w2 * w3) / I1
            w2 = w2 + dt * (t2 - d2 * w3 * w1) / I2
            w3 = w3 + dt * (t3 - d3 * w1 * w2) / I3
        else:
            w1, w2, w3 = (w1 + dt * (t1 - d1 * w2 * w3) / I1,
                          w2 + dt * (t2 - d2 * w3 * w1) / I2,
                          w3 + dt * (t3 - d3 * w1 * w2) / I3)
        self._w = [w1, w2, w3]
        # R ← R · exp([ω dt]×), Rodrigues: E + a K + b K², K = [ω dt]×
        h = dt * self._angle
        u1, u2, u3 = old if self._old_w else (w1, w2, w3)
        x, y, z = u1 * h, u2 * h, u3 * h
        th2 = x * x + y * y + z * z
        if th2 < 1e-16:
            a, b = 1.0, 0.5
        elif not math.isfinite(th2):  # diverged: |ω dt|² overflowed (sin(inf) would raise)
            a = b = math.nan
        else:
            th = math.sqrt(th2)
            a, b = math.sin(th) / th, (1.0 - math.cos(th)) / th2
        E = (1 - b * (y * y + z * z), -a * z + b * x * y, a * y + b * x * z,
             a * z + b * x * y, 1 - b * (x * x + z * z), -a * x + b * y * z,
             -a * y + b * x * z, a * x + b * y * z, 1 - b * (x * x + y * y))
        r = self._R
        if self._world:  # E·R: the body's ω applied in the world frame
            r, E = E, r
        if self.q_reported is not None:
            qw, qx, qy, qz = self.q_reported
            h = 0.5 * dt
            self.q_reported = [qw - h * (qx * u1 + qy * u2 + qz * u3), qx + h * (qw * u1 + qy * u3 - qz * u2),
                               qy + h * (qw * u2 + qz * u1 - qx * u3), qz + h * (qw * u3 + qx * u2 - qy * u1)]
        if self._R_in_place:  # (the product written into R entry by entry, each row reading its new entries)
            r = list(r)
            for i in range(3):
                for j in range(3):
                    r[3 * i + j] = r[3 * i] * E[j] + r[3 * i + 1] * E[3 + j] + r[3 * i + 2] * E[6 + j]
            self._R = r
        else:
            self._R = [r[3 * i] * E[j] + r[3 * i + 1] * E[3 + j] + r[3 * i + 2] * E[6 + j]
                       for i in range(3) for j in range(3)]
        self._steps += 1
        if self._steps % 1000 == 0 and all(map(math.isfinite, self._R)):
            u, _, vt = np.linalg.svd(self.R)
            self._R = [float(v) for v in (u @ vt).reshape(9)]

    def kinetic_energy(self) -> float:
        """T = ½ ωᵀ I ω, J."""
        return 0.5 * float(np.sum(self.I * self.w**2))

    def angular_momentum_world(self) -> NDArray[np.float64]:
        """H = R I ω, kg·m²/s (constant without torque)."""
        return self.R @ (self.I * self.w)
