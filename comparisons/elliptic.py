"""The torque-free asymmetric rigid body, solved with Jacobi elliptic functions.

Body frame, principal moments I₁, I₂, I₃ (any order on input), Euler's equations
I₁ω̇₁ = (I₂ − I₃)ω₂ω₃ (and cyclic).  With the axes relabelled so that I_a < I_b < I_c and the
rotation about the axis (a or c) that the motion circles, the solution is

    ω_a = A cn(λt + u₀, m),   ω_b = B sn(λt + u₀, m),   ω_c = C dn(λt + u₀, m)

(Landau & Lifshitz §37) when the body circles axis c (H² > 2T I_b); for H² < 2T I_b exchange the
roles of a and c.  With Dᵢ = H² − 2T·Iᵢ = Σⱼ Iⱼωⱼ²(Iⱼ − Iᵢ) (2T = Σ Iᵢωᵢ², H² = Σ Iᵢ²ωᵢ²):

    A² = −D_c / (I_a (I_c − I_a)),  B² = −D_c / (I_b (I_c − I_b)),  C² = D_a / (I_c (I_c − I_a)),
    λ² = (I_c − I_b) D_a / (I_a I_b I_c),  1 − m = (I_c − I_a) D_b / ((I_c − I_b) D_a).

Every parameter is computed from the exact values of the double inputs (Dᵢ as exact rationals, then
square roots and Carlson's R_F at :data:`DPS` digits) and rounded once, so none loses anything to
cancellation: near the middle axis D_b is tiny and 1 − m with it (1 − m ≈ 1e-17 for ω₀ = (1e-8, 4, 1e-8)),
where m itself as a double would keep no digit of 1 − m.  For the same reason the functions are
evaluated from the complementary modulus k′ = √(1 − m), never from m (:func:`jacobi`).

Signs: C keeps the sign of ω_c(0) (dn > 0); A > 0, B > 0, and λ takes the sign that makes the
solution satisfy Euler's equations (checked by substitution, d/du cn = −sn dn, d/du sn = cn dn).
The phase u₀ is F(φ₀ | m) = sn₀·R_F(cn₀², dn₀², 1) with (sn₀, cn₀, dn₀) = (ω_b/B, ω_a/A, ω_c/C) at t = 0
(reflected through 2K where cn₀ < 0): R_F's arguments are squares of the state, free of cancellation.

The middle-axis component ω_b changes sign — the body flips — when λt + u₀ crosses a multiple of 2K(m).
On the separatrix itself (D_b = 0 exactly, m = 1) sn = tanh, cn = dn = sech (A takes ω_a's sign there:
the two halves of the separatrix are separate orbits); a steady spin and a symmetric body are refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import mpmath
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import ellipj

#: decimal digits of the parameters' arithmetic: far beyond a double, so each parameter is rounded once
DPS = 40
#: |λt + u₀| up to which the phase is formed in double (its rounding ε·|u| ≤ 2e-13 of a radian)
PHASE_IN_DOUBLE = 1e3
#: the descending Landen steps stop once k′ reaches this: below it, m = 1 − k′² as a double would lose ε/k′²
#: of 1 − m (at k′ = ½ the base evaluation's parameter is accurate to 4ε)
LANDEN_STOP = 0.5


def landen_steps(kprime: float) -> int:
    """How many descending Landen steps :func:`jacobi` takes from k′ (0 away from the separatrix)."""
    n = 0
    while 0 < kprime < LANDEN_STOP:
        kprime, n = 2 * math.sqrt(kprime) / (1 + kprime), n + 1
    return n


def _reduced(w: NDArray[np.float64], m: float, kprime: float) -> tuple[NDArray, NDArray, NDArray]:
    """sn, cn, dn(w | m) for |w| ≤ K(m), with k′ = √(1 − m) given to full relative precision.

    Where k′ < :data:`LANDEN_STOP`, one descending Landen step (Abramowitz & Stegun 16.12): with
    r = √μ = (1 − k′)/(1 + k′), μ's complementary modulus k′₁ = 2√k′/(1 + k′) and v = w/(1 + r),

        sn = (1 + r) sn(v|μ) / (1 + r sn²),  cn = cn(v|μ) dn(v|μ) / (1 + r sn²),
        dn = ((1 − r) + r cn²(v|μ)) / (1 + r sn²)      (= (1 − r sn²)/(1 + r sn²), written without cancellation),

    with 1 − r = 2k′/(1 + k′): each step takes k′ to about 2√k′, so ten steps reach ½ from k′ = 1e-300.
    """
    if kprime >= LANDEN_STOP:
        sn, cn, dn, _ = ellipj(w, m)
        return sn, cn, dn
    r = (1 - kprime) / (1 + kprime)
    k1 = 2 * math.sqrt(kprime) / (1 + kprime)
    sn, cn, dn = _reduced(w / (1 + r), 1 - k1 * k1, k1)
    den = 1 + r * sn * sn
    return (1 + r) * sn / den, cn * dn / den, (2 * kprime / (1 + kprime) + r * cn * cn) / den


def jacobi(u: ArrayLike, m: float, kprime: float, K: float) -> tuple[NDArray, NDArray, NDArray]:
    """sn, cn, dn(u | m), with k′ = √(1 − m) and the quarter period K(m) given (both to full precision).

    u is reduced to w ∈ [−K, K] by u = 2Kn + w (sn, cn change sign with n, dn does not), then
    :func:`_reduced`.  k′ = 0 is the separatrix: sn = tanh u, cn = dn = sech u."""
    u = np.asarray(u, dtype=float)
    if kprime == 0:
        x = np.exp(-np.abs(u))
        sech = 2 * x / (1 + x * x)
        return np.tanh(u), sech, sech
    n = np.round(u / (2 * K))
    sign = 1.0 - 2.0 * (n % 2)
    sn, cn, dn = _reduced(u - 2 * K * n, m, kprime)
    return sign * sn, sign * cn, dn


@dataclass(frozen=True)
class TorqueFreeSolution:
    inertia: NDArray[np.float64]  # as given, kg·m²
    omega0: NDArray[np.float64]  # body frame, rad/s
    order: tuple[int, int, int]  # indices (a, b, c) into the given axes
    amplitudes: NDArray[np.float64]  # (A, B, C) with signs, rad/s
    lam: float  # rad/s in the elliptic argument
    u0: float
    m: float  # parameter k² (as a double: near 1 it has lost 1 − m, which ``m1`` keeps)
    m1: float  # 1 − m, from the invariants
    kprime: float  # √(1 − m)
    K: float  # quarter period K(m) (inf on the separatrix)
    exact: tuple = ()  # (λ, u₀, K) as mpmath numbers at DPS digits: the phase of a long run (:meth:`phase`)

    @property
    def energy(self) -> float:
        """T = ½ Σ Iᵢωᵢ², J."""
        return 0.5 * float(np.sum(self.inertia * self.omega0**2))

    @property
    def momentum(self) -> float:
        """|H| = √(Σ Iᵢ²ωᵢ²), kg·m²/s."""
        return float(np.sqrt(np.sum((self.inertia * self.omega0) ** 2)))

    def phase(self, t: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(w, n) with λt + u₀ = 2Kn + w, |w| ≤ K: the argument reduced to a quarter period either side.

        In double, λt + u₀ carries ε·|λt| of rounding: beyond |λt| = 1e3 (a spin of 1e60 rad/s for 20 s has
        |λt| ≈ 1e61, and its phase would be noise) it is formed from λ, u₀ and K at DPS + log₁₀|λt| digits."""
        u = self.lam * t + self.u0
        if not np.isfinite(self.K):
            return u, np.zeros_like(u)
        if np.abs(u).max(initial=0.0) <= PHASE_IN_DOUBLE or not self.exact:
            n = np.round(u / (2 * self.K))
            return u - 2 * self.K * n, n
        lam, u0, K = self.exact
        w, n = np.empty_like(t), np.empty_like(t)
        with mpmath.workdps(DPS + int(math.log10(np.abs(u).max()))):
            for i, x in enumerate(t.tolist()):
                ui = lam * mpmath.mpf(x) + u0
                ni = mpmath.nint(ui / (2 * K))
                w[i], n[i] = float(ui - 2 * K * ni), float(ni % 2)  # only n's parity is needed
        return w, n

    def omega(self, t_s: ArrayLike) -> NDArray[np.float64]:
        """ω(t) in the body frame, rad/s, shape (k, 3) for k times."""
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        if self.kprime == 0:
            sn, cn, dn = jacobi(self.lam * t + self.u0, self.m, 0.0, self.K)
        else:
            w, n = self.phase(t)
            sign = 1.0 - 2.0 * (n % 2)
            sn, cn, dn = _reduced(w, self.m, self.kprime)
            sn, cn = sign * sn, sign * cn
        a, b, c = self.order
        out = np.empty((len(t), 3))
        out[:, a] = self.amplitudes[0] * cn
        out[:, b] = self.amplitudes[1] * sn
        out[:, c] = self.amplitudes[2] * dn
        return out

    def omega_at(self, t_s: float) -> NDArray[np.float64]:
        """ω at one time, rad/s (shape (3,)): :meth:`omega` for an ODE solver's many single calls."""
        u = self.lam * t_s + self.u0
        if self.kprime == 0:
            sn, cn, dn = (float(x) for x in jacobi(u, self.m, 0.0, self.K))
        else:
            n = round(u / (2 * self.K))
            sn, cn, dn = _reduced(u - 2 * self.K * n, self.m, self.kprime)
            if n % 2:
                sn, cn = -sn, -cn
        out = np.empty(3)
        a, b, c = self.order
        out[a], out[b], out[c] = self.amplitudes[0] * cn, self.amplitudes[1] * sn, self.amplitudes[2] * dn
        return out

    def period(self) -> float:
        """Period of ω(t), s: 4K(m)/|λ| (inf on the separatrix)."""
        return 4 * self.K / abs(self.lam)

    def _crossings(self, offset: float, t_end: float) -> NDArray[np.float64]:
        """Times in (0, t_end] at which λt + u₀ = offset + 2Kn for an integer n, s."""
        if not np.isfinite(self.K):
            t = np.array([(offset - self.u0) / self.lam]) if offset == 0 else np.array([])
            return t[(t > 0) & (t <= t_end)]
        u_end = self.lam * t_end + self.u0
        lo, hi = sorted((self.u0 - offset, u_end - offset))
        n = np.arange(np.ceil(lo / (2 * self.K)), np.floor(hi / (2 * self.K)) + 1)
        t = (offset + 2 * self.K * n - self.u0) / self.lam
        return np.sort(t[(t > 0) & (t <= t_end)])

    def flip_times(self, t_end: float) -> NDArray[np.float64]:
        """Times in (0, t_end] at which the middle-axis component ω_b changes sign (sn = 0), s."""
        return self._crossings(0.0, t_end)

    def first_passage(self) -> float:
        """The first time > 0 of a closest approach to the middle axis (cn = 0, |sn| = 1, halfway between
        flips; they repeat every 2K/|λ|), s (inf on the separatrix)."""
        if not np.isfinite(self.K):
            return math.inf
        q = (self.u0 - self.K) / (2 * self.K)
        n = math.floor(q) + 1 if self.lam > 0 else math.ceil(q) - 1
        t = (self.K + 2 * self.K * n - self.u0) / self.lam
        return t if t > 0 else t + 2 * self.K / abs(self.lam)


