"""The torque-free body's truths (:mod:`models.rigid_body_3d`): ω(t), the flips, and the tolerances of the
lecture's scheme (explicit Euler on ω, §1.5) with how long its first-order error theory holds.

ω(t) is the Jacobi-elliptic solution (:mod:`comparisons.elliptic`, its parameters from the exact invariants,
so it holds up to the separatrix) wherever there is one: three distinct moments and not a steady spin
(:func:`elliptic_why_not`); elsewhere the ODE by DOP853 at rtol 1e-12 (:class:`OdeMotion`: a symmetric body
precesses, a steady spin stays).  The tolerances come from e₁, the first-order error carried along that
exact motion (:func:`comparisons.theory.leading_error`).

Where first-order theory stops
==============================

Near the middle axis the motion is decided by D_b = H² − 2T·I_b = Σⱼ Iⱼ(Iⱼ − I_b)ωⱼ²: each pass by the axis
lasts about ln(1/|D_b|)/|λ|, so a scheme whose D_b is off by a fraction x of it passes ln(1 + x)/|λ| early or
late, and a first-order error theory (linear in x) holds while x is small — ln(1 + x) is within the ×1.25
remainder allowance of x for |x| ≤ 0.371 (:data:`D_B_FRACTION`).  Two things move the lecture scheme's D_b:

- its first-order error: since D_b is conserved, d/dt(∇D_b·e₁) = ∇D_b·(−½ω̈) = Σⱼ Iⱼ(Iⱼ − I_b)ω̇ⱼ², so
  δD_b(t) = dt·∫₀ᵗ Σⱼ Iⱼ(Iⱼ − I_b)ω̇ⱼ² (the sum of the exact per-step change dt²·Σⱼ Iⱼ(Iⱼ − I_b)fⱼ²);
- rounding: each step rounds ωⱼ by a few ulps, moving D_b by up to 4 ε·Σⱼ Iⱼ|Iⱼ − I_b|ωⱼ² (the harness's
  4 ε per step, :func:`comparisons.theory.roundoff`), (4 ε/dt)·∫₀ᵗ Σⱼ Iⱼ|Iⱼ − I_b|ωⱼ² in all.  Near the axis
  the sum is small; during a flip it is of the order of H²: so within 1e-5 or so of the middle axis, double
  precision itself cannot carry D_b through one flip (ω₀ = (1e-8, 4, 1e-8): D_b = 2.4e-18 kg²m⁴/s², the
  rounding of one flip about 1e-12).

Both are evaluated at each closest approach to the axis (:meth:`comparisons.elliptic.TorqueFreeSolution.
first_passage`).  At the first where they exceed |D_b|/3 the scheme's later motion is not predicted to first
order: the truth judges ω, the flips and the energy up to halfway between the flip before that pass and
the pass (``judged_until``, where the paths of D_b and D_b(1 + x) have not yet parted) and says so.  Before
it, the first pass's own time is set by ω₀ alone, which every implementation is given exactly.
"""

from __future__ import annotations

import math
from decimal import Decimal
from fractions import Fraction
from typing import Any

import mpmath
from scipy.optimize import brentq
import numpy as np

from comparisons import elliptic, theory
from pbm.model import JUDGED_UNTIL, Tolerance, Truth
from pbm.protocol import Request

from .common import first_order_sample_bounds, first_order_tolerance, norms, params_key

#: the first-order theory holds while the scheme's drift of D_b stays within this fraction x of it (above): the
#: largest x with |ln(1 − x)| ≤ 1.25·x (:data:`comparisons.theory.REMAINDER_ALLOWANCE`), 0.3714; for x > 0,
#: ln(1 + x) stays within it up to 0.539
D_B_FRACTION = float(brentq(lambda x: -math.log1p(-x) - theory.REMAINDER_ALLOWANCE * x, 1e-3, 0.99, xtol=1e-12))
#: quadrature points per period of ω² (the integrals along the exact motion)
PER_PERIOD = 4096


def euler_rhs(inertia: Any):
    """Torque-free Euler equations ω̇ = I⁻¹(−ω × Iω) in the body frame (rad/s²)."""
    I = np.asarray(inertia, dtype=float)

    def f(_t, w):
        return np.array([(I[1] - I[2]) * w[1] * w[2] / I[0], (I[2] - I[0]) * w[2] * w[0] / I[1],
                         (I[0] - I[1]) * w[0] * w[1] / I[2]])

    return f


