"""Relativistic time dilation (slides §1.1): Δt_e = Δt / √(1 − v²/c²).

Truth: Δt·γ and Δt(γ − 1) in 50-digit decimal arithmetic, rounded once to double.  Written as on the
slide, 1 − v²/c² is exactly 1 at v = 1 m/s and Δt_e − Δt comes out 0; near c the subtraction cancels.
The hard case ``dilation`` holds every engine to the truth's checks at speeds from 1 m/s to c − 0.05 m/s,
and the report shows the slides' formula as written beside them (:meth:`TimeDilation.hard_case_extras`).
"""

from __future__ import annotations

import math
from decimal import Decimal, localcontext
from typing import Any

from comparisons.criteria import criterion, num
from pbm import mutation
from pbm.model import (
    EPS,
    DocExample,
    Metric,
    ModelSpec,
    ParamSpec,
    Shape,
    Tolerance,
    Truth,
    TruthCheck,
)
from pbm.protocol import Request

from .common import NAN, positive

C_M_S = 299_792_458  # m/s, exact
#: why the relative error of Δt_e is shown and not checked
SAME_AS_ULPS = "the error of Δt_e relative to it, shown for reading: dilation_ulps, the same error in ulps, is the check"

#: how the report names the rows of the slides' formula evaluated beside the engines
NAIVE_LABEL = "slides' formula as written (naive)"


def gamma_decimal(v: float, digits: int = 50) -> tuple[Decimal, Decimal]:
    """(γ, γ − 1) to ``digits`` significant digits, with γ − 1 = β²/(s(1 + s)) to avoid cancellation."""
    with localcontext() as ctx:
        ctx.prec = digits + 10
        b = Decimal(v) / Decimal(C_M_S)  # Decimal(float) is exact
        s = (1 - b * b).sqrt()
        return 1 / s, (b * b) / (s * (1 + s))


def dilation_truth(req: Request) -> Truth:
    """Δt_e = Δt·γ and Δt_e − Δt = Δt(γ − 1) in 50-digit decimal arithmetic, rounded once to double."""
    p = req.params
    gamma, gm1 = gamma_decimal(p["v"])
    dt = Decimal(p["interval"])
    with localcontext() as ctx:  # the products at the same 60 digits: the only rounding is float()'s
        ctx.prec = 60
        values = {"dilated_interval": float(dt * gamma), "dilation_excess": float(dt * gm1)}
    return Truth(values=values,
                 tolerances={"dilation_ulps": Tolerance(4, "γ via (1 − β)(1 + β): a few roundings, a few ulps",
                                                        ulps=4, scale=1 / EPS),  # the metric counts ulps
                             "dilation_excess_rel_error": excess_tolerance(float(p["interval"]),
                                                                           values["dilation_excess"])})


#: the spacing of doubles below 2^-1022 (the subnormals): every number there is a multiple of it
SUBNORMAL_ULP = 2.0**-1074


def excess_tolerance(interval_s: float, excess_s: float) -> Tolerance:
    """The bound on Δt_e − Δt's relative error: a few ulps, 1e-14, while β² is a normal double; below
    v ≈ 4.5e-146 m/s β² = v²/c² is subnormal, held to a multiple of 2^-1074 only (fewer significant bits
    the smaller it is), so the bound adds 4 of those ulps, carried to the result by at most (1 + Δt)
    (Δt·β²/(s(1 + s)) with s ≈ 1), relative to the excess."""
    floor = 4 * (1 + abs(interval_s)) * SUBNORMAL_ULP
    bound = 1e-14 + (floor / excess_s if excess_s else 0.0)
    why = "Δt·β²/(s(1 + s)) has no cancellation: relative error of a few ulps"
    if excess_s and floor / excess_s > 1e-16:
        why += (f"; here β² is subnormal (multiples of 2^-1074 only): plus 4·(1 + Δt)·2^-1074 = {floor:.3g} s,"
                " relative to the excess")
    return Tolerance.of_rounding(bound, 1.0, why)  # relative: ulps of 1