def excesses(inertia: ArrayLike, omega: ArrayLike) -> list[Fraction]:
    """Dᵢ = H² − 2T·Iᵢ = Σⱼ Iⱼωⱼ²(Iⱼ − Iᵢ) for each axis, kg²·m⁴/s², exactly (rationals of the double
    inputs): for the smallest Iᵢ every term is ≥ 0, for the largest ≤ 0; the middle one's mix signs, and
    vanishes on the separatrix."""
    I = [Fraction(float(x)) for x in np.asarray(inertia, dtype=float)]
    w = [Fraction(float(x)) for x in np.asarray(omega, dtype=float)]
    return [sum(I[j] * w[j] * w[j] * (I[j] - I[i]) for j in range(3)) for i in range(3)]


def _mp(x: Fraction) -> mpmath.mpf:
    return mpmath.mpf(x.numerator) / x.denominator


def solve(inertia: ArrayLike, omega0: ArrayLike) -> TorqueFreeSolution:
    I = np.asarray(inertia, dtype=float)
    w0 = np.asarray(omega0, dtype=float)
    if len(set(I.tolist())) != 3:
        raise ValueError(f"the elliptic solution needs three distinct principal moments, got {I}")
    if np.count_nonzero(w0) <= 1:
        raise ValueError("a steady spin about a principal axis: ω is constant (no elliptic motion)")
    lo, mid, hi = (int(i) for i in np.argsort(I))
    d = excesses(I, w0)
    # circle axis c: the one whose side of the separatrix we are on
    a, b, c = (lo, mid, hi) if d[mid] >= 0 else (hi, mid, lo)
    Ia, Ib, Ic = (Fraction(float(I[i])) for i in (a, b, c))
    wa, wb, wc = (Fraction(float(w0[i])) for i in (a, b, c))
    ca, cc = -d[c], d[a]  # 2T·I_c − H² and H² − 2T·I_a: sums of terms of one sign
    with mpmath.workdps(DPS):
        A2, B2, C2 = _mp(ca / (Ia * (Ic - Ia))), _mp(ca / (Ib * (Ic - Ib))), _mp(cc / (Ic * (Ic - Ia)))
        A, B, C = mpmath.sqrt(A2), mpmath.sqrt(B2), mpmath.sqrt(C2)
        m1 = _mp((Ic - Ia) * d[b] / ((Ic - Ib) * cc))
        m = _mp((Ib - Ia) * ca / ((Ic - Ib) * cc))
        lam = mpmath.sqrt(_mp((Ic - Ib) * cc / (Ia * Ib * Ic)))
        K = mpmath.elliprf(0, m1, 1) if m1 > 0 else mpmath.inf
        sn0 = _mp(wb) / B
        cn2, dn2 = _mp(wa * wa) / A2, _mp(wc * wc) / C2
        if m1 == 0 and wa < 0:  # the other half of the separatrix: cn = sech > 0, so A takes ω_a's sign
            A = -A
        w = sn0 * mpmath.elliprf(cn2, dn2, 1)  # F(φ₀ | m) for |φ₀| ≤ π/2
        u0 = w
        if wa < 0 and m1 != 0:  # cn < 0: the phase 2K − w, kept as −w with A and B negated (sn, cn change sign
            A, B, u0 = -A, -B, -w  # by 2K): a phase near 2K would hold w, which may be 1e-12, to ε·2K only
        C = C if wc >= 0 else -C
        # sign of λ from I_a ω̇_a = (I_b − I_c) ω_b ω_c:  −A λ sn dn = (I_b − I_c)/I_a · B C sn dn
        # (the cyclic sign of (a, b, c) relative to (x, y, z) enters through the cross product)
        perm_sign = 1 if (a, b, c) in ((0, 1, 2), (1, 2, 0), (2, 0, 1)) else -1
        if ((Ic - Ib) * perm_sign > 0) != (A * B * C > 0):
            lam = -lam
        out = TorqueFreeSolution(I, w0, (a, b, c), np.array([float(A), float(B), float(C)]), float(lam), float(u0),
                                 float(m), float(m1), float(mpmath.sqrt(m1)), float(K), (lam, u0, K))
    return out
