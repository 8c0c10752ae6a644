"""Runs are sized before they start: an oversized `pbm run` is refused at once with one line naming the
flag that allows it; a long one shows a progress bar; an engine's failure is exit 1 with its record,
never the exit 2 of bad input."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from comparisons import run as runmod
from comparisons.run import run_case
from pbm import scenario as catalog
from pbm.cli import main
from pbm.scenario import SizeError, SizeLimits

FIXTURE_ENGINES = Path(__file__).parent / "fixtures" / "engines"


@pytest.mark.parametrize("args, message, flag", [
    (["free_fall", "--dt", "1e-9"], "is 1e+09 steps, more than the limit of 1e+07", "--max-steps 1000000000"),
    (["free_fall", "--duration", "1e12"], "is 1e+15 steps", "--max-steps 1000000000000000"),
    (["particle_explosion", "--set", "n=100000000"], "GiB of memory", "--max-memory-mb"),
    (["free_fall", "--dt", "1e-7", "--max-seconds", "0.5"], "is predicted to take", "--max-seconds"),
])
def test_an_oversized_run_is_refused_at_once_naming_the_flag(capsys, args, message, flag):
    t0 = time.perf_counter()
    with pytest.raises(SystemExit) as exit_:
        main(["run", *args])
    assert exit_.value.code == 2
    assert time.perf_counter() - t0 < 10  # refused, not run (1e9 steps would take about an hour)
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith("pbm: error: ") and message in err and f"; {flag}" in err


def test_the_limit_is_checked_before_the_derived_inputs_are_made():
    """10⁸ explosion particles would be 2.4 GB of velocities; the refusal comes before they are drawn."""
    sc = catalog.get("particle_explosion")
    t0 = time.perf_counter()
    with pytest.raises(SizeError) as err:
        sc.request(overrides={"n": 100_000_000}, limits=SizeLimits())
    assert err.value.what == "bytes" and err.value.need > SizeLimits().max_bytes
    assert time.perf_counter() - t0 < 1.0


def test_raising_the_flag_lets_a_run_through():
    rec = run_case("free_fall", dt=1e-3, limits={"max_steps": 1000, "max_bytes": 1 << 30, "max_seconds": 60})
    assert rec["status"] == "ok" and rec["steps"] == 1000
    with pytest.raises(SizeError):
        run_case("free_fall", dt=1e-3, limits={"max_steps": 999})


def test_a_long_run_shows_a_progress_bar_with_an_eta(monkeypatch, capsys):
    monkeypatch.setattr(runmod, "PROBE_ABOVE_STEPS", 100)
    monkeypatch.setattr(runmod, "PROGRESS_ABOVE_S", 0.0)
    rec = run_case("free_fall", dt=1e-5, progress=True)
    assert rec["status"] == "ok"
    err = capsys.readouterr().err
    assert "free_fall on reference" in err and "predicted, ETA" in err


def test_the_report_records_an_oversized_single_run_as_skipped():
    rec = runmod.run_job({"scenario": "particle_explosion", "engine": "reference", "overrides": {"n": 10**8},
                          "limits": {"max_bytes": 1 << 30}, "oversized": "skip"})
    assert rec["status"] == "skipped" and rec["reason"].startswith("skipped for size: ")


def test_an_engine_failure_is_exit_1_with_its_record():
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(FIXTURE_ENGINES), *filter(None, [os.environ.get("PYTHONPATH")])])}
    done = subprocess.run([sys.executable, "-m", "pbm.cli", "run", "free_fall", "--engine", "test_raise", "--json"],
                          capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 1, done.stderr
    rec = json.loads(done.stdout)
    assert rec["status"] == "failed" and "the engine's own failure" in rec["reason"]
    assert done.stderr.strip().splitlines()[-1].startswith("pbm: test_raise failed on free_fall")


# -- the truth's cost, and its failure, are the truth's (issue 19) -----------------------------------------

@pytest.mark.parametrize("args, truth", [
    # the body spun up by 1 N·m on 1e-4 kg·m² without drag turns 7.6e5 rad in 20 s while thrust turns with it
    (["hovercraft_turn", "--set", "inertia=0.0001", "--set", "kd=0", "--duration", "20"], "rigid2d_ode"),
    # a symmetric box (the ODE truth over the whole run) at 4e5 rad/s: 1.4e7 rad in 20 s
    (["torque_free_stable", "--set", "size=[0.4,0.4,0.9]", "--set", "omega0=[4e5,1,1]"], "torque_free"),
])
def test_a_truth_predicted_beyond_the_limit_is_refused_before_the_run(capsys, args, truth):
    with pytest.raises(SystemExit) as exit_:
        main(["run", *args])
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and f"the truth {truth} of {args[0]} is predicted to take" in err
    assert "rad" in err and "--max-seconds" in err and "shorter --duration" in err


def test_the_truths_cost_is_predicted_from_the_request_alone():
    """The prediction is the model's (ModelSpec.truth_cost), made before anything runs: the elliptic truth
    integrates one period whatever the run's length; the 2D body's grows with how far it turns while pushed;
    a closed form costs nothing; the issue's stiff commands are predicted at a few seconds at most."""
    stable = catalog.get("torque_free_stable")
    short, long = (stable.spec.truth_cost("torque_free", stable.request(duration=d))[0] for d in (20.0, 2000.0))
    assert short == long
    turn = catalog.get("hovercraft_turn")
    slow, fast = (turn.spec.truth_cost("rigid2d_ode", turn.request(overrides={"inertia": i, "kd": 0.0}))[0]
                  for i in (1.0, 1e-3))
    assert fast > 100 * slow
    assert catalog.get("free_fall").spec.truth_cost("parabola", catalog.get("free_fall").request()) == (0.0, "")
    for ov in ({"inertia": 0.01, "kd": 100}, {"mass": 0.01, "kd": 100}):
        assert turn.spec.truth_cost("rigid2d_ode", turn.request(overrides=ov, duration=3.0))[0] < 5


def test_a_truth_that_fails_is_reported_as_the_truth_that_ran(monkeypatch, capsys):
    """hovercraft_turn asks for the closed form, which does not apply (the thrusters switch): the ODE truth
    runs.  If it fails the record is status error, naming rigid2d_ode (not the closed form, not the engine),
    keeps the reference's answer, and `pbm run` says so with exit 3 and no "(None)" for a known version."""
    from models import rigid_body_2d

    def broken(req):
        raise FloatingPointError("the ODE blew up")

    monkeypatch.setitem(rigid_body_2d.SPEC.truths, "rigid2d_ode", broken)
    rec = run_case("hovercraft_turn", trajectories=False)
    assert rec["status"] == "error" and rec["values"]["final_position"]
    assert rec["reason"].startswith("the truth rigid2d_ode failed: FloatingPointError: the ODE blew up (at ")
    assert rec["engine_version"]
    with pytest.raises(SystemExit) as exit_:
        main(["run", "hovercraft_turn"])
    assert exit_.value.code == 3
    out, err = capsys.readouterr()
    assert err.strip().splitlines()[-1].startswith("pbm: the truth rigid2d_ode failed: FloatingPointError")
    assert "not reference's" in err and "(None)" not in out and "hovercraft_turn on reference (pbm-harness" in out
