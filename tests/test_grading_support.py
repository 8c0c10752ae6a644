"""Shared, cached helpers for the grading tests (the default rubric's plan, graded fixtures, C++ builds).

Each helper is computed at most once per test process, so a test module that needs the plan or a graded
submission does not pay for it again when another module already did.
"""

from __future__ import annotations

import functools
import shutil
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parent.parent
FLAWED = ROOT / "tests" / "fixtures" / "flawed"
EXAMPLES = ROOT / "examples"

needs_gxx = pytest.mark.skipif(shutil.which("g++") is None or shutil.which("make") is None,
                               reason="needs g++ and make")


@functools.cache
def default_plan():
    from grading.plan import build
    from grading.rubric import load

    return build(load())


@functools.cache
def graded(path: str) -> dict[str, Any]:
    """The report of the submission at ``path`` (relative to the repository) on the default rubric."""
    from grading.grade import grade_submission

    return grade_submission(str(ROOT / path), Path(path).stem, default_plan(), html=False)


def by_case(report: dict[str, Any]) -> dict[str, dict[str, Any]]:
    return {c["name"]: c for c in report["cases"]}


def test_support_paths_exist():
    assert (EXAMPLES / "python" / "solution.py").is_file()
    assert (FLAWED / "garbage.sh").is_file()
