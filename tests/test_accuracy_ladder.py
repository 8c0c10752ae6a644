"""The target-accuracy ladder (comparisons.accuracy_ladder): plumbing checked on a synthetic error-controlled
implementation whose error and cost are exact power laws of the target, then one real Drake ladder.

The synthetic engine answers free fall with the parabola moved up by C·a^α at every sample (so the
primary metric, position_error_max, is exactly C·a^α) and reports a stepping time W·a^(−β): the ladder's
fit must return α, and the cost at the model's target error must be the power laws' value, since log-log
interpolation is exact on a power law.
"""

from __future__ import annotations

import itertools
import math
from typing import ClassVar

import numpy as np
import pytest

from comparisons.accuracy_ladder import (
    DEFAULT_TARGETS,
    default_accuracy,
    is_error_controlled,
    run_accuracy_ladder,
)
from models.particle import parabola
from pbm import scenario as catalog
from pbm.protocol import Implementation, Request, Result

C, ALPHA = 2.0, 0.5  # error = C·a^α, m
W, BETA = 1e-3, 0.5  # stepping wall time = W·a^(−β), s
TARGET_ERROR = 1e-3  # the particle model's target error (its spec's primary)


class PowerLaw(Implementation):
    """A fake error-controlled engine: exact power laws of its target accuracy."""

    name = "powerlaw"
    VARIANTS: ClassVar[list[str]] = ["ec", "fixed"]
    DEFAULT_VARIANT = "fixed"
    ERROR_CONTROLLED: ClassVar[frozenset[str]] = frozenset({"ec"})
    DEFAULT_ACCURACY = 1e-4
    accuracy: float | None = None

    def version(self) -> str:
        return "powerlaw 1"

    def run_particle(self, request: Request) -> Result:
        a = self.accuracy if self.accuracy is not None else self.DEFAULT_ACCURACY
        p = request.params
        x, v = parabola(p["x0"], p["v0"], p["g"], request.sample_times())
        x = x + [0.0, C * a**ALPHA, 0.0]
        traj = {"t": request.sample_times().tolist(), "position": x.tolist(), "velocity": v.tolist()}
        return self.result(request, {"final_position": x[-1].tolist(), "final_velocity": v[-1].tolist()},
                           trajectory=traj, wall_s=W * a ** (-BETA), steps=round(10 / math.sqrt(a)))


def test_the_ladder_has_the_dt_ladders_shape_plus_the_targets():
    targets = [1e-8, 1e-2, 1e-6, 1e-4]  # any order: run loosest first
    out = run_accuracy_ladder("free_fall", PowerLaw("ec"), targets, isolate=False, repeats=1)
    for key in ("scenario", "model", "engine", "metric", "unit", "target", "points", "fit", "cost_at_target",
                "default"):
        assert key in out
    assert out["kind"] == "accuracy" and out["fit"] is None and out["engine"] == "powerlaw:ec"
    assert out["metric"] == "position_error_max" and out["target"] == TARGET_ERROR
    assert [p["accuracy"] for p in out["points"]] == sorted(targets, reverse=True)
    dt = catalog.get("free_fall").request().dt
    for p in out["points"]:
        a = p["accuracy"]
        assert p["status"] == "ok" and p["dt"] == dt
        assert p["error"] == pytest.approx(C * a**ALPHA, rel=1e-9)  # the job's accuracy reached the engine
        assert p["steps"] == round(10 / math.sqrt(a)) and p["request_steps"] == 1000  # the engine's own steps
        assert p["cost"] == pytest.approx(W * a ** (-BETA) / 1.0, rel=1e-12)  # s per simulated s, T = 1 s
    assert out["default"]["status"] == "ok"
    assert out["default"]["config"] == {} and out["default"]["timing"]["steps"] == round(10 / math.sqrt(1e-4))


def test_fit_of_error_against_target_and_cost_at_the_target_error():
    """On exact power laws: the fitted exponent is α, there is no floor, and the cost at the target error
    E* is W·a*^(−β)/T with C·a*^α = E* (log-log interpolation is exact here)."""
    out = run_accuracy_ladder("free_fall", PowerLaw("ec"), DEFAULT_TARGETS, isolate=False, repeats=1)
    fit = out["accuracy_fit"]
    assert fit["exponent"] == pytest.approx(ALPHA, abs=1e-9) and fit["floor_accuracy"] is None
    ok = [p for p in out["points"] if p["status"] == "ok"]
    assert fit["n_points"] == len(ok) >= 3
    a_star = (TARGET_ERROR / C) ** (1 / ALPHA)
    at = out["cost_at_target"]
    assert at["kind"] == "interpolated" and at["dt"] == out["dt"]
    assert at["accuracy"] == pytest.approx(a_star, rel=1e-9)
    assert at["cost"] == pytest.approx(W * a_star ** (-BETA), rel=1e-9)


