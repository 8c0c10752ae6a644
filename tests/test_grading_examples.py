"""The example implementations score full marks (Python and C++, built with g++); the skeletons run and
answer "not implemented"; build failures and student engines behave."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from grading.grade import grade_submission
from test_grading_support import EXAMPLES, ROOT, by_case, default_plan, graded, needs_gxx


def assert_full_marks(report):
    assert report["error"] is None
    lost = {c["name"]: (c["status"], c.get("message"), c["score"], c["max_score"])
            for c in report["cases"] if c["score"] < c["max_score"] - 1e-12}
    assert not lost
    assert report["score"] == pytest.approx(default_plan().rubric.max_score(), abs=1e-9)
    for c in report["cases"]:
        assert c["status"] == "ok"
        if c["fidelity"] is not None:
            assert c["fidelity"]["passed"], c["fidelity"]["message"]
            assert c["fidelity"]["diff"] <= c["fidelity"]["bound"]


def test_python_solution_scores_full_marks():
    report = graded("examples/python/solution.py")
    assert report["kind"] == "python"
    assert_full_marks(report)
    cases = by_case(report)
    # the visible trajectories are recognised as the lecture's scheme, with first-order error
    for name in ("free_fall", "projectile", "hovercraft_straight", "hovercraft_turn", "constant_torque_spin"):
        sig = cases[name]["signature"]
        assert sig["best"] == "semi_implicit_euler", (name, sig)
        assert sig["ratio"] == pytest.approx(1.0, abs=0.05)
        assert sig["order"] == pytest.approx(1.0, abs=0.05)


@needs_gxx
def test_cpp_solution_builds_with_gxx_and_scores_full_marks():
    report = graded("examples/cpp/solution")
    assert report["kind"] == "make"
    assert report["build"]["ok"], report["build"]["log"]
    assert_full_marks(report)
    assert by_case(report)["free_fall"]["signature"]["best"] == "semi_implicit_euler"


def test_cpp_examples_share_one_json_reader():
    assert (EXAMPLES / "cpp/solution/json.hpp").read_bytes() == (EXAMPLES / "cpp/skeleton/json.hpp").read_bytes()


def _assert_all_not_implemented(report):
    assert report["score"] == 0
    for c in report["cases"]:
        assert c["status"] == "not implemented", (c["name"], c["status"], c.get("message"))
        assert "not implemented" in c["message"]


def test_python_skeleton_runs_and_answers_not_implemented():
    _assert_all_not_implemented(graded("examples/python/skeleton.py"))


@needs_gxx
def test_cpp_skeleton_builds_and_answers_not_implemented():
    report = graded("examples/cpp/skeleton")
    assert report["build"]["ok"], report["build"]["log"]
    _assert_all_not_implemented(report)


@needs_gxx
def test_a_build_failure_scores_zero_with_the_compiler_error(tmp_path):
    sub = tmp_path / "broken"
    sub.mkdir()
    (sub / "Makefile").write_text("bin/solution: main.cpp\n\tmkdir -p bin\n\tg++ -std=c++17 -o $@ main.cpp\n")
    (sub / "main.cpp").write_text("int main() { return undefined_name; }\n")
    report = grade_submission(str(sub), "broken", default_plan(), html=True)
    assert report["score"] == 0
    assert report["build"]["ok"] is False
    assert "the build failed" in report["error"] and "undefined_name" in report["error"]
    assert all(c["status"] == "error" and "build failed" in c["message"] for c in report["cases"])
    assert "undefined_name" in report["html"]  # the build log is on the student's page


def test_a_makefile_without_bin_solution_is_explained(tmp_path):
    sub = tmp_path / "nothing"
    sub.mkdir()
    (sub / "Makefile").write_text("all:\n\t@echo nothing to do\n")
    report = grade_submission(str(sub), "nothing", default_plan(), html=False)
    assert "did not produce bin/solution" in report["error"]


def _pbm(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pbm.cli", *args], capture_output=True, text=True, cwd=ROOT,
                          timeout=120)


def test_pbm_run_accepts_a_student_engine():
    proc = _pbm("run", "projectile", "--engine", "student:examples/python/solution.py", "--dt", "0.002", "--json")
    assert proc.returncode == 0, proc.stderr
    rec = json.loads(proc.stdout)
    assert rec["status"] == "ok" and rec["passed"] and rec["dt"] == 0.002
    assert rec["engine"] == "student:examples/python/solution.py"


def test_pbm_run_reports_not_implemented_in_one_line():
    proc = _pbm("run", "free_fall", "--engine", "student:examples/python/skeleton.py")
    assert proc.returncode == 2
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("pbm: error:") and "not implemented" in last


def test_a_submissions_failure_is_reported_without_the_harness_s_file_and_line(tmp_path):
    """What a submission did is described by its message; where the harness noticed it is noise to a student
    (a code failure of the harness's own keeps its file and line: tests/test_reference_answers.py)."""
    sub = tmp_path / "broken.py"
    sub.write_text("def run(request):\n    return {'values': {}}\n")
    proc = _pbm("run", "free_fall", "--engine", f"student:{sub}", "--json")
    assert proc.returncode == 1, proc.stderr
    rec = json.loads(proc.stdout)
    assert rec["status"] == "failed" and rec["reason"].startswith("ResponseError: "), rec["reason"]
    assert "(at " not in rec["reason"] and "submission.py" not in rec["reason"], rec["reason"]


def test_pbm_run_with_a_missing_submission_is_one_line():
    proc = _pbm("run", "free_fall", "--engine", "student:no/such/file.py")
    assert proc.returncode == 2
    assert proc.stderr.strip() == "pbm: error: submission 'no/such/file.py' does not exist"


@pytest.mark.slow
@needs_gxx
def test_the_build_cache_reuses_identical_sources_only(tmp_path):
    import shutil

    cache = tmp_path / "cache"
    first = tmp_path / "a"
    shutil.copytree(EXAMPLES / "cpp/solution", first, ignore=shutil.ignore_patterns("bin"))
    twin = tmp_path / "b"
    shutil.copytree(first, twin)
    r1 = grade_submission(str(first), "a", default_plan(), html=False, build_cache=str(cache))
    r2 = grade_submission(str(twin), "b", default_plan(), html=False, build_cache=str(cache))
    assert (r1["build"]["cached"], r2["build"]["cached"]) == (False, True)
    assert r1["score"] == r2["score"] == default_plan().rubric.max_score()
    (twin / "main.cpp").write_text((twin / "main.cpp").read_text() + "\n// changed\n")
    r3 = grade_submission(str(twin), "b", default_plan(), html=False, build_cache=str(cache))
    assert r3["build"]["cached"] is False
    assert len(list(cache.iterdir())) == 2