def euler_jacobian(inertia: Any):
    """∂ω̇/∂ω of :func:`euler_rhs` (1/s): ω̇ᵢ = kᵢω_jω_k with kᵢ = (I_j − I_k)/Iᵢ, (i, j, k) cyclic."""
    I = np.asarray(inertia, dtype=float)
    k = (I[[1, 2, 0]] - I[[2, 0, 1]]) / I

    def jac(_t, w):
        return np.array([[0.0, k[0] * w[2], k[0] * w[1]], [k[1] * w[2], 0.0, k[1] * w[0]],
                         [k[2] * w[1], k[2] * w[0], 0.0]])

    return jac


def euler_rates(inertia: np.ndarray, w: np.ndarray) -> np.ndarray:
    """ω̇ for the rows of ``w`` (k × 3), rad/s²."""
    I = inertia
    return np.column_stack([(I[1] - I[2]) * w[:, 1] * w[:, 2] / I[0], (I[2] - I[0]) * w[:, 2] * w[:, 0] / I[1],
                            (I[0] - I[1]) * w[:, 0] * w[:, 1] / I[2]])


def elliptic_why_not(inertia: Any, omega0: Any) -> str | None:
    """None where :func:`comparisons.elliptic.solve` applies to (I, ω₀), else why not: it needs three
    distinct moments and a motion (not a steady spin).  Its parameters come from the exact invariants and its
    functions from the complementary modulus, so nothing near the separatrix or a near-symmetric body is lost
    to cancellation."""
    I, w = np.asarray(inertia, dtype=float), np.asarray(omega0, dtype=float)
    if len(set(I.tolist())) != 3:
        return "two principal moments are equal (a symmetric body precesses: no Jacobi-elliptic solution)"
    if np.count_nonzero(w) <= 1:
        return "a steady spin about a principal axis (the elliptic amplitudes are 0)"
    return None


class OdeMotion:
    """Torque-free ω(t) by DOP853 at rtol 1e-12, with the interface of the elliptic solution: ``omega(t)``,
    ``energy``, ``momentum``, ``flip_times(T)`` (the strict sign changes of the middle component, located
    on the dense solution by brentq).  Used where there is no elliptic solution: a symmetric body or a steady
    spin, neither near a separatrix.

    Euler's equations are homogeneous quadratic, ω̇ = Q(ω), so ω(t) = s·u(s·t) with s = |ω₀| and u the
    solution from the unit vector ω₀/s: the solver works on numbers of order one (atol 1e-15) whatever
    the spin (a tiny ω₀ otherwise makes every error estimate 0/0)."""

    def __init__(self, inertia: Any, omega0: Any, t_end: float) -> None:
        from scipy.integrate import solve_ivp

        I, w0 = np.asarray(inertia, dtype=float), np.asarray(omega0, dtype=float)
        self._s = float(np.linalg.norm(w0))
        sol = solve_ivp(euler_rhs(I), (0.0, self._s * t_end), w0 / self._s, method="DOP853", rtol=1e-12,
                        atol=1e-15, dense_output=True)
        if not sol.success:
            raise ValueError(f"the torque-free ODE failed: {sol.message}")
        self._sol = sol.sol
        self.omega0 = w0
        self.energy = 0.5 * float(np.sum(I * w0**2))
        self.momentum = float(np.linalg.norm(I * w0))
        mid = int(np.argsort(I)[1])
        grid = np.unique(np.concatenate([sol.t, 0.5 * (sol.t[1:] + sol.t[:-1])]))
        ub = self._sol(grid)[mid]
        self._flips = np.array([brentq(lambda x: self._sol(x)[mid], grid[i], grid[i + 1], xtol=1e-15)
                                for i in np.nonzero(ub[:-1] * ub[1:] < 0)[0]]) / self._s

    def omega(self, t_s: Any) -> np.ndarray:
        return self._s * self._sol(self._s * np.atleast_1d(np.asarray(t_s, dtype=float))).T

    def omega_at(self, t_s: float) -> np.ndarray:
        return self._s * self._sol(self._s * t_s)

    def flip_times(self, t_end: float) -> np.ndarray:
        return self._flips[(self._flips > 0) & (self._flips <= t_end)]