class Flat(PowerLaw):
    """Error-controlled, but its error stays at 1e-6 m whatever the target (a floor below the target error)."""

    def run_particle(self, request: Request) -> Result:
        res = super().run_particle(request)
        a = self.accuracy if self.accuracy is not None else self.DEFAULT_ACCURACY
        lift = 1e-6 - C * a**ALPHA
        for key in ("final_position",):
            res.values[key][1] += lift
        res.trajectory["position"] = [[x, y + lift, z] for x, y, z in res.trajectory["position"]]
        return res


def test_tighter_targets_than_the_ladder_needs_are_not_run():
    """Once the error is ten times below the target error (1e-3 m) and has fallen over the last two targets,
    the cost at the target is bracketed and α has three points: the tighter targets are kept, marked not
    needed.  C·a^½ first reaches 1e-4 m at a = 1e-9 (6.3e-5 m), so 1e-10 is not run.  An error that does not
    fall (a floor at 1e-6 m, below the target from the start) never stops the ladder: every target runs."""
    out = run_accuracy_ladder("free_fall", PowerLaw("ec"), DEFAULT_TARGETS, isolate=False, repeats=1, default=False)
    statuses = {p["accuracy"]: p["status"] for p in out["points"]}
    assert [a for a, st in statuses.items() if st != "ok"] == [1e-10]
    assert out["points"][-1]["reason"].startswith("not needed")
    flat = run_accuracy_ladder("free_fall", Flat("ec"), DEFAULT_TARGETS, isolate=False, repeats=1, default=False)
    assert [p["status"] for p in flat["points"]] == ["ok"] * len(DEFAULT_TARGETS)
    assert all(p["error"] == pytest.approx(1e-6, rel=1e-6) for p in flat["points"])


def test_a_point_predicted_too_costly_is_skipped_and_kept():
    """The next run is predicted as the last measured one × (a_prev/a)^(1/2); past point_budget_s it is
    skipped with the reason and kept, so every target appears.  A budget of 1e-12 s is below any
    measured run: the first (loosest) target runs, the others are skipped."""
    out = run_accuracy_ladder("free_fall", PowerLaw("ec"), [1e-2, 1e-3, 1e-4], isolate=False, repeats=1,
                              point_budget_s=1e-12, default=False)
    statuses = [p["status"] for p in out["points"]]
    assert statuses == ["ok", "skipped", "skipped"], statuses
    assert all("skipped for cost" in p["reason"] for p in out["points"][1:])
    assert [p["accuracy"] for p in out["points"]] == [1e-2, 1e-3, 1e-4]
    assert out["default"] is None


def test_which_engines_are_error_controlled():
    assert is_error_controlled(PowerLaw("ec")) and not is_error_controlled(PowerLaw("fixed"))
    assert not is_error_controlled(PowerLaw(None))  # its default variant is fixed-step
    assert not is_error_controlled("reference") and not is_error_controlled("mujoco:rk4")
    assert not is_error_controlled("no_such_engine")
    assert default_accuracy(PowerLaw("ec")) == 1e-4 and default_accuracy("reference") == 1e-6


def test_isolated_ladder_of_an_engine_without_error_control():
    """The child-process path with a registered engine: the reference ignores the target, so every point has
    the same error (semi-implicit Euler's ½|g|·t·dt), and the fit finds no slope."""
    out = run_accuracy_ladder("free_fall", "reference", [1e-3, 1e-6], isolate=True, repeats=1, timeout_s=60)
    errors = [p["error"] for p in out["points"]]
    assert all(p["status"] == "ok" for p in out["points"]), out["points"]
    assert errors[0] == errors[1] == pytest.approx(0.5 * 9.8 * 1.0 * 1e-3, rel=1e-9)
    assert out["accuracy_fit"]["exponent"] is None
    assert out["default"]["status"] == "ok"


@pytest.mark.engine
def test_drake_rk3_ladder():
    """A real ladder: Drake's RK3 on hovercraft_turn with dt = 0.06 s (the step cap does not bind).  Its
    error ∝ a and steps ∝ a^(−1/3), each within the controller's step band 4/3 (tests/test_engine_drake.py):
    over two decades the fitted exponent is 1 ± 2p·log(4/3)/log(100) = 1 ± 0.375 (p = 3)."""
    da = pytest.importorskip("adapters.drake_adapter")
    pytest.importorskip("pydrake")
    out = run_accuracy_ladder("hovercraft_turn", da.DrakeEngine("rk3"), [1e-5, 1e-6, 1e-7], isolate=False,
                              dt=0.06, repeats=1)
    pts = out["points"]
    assert all(p["status"] == "ok" for p in pts)
    assert all(a["error"] > b["error"] for a, b in itertools.pairwise(pts))
    assert all(a["steps"] < b["steps"] for a, b in itertools.pairwise(pts))
    assert abs(out["accuracy_fit"]["exponent"] - 1.0) <= 2 * 3 * math.log(4 / 3) / math.log(100)
    assert out["cost_at_target"]["kind"] == "upper_bound"  # 3e-6 m at 1e-5 is already below 1e-3 m
    assert np.isfinite(out["default"]["metrics"]["position_error_max"])


