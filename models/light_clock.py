"""The slides' light clock (§1.1), traced as geometry in the Earth frame.

A photon bounces between mirrors L apart on a ship at speed v.  Truth: the tick period Δt·γ with the
proper period Δt = 2L/c, in 50-digit decimal arithmetic (γ from :mod:`models.time_dilation`); the photon
travels at c and lands on the moving mirror, so both errors are 0.
"""

from __future__ import annotations

from decimal import Decimal, localcontext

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
    return Truth(values=values,
                 tolerances={"dilation_ulps": Tolerance(
                     64, "the period accumulates 2·ticks legs of L/u_y: a few ulps each",
                     ulps=64, scale=1 / EPS)})  # the metric counts ulps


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