def motion(req: Request, general: bool = False):
    """The exact motion of the request: the elliptic solution, or (``general``) :class:`OdeMotion`."""
    I, w0 = req.params["inertia_diagonal"], req.params["omega0"]
    return OdeMotion(I, w0, req.duration) if general else elliptic.solve(I, w0)


def _period(sol) -> float:
    """The period of ω², 2K/|λ| (inf for a motion without one)."""
    K = getattr(sol, "K", math.inf)
    return 2 * K / abs(sol.lam) if math.isfinite(K) else math.inf


def orbit(sol, inertia: np.ndarray, t_end: float) -> tuple[np.ndarray, np.ndarray]:
    """(ω, ω̇) on :data:`PER_PERIOD` points of one period of ω² (or of the run, if shorter): every value the
    squares of ω and ω̇ take over the run, for their maxima."""
    period = _period(sol)
    n = PER_PERIOD if period < t_end else max(PER_PERIOD, int(t_end / 1e-3))
    w = sol.omega(np.linspace(0.0, min(period, t_end), n + 1))
    return w, euler_rates(inertia, w)


def _scales(sol, inertia: np.ndarray) -> tuple[float, float]:
    """(S, I_max): |ω₀|'s largest component and the largest moment.  Euler's equations depend on the moments'
    ratios only and are homogeneous in ω (ω̇ = S²·f(ω/S)): the integrals below work on ω/S and I/I_max, of order
    one, and their callers put the scales back — sums like Σ I(I − I_b)ω̇² overflow for a box of 1e27 m
    spinning at 1e42 rad/s, the ratios they are compared in do not."""
    return float(np.max(np.abs(sol.omega0))), float(np.max(inertia))


def _integral(sol, inertia: np.ndarray, fn, times: np.ndarray, t_end: float) -> np.ndarray:
    """∫₀ᵗ fn(ω/S, ω̇/S²) ds (s) along the exact motion at each t of ``times`` (:func:`_scales`), for fn of the
    squares of ω and ω̇ (rows): those repeat every half period 2K/|λ| of the elliptic solution, so one period is
    integrated (trapezoid on :data:`PER_PERIOD` points) and repeated; a run shorter than that, or a motion
    without a period, on its own grid."""
    period = _period(sol)
    span = min(period, t_end)
    s = np.linspace(0.0, span, PER_PERIOD + 1)
    w = sol.omega(s) / _scales(sol, inertia)[0]
    g = fn(w, euler_rates(inertia, w))
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (g[1:] + g[:-1]) * np.diff(s))])
    if span >= t_end:
        return np.interp(times, s, cum)
    n = np.floor(times / period)
    return n * cum[-1] + np.interp(times - n * period, s, cum)


def energy_rate(inertia: np.ndarray):
    """ω̇ᵀIω̇/(Σ Iω₀²) of each row, 1/s², on ω/S (:func:`_scales`; the lecture scheme gains ½dt·ω̇ᵀIω̇ of
    energy per second to first order, relative: S²·dt times this per second)."""
    I = np.asarray(inertia, dtype=float)

    def rate(w, wd):
        return np.sum(I / I.max() * wd * wd, axis=1)

    return rate


def _relative_energy_rate(sol, inertia: np.ndarray, values: np.ndarray) -> np.ndarray:
    """(S²/2T)·(the scaled rate ∫ or max of ω̇ᵀÎω̇): the relative energy gain per unit dt."""
    I = np.asarray(inertia, dtype=float)
    S, imax = _scales(sol, I)
    two_t_scaled = float(np.sum(I / imax * (sol.omega0 / S) ** 2))
    return S * S * values / two_t_scaled


def first_order_energy_gain(sol, inertia: np.ndarray, t: np.ndarray, dt: float) -> np.ndarray:
    """The lecture scheme's relative energy gain at each t to first order, (dt/2T)·∫₀ᵗ ω̇ᵀIω̇: explicit Euler
    adds exactly ½dt²·fᵀIf each step (ωᵀI f = 0)."""
    return dt * _relative_energy_rate(sol, inertia, _integral(sol, inertia, energy_rate(inertia), t, float(t[-1])))


