"""A model added by a plugin alone gets `pbm run` and a graded case, with an implementation of its own (issue 10's
proof; tests/test_new_model.py shows a plugin model answered by the reference getting its report section).

``tests/fixtures/toy_model`` holds a module with a toy model spec (exponential decay), a toy
implementation, the model's scenario, a student's answer and a rubric, plus a dist-info whose
``entry_points.txt`` registers the spec in ``pbm.models`` and the implementation in
``pbm.implementations``.  The harness is run as a command with that folder on ``PYTHONPATH`` — found
through ``importlib.metadata`` exactly as an installed plugin — and no file outside the folder knows
the model.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

TOY = Path(__file__).parent / "fixtures" / "toy_model"


def pbm(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TOY), *filter(None, [os.environ.get("PYTHONPATH")])])}
    return subprocess.run([sys.executable, "-m", "pbm.cli", *args], capture_output=True, text=True, env=env,
                          cwd=cwd, timeout=300)


def test_the_harness_itself_does_not_know_the_toy_model():
    from pbm import registry

    assert "toy_decay" not in registry.models()  # this process has no plugin on its path
    root = Path(__file__).parents[1]
    for package in ("pbm", "models", "comparisons", "reports", "grading", "reference_impl", "adapters",
                    "scenarios"):
        for f in (root / package).rglob("*.*"):
            if f.suffix in (".py", ".toml", ".j2"):
                assert "toy_decay" not in f.read_text(encoding="utf-8"), f


def test_pbm_list_and_run_answer_for_the_plugin_model():
    listed = pbm("list", "--json")
    assert listed.returncode == 0, listed.stderr
    toy = next(s for s in json.loads(listed.stdout) if s["name"] == "toy_decay")
    assert toy["model"] == "toy_decay" and toy["engines"]["toy"] is None
    assert "does not implement the toy_decay model" in toy["engines"]["reference"]
    run = pbm("run", "toy_decay", "--engine", "toy", "--json")
    assert run.returncode == 0, run.stderr
    rec = json.loads(run.stdout)
    assert rec["status"] == "ok" and rec["passed"] is True
    (check,) = rec["checks"]
    # explicit Euler's measured error is the leading term to O(dt): 0.8 of the bound (1.25 × leading)
    assert check["metric"] == "x_error_max" and 0.75 < check["value"] / check["bound"] <= 0.8 + 1e-3


def test_the_toy_truth_against_an_ode_solution():
    """The toy's truth x₀·e^(−kt) (its TruthCheck) against DOP853 on ẋ = −k·x at rtol 1e-12: agreement to 1e-10,
    far above DOP853's error over 2 s of a decay (≈ 1e-12 relative) and far below the bound (1.5e-3)."""
    import importlib.util

    import numpy as np
    from scipy.integrate import solve_ivp

    from pbm.protocol import Request

    loaded = importlib.util.spec_from_file_location("pbm_toy_model_here", TOY / "pbm_toy_model.py")
    toy = importlib.util.module_from_spec(loaded)
    loaded.loader.exec_module(toy)
    for x0, k in [(1.0, 1.5), (-3.0, 0.1), (2.0, 10.0)]:
        req = Request(scenario="toy", model="toy_decay", params={"x0": x0, "k": k}, dt=1e-3, steps=2000,
                      sample_stride=10)
        t = req.sample_times()
        ode = solve_ivp(lambda _t, y, k=k: -k * y, (0.0, t[-1]), [x0], method="DOP853", rtol=1e-12, atol=1e-14,
                        t_eval=t)
        assert np.abs(toy.decay_truth(req).series["x"] - ode.y[0]).max() <= 1e-10 * abs(x0)


def test_a_graded_case_of_the_plugin_model(tmp_path):
    out = tmp_path / "grades"
    done = pbm("grade", str(TOY / "toy_submission"), "--rubric", str(TOY / "toy_rubric.toml"), "--out", str(out),
               "--executor", "serial")
    assert done.returncode == 0, done.stderr[-2000:]
    (result,) = list(out.glob("submissions/*/result.json"))
    graded = json.loads(result.read_text(encoding="utf-8"))
    (case,) = graded["cases"]
    assert case["name"] == "toy_decay" and case["status"] == "ok"
    assert case["score"] == case["max_score"] == 3.0  # 2 accuracy points + 1 for matching its scheme
    assert case["fidelity"]["passed"]
