"""Work-precision sweeps: ladders, the order fit with its range, the floor, cost at an error, isolation.

Known orders are recovered on scenarios with closed forms: 1 for the lecture's semi-implicit Euler
(the reference), 4 for a classical RK4 written here (a test engine integrating the same ODE).
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from comparisons.cost import cheaper_ratio, cost_at_error
from comparisons.ladder import LadderConfig, primary_metric, run_ladder
from comparisons.order import fit_order
from comparisons.run import run_job
from comparisons.worker import ChildRunner
from models.rigid_body_2d import rigid2d_rhs
from pbm import scenario as catalog
from pbm.protocol import Implementation, Request, Result, StepTimer

LN2 = math.log(2)


# -- the fitter on synthetic ladders ---------------------------------------------------------------

def ladder(n: int = 12, dt_max: float = 1 / 30) -> np.ndarray:
    return dt_max / 2.0 ** np.arange(n)


def test_power_law_above_a_floor_gives_the_order_and_the_floor_exactly():
    # e = C·dt⁴ down to a hard floor F that the power law meets exactly at dt[6]; below it e = F
    d = ladder()
    F = 1e-13
    C = F / d[6] ** 4
    e = np.maximum(C * d**4, F)
    fit = fit_order(d, e)
    # every halving above the floor has slope exactly 4 (to rounding), so the fit is 4 to rounding
    assert fit["order"] == pytest.approx(4.0, abs=1e-9)
    assert fit["dt_hi"] == d[0] and fit["dt_lo"] == d[6] and fit["n_points"] == 7
    assert fit["floor_dt"] == d[6] and fit["floor_error"] == pytest.approx(F)


def test_floor_with_rounding_growth_and_a_pre_asymptotic_start():
    # coarse points saturate (the error cannot exceed 10), then e = dt¹, then rounding grows like 1/dt
    d = ladder()
    e = np.minimum(10.0, 50 * d) + 1e-14 / d
    e[:2] = 10.0
    fit = fit_order(d, e)
    # the saturated pair (slope 0) and the rounding tail are outside the fitted range
    assert fit["dt_hi"] == d[2]  # (d1, d2) falls 24× per halving: slope 4.6, outside the spread of the 1s
    assert fit["order"] == pytest.approx(1.0, abs=0.01)  # 1e-14/dt ≤ 2e-9 of e on the fitted points
    assert fit["floor_dt"] is None  # 50·dt still dominates 1e-14/dt at dt = 1.6e-5 (8e-4 ≫ 6e-10)


def test_no_order_when_the_error_is_at_the_floor_everywhere():
    d = ladder(8)
    e = 1e-15 * (1 + 0.3 * np.sin(np.arange(8)))  # rounding noise only: an exact method
    fit = fit_order(d, e)
    assert fit["order"] is None and fit["floor_dt"] == d[0]
    assert "floor" in fit["note"]


def test_zero_errors_count_as_the_floor_and_nothing_crashes():
    d = ladder(6)
    fit = fit_order(d, [1e-3, 5e-4, 0.0, 0.0, 0.0, 0.0])
    assert fit["floor_dt"] == d[2] and fit["order"] == pytest.approx(1.0)
    assert fit_order([], [])["note"] == "no successful point"
    assert fit_order([0.1], [1.0])["order"] is None


def test_cost_at_error_interpolates_log_log_exactly_on_a_power_law():
    # e = dt, cost = 1/dt: log cost is linear in log e, so the interpolation is exact: cost(E) = 1/E
    pts = [{"dt": d, "error": d, "cost": 1 / d} for d in ladder(8)]
    got = cost_at_error(pts, 1e-3)
    assert got["kind"] == "interpolated" and got["cost"] == pytest.approx(1e3, rel=1e-12)
    assert got["dt"] == pytest.approx(1e-3, rel=1e-12)
    assert cost_at_error(pts, 1.0)["kind"] == "upper_bound"  # met at the largest step already
    assert cost_at_error(pts, 1e-9) is None  # never reached
    nan_pts = pts + [{"dt": 1e-7, "error": float("nan"), "cost": 1.0}]
    assert cost_at_error(nan_pts, 1e-3)["cost"] == pytest.approx(1e3, rel=1e-12)


def test_cheaper_ratio_qualifies_bounds():
    exact = {"cost": 1.0, "kind": "interpolated"}
    bound = {"cost": 1.0, "kind": "upper_bound"}
    slow = {"cost": 8.0, "kind": "interpolated"}
    assert cheaper_ratio(exact, slow) == (8.0, "")
    assert cheaper_ratio(bound, slow) == (8.0, "≥")  # A's true cost is ≤ its bound: the ratio is ≥ 8
    assert cheaper_ratio(slow, bound) is None  # B only bounded: no statement


def test_ladder_spans_the_configured_range_by_halvings():
    dts = LadderConfig().dts()
    assert dts[0] == pytest.approx(1 / 30) and len(dts) == 12 and 1e-5 <= dts[-1] < 2e-5
    assert all(a / b == pytest.approx(2.0) for a, b in zip(dts[:-1], dts[1:]))
    from pbm.errors import PbmError

    with pytest.raises(PbmError, match="dt_min"):
        LadderConfig(dt_min=1.0, dt_max=0.1).dts()


def test_primary_metric_mapping():
    assert primary_metric(catalog.get("free_fall"))[0] == "position_error_max"
    # the scenario's primary_metric overrides its model's (no force acts: the position is exactly 0)
    assert primary_metric(catalog.get("constant_torque_spin"))[:2] == ("angle_error_max", "rad")
    assert primary_metric(catalog.get("hovercraft_straight"))[0] == "position_error_max"
    assert primary_metric(catalog.get("inertia_box")) is None


# -- known orders on closed forms ---------------------------------------------------------------------

class RK4Planar(Implementation):
    """Classical RK4 on the planar rigid body ODE (models.rigid_body_2d.rigid2d_rhs); a test engine."""

    name = "rk4-test"

    def version(self) -> str:
        return "test"

    def run_rigid_body_2d(self, request: Request) -> Result:
        p = request.params
        f = rigid2d_rhs(p, {e for seg in p["schedule"] for e in seg["thrusters"]})
        y = np.array([*p["x0"], p["angle0"], *p["v0"], p["omega0"]], dtype=float)
        h = request.dt
        samples = set(request.sample_steps())
        traj = {"t": [0.0], "position": [[y[0], y[1], 0.0]], "velocity": [[y[3], y[4], 0.0]],
                "angle": [y[2]], "angular_velocity": [y[5]]}
        timer = StepTimer()
        with timer:
            for k in range(1, request.steps + 1):
                k1 = f(0, y)
                k2 = f(0, y + h / 2 * k1)
                k3 = f(0, y + h / 2 * k2)
                k4 = f(0, y + h * k3)
                y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
                if k in samples:
                    traj["t"].append(k * h)
                    traj["position"].append([y[0], y[1], 0.0])
                    traj["velocity"].append([y[3], y[4], 0.0])
                    traj["angle"].append(y[2])
                    traj["angular_velocity"].append(y[5])
        values = {"final_position": [y[0], y[1], 0.0], "final_velocity": [y[3], y[4], 0.0],
                  "final_angle": float(y[2]), "final_angular_velocity": float(y[5])}
        return self.result(request, values, trajectory=traj, wall_s=timer.wall_s, steps=request.steps)


SMALL = LadderConfig(dt_max=1 / 30, dt_min=1 / 30 / 2**7, repeats=1, isolate=False)


def test_reference_is_first_order_on_free_fall_exactly():
    # semi-implicit Euler is exactly ½|g|·T·dt off the parabola: every local slope is 1 up to rounding
    lad = run_ladder("free_fall", "reference", SMALL)
    fit = lad["fit"]
    assert fit["order"] == pytest.approx(1.0, abs=1e-6)
    assert fit["dt_hi"] == pytest.approx(1 / 30) and fit["n_points"] == 8 and fit["floor_dt"] is None
    assert all(p["status"] == "ok" and p["cost"] > 0 for p in lad["points"])
    assert lad["default"]["status"] == "ok" and lad["default"]["trajectory"]


def test_reference_is_first_order_with_drag():
    # e = C·dt(1 + κ·dt + …) with κ of the order of kd/m = 0.5 /s: each local slope is within
    # log2((1 + κdt)/(1 + κdt/2)) ≤ κ·dt/(2 ln 2) ≤ 0.012 of 1 for dt ≤ 1/30; 0.05 leaves room for κ ≤ 2 /s
    lad = run_ladder("hovercraft_straight", "reference", SMALL)
    assert lad["fit"]["order"] == pytest.approx(1.0, abs=0.05)


def test_rk4_is_fourth_order_and_reaches_a_floor():
    # the O(dt⁵) term moves local slopes by ≤ κ·dt/(2 ln 2) ≈ 0.012; the pair entering the floor is
    # admitted only within the 0.6 slope spread, pulling a fit over n ≥ 4 points by < 0.6/4 = 0.15
    lad = run_ladder("hovercraft_straight", RK4Planar(), SMALL)
    fit = lad["fit"]
    assert fit["order"] == pytest.approx(4.0, abs=0.15), fit
    assert fit["n_points"] >= 4
    # the floor is rounding: below the harness's rounding bound for that many steps of a 32 m position
    from comparisons.theory import roundoff

    assert fit["floor_dt"] is not None
    assert fit["floor_error"] <= roundoff(round(10 / fit["floor_dt"]), 32.0)
    assert lad["default"]["passed"] is True  # and it passes the first-order tolerances by far


class FailsAtLargeSteps(Implementation):
    """Returns NaN for dt > 0.01 s and raises for dt in (0.004, 0.005): failures must stay in the ladder.
    Elsewhere it answers the exact parabola, with the trajectory the particle's contract asks for."""

    name = "flaky-test"

    def version(self) -> str:
        return "test"

    def run_particle(self, request: Request) -> Result:
        if 0.004 < request.dt < 0.005:
            raise RuntimeError("solver exploded")
        p = request.params
        t = np.asarray(request.sample_times(), dtype=float)[:, None]
        g = np.asarray(p["g"])
        x = np.asarray(p["x0"]) + np.asarray(p["v0"]) * t + 0.5 * g * t * t
        if request.dt > 0.01:
            x = x * float("nan")
        v = np.asarray(p["v0"]) + g * t
        traj = {"t": t[:, 0].tolist(), "position": x.tolist(), "velocity": v.tolist()}
        return self.result(request, {"final_position": x[-1].tolist(), "final_velocity": v[-1].tolist()},
                           trajectory=traj, wall_s=1e-3 * request.steps, steps=request.steps)


