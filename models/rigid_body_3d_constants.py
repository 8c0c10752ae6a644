"""The 3D rigid body's constants read back from an answer's own ω: the ratios of its principal moments.

What ω can show
===============

Torque-free, Euler's equations ``Iω̇ = −ω × Iω`` are, component by component,

    ω̇₁ = k₁ω₂ω₃,   ω̇₂ = k₂ω₃ω₁,   ω̇₃ = k₃ω₁ω₂,   k₁ = (I₂ − I₃)/I₁, k₂ = (I₃ − I₁)/I₂, k₃ = (I₁ − I₂)/I₃,

and they do not change when I is multiplied by any factor: ω shows the three kᵢ, never the moments'
scale.  A program that takes the box's moments as m(b² + c²)/3 instead of /12, or uses the wrong mass,
answers exactly the lecture's ω and is not told anything here (its energy and momentum are the harness's,
computed from the request's I).  What ω does show is which moment belongs to which axis: a box with two
edges swapped has two moments exchanged (I(a, c, b) = (I₁, I₃, I₂)), moments in another order give other
kᵢ, and Euler's equations with the cross product's sign reversed give −kᵢ.  |kᵢ| ≤ 1 for every real
body (a moment is at most the sum of the other two).

The fit
=======

Write q(ω) = (ω₂ω₃, ω₃ω₁, ω₁ω₂), h = dt.  The lecture's step (``reference_impl.rigid3d.RigidBody3D.step``:
ω ← ω + h·I⁻¹(−ω × Iω), every component from the old ω) is ωⱼ₊₁ = ωⱼ + h·k⊙q(ωⱼ) + rⱼ, with rⱼ its
rounding.  Between two samples a and b = a + s steps apart it adds up to

    yᵢ = ωᵢ(b) − ωᵢ(a) = kᵢ·Sᵢ + Rᵢ,   Sᵢ = h·Σⱼ₌₀^(s−1) qᵢ(ω_(a+j)),   |Rᵢ| ≤ s·δ,

exactly: each interval's change is kᵢ times the sum of qᵢ over its steps.  The steps between samples are
not reported; the sum is taken as exact for qᵢ linear in the step number,
xᵢ = h·((s + 1)/2·qᵢ(ω_a) + (s − 1)/2·qᵢ(ω_b)) (for s = 1, h·qᵢ(ω_a): exact), and kᵢ is the least-squares
slope of y on x through the origin over every interval, k̂ᵢ = Σ xy / Σ x².  Its deviation for the lecture's
scheme is Σ x·(kᵢEᵢ + Rᵢ) / Σ x², Eᵢ = Sᵢ − xᵢ.

The bound
=========

Eᵢ is the sum over the interval of the interpolation error of qᵢ between its ends: with D²g the second
difference of g(j) = qᵢ(ω_(a+j)) (the discrete Green's function of the interval sums to j(s − j)/2),

    |Eᵢ| ≤ h·(s³ − s)/12 · max|D²g|.

For a product q₁ = ω₂ω₃ of the scheme's own sequence, exactly, D²(ω₂ω₃) = ω₂D²ω₃ + ω₃D²ω₂ + Δω₂Δω₃ +
Δ′ω₂Δ′ω₃ (ω₂, ω₃ at the middle step; Δ, Δ′ the two steps' changes), and the step gives
|Δω_c| ≤ d_c = h|k_c|M_aM_b + δ and |D²ω_c| ≤ h|k_c|(d_aM_b + M_ad_b) + 2δ, with M_c the largest |ω_c|
over the interval's steps and δ the rounding of one step; so

    |D²q₁| ≤ M₂·|D²ω₃| + M₃·|D²ω₂| + 2d₂d₃  ≈  h²·M₂M₃·(4|k₂k₃|M₁² + |k₁|(|k₂|M₃² + |k₃|M₂²)),

h² times the bound on the exact motion's q̈₁ = q₁·(4k₂k₃ω₁² + k₁(k₂ω₃² + k₃ω₂²)): second order in the
samples' spacing, and small wherever q₁ is (a steady spin).  M_c comes from the samples: the lecture's step
never lowers the energy (ωᵀI·f = 0, so 2T grows by h²·fᵀIf each step), so |ω_c| ≤ √(2T/I_c) with T the
larger of the interval's ends' (× (1 + 8 ε·s) for its rounding); then, stepping in from either end,
M_c ≤ (|ω_c(a)| + |ω_c(b)| + s·d_c)/2, iterated.  δ = 4 ε·max_c √(2T/I_c): 4 ε of ω's size per step, the harness's rounding allowance
(:func:`comparisons.theory.roundoff`).

Other faithful schemes
======================

A program may update the components one after another (ω₂ from the new ω₁, …), implicitly, or by a
Runge–Kutta method: each steps by h·f + h²·Θ(J_f f) + O(h³), with each term of
(J_f f)_c = k_cω_c(k_aω_b² + k_bω_a²) taken θ ∈ [0, 1] times (½ each for Runge–Kutta and the exact motion,
0 or 1 for the Euler variants).  The most that moves an interval's change is
s·h²·|k_c|·M_c(|k_a|M_b² + |k_b|M_a²); that is allowed, ×1.25 for the O(h³) rest
(:data:`comparisons.theory.REMAINDER_ALLOWANCE`), so only a constant, never an integrator, is named (as
:func:`models.rigid_body_2d.read_constants` allows k_d·dt/I for any consistent integrator's step factor).
Fidelity, not this, tells such a program it left the lecture's scheme.

The tolerance
=============

    tolᵢ = Σ |x|·(|kᵢ|·(h(s³ − s)/12·|D²qᵢ| + 1.25·s·h²·Mᵢ(|k_j|M_k² + |k_k|M_j²)) + s·δ) / Σ x²
           + 8 ε·((I_j + I_k)/Iᵢ + |kᵢ|) + 2n·ε·|kᵢ|,

the last terms the rounding of kᵢ itself (I_j − I_k loses ε·(I_j + I_k) when the moments are close,
however a program forms it) and of the fit's sums over n samples.  Every term is derived, none tuned; for
the lecture's scheme the first sum's quadrature and rounding parts are a bound, not an estimate, whatever
dt and sample stride.  The quadrature part grows as (s·h·|ω|)²: a run sampled coarsely for its motion is
told less, never wrongly.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import Any

import numpy as np

from comparisons import theory
from pbm.model import Constant
from pbm.protocol import Request

EPS = float(np.finfo(float).eps)
TINY = float(np.nextafter(0.0, 1.0))

#: the symbols as feedback writes them, and the equation each ratio is read from
SYMBOLS = ("(I₂ − I₃)/I₁", "(I₃ − I₁)/I₂", "(I₁ − I₂)/I₃")
EQUATIONS = ("ω̇₁ = (I₂ − I₃)/I₁·ω₂ω₃", "ω̇₂ = (I₃ − I₁)/I₂·ω₃ω₁", "ω̇₃ = (I₁ − I₂)/I₃·ω₁ω₂")
MOMENTS = ("I₁ = m(b² + c²)/12", "I₂ = m(a² + c²)/12", "I₃ = m(a² + b²)/12")
EDGES = "abc"
AXES = "xyz"


def ratios(inertia: Sequence[float]) -> np.ndarray:
    """k = ((I₂ − I₃)/I₁, (I₃ − I₁)/I₂, (I₁ − I₂)/I₃): Euler's equations ω̇ = k⊙(ω₂ω₃, ω₃ω₁, ω₁ω₂)."""
    i1, i2, i3 = (float(x) for x in inertia)
    return np.array([(i2 - i3) / i1, (i3 - i1) / i2, (i1 - i2) / i3])


