"""The slides' light clock (§1.1), traced as geometry in the Earth frame.

A photon bounces between mirrors L apart on a ship at speed v.  Truth: the tick period Δt·γ with the
proper period Δt = 2L/c, in 50-digit decimal arithmetic (γ from :mod:`models.time_dilation`); the photon
travels at c and lands on the moving mirror, so both errors are 0.
"""

from __future__ import annotations

import math
from decimal import Decimal, localcontext

import numpy as np

from pbm import mutation
from pbm.model import EPS, DocExample, Metric, ModelSpec, ParamSpec, Shape, Tolerance, Truth, TruthCheck
from pbm.protocol import Request

from .common import positive
from .time_dilation import C_M_S, SAME_AS_ULPS, dilation_rel_error, dilation_ulps, gamma_decimal


def light_clock_truth(req: Request) -> Truth:
    """Δt_e = (2L/c)·γ in 50-digit decimal arithmetic; the photon's speed and landing are exact."""
    p = req.params
    gamma, _ = gamma_decimal(p["v"])
    with localcontext() as ctx:  # 60 digits throughout: the only rounding is float()'s
        ctx.prec = 60
        proper = Decimal(2) * Decimal(p["mirror_distance"]) / Decimal(C_M_S)
        values = {"dilated_interval": float(proper * gamma), "proper_interval": float(proper),
                  "photon_speed_error": 0.0, "mirror_miss": 0.0}
    legs = 2 * int(p["ticks"])
    eps = float(np.finfo(float).eps)
    # the photon's path: 2·ticks legs, each adding dx = v·(L/u) to x and L/u to t; the mirror is at v·t
    reach = float(p["v"]) * float(proper * gamma) * int(p["ticks"])
    return Truth(values=values,
                 tolerances={"dilation_ulps": Tolerance(
                     64, "the period accumulates 2·ticks legs of L/u_y: a few ulps each",
                     ulps=64, scale=1 / EPS),  # the metric counts ulps
                     "proper_ulps": Tolerance(4, "2L/c: two roundings (and the truth's own)", ulps=4, scale=1 / EPS),
                     "photon_speed_error": Tolerance(
                         4 * eps, "| |(v, u)| − c | / c with u = √((c − v)(c + v)): hypot and the square root round"
                                  " to a few ulps of c", ulps=4, scale=1.0),
                     "mirror_miss": Tolerance.of_rounding(
                         4 * legs * eps * max(reach, float(p["mirror_distance"])), max(reach, float(p["mirror_distance"])),
                         "x and v·t accumulate 2·ticks legs, each rounded to a few ulps of the distance travelled"
                         " (m)")})


def _proper_ulps(i) -> float:
    got, want = float(i.values.get("proper_interval", float("nan"))), float(i.truth.values["proper_interval"])
    return abs(got - want) / math.ulp(want)


class LightClock(ModelSpec):
    name = "light_clock"
    title = "Time: the light clock (§1.1)"
    lecture = "1.1"
    order = 3
    params = {
        "v": ParamSpec("m/s", "speed of the ship", min=0.0, max=float(C_M_S), exclusive_max=True),
        "mirror_distance": positive("m", "distance L between the mirrors"),
        "ticks": ParamSpec("1", "round trips traced", min=1),
    }
    values = {"dilated_interval": Shape((), "s", "Earth-frame period of one tick"),
              "proper_interval": Shape((), "s", "ship-frame period 2L/c"),
              "photon_speed_error": Shape((), "1", "max over the legs of | |u| − c | / c"),
              "mirror_miss": Shape((), "m", "max |x_photon − x_mirror| at the reflections")}
    truths = {"light_clock": light_clock_truth}
    truth_checks = {"light_clock": TruthCheck(
        "tests/test_model_specs_static.py::test_light_clock_truth_against_mpmath_geometry",
        "the photon's path between the moving mirrors in mpmath")}
    # The truth has no dilation_excess, so (as before the move) no dilation_excess_rel_error is computed.
    metrics = (
        Metric("dilation_rel_error", "1", "|Δt_e − Δt_e,true| / Δt_e,true", dilation_rel_error,
               value_keys=("dilated_interval",), mode="rel", informational=SAME_AS_ULPS),
        Metric("dilation_ulps", "ulp", "|Δt_e − Δt_e,true| in units in the last place of the truth",
               dilation_ulps,
               value_keys=("dilated_interval",), mode="ulps"),
        Metric("proper_ulps", "ulp", "|Δt − 2L/c| in units in the last place of the truth", _proper_ulps,
               value_keys=("proper_interval",), mode="ulps"),
        Metric("photon_speed_error", "1", "the largest | |u| − c | / c you report (0 for a photon at c)",
               lambda i: abs(float(i.values.get("photon_speed_error", float("nan")))),
               value_keys=("photon_speed_error",)),
        Metric("mirror_miss", "m", "the largest |x_photon − x_mirror| you report (0 for a photon that lands on the"
               " mirror)", lambda i: abs(float(i.values.get("mirror_miss", float("nan")))),
               value_keys=("mirror_miss",)),
    )
    # -- mistake operators (pbm.mutation) --
    sites = (
        mutation.choice("time.c", "the speed of light", "c = 299 792 458 m/s (exact: it defines the metre)",
                        ("rounded", "with c = 3·10⁸ m/s, rounded")),
        mutation.choice("clock.vertical", "the photon's vertical speed", "in the Earth frame the photon moves at"
                        " (v, ±u) with u = √(c² − v²), so that its speed is c",
                        ("c", ("with the photon going up and down at c in the Earth frame too (then it is faster"
                              " than light)")),
                        ("minus", "with the vertical speed c − v (speeds subtracted, not √(c² − v²))")),
        mutation.factor("clock.proper", "the 2 of Δt = 2L/c", "Δt = 2L/c: up and down, one tick", 2.0),
        mutation.index("clock.ticks", "the number of round trips traced", "trace `ticks` round trips, then Δt_e ="
                       " their time / ticks", early="one short", late="one too many"),
        mutation.choice("clock.period", "the tick", "Δt_e = the time of one round trip (two legs)",
                        ("per_leg", "with the period of one leg (mirror to mirror) instead of a round trip"),
                        ("total", "with the time of all the round trips, not divided by ticks (a total for a"
                                  " per-tick interval)")),
        mutation.choice("clock.mirror", "the mirror's position", "at each reflection the mirror is at x = v·t, the"
                        " time of the reflection", ("start", ("with the mirror taken where it was when the leg"
                                                             " began"))),
    )
    primary = None
    engine_note = "not a physics-engine model: the light clock is special-relativistic geometry"
    example = DocExample("light_clock", None, None, {"ticks": 1})
    doc = """\
### `light_clock` (§1.1)

params: `v` (ship speed), `mirror_distance` (L, m), `ticks` (round trips to trace).
Trace the photon in the Earth frame leg by leg: its velocity is (v, ±u) with u = c·√(1 − β²); each leg
ends where it reaches the other mirror's plane (time L/u); the mirror is at x = v·t.
values: `dilated_interval` (total time / ticks), `proper_interval` (2L/c), `photon_speed_error`
(largest | |(v, u)| − c | / c over the legs), `mirror_miss` (largest |x_photon − v·t| at the reflections).
"""


SPEC = LightClock()
