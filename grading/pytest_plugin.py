"""pytest plugin: ``pytest --pbm-impl=PATH`` runs the rubric's cases against a submission, one test each.

Registered through the ``pytest11`` entry point, so it loads in every pytest run: without
``--pbm-impl`` it only adds its options and does nothing else.  With it, the collected tests are
replaced by one test per case of the rubric (visible cases; ``--pbm-hidden`` adds the hidden ones).  A
test passes with full marks for the case (accuracy and fidelity) and otherwise fails with the
feedback a student would read: the checks, the fidelity verdict, the error signature, the likely cause.
"""

from __future__ import annotations

from typing import Any

import pytest


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("pbm", "pbm-harness: grade a submission")
    group.addoption("--pbm-impl", metavar="PATH", default=None,
                    help="run the comparison suite against this submission (.py, C++ folder or executable)")
    group.addoption("--pbm-rubric", metavar="FILE", default=None, help="rubric TOML (default: the packaged one)")
    group.addoption("--pbm-hidden", action="store_true", default=False, help="also run the rubric's hidden cases")


class CaseFailed(Exception):
    """A case that did not earn full marks; the message is the student's feedback."""


class _Suite:
    """The plan and the submission's answers, computed once for all the items."""

    def __init__(self, config: pytest.Config) -> None:
        from grading.plan import build
        from grading.rubric import load

        rubric = load(config.getoption("pbm_rubric"))
        if not config.getoption("pbm_hidden"):
            rubric = rubric.model_copy(update={"cases": [c for c in rubric.cases if not c.hidden]})
        self.path = config.getoption("pbm_impl")
        self.plan = build(rubric)
        self._outcomes: dict[str, Any] | None = None
        self._graded: dict[str, Any] | None = None

    def outcomes(self) -> dict[str, Any]:
        if self._outcomes is None:
            from grading.submission import SubmissionEngine

            engine = SubmissionEngine(self.path, self.plan.rubric.limits.run_limits())
            try:
                keyed = self.plan.requests()
                results = engine.run_many([r for _, r in keyed])
            finally:
                engine.submission.close()
            self._outcomes = {k: r for (k, _), r in zip(keyed, results)}
        return self._outcomes

    def graded(self) -> dict[str, Any]:
        """Every case graded, with the likely causes named across the cases (grading.scoring.grade_cases)."""
        if self._graded is None:
            from grading.scoring import grade_cases

            self._graded = {g["name"]: g for g in grade_cases(self.plan, self.outcomes())}
        return self._graded


class PbmCase(pytest.Item):
    def __init__(self, *, suite: _Suite, case: Any, **kw: Any) -> None:
        super().__init__(**kw)
        self.suite, self.case = suite, case

    def runtest(self) -> None:
        from grading.gradescope import _accuracy_output

        graded = self.suite.graded()[self.case.spec.name]
        if graded["score"] < graded["max_score"] - 1e-9:
            text = _accuracy_output({**graded, "hidden": False})
            if graded.get("fidelity"):
                text += f"\nfidelity: {graded['fidelity']['message']}"
            raise CaseFailed(f"{graded['score']:.2f} / {graded['max_score']:g} points\n{text}")

    def repr_failure(self, excinfo: pytest.ExceptionInfo[BaseException], style: Any = None) -> str:
        if isinstance(excinfo.value, CaseFailed):
            return str(excinfo.value)
        return super().repr_failure(excinfo)

    def reportinfo(self) -> tuple[str, int, str]:
        return self.suite.path, 0, f"pbm case {self.case.spec.name}"


@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(session: pytest.Session, config: pytest.Config, items: list[pytest.Item]) -> None:
    if not config.getoption("pbm_impl"):
        return
    from pbm.errors import PbmError

    try:
        suite = _Suite(config)
        from grading.submission import locate

        locate(suite.path)
    except PbmError as exc:
        raise pytest.UsageError(f"--pbm-impl: {exc}") from None
    if items:
        config.hook.pytest_deselected(items=list(items))
    items[:] = [PbmCase.from_parent(session, name=c.spec.name, suite=suite, case=c) for c in suite.plan.cases]