# -- verdicts by contract: an error-controlled run is judged by the accuracy it was asked for --------------

def test_accuracy_bound_is_n_local_errors_growing_at_most_linearly():
    """a·N·max(1, S)·(1 + T/1 s): N steps of local error a (absolute below 1, relative above), each growing
    at most linearly over the time left."""
    from comparisons.accuracy_contract import accuracy_bound

    assert accuracy_bound(1e-6, 1000, 0.5, 2.0) == pytest.approx(1e-6 * 1000 * 1.0 * 3.0, rel=1e-15)
    assert accuracy_bound(1e-6, 1000, 4.0, 2.0) == pytest.approx(1e-6 * 1000 * 4.0 * 3.0, rel=1e-15)
    assert accuracy_bound(1e-6, 0, 1.0, 0.0) == pytest.approx(1e-6, rel=1e-15)  # at least one step


class Ignores(PowerLaw):
    """Claims error control but ignores the target: a coarse fixed step's error (0.05 m) in 35 steps."""

    def run_particle(self, request: Request) -> Result:
        res = super().run_particle(request)
        a = self.accuracy if self.accuracy is not None else self.DEFAULT_ACCURACY
        lift = 0.05 - C * a**ALPHA
        res.values["final_position"][1] += lift
        res.trajectory["position"] = [[x, y + lift, z] for x, y, z in res.trajectory["position"]]
        res.steps = 35
        return res


def test_an_error_controlled_run_is_judged_by_its_requested_accuracy():
    """The verdict of an error-controlled run is its primary error against what the requested accuracy
    allows (the lecture's semi-implicit Euler bound at dt stays in ``lecture_checks``, not the verdict).  A
    faithful controller (error C·√a over 10/√a steps) passes at every target; one that ignores its target
    (0.05 m in 35 steps) fails where the accuracy allows less: 1e-4 × 35 × 1.46 m × 2 ≈ 0.010 m.  A fixed-step
    variant of the same engine keeps the lecture's checks."""
    from comparisons.run import run_job

    for a in (1e-2, 1e-4, 1e-6):
        rec = run_job({"scenario": "free_fall", "engine": PowerLaw("ec"), "accuracy": a})
        c = rec["contract"]
        assert rec["passed"] is True and c["requested"] == a and c["metric"] == "position_error_max"
        assert c["achieved"] == pytest.approx(C * a**ALPHA, rel=1e-9) and c["steps_taken"] == round(10 / math.sqrt(a))
        assert [k["metric"] for k in rec["checks"]] == ["position_error_max"] and rec["lecture_checks"]
    bad = run_job({"scenario": "free_fall", "engine": Ignores("ec"), "accuracy": 1e-4})
    assert bad["passed"] is False and bad["contract"]["achieved"] == pytest.approx(0.05, rel=1e-9)
    assert bad["contract"]["bound"] < 0.05
    fixed = run_job({"scenario": "free_fall", "engine": PowerLaw("fixed")})
    assert "contract" not in fixed and "lecture_checks" not in fixed
    assert {k["metric"] for k in fixed["checks"]} >= {"position_error_final", "velocity_error_final"}


@pytest.mark.engine
def test_drake_rk3_meets_its_accuracy_except_where_the_dynamics_amplify():
    """Drake's RK3 at 1e-6: within what the accuracy allows on the stable axis (error 5e-5 rad/s against
    ≈ 0.3), not on the intermediate axis, whose flip amplifies local errors exponentially (error ≈ 2|ω|)."""
    pytest.importorskip("pydrake")
    from comparisons.run import run_job

    stable = run_job({"scenario": "torque_free_stable", "engine": "drake:rk3", "dt": 1 / 30, "accuracy": 1e-6})
    flip = run_job({"scenario": "torque_free_tumbling", "engine": "drake:rk3", "dt": 1 / 30, "accuracy": 1e-6})
    assert stable["passed"] and stable["contract"]["achieved"] < stable["contract"]["bound"] / 100
    assert not flip["passed"] and flip["contract"]["achieved"] > 10 * flip["contract"]["bound"]