def naive_interval(interval_s: float, v_m_s: float) -> float:
    """Δt / √(1 − v²/c²) exactly as the slides write it (s), for 0 ≤ v < c."""
    c = float(C_M_S)
    if not (math.isfinite(v_m_s) and 0 <= v_m_s < c):
        raise ValueError(f"speed v must be a finite number in [0, c = {c:.0f}) m/s, got {v_m_s!r}")
    return interval_s / math.sqrt(1.0 - v_m_s**2 / c**2)


# -- metrics (shared with the light clock, whose truth has no dilation_excess) ------------------------

def dilation_rel_error(i) -> float:
    got, want = float(i.values.get("dilated_interval", NAN)), float(i.truth.values["dilated_interval"])
    return abs(got - want) / want


def dilation_ulps(i) -> float:
    got, want = float(i.values.get("dilated_interval", NAN)), float(i.truth.values["dilated_interval"])
    return abs(got - want) / math.ulp(want)


def dilation_excess_rel_error(i) -> float:
    ge, we = float(i.values.get("dilation_excess", NAN)), float(i.truth.values["dilation_excess"])
    return abs(ge - we) / we if we else abs(ge)


# -- the hard case --------------------------------------------------------------------------------------

def dilation_hard_case(hc, request, rec, traj):
    """Every speed: the dilation truth's checks (ulps, excess) are the hard case's criteria."""
    checks = rec.get("checks", [])
    out = [criterion(c["metric"], num(c["value"]), num(c["bound"]), bool(c["passed"]), c["why"]) for c in checks]
    return out, {k: num(v) for k, v in rec.get("metrics", {}).items()}