def judged_until(sol, inertia: np.ndarray, dt: float, t_end: float) -> tuple[float, str | None]:
    """(t*, why): the time up to which the lecture scheme's motion at ``dt`` is predicted to first order
    (the module docstring), and why not beyond it; (t_end, None) where it is to the end.

    The passes come every P = 2K/|λ| from the first, t₁, and the integrands repeat with P, so at the j-th pass
    the drift is dt·|G(t₁) + j·G(P)| and the rounding R(t₁) + j·R(P): convex in j, so the first pass beyond
    |D_b|/3 is found by bisection, however many passes the run makes."""
    t1 = sol.first_passage() if hasattr(sol, "first_passage") else math.inf
    if t1 > t_end:
        return t_end, None
    I = np.asarray(inertia, dtype=float)
    b = int(np.argsort(I)[1])
    S, imax = _scales(sol, I)
    wgt = I / imax * ((I - I[b]) / imax)
    period = _period(sol)
    d_b = elliptic.excesses(I, sol.omega0)[b]
    d_b_scaled = abs(float(d_b / (Fraction(imax) ** 2 * Fraction(S) ** 2)))  # D_b/(I_max·S)², exactly
    at = np.array([t1, period])
    # D_b's drift and rounding relative to D_b (on ω/S and I/I_max: the drift carries ω̇² ∝ S⁴, the rest S²)
    g1, gp = dt * S * S * _integral(sol, I, lambda w, wd: wd * wd @ wgt, at, t1 + period) / d_b_scaled
    r1, rp = 4 * np.finfo(float).eps / dt * _integral(sol, I, lambda w, wd: w * w @ np.abs(wgt), at,
                                                      t1 + period) / d_b_scaled

    def moved(j: int) -> float:  # the scheme's drift of D_b at the j-th pass, a fraction of D_b
        return abs(g1 + j * gp) + r1 + j * rp

    n = int((t_end - t1) // period)  # passes j = 0 … n
    if moved(n) <= D_B_FRACTION and moved(0) <= D_B_FRACTION:
        return t_end, None
    lo, hi = -1, n  # moved(lo) ≤ the limit < moved(hi), the sublevel set of a convex function being an interval
    if moved(0) > D_B_FRACTION:
        hi = 0
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if moved(mid) <= D_B_FRACTION else (lo, mid)
    t_pass = t1 + hi * period
    t_star = max(0.0, float(t_pass - 0.5 * sol.K / abs(sol.lam)))  # a first pass this early: from the start
    drift, rounding = abs(g1 + hi * gp), r1 + hi * rp
    cause = "rounding" if rounding > drift else "its first-order error"
    why = (f"at its pass by the middle axis at {t_pass:.6g} s the lecture scheme at dt = {dt:g} s has moved"
           f" H² − 2T·I_mid = {Decimal(d_b.numerator) / d_b.denominator:.3g} kg²·m⁴/s² by up to {drift + rounding:.2g}"
           f" of its value (mostly {cause}), more than {D_B_FRACTION:.2g}: its later motion is not predicted to"
           f" first order, so ω, the flips and the energy are judged up to {t_star:.6g} s")
    return t_star, why


_ALONG: dict[tuple, tuple] = {}


def _periods(sol, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n, s) with t = nP + s, 0 ≤ s < P = 4K/|λ| the period of ω: from the solution's phase (reduced in
    extended precision where a run spans many periods, :meth:`comparisons.elliptic.TorqueFreeSolution.phase`)."""
    period = 4 * sol.K / abs(sol.lam)
    if float(np.max(t)) / period <= elliptic.PHASE_IN_DOUBLE:
        n = np.floor(t / period)
        return n, t - n * period
    lam, u0, K = sol.exact
    n, s = np.empty_like(t), np.empty_like(t)
    with mpmath.workdps(elliptic.DPS + int(math.log10(float(np.max(t)) / period))):
        P = 4 * K / abs(lam)
        for i, x in enumerate(t.tolist()):
            ni = mpmath.floor(mpmath.mpf(x) / P)
            n[i], s[i] = float(ni), float(mpmath.mpf(x) - ni * P)
    return n, s


def linear_along(sol, inertia: np.ndarray, t: np.ndarray, key: tuple, A, b, n: int) -> np.ndarray:
    """z(t) (k × n) of a linear equation z' = A(u)·z + b(u), z(0) = 0, carried along the exact motion ``sol``
    in the units of the spin: u(τ) = ω(τ/S)/S, τ = S·t, S = |ω₀|max (:func:`_scales`), so that the solver sees
    numbers of order one whatever the spin (one of 1e42 rad/s has a period of 1e-42 s); A(u) and b(u) are the
    equation's in those units, the caller scales z back.  Kept per ``key`` for every dt.

    Where ω repeats within the run (P = 4K/|λ|), so do A and b: z(nP + s) = Φ(s)·z(nP) + z(s), Φ the
    fundamental matrix from 0, and z((n + 1)P) = M·z(nP) + z(P), M = Φ(P), summed by powers of the affine map
    [[M, z(P)], [0, 1]] — one period is integrated, whatever the run's length (the truth's cost is bounded),
    the rest is linear algebra."""
    S = _scales(sol, inertia)[0]
    K = getattr(sol, "K", math.inf)
    period = 4 * K / abs(sol.lam) if math.isfinite(K) else math.inf
    t = np.asarray(t, dtype=float)
    if period >= float(t[-1]):
        cached = _ALONG.get(key)
        if cached is None or cached[0] < float(t[-1]):
            dense, _ = theory.solve_piece(lambda tau, z: A(sol.omega_at(tau / S) / S) @ z + b(sol.omega_at(tau / S) / S),
                                          0.0, S * float(t[-1]), np.zeros(n), "DOP853", rtol=1e-10, atol=1e-12,
                                          what="a variational equation along the motion")
            cached = _ALONG[key] = (float(t[-1]), dense)
        return cached[1](S * t).T
    pkey = (*key, "period")
    if pkey not in _ALONG:
        def rhs(tau, z):
            u = sol.omega_at(tau / S) / S
            Au = A(u)
            return np.concatenate([(Au @ z[:n * n].reshape(n, n)).ravel(), Au @ z[n * n:] + b(u)])

        dense, end = theory.solve_piece(rhs, 0.0, S * period, np.concatenate([np.eye(n).ravel(), np.zeros(n)]),
                                        "DOP853", rtol=1e-10, atol=1e-12, what="a variational equation along the motion")
        affine = np.eye(n + 1)
        affine[:n, :n], affine[:n, n] = end[:n * n].reshape(n, n), end[n * n:]
        _ALONG[pkey] = (dense, affine)
    dense, affine = _ALONG[pkey]
    periods, s = _periods(sol, t)
    z = dense(S * s).T  # Φ(s) and z(s) for each t
    out = np.empty((len(t), n))
    for k in np.unique(periods):
        rows = periods == k
        z_np = np.linalg.matrix_power(affine, int(k))[:n, n]
        out[rows] = np.einsum("kij,j->ki", z[rows, :n * n].reshape(-1, n, n), z_np) + z[rows, n * n:]
    return out


def leading_error(req: Request, sol, t: np.ndarray, general: bool) -> np.ndarray:
    """e₁ of the lecture scheme (explicit Euler on ω: local error −½ω̈dt², e' = J(ω)e − ½J(ω)ω̇) at the times
    t, along the exact motion ``sol`` (:func:`linear_along`: in the spin's units e = S²·ẽ)."""
    I = np.asarray(req.params["inertia_diagonal"], dtype=float)
    f, jac = euler_rhs(I), euler_jacobian(I)
    S = _scales(sol, I)[0]

    def A(u):
        return jac(0.0, u)

    def b(u):
        return -0.5 * jac(0.0, u) @ f(0.0, u)

    return S * S * linear_along(sol, I, t, ("e1", general, params_key(req.params)), A, b, 3)


#: the truth's seconds per radian of ω's motion, |ω|max·t, that its ODEs resolve (1.2 to 2.9 ms measured on a
#: loaded 2-core machine), and its fixed part
SECONDS_PER_RADIAN = 3e-3
SECONDS_FIXED = 0.05


def largest_omega(I: np.ndarray, w0: np.ndarray) -> float:
    """max |ω| over the exact torque-free motion, rad/s: |ω|² = Σuᵢ (uᵢ = ωᵢ² ≥ 0) is largest, on the two
    invariants ΣIᵢuᵢ = 2T and ΣIᵢ²uᵢ = |H|², at a vertex of that set (two uᵢ non-zero at most).  Worked in
    units of max Iᵢ and max |ω₀ᵢ| (numbers of order one whatever the magnitudes)."""
    s = float(np.max(np.abs(w0)))
    if s == 0:
        return 0.0
    J, v = np.asarray(I, dtype=float) / float(np.max(I)), np.asarray(w0, dtype=float) / s
    two_t, h2 = float(np.sum(J * v * v)), float(np.sum((J * v) ** 2))
    found = [two_t / float(np.min(J))]  # valid everywhere (ΣJᵢuᵢ ≥ J_min·Σuᵢ); the vertices give the exact value
    for i in range(3):
        for j in range(i + 1, 3):
            A = np.array([[J[i], J[j]], [J[i] ** 2, J[j] ** 2]])
            if abs(np.linalg.det(A)) < 1e-12:
                continue
            u = np.linalg.solve(A, [two_t, h2])
            if np.all(u >= -1e-12 * found[0]):
                found.append(float(np.sum(np.maximum(u, 0.0))))
    return s * math.sqrt(min(found[0], max(found[1:])) if len(found) > 1 else found[0])


def truth_cost(req: Request, general: bool) -> tuple[float, str]:
    """(seconds, why) of the truth before it is computed: the elliptic solution's e₁ integrates one period of
    the motion (:func:`leading_error`), the general truth the whole run; |ω| at most :func:`largest_omega`."""
    I = np.asarray(req.params["inertia_diagonal"], dtype=float)
    w0 = np.asarray(req.params["omega0"], dtype=float)
    w_max = largest_omega(I, w0)
    span = req.duration
    if not general:
        sol = elliptic.solve(I, w0)
        span = min(span, 4 * sol.K / abs(sol.lam)) if math.isfinite(sol.K) else span
    what = "one period" if span < req.duration else "the run"
    return (SECONDS_FIXED + SECONDS_PER_RADIAN * w_max * span,
            f"ω turns through up to {w_max * span:.3g} rad over {what} ({span:.3g} s at |ω| ≤ {w_max:.3g} rad/s): the"
            " ODEs resolve every turn")


def torque_free(req: Request, general: bool = False) -> Truth:
    """ω(t) from the Jacobi-elliptic solution (``general``: the ODE, :class:`OdeMotion`); kinetic energy and
    world angular momentum are constant; the tolerances from e₁ along the exact motion, up to
    :func:`judged_until`."""
    p = req.params
    I = np.asarray(p["inertia_diagonal"], dtype=float)
    sol = motion(req, general)
    t = req.sample_times()
    w = sol.omega(t)
    t_star, why = (req.duration, None) if general else judged_until(sol, I, req.dt, req.duration)
    inside = t <= t_star
    e1 = np.full((len(t), 3), np.inf)  # e₁ only where it judges (beyond t* it is not a prediction)
    e1[inside] = leading_error(req, sol, t[inside], general) if t[inside][-1] > 0 else 0.0
    scale = float(np.abs(w).max())
    # δT = Σ Iᵢωᵢδωᵢ ≤ |Iω|·|δω| and |Iω| = |H| is constant: relative drift ≤ 2|H|·|δω|/(2T), up to t* (the
    # metric takes the answer's energy up to there too)
    e1n = norms(e1, axis=1)
    e1_max = float(e1n[inside].max())
    omega_tol = first_order_tolerance(e1_max, req.dt, req.steps, scale, "ω over the run" if why is None
                                      else f"ω up to {t_star:.6g} s")
    drift_bound = 2 * sol.momentum * e1_max * req.dt / (2 * sol.energy)
    bounds = first_order_sample_bounds(e1n, req.dt, req.steps, scale)
    bounds[~inside] = np.inf
    # flips closer than two samples cannot be told apart in a sampled trajectory (nor listed by the million)
    h, between = req.dt * req.sample_stride, _period(sol)
    values = {"final_angular_velocity": w[-1].tolist(), "kinetic_energy_drift": 0.0, "angular_momentum_drift": 0.0,
              "flip_times": sol.flip_times(req.duration).tolist() if between >= 2 * h else []}
    notes = ["the torque-free ODE by DOP853 at rtol 1e-12 (checked against an independent integration in"
             " tests/test_truths_everywhere.py)" if general else
             f"Jacobi elliptic solution, 1 − m = {sol.m1:.6g} (from the invariants; {elliptic.landen_steps(sol.kprime)}"
             f" Landen steps), period {sol.period():.6g} s"]
    if between < 2 * h:
        notes.append(f"the flips, one every {between:.3g} s, are closer than two samples ({h:.3g} s apart): not listed")
    if why is not None:
        values[JUDGED_UNTIL] = t_star
        notes.append(why)
    return Truth(
        values=values,
        series={"omega_body": w},
        sample_bounds={"omega_body": bounds},
        tolerances={
            "omega_error_max": omega_tol,
            # the bound takes δω at its largest and along Iω; near a steady spin the drift is of second order
            # in the wobble, and the slides' scheme uses a fiftieth of it (torque_free_stable): a reach of 0.01
            "kinetic_energy_drift": Tolerance.of_rounding(
                theory.roundoff(req.steps, 1.0), 1.0,
                "relative energy drift ≤ 2|H|·|δω|/(2T), with |δω| the leading ω error of a first-order method"
                + ("" if why is None else f" up to {t_star:.6g} s"),
                method=theory.REMAINDER_ALLOWANCE * drift_bound, reach=0.01),
        },
        notes=notes)


def torque_free_ode(req: Request) -> Truth:
    """The general truth: :func:`torque_free` with ω(t) from the ODE, where the elliptic solution does not
    apply (:func:`elliptic_why_not`)."""
    return torque_free(req, general=True)


def torque_free_flips(req: Request, general: bool = False) -> Truth:
    """The torque-free truth plus a flip-time tolerance from the same e₁(t) (δω ≈ dt·e₁), for the flips up to
    the judged time (:func:`judged_until`).

    At a true flip t_f the middle component crosses zero with slope s_f = ω̇_mid(t_f); an error δω_mid
    shifts the crossing by |δω_mid| / |s_f| ≤ dt |e₁(t_f)| / |s_f| (t_f's own sensitivity to the scheme's
    error, to first order).  The crossings are found by linear interpolation between samples h apart, which
    errs by ≤ h² max|ω̈_mid| / (8 |s_f|).  The factor 1.25 is :data:`comparisons.theory.REMAINDER_ALLOWANCE`
    for the O(dt²) remainder.
    """
    tr = torque_free(req, general)
    p = req.params
    I = np.asarray(p["inertia_diagonal"], dtype=float)
    sol = motion(req, general)
    flips = np.array([x for x in tr.values["flip_times"] if x <= window(tr.values)])
    if len(flips):
        mid = int(np.argsort(I)[1])
        e1_f = np.linalg.norm(leading_error(req, sol, np.concatenate([[0.0], flips]), general)[1:], axis=1)
        slope = np.abs(euler_rates(I, sol.omega(flips))[:, mid])
        # max |ω̈_mid| over the run, ω̈ = J(ω)ω̇ on the exact motion
        w, wd = orbit(sol, I, req.duration)
        k = (I[[1, 2, 0]] - I[[2, 0, 1]]) / I  # ω̇ᵢ = kᵢ ω_j ω_k, (i, j, k) cyclic
        j, kk = (mid + 1) % 3, (mid + 2) % 3
        wpp_max = float(np.max(np.abs(k[mid] * (wd[:, j] * w[:, kk] + w[:, j] * wd[:, kk]))))
        h = req.dt * req.sample_stride
        bound = float(np.max(theory.REMAINDER_ALLOWANCE * req.dt * e1_f / slope + h * h * wpp_max / (8 * slope)))
        # δω_mid is bounded by |e₁| of all three components: the slides' scheme moves a crossing by about
        # half of it (hard_intermediate_axis: 0.4), a reach of 0.2
        tr.tolerances["flip_time_error_max"] = Tolerance(
            bound, "a crossing moves by |δω_mid|/|ω̇_mid| ≤ dt|e₁(t_f)|/|ω̇_mid(t_f)| (×1.25), plus h²·max|ω̈|/(8|ω̇|)"
                   " for locating it between samples h apart (models.rigid_body_3d_truths)"
                   + ("" if JUDGED_UNTIL not in tr.values else
                      f", over the flips up to {tr.values['judged_until']:.6g} s"), reach=0.2)
    tr.notes.append("torque_free_flips: the torque-free truth with a flip-time tolerance")
    return tr


def window(truth_values: dict) -> float:
    """The truth's judged time (inf where the whole run is judged)."""
    return float(truth_values.get(JUDGED_UNTIL, math.inf))