def test_failures_are_kept_at_their_dt_and_costly_points_are_skipped():
    cfg = LadderConfig(dt_max=1 / 30, dt_min=1 / 30 / 2**7, max_steps=1000, repeats=1, isolate=False)
    lad = run_ladder("free_fall", FailsAtLargeSteps(), cfg)
    by = {round(p["dt"], 10): p for p in lad["points"]}
    assert len(lad["points"]) == len(cfg.dts())  # nothing dropped
    failed = [p for p in lad["points"] if p["status"] == "failed"]
    assert {round(p["dt"], 6) for p in failed} == {round(1 / 30, 6), round(1 / 60, 6), round(1 / 240, 6)}
    assert "non-finite" in by[round(1 / 30, 10)]["reason"] and "exploded" in by[round(1 / 240, 10)]["reason"]
    skipped = [p for p in lad["points"] if p["status"] == "skipped"]
    assert skipped and all(p["steps"] > 1000 and "more than the 1000 this run allows" in p["reason"] for p in skipped)
    assert all(math.isnan(p["error"]) for p in failed + skipped)


def test_point_budget_skips_points_predicted_too_long():
    cfg = LadderConfig(dt_max=1 / 30, dt_min=1 / 30 / 2**7, repeats=1, isolate=False, point_budget_s=0.0)
    lad = run_ladder("free_fall", "reference", cfg)
    # with a zero budget only the first point runs; the others say why they were skipped
    assert lad["points"][0]["status"] == "ok"
    assert all(p["status"] == "skipped" and "predicted" in p["reason"] for p in lad["points"][1:])


