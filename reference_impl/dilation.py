"""Relativistic time dilation (slides §1.1): Δt_e = Δt / √(1 − v²/c²).

Two forms:

- :func:`dilated_interval_naive` evaluates the slides' expression as written.  At v ≪ c, 1 − v²/c²
  rounds to 1 (v = 1 m/s gives v²/c² ≈ 1.1e-17 < ε/2), so Δt_e − Δt is lost entirely; near c the
  subtraction 1 − v²/c² cancels and loses up to half the digits.
- :func:`dilated_interval` uses 1 − β² = (c − v)(c + v) / c²: c − v is exact for v ≥ c/2
  (Sterbenz) and well conditioned below, so γ is within a few ulps for every 0 ≤ v < c.  (Forming
  β = v/c first would not do: its rounding error is amplified by β/(1 − β) in 1 − β, about 500 ulps
  at v = 0.999c.)
  :func:`dilation_excess` gives Δt_e − Δt = Δt · β² / (s (1 + s)), s = √(1 − β²), with no
  cancellation, so it is meaningful when it is 1e-17 s.
"""

from __future__ import annotations

import math

from pbm import mutation

C_M_S = 299_792_458.0  # speed of light, m/s (exact by definition of the metre)


def speed_of_light() -> float:
    """c in m/s: 299 792 458 exactly, or its rounded 3·10⁸ where a mistake operator asks (pbm.mutation)."""
    return 3.0e8 if mutation.variant("time.c") == "rounded" else C_M_S


def _beta(v_m_s: float, c_m_s: float = C_M_S) -> float:
    if not (math.isfinite(v_m_s) and v_m_s >= 0):
        raise ValueError(f"speed v must be a finite number >= 0 m/s, got {v_m_s!r}")
    if v_m_s >= c_m_s:
        raise ValueError(f"speed v must be below c = {c_m_s:.0f} m/s, got {v_m_s!r}")
    return v_m_s / c_m_s


def dilated_interval_naive(dt_s: float, v_m_s: float, c_m_s: float = C_M_S) -> float:
    """Δt / sqrt(1 − v²/c²), exactly as the slides write it (s)."""
    _beta(v_m_s, c_m_s)
    return dt_s / math.sqrt(1.0 - v_m_s**2 / c_m_s**2)


def sqrt_one_minus_beta2(v_m_s: float, c_m_s: float = C_M_S) -> float:
    """s = √(1 − β²) computed as √((c − v)(c + v)) / c, accurate to a few ulps."""
    _beta(v_m_s, c_m_s)
    return math.sqrt((c_m_s - v_m_s) * (c_m_s + v_m_s)) / c_m_s


def lorentz_factor(v_m_s: float, c_m_s: float = C_M_S) -> float:
    """γ = 1 / √(1 − β²)."""
    return 1.0 / sqrt_one_minus_beta2(v_m_s, c_m_s)


#: the forms a program might use instead of the stable one (mistake operators, pbm.mutation): Δt_e from v, c, Δt
OTHER_FORMS = {
    "naive": lambda dt, v, c: dt / math.sqrt(1.0 - v**2 / c**2),
    "not_squared": lambda dt, v, c: dt / math.sqrt(1 - v / c),
    "inverted": lambda dt, v, c: dt * math.sqrt(1 - (v / c) ** 2),
    "taylor": lambda dt, v, c: dt * (1 + 0.5 * (v / c) ** 2),
    "unrooted": lambda dt, v, c: dt / (1.0 - v**2 / c**2),
}


def dilated_interval(dt_s: float, v_m_s: float, c_m_s: float = C_M_S) -> float:
    """Δt_e = Δt · γ, stable for every 0 ≤ v < c (s)."""
    form = mutation.variant("dilation.form")
    if form is not None:
        _beta(v_m_s, c_m_s)
        return OTHER_FORMS[form](dt_s, v_m_s, c_m_s)
    return dt_s / sqrt_one_minus_beta2(v_m_s, c_m_s)


def dilation_excess(dt_s: float, v_m_s: float, c_m_s: float = C_M_S) -> float:
    """Δt_e − Δt = Δt (γ − 1) = Δt β² / (s (1 + s)), without cancellation (s).  (A program that computes
    Δt_e another way, or subtracts the two, gets Δt_e − Δt by subtraction: the mistake operators' sites.)"""
    if mutation.variant("dilation.form") is not None or mutation.variant("dilation.excess") == "subtracted":
        return dilated_interval(dt_s, v_m_s, c_m_s) - dt_s
    if mutation.variant("dilation.excess") == "taylor":
        return 0.5 * dt_s * _beta(v_m_s, c_m_s) ** 2
    b = _beta(v_m_s, c_m_s)
    s = sqrt_one_minus_beta2(v_m_s, c_m_s)
    return dt_s * (b * b) / (s * (1.0 + s))