def _products(w: np.ndarray) -> np.ndarray:
    """q(ω) = (ω₂ω₃, ω₃ω₁, ω₁ω₂), row by row."""
    return np.stack([w[..., 1] * w[..., 2], w[..., 2] * w[..., 0], w[..., 0] * w[..., 1]], axis=-1)


def _intervals(w: np.ndarray, steps: Sequence[int], dt: float):
    """(y, x, s) per sample interval: ω's change, the lecture-weighted sum of q over its steps, its steps."""
    s = np.diff(np.asarray(steps, dtype=float))[:, None]
    q = _products(w)
    y = w[1:] - w[:-1]
    x = dt * (0.5 * (s + 1) * q[:-1] + 0.5 * (s - 1) * q[1:])
    return y, x, s


def fit(w: np.ndarray, steps: Sequence[int], dt: float) -> np.ndarray:
    """k̂: the least-squares slope of each component's change on its lecture-weighted Σq (NaN where q is 0
    at every sample: that ratio does not show)."""
    y, x, _s = _intervals(w, steps, dt)
    den = np.sum(x * x, axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, np.sum(x * y, axis=0) / np.where(den > 0, den, 1.0), np.nan)


def tolerance(w: np.ndarray, steps: Sequence[int], dt: float, inertia: Sequence[float]) -> np.ndarray:
    """The bound on |k̂ − k| for the lecture's scheme with moments ``inertia`` (and any consistent
    integrator), from the samples ``w`` (the module docstring derives it)."""
    I = np.asarray(inertia, dtype=float)
    k = np.abs(ratios(I))
    _y, x, s = _intervals(w, steps, dt)
    h = float(dt)
    # the largest |ω_c| over each interval's steps: the energy bound, then inward from both ends
    two_t = np.sum(I * w * w, axis=1)
    two_t = np.maximum(two_t[:-1], two_t[1:]) * (1 + 8 * EPS * s[:, 0])  # and its rounding over the steps
    m = np.sqrt(two_t[:, None] / I[None, :])
    delta = 4 * EPS * np.max(m, axis=1, keepdims=True) + 4 * TINY
    ends = np.abs(w[:-1]) + np.abs(w[1:])
    other = ((1, 2), (2, 0), (0, 1))
    for _ in range(4):  # each pass is a bound again, and tighter
        d = h * k * np.stack([m[:, a] * m[:, b] for a, b in other], axis=1) + delta
        m = np.minimum(m, 0.5 * (ends + s * d))
    d = h * k * np.stack([m[:, a] * m[:, b] for a, b in other], axis=1) + delta
    d2w = np.stack([h * k[c] * (d[:, a] * m[:, b] + m[:, a] * d[:, b]) for c, (a, b) in enumerate(other)],
                   axis=1) + 2 * delta
    d2q = np.stack([m[:, a] * d2w[:, b] + m[:, b] * d2w[:, a] + 2 * d[:, a] * d[:, b] for a, b in other],
                   axis=1)
    quad = h * (s**3 - s) / 12 * d2q
    # any Euler variant or Runge–Kutta method: each term of h·J_f·f at most once per step, ×1.25 (O(h³) rest)
    other_schemes = theory.REMAINDER_ALLOWANCE * s * h * np.stack(
        [m[:, c] * (k[a] * m[:, b] ** 2 + k[b] * m[:, a] ** 2) for c, (a, b) in enumerate(other)], axis=1) * h
    rounding = s * delta
    den = np.sum(x * x, axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        fit_bound = np.sum(np.abs(x) * (k * (quad + other_schemes) + rounding), axis=0) / den
    pair = np.array([I[1] + I[2], I[2] + I[0], I[0] + I[1]])
    return fit_bound + 8 * EPS * (pair / I + k) + 2 * len(steps) * EPS * k


# -- what the answer's ratios say ------------------------------------------------------------------------

def _order_words(perm: tuple[int, ...]) -> str:
    moved = [i for i in range(3) if perm[i] != i]
    if len(moved) == 2:
        i, j = moved
        return (f"your moments are this box's with I{'₁₂₃'[i]} and I{'₁₂₃'[j]} exchanged, as if its edges"
                f" {EDGES[i]} and {EDGES[j]} were swapped: {MOMENTS[i]} belongs to the body {AXES[i]} axis and"
                f" {MOMENTS[j]} to {AXES[j]} (the request's inertia_diagonal, in its order; size = (a, b, c)"
                " along x, y, z)")
    shown = ", ".join(f"I{'₁₂₃'[p]}" for p in perm)
    edges = ", ".join(EDGES[p] for p in perm)
    return (f"your moments are this box's in another order, ({shown}) on the body x, y, z axes, as if its edges"
            f" were ({edges}): {', '.join(MOMENTS)} for size = (a, b, c) along x, y, z (the request's"
            " inertia_diagonal, in its order)")


GENERIC = ("compute I from the request's size along each body axis: " + ", ".join(MOMENTS) + " for size ="
           " (a, b, c) along x, y, z (the request's inertia_diagonal, in that order), and step ω by Euler's"
           " equations, Iᵢω̇ᵢ = (I_j − I_k)ω_jω_k")
SIGN = ("your ω turns by Euler's equations with their sign reversed: Iω̇ = −ω × Iω, e.g. " + EQUATIONS[0] +
        " (the cross product is ω × Iω, not Iω × ω)")


def _cause(est: np.ndarray, w: np.ndarray, steps: Sequence[int], dt: float, inertia: np.ndarray) -> str:
    """What the answer's ratios are, where they are something recognisable: the box's moments in another
    order (two edges swapped, …), or Euler's equations with the opposite sign; else how to compute I."""
    shown = np.isfinite(est)
    best, best_ratio = GENERIC, np.inf
    candidates = [(SIGN, -ratios(inertia), tolerance(w, steps, dt, inertia))]
    for perm in itertools.permutations(range(3)):
        if perm != (0, 1, 2):
            moments = inertia[list(perm)]
            candidates.append((_order_words(perm), ratios(moments), tolerance(w, steps, dt, moments)))
    for words, k, tol in candidates:
        off = np.abs(est - k)[shown] / np.maximum(tol[shown], TINY)
        if off.size and np.all(off <= 1) and float(np.max(off)) < best_ratio:
            best, best_ratio = words, float(np.max(off))
    return best


def read_ratios(request: Request, trajectory: dict[str, Any] | None) -> list[Constant]:
    """k₁, k₂, k₃ from the answer's ω_body samples, each with the request's box's value and the bound within
    which the lecture's scheme gives it (the module docstring).  None where the answer has no usable ω or a
    ratio does not show (q ≡ 0 at every sample: a spin exactly about a principal axis)."""
    steps = request.sample_steps()
    try:
        w = np.asarray((trajectory or {}).get("omega_body", []), dtype=float)
    except (TypeError, ValueError):  # not numbers: nothing to read
        return []
    if len(steps) < 2 or w.shape != (len(steps), 3) or not np.all(np.isfinite(w)):
        return []
    inertia = np.asarray(request.params["inertia_diagonal"], dtype=float)
    dt = float(request.dt)
    with np.errstate(all="ignore"):  # a huge ω overflows its products: that ratio is then left out
        est, want, tol = fit(w, steps, dt), ratios(inertia), tolerance(w, steps, dt, inertia)
        shown = [i for i in range(3) if np.isfinite(est[i]) and np.isfinite(tol[i])]
        if not shown:
            return []
        off = [i for i in shown if abs(est[i] - want[i]) > tol[i]]
        cause = _cause(est, w, steps, dt, inertia) if off else GENERIC
    # the worst first: it carries the advice, the others point to it
    order = sorted(shown, key=lambda i: -abs(est[i] - want[i]) / max(tol[i], TINY))
    why = ("the lecture's step makes each sample interval's change of ωᵢ exactly kᵢ·dt·Σqᵢ over its steps; the"
           " fit takes that sum as linear between the samples: ± its second difference, bounded from Euler's"
           " equations, the most any Euler variant or Runge–Kutta method moves a step at first order (×1.25),"
           " and rounding (models.rigid_body_3d_constants)")
    out = []
    for n, i in enumerate(order):
        first = n == 0
        out.append(Constant(f"k{i + 1}", SYMBOLS[i], "", float(est[i]), float(want[i]), float(tol[i]), why,
                            f"from how your ω follows Euler's equations, {EQUATIONS[i]}" if first else
                            f"from {EQUATIONS[i]}", cause if first else f"as for {SYMBOLS[order[0]]}"))
    return out
