"""The slides' light clock (§1.1), simulated as geometry.

Two mirrors a distance L apart ride a ship moving at v along x.  In the ship frame a photon goes
straight up and down: one tick is Δt = 2L / c.  In the Earth frame the photon must meet the moving
mirror, so its velocity is (v, ±√(c² − v²)); we trace it leg by leg — each leg ends where the ray
meets the plane of the other mirror — and measure the tick period Δt_e on Earth clocks, checking
on the way that the photon travels at c and lands on the mirror (x_photon = x_mirror).  The slides'
geometry H² = L² + (v Δt_e / 2)² with c = 2H / Δt_e gives Δt_e = Δt / √(1 − v²/c²).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pbm import mutation

from .dilation import C_M_S, _beta


@dataclass(frozen=True)
class LightClockTrace:
    ticks: int
    tick_period_earth_s: float  # mean Earth-frame period per tick
    tick_period_ship_s: float  # 2L/c
    path_length_per_tick_m: float  # 2H
    max_photon_speed_error: float  # | |u| − c | / c over the legs
    max_mirror_miss_m: float  # |x_photon − x_mirror| at the reflections


def simulate(mirror_distance_m: float, v_m_s: float, ticks: int = 10, c_m_s: float = C_M_S) -> LightClockTrace:
    """Trace ``ticks`` round trips of the photon in the Earth frame."""
    if not mirror_distance_m > 0:
        raise ValueError(f"mirror distance L must be > 0 m, got {mirror_distance_m!r}")
    _beta(v_m_s, c_m_s)
    L = mirror_distance_m
    uy = math.sqrt((c_m_s - v_m_s) * (c_m_s + v_m_s))  # vertical speed in the Earth frame, m/s
    vertical = mutation.variant("clock.vertical")  # (mistake operators: pbm.mutation)
    if vertical == "c":
        uy = c_m_s
    elif vertical == "minus":
        uy = c_m_s - v_m_s
    mirror_at_start = mutation.variant("clock.mirror") == "start"
    ux = v_m_s
    t = x = y = 0.0
    direction = 1.0
    path = 0.0
    speed_err = 0.0
    miss = 0.0
    for _leg in range(2 * (ticks + mutation.shift("clock.ticks"))):
        target_y = L if direction > 0 else 0.0
        leg_t = abs(target_y - y) / uy  # time for the ray to reach the other mirror's plane
        dx, dy = ux * leg_t, direction * uy * leg_t
        path += math.hypot(dx, dy)
        speed_err = max(speed_err, abs(math.hypot(ux, uy) - c_m_s) / c_m_s)
        t, x, y = t + leg_t, x + dx, target_y
        miss = max(miss, abs(x - v_m_s * (t - leg_t if mirror_at_start else t)))  # the mirror is at x = v t
        direction = -direction
    period = mutation.variant("clock.period")
    per = {"per_leg": 2 * ticks, "total": 1}.get(period, ticks)
    return LightClockTrace(ticks=ticks, tick_period_earth_s=t / per,
                           tick_period_ship_s=mutation.coef("clock.proper") * 2 * L / c_m_s,
                           path_length_per_tick_m=path / ticks, max_photon_speed_error=speed_err,
                           max_mirror_miss_m=miss)
