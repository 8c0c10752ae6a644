"""The torque-free asymmetric rigid body, solved with Jacobi elliptic functions.

Body frame, principal moments I₁, I₂, I₃ (any order on input), Euler's equations
I₁ω̇₁ = (I₂ − I₃)ω₂ω₃ (and cyclic).  With the axes relabelled so that I_a < I_b < I_c and the
rotation about the axis (a or c) that the motion circles, the solution is

    ω_a = A cn(λt + u₀, m),   ω_b = B sn(λt + u₀, m),   ω_c = C dn(λt + u₀, m)

(Landau & Lifshitz §37) when the body circles axis c (H² > 2T I_b); for H² < 2T I_b exchange the
roles of a and c.  With 2T = Σ Iᵢωᵢ² and H² = Σ Iᵢ²ωᵢ² (their combinations H² − 2T·Iᵢ summed term by
term, :func:`excess`):

    A² = (2T I_c − H²) / (I_a (I_c − I_a)),  B² = (2T I_c − H²) / (I_b (I_c − I_b)),
    C² = (H² − 2T I_a) / (I_c (I_c − I_a)),
    λ² = (I_c − I_b)(H² − 2T I_a) / (I_a I_b I_c),  m = (I_b − I_a)(2T I_c − H²) / ((I_c − I_b)(H² − 2T I_a)).

Signs: C keeps the sign of ω_c(0) (dn > 0); A > 0, B > 0, and λ takes the sign that makes the
solution satisfy Euler's equations (checked by substitution, d/du cn = −sn dn, d/du sn = cn dn).
The phase u₀ comes from (cn u₀, sn u₀) = (ω_a(0)/A, ω_b(0)/B): u₀ = F(atan2(sn, cn) | m).

The middle-axis component ω_b changes sign — the body flips — when λt + u₀ crosses a multiple of
2K(m).  Separatrix motion (H² = 2T I_b, m = 1) is rejected.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import ellipj, ellipk, ellipkinc


@dataclass(frozen=True)
class TorqueFreeSolution:
    inertia: NDArray[np.float64]  # as given, kg·m²
    omega0: NDArray[np.float64]  # body frame, rad/s
    order: tuple[int, int, int]  # indices (a, b, c) into the given axes
    amplitudes: NDArray[np.float64]  # (A, B, C) with signs
    lam: float  # rad/s in the elliptic argument
    u0: float
    m: float  # parameter k²

    @property
    def energy(self) -> float:
        """T = ½ Σ Iᵢωᵢ², J."""
        return 0.5 * float(np.sum(self.inertia * self.omega0**2))

    @property
    def momentum(self) -> float:
        """|H| = √(Σ Iᵢ²ωᵢ²), kg·m²/s."""
        return float(np.sqrt(np.sum((self.inertia * self.omega0) ** 2)))

    def omega(self, t_s: ArrayLike) -> NDArray[np.float64]:
        """ω(t) in the body frame, rad/s, shape (k, 3) for k times."""
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        sn, cn, dn, _ = ellipj(self.lam * t + self.u0, self.m)
        a, b, c = self.order
        out = np.empty((len(t), 3))
        out[:, a] = self.amplitudes[0] * cn
        out[:, b] = self.amplitudes[1] * sn
        out[:, c] = self.amplitudes[2] * dn
        return out

    def period(self) -> float:
        """Period of ω(t), s: 4K(m)/|λ|."""
        return 4 * float(ellipk(self.m)) / abs(self.lam)

    def flip_times(self, t_end: float) -> NDArray[np.float64]:
        """Times in (0, t_end] at which the middle-axis component ω_b changes sign (sn = 0), s."""
        K = float(ellipk(self.m))
        u_end = self.lam * t_end + self.u0
        lo, hi = sorted((self.u0, u_end))
        n = np.arange(np.ceil(lo / (2 * K)), np.floor(hi / (2 * K)) + 1)
        t = (2 * K * n - self.u0) / self.lam
        return np.sort(t[(t > 0) & (t <= t_end)])


def excess(inertia: NDArray[np.float64], omega: NDArray[np.float64], i: int) -> float:
    """H² − 2T·Iᵢ = Σⱼ Iⱼωⱼ²(Iⱼ − Iᵢ), kg²·m⁴/s², summed as written: for the smallest Iᵢ every term is
    ≥ 0, for the largest ≤ 0, so neither cancels (the difference of H² and 2T·Iᵢ would, near a steady spin
    about that axis); only the middle axis's mixes signs, as the separatrix makes it."""
    return float(np.sum(inertia * omega * omega * (inertia - inertia[i])))


def solve(inertia: ArrayLike, omega0: ArrayLike) -> TorqueFreeSolution:
    I = np.asarray(inertia, dtype=float)
    w0 = np.asarray(omega0, dtype=float)
    if len(set(I.tolist())) != 3:
        raise ValueError(f"the elliptic solution needs three distinct principal moments, got {I}")
    lo, mid, hi = (int(i) for i in np.argsort(I))
    d = [excess(I, w0, i) for i in range(3)]  # H² − 2T·Iᵢ
    if abs(d[mid]) <= 1e-12 * float(np.sum((I * w0) ** 2)):
        raise ValueError("separatrix motion (H² = 2T·I_middle) has no periodic elliptic solution")
    # circle axis c: the one whose side of the separatrix we are on
    a, b, c = (lo, mid, hi) if d[mid] > 0 else (hi, mid, lo)
    Ia, Ib, Ic = I[a], I[b], I[c]
    ca, cc = -d[c], d[a]  # 2T·I_c − H² and H² − 2T·I_a: sums of terms of one sign, no cancellation
    A = np.sqrt(ca / (Ia * (Ic - Ia)))
    B = np.sqrt(ca / (Ib * (Ic - Ib)))
    C = np.sqrt(cc / (Ic * (Ic - Ia))) * (1.0 if w0[c] >= 0 else -1.0)
    lam = np.sqrt((Ic - Ib) * cc / (Ia * Ib * Ic))
    m = (Ib - Ia) * ca / ((Ic - Ib) * cc)
    # sign of λ from I_a ω̇_a = (I_b − I_c) ω_b ω_c:  −A λ sn dn = (I_b − I_c)/I_a · B C sn dn
    # (the cyclic sign of (a, b, c) relative to (x, y, z) enters through the cross product)
    perm_sign = 1.0 if (a, b, c) in ((0, 1, 2), (1, 2, 0), (2, 0, 1)) else -1.0
    lam = lam * np.sign(-(Ib - Ic) / Ia * B * C / A * perm_sign)
    phi0 = np.arctan2(w0[b] / B, w0[a] / A)
    u0 = float(ellipkinc(phi0, m))
    return TorqueFreeSolution(I, w0, (a, b, c), np.array([A, B, C]), float(lam), u0, float(m))
