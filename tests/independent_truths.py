"""Independent computations of the torque-free truth for the tests (tests/test_truths_edges.py,
tests/test_truths_everywhere.py): none of the code under test."""

from __future__ import annotations

import math

import mpmath
import numpy as np

from comparisons import elliptic

EPS = float(np.finfo(float).eps)


def mp_elliptic(inertia, omega0, times, digits: int = 40) -> np.ndarray:
    """ω(t) by Landau & Lifshitz §37 written from scratch in mpmath: 2T and H² from the exact inputs, m and its
    phase by mpmath's ellipf, the functions by mpmath's ellipfun (theta series) — none of the code under test
    (its exact excesses, Landen steps, Carlson phase, scipy's AGM).  ``digits`` beyond those H² − 2T·I_mid
    cancels (1 − m must survive in m itself)."""
    w = np.abs(np.asarray(omega0, dtype=float))
    decades = math.log10(w.max()) - math.log10(w[w > 0].min())  # (their ratio can underflow)
    with mpmath.workdps(digits + int(2 * decades)):
        I = [mpmath.mpf(float(x)) for x in inertia]
        w = [mpmath.mpf(float(x)) for x in omega0]
        two_t = sum(I[i] * w[i] ** 2 for i in range(3))
        h2 = sum((I[i] * w[i]) ** 2 for i in range(3))
        lo, mid, hi = sorted(range(3), key=lambda i: I[i])
        a, b, c = (lo, mid, hi) if h2 > two_t * I[mid] else (hi, mid, lo)
        Ia, Ib, Ic = I[a], I[b], I[c]
        A = mpmath.sqrt((two_t * Ic - h2) / (Ia * (Ic - Ia)))
        B = mpmath.sqrt((two_t * Ic - h2) / (Ib * (Ic - Ib)))
        C = mpmath.sqrt((h2 - two_t * Ia) / (Ic * (Ic - Ia))) * (1 if w[c] >= 0 else -1)
        m = (Ib - Ia) * (two_t * Ic - h2) / ((Ic - Ib) * (h2 - two_t * Ia))
        lam = mpmath.sqrt((Ic - Ib) * (h2 - two_t * Ia) / (Ia * Ib * Ic))
        perm = 1 if (a, b, c) in ((0, 1, 2), (1, 2, 0), (2, 0, 1)) else -1
        lam *= mpmath.sign(-(Ib - Ic) / Ia * B * C / A * perm)
        u0 = mpmath.ellipf(mpmath.atan2(w[b] / B, w[a] / A), m)
        out = []
        for t in times:
            u = lam * mpmath.mpf(float(t)) + u0
            row = [0, 0, 0]
            row[a], row[b], row[c] = (A * mpmath.ellipfun("cn", u, m), B * mpmath.ellipfun("sn", u, m),
                                      C * mpmath.ellipfun("dn", u, m))
            out.append([float(x) for x in row])
    return np.array(out)


def evaluation_bound(sol, t: np.ndarray) -> float:
    """How far the double-precision elliptic solution may be from the exact one, rad/s.

    u = λt + u₀ carries ε(|λt| + |u₀|) from its products and sum, its reduction by 2Kn another ε(2|n|K + |u|)
    (K rounded once), and |d(sn, cn, dn)/du| ≤ 1; each Landen level and the base evaluation add a few ε
    (8 ε each, generously); ω is the amplitudes times the functions: ≤ |ω|max times the sum."""
    u = np.abs(sol.lam * t) + abs(sol.u0)
    n = np.round(u / (2 * sol.K)) if math.isfinite(sol.K) else 0 * u
    du = EPS * (2 * u + 2 * np.abs(n) * sol.K)
    return float(np.max(np.abs(sol.amplitudes)) * (du.max() + 8 * EPS * (elliptic.landen_steps(sol.kprime) + 2)))