# -- isolation ---------------------------------------------------------------------------------------

def test_child_runner_matches_in_process_and_survives_a_crash():
    job = {"scenario": "free_fall", "engine": "reference", "dt": 1e-2, "repeats": 1, "measure": True}
    here = run_job(job)
    child = ChildRunner()
    try:
        there = child.run(job, timeout_s=60)
    finally:
        child.close()
    assert there["status"] == "ok"
    assert there["metrics"]["position_error_max"] == here["metrics"]["position_error_max"]

    segfault = "import os, signal, sys; sys.stdin.readline(); os.kill(os.getpid(), signal.SIGSEGV)"
    crash = ChildRunner([sys.executable, "-c", segfault])
    rec = crash.run(job, timeout_s=30)
    assert rec["status"] == "failed" and "SIGSEGV" in rec["reason"] and rec["dt"] == 1e-2

    hang = ChildRunner([sys.executable, "-c", "import sys, time; sys.stdin.readline(); time.sleep(60)"])
    rec = hang.run(job, timeout_s=0.5)
    assert rec["status"] == "failed" and rec["reason"].startswith("timed out")
    assert not hang.child.alive  # killed (its whole tree), restarted on the next job

    junk = ChildRunner([sys.executable, "-c", "import sys; sys.stdin.readline(); print('hello'); sys.stdout.flush()"])
    rec = junk.run(job, timeout_s=30)
    assert rec["status"] == "failed" and "other than a record" in rec["reason"]


