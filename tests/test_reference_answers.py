"""How the reference answers a model: its methods and @answers functions, their variants, and what a
missing or failing one says (reference_impl/__init__.py, reference_impl/engine.py)."""

from __future__ import annotations

import re

import pytest

import reference_impl
from comparisons.run import run_job
from pbm import registry
from pbm.protocol import Implementation, Request, Unsupported


@pytest.fixture
def answers_restored():
    before = dict(reference_impl.ANSWERS)
    yield reference_impl.answers
    reference_impl.ANSWERS.clear()
    reference_impl.ANSWERS.update(before)


def test_the_documented_example_runs_and_is_semi_implicit_euler(answers_restored):
    """The code in answers' docstring, run as written: it registers itself and answers as its comments say."""
    code = re.search(r"::\n\n(.*)", reference_impl.answers.__doc__, re.DOTALL).group(1)
    source = "\n".join(line[8:] for line in code.splitlines())
    exec(compile(source, "answers.__doc__", "exec"), {})  # noqa: S102 - the documented example, as written
    req = Request(scenario="spring", model="damped_spring", params={"x0": 1.0, "v0": 0.0, "k": 4.0, "c": 0.4,
                                                                     "mass": 1.0}, dt=0.01, steps=3, sample_stride=1)
    res = registry.get("reference").run(req)
    x, v = 1.0, 0.0
    for _ in range(3):
        v += 0.01 * (-4.0 * x - 0.4 * v)
        x += 0.01 * v
    assert res.engine == "reference" and res.values == {"final_x": x, "final_v": v} and len(res.trajectory["x"]) == 4


def test_a_variant_reaches_the_function_and_an_undeclared_one_is_refused(answers_restored):
    seen = []

    @answers_restored("two_schemes", variants=("semi_implicit",))
    def two(engine, request):
        seen.append(engine.variant)
        return engine.result(request, {"x": 0.0})

    req = Request(scenario="s", model="two_schemes", params={})
    assert registry.get("reference:semi_implicit").run(req).engine == "reference:semi_implicit"
    assert registry.get("reference").run(req).engine == "reference" and seen == ["semi_implicit", None]
    kinematic = registry.get("reference:kinematic")
    why = kinematic.supports("two_schemes")
    assert why.startswith("reference:kinematic: the reference has no kinematic scheme of the two_schemes model"
                          " (its variants for it: reference:semi_implicit; tests/test_reference_answers.py)")
    with pytest.raises(Unsupported, match="no kinematic scheme"):
        kinematic.run(req)
    assert seen == ["semi_implicit", None]  # never run under a label that is not its


def test_the_lecture_variants_are_refused_where_a_model_has_one_scheme():
    """reference:kinematic is the closed form of the particle models; the bounce has no closed form here, so
    it is refused, not answered with the stepped ball under the kinematic label."""
    rec = run_job({"scenario": "bouncing_ball", "engine": "reference:kinematic", "duration": 0.01})
    assert rec["status"] == "unsupported" and "no kinematic scheme of the bouncing_ball model" in rec["reason"]
    kin = run_job({"scenario": "free_fall", "engine": "reference:kinematic", "trajectories": False})
    stepped = run_job({"scenario": "free_fall", "engine": "reference", "trajectories": False})
    assert kin["metrics"]["position_error_final"] < 1e-12 < stepped["metrics"]["position_error_final"]


def test_a_model_without_an_answer_says_what_to_add_and_where():
    why = registry.get("reference").supports("damped_oscillator")
    assert why == ('reference does not implement the damped_oscillator model: add a function decorated'
                   ' @reference_impl.answers("damped_oscillator") in reference_impl/damped_oscillator.py (a plugin:'
                   ' in a module it registers in the pbm.reference entry-point group)')


class Failing(Implementation):
    name = "failing"

    def version(self) -> str:
        return "test"

    def run_particle(self, request: Request):
        return {}["x0"]  # the KeyError a typo in a parameter's name gives


def test_a_failure_names_the_file_and_line_it_arose_at():
    rec = run_job({"scenario": "free_fall", "engine": Failing(), "duration": 0.01})
    lines = open(__file__, encoding="utf-8").read().splitlines()  # noqa: SIM115
    line = next(i for i, t in enumerate(lines, 1) if '{}["x0"]' in t)
    assert rec["status"] == "failed" and rec["reason"] == f"KeyError: 'x0' (at tests/test_reference_answers.py:{line})"