class TimeDilation(ModelSpec):
    name = "time_dilation"
    title = "Time: relativistic dilation (§1.1)"
    lecture = "1.1"
    order = 2
    params = {
        "v": ParamSpec("m/s", "speed of the moving clock", min=0.0, max=float(C_M_S), exclusive_max=True),
        "interval": positive("s", "proper interval Δt on the moving clock"),
    }
    values = {"dilated_interval": Shape((), "s", "Δt_e = Δt / √(1 − v²/c²)"),
              "dilation_excess": Shape((), "s", "Δt_e − Δt")}
    truths = {"dilation": dilation_truth}
    truth_checks = {"dilation": TruthCheck(
        "tests/test_model_specs_static.py::test_dilation_truth_against_mpmath_at_60_digits",
        "mpmath at 60 digits")}
    metrics = (
        Metric("dilation_rel_error", "1", "|Δt_e − Δt_e,true| / Δt_e,true", dilation_rel_error,
               value_keys=("dilated_interval",), mode="rel", informational=SAME_AS_ULPS),
        Metric("dilation_ulps", "ulp", "|Δt_e − Δt_e,true| in units in the last place of the truth",
               dilation_ulps,
               value_keys=("dilated_interval",), mode="ulps"),
        Metric("dilation_excess_rel_error", "1", "relative error of Δt_e − Δt", dilation_excess_rel_error,
               value_keys=("dilation_excess",), mode="rel"),
    )
    primary = None
    engine_note = "not a physics-engine model: time dilation is a formula, Δt/√(1 − v²/c²)"
    # -- mistake operators (pbm.mutation) --
    sites = (
        mutation.choice("time.c", "the speed of light", "c = 299 792 458 m/s (exact: it defines the metre)",
                        ("rounded", "with c = 3·10⁸ m/s, rounded")),
        mutation.choice("dilation.form", "the Lorentz factor", "Δt_e = Δt / √(1 − v²/c²), evaluated as"
                        " Δt / s with s = √((c − v)(c + v))/c",
                        ("naive", ("with √(1 − v²/c²) evaluated as written: at v ≪ c 1 − v²/c² rounds to 1 (and near c"
                                  " it cancels), so Δt_e − Δt is lost")),
                        ("not_squared", "with v/c where the slides have v²/c² (Δt/√(1 − v/c))"),
                        ("inverted", ("with Δt multiplied by √(1 − v²/c²) instead of divided: the moving clock's"
                                     " interval seen from the Earth is longer")),
                        ("taylor", "with the first-order approximation γ ≈ 1 + β²/2 (good only for v ≪ c)"),
                        ("unrooted", "with Δt / (1 − v²/c²): the square root left out")),
        mutation.choice("dilation.excess", "Δt_e − Δt", "Δt_e − Δt = Δt·β² / (s(1 + s)), without subtracting",
                        ("subtracted", ("with Δt_e − Δt computed by subtracting the two nearly equal numbers (at low"
                                       " speed nothing is left of it)")),
                        ("taylor", "with the first-order approximation Δt_e − Δt ≈ Δt·β²/2 (good only for v ≪ c)")),
    )
    hard_cases = {"dilation": dilation_hard_case}
    example = DocExample("time_dilation", None, None, {"v": 1.0})
    doc = """\
### `time_dilation` (§1.1)

params: `v` (m/s, 0 ≤ v < c), `interval` (Δt, s). c = 299 792 458 m/s.
values: `dilated_interval` Δt_e = Δt / √(1 − v²/c²), `dilation_excess` = Δt_e − Δt.

Both are checked to a few units in the last place, also at v = 1 m/s and just below c. Written as on
the slide, `1 − v²/c²` is exactly 1 in double precision at v = 1 m/s (v²/c² ≈ 1.1·10⁻¹⁷) and
`dilation_excess` comes out as 0; near c the subtraction cancels. Compute `√(1 − v²/c²)` as
`√((c − v)(c + v)) / c` and `Δt_e − Δt` as `Δt·β² / (s(1 + s))` with β = v/c, s = √(1 − β²).
"""

    def naive_row(self, interval_s: float, v_m_s: float) -> dict[str, Any]:
        """The slides' Δt/√(1 − v²/c²) as written, judged like an engine by the dilation truth."""
        req = Request(scenario=self.name, model=self.name, params={"v": v_m_s, "interval": interval_s})
        got = naive_interval(interval_s, v_m_s)
        tr = self.truth("dilation", req)
        want, want_excess = tr.values["dilated_interval"], tr.values["dilation_excess"]
        excess = got - interval_s
        ulps = abs(got - want) / math.ulp(want)
        ex_rel = abs(excess - want_excess) / want_excess if want_excess else abs(excess)
        crit = [criterion("dilation_ulps", ulps, tr.tolerances["dilation_ulps"].bound,
                          ulps <= tr.tolerances["dilation_ulps"].bound, tr.tolerances["dilation_ulps"].why),
                criterion("dilation_excess_rel_error", ex_rel, tr.tolerances["dilation_excess_rel_error"].bound,
                          ex_rel <= tr.tolerances["dilation_excess_rel_error"].bound,
                          "Δt_e − Δt computed as the difference of the naive Δt_e and Δt")]
        return {"label": NAIVE_LABEL, "v": v_m_s, "survived": all(c["passed"] for c in crit), "criteria": crit,
                "metrics": {"dilation_ulps": ulps, "dilation_excess_rel_error": ex_rel}}

    def hard_case_extras(self, hard_case: dict[str, Any]) -> list[dict[str, Any]]:
        """The slides' formula as written at each of the hard case's speeds (its ``values`` of ``over = "v"``;
        a ``speeds`` list in the older form), Δt = 1 s."""
        if hard_case.get("kind") != "dilation":
            return []
        speeds = hard_case.get("values", []) if hard_case.get("over") == "v" else hard_case.get("speeds", [])
        rows = []
        for v in speeds:
            try:
                rows.append(self.naive_row(1.0, float(v)))
            except Exception as exc:
                rows.append({"label": NAIVE_LABEL, "v": v, "survived": False, "criteria": [], "metrics": {},
                             "error": str(exc)})
        return rows


SPEC = TimeDilation()