def test_child_runner_turns_bad_input_into_pbm_error():
    from pbm.errors import PbmError

    child = ChildRunner()
    try:
        with pytest.raises(PbmError, match="unknown scenario"):
            child.run({"scenario": "no_such_scenario", "engine": "reference", "dt": None}, timeout_s=60)
    finally:
        child.close()


def test_default_run_skipped_for_cost_says_so():
    cfg = LadderConfig(dt_max=1 / 30, dt_min=1 / 30 / 2**2, repeats=1, isolate=False, default_budget_s=0.0)
    lad = run_ladder("free_fall", "reference", cfg)
    assert lad["default"]["status"] == "skipped"
    assert "predicted" in lad["default"]["reason"] and "more than the 0 s" in lad["default"]["reason"]
    assert all(p["status"] == "ok" for p in lad["points"])  # the ladder itself still ran


# -- hard cases: what is run, and what is skipped for cost -------------------------------------------------

def test_a_hard_case_longer_than_max_steps_is_skipped_for_cost_and_says_so():
    """hard_long_horizon is 1e5 steps of 1 ms: over a 2e4-step cap it is not run, and its record says why."""
    from comparisons.stability import run_hard_case

    hc = run_hard_case("hard_long_horizon", "reference", {"ratio": 1.6, "max_probes": 4, "max_steps": 20_000},
                       isolate=False)
    assert hc["survived"] is None and [r["status"] for r in hc["runs"]] == ["skipped"]
    assert "100000 steps, more than the 20000" in hc["runs"][0]["reason"]


def test_a_run_predicted_over_its_cpu_budget_is_skipped_for_cost():
    """A run of more than 2e4 steps is probed first (a few thousand steps, CPU seconds scaled by steps): over
    ``max_cpu_seconds`` it is skipped for cost with the prediction; under it, it runs."""
    job = {"scenario": "free_fall", "engine": "reference", "dt": 1e-5, "measure": True}
    over = run_job({**job, "limits": {"max_cpu_seconds": 1e-9}})
    assert over["status"] == "skipped" and "predicted at" in over["reason"] and "CPU-s" in over["reason"]
    under = run_job({**job, "limits": {"max_cpu_seconds": 1e6}})
    assert under["status"] == "ok" and under["steps"] == 100_000


@pytest.mark.engine
def test_an_error_controlled_variant_is_not_bisected_for_a_largest_stable_dt():
    """Its dt only spaces the samples and caps the step: the case is judged at its own dt, and the record says
    why there is no largest stable dt; a fixed-step engine on the same case is bisected."""
    pytest.importorskip("pydrake")
    from comparisons.stability import NO_BISECTION, run_hard_case

    bisect = {"ratio": 1.6, "max_probes": 4, "max_steps": 20_000}
    ec = run_hard_case("hard_stiff_drag", "drake:rk3", bisect, isolate=False)
    assert ec["largest_stable_dt"] is None and ec["no_bisection"] == NO_BISECTION
    assert not any(r.get("probe") for r in ec["runs"]) and ec["survived"] is not None
    fixed = run_hard_case("hard_stiff_drag", "drake", bisect, isolate=False)
    assert fixed["largest_stable_dt"]["kind"] in ("bracket", "at_least", "below") and "no_bisection" not in fixed


def test_a_runs_cost_is_predicted_from_its_setup_and_its_stepping():
    """A run's CPU seconds split into setup and stepping by the wall time of its timed stepping against its
    whole run: 1 CPU-s over a 2 s run whose stepping took 0.2 s is 0.9 s of setup and 0.1 s of stepping, so
    four times the steps cost 0.9 + 0.4 = 1.3 CPU-s (scaling the whole run would say 4: a thousand-body scene
    slow to build is not a slow step).  A warm-up run counts as one more run of the same job."""
    from comparisons.ladder import predicted_run_s

    rec = {"phases": {"engine_s": 2.0, "engine_cpu_s": 1.0}, "timing_runs": [0.2]}
    assert predicted_run_s(rec, 4.0) == pytest.approx(1.3, rel=1e-12)
    assert predicted_run_s({**rec, "phases": {"engine_s": 4.0, "engine_cpu_s": 2.0}}, 4.0, warmup=True) == \
        pytest.approx(1.3, rel=1e-12)
    all_stepping = {"phases": {"engine_s": 1.0, "engine_cpu_s": 0.5}, "timing_runs": [1.0]}
    assert predicted_run_s(all_stepping, 2.0) == pytest.approx(1.0, rel=1e-12)
    assert predicted_run_s({"phases": {}}, 2.0) == 0.0
